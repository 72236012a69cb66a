/* Example-based rigging (lib/rig/rig.c) on a synthetic sheet: the per-triangle fit in both of its forms
 * against a direct solve of the n x n normal equations with frames, priors and stiffnesses computed
 * here; the rebuild against the solver fed with gradients computed here; the weight step against the
 * KKT conditions of its energy; the schedules (first and last round); zero rounds as the transfer;
 * exact reproduction of the examples when the weights are known; the tolerance; threads; cancellation;
 * allocation failures; parameters and every failure. The ICT head is in test_rig_ict.c. */
#include "common.h"

#include "rig/rig.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GRID_W 10
#define GRID_H 8
#define SHAPES 7
#define UNUSED_SHAPE 5 /* no example uses it */

/* ---- Fixture ---------------------------------------------------------------------------------- */

typedef struct {
    vebs_mesh *a0, *b0, *shapes[SHAPES];
    vebs_corr *corr;
    vebs_solver *solver;
    uint32_t nv, nt;
    uint32_t *triangles;
    double *pa0, *pb0, *pa[SHAPES];
} sheet;

/* A (GRID_W + 1) x (GRID_H + 1) grid with relief. */
static void grid_positions(double *p)
{
    for (uint32_t y = 0; y <= GRID_H; y++)
        for (uint32_t x = 0; x <= GRID_W; x++) {
            uint32_t v = y * (GRID_W + 1) + x;
            p[3 * v] = x, p[3 * v + 1] = y, p[3 * v + 2] = 0.2 * sin(0.7 * x + 1.3 * y);
        }
}

/* Shape i: a bump of compact support (exactly still beyond radius 2.5) moving its region along a
 * direction of its own; shape 6 also twists the whole sheet a little. */
static void shape_positions(const double *a0, uint32_t nv, uint32_t i, double *p)
{
    static const double centres[SHAPES][2] = {{2, 2}, {5, 3}, {8, 2}, {3, 6}, {7, 6}, {5, 5}, {1, 7}};
    static const double directions[SHAPES][3] = {{0, 0, 1},    {0.5, 0, 0.8}, {0, -0.6, 0.6}, {1, 0.2, 0},
                                                 {0, 0, -1},   {0.3, 0.3, 1}, {-0.4, 0.1, 0.7}};
    memcpy(p, a0, 3 * (size_t)nv * sizeof *p);
    for (uint32_t v = 0; v < nv; v++) {
        double dx = a0[3 * v] - centres[i][0], dy = a0[3 * v + 1] - centres[i][1];
        double d2 = (dx * dx + dy * dy) / (2.5 * 2.5);
        double bump = d2 < 1 ? (1 - d2) * (1 - d2) : 0;
        for (int c = 0; c < 3; c++)
            p[3 * v + c] += 0.8 * bump * directions[i][c];
        if (i == 6)
            p[3 * v + 2] += 0.05 * a0[3 * v] * (a0[3 * v + 1] - 4);
    }
}

static void sheet_init(sheet *s, int with_solver)
{
    memset(s, 0, sizeof *s);
    s->nv = (GRID_W + 1) * (GRID_H + 1);
    s->nt = 2 * GRID_W * GRID_H;
    s->pa0 = malloc(3 * (size_t)s->nv * sizeof(double));
    s->pb0 = malloc(3 * (size_t)s->nv * sizeof(double));
    s->triangles = malloc(3 * (size_t)s->nt * sizeof *s->triangles);
    assert_non_null(s->pa0), assert_non_null(s->pb0), assert_non_null(s->triangles);
    grid_positions(s->pa0);
    for (uint32_t y = 0, f = 0; y < GRID_H; y++)
        for (uint32_t x = 0; x < GRID_W; x++, f += 2) {
            uint32_t v = y * (GRID_W + 1) + x;
            uint32_t q[6] = {v, v + 1, v + GRID_W + 2, v, v + GRID_W + 2, v + GRID_W + 1};
            memcpy(s->triangles + 3 * f, q, sizeof q);
        }
    /* The target: other proportions and a bulge. */
    for (uint32_t v = 0; v < s->nv; v++) {
        const double *a = s->pa0 + 3 * v;
        double *b = s->pb0 + 3 * v;
        b[0] = 1.3 * a[0];
        b[1] = 0.9 * a[1] + 0.05 * a[0] * a[0];
        b[2] = a[2] + 0.4 * sin(0.4 * a[0]) * cos(0.3 * a[1]);
    }
    CHECK_OK(vebs_mesh_create(NULL, s->pa0, s->nv, 24, VEBS_TYPE_FLOAT64, s->triangles, s->nt, 12, &s->a0));
    CHECK_OK(vebs_mesh_with_positions(s->a0, s->pb0, s->nv, 24, VEBS_TYPE_FLOAT64, &s->b0));
    for (uint32_t i = 0; i < SHAPES; i++) {
        s->pa[i] = malloc(3 * (size_t)s->nv * sizeof(double));
        assert_non_null(s->pa[i]);
        shape_positions(s->pa0, s->nv, i, s->pa[i]);
        CHECK_OK(vebs_mesh_with_positions(s->a0, s->pa[i], s->nv, 24, VEBS_TYPE_FLOAT64, &s->shapes[i]));
    }
    if (with_solver) {
        CHECK_OK(vebs_corr_identity(NULL, s->a0, s->b0, &s->corr));
        CHECK_OK(vebs_solver_create(NULL, s->a0, s->b0, s->corr, &s->solver));
        CHECK_OK(vebs_solver_assemble(s->solver));
    }
}

static void sheet_free(sheet *s)
{
    vebs_solver_destroy(s->solver);
    vebs_corr_destroy(s->corr);
    for (uint32_t i = 0; i < SHAPES; i++) {
        vebs_mesh_destroy(s->shapes[i]);
        free(s->pa[i]);
    }
    vebs_mesh_destroy(s->a0);
    vebs_mesh_destroy(s->b0);
    free(s->pa0), free(s->pb0), free(s->triangles);
}

/* Weights of m examples: each uses 2 to 4 shapes (never UNUSED_SHAPE) with weights in [0.3, 1]. */
static void example_weights(uint64_t seed, uint32_t m, double *w)
{
    uint64_t rng = seed;
    memset(w, 0, (size_t)m * SHAPES * sizeof *w);
    for (uint32_t j = 0; j < m; j++) {
        uint32_t count = 2 + (uint32_t)(test_rand_u64(&rng) % 3);
        for (uint32_t k = 0; k < count;) {
            uint32_t i = (uint32_t)(test_rand_u64(&rng) % SHAPES);
            if (i == UNUSED_SHAPE || w[(size_t)j * SHAPES + i] != 0)
                continue;
            w[(size_t)j * SHAPES + i] = 0.3 + 0.7 * test_rand_uniform(&rng);
            k++;
        }
    }
}

/* Examples S_j = B0 + sum_i w_ji (A_i - A0) (the offset model), perturbed by `noise` so that they are
 * not exactly in the span. */
static vebs_mesh **make_examples(const sheet *s, const double *w, uint32_t m, double noise, double **positions)
{
    vebs_mesh **ex = malloc(m * sizeof *ex);
    *positions = malloc((size_t)m * 3 * s->nv * sizeof **positions);
    assert_non_null(ex), assert_non_null(*positions);
    uint64_t rng = 77;
    for (uint32_t j = 0; j < m; j++) {
        double *p = *positions + (size_t)j * 3 * s->nv;
        for (size_t k = 0; k < 3 * (size_t)s->nv; k++) {
            p[k] = s->pb0[k] + noise * (test_rand_uniform(&rng) - 0.5);
            for (uint32_t i = 0; i < SHAPES; i++)
                p[k] += w[(size_t)j * SHAPES + i] * (s->pa[i][k] - s->pa0[k]);
        }
        CHECK_OK(vebs_mesh_with_positions(s->b0, p, s->nv, 24, VEBS_TYPE_FLOAT64, &ex[j]));
    }
    return ex;
}

static void free_examples(vebs_mesh **ex, uint32_t m, double *positions)
{
    for (uint32_t j = 0; j < m; j++)
        vebs_mesh_destroy(ex[j]);
    free(ex);
    free(positions);
}

/* ---- Reference: frames, priors and the direct per-triangle solve, written independently --------- */

/* [v2 - v1, v3 - v1, unit normal] as columns, row-major. */
static void ref_frame(const double *p, const uint32_t *tri, double *m)
{
    double e1[3], e2[3], n[3];
    for (int c = 0; c < 3; c++) {
        e1[c] = p[3 * tri[1] + c] - p[3 * tri[0] + c];
        e2[c] = p[3 * tri[2] + c] - p[3 * tri[0] + c];
    }
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int r = 0; r < 3; r++) {
        m[3 * r] = e1[r];
        m[3 * r + 1] = e2[r];
        m[3 * r + 2] = n[r] / len;
    }
}

/* Solves the k x k system a x = b for `rhs` right-hand sides (b: k x rhs, row-major) by Gaussian
 * elimination with partial pivoting; a and b are overwritten, the solution is left in b. */
static void ref_solve(double *a, double *b, uint32_t k, uint32_t rhs)
{
    for (uint32_t col = 0; col < k; col++) {
        uint32_t pivot = col;
        for (uint32_t r = col + 1; r < k; r++)
            if (fabs(a[r * k + col]) > fabs(a[pivot * k + col]))
                pivot = r;
        for (uint32_t c = 0; c < k; c++) {
            double t = a[col * k + c];
            a[col * k + c] = a[pivot * k + c], a[pivot * k + c] = t;
        }
        for (uint32_t c = 0; c < rhs; c++) {
            double t = b[col * rhs + c];
            b[col * rhs + c] = b[pivot * rhs + c], b[pivot * rhs + c] = t;
        }
        assert_true(fabs(a[col * k + col]) > 1e-300);
        for (uint32_t r = col + 1; r < k; r++) {
            double f = a[r * k + col] / a[col * k + col];
            for (uint32_t c = col; c < k; c++)
                a[r * k + c] -= f * a[col * k + c];
            for (uint32_t c = 0; c < rhs; c++)
                b[r * rhs + c] -= f * b[col * rhs + c];
        }
    }
    for (uint32_t r = k; r-- > 0;) {
        for (uint32_t c = 0; c < rhs; c++) {
            double v = b[r * rhs + c];
            for (uint32_t q = r + 1; q < k; q++)
                v -= a[r * k + q] * b[q * rhs + c];
            b[r * rhs + c] = v / a[r * k + r];
        }
    }
}

static void ref_mul3(const double *a, const double *b, double *c)
{
    for (int r = 0; r < 3; r++)
        for (int q = 0; q < 3; q++)
            c[3 * r + q] = a[3 * r] * b[q] + a[3 * r + 1] * b[3 + q] + a[3 * r + 2] * b[6 + q];
}

static void ref_inverse3(const double *m, double *inv)
{
    double a[9], b[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(a, m, sizeof a);
    ref_solve(a, b, 3, 3);
    memcpy(inv, b, sizeof b);
}

/* The offsets D (SHAPES x 9 per triangle, at d + 9 * SHAPES * t) minimising, per triangle,
 * sum_j ||R_j - sum_i w_ji D_i||^2 + beta sum_i c_i ||D_i - P_i||^2 by the n x n normal equations. */
static void ref_offsets(const sheet *s, const double *examples, const double *w, uint32_t m, double beta,
                        double kappa, double theta, double *d)
{
    for (uint32_t t = 0; t < s->nt; t++) {
        const uint32_t *tri = s->triangles + 3 * t;
        double ma0[9], mb0[9], ia0[9], a[SHAPES * SHAPES], b[SHAPES * 9], p[SHAPES][9], c[SHAPES];
        ref_frame(s->pa0, tri, ma0);
        ref_frame(s->pb0, tri, mb0);
        ref_inverse3(ma0, ia0);
        for (uint32_t i = 0; i < SHAPES; i++) {
            double mai[9], g[9], gb[9], delta2 = 0;
            ref_frame(s->pa[i], tri, mai);
            ref_mul3(mai, ia0, g);
            ref_mul3(g, mb0, gb);
            for (int q = 0; q < 9; q++) {
                p[i][q] = gb[q] - mb0[q];
                delta2 += (mai[q] - ma0[q]) * (mai[q] - ma0[q]);
            }
            c[i] = pow((1 + sqrt(delta2)) / (kappa + sqrt(delta2)), theta);
        }
        for (uint32_t i = 0; i < SHAPES; i++) {
            for (uint32_t k = 0; k < SHAPES; k++) {
                double sum = i == k ? beta * c[i] : 0;
                for (uint32_t j = 0; j < m; j++)
                    sum += w[(size_t)j * SHAPES + i] * w[(size_t)j * SHAPES + k];
                a[i * SHAPES + k] = sum;
            }
            for (int q = 0; q < 9; q++)
                b[i * 9 + q] = beta * c[i] * p[i][q];
        }
        for (uint32_t j = 0; j < m; j++) {
            double mj[9];
            ref_frame(examples + (size_t)j * 3 * s->nv, tri, mj);
            for (uint32_t i = 0; i < SHAPES; i++)
                for (int q = 0; q < 9; q++)
                    b[i * 9 + q] += w[(size_t)j * SHAPES + i] * (mj[q] - mb0[q]);
        }
        ref_solve(a, b, SHAPES, 9);
        memcpy(d + 9 * SHAPES * (size_t)t, b, sizeof b);
    }
}

/* The solver's rebuild of shape i from offsets D: gradients (M(B0) + D_i) M(B0)^-1, source pose A_i. */
static void ref_rebuild(const sheet *s, const double *d, uint32_t i, double *out)
{
    double *g = malloc(9 * (size_t)s->nt * sizeof *g);
    assert_non_null(g);
    for (uint32_t t = 0; t < s->nt; t++) {
        double mb0[9], ib0[9], fitted[9];
        ref_frame(s->pb0, s->triangles + 3 * t, mb0);
        ref_inverse3(mb0, ib0);
        for (int q = 0; q < 9; q++)
            fitted[q] = mb0[q] + d[9 * SHAPES * (size_t)t + 9 * i + q];
        ref_mul3(fitted, ib0, g + 9 * (size_t)t);
    }
    CHECK_OK(vebs_solver_solve_gradients(s->solver, 1, g, s->nt, s->pa[i], s->nv, 0, 24, VEBS_TYPE_FLOAT64, NULL,
                                         out, s->nv, 0, 24, VEBS_TYPE_FLOAT64));
    free(g);
}

static vebs_rig *make_rig(const sheet *s, vebs_context *ctx, vebs_mesh **examples, uint32_t m, const double *w0)
{
    vebs_rig *rig = NULL;
    CHECK_OK(vebs_rig_create(ctx, s->solver, (const vebs_mesh *const *)s->shapes, SHAPES,
                             (const vebs_mesh *const *)examples, m, w0, (uint64_t)m * SHAPES, &rig));
    return rig;
}

static double max_abs_difference(const double *a, const double *b, size_t count)
{
    double worst = 0;
    for (size_t k = 0; k < count; k++)
        worst = fmax(worst, fabs(a[k] - b[k]));
    return worst;
}

/* ---- Tests ------------------------------------------------------------------------------------ */

/* The fit in its dual form (4 examples <= 6 used shapes) and its primal form (9 examples > 6 used
 * shapes), with the default and with other kappa and theta, equals the direct n x n solve. */
static void test_fit_matches_direct_solve(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    static const uint32_t counts[2] = {4, 9};
    static const int32_t forms[2] = {VEBS__RIG_DUAL, VEBS__RIG_PRIMAL};
    for (int f = 0; f < 2; f++)
        for (int variant = 0; variant < 2; variant++) {
            uint32_t m = counts[f];
            double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions = NULL;
            double *ref = malloc(9 * SHAPES * (size_t)s.nt * sizeof *ref);
            assert_non_null(w), assert_non_null(ref);
            example_weights(11 + f, m, w);
            vebs_mesh **ex = make_examples(&s, w, m, 0.05, &positions);
            vebs_rig *rig = make_rig(&s, NULL, ex, m, w);
            double kappa = variant ? 0.25 : 0.1, theta = variant ? 1.5 : 2, beta = variant ? 0.7 : 0.3;
            CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_KAPPA, kappa));
            CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_THETA, theta));
            /* Perturb the weights so that the fit does not see the examples' own. */
            for (size_t k = 0; k < (size_t)m * SHAPES; k++)
                if (w[k] != 0)
                    w[k] = fmin(1, w[k] * 1.1);
            vebs__rig_fit fit;
            CHECK_OK(vebs__rig_fit_frames(rig, w, beta, &fit));
            assert_int_equal(fit.form, forms[f]);
            assert_int_equal(fit.used_count, SHAPES - 1);
            ref_offsets(&s, positions, w, m, beta, kappa, theta, ref);
            double worst = 0, scale = 0;
            for (uint32_t t = 0; t < s.nt; t++)
                for (uint32_t i = 0; i < SHAPES; i++) {
                    double d[9];
                    vebs__rig_offset(rig, &fit, t, i, d);
                    worst = fmax(worst, max_abs_difference(d, ref + 9 * SHAPES * (size_t)t + 9 * i, 9));
                    for (int q = 0; q < 9; q++)
                        scale = fmax(scale, fabs(ref[9 * SHAPES * (size_t)t + 9 * i + q]));
                }
            assert_true(scale > 0.1);
            if (worst > 1e-11 * scale)
                fail_msg("form %d variant %d: offsets differ from the direct solve by %g (scale %g)", forms[f], variant,
                         worst, scale);
            vebs__rig_fit_free(rig, &fit);
            vebs_rig_destroy(rig);
            free_examples(ex, m, positions);
            free(w), free(ref);
        }
    sheet_free(&s);
}

/* Virtual edges across the sheet (host pairs): vertex v with the vertex two rows up and one column
 * on, for every third v that has one. */
static vebs_solver *sheet_vedge_solver(const sheet *s, uint32_t *edge_count)
{
    uint32_t pairs[2 * GRID_W * GRID_H], count = 0;
    for (uint32_t y = 0; y + 2 <= GRID_H; y++)
        for (uint32_t x = 0; x + 1 <= GRID_W; x++) {
            uint32_t v = y * (GRID_W + 1) + x;
            if (v % 3 == 0)
                pairs[2 * count] = v, pairs[2 * count++ + 1] = v + 2 * (GRID_W + 1) + 1;
        }
    vebs_vedges *ve = NULL;
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_vedges_from_pairs(NULL, s->b0, pairs, count, &ve));
    CHECK_OK(vebs_solver_create(NULL, s->a0, s->b0, s->corr, &solver));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    CHECK_OK(vebs_solver_assemble(solver));
    vebs_vedges_destroy(ve);
    *edge_count = count;
    return solver;
}

/* The mean length of the sheet's edges on B0, every undirected edge once. */
static double sheet_mean_edge(const sheet *s)
{
    double sum = 0;
    uint32_t count = 0;
    for (uint32_t t = 0; t < s->nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = s->triangles[3 * t + k], b = s->triangles[3 * t + (k + 1) % 3], seen = 0;
            for (uint32_t u = 0; u < t && !seen; u++)
                for (int q = 0; q < 3; q++) {
                    uint32_t c = s->triangles[3 * u + q], d = s->triangles[3 * u + (q + 1) % 3];
                    seen |= (c == a && d == b) || (c == b && d == a);
                }
            for (int q = 0; q < k && !seen; q++) {
                uint32_t c = s->triangles[3 * t + q], d = s->triangles[3 * t + (q + 1) % 3];
                seen |= (c == a && d == b) || (c == b && d == a);
            }
            if (seen)
                continue;
            const double *pa = s->pb0 + 3 * a, *pb = s->pb0 + 3 * b;
            sum += sqrt((pa[0] - pb[0]) * (pa[0] - pb[0]) + (pa[1] - pb[1]) * (pa[1] - pb[1]) +
                        (pa[2] - pb[2]) * (pa[2] - pb[2]));
            count++;
        }
    return sum / count;
}

/* The edge fit (lib/rig/rig_edges.c) in both forms is the minimiser of its energy: per edge, the
 * gradient sum_j w_ji (sum_k w_jk o_k - y_j) + beta c_i (o_i - p_i) vanishes for every used shape,
 * with p_i the solver's own closing-relative offset for the template shape, c_i from |p_i| / h, and
 * y_j the example's edge change, all computed here; a shape no example uses keeps p_i. The rebuild's
 * targets then keep the floor: (e0 + o) . u is at least f min(r, 1) (e0 . u) where the template's gap
 * stays open along u, the mean of the rest normals (computed here), and is moved along u only. */
static void test_edge_fit_optimality(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t edge_count = 0;
    vebs_solver *solver = sheet_vedge_solver(&s, &edge_count);
    const vebs__system *sys = solver->system;
    assert_int_equal(sys->edge_count, edge_count);
    double h = sheet_mean_edge(&s), beta = 0.3;
    /* The priors: the solver's target offsets g_e - e0 for every template shape. */
    double *prior = malloc(3 * (size_t)edge_count * SHAPES * sizeof *prior);
    double *displacement = malloc(3 * (size_t)s.nv * sizeof *displacement);
    assert_non_null(prior), assert_non_null(displacement);
    for (uint32_t i = 0; i < SHAPES; i++) {
        for (size_t k = 0; k < 3 * (size_t)s.nv; k++)
            displacement[k] = s.pa[i][k] - s.pa0[k];
        vebs__shape shape = {s.pa[i], displacement, NULL, NULL, NULL};
        vebs__vedge_offsets(solver, sys, &shape, NULL, prior + 3 * (size_t)edge_count * i);
    }
    /* Unit area-weighted normals of B0. */
    double *normals = calloc(3 * (size_t)s.nv, sizeof *normals);
    assert_non_null(normals);
    for (uint32_t t = 0; t < s.nt; t++) {
        const double *p0 = s.pb0 + 3 * s.triangles[3 * t], *p1 = s.pb0 + 3 * s.triangles[3 * t + 1];
        const double *p2 = s.pb0 + 3 * s.triangles[3 * t + 2];
        double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]}, e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
        double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++)
                normals[3 * s.triangles[3 * t + k] + c] += n[c];
    }
    for (uint32_t v = 0; v < s.nv; v++) {
        double *n = normals + 3 * v, l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        n[0] /= l, n[1] /= l, n[2] /= l;
    }
    static const uint32_t counts[2] = {4, 9};
    static const int32_t forms[2] = {VEBS__RIG_DUAL, VEBS__RIG_PRIMAL};
    for (int f = 0; f < 2; f++) {
        uint32_t m = counts[f];
        double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions = NULL;
        double *o = malloc(3 * (size_t)edge_count * SHAPES * sizeof *o), *targets = malloc(3 * (size_t)edge_count * sizeof *targets);
        assert_non_null(w), assert_non_null(o), assert_non_null(targets);
        example_weights(21 + f, m, w);
        vebs_mesh **ex = make_examples(&s, w, m, 0.05, &positions);
        vebs_rig *rig = NULL;
        CHECK_OK(vebs_rig_create(NULL, solver, (const vebs_mesh *const *)s.shapes, SHAPES, (const vebs_mesh *const *)ex,
                                 m, w, (uint64_t)m * SHAPES, &rig));
        for (size_t k = 0; k < (size_t)m * SHAPES; k++)
            if (w[k] != 0)
                w[k] = fmin(1, w[k] * 1.1);
        vebs__rig_elements set;
        vebs__rig_edge_elements(rig, &set);
        vebs__rig_fit fit;
        CHECK_OK(vebs__rig_fit_elements(rig, &set, w, beta, &fit));
        assert_int_equal(fit.form, forms[f]);
        for (uint32_t e = 0; e < edge_count; e++)
            for (uint32_t i = 0; i < SHAPES; i++)
                vebs__rig_offset(rig, &fit, e, i, o + 3 * ((size_t)edge_count * i + e));
        double worst = 0, scale = 0;
        for (uint32_t e = 0; e < edge_count; e++) {
            uint32_t a = sys->edges[2 * e], b = sys->edges[2 * e + 1];
            for (uint32_t i = 0; i < SHAPES; i++) {
                const double *oi = o + 3 * ((size_t)edge_count * i + e), *pi = prior + 3 * ((size_t)edge_count * i + e);
                double used = 0, delta = sqrt(pi[0] * pi[0] + pi[1] * pi[1] + pi[2] * pi[2]) / h;
                double c = pow((1 + delta) / (0.1 + delta), 2);
                for (uint32_t j = 0; j < m; j++)
                    used += w[(size_t)j * SHAPES + i] != 0;
                for (int q = 0; q < 3; q++) {
                    if (used == 0) {
                        worst = fmax(worst, fabs(oi[q] - pi[q]));
                        continue;
                    }
                    double g = beta * c * (oi[q] - pi[q]);
                    for (uint32_t j = 0; j < m; j++) {
                        const double *x = positions + (size_t)j * 3 * s.nv;
                        double y = (x[3 * a + q] - x[3 * b + q]) - (s.pb0[3 * a + q] - s.pb0[3 * b + q]), blend = 0;
                        for (uint32_t k = 0; k < SHAPES; k++)
                            blend += w[(size_t)j * SHAPES + k] * o[3 * ((size_t)edge_count * k + e) + q];
                        g += w[(size_t)j * SHAPES + i] * (blend - y);
                        scale = fmax(scale, fabs(y));
                    }
                    worst = fmax(worst, fabs(g));
                }
            }
        }
        assert_true(scale > 0.01);
        if (worst > 1e-12 * scale + 1e-15)
            fail_msg("form %d: the edge fit's gradient is %g (scale %g)", forms[f], worst, scale);
        /* The floor, with f high enough to bind somewhere. */
        CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_VE_FLOOR, 1));
        uint32_t moved = 0;
        for (uint32_t i = 0; i < SHAPES; i++) {
            vebs__rig_edge_targets(rig, &fit, i, targets);
            for (uint32_t e = 0; e < edge_count; e++) {
                uint32_t a = sys->edges[2 * e], b = sys->edges[2 * e + 1];
                const double *oi = o + 3 * ((size_t)edge_count * i + e), *ti = targets + 3 * (size_t)e;
                double u[3], sa = 0, sb = 0, l = 0, rest = 0, before = 0, after = 0, now = 0, shift[3];
                for (int q = 0; q < 3; q++) {
                    double e0 = s.pb0[3 * a + q] - s.pb0[3 * b + q];
                    sa += e0 * normals[3 * a + q], sb += e0 * normals[3 * b + q];
                }
                for (int q = 0; q < 3; q++) {
                    u[q] = (sa < 0 ? -1 : 1) * normals[3 * a + q] + (sb < 0 ? -1 : 1) * normals[3 * b + q];
                    l += u[q] * u[q];
                }
                for (int q = 0; q < 3; q++) {
                    u[q] /= sqrt(l);
                    rest += (s.pb0[3 * a + q] - s.pb0[3 * b + q]) * u[q];
                    before += (s.pa0[3 * a + q] - s.pa0[3 * b + q]) * u[q];
                    after += (s.pa[i][3 * a + q] - s.pa[i][3 * b + q]) * u[q];
                    now += (s.pb0[3 * a + q] - s.pb0[3 * b + q] + ti[q]) * u[q];
                    shift[q] = ti[q] - oi[q];
                }
                int unused = fit.row_of[i] == UINT32_MAX, open = before > 0 && after > 0;
                double least = rest * fmin(after / before, 1);
                double along = shift[0] * u[0] + shift[1] * u[1] + shift[2] * u[2];
                double cross[3] = {shift[1] * u[2] - shift[2] * u[1], shift[2] * u[0] - shift[0] * u[2],
                                   shift[0] * u[1] - shift[1] * u[0]};
                double across = sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]);
                if (unused || !open) {
                    assert_true(max_abs_difference(ti, oi, 3) == 0);
                    continue;
                }
                assert_true(now >= least - 1e-12);
                assert_true(along >= 0 && across <= 1e-12);
                if (along > 0) {
                    assert_true(fabs(now - least) <= 1e-12);
                    moved++;
                }
            }
        }
        print_message("form %d: edge fit gradient %.3g (scale %.3g); the floor moved %u targets\n", forms[f], worst, scale,
                      moved);
        assert_true(moved > 0);
        vebs__rig_fit_free(rig, &fit);
        vebs_rig_destroy(rig);
        free_examples(ex, m, positions);
        free(w), free(o), free(targets);
    }
    free(prior), free(displacement), free(normals);
    vebs_solver_destroy(solver);
    sheet_free(&s);
}

/* The weight step's rows (lib/rig/rig_weights.c), found here from the triangles: for the edge norm every
 * undirected edge once (a, b), for the vertex norm every vertex (v, none). `rows` holds 2 per row. */
static uint32_t weight_rows(const sheet *s, int32_t norm, uint32_t *rows)
{
    uint32_t count = 0;
    if (norm == VEBS_RIG_NORM_VERTICES) {
        for (uint32_t v = 0; v < s->nv; v++)
            rows[2 * count] = v, rows[2 * count++ + 1] = UINT32_MAX;
        return count;
    }
    for (uint32_t t = 0; t < s->nt; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = s->triangles[3 * t + k], b = s->triangles[3 * t + (k + 1) % 3], seen = 0;
            for (uint32_t r = 0; r < count && !seen; r++)
                seen = (rows[2 * r] == a && rows[2 * r + 1] == b) || (rows[2 * r] == b && rows[2 * r + 1] == a);
            if (!seen)
                rows[2 * count] = a, rows[2 * count++ + 1] = b;
        }
    return count;
}

/* Row r of the displacement x - B0: x_b - x_a - (B0_b - B0_a), or x_v - B0_v. */
static void row_of(const sheet *s, const uint32_t *row, const double *x, double *out)
{
    for (int c = 0; c < 3; c++)
        out[c] = row[1] == UINT32_MAX ? x[3 * row[0] + c] - s->pb0[3 * row[0] + c]
                                      : x[3 * row[1] + c] - x[3 * row[0] + c] - s->pb0[3 * row[1] + c] +
                                            s->pb0[3 * row[0] + c];
}

/* The weights satisfy the KKT conditions of the weight step with `eta` for the rig's shapes: per
 * example, over [0, 1]^n, ||S_j - B0 - sum_i w_i (B_i - B0)||_N^2 + eta ||w - w0||^2 with the norm N
 * a sum over the rows of |row|^2 / h^2 (h: the mean edge length of B0, computed here). With
 * `anchored` (VEBS_RIG_FIT_ANCHORED) the weights w0 leaves at 0 are fixed at 0 (the problem is over
 * the others; the sheet's guesses are never all 0). */
static void check_weights_kkt(const sheet *s, const vebs_rig *rig, const double *examples, const double *w0,
                              uint32_t m, double eta, int32_t norm, int anchored)
{
    uint32_t *rows = malloc(2 * 3 * (size_t)s->nt * sizeof *rows);
    double *o = malloc(3 * 3 * (size_t)s->nt * SHAPES * sizeof *o), *w = malloc((size_t)m * SHAPES * sizeof *w);
    double *shape = malloc(3 * (size_t)s->nv * sizeof *shape);
    assert_non_null(rows), assert_non_null(o), assert_non_null(w), assert_non_null(shape);
    uint32_t edge_count = weight_rows(s, VEBS_RIG_NORM_EDGES, rows);
    double h = 0;
    for (uint32_t r = 0; r < edge_count; r++) {
        const double *a = s->pb0 + 3 * rows[2 * r], *b = s->pb0 + 3 * rows[2 * r + 1];
        h += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
    }
    h /= edge_count;
    uint32_t count = weight_rows(s, norm, rows);
    for (uint32_t i = 0; i < SHAPES; i++) {
        CHECK_OK(vebs_rig_copy_shape(rig, i, shape, s->nv, 24, VEBS_TYPE_FLOAT64));
        for (uint32_t r = 0; r < count; r++)
            row_of(s, rows + 2 * r, shape, o + 3 * ((size_t)i * count + r));
    }
    CHECK_OK(vebs_rig_copy_weights(rig, w, (uint64_t)m * SHAPES));
    for (uint32_t j = 0; j < m; j++) {
        const double *wj = w + (size_t)j * SHAPES;
        for (uint32_t i = 0; i < SHAPES; i++) {
            /* g_i = sum_r o_ir . (sum_k w_k o_kr - y_jr) / h^2 + eta (w_i - w0_i). */
            double g = eta * (wj[i] - w0[(size_t)j * SHAPES + i]), scale = eta;
            for (uint32_t r = 0; r < count; r++) {
                double y[3];
                row_of(s, rows + 2 * r, examples + (size_t)j * 3 * s->nv, y);
                for (int c = 0; c < 3; c++) {
                    double res = -y[c];
                    for (uint32_t q = 0; q < SHAPES; q++)
                        res += wj[q] * o[3 * ((size_t)q * count + r) + c];
                    g += o[3 * ((size_t)i * count + r) + c] * res / (h * h);
                    scale += fabs(o[3 * ((size_t)i * count + r) + c]) * (fabs(y[c]) + 1) / (h * h);
                }
            }
            assert_true(wj[i] >= 0 && wj[i] <= 1);
            if (anchored && w0[(size_t)j * SHAPES + i] == 0) {
                if (wj[i] != 0)
                    fail_msg("example %u, shape %u: weight %g where the guess is 0", j, i, wj[i]);
                continue;
            }
            double tol = 1e-9 * scale;
            if ((wj[i] > 0 && wj[i] < 1 && fabs(g) > tol) || (wj[i] == 0 && g < -tol) || (wj[i] == 1 && g > tol))
                fail_msg("norm %d, example %u, shape %u: weight %.17g with gradient %g breaks the KKT conditions "
                         "(tol %g)", norm, j, i, wj[i], g, tol);
        }
    }
    free(rows), free(o), free(w), free(shape);
}

/* Every shape of the rig that some example uses with the weights `w` (m x SHAPES) is the rebuild
 * (ref_rebuild) of the reference offsets `ref`; every other shape is its transfer (solved here alone,
 * the rig's in a batch: equal to rounding, 4.5e-16 seen in test_zero_rounds_is_transfer). */
static void check_rebuilds(const sheet *s, const vebs_rig *rig, const double *ref, const double *w, uint32_t m,
                           const char *what)
{
    double *expected = malloc(3 * (size_t)s->nv * sizeof *expected), *got = malloc(3 * (size_t)s->nv * sizeof *got);
    assert_non_null(expected), assert_non_null(got);
    for (uint32_t i = 0; i < SHAPES; i++) {
        int used = 0;
        for (uint32_t j = 0; j < m; j++)
            used |= w[(size_t)j * SHAPES + i] != 0;
        if (used)
            ref_rebuild(s, ref, i, expected);
        else
            CHECK_OK(vebs_solver_solve_batch(s->solver, 1, s->pa[i], s->nv, 0, 24, VEBS_TYPE_FLOAT64, NULL, expected,
                                             s->nv, 0, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_rig_copy_shape(rig, i, got, s->nv, 24, VEBS_TYPE_FLOAT64));
        double d = max_abs_difference(got, expected, 3 * (size_t)s->nv);
        if (d > 1e-9)
            fail_msg("shape %u differs from %s by %g", i, what, d);
    }
    free(expected), free(got);
}

/* One round: every shape some example uses is the solver's rebuild from the gradients of the direct
 * fit with the initial weights and beta_start (the shape no example uses is its transfer), and the
 * weights satisfy the KKT conditions of the weight step with eta_start, for both norms (the blendshape
 * step does not depend on the norm) and both weight fits (one round: the anchor, which acts between
 * rounds, does not enter). */
static void test_one_round(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 4;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *w0 = malloc((size_t)m * SHAPES * sizeof *w0), *positions;
    double *ref = malloc(9 * SHAPES * (size_t)s.nt * sizeof *ref);
    assert_non_null(w), assert_non_null(w0), assert_non_null(ref);
    example_weights(5, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0.02, &positions);
    for (size_t k = 0; k < (size_t)m * SHAPES; k++)
        w0[k] = w[k] != 0 ? fmin(1, fmax(0, w[k] + (k % 3 == 0 ? 0.15 : -0.1))) : 0;
    ref_offsets(&s, positions, w0, m, 0.5, 0.1, 2, ref);
    static const int32_t norms[2] = {VEBS_RIG_NORM_EDGES, VEBS_RIG_NORM_VERTICES};
    for (int k = 0; k < 4; k++) {
        vebs_rig *rig = make_rig(&s, NULL, ex, m, w0);
        int32_t norm = 0, fit = 0;
        CHECK_OK(vebs_rig_get_i32(rig, VEBS_RIG_WEIGHT_NORM, &norm));
        assert_int_equal(norm, VEBS_RIG_NORM_EDGES);
        CHECK_OK(vebs_rig_get_i32(rig, VEBS_RIG_WEIGHT_FIT, &fit));
        assert_int_equal(fit, VEBS_RIG_FIT_ANCHORED);
        CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_WEIGHT_NORM, norms[k % 2]));
        if (k >= 2)
            CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_WEIGHT_FIT, VEBS_RIG_FIT_FREE));
        CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 1));
        CHECK_OK(vebs_rig_run(rig));
        int64_t rounds = 0;
        CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_ROUNDS_RUN, &rounds));
        assert_int_equal(rounds, 1);
        check_rebuilds(&s, rig, ref, w0, m, "the rebuild of the direct fit");
        check_weights_kkt(&s, rig, positions, w0, m, 10, norms[k % 2], k < 2);
        vebs_rig_destroy(rig);
    }
    free_examples(ex, m, positions);
    free(w), free(w0), free(ref);
    sheet_free(&s);
}

/* The anchor's weights (VEBS_RIG_FIT_ANCHORED), computed here: each shape's weights in w (m x SHAPES)
 * divided by its scale s_i = sum_v o_iv . t_iv / sum_v |o_iv|^2 against the template's own motion
 * (o: the vertex rows of B_i - B0, B_i the rig's current shape; t_v = s R (A_i - A0)_v, the sheet's
 * identity correspondence and the solver's alignment s R when it applies one, the identity
 * otherwise; whatever the weight step's norm), capped at 1. Returns whether some used shape's scale
 * is off 1 by more than 1e-3. */
static int anchor_weights(const sheet *s, const vebs_rig *rig, double *w, uint32_t m)
{
    double *shape = malloc(3 * (size_t)s->nv * sizeof *shape), similarity[13];
    int32_t aligned = 0;
    assert_non_null(shape);
    CHECK_OK(vebs_solver_get_i32(s->solver, VEBS_SOLVER_ALIGNED, &aligned));
    CHECK_OK(vebs_solver_copy_alignment(s->solver, similarity, 13));
    double scale = aligned ? similarity[0] : 1, R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    if (aligned)
        memcpy(R, similarity + 1, sizeof R);
    int moved = 0;
    for (uint32_t i = 0; i < SHAPES; i++) {
        CHECK_OK(vebs_rig_copy_shape(rig, i, shape, s->nv, 24, VEBS_TYPE_FLOAT64));
        double along = 0, length = 0;
        for (uint32_t v = 0; v < s->nv; v++) {
            const double *a = s->pa[i] + 3 * (size_t)v, *a0 = s->pa0 + 3 * (size_t)v;
            double d[3] = {a[0] - a0[0], a[1] - a0[1], a[2] - a0[2]};
            for (int c = 0; c < 3; c++) {
                double t = scale * (R[3 * c] * d[0] + R[3 * c + 1] * d[1] + R[3 * c + 2] * d[2]);
                double o = shape[3 * (size_t)v + c] - s->pb0[3 * (size_t)v + c];
                along += o * t, length += o * o;
            }
        }
        double sigma = along > 0 && length > 0 ? along / length : 1;
        moved |= i != UNUSED_SHAPE && fabs(sigma - 1) > 1e-3;
        for (uint32_t j = 0; j < m; j++)
            w[(size_t)j * SHAPES + i] = fmin(1, w[(size_t)j * SHAPES + i] / sigma);
    }
    free(shape);
    return moved;
}

/* Two rounds, for both weight fits, from guesses 0.25 low or high: the last blendshape step uses
 * beta_end with the weights of the first round (those of a one-round run; with the anchored fit
 * divided by the shapes' scales against the template's motion, anchor_weights), and the last weight step
 * eta_end, not anchored (its weights satisfy the KKT conditions, over the guesses' nonzeros with the
 * anchored fit). */
static void test_schedule_last_round(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 5;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *w0 = malloc((size_t)m * SHAPES * sizeof *w0), *positions;
    double *w1 = malloc((size_t)m * SHAPES * sizeof *w1), *ref = malloc(9 * SHAPES * (size_t)s.nt * sizeof *ref);
    assert_non_null(w), assert_non_null(w0), assert_non_null(w1), assert_non_null(ref);
    example_weights(8, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0.02, &positions);
    for (size_t k = 0; k < (size_t)m * SHAPES; k++)
        w0[k] = w[k] != 0 ? fmin(1, fmax(0.05, w[k] + (k % 2 ? 0.25 : -0.25))) : 0;
    static const int32_t fits[2] = {VEBS_RIG_FIT_FREE, VEBS_RIG_FIT_ANCHORED};
    for (int f = 0; f < 2; f++) {
        vebs_rig *rig = make_rig(&s, NULL, ex, m, w0);
        CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_WEIGHT_FIT, fits[f]));
        CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_BETA_START, 2));
        CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_BETA_END, 0.05));
        CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_ETA_START, 30));
        CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_ETA_END, 0.5));
        CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 1));
        CHECK_OK(vebs_rig_run(rig));
        check_weights_kkt(&s, rig, positions, w0, m, 30, VEBS_RIG_NORM_EDGES, f);
        CHECK_OK(vebs_rig_copy_weights(rig, w1, (uint64_t)m * SHAPES));
        /* The anchor changes some weight, so the rebuild check below tells it apart. */
        if (fits[f] == VEBS_RIG_FIT_ANCHORED)
            assert_true(anchor_weights(&s, rig, w1, m));
        CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 2));
        CHECK_OK(vebs_rig_run(rig));
        check_weights_kkt(&s, rig, positions, w0, m, 0.5, VEBS_RIG_NORM_EDGES, f);
        ref_offsets(&s, positions, w1, m, 0.05, 0.1, 2, ref);
        check_rebuilds(&s, rig, ref, w1, m, "round 2's rebuild with beta_end");
        vebs_rig_destroy(rig);
    }
    free_examples(ex, m, positions);
    free(w), free(w0), free(w1), free(ref);
    sheet_free(&s);
}

/* Zero rounds: the shapes are the solver's transfer, bit for bit, and the weights the initial ones. */
static void test_zero_rounds_is_transfer(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 3;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *wout = malloc((size_t)m * SHAPES * sizeof *wout), *positions;
    double *expected = malloc(3 * (size_t)s.nv * sizeof(double)), *got = malloc(3 * (size_t)s.nv * sizeof(double));
    assert_non_null(w), assert_non_null(wout), assert_non_null(expected), assert_non_null(got);
    example_weights(3, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0, &positions);
    vebs_rig *rig = make_rig(&s, NULL, ex, m, w);
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 0));
    CHECK_OK(vebs_rig_run(rig));
    /* The rig solves all shapes in one batch, this test each shape alone: the same factor, but the
     * triangular solves of one right-hand side and of many go through different BLAS kernels (which
     * ones depends on OPENBLAS_CORETYPE), so the last bits differ. Both are backward stable: on this
     * well-conditioned sheet 1e-10 of the shape's extent bounds the difference (seen: 4.5e-16). */
    for (uint32_t i = 0; i < SHAPES; i++) {
        CHECK_OK(vebs_solver_solve_batch(s.solver, 1, s.pa[i], s.nv, 0, 24, VEBS_TYPE_FLOAT64, NULL, expected, s.nv, 0,
                                         24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_rig_copy_shape(rig, i, got, s.nv, 24, VEBS_TYPE_FLOAT64));
        double extent = 0, worst = 0;
        for (size_t k = 0; k < 3 * (size_t)s.nv; k++)
            extent = fmax(extent, fabs(expected[k])), worst = fmax(worst, fabs(got[k] - expected[k]));
        if (!(worst <= 1e-10 * extent))
            fail_msg("shape %u: the rig's zero-round shape is %g from its own solve (extent %g)", i, worst, extent);
    }
    CHECK_OK(vebs_rig_copy_weights(rig, wout, (uint64_t)m * SHAPES));
    assert_memory_equal(wout, w, (size_t)m * SHAPES * sizeof *w);
    int64_t rounds = -2;
    CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_ROUNDS_RUN, &rounds));
    assert_int_equal(rounds, 0);
    vebs_rig_destroy(rig);
    free_examples(ex, m, positions);
    free(w), free(wout), free(expected), free(got);
    sheet_free(&s);
}

/* With the true weights held (eta at its bound) and the prior nearly off, the refined shapes
 * reproduce every example: per triangle the fit is exact, the examples' frames are integrable, and
 * the anchor targets B0 + sum_i w_i (A_i - A0) are the examples themselves. The residual query
 * agrees with the residual computed here. */
static void test_reproduces_examples(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 4;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions;
    double *blend = malloc(3 * (size_t)s.nv * sizeof *blend), *shape = malloc(3 * (size_t)s.nv * sizeof *shape);
    assert_non_null(w), assert_non_null(blend), assert_non_null(shape);
    example_weights(21, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0, &positions);
    /* The examples are built with the anchor of the target as given (B0 + sum w_i (A_i - A0), not the
     * aligned B0 + s R sum w_i (A_i - A0)). */
    CHECK_OK(vebs_solver_set_i32(s.solver, VEBS_SOLVER_ALIGN, VEBS_ALIGN_NONE));
    CHECK_OK(vebs_solver_assemble(s.solver));
    vebs_rig *rig = make_rig(&s, NULL, ex, m, w);
    CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_BETA_START, 1e-9));
    CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_BETA_END, 1e-9));
    CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_ETA_START, 1e12));
    CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_ETA_END, 1e12));
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 1));
    CHECK_OK(vebs_rig_run(rig));
    double sum = 0, worst = 0;
    for (uint32_t j = 0; j < m; j++) {
        memcpy(blend, s.pb0, 3 * (size_t)s.nv * sizeof *blend);
        for (uint32_t i = 0; i < SHAPES; i++) {
            CHECK_OK(vebs_rig_copy_shape(rig, i, shape, s.nv, 24, VEBS_TYPE_FLOAT64));
            for (size_t k = 0; k < 3 * (size_t)s.nv; k++)
                blend[k] += w[(size_t)j * SHAPES + i] * (shape[k] - s.pb0[k]);
        }
        for (size_t k = 0; k < 3 * (size_t)s.nv; k++) {
            double d = blend[k] - positions[(size_t)j * 3 * s.nv + k];
            sum += d * d;
            worst = fmax(worst, fabs(d));
        }
    }
    if (worst > 1e-6)
        fail_msg("the blends of the refined shapes miss the examples by up to %g", worst);
    double rms = 0;
    CHECK_OK(vebs_rig_get_f64(rig, VEBS_RIG_RESIDUAL_RMS, &rms));
    assert_true(fabs(rms - sqrt(sum / (m * s.nv))) <= 1e-12);
    vebs_rig_destroy(rig);
    free_examples(ex, m, positions);
    free(w), free(blend), free(shape);
    sheet_free(&s);
}

/* The tolerance: a large one stops after the first round, a tiny one is not reached (a warning, the
 * results kept); the change query is the larger of the shape and weight changes, so it is at least the
 * largest weight change of the last round. */
static void test_tolerance(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 4;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *w1 = malloc((size_t)m * SHAPES * sizeof *w1), *positions;
    assert_non_null(w), assert_non_null(w1);
    example_weights(9, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0.03, &positions);
    vebs_rig *rig = make_rig(&s, NULL, ex, m, w);
    CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_TOLERANCE, 1e9));
    CHECK_OK(vebs_rig_run(rig));
    int64_t rounds = 0;
    double change = 0;
    CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_ROUNDS_RUN, &rounds));
    assert_int_equal(rounds, 1);
    CHECK_OK(vebs_rig_get_f64(rig, VEBS_RIG_CHANGE, &change));
    CHECK_OK(vebs_rig_copy_weights(rig, w1, (uint64_t)m * SHAPES));
    assert_true(change >= max_abs_difference(w1, w, (size_t)m * SHAPES));
    assert_true(change > 0);
    CHECK_OK(vebs_rig_set_f64(rig, VEBS_RIG_TOLERANCE, 1e-300));
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 3));
    assert_int_equal(vebs_rig_run(rig), VEBS_WARNING_NOT_CONVERGED);
    assert_true(strstr(vebs_last_error_message(), "tolerance") != NULL);
    CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_ROUNDS_RUN, &rounds));
    assert_int_equal(rounds, 3);
    CHECK_OK(vebs_rig_copy_weights(rig, w1, (uint64_t)m * SHAPES));
    vebs_rig_destroy(rig);
    free_examples(ex, m, positions);
    free(w), free(w1);
    sheet_free(&s);
}

/* Results do not depend on the thread count. */
static void test_threads(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 6;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions;
    double *out[2], *weights[2];
    assert_non_null(w);
    example_weights(4, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0.03, &positions);
    for (int r = 0; r < 2; r++) {
        vebs_context *ctx = NULL;
        CHECK_OK(vebs_context_create(&ctx));
        CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, r == 0 ? 1 : 3));
        vebs_rig *rig = make_rig(&s, ctx, ex, m, w);
        CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 3));
        CHECK_OK(vebs_rig_run(rig));
        out[r] = malloc(3 * (size_t)s.nv * SHAPES * sizeof(double));
        weights[r] = malloc((size_t)m * SHAPES * sizeof(double));
        assert_non_null(out[r]), assert_non_null(weights[r]);
        for (uint32_t i = 0; i < SHAPES; i++)
            CHECK_OK(vebs_rig_copy_shape(rig, i, out[r] + 3 * (size_t)s.nv * i, s.nv, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_rig_copy_weights(rig, weights[r], (uint64_t)m * SHAPES));
        vebs_rig_destroy(rig);
        vebs_context_destroy(ctx);
    }
    assert_memory_equal(out[0], out[1], 3 * (size_t)s.nv * SHAPES * sizeof(double));
    assert_memory_equal(weights[0], weights[1], (size_t)m * SHAPES * sizeof(double));
    for (int r = 0; r < 2; r++)
        free(out[r]), free(weights[r]);
    free_examples(ex, m, positions);
    free(w);
    sheet_free(&s);
}

/* Cancelling through the progress hook: VEBS_ERROR_CANCELLED, and the previous run's results stay. */
typedef struct {
    int calls, cancel_at, rig_reports;
} progress_state;

static int32_t cancel_progress(void *user, int32_t stage, double fraction)
{
    progress_state *p = user;
    (void)fraction;
    if (stage != VEBS_STAGE_RIG)
        return 0;
    p->rig_reports++;
    return p->cancel_at > 0 && ++p->calls == p->cancel_at;
}

static void test_cancel(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 4;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions;
    double *before = malloc(3 * (size_t)s.nv * sizeof(double)), *after = malloc(3 * (size_t)s.nv * sizeof(double));
    assert_non_null(w), assert_non_null(before), assert_non_null(after);
    example_weights(6, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0.03, &positions);
    vebs_context *ctx = NULL;
    progress_state p = {0, 0, 0};
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_progress(ctx, cancel_progress, &p));
    vebs_rig *rig = make_rig(&s, ctx, ex, m, w);
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 2));
    assert_int_equal(vebs_rig_copy_shape(rig, 0, before, s.nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_rig_run(rig));
    assert_int_equal(p.rig_reports, 4); /* 0, after the transfer, after each round */
    CHECK_OK(vebs_rig_copy_shape(rig, 2, before, s.nv, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 5));
    for (int at = 1; at <= 3; at++) {
        p.calls = 0, p.cancel_at = at;
        assert_int_equal(vebs_rig_run(rig), VEBS_ERROR_CANCELLED);
        CHECK_OK(vebs_rig_copy_shape(rig, 2, after, s.nv, 24, VEBS_TYPE_FLOAT64));
        assert_memory_equal(before, after, 3 * (size_t)s.nv * sizeof(double));
        int64_t rounds = 0;
        CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_ROUNDS_RUN, &rounds));
        assert_int_equal(rounds, 2);
    }
    vebs_rig_destroy(rig);
    vebs_context_destroy(ctx);
    free_examples(ex, m, positions);
    free(w), free(before), free(after);
    sheet_free(&s);
}

/* Allocation failures: the k-th allocation of the rig's context fails, for every k until a run
 * succeeds; each failure is VEBS_ERROR_OUT_OF_MEMORY and nothing leaks. */
static void test_allocation_failures(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 3;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions;
    assert_non_null(w);
    example_weights(2, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0.03, &positions);
    int succeeded = 0;
    for (int64_t k = 1; !succeeded && k < 100000; k++) {
        test_allocator a;
        test_allocator_init(&a, k - 1);
        vebs_context *ctx = test_allocator_context(&a, 1);
        vebs_rig *rig = NULL;
        int32_t status = vebs_rig_create(ctx, s.solver, (const vebs_mesh *const *)s.shapes, SHAPES,
                                         (const vebs_mesh *const *)ex, m, w, (uint64_t)m * SHAPES, &rig);
        if (status == VEBS_OK) {
            CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 2));
            status = vebs_rig_run(rig);
        }
        if (status != VEBS_OK && status != VEBS_ERROR_OUT_OF_MEMORY)
            fail_msg("allocation %lld failing gave %s: %s", (long long)k, vebs_status_string(status),
                     vebs_last_error_message());
        succeeded = status == VEBS_OK;
        assert_true(succeeded || a.calls >= k);
        vebs_rig_destroy(rig);
        vebs_context_destroy(ctx);
        if (a.live != 0)
            fail_msg("allocation %lld failing: %lld allocations leaked", (long long)k, (long long)a.live);
    }
    assert_true(succeeded);
    free_examples(ex, m, positions);
    free(w);
    sheet_free(&s);
}

/* Parameters: pinned defaults, bounds, round trips, and every rejection. */
static void test_parameters(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 2;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions;
    assert_non_null(w);
    example_weights(1, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0, &positions);
    vebs_rig *rig = make_rig(&s, NULL, ex, m, w);
    static const struct {
        int32_t key;
        double value, min_value, max_value;
    } real[] = {
        {VEBS_RIG_TOLERANCE, 0, 0, 1e9},       {VEBS_RIG_BETA_START, 0.5, 1e-9, 1e9}, {VEBS_RIG_BETA_END, 0.002, 1e-9, 1e9},
        {VEBS_RIG_ETA_START, 10, 0, 1e12},     {VEBS_RIG_ETA_END, 1, 0, 1e12},        {VEBS_RIG_KAPPA, 0.1, 1e-9, 1e9},
        {VEBS_RIG_THETA, 2, 0, 16},            {VEBS_RIG_VE_FLOOR, 0.5, 0, 1},
    };
    for (size_t k = 0; k < sizeof real / sizeof real[0]; k++) {
        double v = -1, lo = -1, hi = -1;
        CHECK_OK(vebs_rig_get_f64(rig, real[k].key, &v));
        assert_true(v == real[k].value);
        CHECK_OK(vebs_rig_bounds_f64(real[k].key, &lo, &hi));
        assert_true(lo == real[k].min_value && hi == real[k].max_value);
        CHECK_OK(vebs_rig_set_f64(rig, real[k].key, hi));
        CHECK_OK(vebs_rig_get_f64(rig, real[k].key, &v));
        assert_true(v == hi);
        assert_int_equal(vebs_rig_set_f64(rig, real[k].key, NAN), VEBS_ERROR_NON_FINITE);
        assert_int_equal(vebs_rig_set_f64(rig, real[k].key, hi * 2 + 1), VEBS_ERROR_INVALID_ARGUMENT);
        assert_int_equal(vebs_rig_set_f64(rig, real[k].key, lo - 1), VEBS_ERROR_INVALID_ARGUMENT);
        assert_true(strstr(vebs_last_error_message(), "VEBS_RIG_") != NULL);
        CHECK_OK(vebs_rig_set_f64(rig, real[k].key, real[k].value));
    }
    int32_t rounds = 0;
    CHECK_OK(vebs_rig_get_i32(rig, VEBS_RIG_ROUNDS, &rounds));
    assert_int_equal(rounds, 10);
    assert_int_equal(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 10001), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 10000));
    /* The choices: their default, 0 and 3 refused with the key named, the other value kept. */
    static const struct {
        int32_t key, default_value, other;
        const char *name;
    } choices[] = {
        {VEBS_RIG_WEIGHT_NORM, VEBS_RIG_NORM_EDGES, VEBS_RIG_NORM_VERTICES, "VEBS_RIG_WEIGHT_NORM"},
        {VEBS_RIG_VE_TARGETS, VEBS_RIG_VE_EXAMPLES, VEBS_RIG_VE_TEMPLATE, "VEBS_RIG_VE_TARGETS"},
        {VEBS_RIG_WEIGHT_FIT, VEBS_RIG_FIT_ANCHORED, VEBS_RIG_FIT_FREE, "VEBS_RIG_WEIGHT_FIT"},
    };
    for (size_t k = 0; k < sizeof choices / sizeof choices[0]; k++) {
        int32_t value = 0;
        CHECK_OK(vebs_rig_get_i32(rig, choices[k].key, &value));
        assert_int_equal(value, choices[k].default_value);
        assert_int_equal(vebs_rig_set_i32(rig, choices[k].key, 0), VEBS_ERROR_INVALID_ARGUMENT);
        assert_true(strstr(vebs_last_error_message(), choices[k].name) != NULL);
        assert_int_equal(vebs_rig_set_i32(rig, choices[k].key, 3), VEBS_ERROR_INVALID_ARGUMENT);
        CHECK_OK(vebs_rig_set_i32(rig, choices[k].key, choices[k].other));
        CHECK_OK(vebs_rig_get_i32(rig, choices[k].key, &value));
        assert_int_equal(value, choices[k].other);
    }
    assert_int_equal(vebs_rig_set_i32(rig, VEBS_RIG_KAPPA, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_rig_set_f64(rig, VEBS_RIG_ROUNDS, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_rig_set_f64(rig, VEBS_RIG_CHANGE, 1), VEBS_ERROR_UNKNOWN_KEY);
    double v = 0, lo, hi;
    assert_int_equal(vebs_rig_get_f64(rig, 99, &v), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_rig_get_i32(rig, VEBS_RIG_KAPPA, &rounds), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_rig_bounds_f64(VEBS_RIG_ROUNDS, &lo, &hi), VEBS_ERROR_UNKNOWN_KEY);
    int64_t q = 0;
    CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_SHAPE_COUNT, &q));
    assert_int_equal(q, SHAPES);
    CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_EXAMPLE_COUNT, &q));
    assert_int_equal(q, m);
    CHECK_OK(vebs_rig_get_i64(rig, VEBS_RIG_ROUNDS_RUN, &q));
    assert_int_equal(q, -1);
    assert_int_equal(vebs_rig_get_i64(rig, VEBS_RIG_KAPPA, &q), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_rig_get_i64(NULL, VEBS_RIG_SHAPE_COUNT, &q), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_get_f64(rig, VEBS_RIG_KAPPA, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_rig_destroy(rig);
    free_examples(ex, m, positions);
    free(w);
    sheet_free(&s);
}

/* Every precondition is checked and named; handles keep their parents alive. */
static void test_failures(void **state)
{
    (void)state;
    sheet s;
    sheet_init(&s, 1);
    uint32_t m = 2;
    double *w = malloc((size_t)m * SHAPES * sizeof *w), *positions, out[3];
    assert_non_null(w);
    example_weights(7, m, w);
    vebs_mesh **ex = make_examples(&s, w, m, 0, &positions);
    const vebs_mesh *const *shapes = (const vebs_mesh *const *)s.shapes;
    const vebs_mesh *const *examples = (const vebs_mesh *const *)ex;
    uint64_t count = (uint64_t)m * SHAPES;
    vebs_rig *rig = (vebs_rig *)&s;
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, m, w, count, NULL),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_create(NULL, NULL, shapes, SHAPES, examples, m, w, count, &rig),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(rig);
    assert_int_equal(vebs_rig_create(NULL, s.solver, NULL, SHAPES, examples, m, w, count, &rig),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, NULL, m, w, count, &rig),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, m, NULL, count, &rig),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, 0, examples, m, w, 0, &rig), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, 0, w, 0, &rig), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, 65537, w, 65537ull * SHAPES, &rig),
                     VEBS_ERROR_TOO_LARGE);
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, m, w, count - 1, &rig),
                     VEBS_ERROR_MISMATCH);
    w[SHAPES + 3] = 1.5;
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, m, w, count, &rig),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_true(strstr(vebs_last_error_message(), "example 1, shape 3") != NULL);
    w[SHAPES + 3] = NAN;
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, examples, m, w, count, &rig),
                     VEBS_ERROR_NON_FINITE);
    w[SHAPES + 3] = 0;
    /* A shape and an example of another topology. */
    vebs_mesh *other = NULL;
    uint32_t tri[3] = {0, 1, 2};
    CHECK_OK(vebs_mesh_create(NULL, s.pa0, s.nv, 24, VEBS_TYPE_FLOAT64, tri, 1, 12, &other));
    const vebs_mesh *bad_shapes[SHAPES];
    memcpy(bad_shapes, s.shapes, sizeof bad_shapes);
    bad_shapes[4] = other;
    assert_int_equal(vebs_rig_create(NULL, s.solver, bad_shapes, SHAPES, examples, m, w, count, &rig),
                     VEBS_ERROR_MISMATCH);
    assert_true(strstr(vebs_last_error_message(), "template shape 4") != NULL);
    bad_shapes[4] = NULL;
    assert_int_equal(vebs_rig_create(NULL, s.solver, bad_shapes, SHAPES, examples, m, w, count, &rig),
                     VEBS_ERROR_INVALID_ARGUMENT);
    const vebs_mesh *bad_examples[2] = {ex[0], other};
    assert_int_equal(vebs_rig_create(NULL, s.solver, shapes, SHAPES, bad_examples, m, w, count, &rig),
                     VEBS_ERROR_MISMATCH);
    assert_true(strstr(vebs_last_error_message(), "example 1") != NULL);
    vebs_mesh_destroy(other);

    /* Not assembled, then stale. */
    vebs_solver *fresh = NULL;
    CHECK_OK(vebs_solver_create(NULL, s.a0, s.b0, s.corr, &fresh));
    CHECK_OK(vebs_rig_create(NULL, fresh, shapes, SHAPES, examples, m, w, count, &rig));
    assert_int_equal(vebs_rig_run(rig), VEBS_ERROR_NOT_ASSEMBLED);
    CHECK_OK(vebs_solver_assemble(fresh));
    CHECK_OK(vebs_solver_set_f64(fresh, VEBS_SOLVER_EPS, 0.01));
    assert_int_equal(vebs_rig_run(rig), VEBS_ERROR_STALE);
    CHECK_OK(vebs_solver_assemble(fresh));
    /* The rig keeps the solver and the meshes alive. */
    vebs_solver_destroy(fresh);
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 1));
    CHECK_OK(vebs_rig_run(rig));

    double *shape = malloc(3 * (size_t)s.nv * sizeof *shape);
    assert_non_null(shape);
    assert_int_equal(vebs_rig_copy_shape(rig, SHAPES, shape, s.nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_OUT_OF_RANGE);
    assert_int_equal(vebs_rig_copy_shape(rig, 0, shape, s.nv - 1, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_rig_copy_shape(rig, 0, shape, s.nv, 8, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_copy_shape(rig, 0, shape, s.nv, 24, 7), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_copy_shape(rig, 0, NULL, s.nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_copy_shape(NULL, 0, shape, s.nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    /* float output: the double result rounded. */
    float *f32 = malloc(3 * (size_t)s.nv * sizeof *f32);
    assert_non_null(f32);
    CHECK_OK(vebs_rig_copy_shape(rig, 1, f32, s.nv, 12, VEBS_TYPE_FLOAT32));
    CHECK_OK(vebs_rig_copy_shape(rig, 1, shape, s.nv, 24, VEBS_TYPE_FLOAT64));
    for (size_t k = 0; k < 3 * (size_t)s.nv; k++)
        assert_true(f32[k] == (float)shape[k]);
    assert_int_equal(vebs_rig_copy_weights(rig, out, 3), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_rig_copy_weights(rig, NULL, count), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_rig_run(NULL), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_rig_destroy(rig);
    vebs_rig_destroy(NULL);
    free(shape), free(f32);
    free_examples(ex, m, positions);
    free(w);
    sheet_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fit_matches_direct_solve),
        cmocka_unit_test(test_edge_fit_optimality),
        cmocka_unit_test(test_one_round),
        cmocka_unit_test(test_schedule_last_round),
        cmocka_unit_test(test_zero_rounds_is_transfer),
        cmocka_unit_test(test_reproduces_examples),
        cmocka_unit_test(test_tolerance),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_parameters),
        cmocka_unit_test(test_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
