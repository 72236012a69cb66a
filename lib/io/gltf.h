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
    double scale;   /* VEBS_GLTF_UNIT_SCALE: metres per unit of the base's coordinates */
    int32_t sparse; /* VEBS_GLTF_SPARSE */
    double sparse_tolerance; /* VEBS_GLTF_SPARSE_TOLERANCE, metres */
    int32_t quantize;        /* VEBS_GLTF_QUANTIZE */
    /* TEXCOORD_0 (gltf_texcoords.c): the written vertices are the distinct (vertex, uv) pairs of the
     * polygon corners, sorted by vertex then uv, plus each vertex no corner uses (uv 0, 0). With no
     * texture coordinates set the written vertices are the mesh's and all of these are NULL. */
    uint32_t out_count;      /* written vertices */
    uint32_t *out_vertex;    /* out_count: the mesh vertex each written vertex is a copy of */
    uint32_t *first_out;     /* vertex_count: its first written copy (lines are drawn on it) */
    uint32_t *out_triangles; /* 3 per triangle, in written vertices */
    float *out_uv;           /* 2 per written vertex, glTF's convention (v down: 1 - OBJ's v) */
};

/* The written vertex count and the mesh vertex of written vertex i (identity without texcoords). */
static inline uint32_t vebs__gltf_out_count(const struct vebs_gltf *g)
{
    return g->out_vertex ? g->out_count : g->base->topo->vertex_count;
}
static inline uint32_t vebs__gltf_source_vertex(const struct vebs_gltf *g, uint32_t i)
{
    return g->out_vertex ? g->out_vertex[i] : i;
}
/* Frees the seam split (gltf_texcoords.c). */
void vebs__gltf_free_texcoords(struct vebs_gltf *g);

#endif
