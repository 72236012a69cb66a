/* Deformation gradients (Sumner and Popovic 2004, section 3): triangle frames with the fourth vertex,
 * their inverses, the source gradients S = V' V^-1 (as offsets S - I, from frame changes), the
 * target's per-triangle gradient operator, and per-vertex means. 3x3 matrices are row-major:
 * M[3 * row + column]. */
#ifndef VEBS_GRADIENTS_H
#define VEBS_GRADIENTS_H

#include "base/core.h"

#include <float.h>
#include <math.h>

/* The frame V = [v2 - v1, v3 - v1, v4 - v1] of triangle `tri` (columns), with the fourth vertex
 * v4 = v1 + c / sqrt(|c|), c = (v2 - v1) x (v3 - v1). As the triangle collapses (c -> 0),
 * |v4 - v1| = sqrt(|c|) -> 0, so its limit v4 = v1 is taken when c = 0 (or |c| overflows), and
 * S = V' V^-1 stays finite. Inline: it runs once per triangle per shape. */
static inline void vebs__frame(const double *positions, const uint32_t *tri, double *frame)
{
    const double *a = positions + 3 * (size_t)tri[0], *b = positions + 3 * (size_t)tri[1],
                 *c = positions + 3 * (size_t)tri[2];
    double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    double length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double scale = length > 0 && length <= DBL_MAX ? 1 / sqrt(length) : 0;
    for (int r = 0; r < 3; r++) {
        frame[3 * r] = e1[r];
        frame[3 * r + 1] = e2[r];
        frame[3 * r + 2] = n[r] * scale;
    }
}

/* Inverts a 3x3 matrix by its adjugate; returns 0 (and leaves `inverse` unset) when the determinant
 * is zero or the inverse would not be finite. */
int vebs__invert3(const double *m, double *inverse);

/* V' - V, the change of triangle `tri`'s frame, formed from differences so that it is accurate however
 * far the mesh sits from the origin and exactly zero for an undeformed triangle: the edge columns from
 * the vertex displacements d = x' - x (`displacement`), (d2 - d1, d3 - d1), the fourth column as
 * f' - f with f' from the deformed positions and f = `rest_fourth`, the rest frame's third column. */
static inline void vebs__frame_change(const double *deformed, const double *displacement, const uint32_t *tri,
                                      const double *rest_fourth, double *change)
{
    double v[9];
    vebs__frame(deformed, tri, v);
    const double *da = displacement + 3 * (size_t)tri[0], *db = displacement + 3 * (size_t)tri[1],
                 *dc = displacement + 3 * (size_t)tri[2];
    for (int r = 0; r < 3; r++) {
        change[3 * r] = db[r] - da[r];
        change[3 * r + 1] = dc[r] - da[r];
        change[3 * r + 2] = v[3 * r + 2] - rest_fourth[r];
    }
}

/* S - I = (V' - V) V^-1: the deformation gradient's offset from the identity, from the frame change
 * and the rest frame's inverse. Finite for collapsed deformed triangles (v4' = v1'). */
static inline void vebs__gradient_offset(const double *deformed, const double *displacement, const uint32_t *tri,
                                         const double *rest_fourth, const double *rest_inverse, double *offset)
{
    double change[9];
    vebs__frame_change(deformed, displacement, tri, rest_fourth, change);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            offset[3 * r + c] = change[3 * r] * rest_inverse[c] + change[3 * r + 1] * rest_inverse[3 + c] +
                                change[3 * r + 2] * rest_inverse[6 + c];
}

/* Rest frames of all triangles of a mesh: `inverse` receives V^-1 (9 doubles per triangle) and
 * `degenerate` 1 for triangles whose area is at most 1e-12 times the mean triangle area (the rule of
 * VEBS_MESH_DEGENERATE_TRIANGLE_COUNT) or whose frame cannot be inverted, else 0; their inverse is
 * zero. Returns the number of degenerate triangles. vebs__frame gives the frames themselves. */
uint32_t vebs__rest_inverse_frames(const double *positions, const uint32_t *triangles, uint32_t triangle_count,
                                   double *inverse, uint8_t *degenerate);

/* The gradient operator of a target triangle from its rest frame's inverse: with r1, r2 the first two
 * rows of V^-1, the in-plane gradients of the three barycentric hat functions,
 * q1 = -(r1 + r2), q2 = r1, q3 = r2 (operator[3 * i + c] = component c of q_{i+1}). For one
 * coordinate, sum_i x_i q_i is T's row restricted to the triangle's plane. */
void vebs__gradient_operator(const double *rest_inverse, double *op);

/* The mean of `gradients` (9 per triangle) over the triangles at vertex v whose `weight` is nonzero,
 * each taken as gradients[t] / weight[t]; zero when there is none. Given gradient offsets S - I it is
 * Sbar_v - I, the offset of the mean gradient at v (zero: the identity). `start` and `corners` are the
 * vertex -> corner incidence of incidence.h. */
void vebs__vertex_mean_gradient(const uint32_t *start, const uint32_t *corners, const double *gradients,
                                const double *weight, uint32_t v, double *mean);

#endif
