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
 * S = V' V^-1 stays finite. Inline: it runs once per triangle per shape.
 * The lanes form computes `lanes` meshes at once, stored lane-interleaved: coordinate c of vertex v
 * of lane l at positions[(3 v + c) lanes + l], entry (r, k) of lane l's frame at
 * frame[(3 r + k) lanes + l]. Every lane gets the same operations as alone (lanes = 1 is the packed
 * layout), so its bits do not depend on the lane count or on the other lanes. */
static inline void vebs__frame_lanes(const double *positions, uint32_t lanes, const uint32_t *tri, double *frame)
{
    const double *a = positions + 3 * (size_t)lanes * tri[0], *b = positions + 3 * (size_t)lanes * tri[1],
                 *c = positions + 3 * (size_t)lanes * tri[2];
    /* Every statement loops over the lanes innermost, so that the lanes' loops vectorise. */
    for (uint32_t r = 0; r < 3; r++)
        for (uint32_t l = 0; l < lanes; l++) {
            frame[3 * r * lanes + l] = b[r * lanes + l] - a[r * lanes + l];       /* e1 = v2 - v1 */
            frame[(3 * r + 1) * lanes + l] = c[r * lanes + l] - a[r * lanes + l]; /* e2 = v3 - v1 */
        }
    const double *e1x = frame, *e2x = frame + lanes, *e1y = frame + 3 * lanes, *e2y = frame + 4 * lanes,
                 *e1z = frame + 6 * lanes, *e2z = frame + 7 * lanes;
    double *nx = frame + 2 * lanes, *ny = frame + 5 * lanes, *nz = frame + 8 * lanes;
    for (uint32_t l = 0; l < lanes; l++) {
        double n[3] = {e1y[l] * e2z[l] - e1z[l] * e2y[l], e1z[l] * e2x[l] - e1x[l] * e2z[l],
                       e1x[l] * e2y[l] - e1y[l] * e2x[l]};
        double length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        /* 1 / sqrt(length) when 0 < length <= DBL_MAX, else 0, without a branch: the square root is
         * taken of 1 in place of the excluded lengths. */
        int finite = (length > 0) & (length <= DBL_MAX);
        double root = sqrt(finite ? length : 1);
        double scale = finite ? 1 / root : 0;
        nx[l] = n[0] * scale;
        ny[l] = n[1] * scale;
        nz[l] = n[2] * scale;
    }
}

static inline void vebs__frame(const double *positions, const uint32_t *tri, double *frame)
{
    vebs__frame_lanes(positions, 1, tri, frame);
}

/* Inverts a 3x3 matrix by its adjugate; returns 0 (and leaves `inverse` unset) when the determinant
 * is zero or the inverse would not be finite. */
int vebs__invert3(const double *m, double *inverse);

/* V' - V, the change of triangle `tri`'s frame, formed from differences so that it is accurate however
 * far the mesh sits from the origin and exactly zero for an undeformed triangle: the edge columns from
 * the vertex displacements d = x' - x (`displacement`), (d2 - d1, d3 - d1), the fourth column as
 * f' - f with f' from the deformed positions and f = `rest_fourth`, the rest frame's third column.
 * The lanes form as vebs__frame_lanes (deformed, displacement and change lane-interleaved; f is
 * shared by the lanes). */
static inline void vebs__frame_change_lanes(const double *deformed, const double *displacement, uint32_t lanes,
                                            const uint32_t *tri, const double *rest_fourth, double *change)
{
    vebs__frame_lanes(deformed, lanes, tri, change);
    const double *da = displacement + 3 * (size_t)lanes * tri[0], *db = displacement + 3 * (size_t)lanes * tri[1],
                 *dc = displacement + 3 * (size_t)lanes * tri[2];
    for (int r = 0; r < 3; r++)
        for (uint32_t l = 0; l < lanes; l++) {
            change[3 * r * lanes + l] = db[r * lanes + l] - da[r * lanes + l];
            change[(3 * r + 1) * lanes + l] = dc[r * lanes + l] - da[r * lanes + l];
            change[(3 * r + 2) * lanes + l] -= rest_fourth[r];
        }
}

static inline void vebs__frame_change(const double *deformed, const double *displacement, const uint32_t *tri,
                                      const double *rest_fourth, double *change)
{
    vebs__frame_change_lanes(deformed, displacement, 1, tri, rest_fourth, change);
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
