/* Correspondence between a source (template) and a target mesh: the (source triangle, target triangle)
 * pairs the transfer energy sums over, and for every target vertex its corresponding point on the
 * source (up to three source vertices with barycentric weights). The identity correspondence
 * (same topology) fills it trivially; marker correspondence (Sumner and Popovic 2004, section 5)
 * fills the same struct through vebs__corr_build. The solver reads only this struct, so it does not
 * care which of them made it. */
#ifndef VEBS_CORR_H
#define VEBS_CORR_H

#include "geometry/mesh.h"

/* A pair whose source is this value asks for the identity deformation (S = I) on its target
 * triangle: how a correspondence keeps target triangles that no source triangle matched from
 * floating. */
#define VEBS__CORR_IDENTITY_SOURCE UINT32_MAX

/* The fit behind a marker correspondence (corr_markers.c), kept with it for its queries. */
typedef struct vebs__corr_fit {
    vebs_mesh *fitted; /* the source rest deformed onto the target */
    uint32_t matched_count, step_count, factorization_count;
    double mean_distance, rms_distance, max_distance;
    double target_mean_distance, target_max_distance;
    double threshold;
} vebs__corr_fit;

struct vebs_corr {
    vebs__object base; /* the count and the context */
    vebs_mesh *source;      /* retained */
    vebs_mesh *target;      /* retained */
    uint32_t pair_count;
    uint32_t *pairs;        /* 2 per pair: source triangle (or VEBS__CORR_IDENTITY_SOURCE), target triangle */
    /* Per target vertex v: its corresponding source point p_v = sum_k point_weights[3v+k] *
     * source_vertex(point_vertices[3v+k]), k = 0..2. Unused slots have weight 0. */
    uint32_t *point_vertices;
    double *point_weights;
    vebs__corr_fit *fit; /* marker correspondence: the fit behind it (corr_markers.c); else NULL */
};

/* Builds a correspondence from its parts (copied). Validates every index and weight: source
 * triangles below the source triangle count (or VEBS__CORR_IDENTITY_SOURCE), target triangles below
 * the target triangle count, point vertices below the source vertex count, finite weights summing
 * to 1 within 1e-9. Retains both meshes. */
int32_t vebs__corr_build(vebs_context *ctx, const vebs_mesh *source, const vebs_mesh *target,
                         const uint32_t *pairs, uint32_t pair_count, const uint32_t *point_vertices,
                         const double *point_weights, vebs_corr **out);

/* The corresponding source point of target vertex v in `source_positions` (packed xyz). */
void vebs__corr_point(const vebs_corr *corr, const double *source_positions, uint32_t v, double *xyz);

/* The same for `lanes` source meshes at once, lane-interleaved (coordinate c of vertex i of lane l at
 * source_positions[(3 i + c) lanes + l], of the point at xyz[c lanes + l]); each lane's bits are
 * vebs__corr_point's. Inline: the solver's right-hand sides call it per vertex per shape. */
static inline void vebs__corr_point_lanes(const vebs_corr *corr, const double *source_positions, uint32_t lanes,
                                          uint32_t v, double *xyz)
{
    const uint32_t *i = corr->point_vertices + 3 * (size_t)v;
    const double *w = corr->point_weights + 3 * (size_t)v;
    const double *p0 = source_positions + 3 * (size_t)lanes * i[0], *p1 = source_positions + 3 * (size_t)lanes * i[1],
                 *p2 = source_positions + 3 * (size_t)lanes * i[2];
    for (uint32_t k = 0; k < 3 * lanes; k++)
        xyz[k] = w[0] * p0[k] + w[1] * p1[k] + w[2] * p2[k];
}

/* Every target vertex v corresponds to source vertex v: the points of a same-vertex correspondence
 * (3 slots per vertex). */
void vebs__corr_identity_points(uint32_t n, uint32_t *vertices, double *weights);

/* Frees the fit's record (NULL: nothing), as the correspondence does with its own. */
void vebs__corr_fit_free(vebs_context *ctx, vebs__corr_fit *fit);

#endif
