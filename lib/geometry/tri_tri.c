/* Exact triangle-triangle intersection by reduction to segment-triangle tests on exact predicates.
 *
 * Why edges suffice: K = T1 ∩ T2 is compact and convex, so when it is not empty it has an extreme
 * point x. If x were in the relative interior of both triangles, K would contain a small segment
 * (different planes: along their common line) or disk (same plane) around x, and x would not be
 * extreme. So x lies on an edge of T1 or of T2: the triangles meet iff an edge of one meets the
 * other. (A degenerate triangle is the union of its edges, so this holds for segments and points.)
 *
 * Closed segment [p, q] against closed triangle t, with sp, sq the signs of orient3d(t, p), (t, q):
 * - sp, sq nonzero and equal: both ends strictly on one side, no contact.
 * - otherwise, unless both are 0, t is a proper triangle and [p, q] meets its plane in exactly one
 *   point X; the signed volumes orient3d(p, q, t_k, t_k+1) are proportional (one common factor) to
 *   the barycentric coordinates of X, so X is in the closed triangle iff none of the three has a
 *   sign opposite to another (zeros allowed: X on an edge or corner).
 * - sp = sq = 0: p, q lie in t's plane (t proper), or t is a segment or a point. In the second case
 *   the segment must be coplanar with t's line (all three orient3d(p, q, t_k, t_k+1) zero), else no
 *   contact. Coplanar configurations go to 2D: projecting along a coordinate axis is injective on a
 *   plane that is not parallel to that axis, and t's projection is a proper triangle exactly when t's
 *   plane is such a plane, so one projection decides. When t is degenerate there is still a common
 *   plane, one of the three projections is injective on it, and the segment meets t iff all three
 *   projections meet (each is necessary, the injective one is sufficient).
 * 2D closed segment against closed triangle: an endpoint inside (tested only for a proper triangle:
 * all three edge orientations of the point agree with the triangle's, zeros allowed), or the segment
 * meets one of the three edges. 2D closed segments [p, q], [r, s]: not when r, s are strictly on one
 * side of line pq or p, q strictly on one side of line rs; when all four orientations are 0 they lie
 * on one line (or are points on it) and meet iff their x ranges and y ranges overlap; otherwise they
 * meet. Every decision is a sign of an exact predicate or a comparison of input coordinates. */
#include "geometry/tri_tri.h"

#include "geometry/predicates.h"

typedef struct {
    const double *v[3];
    int axis; /* projection axis on which the triangle is proper, -1 when collinear, -2 not yet known */
} triangle;

typedef struct {
    triangle t[2];
    signed char side[2][3];    /* side[k][i]: orient3d of corner i of triangle k against the other's plane */
    signed char cross[3][3];   /* orient3d(edge i of t0, edge j of t1), 2 while not computed */
} pair;

static int sign_product(int a, int b) { return a * b; }

static int orient2d_axis(const double *a, const double *b, const double *c, int axis)
{
    int i = (axis + 1) % 3, j = (axis + 2) % 3;
    return vebs__orient2d(a[i], a[j], b[i], b[j], c[i], c[j]);
}

static int ranges_overlap(double p, double q, double r, double s)
{
    double lo1 = p < q ? p : q, hi1 = p < q ? q : p, lo2 = r < s ? r : s, hi2 = r < s ? s : r;
    return lo1 <= hi2 && lo2 <= hi1;
}

/* Closed segments [p, q] and [r, s] projected along `axis`. */
static int segments_2d(const double *p, const double *q, const double *r, const double *s, int axis)
{
    int d1 = orient2d_axis(p, q, r, axis), d2 = orient2d_axis(p, q, s, axis);
    if (sign_product(d1, d2) > 0)
        return 0;
    int d3 = orient2d_axis(r, s, p, axis), d4 = orient2d_axis(r, s, q, axis);
    if (sign_product(d3, d4) > 0)
        return 0;
    if (d1 == 0 && d2 == 0 && d3 == 0 && d4 == 0) {
        int i = (axis + 1) % 3, j = (axis + 2) % 3;
        return ranges_overlap(p[i], q[i], r[i], s[i]) && ranges_overlap(p[j], q[j], r[j], s[j]);
    }
    return 1;
}

/* Closed point x in the closed triangle t projected along `axis`, where t's projection has
 * orientation `o` != 0. */
static int point_in_triangle_2d(const double *x, const triangle *t, int axis, int o)
{
    for (int k = 0; k < 3; k++)
        if (sign_product(orient2d_axis(t->v[k], t->v[(k + 1) % 3], x, axis), o) < 0)
            return 0;
    return 1;
}

/* Closed segment [p, q] and closed triangle t projected along `axis`. */
static int segment_triangle_2d(const double *p, const double *q, const triangle *t, int axis)
{
    int o = orient2d_axis(t->v[0], t->v[1], t->v[2], axis);
    if (o != 0 && (point_in_triangle_2d(p, t, axis, o) || point_in_triangle_2d(q, t, axis, o)))
        return 1;
    for (int k = 0; k < 3; k++)
        if (segments_2d(p, q, t->v[k], t->v[(k + 1) % 3], axis))
            return 1;
    return 0;
}

static int projection_axis(triangle *t)
{
    if (t->axis == -2) {
        t->axis = -1;
        for (int axis = 2; axis >= 0 && t->axis < 0; axis--)
            if (orient2d_axis(t->v[0], t->v[1], t->v[2], axis) != 0)
                t->axis = axis;
    }
    return t->axis;
}

/* orient3d(edge i of t0, edge j of t1); the same value serves edge j of t1 against edge i of t0,
 * since exchanging the two pairs of arguments is an even permutation. */
static int cross(pair *pr, int i, int j)
{
    if (pr->cross[i][j] == 2) {
        const triangle *a = &pr->t[0], *b = &pr->t[1];
        pr->cross[i][j] = (signed char)vebs__orient3d(a->v[i], a->v[(i + 1) % 3], b->v[j], b->v[(j + 1) % 3]);
    }
    return pr->cross[i][j];
}

/* Edge `edge` of triangle `k` of the pair against the other triangle (see the comment at the top). */
static int edge_triangle(pair *pr, int k, int edge)
{
    const triangle *s = &pr->t[k];
    triangle *t = &pr->t[1 - k];
    int sp = pr->side[k][edge], sq = pr->side[k][(edge + 1) % 3];
    if (sign_product(sp, sq) > 0)
        return 0;
    const double *p = s->v[edge], *q = s->v[(edge + 1) % 3];
    if (sp == 0 && sq == 0) {
        int axis = projection_axis(t);
        if (axis >= 0)
            return segment_triangle_2d(p, q, t, axis);
        for (int m = 0; m < 3; m++)
            if ((k == 0 ? cross(pr, edge, m) : cross(pr, m, edge)) != 0)
                return 0;
        return segment_triangle_2d(p, q, t, 0) && segment_triangle_2d(p, q, t, 1) &&
               segment_triangle_2d(p, q, t, 2);
    }
    int seen_positive = 0, seen_negative = 0;
    for (int m = 0; m < 3; m++) {
        int v = k == 0 ? cross(pr, edge, m) : cross(pr, m, edge);
        seen_positive |= v > 0;
        seen_negative |= v < 0;
        if (seen_positive && seen_negative)
            return 0;
    }
    return 1;
}

/* Both triangles cross the other's plane strictly (six nonzero side signs, neither triple all
 * alike): then T0 meets plane(T1) in a segment S0 = [X2, X3], X_k on the edge p1 p_k from the corner
 * p1 alone on its side, T1 meets plane(T0) in S1 = [Y2, Y3], Y_k on q1 q_k likewise, both lie on the
 * line L where the planes meet, and T0 n T1 = S0 n S1. Rotate each triangle's corners (which keeps
 * its orientation) so that p1 and q1 come first, and exchange q2, q3 when p1 is on the negative side
 * of T1, p2, p3 when q1 is on the negative side of T0 (an exchange flips a plane's orientation, not
 * the lone corner's side of the other plane): now both lone corners are on the positive sides. The
 * plane through p1, p2, q1 contains X2 and crosses L there alone, and Y2 = q1 + t (q2 - q1) with
 * 0 < t < 1 (q1, q2 strictly on two sides of plane(T0)), so orient3d(p1, p2, q1, Y2) = t orient3d(p1,
 * p2, q1, q2): its sign places Y2 against X2 along L; likewise orient3d(p1, p3, q3, q1) places Y3 =
 * q3 + s (q1 - q3) against X3. In this orientation the segments meet (closed: a zero is a touch) iff
 * orient3d(p1, p2, q1, q2) <= 0 and orient3d(p1, p3, q3, q1) <= 0 (Guigue and Devillers, "Fast and
 * robust triangle-triangle overlap test using orientation predicates", 2003): two predicates instead
 * of up to nine edge crossings. */
static int crossing_planes(const pair *pr)
{
    const signed char *sp = pr->side[0], *sq = pr->side[1];
    int i = sp[0] != sp[1] ? (sp[0] != sp[2] ? 0 : 1) : 2; /* the lone corner of each */
    int j = sq[0] != sq[1] ? (sq[0] != sq[2] ? 0 : 1) : 2;
    const double *p1 = pr->t[0].v[i], *p2 = pr->t[0].v[(i + 1) % 3], *p3 = pr->t[0].v[(i + 2) % 3];
    const double *q1 = pr->t[1].v[j], *q2 = pr->t[1].v[(j + 1) % 3], *q3 = pr->t[1].v[(j + 2) % 3];
    if (sp[i] < 0) {
        const double *t = q2;
        q2 = q3, q3 = t;
    }
    if (sq[j] < 0) {
        const double *t = p2;
        p2 = p3, p3 = t;
    }
    return vebs__orient3d(p1, p2, q1, q2) <= 0 && vebs__orient3d(p1, p3, q3, q1) <= 0;
}

static int all_strictly_one_side(const signed char *s)
{
    return (s[0] > 0 && s[1] > 0 && s[2] > 0) || (s[0] < 0 && s[1] < 0 && s[2] < 0);
}

int vebs__tri_tri_planes(const double *a, const double *b, const double *c, const vebs__plane *abc, const double *d,
                         const double *e, const double *f, const vebs__plane *def)
{
    pair pr = {{{{a, b, c}, -2}, {{d, e, f}, -2}}, {{0}}, {{2, 2, 2}, {2, 2, 2}, {2, 2, 2}}};
    vebs__orient3d_plane_signs(a, b, c, abc, pr.t[1].v, 3, pr.side[1]);
    if (all_strictly_one_side(pr.side[1]))
        return 0;
    vebs__orient3d_plane_signs(d, e, f, def, pr.t[0].v, 3, pr.side[0]);
    if (all_strictly_one_side(pr.side[0]))
        return 0;
    if (pr.side[0][0] * pr.side[0][1] * pr.side[0][2] * pr.side[1][0] * pr.side[1][1] * pr.side[1][2] != 0)
        return crossing_planes(&pr);
    for (int k = 0; k < 2; k++)
        for (int edge = 0; edge < 3; edge++)
            if (edge_triangle(&pr, k, edge))
                return 1;
    return 0;
}

int vebs__tri_tri(const double *a, const double *b, const double *c, const double *d, const double *e,
                  const double *f)
{
    vebs__plane abc, def;
    vebs__plane_of(a, b, c, &abc);
    vebs__plane_of(d, e, f, &def);
    return vebs__tri_tri_planes(a, b, c, &abc, d, e, f, &def);
}
