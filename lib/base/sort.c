#include "base/sort.h"

#include <string.h>

int32_t vebs__sort_u64(vebs_context *ctx, uint64_t *records, size_t count, size_t words)
{
    if (count < 2)
        return VEBS_OK;
    uint64_t *scratch = vebs__malloc_array(ctx, count * words, sizeof *scratch);
    if (scratch == NULL)
        return vebs__out_of_memory("a sort's scratch");
    /* One histogram per byte, all from one read of the keys. */
    size_t histogram[8][256];
    memset(histogram, 0, sizeof histogram);
    for (size_t i = 0; i < count; i++) {
        uint64_t key = records[i * words];
        for (int d = 0; d < 8; d++)
            histogram[d][(key >> (8 * d)) & 255]++;
    }
    uint64_t *from = records, *to = scratch;
    for (int d = 0; d < 8; d++) {
        size_t *h = histogram[d];
        if (h[(from[0] >> (8 * d)) & 255] == count)
            continue; /* every key has this byte: the pass would change nothing */
        size_t at = 0;
        for (int b = 0; b < 256; b++) {
            size_t c = h[b];
            h[b] = at;
            at += c;
        }
        for (size_t i = 0; i < count; i++) {
            const uint64_t *r = from + i * words;
            uint64_t *w = to + words * h[(r[0] >> (8 * d)) & 255]++;
            w[0] = r[0];
            if (words > 1)
                w[1] = r[1];
        }
        uint64_t *t = from;
        from = to, to = t;
    }
    if (from != records)
        memcpy(records, from, count * words * sizeof *records);
    vebs__free(ctx, scratch);
    return VEBS_OK;
}
