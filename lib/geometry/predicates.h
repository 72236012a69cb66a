/* Exact orientation predicates on double coordinates: the sign of a 2x2 or 3x3 determinant, computed
 * in floating point with a forward error bound and, when the bound cannot certify the sign, again in
 * exact expansion arithmetic. The sign returned is the sign of the exact determinant of the given
 * doubles, with no tolerance, as long as every coordinate is 0 or has a magnitude in
 * [VEBS__PREDICATE_MIN, VEBS__PREDICATE_MAX] (callers flush or reject others; see docs/measures.md). */
#ifndef VEBS_PREDICATES_H
#define VEBS_PREDICATES_H

#include <math.h>

/* 2^300 and 2^-280: products of three such numbers and their rounding errors stay within the normal
 * double range, which the error bounds and the exact stage need (see predicates.c). */
#define VEBS__PREDICATE_MAX 0x1p300
#define VEBS__PREDICATE_MIN 0x1p-280

/* Sign (-1, 0, 1) of (bx - ax)(cy - ay) - (by - ay)(cx - ax): 1 when a, b, c turn counterclockwise. */
int vebs__orient2d(double ax, double ay, double bx, double by, double cx, double cy);
/* Sign (-1, 0, 1) of det[b - a; c - a; d - a] = (d - a) . ((b - a) x (c - a)): 1 when d lies on the side
 * of the plane of a, b, c that the normal (b - a) x (c - a) points to, 0 when the four are coplanar. */
int vebs__orient3d(const double *a, const double *b, const double *c, const double *d);
/* The plane of a, b, c as orient3d's filter uses it: the cross product n = (b - a) x (c - a) and, per
 * component, the sum m of the magnitudes of its two products (the filter's error bound). */
typedef struct {
    double n[3], m[3];
} vebs__plane;
void vebs__plane_of(const double *a, const double *b, const double *c, vebs__plane *plane);
/* orient3d's exact stage alone: the sign in expansion arithmetic, whatever the filter said. */
int vebs__orient3d_exact(const double *a, const double *b, const double *c, const double *d);

#define VEBS__PREDICATE_U 0x1p-53

/* orient3d's filter, given plane = vebs__plane_of(a, b, c): the sign of det[b - a; c - a; d - a] where
 * the floating-point value certifies it, 0 where it cannot (then the exact stage decides). With
 * u = b - a, v = c - a, w = d - a, the determinant w . (u x v) is computed with nine differences, six
 * products of differences, three differences of products, three products and two sums: each term
 * passes through at most eight roundings, so the error is at most gamma_8 * P with the permanent
 * P = |wx|(|uy vz| + |uz vy|) + |wy|(|uz vx| + |ux vz|) + |wz|(|ux vy| + |uy vx|); the computed
 * permanent is within a factor (1 - gamma_8) of P, hence |d~ - d| < 9 u P~. Inline, and the sign
 * formed without branches: a triangle's neighbours lie on both sides of its plane, so a branch on
 * each sign is mispredicted often. */
static inline int vebs__orient3d_filter(const double *a, const vebs__plane *plane, const double *d)
{
    const double *n = plane->n, *m = plane->m;
    double wx = d[0] - a[0], wy = d[1] - a[1], wz = d[2] - a[2];
    double det = wx * n[0] + wy * n[1] + wz * n[2];
    double bound = 9.0 * VEBS__PREDICATE_U * (fabs(wx) * m[0] + fabs(wy) * m[1] + fabs(wz) * m[2]);
    return (det > bound) - (det < -bound);
}

/* signs[k] = vebs__orient3d(a, b, c, points[k]) for k < count, given plane = vebs__plane_of(a, b, c)
 * (computed once for a triangle tested against many points). */
static inline void vebs__orient3d_plane_signs(const double *a, const double *b, const double *c,
                                              const vebs__plane *plane, const double *const *points, int count,
                                              signed char *signs)
{
    for (int k = 0; k < count; k++) {
        int sign = vebs__orient3d_filter(a, plane, points[k]);
        signs[k] = (signed char)(sign != 0 ? sign : vebs__orient3d_exact(a, b, c, points[k]));
    }
}

/* signs[k] = vebs__orient3d(a, b, c, points[k]) for k < count, sharing the plane's cross product. */
void vebs__orient3d_plane(const double *a, const double *b, const double *c, const double *const *points,
                          int count, signed char *signs);

#endif
