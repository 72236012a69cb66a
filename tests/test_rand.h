/* Deterministic pseudo-random numbers (xorshift64) for the tests and benchmarks: every synthetic input
 * is reproducible from its seed. Header-only (static functions) so that bench/ programs, which do not
 * link tests/common.c, share the one definition. */
#ifndef VEBS_TEST_RAND_H
#define VEBS_TEST_RAND_H

#include <stdint.h>

/* The next number of the sequence in *state (a zero state starts from a fixed nonzero one). */
static inline uint64_t test_rand_u64(uint64_t *state)
{
    uint64_t x = *state ? *state : 0x9e3779b97f4a7c15ull;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return *state = x;
}

/* Uniform in [0, 1): the top 53 bits of the next number. */
static inline double test_rand_uniform(uint64_t *state) { return (double)(test_rand_u64(state) >> 11) * 0x1.0p-53; }

#endif
