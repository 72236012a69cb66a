/* Marker files (markers.c): one pair `source_vertex target_vertex` per line. */
#ifndef VEBS_MARKERS_H
#define VEBS_MARKERS_H

#include "base/core.h"

/* A marker file parsed from `size` bytes of `text` (need not end in a NUL) as
 * vebs_markers_read does; `name` stands for the file in messages. The memory entry behind
 * vebs_markers_read, fuzzed by tests/fuzz/fuzz_markers.c. */
int32_t vebs__markers_parse(const char *text, size_t size, const char *name, uint32_t *out, uint32_t capacity,
                            uint32_t *count);

#endif
