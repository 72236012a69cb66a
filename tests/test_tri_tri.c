/* Exact predicates and the exact triangle-triangle test, against an independent exact reference on
 * integer coordinates (exactly representable as doubles, scaled by powers of two):
 * - orient2d / orient3d against 128-bit integer determinants, on near-degenerate inputs where plain
 *   double evaluation gets the sign wrong;
 * - triangle pairs against "the origin lies in the convex hull of the nine differences a_i - b_j"
 *   (the triangles meet iff their Minkowski difference contains 0), decided by Caratheodory's theorem
 *   (0 is in the hull iff it is in a point, segment, triangle or tetrahedron of those points), a
 *   different algorithm from the library's edge-against-triangle reduction;
 * - analytic cases: touching at a corner, along an edge, edge on face, vertex on face, coplanar
 *   overlapping and disjoint, exact duplicates, degenerate triangles, and symmetry. */
#include "common.h"

#include "geometry/predicates.h"
#include "geometry/tri_tri.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

__extension__ typedef __int128 i128;

/* ------------------------------------------------------------------------------------------------ */
/* Integer reference                                                                                 */
/* ------------------------------------------------------------------------------------------------ */

typedef struct {
    int64_t x, y, z;
} ipoint;

static int sign128(i128 v) { return (v > 0) - (v < 0); }

static ipoint isub(ipoint a, ipoint b) { return (ipoint){a.x - b.x, a.y - b.y, a.z - b.z}; }

/* Cross product in 128 bits (inputs below 2^40). */
typedef struct {
    i128 x, y, z;
} iwide;

static iwide icross(ipoint a, ipoint b)
{
    return (iwide){(i128)a.y * b.z - (i128)a.z * b.y, (i128)a.z * b.x - (i128)a.x * b.z,
                   (i128)a.x * b.y - (i128)a.y * b.x};
}

static i128 idot_w(iwide a, ipoint b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

/* det[b - a; c - a; d - a] exactly (coordinates below 2^39 in magnitude). */
static int iorient3d(ipoint a, ipoint b, ipoint c, ipoint d)
{
    return sign128(idot_w(icross(isub(b, a), isub(c, a)), isub(d, a)));
}

static int iorient2d(int64_t ax, int64_t ay, int64_t bx, int64_t by, int64_t cx, int64_t cy)
{
    return sign128((i128)(bx - ax) * (cy - ay) - (i128)(by - ay) * (cx - ax));
}

static int izero(ipoint p) { return p.x == 0 && p.y == 0 && p.z == 0; }
static int iequal(ipoint p, ipoint q) { return p.x == q.x && p.y == q.y && p.z == q.z; }
static int iwide_zero(iwide w) { return w.x == 0 && w.y == 0 && w.z == 0; }

/* Sign of n . ((q - p) x (x - p)) in 128 bits: for inputs below 2^29 the cross products stay below
 * 2^61 and the sum of products below 2^124. */
static int side_in_plane(iwide n, ipoint p, ipoint q, ipoint x)
{
    iwide c = icross(isub(q, p), isub(x, p));
    return sign128(n.x * c.x + n.y * c.y + n.z * c.z);
}

/* Is the origin in conv(P)? Caratheodory: then it is in the hull of an affinely independent subset of
 * at most four points of P, so check all points, segments, triangles and tetrahedra. */
static int origin_in_hull(const ipoint *p, int n)
{
    const ipoint o = {0, 0, 0};
    for (int i = 0; i < n; i++)
        if (izero(p[i]))
            return 1;
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++) {
            if (iequal(p[i], p[j]))
                continue;
            iwide c = icross(p[i], p[j]);
            i128 dot = (i128)p[i].x * p[j].x + (i128)p[i].y * p[j].y + (i128)p[i].z * p[j].z;
            if (iwide_zero(c) && dot <= 0)
                return 1;
        }
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            for (int k = j + 1; k < n; k++) {
                iwide nrm = icross(isub(p[j], p[i]), isub(p[k], p[i]));
                if (iwide_zero(nrm) || iorient3d(p[i], p[j], p[k], o) != 0)
                    continue;
                if (side_in_plane(nrm, p[i], p[j], o) >= 0 && side_in_plane(nrm, p[j], p[k], o) >= 0 &&
                    side_in_plane(nrm, p[k], p[i], o) >= 0)
                    return 1;
            }
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            for (int k = j + 1; k < n; k++)
                for (int l = k + 1; l < n; l++) {
                    int s = iorient3d(p[i], p[j], p[k], p[l]);
                    if (s == 0)
                        continue;
                    int s0 = iorient3d(o, p[j], p[k], p[l]), s1 = iorient3d(p[i], o, p[k], p[l]);
                    int s2 = iorient3d(p[i], p[j], o, p[l]), s3 = iorient3d(p[i], p[j], p[k], o);
                    if (s0 * s >= 0 && s1 * s >= 0 && s2 * s >= 0 && s3 * s >= 0)
                        return 1;
                }
    return 0;
}

/* Reference: closed triangles a and b meet iff 0 is in the hull of {a_i - b_j}. */
static int reference_meet(const ipoint *a, const ipoint *b)
{
    ipoint d[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            d[3 * i + j] = isub(a[i], b[j]);
    return origin_in_hull(d, 9);
}

/* The library's answer on the same points as doubles scaled by `scale` (a power of two: exact). */
static int library_meet(const ipoint *a, const ipoint *b, double scale)
{
    double p[6][3];
    for (int i = 0; i < 3; i++) {
        p[i][0] = (double)a[i].x * scale, p[i][1] = (double)a[i].y * scale, p[i][2] = (double)a[i].z * scale;
        p[3 + i][0] = (double)b[i].x * scale, p[3 + i][1] = (double)b[i].y * scale,
        p[3 + i][2] = (double)b[i].z * scale;
    }
    return vebs__tri_tri(p[0], p[1], p[2], p[3], p[4], p[5]);
}

static int64_t rand_int(uint64_t *s, int64_t lo, int64_t hi)
{
    return lo + (int64_t)(test_rand_u64(s) % (uint64_t)(hi - lo + 1));
}

static ipoint rand_point(uint64_t *s, int64_t range)
{
    return (ipoint){rand_int(s, -range, range), rand_int(s, -range, range), rand_int(s, -range, range)};
}

/* ------------------------------------------------------------------------------------------------ */
/* Predicates                                                                                        */
/* ------------------------------------------------------------------------------------------------ */

static void to_double(ipoint p, double scale, double *out)
{
    out[0] = (double)p.x * scale, out[1] = (double)p.y * scale, out[2] = (double)p.z * scale;
}

static void test_orient_signs(void **state)
{
    (void)state;
    double o[3] = {0, 0, 0}, x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 1};
    assert_int_equal(vebs__orient3d(o, x, y, z), 1); /* z is on the side of (x - o) x (y - o) */
    assert_int_equal(vebs__orient3d(o, y, x, z), -1);
    assert_int_equal(vebs__orient3d(o, x, y, (double[3]){0.25, 0.5, 0}), 0);
    assert_int_equal(vebs__orient2d(0, 0, 1, 0, 0, 1), 1);
    assert_int_equal(vebs__orient2d(0, 0, 0, 1, 1, 0), -1);
    assert_int_equal(vebs__orient2d(0, 0, 1, 1, 3, 3), 0);
    assert_int_equal(vebs__orient2d(0, 0, 0, 0, 3, 3), 0);
}

/* The lattice point nearest to a + s (b - a) + t (c - a). */
static ipoint near_combination(ipoint a, ipoint b, ipoint c, double s, double t)
{
    return (ipoint){a.x + llround(s * (double)(b.x - a.x) + t * (double)(c.x - a.x)),
                    a.y + llround(s * (double)(b.y - a.y) + t * (double)(c.y - a.y)),
                    a.z + llround(s * (double)(b.z - a.z) + t * (double)(c.z - a.z))};
}

/* orient3d on nearly degenerate quadruples: d rounded from a point of the plane of a, b, c, or all four
 * rounded from points of one line. In the second case |det| is about 2^-80 of the permanent, far
 * below the rounding error of a plain double evaluation. Scaled by powers of two up to the ends of
 * the supported range. */
static void test_orient3d_near_degenerate(void **state)
{
    (void)state;
    uint64_t seed = 11;
    int wrong_naive = 0, zeros = 0, uncertain = 0;
    const double scales[3] = {0x1p-20, 0x1p260, 0x1p-240};
    const int64_t R = (int64_t)1 << 38;
    for (int trial = 0; trial < 40000; trial++) {
        ipoint a = rand_point(&seed, R / 2), b = rand_point(&seed, R / 2), c, d;
        double s = test_rand_uniform(&seed) * 2 - 0.5, t = test_rand_uniform(&seed) * 2 - 0.5;
        if (trial % 2 == 0) {
            c = rand_point(&seed, R / 2);
            d = near_combination(a, b, c, s, t);
        } else {
            c = near_combination(a, b, a, s, 0);
            d = near_combination(a, b, a, t, 0);
        }
        if (llabs(c.x) >= R || llabs(c.y) >= R || llabs(c.z) >= R || llabs(d.x) >= R || llabs(d.y) >= R ||
            llabs(d.z) >= R)
            continue;
        int want = iorient3d(a, b, c, d);
        zeros += want == 0;
        double scale = scales[trial % 3];
        double pa[3], pb[3], pc[3], pd[3];
        to_double(a, scale, pa), to_double(b, scale, pb), to_double(c, scale, pc), to_double(d, scale, pd);
        assert_int_equal(vebs__orient3d(pa, pb, pc, pd), want);
        /* the same determinant read with the arguments permuted: an odd permutation flips the sign */
        assert_int_equal(vebs__orient3d(pb, pa, pc, pd), -want);
        assert_int_equal(vebs__orient3d(pd, pa, pb, pc), -want);
        const double *pts[1] = {pd};
        signed char sign;
        vebs__orient3d_plane(pa, pb, pc, pts, 1, &sign);
        assert_int_equal(sign, want);
        /* the filter alone: the exact sign or 0 (uncertain), never the opposite; the exact stage alone */
        vebs__plane plane;
        vebs__plane_of(pa, pb, pc, &plane);
        int filtered = vebs__orient3d_filter(pa, &plane, pd);
        assert_true(filtered == want || filtered == 0);
        uncertain += filtered == 0;
        assert_int_equal(vebs__orient3d_exact(pa, pb, pc, pd), want);
        double ux = pb[0] - pa[0], uy = pb[1] - pa[1], uz = pb[2] - pa[2], vx = pc[0] - pa[0], vy = pc[1] - pa[1],
               vz = pc[2] - pa[2], wx = pd[0] - pa[0], wy = pd[1] - pa[1], wz = pd[2] - pa[2];
        double naive = ux * (vy * wz - vz * wy) + uy * (vz * wx - vx * wz) + uz * (vx * wy - vy * wx);
        wrong_naive += (naive > 0) - (naive < 0) != want;
    }
    print_message("orient3d: %d near-degenerate cases where plain doubles get the sign wrong, %d exact zeros, "
                  "%d left uncertain by the filter\n",
                  wrong_naive, zeros, uncertain);
    assert_true(wrong_naive > 1000); /* the cases exercise the exact stage */
    assert_true(uncertain > zeros); /* and the exact stage decides nonzero signs too */
}

/* orient2d at the resolution of doubles: points 0.5 + i 2^-53 (Shewchuk's classic stress pattern,
 * the line through (12, 12) and (24, 24)); each is an integer times 2^-53, so the reference is exact
 * in 128 bits. */
static void test_orient2d_ulp_grid(void **state)
{
    (void)state;
    int wrong_naive = 0;
    const int64_t base = (int64_t)1 << 52, big1 = (int64_t)12 << 53, big2 = (int64_t)24 << 53;
    for (int i = 0; i < 256; i++)
        for (int j = 0; j < 256; j++) {
            int64_t px = base + i, py = base + j;
            int want = iorient2d(px, py, big1, big1, big2, big2);
            double x = (double)px * 0x1p-53, y = (double)py * 0x1p-53;
            assert_int_equal(vebs__orient2d(x, y, 12, 12, 24, 24), want);
            assert_int_equal(vebs__orient2d(12, 12, x, y, 24, 24), -want);
            double naive = (12 - x) * (24 - y) - (12 - y) * (24 - x);
            wrong_naive += (naive > 0) - (naive < 0) != want;
        }
    print_message("orient2d: %d of 65536 grid points where plain doubles get the sign wrong\n", wrong_naive);
    assert_true(wrong_naive > 0);
}

/* ------------------------------------------------------------------------------------------------ */
/* Triangle pairs                                                                                    */
/* ------------------------------------------------------------------------------------------------ */

/* All 6 x 6 corner orders and both argument orders give the same answer. */
static void check_symmetric(const ipoint *a, const ipoint *b, double scale, int want)
{
    static const int perm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            ipoint pa[3] = {a[perm[i][0]], a[perm[i][1]], a[perm[i][2]]};
            ipoint pb[3] = {b[perm[j][0]], b[perm[j][1]], b[perm[j][2]]};
            assert_int_equal(library_meet(pa, pb, scale), want);
            assert_int_equal(library_meet(pb, pa, scale), want);
        }
}

typedef struct {
    const char *name;
    ipoint a[3], b[3];
    int meet;
} analytic_case;

static void test_analytic(void **state)
{
    (void)state;
    static const analytic_case cases[] = {
        {"crossing through the interior", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 1, -1}, {1, 1, 1}, {2, 2, 1}}, 1},
        {"disjoint, parallel planes", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{0, 0, 1}, {4, 0, 1}, {0, 4, 1}}, 0},
        {"separated in one plane", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{3, 3, 0}, {7, 3, 0}, {3, 7, 0}}, 0},
        {"touching at a corner", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{4, 0, 0}, {6, 0, 3}, {6, 3, 0}}, 1},
        {"corner on an edge, other plane", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{2, 0, 0}, {2, -3, 3}, {2, -3, -3}}, 1},
        {"vertex on the face", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 1, 0}, {1, 1, 3}, {2, 3, 3}}, 1},
        {"vertex just above the face", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 1, 1}, {1, 1, 3}, {2, 3, 3}}, 0},
        {"edge on the face", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 1, 0}, {2, 1, 0}, {1, 1, 5}}, 1},
        {"edge crossing an edge", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{2, -1, 0}, {2, 1, 0}, {2, 0, 5}}, 1},
        {"coplanar overlapping", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 1, 0}, {5, 1, 0}, {1, 5, 0}}, 1},
        {"coplanar, one inside the other", {{0, 0, 0}, {8, 0, 0}, {0, 8, 0}}, {{1, 1, 0}, {2, 1, 0}, {1, 2, 0}}, 1},
        {"coplanar, sharing an edge", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{4, 0, 0}, {0, 4, 0}, {4, 4, 0}}, 1},
        {"coplanar, corner on an edge", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{2, 2, 0}, {4, 4, 0}, {5, 2, 0}}, 1},
        {"coplanar, gap of one unit", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{3, 2, 0}, {7, 2, 0}, {7, 6, 0}}, 0},
        {"exact duplicate", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, 1},
        {"plane grazing an edge from outside", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{5, 0, 0}, {9, 0, 0}, {5, 0, 3}}, 0},
        {"segment through the face", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 1, -1}, {1, 1, 1}, {1, 1, 1}}, 1},
        {"segment beside the face", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{3, 3, -1}, {3, 3, 1}, {3, 3, 1}}, 0},
        {"segment in the plane, crossing", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{-1, 1, 0}, {5, 1, 0}, {2, 1, 0}}, 1},
        {"skew segments", {{0, 0, 0}, {4, 0, 0}, {2, 0, 0}}, {{1, -1, 1}, {1, 1, 1}, {1, 0, 1}}, 0},
        {"crossing segments", {{0, 0, 0}, {4, 0, 0}, {2, 0, 0}}, {{1, -1, 0}, {1, 1, 0}, {1, 0, 0}}, 1},
        {"collinear overlapping segments", {{0, 0, 0}, {4, 4, 4}, {1, 1, 1}}, {{3, 3, 3}, {6, 6, 6}, {5, 5, 5}}, 1},
        {"collinear disjoint segments", {{0, 0, 0}, {2, 2, 2}, {1, 1, 1}}, {{3, 3, 3}, {6, 6, 6}, {5, 5, 5}}, 0},
        {"point on a segment", {{0, 0, 0}, {4, 4, 4}, {2, 2, 2}}, {{3, 3, 3}, {3, 3, 3}, {3, 3, 3}}, 1},
        {"point off a segment", {{0, 0, 0}, {4, 4, 4}, {2, 2, 2}}, {{3, 3, 2}, {3, 3, 2}, {3, 3, 2}}, 0},
        {"point in the face", {{0, 0, 0}, {4, 0, 0}, {0, 4, 0}}, {{1, 2, 0}, {1, 2, 0}, {1, 2, 0}}, 1},
        {"equal points", {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}, {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}, 1},
        {"segment in the plane of a line, off it", {{0, 0, 0}, {4, 0, 0}, {2, 0, 0}}, {{0, 1, 0}, {4, 1, 0}, {4, 1, 0}}, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const analytic_case *c = &cases[i];
        if (reference_meet(c->a, c->b) != c->meet)
            fail_msg("the reference disagrees with the analytic answer for '%s'", c->name);
        if (library_meet(c->a, c->b, 1.0) != c->meet)
            fail_msg("'%s': expected %s", c->name, c->meet ? "contact" : "no contact");
        check_symmetric(c->a, c->b, 0x1p-3, c->meet);
    }
}

/* Random pairs on a tiny lattice: coincident corners, shared edges, coplanar and degenerate triangles
 * are everywhere. */
static void test_small_lattice(void **state)
{
    (void)state;
    uint64_t seed = 5;
    int meet = 0, degenerate = 0;
    for (int trial = 0; trial < 60000; trial++) {
        ipoint a[3], b[3];
        for (int k = 0; k < 3; k++) {
            a[k] = (ipoint){rand_int(&seed, 0, 3), rand_int(&seed, 0, 3), rand_int(&seed, 0, 3)};
            b[k] = (ipoint){rand_int(&seed, 0, 3), rand_int(&seed, 0, 3), rand_int(&seed, 0, 3)};
        }
        if (trial % 3 == 0) /* all in the plane z = 1: the coplanar case */
            for (int k = 0; k < 3; k++)
                a[k].z = b[k].z = 1;
        int want = reference_meet(a, b);
        meet += want;
        degenerate += iwide_zero(icross(isub(a[1], a[0]), isub(a[2], a[0])));
        assert_int_equal(library_meet(a, b, 0.25), want);
        assert_int_equal(library_meet(b, a, 0.25), want);
    }
    print_message("small lattice: 60000 pairs, %d meet, %d with a degenerate first triangle\n", meet, degenerate);
    assert_true(meet > 10000 && meet < 50000);
    assert_true(degenerate > 1000);
}

/* The second triangle built near the first one's plane: its corners are lattice points rounded from
 * points of the plane (so within a unit of it, on a scale of 2^20), or moved to touch the first
 * triangle's edges and corners; then coplanar cases, touching cases and misses by one unit in 2^20
 * are all common. */
static void test_near_coplanar(void **state)
{
    (void)state;
    uint64_t seed = 99;
    int meet = 0, exact_plane = 0;
    const int64_t R = (int64_t)1 << 20;
    for (int trial = 0; trial < 30000; trial++) {
        ipoint a[3] = {rand_point(&seed, R), rand_point(&seed, R), rand_point(&seed, R)}, b[3];
        for (int k = 0; k < 3; k++) {
            double s = test_rand_uniform(&seed) * 1.4 - 0.2, t = test_rand_uniform(&seed) * 1.4 - 0.2;
            int mode = (int)(test_rand_u64(&seed) % 4);
            if (mode == 0) { /* on an edge line of a, exactly when the edge is short enough to divide */
                int64_t m = rand_int(&seed, 0, 4);
                int e = (int)(test_rand_u64(&seed) % 3);
                ipoint p = a[e], q = a[(e + 1) % 3];
                if ((q.x - p.x) % 4 == 0 && (q.y - p.y) % 4 == 0 && (q.z - p.z) % 4 == 0)
                    b[k] = (ipoint){p.x + m * (q.x - p.x) / 4, p.y + m * (q.y - p.y) / 4, p.z + m * (q.z - p.z) / 4};
                else
                    b[k] = m < 2 ? p : q;
                continue;
            }
            b[k] = near_combination(a[0], a[1], a[2], s, t);
            if (mode == 1)
                b[k].z += rand_int(&seed, -1, 1);
        }
        if (trial % 5 == 0) { /* exactly coplanar in z = 7 */
            for (int k = 0; k < 3; k++)
                a[k].z = b[k].z = 7;
        }
        exact_plane += iorient3d(a[0], a[1], a[2], b[0]) == 0 && iorient3d(a[0], a[1], a[2], b[1]) == 0 &&
                       iorient3d(a[0], a[1], a[2], b[2]) == 0;
        int want = reference_meet(a, b);
        meet += want;
        assert_int_equal(library_meet(a, b, 0x1p-20), want);
        assert_int_equal(library_meet(b, a, 0x1p-20), want);
    }
    print_message("near-coplanar: 30000 pairs, %d meet, %d exactly coplanar\n", meet, exact_plane);
    assert_true(meet > 3000 && meet < 27000);
    assert_true(exact_plane > 3000);
}

/* Slivers: triangles whose corners are lattice points rounded from points of one line, crossing
 * each other near that line. Their orientations are tiny against the permanents, so the exact stage
 * decides most of them. */
static void test_slivers(void **state)
{
    (void)state;
    uint64_t seed = 17;
    int meet = 0;
    const int64_t R = (int64_t)1 << 20;
    for (int trial = 0; trial < 20000; trial++) {
        ipoint p = rand_point(&seed, R), q = rand_point(&seed, R), a[3], b[3];
        for (int k = 0; k < 3; k++) {
            a[k] = near_combination(p, q, p, test_rand_uniform(&seed), 0);
            b[k] = near_combination(p, q, p, test_rand_uniform(&seed), 0);
            if (trial % 2)
                b[k].x += rand_int(&seed, -1, 1);
        }
        int want = reference_meet(a, b);
        meet += want;
        assert_int_equal(library_meet(a, b, 0x1p-20), want);
        assert_int_equal(library_meet(b, a, 0x1p-20), want);
    }
    print_message("slivers: 20000 pairs, %d meet\n", meet);
    assert_true(meet > 1000 && meet < 19000);
}

/* General random pairs: the common case, where the answer is decided by the filters. */
static void test_general_position(void **state)
{
    (void)state;
    uint64_t seed = 3;
    int meet = 0;
    for (int trial = 0; trial < 30000; trial++) {
        ipoint a[3], b[3];
        ipoint shift = rand_point(&seed, 1000);
        for (int k = 0; k < 3; k++) {
            a[k] = rand_point(&seed, 2000);
            b[k] = isub(rand_point(&seed, 2000), shift);
        }
        int want = reference_meet(a, b);
        meet += want;
        assert_int_equal(library_meet(a, b, 0x1p-10), want);
    }
    print_message("general position: 30000 pairs, %d meet\n", meet);
    assert_true(meet > 3000 && meet < 27000);
}

/* Pairs where each triangle crosses the other's plane strictly (all six corner orientations nonzero,
 * neither triple alike), on a small lattice and in general position: the case the library decides
 * with two orientations (Guigue and Devillers) instead of the edge crossings. On the lattice, edges of
 * the two triangles are often coplanar (an orientation of two edges is 0), so the two segments on
 * the planes' line often touch at an end. */
static void test_crossing_planes(void **state)
{
    (void)state;
    uint64_t seed = 23;
    int strict = 0, meet = 0, coplanar_edges = 0;
    for (int trial = 0; trial < 200000; trial++) {
        ipoint a[3], b[3];
        int64_t range = trial % 2 ? 4 : 2000;
        for (int k = 0; k < 3; k++) {
            a[k] = (ipoint){rand_int(&seed, 0, range), rand_int(&seed, 0, range), rand_int(&seed, 0, range)};
            b[k] = (ipoint){rand_int(&seed, 0, range), rand_int(&seed, 0, range), rand_int(&seed, 0, range)};
        }
        int sa[3], sb[3], crossing = 1;
        for (int k = 0; k < 3; k++) {
            sa[k] = iorient3d(b[0], b[1], b[2], a[k]);
            sb[k] = iorient3d(a[0], a[1], a[2], b[k]);
            crossing &= sa[k] != 0 && sb[k] != 0;
        }
        crossing &= !(sa[0] == sa[1] && sa[1] == sa[2]) && !(sb[0] == sb[1] && sb[1] == sb[2]);
        if (!crossing)
            continue;
        strict++;
        int zero = 0;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                zero |= iorient3d(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3]) == 0;
        coplanar_edges += zero;
        int want = reference_meet(a, b);
        meet += want;
        assert_int_equal(library_meet(a, b, 0.25), want);
        assert_int_equal(library_meet(b, a, 0.25), want);
        check_symmetric(a, b, 0.25, want);
    }
    print_message("crossing planes: %d pairs, %d meet, %d with two coplanar edges\n", strict, meet, coplanar_edges);
    assert_true(strict > 20000);
    assert_true(meet > strict / 10 && meet < strict - strict / 10);
    assert_true(coplanar_edges > 1000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_orient_signs),
        cmocka_unit_test(test_orient3d_near_degenerate),
        cmocka_unit_test(test_orient2d_ulp_grid),
        cmocka_unit_test(test_analytic),
        cmocka_unit_test(test_small_lattice),
        cmocka_unit_test(test_near_coplanar),
        cmocka_unit_test(test_slivers),
        cmocka_unit_test(test_general_position),
        cmocka_unit_test(test_crossing_planes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
