/* glTF 2.0 export: a builder that collects a base mesh (the target neutral), morph targets as
 * position deltas (and normal deltas when normals are on), an optional line primitive (virtual
 * edges) and an optional weight animation, and writes them as one GLB file (gltf.c). */
#ifndef VEBS_GLTF_H
#define VEBS_GLTF_H

#include "geometry/mesh.h"

typedef struct vebs__gltf_morph {
    char *name;             /* valid UTF-8, unique among the builder's morph targets */
    float *delta_positions; /* 3 per vertex: (float)(shape - base), computed in double */
    float *delta_normals;   /* 3 per vertex when normals are on, else NULL */
    float min[3], max[3];   /* of delta_positions, as the spec requires for POSITION accessors */
} vebs__gltf_morph;

struct vebs_gltf {
    vebs_context *ctx;
    const vebs_mesh *base; /* retained */
    char *name;            /* of the node and the mesh */
    double *base_normals;  /* 3 per vertex (unit) when normals are on, else NULL */
    uint32_t morph_count, morph_capacity;
    vebs__gltf_morph *morphs;
    char *line_name; /* the line primitive's name (its extras), NULL when there are no lines */
    uint32_t line_count;
    uint32_t *lines; /* 2 per line */
    char *animation_name; /* NULL when there is no animation */
    uint32_t frame_count;
    float *times;   /* frame_count, strictly increasing, >= 0 */
    float *weights; /* frame_count * morph_count, frame-major */
};

#endif
