/* Closest points on a triangle surface: point-to-triangle by projection and edge clamping, and a
 * nearest-first descent of the triangle tree that prunes every box farther than the best point so far. */
#include "geometry/closest_point.h"

#include <math.h>

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* The point of segment [x, y] closest to q: x + u (y - x), u = clamp((q - x) . (y - x) / |y - x|^2, 0, 1). */
static double closest_on_segment(const double *x, const double *y, const double *q, double *u, double *point)
{
    double d[3] = {y[0] - x[0], y[1] - x[1], y[2] - x[2]}, w[3] = {q[0] - x[0], q[1] - x[1], q[2] - x[2]};
    double l2 = dot3(d, d), s = l2 > 0 ? dot3(w, d) / l2 : 0;
    s = s < 0 ? 0 : s > 1 ? 1 : s;
    double r2 = 0;
    for (int c = 0; c < 3; c++) {
        point[c] = x[c] + s * d[c];
        r2 += (q[c] - point[c]) * (q[c] - point[c]);
    }
    *u = s;
    return r2;
}

/* With e0 = b - a, e1 = c - a, the projection of q onto the triangle's plane is a + s e0 + t e1 where
 * (s, t) solves the 2x2 normal equations [e0.e0 e0.e1; e0.e1 e1.e1] (s, t) = (w.e0, w.e1), w = q - a.
 * If s, t >= 0 and s + t <= 1 the projection is inside and is the answer. Otherwise the squared distance,
 * a convex function, has its minimum over the triangle on the boundary: the nearest of the three edges'
 * closest points. A (near-)singular system (Cauchy-Schwarz ratio below 1e-14) is a degenerate
 * triangle, whose point set is the union of its edges. */
double vebs__closest_on_triangle(const double *a, const double *b, const double *c, const double *q,
                                 double *weights, double *point)
{
    double e0[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double w[3] = {q[0] - a[0], q[1] - a[1], q[2] - a[2]};
    double d00 = dot3(e0, e0), d01 = dot3(e0, e1), d11 = dot3(e1, e1), d20 = dot3(w, e0), d21 = dot3(w, e1);
    double det = d00 * d11 - d01 * d01;
    if (det > 1e-14 * d00 * d11) {
        double s = (d11 * d20 - d01 * d21) / det, t = (d00 * d21 - d01 * d20) / det;
        if (s >= 0 && t >= 0 && s + t <= 1) {
            double r2 = 0;
            for (int k = 0; k < 3; k++) {
                point[k] = a[k] + s * e0[k] + t * e1[k];
                r2 += (q[k] - point[k]) * (q[k] - point[k]);
            }
            weights[0] = 1 - s - t, weights[1] = s, weights[2] = t;
            return r2;
        }
    }
    double p[3], u, best = closest_on_segment(a, b, q, &u, point);
    weights[0] = 1 - u, weights[1] = u, weights[2] = 0;
    double r2 = closest_on_segment(b, c, q, &u, p);
    if (r2 < best) {
        best = r2;
        point[0] = p[0], point[1] = p[1], point[2] = p[2];
        weights[0] = 0, weights[1] = 1 - u, weights[2] = u;
    }
    r2 = closest_on_segment(c, a, q, &u, p);
    if (r2 < best) {
        best = r2;
        point[0] = p[0], point[1] = p[1], point[2] = p[2];
        weights[0] = u, weights[1] = 0, weights[2] = 1 - u;
    }
    return best;
}

/* Squared distance from q to a node's box: per axis, how far q lies outside [lo, hi]. The boxes are
 * rounded outward (bvh.h), so this never exceeds the distance to any triangle inside. */
static double box_distance2(const vebs__bvh_node *node, const double *q)
{
    double r2 = 0;
    for (int c = 0; c < 3; c++) {
        double lo = node->box[c], hi = node->box[3 + c];
        double d = q[c] < lo ? lo - q[c] : q[c] > hi ? q[c] - hi : 0;
        r2 += d * d;
    }
    return r2;
}

/* The tree's depth is at most 1 + log2(triangle_count) <= 32 (bvh.h), and the descent holds at most one
 * deferred sibling per level, so 64 slots always suffice. */
#define STACK_SIZE 64

int vebs__closest_point(const vebs__bvh *bvh, const double *positions, const double *q, const double *direction,
                        double max_distance, vebs__surface_point *out)
{
    if (bvh->node_count == 0)
        return 0;
    double best2 = isfinite(max_distance) ? max_distance * max_distance : INFINITY;
    uint32_t best_triangle = UINT32_MAX;
    double weights[3], point[3];
    struct {
        uint32_t node;
        double d2;
    } stack[STACK_SIZE];
    int top = 0;
    stack[top].node = 0;
    stack[top++].d2 = box_distance2(&bvh->nodes[0], q);
    while (top > 0) {
        top--;
        /* A box strictly farther than the best point cannot hold a better one (ties can: lower index). */
        if (stack[top].d2 > best2)
            continue;
        uint32_t i = stack[top].node;
        const vebs__bvh_node *node = &bvh->nodes[i];
        if (node->count & VEBS__BVH_INNER) {
            uint32_t near = i + 1, far = node->index;
            double dn = box_distance2(&bvh->nodes[near], q), df = box_distance2(&bvh->nodes[far], q);
            if (df < dn) {
                uint32_t swap = near;
                near = far, far = swap;
                double d = dn;
                dn = df, df = d;
            }
            /* Far child below the near one, so the near one is popped first. */
            if (df <= best2) {
                stack[top].node = far;
                stack[top++].d2 = df;
            }
            if (dn <= best2) {
                stack[top].node = near;
                stack[top++].d2 = dn;
            }
            continue;
        }
        for (uint32_t slot = node->index; slot < node->index + node->count; slot++) {
            uint32_t t = bvh->order[slot];
            const uint32_t *tri = bvh->corners + 3 * (size_t)slot;
            const double *a = positions + 3 * (size_t)tri[0], *b = positions + 3 * (size_t)tri[1],
                         *c = positions + 3 * (size_t)tri[2];
            if (direction) {
                double e0[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e1[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
                double n[3] = {e0[1] * e1[2] - e0[2] * e1[1], e0[2] * e1[0] - e0[0] * e1[2], e0[0] * e1[1] - e0[1] * e1[0]};
                if (!(dot3(n, direction) > 0))
                    continue;
            }
            double w[3], p[3];
            double d2 = vebs__closest_on_triangle(a, b, c, q, w, p);
            if (d2 < best2 || (d2 == best2 && t < best_triangle)) {
                best2 = d2;
                best_triangle = t;
                for (int k = 0; k < 3; k++)
                    weights[k] = w[k], point[k] = p[k];
            }
        }
    }
    if (best_triangle == UINT32_MAX)
        return 0;
    out->triangle = best_triangle;
    for (int k = 0; k < 3; k++)
        out->weights[k] = weights[k], out->point[k] = point[k];
    out->distance = sqrt(best2);
    return 1;
}
