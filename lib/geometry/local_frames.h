/* Local frames of triangles as example-based facial rigging uses them (Li, Weise and Pauly 2010):
 * M = [v2 - v1, v3 - v1, n], the two edge vectors from the first corner and the unit normal
 * n = (v2 - v1) x (v3 - v1) / |(v2 - v1) x (v3 - v1)|, as columns. Unlike the deformation-transfer
 * frame (gradients.h, whose third column scales with sqrt(2 area)), the third column is unitless, so
 * a frame difference |M - M'|_F adds edge change (mesh units) and normal change (unitless) as the
 * paper does. 3x3 matrices are row-major: M[3 * row + column]. */
#ifndef VEBS_LOCAL_FRAMES_H
#define VEBS_LOCAL_FRAMES_H

#include "base/core.h"

#include <float.h>
#include <math.h>

/* The local frame of triangle `tri`. A collapsed triangle (zero cross product, or one whose length
 * overflows) has no normal: its third column is 0, so the frame stays finite. Inline: it runs once
 * per triangle per shape per round. */
static inline void vebs__local_frame(const double *positions, const uint32_t *tri, double *m)
{
    const double *a = positions + 3 * (size_t)tri[0], *b = positions + 3 * (size_t)tri[1],
                 *c = positions + 3 * (size_t)tri[2];
    double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    double length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    double scale = length > 0 && length <= DBL_MAX ? 1 / length : 0;
    for (int r = 0; r < 3; r++) {
        m[3 * r] = e1[r];
        m[3 * r + 1] = e2[r];
        m[3 * r + 2] = n[r] * scale;
    }
}

/* C = A B for row-major 3x3 matrices (C must not alias A or B). */
static inline void vebs__mul3(const double *a, const double *b, double *c)
{
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            c[3 * r + k] = a[3 * r] * b[k] + a[3 * r + 1] * b[3 + k] + a[3 * r + 2] * b[6 + k];
}

/* Frames and inverses of the triangles of one mesh: frames[9 t ..] = M_t, inverses[9 t ..] = M_t^-1,
 * and ok[t] = 1 when M_t is invertible (det M = |(v2 - v1) x (v3 - v1)| = twice the area > 0, and the
 * inverse finite), else 0 with a zero inverse. Returns the number of triangles that are not ok. */
uint32_t vebs__local_frames(const double *positions, const uint32_t *triangles, uint32_t triangle_count,
                            double *frames, double *inverses, uint8_t *ok);

#endif
