/* Sorting records by an unsigned 64-bit key: least-significant-digit radix sort, stable, in linear
 * time, with no comparison callback; byte positions on which every key agrees are skipped, so keys
 * made of two vertex indices (a << 32 | b) below 2^16 take four passes. */
#ifndef VEBS_SORT_H
#define VEBS_SORT_H

#include "base/core.h"

/* Sorts `count` records of `words` uint64 each (1 or 2), ascending by their first word, stably.
 * Needs a scratch copy of the records from the context's allocator; returns VEBS_ERROR_OUT_OF_MEMORY
 * (records unchanged) when it cannot have it. */
int32_t vebs__sort_u64(vebs_context *ctx, uint64_t *records, size_t count, size_t words);

#endif
