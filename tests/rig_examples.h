/* Example poses with a known answer for example-based rigging, shared by tests/test_rig.c and
 * bench/bench_rig.c. Header-only (static functions).
 *
 * In the ICT model a person's expression is their neutral plus the template's offset, so the true
 * blendshapes of a target B0 are B_i* = B0 + (A_i - A0). Example j combines 3 to 6 distinct true
 * offsets with weights uniform in [0.3, 1]: S_j = B0 + sum_i w_ji (A_i - A0). Its initial guess adds
 * noise uniform in [-0.2, 0.2] to each of those weights, clipped to [0, 1]; the weights of the shapes
 * an example does not use start at 0 (the host knows which expressions were sculpted). */
#ifndef VEBS_RIG_EXAMPLES_H
#define VEBS_RIG_EXAMPLES_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "test_rand.h"

/* True and initial weights of `m` examples over `n` (>= 6) shapes, example after example (m x n each). */
static void rig_examples_weights(uint64_t seed, uint32_t m, uint32_t n, double *truth, double *initial)
{
    uint64_t state = seed;
    memset(truth, 0, (size_t)m * n * sizeof *truth);
    memset(initial, 0, (size_t)m * n * sizeof *initial);
    for (uint32_t j = 0; j < m; j++) {
        uint32_t count = 3 + (uint32_t)(test_rand_u64(&state) % 4);
        for (uint32_t k = 0; k < count;) {
            uint32_t i = (uint32_t)(test_rand_u64(&state) % n);
            if (truth[(size_t)j * n + i] != 0)
                continue;
            double w = 0.3 + 0.7 * test_rand_uniform(&state);
            double guess = w + 0.4 * test_rand_uniform(&state) - 0.2;
            truth[(size_t)j * n + i] = w;
            initial[(size_t)j * n + i] = guess < 0 ? 0 : guess > 1 ? 1 : guess;
            k++;
        }
    }
}

/* The pose B0 + sum_i w_i (A_i - A0) into `out` (3 * vertex_count doubles); `a` holds the n template
 * shapes' packed positions, `a0` and `b0` the rests. */
static void rig_examples_pose(const double *b0, const double *a0, const double *const *a, uint32_t n,
                              const double *w, uint32_t vertex_count, double *out)
{
    size_t size = 3 * (size_t)vertex_count;
    memcpy(out, b0, size * sizeof *out);
    for (uint32_t i = 0; i < n; i++)
        if (w[i] != 0)
            for (size_t k = 0; k < size; k++)
                out[k] += w[i] * (a[i][k] - a0[k]);
}

/* Another person of the ICT identity model: A0 + sum_k z_k (I_k - A0) over the `count` identity
 * components I_k (packed positions), z_k standard normal (Box-Muller from the seed), into `out`. */
static void rig_examples_person(uint64_t seed, const double *a0, const double *const *identities, uint32_t count,
                                uint32_t vertex_count, double *out)
{
    uint64_t state = seed;
    size_t size = 3 * (size_t)vertex_count;
    memcpy(out, a0, size * sizeof *out);
    for (uint32_t k = 0; k < count; k++) {
        double u = 1 - test_rand_uniform(&state), v = test_rand_uniform(&state);
        double z = sqrt(-2 * log(u)) * cos(6.283185307179586 * v);
        for (size_t q = 0; q < size; q++)
            out[q] += z * (identities[k][q] - a0[q]);
    }
}

#endif
