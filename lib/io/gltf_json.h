/* The glTF JSON objects that both writers build: the export's (gltf.c) and the rewrite's
 * (gltf_rewrite.c). Keys come in the spec's order, as each writer always wrote them. */
#ifndef VEBS_GLTF_JSON_H
#define VEBS_GLTF_JSON_H

#include <jansson.h>
#include <stdint.h>

#define VEBS__GL_FLOAT 5126
#define VEBS__GL_ARRAY_BUFFER 34962
#define VEBS__GL_ELEMENT_ARRAY_BUFFER 34963

/* {"buffer": 0, "byteOffset", "byteLength"[, "target"][, "byteStride"]}: `target` and `stride` are
 * left out when 0. NULL when an allocation failed. */
json_t *vebs__gltf_view_json(uint64_t offset, uint64_t length, int target, uint32_t stride);

/* {["bufferView"], "componentType", "count", "type"[, "normalized": true][, "min", "max"]}: no
 * bufferView when `view` < 0 (a sparse or all-zero accessor), "normalized" when `normalized`, min and
 * max of `bounds` components when `bounds` > 0 (each float read back as the same double). NULL when
 * an allocation failed. */
json_t *vebs__gltf_accessor_json(json_int_t view, int component, uint64_t count, const char *type, int normalized,
                                 int bounds, const float *min, const float *max);

#endif
