/* Exact triangle-triangle intersection: do two closed triangles in space share a point? */
#ifndef VEBS_TRI_TRI_H
#define VEBS_TRI_TRI_H

#include "geometry/predicates.h"

/* Nonzero when the closed triangles (a, b, c) and (d, e, f) share at least one point (touching at a
 * single point counts; coplanar overlap counts). Each argument points to three doubles. Degenerate
 * triangles (segments, points) are their point sets. The answer is exact for the given doubles when
 * every coordinate is 0 or within the range of predicates.h, and symmetric in the two triangles and
 * in the order of each triangle's corners. Index sharing is the caller's business: this is geometry. */
int vebs__tri_tri(const double *a, const double *b, const double *c, const double *d, const double *e,
                  const double *f);
/* The same, given each triangle's plane (abc = vebs__plane_of(a, b, c), def = vebs__plane_of(d, e, f)):
 * for a caller that tests each triangle against many and computes its plane once. */
int vebs__tri_tri_planes(const double *a, const double *b, const double *c, const vebs__plane *abc, const double *d,
                         const double *e, const double *f, const vebs__plane *def);

#endif
