/* The similarity alignment (docs/energy.md, "Units and pose"): vebs_similarity_estimate recovers a
 * known similarity exactly and refuses mirrors and points on a line; a target that is a scaled,
 * turned and moved copy of the source transfers every pose to the same map of the pose (analytic:
 * in the working frame target and source coincide); and on the ICT head, thin_cheek_a scaled by 10
 * and by 0.01, turned by a random rotation and moved by 1000 units gives, for plain transfer and
 * each virtual-edge mode, the unmoved results mapped by the same similarity within 1e-6 of the
 * bounding-box diagonal (the default aligns the moved copies; thin_cheek_a as shipped is within its
 * dead zone, so the unmoved reference is solved with VEBS_ALIGN_ALWAYS, in the same frame). */
#include "common.h"
#include "test_rand.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double scale, R[9], t[3];
} sim;

/* A rotation from a unit quaternion made of seeded uniform numbers. */
static sim make_sim(uint64_t seed, double scale, double move)
{
    sim T;
    uint64_t rng = seed;
    double q[4], len = 0;
    for (int i = 0; i < 4; i++) {
        q[i] = test_rand_uniform(&rng) - 0.5;
        len += q[i] * q[i];
    }
    len = sqrt(len);
    double w = q[0] / len, x = q[1] / len, y = q[2] / len, z = q[3] / len;
    double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                   2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                   2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
    memcpy(T.R, R, sizeof R);
    T.scale = scale;
    double d[3] = {0.6, -0.64, 0.48}; /* unit */
    for (int c = 0; c < 3; c++)
        T.t[c] = move * d[c];
    return T;
}

static void apply(const sim *T, const double *x, uint32_t n, double *y)
{
    for (uint32_t v = 0; v < n; v++) {
        const double *p = x + 3 * (size_t)v;
        double r[3];
        for (int c = 0; c < 3; c++)
            r[c] = T->scale * (T->R[3 * c] * p[0] + T->R[3 * c + 1] * p[1] + T->R[3 * c + 2] * p[2]) + T->t[c];
        memcpy(y + 3 * (size_t)v, r, sizeof r);
    }
}

static double max_distance(const double *a, const double *b, uint32_t n)
{
    double worst = 0;
    for (uint32_t v = 0; v < n; v++) {
        double dx = a[3 * v] - b[3 * v], dy = a[3 * v + 1] - b[3 * v + 1], dz = a[3 * v + 2] - b[3 * v + 2];
        worst = fmax(worst, sqrt(dx * dx + dy * dy + dz * dz));
    }
    return worst;
}

static double diagonal(const double *p, uint32_t n)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t v = 0; v < n; v++)
        for (int c = 0; c < 3; c++)
            lo[c] = fmin(lo[c], p[3 * v + c]), hi[c] = fmax(hi[c], p[3 * v + c]);
    return sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

static void test_estimate(void **state)
{
    (void)state;
    enum { N = 40 };
    double from[3 * N], to[3 * N], weights[N], out[13];
    uint64_t rng = 7;
    for (int i = 0; i < 3 * N; i++)
        from[i] = test_rand_uniform(&rng) * 4 - 2;
    for (int i = 0; i < N; i++)
        weights[i] = 0.5 + test_rand_uniform(&rng);
    sim T = make_sim(3, 12.5, 1000);
    apply(&T, from, N, to);
    CHECK_OK(vebs_similarity_estimate(from, to, weights, N, out));
    assert_true(fabs(out[0] - T.scale) <= 1e-12 * T.scale);
    for (int i = 0; i < 9; i++)
        assert_true(fabs(out[1 + i] - T.R[i]) <= 1e-12);
    for (int i = 0; i < 3; i++)
        assert_true(fabs(out[10 + i] - T.t[i]) <= 1e-9);
    /* Weights matter when the points do not fit exactly: a point of weight 0 is ignored. */
    double moved[3 * N];
    memcpy(moved, to, sizeof moved);
    moved[0] += 500;
    weights[0] = 0;
    CHECK_OK(vebs_similarity_estimate(from, moved, weights, N, out));
    assert_true(fabs(out[0] - T.scale) <= 1e-12 * T.scale);
    /* A mirror: negate x of the target; the message names the x axis. */
    sim I = make_sim(3, 2, 5);
    memset(I.R, 0, sizeof I.R);
    I.R[0] = I.R[4] = I.R[8] = 1;
    apply(&I, from, N, to);
    for (int i = 0; i < N; i++)
        to[3 * i] = -to[3 * i];
    assert_int_equal(vebs_similarity_estimate(from, to, NULL, N, out), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "mirrored"));
    assert_non_null(strstr(vebs_last_error_message(), "flip the x axis"));
    for (int i = 0; i < N; i++)
        to[3 * i] = -to[3 * i], to[3 * i + 2] = -to[3 * i + 2];
    assert_int_equal(vebs_similarity_estimate(from, to, NULL, N, out), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "flip the z axis"));
    /* Points on a line, too few points, non-finite points. */
    double line[3 * N];
    for (int i = 0; i < N; i++)
        line[3 * i] = i, line[3 * i + 1] = 2.0 * i, line[3 * i + 2] = -1.0 * i;
    assert_int_equal(vebs_similarity_estimate(line, to, NULL, N, out), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "one line"));
    assert_int_equal(vebs_similarity_estimate(from, line, NULL, N, out), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_similarity_estimate(from, to, NULL, 2, out), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "at least 3"));
    from[4] = NAN;
    assert_int_equal(vebs_similarity_estimate(from, to, NULL, N, out), VEBS_ERROR_NON_FINITE);
}

/* Target = T(source) on a grid with a bump: in the working frame it is the source itself, so every
 * pose P transfers to T(P) in every mode, with the virtual edges and the anchor in the same frame. */
static void test_copy_of_source(void **state)
{
    (void)state;
    vebs_mesh *source = test_quad_grid(12, 9, 0);
    uint32_t n = 0;
    double *p = test_positions(source, &n);
    for (uint32_t v = 0; v < n; v++)
        p[3 * v + 2] = 0.3 * sin(p[3 * v]) * cos(0.7 * p[3 * v + 1]);
    vebs_mesh *src = NULL, *tgt = NULL;
    CHECK_OK(vebs_mesh_with_positions(source, p, n, 24, VEBS_TYPE_FLOAT64, &src));
    sim T = make_sim(11, 0.01, 1000);
    double *q = malloc(3 * (size_t)n * sizeof *q), *pose = malloc(3 * (size_t)n * sizeof *pose);
    double *expected = malloc(3 * (size_t)n * sizeof *expected), *out = malloc(3 * (size_t)n * sizeof *out);
    apply(&T, p, n, q);
    CHECK_OK(vebs_mesh_with_positions(source, q, n, 24, VEBS_TYPE_FLOAT64, &tgt));
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_corr_identity(NULL, src, tgt, &corr));
    CHECK_OK(vebs_solver_create(NULL, src, tgt, corr, &solver));
    double a[13], angle = 0, scale = 0;
    CHECK_OK(vebs_solver_copy_alignment(solver, a, 13));
    CHECK_OK(vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_SCALE, &scale));
    CHECK_OK(vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_ANGLE, &angle));
    assert_true(fabs(scale - 0.01) <= 1e-14);
    assert_true(fabs(a[0] - scale) == 0);
    double expected_angle = acos((T.R[0] + T.R[4] + T.R[8] - 1) / 2) * 180 / 3.14159265358979323846;
    assert_true(fabs(angle - expected_angle) <= 1e-9);
    for (int i = 0; i < 9; i++)
        assert_true(fabs(a[1 + i] - T.R[i]) <= 1e-12);
    /* Virtual edges between rows 2 apart (not mesh edges). */
    uint32_t pairs[2 * 64], count = 0;
    for (uint32_t x = 1; x < 12 && count < 64; x += 2)
        pairs[2 * count] = 3 * 13 + x, pairs[2 * count + 1] = 5 * 13 + x, count++;
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_from_pairs(NULL, tgt, pairs, count, &ve));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    CHECK_OK(vebs_solver_assemble(solver));
    uint64_t rng = 5;
    for (uint32_t v = 0; v < n; v++) {
        const double *r = p + 3 * (size_t)v;
        pose[3 * v] = r[0] + 0.2 * sin(r[1]) + 0.01 * test_rand_uniform(&rng);
        pose[3 * v + 1] = r[1] + 0.1 * r[0] * r[2];
        pose[3 * v + 2] = r[2] - 0.4 * (r[1] > 4) + 0.01 * test_rand_uniform(&rng);
    }
    apply(&T, pose, n, expected);
    double size = diagonal(q, n);
    /* The gradient mode's targets 1/2 (Sbar_a + Sbar_b) e0 are not the pose's edges: only the two
     * relative modes (u0 = e0, ratio 1, so g = e0 + d) reproduce the pose exactly. */
    for (int mode = VEBS_VE_MODE_SOURCE_RELATIVE; mode <= VEBS_VE_MODE_CLOSING_RELATIVE; mode++) {
        CHECK_OK(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, mode));
        CHECK_OK(vebs_solver_solve(solver, pose, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
        double error = max_distance(out, expected, n) / size;
        print_message("mode %d: %.3g of the diagonal from T(pose)\n", mode, error);
        assert_true(error <= 1e-9);
    }
    /* Without the alignment the scaled target cannot follow the pose (the anchor pulls it by
     * template-sized displacements): the test above is not vacuous. */
    CHECK_OK(vebs_solver_set_i32(solver, VEBS_SOLVER_ALIGN, VEBS_ALIGN_NONE));
    assert_int_equal(vebs_solver_solve(solver, pose, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NOT_ASSEMBLED);
    CHECK_OK(vebs_solver_assemble(solver));
    CHECK_OK(vebs_solver_solve(solver, pose, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
    assert_true(max_distance(out, expected, n) / size > 1e-3);
    /* A mirrored target: created, but assembling with the alignment on says which axis to flip. */
    for (uint32_t v = 0; v < n; v++)
        q[3 * v + 1] = -q[3 * v + 1];
    vebs_mesh *mirrored = NULL;
    vebs_corr *mc = NULL;
    vebs_solver *ms = NULL;
    CHECK_OK(vebs_mesh_with_positions(source, q, n, 24, VEBS_TYPE_FLOAT64, &mirrored));
    CHECK_OK(vebs_corr_identity(NULL, src, mirrored, &mc));
    CHECK_OK(vebs_solver_create(NULL, src, mirrored, mc, &ms));
    assert_int_equal(vebs_solver_assemble(ms), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "mirrored"));
    assert_non_null(strstr(vebs_last_error_message(), "VEBS_ALIGN_NONE"));
    vebs_solver_destroy(ms), vebs_corr_destroy(mc), vebs_mesh_destroy(mirrored);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(src), vebs_mesh_destroy(tgt), vebs_mesh_destroy(source);
    free(p), free(q), free(pose), free(expected), free(out);
}

/* ---- ICT --------------------------------------------------------------------------------------- */

#define SHAPES 3
static const char *const NAMES[SHAPES] = {"jawOpen", "mouthPucker", "mouthFunnel"};


/* Results of plain transfer (slot 0) and the three virtual-edge modes (slots 1..3) for SHAPES shapes,
 * with the virtual edges `pairs` (detected on the unmoved target), under VEBS_SOLVER_ALIGN `align`;
 * `expect_aligned` is the expected VEBS_SOLVER_ALIGNED. */
static void transfer_all(vebs_context *ctx, const vebs_mesh *rest, const vebs_mesh *target, const double *shapes,
                         uint32_t n, int32_t align, int32_t expect_aligned, double *out, double *scale, int64_t *edge_count,
                         uint32_t **pairs)
{
    uint64_t bytes = 24 * (uint64_t)n;
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_corr_identity(ctx, rest, target, &corr));
    CHECK_OK(vebs_solver_create(ctx, rest, target, corr, &solver));
    CHECK_OK(vebs_solver_set_i32(solver, VEBS_SOLVER_ALIGN, align));
    int32_t applied = -1;
    CHECK_OK(vebs_solver_get_i32(solver, VEBS_SOLVER_ALIGNED, &applied));
    assert_int_equal(applied, expect_aligned);
    /* Virtual edges detected in the working frame, as `vebs transfer` does. */
    double *working = malloc(3 * (size_t)n * sizeof *working);
    vebs_mesh *aligned = NULL;
    CHECK_OK(vebs_solver_copy_working_target(solver, working, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_mesh_with_positions(target, working, n, 24, VEBS_TYPE_FLOAT64, &aligned));
    free(working);
    CHECK_OK(vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_SCALE, scale));
    CHECK_OK(vebs_solver_assemble(solver));
    CHECK_OK(vebs_solver_solve_batch(solver, SHAPES, shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, n, bytes, 24,
                                     VEBS_TYPE_FLOAT64));
    ve = test_default_vedges(ctx, aligned);
    int64_t detected = 0;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &detected));
    if (*pairs == NULL) {
        *edge_count = detected;
        *pairs = malloc(2 * (size_t)detected * sizeof **pairs);
        CHECK_OK(vebs_vedges_copy_pairs(ve, *pairs, (uint32_t)detected));
    } else {
        /* Detection decides near-threshold pairs on rounding: the moved target's own set differs by
         * a few edges of thousands; the solver's invariance is checked on the same set. */
        print_message("detected on the moved target: %lld virtual edges, %lld on the unmoved\n", (long long)detected,
                      (long long)*edge_count);
        assert_true(llabs(detected - *edge_count) <= *edge_count / 200);
        vebs_vedges_destroy(ve);
        CHECK_OK(vebs_vedges_from_pairs(ctx, target, *pairs, (uint32_t)*edge_count, &ve));
    }
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    vebs_mesh_destroy(aligned);
    CHECK_OK(vebs_solver_assemble(solver));
    for (int mode = VEBS_VE_MODE_GRADIENT; mode <= VEBS_VE_MODE_CLOSING_RELATIVE; mode++) {
        CHECK_OK(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, mode));
        CHECK_OK(vebs_solver_solve_batch(solver, SHAPES, shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL,
                                         out + (size_t)mode * SHAPES * 3 * n, n, bytes, 24, VEBS_TYPE_FLOAT64));
    }
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
}

static void test_ict_moved(void **state)
{
    (void)state;
    if (test_require_ict() == NULL)
        skip();
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0));
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *rest = test_load_obj(path);
    free(path);
    path = test_ict_path("targets/thin_cheek_a.obj");
    vebs_mesh *target = test_load_obj(path);
    free(path);
    uint32_t n = 0;
    double *x0 = test_positions(target, &n);
    double *shapes = test_ict_shapes(NAMES, SHAPES, n);
    size_t all = 4 * SHAPES * 3 * (size_t)n;
    double *base = malloc(all * sizeof *base), *moved_out = malloc(all * sizeof *moved_out);
    double *mapped = malloc(3 * (size_t)n * sizeof *mapped), *moved = malloc(3 * (size_t)n * sizeof *moved);
    double base_scale = 0, moved_scale = 0;
    int64_t edges = 0, moved_edges = 0;
    uint32_t *pairs = NULL;
    /* As shipped, thin_cheek_a (another person of the template's model) is within VEBS_ALIGN_AUTO's
     * dead zone: the default solves it as given. The moved copies are clearly away, so the default
     * aligns them; the unmoved reference is solved in the same frame (VEBS_ALIGN_ALWAYS). */
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    int32_t applied = -1;
    CHECK_OK(vebs_corr_identity(ctx, rest, target, &corr));
    CHECK_OK(vebs_solver_create(ctx, rest, target, corr, &solver));
    CHECK_OK(vebs_solver_get_i32(solver, VEBS_SOLVER_ALIGNED, &applied));
    assert_int_equal(applied, 0);
    vebs_solver_destroy(solver), vebs_corr_destroy(corr);
    transfer_all(ctx, rest, target, shapes, n, VEBS_ALIGN_ALWAYS, 1, base, &base_scale, &edges, &pairs);
    print_message("thin_cheek_a as shipped: estimated scale %.6f\n", base_scale);
    assert_true(fabs(base_scale - 1) < 0.05);
    const double scales[2] = {10, 0.01};
    for (int k = 0; k < 2; k++) {
        sim T = make_sim(1234 + k, scales[k], 1000);
        apply(&T, x0, n, moved);
        vebs_mesh *mt = NULL;
        CHECK_OK(vebs_mesh_with_positions(target, moved, n, 24, VEBS_TYPE_FLOAT64, &mt));
        moved_edges = edges;
        transfer_all(ctx, rest, mt, shapes, n, VEBS_ALIGN_AUTO, 1, moved_out, &moved_scale, &moved_edges, &pairs);
        assert_true(fabs(moved_scale / base_scale - scales[k]) <= 1e-9 * scales[k]);
        double size = diagonal(moved, n), worst = 0;
        for (int slot = 0; slot < 4; slot++)
            for (int s = 0; s < SHAPES; s++) {
                size_t at = ((size_t)slot * SHAPES + s) * 3 * n;
                apply(&T, base + at, n, mapped);
                double e = max_distance(moved_out + at, mapped, n) / size;
                worst = fmax(worst, e);
                if (e > 1e-6)
                    fail_msg("scale %g, %s, %s: %.3g of the diagonal from the mapped unmoved result", scales[k],
                             slot ? (slot == 1 ? "gradient" : slot == 2 ? "source-relative" : "closing-relative")
                                  : "plain",
                             NAMES[s], e);
            }
        print_message("scale %g, turned and moved by 1000: worst %.3g of the bounding-box diagonal\n", scales[k],
                      worst);
        vebs_mesh_destroy(mt);
    }
    free(base), free(moved_out), free(mapped), free(moved), free(shapes), free(x0), free(pairs);
    vebs_mesh_destroy(target), vebs_mesh_destroy(rest);
    vebs_context_destroy(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_estimate),
        cmocka_unit_test(test_copy_of_source),
        cmocka_unit_test(test_ict_moved),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
