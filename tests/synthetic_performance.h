/* A synthetic facial performance for the retargeting test and benchmark: smooth random weight curves
 * over a template's shapes, a few active at a time, and Gaussian vertex noise. Header-only (static
 * functions) so that tests/ and bench/ programs share one definition. */
#ifndef VEBS_SYNTHETIC_PERFORMANCE_H
#define VEBS_SYNTHETIC_PERFORMANCE_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "test_rand.h"

/* Standard normal (Box-Muller). */
static double perf_rand_normal(uint64_t *state)
{
    double u = test_rand_uniform(state), v = test_rand_uniform(state);
    return sqrt(-2.0 * log(1.0 - u)) * cos(6.283185307179586 * v);
}

/* Weights of `frames` frames over `shapes` shapes (frame after frame) as a sum of `pulses` raised-
 * cosine bumps: each on a random shape, centred uniformly over the frames, half-width 20 to 40 frames,
 * height 0.3 to 1; a shape's weight is the sum of its bumps capped at 1. With pulses = frames / 12 about
 * five shapes are active in a frame, and the curves reach both bounds (0 between bumps, 1 where bumps
 * of one shape overlap). */
static void perf_weights(uint64_t seed, uint32_t frames, uint32_t shapes, uint32_t pulses, double *w)
{
    uint64_t state = seed;
    memset(w, 0, (size_t)frames * shapes * sizeof *w);
    for (uint32_t p = 0; p < pulses; p++) {
        uint32_t shape = (uint32_t)(test_rand_u64(&state) % shapes);
        double centre = test_rand_uniform(&state) * frames;
        double half = 20 + 20 * test_rand_uniform(&state);
        double height = 0.3 + 0.7 * test_rand_uniform(&state);
        for (uint32_t f = 0; f < frames; f++) {
            double t = ((double)f - centre) / half;
            if (fabs(t) < 1)
                w[(size_t)f * shapes + shape] += height * 0.5 * (1 + cos(3.141592653589793 * t));
        }
    }
    for (size_t k = 0; k < (size_t)frames * shapes; k++)
        if (w[k] > 1)
            w[k] = 1;
}

/* Adds N(0, sigma^2) to each of `count` doubles. */
static void perf_add_noise(uint64_t seed, double sigma, double *x, size_t count)
{
    uint64_t state = seed;
    for (size_t k = 0; k < count; k++)
        x[k] += sigma * perf_rand_normal(&state);
}

#endif
