/* Exact orientation predicates: a floating-point filter with a proven error bound, and an exact
 * fallback in expansion arithmetic (a number held as a sum of doubles that do not overlap bitwise).
 *
 * Requires IEEE 754 binary64 with round-to-nearest-even and no contraction of a * b + c into fused
 * multiply-adds (the build is strict ISO C11, where GCC does not contract). u = 2^-53 below.
 *
 * Range: a nonzero coordinate x has 2^-280 <= |x| <= 2^300, so its lowest bit is at least 2^-332.
 * Every nonzero quantity formed below (a difference, a product of up to three factors, a split half,
 * a rounding error) is then an integer multiple of 2^-996 and at most about 2^905 in magnitude: no
 * operation underflows into the subnormal range or overflows, which is what the error bounds of the
 * filters and the exactness of two-sum and two-product rely on. */
#include "geometry/predicates.h"

#include <math.h>

#define U VEBS__PREDICATE_U
/* Veltkamp's splitter 2^27 + 1: splits a double into two halves of at most 26 significant bits. */
#define SPLITTER 134217729.0

/* s + e = a + b exactly, |e| <= ulp(s) / 2 (Knuth's two-sum; no branch on magnitudes). */
static inline void two_sum(double a, double b, double *s, double *e)
{
    double x = a + b;
    double bv = x - a;
    double av = x - bv;
    *s = x;
    *e = (a - av) + (b - bv);
}

/* hi + lo = a with hi and lo of at most 26 significant bits each (Veltkamp). Valid for |a| < 2^996. */
static inline void split(double a, double *hi, double *lo)
{
    double c = SPLITTER * a;
    double h = c - (c - a);
    *hi = h;
    *lo = a - h;
}

/* p + e = a * b exactly (Dekker): the halves' products are exact, so the error of the rounded product
 * is recovered term by term. Exact when the product's lowest bit is representable, which holds
 * in the coordinate range above. */
static inline void two_product(double a, double b, double *p, double *e)
{
    double x = a * b, ah, al, bh, bl;
    split(a, &ah, &al);
    split(b, &bh, &bl);
    *p = x;
    *e = al * bl - (((x - ah * bh) - al * bh) - ah * bl);
}

/* Adds b to the expansion h[0..n) (nonoverlapping, increasing magnitude, no zeros) in place and
 * returns the new length. Each two-sum keeps the running sum exact and emits a component smaller
 * than everything that follows (Shewchuk's Grow-Expansion with zero elimination), so the result is
 * again nonoverlapping and increasing. h must have room for n + 1 values. */
static int grow(double *h, int n, double b)
{
    double q = b;
    int k = 0;
    for (int i = 0; i < n; i++) {
        double e;
        two_sum(q, h[i], &q, &e);
        if (e != 0.0)
            h[k++] = e;
    }
    if (q != 0.0)
        h[k++] = q;
    return k;
}

/* The sign of a nonoverlapping expansion is the sign of its largest component: everything below it
 * adds up to less than its lowest bit. */
static int expansion_sign(const double *h, int n) { return n == 0 ? 0 : h[n - 1] > 0 ? 1 : -1; }

/* Adds sign * x * y exactly (2 components) to the expansion. */
static int add_product2(double *h, int n, double sign, double x, double y)
{
    double p, e;
    two_product(x, y, &p, &e);
    n = grow(h, n, sign * e);
    return grow(h, n, sign * p);
}

/* Adds sign * x * y * z exactly: x * y = p + e, then p * z and e * z each split exactly in two. */
static int add_product3(double *h, int n, double sign, double x, double y, double z)
{
    double p, e, p1, e1, p2, e2;
    two_product(x, y, &p, &e);
    two_product(e, z, &p2, &e2);
    two_product(p, z, &p1, &e1);
    n = grow(h, n, sign * e2);
    n = grow(h, n, sign * p2);
    n = grow(h, n, sign * e1);
    return grow(h, n, sign * p1);
}

/* Adds sign * det[p; q; r] = sign * p . (q x r), its six signed monomials, exactly. */
static int add_det3(double *h, int n, double sign, const double *p, const double *q, const double *r)
{
    n = add_product3(h, n, sign, p[0], q[1], r[2]);
    n = add_product3(h, n, -sign, p[0], q[2], r[1]);
    n = add_product3(h, n, -sign, p[1], q[0], r[2]);
    n = add_product3(h, n, sign, p[1], q[2], r[0]);
    n = add_product3(h, n, sign, p[2], q[0], r[1]);
    n = add_product3(h, n, -sign, p[2], q[1], r[0]);
    return n;
}

/* Filter: with differences, products and sums each rounded once (relative error u), the computed
 * determinant d~ = (bx-ax)(cy-ay) - (by-ay)(cx-ax) differs from the exact one by at most
 * gamma_4 * P, P = |bx-ax||cy-ay| + |by-ay||cx-ax| (gamma_k = k u / (1 - k u)); the computed permanent
 * underestimates P by a factor (1 - gamma_4) at most, so |d~ - d| < 5 u P~, and when |d~|
 * exceeds that bound d has the sign of d~. Otherwise the exact stage expands the determinant into
 * its six monomials of the input coordinates
 *   bx cy - bx ay - ax cy - by cx + ax by + ay cx
 * (the ax ay terms cancel) and sums them exactly. */
int vebs__orient2d(double ax, double ay, double bx, double by, double cx, double cy)
{
    double l = (bx - ax) * (cy - ay), r = (by - ay) * (cx - ax);
    double det = l - r;
    double bound = 5.0 * U * (fabs(l) + fabs(r));
    if (det > bound)
        return 1;
    if (det < -bound)
        return -1;
    if ((ax == bx && ay == by) || (ax == cx && ay == cy) || (bx == cx && by == cy))
        return 0;
    double h[13];
    int n = 0;
    n = add_product2(h, n, 1.0, bx, cy);
    n = add_product2(h, n, -1.0, bx, ay);
    n = add_product2(h, n, -1.0, ax, cy);
    n = add_product2(h, n, -1.0, by, cx);
    n = add_product2(h, n, 1.0, ax, by);
    n = add_product2(h, n, 1.0, ay, cx);
    return expansion_sign(h, n);
}

static int same_point(const double *p, const double *q) { return p[0] == q[0] && p[1] == q[1] && p[2] == q[2]; }

/* Exact stage of orient3d: expanding the 4x4 determinant with a column of ones along that column,
 *   det[b - a; c - a; d - a] = det[b; c; d] - det[a; c; d] + det[a; b; d] - det[a; b; c],
 * 24 monomials of degree three in the input coordinates, each split exactly into four doubles.
 * Two equal points make it 0 at once (meshes are full of coincident distinct vertices: seams, layers). */
int vebs__orient3d_exact(const double *a, const double *b, const double *c, const double *d)
{
    if (same_point(a, b) || same_point(a, c) || same_point(a, d) || same_point(b, c) || same_point(b, d) ||
        same_point(c, d))
        return 0;
    double h[97];
    int n = 0;
    n = add_det3(h, n, 1.0, b, c, d);
    n = add_det3(h, n, -1.0, a, c, d);
    n = add_det3(h, n, 1.0, a, b, d);
    n = add_det3(h, n, -1.0, a, b, c);
    return expansion_sign(h, n);
}

/* The cross product n = u x v of u = b - a, v = c - a, and m = the magnitudes of its two products per
 * component, |uy vz| + |uz vy| etc., which the filter's permanent needs. */
void vebs__plane_of(const double *a, const double *b, const double *c, vebs__plane *plane)
{
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    double p1 = uy * vz, p2 = uz * vy, p3 = uz * vx, p4 = ux * vz, p5 = ux * vy, p6 = uy * vx;
    double *n = plane->n, *m = plane->m;
    n[0] = p1 - p2, n[1] = p3 - p4, n[2] = p5 - p6;
    m[0] = fabs(p1) + fabs(p2), m[1] = fabs(p3) + fabs(p4), m[2] = fabs(p5) + fabs(p6);
}

int vebs__orient3d(const double *a, const double *b, const double *c, const double *d)
{
    vebs__plane plane;
    vebs__plane_of(a, b, c, &plane);
    int sign = vebs__orient3d_filter(a, &plane, d);
    return sign != 0 ? sign : vebs__orient3d_exact(a, b, c, d);
}

void vebs__orient3d_plane(const double *a, const double *b, const double *c, const double *const *points,
                          int count, signed char *signs)
{
    vebs__plane plane;
    vebs__plane_of(a, b, c, &plane);
    vebs__orient3d_plane_signs(a, b, c, &plane, points, count, signs);
}
