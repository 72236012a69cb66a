/* Correspondence from geometry (Sumner and Popovic 2004, section 5, after the fit): the triangle pairs
 * of a source surface lying on a target surface, found by centroid proximity in both directions, and
 * every target vertex's corresponding point on the source surface. Shared by the marker
 * correspondence (corr_markers.c, on the fitted source) and the host-pairs one (corr_pairs.c). */
#ifndef VEBS_CORR_PAIRS_H
#define VEBS_CORR_PAIRS_H

#include "corr/corr.h"

/* The triangle pairs between the source triangles (topology `source`, at `source_positions`) and the
 * target mesh's triangles: two triangles are compatible when their centroids are less than `threshold`
 * apart and their normals are within 90 degrees (n_s . n_t > 0). A fold-over, a triangle whose normal
 * points against the sum of its edge-neighbours' normals, is tested with that sum instead: its own
 * normal does not tell which side of the surface it belongs to. Every source triangle takes its closest compatible target
 * triangle, every target triangle its closest compatible source triangle (ties: lowest index); the
 * union is sorted by (target, source) without repeats, and each target triangle left without a pair
 * gets (VEBS__CORR_IDENTITY_SOURCE, t). `*pairs` (2 per pair) comes from the context's allocator. */
int32_t vebs__corr_match_triangles(vebs_context *ctx, const vebs__topology *source, const double *source_positions,
                                   const vebs_mesh *target, double threshold, uint32_t **pairs, uint32_t *pair_count);

/* For every target vertex, its closest point on the source surface (at `source_positions`) among the
 * source triangles whose normal is within 90 degrees of the target vertex normal (any triangle when
 * none is), as the triangle's three vertices and barycentric weights (3 each in `vertices` and `weights`,
 * target vertex count entries of 3). `distances` (NULL or one per target vertex) receives how far each
 * target vertex is from its point. */
int32_t vebs__corr_closest_points(vebs_context *ctx, const double *source_positions, const uint32_t *source_triangles,
                                  uint32_t source_triangle_count, const vebs_mesh *target, uint32_t *vertices,
                                  double *weights, double *distances);

#endif
