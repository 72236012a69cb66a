/* The transfer solver on small meshes with known answers: the identity pose gives the target rest
 * back; similarity and affine source deformations give the mapped target exactly (eps = 0 with pins,
 * or a target of the source's shape) and converge to it as eps -> 0; the solution minimises the energy
 * evaluated independently from its formula (free fourth vertices included); the three virtual-edge
 * modes' targets against hand computations; degenerate and collapsed triangles; pins; statuses. */
#include "common.h"

#include "base/core.h"
#include "transfer/solver.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Test meshes ----------------------------------------------------------------------------- */

/* Two warped (w+1) x (w+1) grids one above the other, `gap` apart: two components, like a cheek over
 * a mouth wall. Vertex i of the lower layer lies under vertex i + half of the upper one. */
typedef struct {
    uint32_t n, m, half;
    double *p;
    uint32_t *t;
} layers;

static layers make_layers(uint32_t w, double gap, double warp, uint64_t seed, double noise)
{
    layers L;
    uint32_t side = w + 1;
    L.half = side * side;
    L.n = 2 * L.half;
    L.m = 4 * w * w;
    L.p = malloc(3 * L.n * sizeof *L.p);
    L.t = malloc(3 * L.m * sizeof *L.t);
    uint64_t rng = seed;
    for (uint32_t layer = 0; layer < 2; layer++)
        for (uint32_t y = 0; y < side; y++)
            for (uint32_t x = 0; x < side; x++) {
                uint32_t v = layer * L.half + y * side + x;
                double u = (double)x / w, s = (double)y / w;
                L.p[3 * v] = u + noise * (test_rand_uniform(&rng) - 0.5) / w;
                L.p[3 * v + 1] = s + noise * (test_rand_uniform(&rng) - 0.5) / w;
                L.p[3 * v + 2] = warp * sin(3 * u + 2 * s) + layer * gap + noise * (test_rand_uniform(&rng) - 0.5) / w;
            }
    uint32_t k = 0;
    for (uint32_t layer = 0; layer < 2; layer++)
        for (uint32_t y = 0; y < w; y++)
            for (uint32_t x = 0; x < w; x++) {
                uint32_t a = layer * L.half + y * side + x, b = a + 1, c = a + side + 1, d = a + side;
                uint32_t q[6] = {a, b, c, a, c, d};
                if (layer == 1) /* the upper layer faces the other way */
                    q[1] = c, q[2] = b, q[4] = d, q[5] = c;
                memcpy(L.t + 3 * k, q, sizeof q);
                k += 2;
            }
    return L;
}

static void free_layers(layers *L)
{
    free(L->p);
    free(L->t);
}

static vebs_mesh *mesh_of(const layers *L, const double *p)
{
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p ? p : L->p, L->n, 24, VEBS_TYPE_FLOAT64, L->t, L->m, 12, &mesh));
    return mesh;
}

/* Virtual edges between the layers at every `step`-th vertex. */
static uint32_t layer_pairs(const layers *L, uint32_t step, uint32_t *pairs)
{
    uint32_t count = 0;
    for (uint32_t v = 0; v < L->half; v += step) {
        pairs[2 * count] = v + L->half;
        pairs[2 * count + 1] = v;
        count++;
    }
    return count;
}

/* A set-up: source rest, target rest (same topology), identity correspondence, solver. */
typedef struct {
    layers src, tgt;
    vebs_mesh *source, *target;
    vebs_corr *corr;
    vebs_solver *solver;
    vebs_vedges *ve;
    uint32_t pair_count;
    uint32_t pairs[2 * 256];
} setup;

static void setup_make(setup *S, uint32_t w, int same_shape, uint32_t vedge_step)
{
    memset(S, 0, sizeof *S);
    S->src = make_layers(w, 1.0, 0.2, 1, 0);
    S->tgt = make_layers(w, same_shape ? 1.0 : 0.45, same_shape ? 0.2 : 0.25, 2, same_shape ? 0 : 0.3);
    S->source = mesh_of(&S->src, NULL);
    S->target = mesh_of(&S->tgt, NULL);
    CHECK_OK(vebs_corr_identity(NULL, S->source, S->target, &S->corr));
    CHECK_OK(vebs_solver_create(NULL, S->source, S->target, S->corr, &S->solver));
    /* These tests check the energy as stated on the target as given (docs/energy.md); the alignment
     * into the source's frame has its own tests below. */
    CHECK_OK(vebs_solver_set_i32(S->solver, VEBS_SOLVER_ALIGN, VEBS_ALIGN_NONE));
    if (vedge_step) {
        uint32_t given[2 * 256];
        uint32_t count = layer_pairs(&S->tgt, vedge_step, given);
        CHECK_OK(vebs_vedges_from_pairs(NULL, S->target, given, count, &S->ve));
        int64_t edges = 0;
        CHECK_OK(vebs_vedges_get_i64(S->ve, VEBS_VE_EDGE_COUNT, &edges));
        S->pair_count = (uint32_t)edges;
        CHECK_OK(vebs_vedges_copy_pairs(S->ve, S->pairs, S->pair_count));
        CHECK_OK(vebs_solver_set_vedges(S->solver, S->ve));
    }
}

static void setup_free(setup *S)
{
    vebs_solver_destroy(S->solver);
    vebs_vedges_destroy(S->ve);
    vebs_corr_destroy(S->corr);
    vebs_mesh_destroy(S->source);
    vebs_mesh_destroy(S->target);
    free_layers(&S->src);
    free_layers(&S->tgt);
}

static void solve(const setup *S, const double *source, const double *pins, double *out)
{
    CHECK_OK(vebs_solver_solve(S->solver, source, S->src.n, 24, VEBS_TYPE_FLOAT64, pins, out, S->tgt.n, 24,
                               VEBS_TYPE_FLOAT64));
}

static double max_abs_diff(const double *a, const double *b, size_t count)
{
    double m = 0;
    for (size_t i = 0; i < count; i++)
        m = fmax(m, fabs(a[i] - b[i]));
    return m;
}

/* ---- The energy, evaluated from its formula -------------------------------------------------- */

/* Gaussian elimination with partial pivoting (independent of the library's adjugate inverse). */
static void inverse3(const double *m, double *inv)
{
    double a[3][6];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 6; c++)
            a[r][c] = c < 3 ? m[3 * r + c] : (c - 3 == r);
    for (int col = 0; col < 3; col++) {
        int best = col;
        for (int r = col + 1; r < 3; r++)
            if (fabs(a[r][col]) > fabs(a[best][col]))
                best = r;
        for (int c = 0; c < 6; c++) {
            double t = a[col][c];
            a[col][c] = a[best][c];
            a[best][c] = t;
        }
        for (int r = 0; r < 3; r++) {
            if (r == col)
                continue;
            double f = a[r][col] / a[col][col];
            for (int c = 0; c < 6; c++)
                a[r][c] -= f * a[col][c];
        }
    }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            inv[3 * r + c] = a[r][c + 3] / a[r][r];
}

/* Frame columns v2 - v1, v3 - v1, v4 - v1 with v4 = v1 + c / sqrt(|c|). */
static void frame_of(const double *p, const uint32_t *tri, double *V)
{
    const double *a = p + 3 * tri[0], *b = p + 3 * tri[1], *c = p + 3 * tri[2];
    double e1[3], e2[3], n[3];
    for (int k = 0; k < 3; k++)
        e1[k] = b[k] - a[k], e2[k] = c[k] - a[k];
    n[0] = e1[1] * e2[2] - e1[2] * e2[1];
    n[1] = e1[2] * e2[0] - e1[0] * e2[2];
    n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; k++) {
        V[3 * k] = e1[k];
        V[3 * k + 1] = e2[k];
        V[3 * k + 2] = len > 0 ? n[k] / sqrt(len) : 0;
    }
}

static void matmul3(const double *a, const double *b, double *c)
{
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            c[3 * r + k] = a[3 * r] * b[k] + a[3 * r + 1] * b[3 + k] + a[3 * r + 2] * b[6 + k];
}

typedef struct {
    const setup *S;
    const double *deformed; /* source pose */
    double alpha, eps, h;
    int mode;
    double *S_t;            /* source gradient per triangle */
    double *Vinv;           /* target rest frame inverse per triangle */
    double *g;              /* g_e per virtual edge */
} energy;

static void energy_init(energy *E, const setup *S, const double *deformed, double alpha, double eps, int mode)
{
    E->S = S;
    E->deformed = deformed;
    E->alpha = alpha;
    E->eps = eps;
    E->mode = mode;
    CHECK_OK(vebs_mesh_get_f64(S->target, VEBS_MESH_MEAN_EDGE_LENGTH, &E->h));
    uint32_t m = S->tgt.m;
    E->S_t = malloc(9 * m * sizeof(double));
    E->Vinv = malloc(9 * m * sizeof(double));
    E->g = malloc(3 * (S->pair_count + 1) * sizeof(double));
    for (uint32_t t = 0; t < m; t++) {
        double V0[9], V1[9], inv[9];
        frame_of(S->src.p, S->src.t + 3 * t, V0);
        frame_of(deformed, S->src.t + 3 * t, V1);
        inverse3(V0, inv);
        matmul3(V1, inv, E->S_t + 9 * t);
        frame_of(S->tgt.p, S->tgt.t + 3 * t, V0);
        inverse3(V0, E->Vinv + 9 * t);
    }
    for (uint32_t e = 0; e < S->pair_count; e++) {
        uint32_t a = S->pairs[2 * e], b = S->pairs[2 * e + 1];
        double e0[3], u0[3], u1[3], d[3], *g = E->g + 3 * e;
        for (int c = 0; c < 3; c++) {
            e0[c] = S->tgt.p[3 * a + c] - S->tgt.p[3 * b + c];
            u0[c] = S->src.p[3 * a + c] - S->src.p[3 * b + c];
            u1[c] = deformed[3 * a + c] - deformed[3 * b + c];
            d[c] = u1[c] - u0[c];
        }
        if (mode == VEBS_VE_MODE_GRADIENT) {
            /* Mean source gradient over the triangles at a and at b. */
            double sbar[2][9] = {{0}};
            for (int side = 0; side < 2; side++) {
                uint32_t v = side ? b : a, count = 0;
                for (uint32_t t = 0; t < m; t++)
                    if (S->tgt.t[3 * t] == v || S->tgt.t[3 * t + 1] == v || S->tgt.t[3 * t + 2] == v) {
                        for (int k = 0; k < 9; k++)
                            sbar[side][k] += E->S_t[9 * t + k];
                        count++;
                    }
                for (int k = 0; k < 9; k++)
                    sbar[side][k] /= count;
            }
            for (int r = 0; r < 3; r++) {
                g[r] = 0;
                for (int c = 0; c < 3; c++)
                    g[r] += 0.5 * (sbar[0][3 * r + c] + sbar[1][3 * r + c]) * e0[c];
            }
            continue;
        }
        double le = sqrt(e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2]);
        double lu = sqrt(u0[0] * u0[0] + u0[1] * u0[1] + u0[2] * u0[2]);
        double ratio = lu > 0 ? fmin(1, le / lu) : 1;
        double du = d[0] * u0[0] + d[1] * u0[1] + d[2] * u0[2];
        for (int c = 0; c < 3; c++) {
            double par = du / (lu * lu) * u0[c];
            if (mode == VEBS_VE_MODE_SOURCE_RELATIVE)
                g[c] = e0[c] + ratio * d[c];
            else
                g[c] = du < 0 ? e0[c] + ratio * par + (d[c] - par) : e0[c] + d[c];
        }
    }
}

static void energy_free(energy *E)
{
    free(E->S_t);
    free(E->Vinv);
    free(E->g);
}

/* One triangle's transfer term || S - [x2 - x1, x3 - x1, x4 - x1] V^-1 ||_F^2. */
static double transfer_term(const energy *E, uint32_t t, const double *x, const double *x4)
{
    const uint32_t *tri = E->S->tgt.t + 3 * t;
    double X[9], T[9], sum = 0;
    for (int r = 0; r < 3; r++) {
        X[3 * r] = x[3 * tri[1] + r] - x[3 * tri[0] + r];
        X[3 * r + 1] = x[3 * tri[2] + r] - x[3 * tri[0] + r];
        X[3 * r + 2] = x4[3 * t + r] - x[3 * tri[0] + r];
    }
    matmul3(X, E->Vinv + 9 * t, T);
    for (int k = 0; k < 9; k++)
        sum += (E->S_t[9 * t + k] - T[k]) * (E->S_t[9 * t + k] - T[k]);
    return sum;
}

static double energy_value(const energy *E, const double *x, const double *x4)
{
    const setup *S = E->S;
    double total = 0;
    for (uint32_t t = 0; t < S->tgt.m; t++)
        total += transfer_term(E, t, x, x4);
    for (uint32_t e = 0; e < S->pair_count; e++) {
        uint32_t a = S->pairs[2 * e], b = S->pairs[2 * e + 1];
        double l2 = 0, r2 = 0;
        for (int c = 0; c < 3; c++) {
            double e0 = S->tgt.p[3 * a + c] - S->tgt.p[3 * b + c];
            double r = x[3 * a + c] - x[3 * b + c] - E->g[3 * e + c];
            l2 += e0 * e0;
            r2 += r * r;
        }
        total += E->alpha * r2 / l2;
    }
    for (uint32_t v = 0; v < S->tgt.n; v++)
        for (int c = 0; c < 3; c++) {
            double r = x[3 * v + c] - (S->tgt.p[3 * v + c] + E->deformed[3 * v + c] - S->src.p[3 * v + c]);
            total += E->eps * r * r / (E->h * E->h);
        }
    return total;
}

/* The best fourth vertices for x: each coordinate's term is a parabola in x4, found from three
 * samples. */
static void best_fourth(const energy *E, const double *x, double *x4)
{
    for (uint32_t t = 0; t < E->S->tgt.m; t++)
        for (int c = 0; c < 3; c++) {
            double f[3];
            for (int k = 0; k < 3; k++) {
                x4[3 * t + c] = k - 1.0;
                f[k] = transfer_term(E, t, x, x4);
            }
            x4[3 * t + c] = 0.5 * (f[0] - f[2]) / (f[0] - 2 * f[1] + f[2]);
        }
}

/* |grad E| over the free coordinates of x and over x4, by central differences (exact for a
 * quadratic up to rounding). */
static double energy_gradient_norm(const energy *E, double *x, double *x4, const uint8_t *pinned, double step)
{
    double sum = 0;
    for (uint32_t v = 0; v < E->S->tgt.n; v++)
        for (int c = 0; c < 3; c++) {
            if (pinned && pinned[v])
                continue;
            double keep = x[3 * v + c];
            x[3 * v + c] = keep + step;
            double up = energy_value(E, x, x4);
            x[3 * v + c] = keep - step;
            double down = energy_value(E, x, x4);
            x[3 * v + c] = keep;
            sum += ((up - down) / (2 * step)) * ((up - down) / (2 * step));
        }
    for (uint32_t i = 0; i < 3 * E->S->tgt.m; i++) {
        double keep = x4[i];
        x4[i] = keep + step;
        double up = energy_value(E, x, x4);
        x4[i] = keep - step;
        double down = energy_value(E, x, x4);
        x4[i] = keep;
        sum += ((up - down) / (2 * step)) * ((up - down) / (2 * step));
    }
    return sqrt(sum);
}

/* A smooth random source pose: the upper layer sinks toward the lower, plus a twist and noise. */
static void random_pose(const setup *S, uint64_t seed, double *out)
{
    uint64_t rng = seed;
    for (uint32_t v = 0; v < S->src.n; v++) {
        const double *p = S->src.p + 3 * v;
        double upper = v >= S->src.half;
        out[3 * v] = p[0] + 0.1 * sin(2 * p[1]) + 0.02 * (test_rand_uniform(&rng) - 0.5);
        out[3 * v + 1] = p[1] + 0.1 * p[0] * p[2] + 0.02 * (test_rand_uniform(&rng) - 0.5);
        out[3 * v + 2] = p[2] - 0.5 * upper * sin(3.1 * p[0]) * sin(3.1 * p[1]) + 0.02 * (test_rand_uniform(&rng) - 0.5);
    }
}

/* ---- Tests ----------------------------------------------------------------------------------- */

static void test_identity_pose(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 6, 0, 1);
    double *out = malloc(3 * S.tgt.n * sizeof *out);
    const uint32_t pins[2] = {3, 60};
    for (int pinned = 0; pinned < 2; pinned++) {
        if (pinned)
            CHECK_OK(vebs_solver_set_pins(S.solver, pins, 2));
        for (int mode = VEBS_VE_MODE_GRADIENT; mode <= VEBS_VE_MODE_CLOSING_RELATIVE; mode++) {
            CHECK_OK(vebs_solver_set_i32(S.solver, VEBS_SOLVER_VE_MODE, mode));
            CHECK_OK(vebs_solver_assemble(S.solver));
            solve(&S, S.src.p, NULL, out);
            /* Exactly: the system is solved for the displacement from the target rest, 0 here. */
            assert_memory_equal(out, S.tgt.p, 3 * S.tgt.n * sizeof *out);
        }
    }
    free(out);
    setup_free(&S);
}

/* x' = scale R x + t */
static void similarity(const double *p, uint32_t n, double *out)
{
    const double angle = 0.7, scale = 1.3, t[3] = {0.3, -1.2, 2.0};
    const double axis[3] = {0.48, 0.6, 0.64}; /* unit */
    double R[9], cs = cos(angle), sn = sin(angle);
    const double K[9] = {0, -axis[2], axis[1], axis[2], 0, -axis[0], -axis[1], axis[0], 0};
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            R[3 * r + c] = scale * ((r == c) * cs + (1 - cs) * axis[r] * axis[c] + sn * K[3 * r + c]);
    for (uint32_t v = 0; v < n; v++)
        for (int r = 0; r < 3; r++)
            out[3 * v + r] = R[3 * r] * p[3 * v] + R[3 * r + 1] * p[3 * v + 1] + R[3 * r + 2] * p[3 * v + 2] + t[r];
}

static void affine(const double *p, uint32_t n, double *out)
{
    const double A[9] = {1.2, 0.3, -0.1, 0.05, 0.8, 0.4, -0.2, 0.1, 1.5}, t[3] = {1, 2, -3};
    for (uint32_t v = 0; v < n; v++)
        for (int r = 0; r < 3; r++)
            out[3 * v + r] = A[3 * r] * p[3 * v] + A[3 * r + 1] * p[3 * v + 1] + A[3 * r + 2] * p[3 * v + 2] + t[r];
}

/* A similarity keeps S = A for every triangle, so on a target of any shape the mapped target has zero
 * transfer energy; with eps = 0 and pins at their mapped positions it is the solution, and the
 * gradient mode's g = A e0 agrees with it. */
static void test_similarity_exact(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 6, 0, 2);
    uint32_t n = S.tgt.n;
    double *pose = malloc(3 * n * sizeof *pose), *expected = malloc(3 * n * sizeof *expected);
    double *out = malloc(3 * n * sizeof *out);
    similarity(S.src.p, n, pose);
    similarity(S.tgt.p, n, expected);
    const uint32_t pins[2] = {10, S.tgt.half + 20};
    double pin_values[6];
    memcpy(pin_values, expected + 3 * pins[0], 3 * sizeof(double));
    memcpy(pin_values + 3, expected + 3 * pins[1], 3 * sizeof(double));
    CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_EPS, 0));
    CHECK_OK(vebs_solver_set_pins(S.solver, pins, 2));
    CHECK_OK(vebs_solver_set_i32(S.solver, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_GRADIENT));
    CHECK_OK(vebs_solver_assemble(S.solver));
    solve(&S, pose, pin_values, out);
    assert_true(max_abs_diff(out, expected, 3 * n) <= 1e-9);
    free(pose), free(expected), free(out);
    setup_free(&S);
}

/* On a target of the source's own shape any affine map is reproduced exactly: S restricted to the
 * plane is A and the normal part is projected out; the anchor's target x0 + delta is the mapped
 * target, and every virtual-edge mode's g is A e0 (ratio 1, u0 = e0). */
static void test_affine_same_shape(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 6, 1, 1);
    uint32_t n = S.tgt.n;
    double *pose = malloc(3 * n * sizeof *pose), *out = malloc(3 * n * sizeof *out);
    affine(S.src.p, n, pose);
    for (int mode = VEBS_VE_MODE_SOURCE_RELATIVE; mode <= VEBS_VE_MODE_CLOSING_RELATIVE; mode++) {
        CHECK_OK(vebs_solver_set_i32(S.solver, VEBS_SOLVER_VE_MODE, mode));
        CHECK_OK(vebs_solver_assemble(S.solver));
        solve(&S, pose, NULL, out);
        assert_true(max_abs_diff(out, pose, 3 * n) <= 1e-9);
    }
    free(pose), free(out);
    setup_free(&S);
}

/* Without pins the anchor picks each component's translation and slightly bends the shape: the
 * result minus the mapped target minus that translation vanishes linearly with eps. */
static double similarity_deviation(setup *S, double eps, const double *pose, const double *expected, double *out)
{
    CHECK_OK(vebs_solver_set_f64(S->solver, VEBS_SOLVER_EPS, eps));
    CHECK_OK(vebs_solver_assemble(S->solver));
    solve(S, pose, NULL, out);
    double worst = 0;
    for (uint32_t layer = 0; layer < 2; layer++) {
        double mean[3] = {0, 0, 0};
        for (uint32_t v = layer * S->tgt.half; v < (layer + 1) * S->tgt.half; v++)
            for (int c = 0; c < 3; c++)
                mean[c] += (out[3 * v + c] - expected[3 * v + c]) / S->tgt.half;
        for (uint32_t v = layer * S->tgt.half; v < (layer + 1) * S->tgt.half; v++)
            for (int c = 0; c < 3; c++)
                worst = fmax(worst, fabs(out[3 * v + c] - expected[3 * v + c] - mean[c]));
    }
    return worst;
}

static void test_eps_convergence(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 6, 0, 0);
    uint32_t n = S.tgt.n;
    double *pose = malloc(3 * n * sizeof *pose), *expected = malloc(3 * n * sizeof *expected);
    double *out = malloc(3 * n * sizeof *out);
    similarity(S.src.p, n, pose);
    similarity(S.tgt.p, n, expected);
    double d3 = similarity_deviation(&S, 1e-3, pose, expected, out);
    double d4 = similarity_deviation(&S, 1e-4, pose, expected, out);
    double d5 = similarity_deviation(&S, 1e-5, pose, expected, out);
    assert_true(d3 > 0);
    assert_true(d3 / d4 > 8 && d3 / d4 < 12);
    assert_true(d4 / d5 > 8 && d4 / d5 < 12);
    free(pose), free(expected), free(out);
    setup_free(&S);
}

/* The solution minimises E over x and the free fourth vertices: the gradient of the energy evaluated
 * from the formula vanishes there, and no perturbation lowers it. */
static void test_optimality(void **state)
{
    (void)state;
    for (int mode = VEBS_VE_MODE_GRADIENT; mode <= VEBS_VE_MODE_CLOSING_RELATIVE; mode++) {
        setup S;
        setup_make(&S, 5, 0, 1);
        uint32_t n = S.tgt.n, m = S.tgt.m;
        double alpha = 0.7, eps = 2e-2;
        double *pose = malloc(3 * n * sizeof *pose), *x = malloc(3 * n * sizeof *x), *x4 = malloc(3 * m * sizeof *x4);
        random_pose(&S, 5 + mode, pose);
        const uint32_t pins[3] = {0, 17, S.tgt.half + 8};
        double pin_values[9];
        uint8_t *pinned = calloc(n, 1);
        for (int i = 0; i < 3; i++) {
            pinned[pins[i]] = 1;
            for (int c = 0; c < 3; c++)
                pin_values[3 * i + c] = pose[3 * pins[i] + c] + 0.05 * (c + 1);
        }
        CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_ALPHA, alpha));
        CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_EPS, eps));
        CHECK_OK(vebs_solver_set_i32(S.solver, VEBS_SOLVER_VE_MODE, mode));
        CHECK_OK(vebs_solver_set_pins(S.solver, pins, 3));
        CHECK_OK(vebs_solver_assemble(S.solver));
        solve(&S, pose, pin_values, x);
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++)
                assert_true(x[3 * pins[i] + c] == pin_values[3 * i + c]);
        energy E;
        energy_init(&E, &S, pose, alpha, eps, mode);
        best_fourth(&E, x, x4);
        double at_solution = energy_gradient_norm(&E, x, x4, pinned, 1e-4);
        double best = energy_value(&E, x, x4);
        /* The same measure at a nearby point, for scale. */
        uint64_t rng = 99;
        double *y = malloc(3 * n * sizeof *y), *y4 = malloc(3 * m * sizeof *y4);
        for (uint32_t i = 0; i < 3 * n; i++)
            y[i] = x[i] + (pinned[i / 3] ? 0 : 0.01 * (test_rand_uniform(&rng) - 0.5));
        memcpy(y4, x4, 3 * m * sizeof *y4);
        double nearby = energy_gradient_norm(&E, y, y4, pinned, 1e-4);
        print_message("mode %d: E = %.6g, |grad E| = %.3g at the solution, %.3g nearby\n", mode, best, at_solution,
                      nearby);
        assert_true(at_solution < 1e-6 * nearby);
        for (int trial = 0; trial < 20; trial++) {
            for (uint32_t i = 0; i < 3 * n; i++)
                y[i] = x[i] + (pinned[i / 3] ? 0 : 1e-3 * (test_rand_uniform(&rng) - 0.5));
            for (uint32_t i = 0; i < 3 * m; i++)
                y4[i] = x4[i] + 1e-3 * (test_rand_uniform(&rng) - 0.5);
            assert_true(energy_value(&E, y, y4) >= best * (1 - 1e-12));
        }
        energy_free(&E);
        free(y), free(y4), free(pose), free(x), free(x4), free(pinned);
        setup_free(&S);
    }
}

/* Two triangles facing each other, one virtual edge a-b; g_e by hand for every mode. */
static void test_modes_by_hand(void **state)
{
    (void)state;
    /* Lower triangle (a = 0, 1, 2), upper (b = 3, 4, 5). Target: a = (1, 0, 0), b = (0, 0, 1), so
     * e0 = a - b = (1, 0, -1). Source rest: a = (0, 0, 0), b = (0, 0, 2): u0 = (0, 0, -2). */
    const double target[18] = {1, 0, 0, 2, 0, 0, 1, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1};
    const double rest[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 2, 1, 0, 2, 0, 1, 2};
    const uint32_t tris[6] = {0, 1, 2, 3, 4, 5};
    const uint32_t pair[2] = {0, 3};
    vebs_mesh *source = NULL, *tgt = NULL;
    CHECK_OK(vebs_mesh_create(NULL, rest, 6, 24, VEBS_TYPE_FLOAT64, tris, 2, 12, &source));
    CHECK_OK(vebs_mesh_create(NULL, target, 6, 24, VEBS_TYPE_FLOAT64, tris, 2, 12, &tgt));
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_corr_identity(NULL, source, tgt, &corr));
    CHECK_OK(vebs_solver_create(NULL, source, tgt, corr, &solver));
    /* The cases are worked by hand on the target as given. */
    CHECK_OK(vebs_solver_set_i32(solver, VEBS_SOLVER_ALIGN, VEBS_ALIGN_NONE));
    CHECK_OK(vebs_vedges_from_pairs(NULL, tgt, pair, 1, &ve));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    CHECK_OK(vebs_solver_assemble(solver));
    const vebs__system *sys = solver->system;
    assert_int_equal(sys->edge_count, 1);
    /* The set keeps its own anchor order; flip the expectation if it stored (3, 0). */
    double sign = sys->edges[0] == 0 ? 1 : -1;
    const double root2 = sqrt(2.0), ratio = root2 / 2; /* |e0| / |u0| */
    /* The library returns g - e0 (it solves for displacements); e0 = (1, 0, -1) is added back here. */
    const double e0[3] = {1, 0, -1};
    double pose[18], displacement[18], g[3];
    vebs__shape shape = {pose, displacement, NULL, NULL, NULL};
    struct {
        double shift[3];  /* translation of the upper triangle */
        double source_relative[3], closing_relative[3];
    } cases[2] = {
        /* Closing: d = u1 - u0 = -(shift) = (-0.4, 0, 0.6); d . u0 = -1.2 < 0;
         * d_par = (0, 0, 0.6), d_perp = (-0.4, 0, 0). */
        {{0.4, 0, -0.6}, {1 - 0.4 * ratio, 0, -1 + 0.6 * ratio}, {1 - 0.4, 0, -1 + 0.6 * ratio}},
        /* Opening: d = (-0.4, 0, -0.6); d . u0 = 1.2 > 0: closing-relative passes d through. */
        {{0.4, 0, 0.6}, {1 - 0.4 * ratio, 0, -1 - 0.6 * ratio}, {1 - 0.4, 0, -1 - 0.6}},
    };
    for (int k = 0; k < 2; k++) {
        memcpy(pose, rest, sizeof pose);
        for (int v = 3; v < 6; v++)
            for (int c = 0; c < 3; c++)
                pose[3 * v + c] += cases[k].shift[c];
        for (int i = 0; i < 18; i++)
            displacement[i] = pose[i] - rest[i];
        solver->mode = VEBS_VE_MODE_SOURCE_RELATIVE;
        vebs__vedge_offsets(solver, sys, &shape, NULL, g);
        for (int c = 0; c < 3; c++)
            assert_true(fabs(sign * (g[c] + sign * e0[c]) - cases[k].source_relative[c]) < 1e-14);
        solver->mode = VEBS_VE_MODE_CLOSING_RELATIVE;
        vebs__vedge_offsets(solver, sys, &shape, NULL, g);
        for (int c = 0; c < 3; c++)
            assert_true(fabs(sign * (g[c] + sign * e0[c]) - cases[k].closing_relative[c]) < 1e-14);
    }
    /* Gradient: the upper triangle turns 90 degrees about z (S = R there, I on the lower one):
     * g = 1/2 (I + R) e0 = 1/2 ((1, 0, -1) + (0, 1, -1)) = (0.5, 0.5, -1). */
    memcpy(pose, rest, sizeof pose);
    for (int v = 3; v < 6; v++) {
        double x = rest[3 * v], y = rest[3 * v + 1];
        pose[3 * v] = -y;
        pose[3 * v + 1] = x;
    }
    for (int i = 0; i < 18; i++)
        displacement[i] = pose[i] - rest[i];
    double offsets[18];
    vebs__gradient_offsets(solver, &shape, offsets);
    solver->mode = VEBS_VE_MODE_GRADIENT;
    vebs__vedge_offsets(solver, sys, &shape, offsets, g);
    const double expected[3] = {0.5, 0.5, -1};
    for (int c = 0; c < 3; c++)
        assert_true(fabs(sign * (g[c] + sign * e0[c]) - expected[c]) < 1e-14);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(source);
    vebs_mesh_destroy(tgt);
}

/* A degenerate target triangle is left out and counted; a source triangle collapsing to a point gives
 * finite results; NaN never comes out. */
static void test_degenerate_and_collapsed(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 4, 0, 1);
    /* Make target triangle 0 degenerate: move its third vertex onto its first edge's midpoint. */
    layers T = S.tgt;
    double *p = malloc(3 * T.n * sizeof *p);
    memcpy(p, T.p, 3 * T.n * sizeof *p);
    const uint32_t *t0 = T.t;
    for (int c = 0; c < 3; c++)
        p[3 * t0[2] + c] = 0.5 * (p[3 * t0[0] + c] + p[3 * t0[1] + c]);
    /* That moves a vertex shared with other triangles: count them against the mesh's own rule. */
    vebs_mesh *target = mesh_of(&T, p);
    int64_t mesh_degenerate = 0, solver_degenerate = 0;
    CHECK_OK(vebs_mesh_get_i64(target, VEBS_MESH_DEGENERATE_TRIANGLE_COUNT, &mesh_degenerate));
    assert_true(mesh_degenerate >= 1);
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_corr_identity(NULL, S.source, target, &corr));
    CHECK_OK(vebs_solver_create(NULL, S.source, target, corr, &solver));
    CHECK_OK(vebs_solver_get_i64(solver, VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT, &solver_degenerate));
    assert_int_equal(solver_degenerate, mesh_degenerate);
    uint8_t *flags = malloc(T.m);
    assert_int_equal(vebs_solver_copy_triangle_flags(solver, flags, T.m - 1), VEBS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(vebs_solver_copy_triangle_flags(solver, flags, T.m));
    assert_int_equal(flags[0], 1);
    uint32_t flagged = 0;
    for (uint32_t t = 0; t < T.m; t++)
        flagged += flags[t];
    assert_int_equal(flagged, solver_degenerate);
    assert_int_equal(vebs_solver_assemble(solver), VEBS_WARNING_DEGENERATE);
    int32_t assembled = 0;
    CHECK_OK(vebs_solver_get_i32(solver, VEBS_SOLVER_ASSEMBLED, &assembled));
    assert_int_equal(assembled, 1);
    /* A pose collapsing source triangles 0 and 5 to points, and the whole upper layer onto a line. */
    double *pose = malloc(3 * T.n * sizeof *pose), *out = malloc(3 * T.n * sizeof *out);
    memcpy(pose, S.src.p, 3 * T.n * sizeof *pose);
    for (int k = 0; k < 2; k++) {
        const uint32_t *tri = S.src.t + 3 * (k ? 5 : 0);
        for (int i = 1; i < 3; i++)
            memcpy(pose + 3 * tri[i], pose + 3 * tri[0], 3 * sizeof(double));
    }
    for (uint32_t v = T.half; v < T.n; v++)
        pose[3 * v + 1] = 0, pose[3 * v + 2] = 1;
    for (int mode = VEBS_VE_MODE_GRADIENT; mode <= VEBS_VE_MODE_CLOSING_RELATIVE; mode++) {
        CHECK_OK(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, mode));
        CHECK_OK(vebs_solver_solve(solver, pose, T.n, 24, VEBS_TYPE_FLOAT64, NULL, out, T.n, 24, VEBS_TYPE_FLOAT64));
        for (uint32_t i = 0; i < 3 * T.n; i++)
            assert_true(isfinite(out[i]));
    }
    /* The rest pose still gives the (degenerate) target rest back. */
    CHECK_OK(vebs_solver_solve(solver, S.src.p, T.n, 24, VEBS_TYPE_FLOAT64, NULL, out, T.n, 24, VEBS_TYPE_FLOAT64));
    assert_memory_equal(out, p, 3 * T.n * sizeof *out);
    /* Coordinates whose products overflow: VEBS_ERROR_NUMERICAL, never NaN in silence. */
    for (uint32_t i = 0; i < 3 * T.n; i++)
        pose[i] = S.src.p[i] * 1e200;
    assert_int_equal(vebs_solver_solve(solver, pose, T.n, 24, VEBS_TYPE_FLOAT64, NULL, out, T.n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NUMERICAL);
    assert_non_null(strstr(vebs_last_error_message(), "not finite"));
    free(flags), free(pose), free(out), free(p);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(target);
    setup_free(&S);
}

static void test_pins(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 5, 0, 2);
    uint32_t n = S.tgt.n;
    double *pose = malloc(3 * n * sizeof *pose), *out = malloc(3 * n * sizeof *out);
    random_pose(&S, 3, pose);
    const uint32_t pins[4] = {5, 0, S.tgt.half + 3, n - 1};
    CHECK_OK(vebs_solver_set_pins(S.solver, pins, 4));
    CHECK_OK(vebs_solver_assemble(S.solver));
    int64_t unknowns = 0;
    CHECK_OK(vebs_solver_get_i64(S.solver, VEBS_SOLVER_UNKNOWN_COUNT, &unknowns));
    assert_int_equal(unknowns, n - 4);
    /* Given values hold exactly. */
    double values[12];
    for (int i = 0; i < 12; i++)
        values[i] = 0.25 * i - 1;
    solve(&S, pose, values, out);
    for (int i = 0; i < 4; i++)
        for (int c = 0; c < 3; c++)
            assert_true(out[3 * pins[i] + c] == values[3 * i + c]);
    /* Default values: rest position plus the source point's displacement. */
    solve(&S, pose, NULL, out);
    for (int i = 0; i < 4; i++)
        for (int c = 0; c < 3; c++)
            assert_true(fabs(out[3 * pins[i] + c] - (S.tgt.p[3 * pins[i] + c] + pose[3 * pins[i] + c] -
                                                      S.src.p[3 * pins[i] + c])) < 1e-15);
    /* A batch of six shapes with given pins (built in lanes of up to four): every shape is its own
     * single solve (to rounding: the solve's column count differs) and keeps its pins exactly. */
    enum { BATCH = 6 };
    double *poses = malloc(BATCH * 3 * (size_t)n * sizeof *poses), *batch = malloc(BATCH * 3 * (size_t)n * sizeof *batch);
    double batch_pins[BATCH * 12];
    assert_true(poses && batch);
    for (int k = 0; k < BATCH; k++) {
        random_pose(&S, 10 + (uint64_t)k, poses + 3 * (size_t)n * k);
        for (int i = 0; i < 12; i++)
            batch_pins[12 * k + i] = 0.1 * k - 0.05 * i;
    }
    CHECK_OK(vebs_solver_solve_batch(S.solver, BATCH, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, batch_pins,
                                     batch, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    for (int k = 0; k < BATCH; k++) {
        const double *shape = batch + 3 * (size_t)n * k;
        solve(&S, poses + 3 * (size_t)n * k, batch_pins + 12 * k, out);
        assert_true(max_abs_diff(out, shape, 3 * n) <= 1e-12);
        for (int i = 0; i < 4; i++)
            for (int c = 0; c < 3; c++)
                assert_true(shape[3 * pins[i] + c] == batch_pins[12 * k + 3 * i + c]);
    }
    free(poses), free(batch);
    /* Errors name what is wrong. */
    const uint32_t twice[3] = {1, 2, 1}, outside[1] = {n};
    assert_int_equal(vebs_solver_set_pins(S.solver, twice, 3), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 1 is pinned twice"));
    assert_int_equal(vebs_solver_set_pins(S.solver, outside, 1), VEBS_ERROR_OUT_OF_RANGE);
    values[4] = NAN;
    assert_int_equal(vebs_solver_solve(S.solver, pose, n, 24, VEBS_TYPE_FLOAT64, values, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "pin 1"));
    /* Every vertex pinned: nothing to solve, the pins come back. */
    uint32_t *all = malloc(n * sizeof *all);
    for (uint32_t v = 0; v < n; v++)
        all[v] = v;
    CHECK_OK(vebs_solver_set_pins(S.solver, all, n));
    CHECK_OK(vebs_solver_assemble(S.solver));
    solve(&S, pose, NULL, out);
    for (uint32_t i = 0; i < 3 * n; i++)
        assert_true(fabs(out[i] - (S.tgt.p[i] + pose[i] - S.src.p[i])) < 1e-15);
    free(all), free(pose), free(out);
    setup_free(&S);
}

static void test_statuses(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 4, 0, 1);
    uint32_t n = S.tgt.n;
    double *out = malloc(3 * n * sizeof *out);
    int32_t v32 = -1;
    double v64 = -1;
    int64_t v = -1;
    /* Defaults. */
    CHECK_OK(vebs_solver_get_f64(S.solver, VEBS_SOLVER_ALPHA, &v64));
    assert_true(v64 == 1);
    CHECK_OK(vebs_solver_get_f64(S.solver, VEBS_SOLVER_EPS, &v64));
    assert_true(v64 == 1e-3);
    CHECK_OK(vebs_solver_get_i32(S.solver, VEBS_SOLVER_VE_MODE, &v32));
    assert_int_equal(v32, VEBS_VE_MODE_CLOSING_RELATIVE);
    CHECK_OK(vebs_solver_get_i32(S.solver, VEBS_SOLVER_ASSEMBLED, &v32));
    assert_int_equal(v32, 0);
    CHECK_OK(vebs_solver_get_i64(S.solver, VEBS_SOLVER_VEDGE_COUNT, &v));
    assert_int_equal(v, S.pair_count);
    /* Not assembled. */
    assert_int_equal(vebs_solver_solve(S.solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NOT_ASSEMBLED);
    assert_int_equal(vebs_solver_solve_batch(S.solver, 2, S.src.p, n, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 0, 24,
                                             VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NOT_ASSEMBLED);
    CHECK_OK(vebs_solver_assemble(S.solver));
    CHECK_OK(vebs_solver_get_i64(S.solver, VEBS_SOLVER_UNKNOWN_COUNT, &v));
    assert_int_equal(v, n);
    CHECK_OK(vebs_solver_get_i64(S.solver, VEBS_SOLVER_NONZERO_COUNT, &v));
    assert_true(v >= n);
    /* What enters the matrix makes it stale; the mode and unchanged values do not. */
    CHECK_OK(vebs_solver_set_i32(S.solver, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_GRADIENT));
    CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_ALPHA, 1));
    CHECK_OK(vebs_solver_solve(S.solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
    for (int what = 0; what < 4; what++) {
        const uint32_t pin = 3;
        switch (what) {
        case 0: CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_ALPHA, 2)); break;
        case 1: CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_EPS, 1e-2)); break;
        case 2: CHECK_OK(vebs_solver_set_vedges(S.solver, NULL)); break;
        default: CHECK_OK(vebs_solver_set_pins(S.solver, &pin, 1)); break;
        }
        CHECK_OK(vebs_solver_get_i32(S.solver, VEBS_SOLVER_ASSEMBLED, &v32));
        assert_int_equal(v32, 0);
        assert_int_equal(vebs_solver_solve(S.solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24,
                                           VEBS_TYPE_FLOAT64),
                         VEBS_ERROR_STALE);
        CHECK_OK(vebs_solver_assemble(S.solver));
        CHECK_OK(vebs_solver_solve(S.solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
    }
    CHECK_OK(vebs_solver_get_i64(S.solver, VEBS_SOLVER_VEDGE_COUNT, &v));
    assert_int_equal(v, 0);
    /* Parameters: keys, bounds, values. */
    double lo, hi;
    CHECK_OK(vebs_solver_bounds_f64(VEBS_SOLVER_EPS, &lo, &hi));
    assert_true(lo == 0 && hi >= 1);
    assert_int_equal(vebs_solver_bounds_f64(77, &lo, &hi), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_solver_set_f64(S.solver, VEBS_SOLVER_ALPHA, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_solver_set_f64(S.solver, VEBS_SOLVER_EPS, NAN), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_solver_set_f64(S.solver, 99, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_solver_set_i32(S.solver, VEBS_SOLVER_VE_MODE, 5), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_solver_set_i32(S.solver, 99, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_solver_get_i64(S.solver, 99, &v), VEBS_ERROR_UNKNOWN_KEY);
    /* Arrays. */
    assert_int_equal(vebs_solver_solve(S.solver, S.src.p, n - 1, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24,
                                       VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_MISMATCH);
    assert_int_equal(vebs_solver_solve(S.solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n - 1, 24,
                                       VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_solver_solve(S.solver, S.src.p, n, 8, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_solver_solve(S.solver, NULL, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_solver_solve_batch(S.solver, 2, S.src.p, n, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, 24,
                                             VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_INVALID_ARGUMENT);
    double *bad = malloc(3 * n * sizeof *bad);
    memcpy(bad, S.src.p, 3 * n * sizeof *bad);
    bad[3 * 7 + 1] = INFINITY;
    assert_int_equal(vebs_solver_solve(S.solver, bad, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 7"));
    /* eps = 0 without pins leaves both layers' translations free (edges were removed above). */
    CHECK_OK(vebs_solver_set_pins(S.solver, NULL, 0));
    CHECK_OK(vebs_solver_set_f64(S.solver, VEBS_SOLVER_EPS, 0));
    assert_int_equal(vebs_solver_assemble(S.solver), VEBS_ERROR_NOT_POSITIVE_DEFINITE);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 0 has no pinned vertex"));
    /* One pin fixes the lower layer only; the upper layer is named. */
    const uint32_t pin = 2;
    CHECK_OK(vebs_solver_set_pins(S.solver, &pin, 1));
    assert_int_equal(vebs_solver_assemble(S.solver), VEBS_ERROR_NOT_POSITIVE_DEFINITE);
    char expected[96];
    snprintf(expected, sizeof expected, "vertex %u has no pinned vertex", S.tgt.half);
    assert_non_null(strstr(vebs_last_error_message(), expected));
    /* A failed assembly keeps the solver stale. */
    assert_int_equal(vebs_solver_solve(S.solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_STALE);
    /* Creation checks. */
    vebs_solver *other = (vebs_solver *)0x1;
    assert_int_equal(vebs_solver_create(NULL, S.target, S.source, S.corr, &other), VEBS_ERROR_MISMATCH);
    assert_null(other);
    assert_int_equal(vebs_solver_create(NULL, S.source, S.target, NULL, &other), VEBS_ERROR_INVALID_ARGUMENT);
    layers small = make_layers(3, 1, 0.1, 4, 0);
    vebs_mesh *small_mesh = mesh_of(&small, NULL);
    vebs_corr *corr = NULL;
    assert_int_equal(vebs_corr_identity(NULL, S.source, small_mesh, &corr), VEBS_ERROR_MISMATCH);
    vebs_vedges *ve = NULL;
    const uint32_t pair[2] = {0, 1};
    CHECK_OK(vebs_vedges_from_pairs(NULL, small_mesh, pair, 1, &ve));
    assert_int_equal(vebs_solver_set_vedges(S.solver, ve), VEBS_ERROR_MISMATCH);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(small_mesh);
    free_layers(&small);
    /* Correspondence queries. */
    CHECK_OK(vebs_corr_get_i64(S.corr, VEBS_CORR_PAIR_COUNT, &v));
    assert_int_equal(v, S.tgt.m);
    uint32_t *pairs = malloc(2 * S.tgt.m * sizeof *pairs);
    assert_int_equal(vebs_corr_copy_pairs(S.corr, pairs, S.tgt.m - 1), VEBS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(vebs_corr_copy_pairs(S.corr, pairs, S.tgt.m));
    for (uint32_t t = 0; t < S.tgt.m; t++)
        assert_true(pairs[2 * t] == t && pairs[2 * t + 1] == t);
    assert_int_equal(vebs_corr_get_i64(S.corr, 5, &v), VEBS_ERROR_UNKNOWN_KEY);
    vebs_solver_destroy(NULL);
    vebs_corr_destroy(NULL);
    free(pairs), free(bad), free(out);
    setup_free(&S);
}

/* Handles may go in any order: the solver keeps meshes, correspondence and context alive. */
static void test_lifetimes(void **state)
{
    (void)state;
    setup S;
    setup_make(&S, 4, 0, 1);
    uint32_t n = S.tgt.n;
    double *out = malloc(3 * n * sizeof *out);
    vebs_solver *solver = S.solver;
    S.solver = NULL;
    vebs_corr_destroy(S.corr), S.corr = NULL;
    vebs_mesh_destroy(S.source), S.source = NULL;
    vebs_mesh_destroy(S.target), S.target = NULL;
    vebs_vedges_destroy(S.ve), S.ve = NULL;
    CHECK_OK(vebs_solver_assemble(solver));
    CHECK_OK(vebs_solver_solve(solver, S.src.p, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
    assert_memory_equal(out, S.tgt.p, 3 * n * sizeof *out);
    vebs_solver_destroy(solver);
    free(out);
    setup_free(&S);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_identity_pose),
        cmocka_unit_test(test_similarity_exact),
        cmocka_unit_test(test_affine_same_shape),
        cmocka_unit_test(test_eps_convergence),
        cmocka_unit_test(test_optimality),
        cmocka_unit_test(test_modes_by_hand),
        cmocka_unit_test(test_degenerate_and_collapsed),
        cmocka_unit_test(test_pins),
        cmocka_unit_test(test_statuses),
        cmocka_unit_test(test_lifetimes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
