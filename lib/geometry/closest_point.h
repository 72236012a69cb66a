/* Closest points on a triangle surface: the nearest point of a mesh's surface (not only its vertices)
 * to a query point, optionally among the triangles whose normal agrees with a given direction and no
 * farther than a distance. A query on the triangle tree of bvh.h; the tree is only read, so any number
 * of threads may query one tree at once. Generic: correspondence fitting uses it in both directions,
 * and any module that needs point-to-surface distances may. */
#ifndef VEBS_CLOSEST_POINT_H
#define VEBS_CLOSEST_POINT_H

#include "geometry/bvh.h"

/* A point on a triangle: weights[k] is the barycentric weight of the triangle's corner k (in the
 * order the triangle lists its vertices), point = sum_k weights[k] * corner_k. */
typedef struct {
    uint32_t triangle;
    double weights[3];
    double point[3];
    double distance;
} vebs__surface_point;

/* The point of triangle (a, b, c) closest to q, as barycentric weights and the point itself; returns
 * the squared distance. Degenerate triangles (segments, points) are their point sets. */
double vebs__closest_on_triangle(const double *a, const double *b, const double *c, const double *q,
                                 double *weights, double *point);

/* The closest point to q on the triangles of `bvh` (fitted to `positions`, packed xyz):
 * - when `direction` is not NULL, only triangles whose normal n = (b - a) x (c - a) has n . direction > 0
 *   (within 90 degrees; degenerate triangles never qualify);
 * - only points at distance <= max_distance (INFINITY for no limit).
 * Among points at equal distance the lowest triangle index wins, so the answer does not depend on the
 * tree's shape. Returns 1 and fills `out` when such a point exists, else 0. */
int vebs__closest_point(const vebs__bvh *bvh, const double *positions, const double *q, const double *direction,
                        double max_distance, vebs__surface_point *out);

#endif
