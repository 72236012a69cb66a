/* The transfer on the real ICT head onto targets/thin_cheek_a.obj and targets/identity_b.obj with the
 * product defaults (automatic tau_d, thinning at 0.4 x the mean target edge, CLOSING_RELATIVE, alpha 1,
 * eps 1e-3): the rest pose gives the target back exactly; every result is finite (PupilDilate collapses
 * triangles); with virtual edges no shape has skin (0-9408) against mouth-socket (11248-13293)
 * intersecting pairs that its source shape lacks, while plain transfer has them on jawOpen and
 * mouthPucker of the thin-cheeked target; the lip opening of jawOpen and mouthFunnel (inner lip
 * midpoints 5533 and 5517, landmarks 62 and 66 of vertex_indices.json) stays within 5% of plain
 * transfer's; and `vebs transfer` writes the same results and a report. The one-sided mode on
 * thin_cheek_a and identity_b: no part-pair class worse than plain transfer, the skin near plain
 * transfer's (issue 22; check_one_sided). */
#include "common.h"

#include "ict_expressions.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define UPPER_LIP 5533u
#define LOWER_LIP 5517u
#define SKIN 0
#define MOUTH_SOCKET 2

typedef struct {
    uint32_t n, count;
    char **names;
    double *shapes;
    vebs_mesh *rest;
    int32_t *parts;
} head;

static vebs_context *g_ctx; /* all cores: results do not depend on it */

static head load_head(void)
{
    head h;
    memset(&h, 0, sizeof h);
    char *dir = test_ict_path("FaceXModel");
    h.names = ict_expressions_list(dir, &h.count);
    assert_non_null(h.names);
    assert_int_equal(h.count, 57);
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    h.rest = test_load_obj(path);
    free(path);
    int64_t n = 0;
    CHECK_OK(vebs_mesh_get_i64(h.rest, VEBS_MESH_VERTEX_COUNT, &n));
    h.n = (uint32_t)n;
    h.shapes = malloc(3 * (size_t)h.n * h.count * sizeof *h.shapes);
    assert_non_null(h.shapes);
    for (uint32_t s = 0; s < h.count; s++) {
        char name[4096];
        snprintf(name, sizeof name, "%s/%s.obj", dir, h.names[s]);
        vebs_mesh *m = test_load_obj(name);
        CHECK_OK(vebs_mesh_copy_positions(m, h.shapes + 3 * (size_t)h.n * s, h.n, 24, VEBS_TYPE_FLOAT64));
        vebs_mesh_destroy(m);
    }
    free(dir);
    char parts[4096];
    snprintf(parts, sizeof parts, "%s/ict-facekit/parts.txt", getenv("VEBS_DATA_DIR"));
    h.parts = malloc(h.n * sizeof *h.parts);
    uint32_t count = 0;
    CHECK_OK(vebs_labels_read(g_ctx, parts, h.parts, h.n, &count));
    assert_int_equal(count, h.n);
    return h;
}

static void head_free(head *h)
{
    ict_expressions_free(h->names, h->count);
    free(h->shapes), free(h->parts);
    vebs_mesh_destroy(h->rest);
}

static uint32_t shape_index(const head *h, const char *name)
{
    for (uint32_t s = 0; s < h->count; s++)
        if (strcmp(h->names[s], name) == 0)
            return s;
    fail_msg("no shape %s", name);
    return 0;
}

static vebs_mesh *load_target(const char *name)
{
    char relative[256];
    snprintf(relative, sizeof relative, "targets/%s.obj", name);
    return test_load_ict_obj(relative);
}


/* The identity correspondence onto `target`, a plain solver and one with the product's virtual edges
 * in `mode`, both assembled; returns the virtual edges. */
static vebs_vedges *assembled_pair(const head *h, const vebs_mesh *target, int32_t mode, vebs_corr **corr,
                                   vebs_solver **plain, vebs_solver **solver)
{
    CHECK_OK(vebs_corr_identity(g_ctx, h->rest, target, corr));
    CHECK_OK(vebs_solver_create(g_ctx, h->rest, target, *corr, plain));
    CHECK_OK(vebs_solver_create(g_ctx, h->rest, target, *corr, solver));
    vebs_vedges *ve = test_default_vedges(g_ctx, target);
    CHECK_OK(vebs_solver_set_vedges(*solver, ve));
    CHECK_OK(vebs_solver_set_i32(*solver, VEBS_SOLVER_VE_MODE, mode));
    CHECK_OK(vebs_solver_assemble(*plain));
    CHECK_OK(vebs_solver_assemble(*solver));
    return ve;
}

static double opening(const double *p)
{
    const uint32_t pair[2] = {UPPER_LIP, LOWER_LIP};
    double d = 0;
    CHECK_OK(vebs_measure_separation(p, 26719, 24, VEBS_TYPE_FLOAT64, pair, 1, &d));
    return d;
}

static void check_target(const head *h, const char *target_name)
{
    uint32_t n = h->n, k = h->count;
    uint64_t bytes = 24 * (uint64_t)n;
    vebs_mesh *target = load_target(target_name);
    double *x0 = test_positions(target, NULL);
    vebs_corr *corr = NULL;
    vebs_solver *plain = NULL, *solver = NULL;
    vebs_vedges *ve = assembled_pair(h, target, VEBS_VE_MODE_CLOSING_RELATIVE, &corr, &plain, &solver);
    int64_t used = 0;
    CHECK_OK(vebs_solver_get_i64(solver, VEBS_SOLVER_VEDGE_COUNT, &used));
    assert_true(used > 1000);
    /* The rest pose gives the target rest back. */
    double *out = malloc(3 * (size_t)n * sizeof *out);
    double *rest = test_positions(h->rest, NULL);
    CHECK_OK(vebs_solver_solve(solver, rest, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
    /* Exactly: the system is solved for the displacement from the target rest, which is 0 here. */
    print_message("%s: %lld virtual edges\n", target_name, (long long)used);
    assert_memory_equal(out, x0, 3 * (size_t)n * sizeof *out);
    /* All shapes, plain and constrained; nothing may be NaN. */
    double *plain_out = malloc(3 * (size_t)n * k * sizeof *plain_out), *ve_out = malloc(3 * (size_t)n * k * sizeof *ve_out);
    CHECK_OK(vebs_solver_solve_batch(plain, k, h->shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, plain_out, n, bytes, 24,
                                     VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_solver_solve_batch(solver, k, h->shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, ve_out, n, bytes, 24,
                                     VEBS_TYPE_FLOAT64));
    for (size_t i = 0; i < 3 * (size_t)n * k; i++)
        assert_true(isfinite(plain_out[i]) && isfinite(ve_out[i]));
    /* New skin / mouth-socket pairs: none with virtual edges where the source has none. */
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(g_ctx, target, &isect));
    CHECK_OK(vebs_intersector_set_labels(isect, h->parts, n));
    for (uint32_t s = 0; s < k; s++) {
        const double *src = h->shapes + 3 * (size_t)n * s;
        uint64_t pairs = 0, fresh = 0, source_pairs = 0;
        CHECK_OK(vebs_intersector_update(isect, ve_out + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_intersector_count(isect, SKIN, MOUTH_SOCKET, 0, &pairs));
        if (pairs == 0)
            continue; /* no pair at all, so none new */
        /* Against the source shape (this recomputes which current pairs are new). */
        CHECK_OK(vebs_intersector_set_reference(isect, src, n, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_intersector_count(isect, SKIN, MOUTH_SOCKET, 1, &fresh));
        if (fresh == 0)
            continue;
        /* Only a shape whose source already has such pairs (mouthClose) may show new ones. */
        CHECK_OK(vebs_intersector_update(isect, src, n, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_intersector_count(isect, SKIN, MOUTH_SOCKET, 0, &source_pairs));
        print_message("%s %s: %llu new pairs, the source has %llu\n", target_name, h->names[s],
                      (unsigned long long)fresh, (unsigned long long)source_pairs);
        assert_true(source_pairs > 0);
    }
    /* Plain transfer does penetrate the thin cheeks: the check above is not vacuous. */
    if (strcmp(target_name, "thin_cheek_a") == 0) {
        const char *penetrating[2] = {"jawOpen", "mouthPucker"};
        for (int i = 0; i < 2; i++) {
            uint32_t s = shape_index(h, penetrating[i]);
            uint64_t fresh = 0;
            CHECK_OK(vebs_intersector_set_reference(isect, h->shapes + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64));
            CHECK_OK(vebs_intersector_update(isect, plain_out + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64));
            CHECK_OK(vebs_intersector_count(isect, SKIN, MOUTH_SOCKET, 1, &fresh));
            print_message("%s %s: plain transfer has %llu new pairs\n", target_name, penetrating[i],
                          (unsigned long long)fresh);
            assert_true(fresh >= 20);
        }
    }
    vebs_intersector_destroy(isect);
    /* Lip opening kept. */
    const char *open_shapes[2] = {"jawOpen", "mouthFunnel"};
    for (int i = 0; i < 2; i++) {
        uint32_t s = shape_index(h, open_shapes[i]);
        double p = opening(plain_out + 3 * (size_t)n * s), v = opening(ve_out + 3 * (size_t)n * s);
        print_message("%s %s: lip opening %.4f cm plain, %.4f cm with virtual edges (%.1f%%)\n", target_name,
                      open_shapes[i], p, v, 100 * v / p);
        assert_true(fabs(v / p - 1) <= 0.05);
    }
    free(out), free(rest), free(x0), free(plain_out), free(ve_out);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(plain);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(target);
}

static head g_head;

static int setup(void **state)
{
    (void)state;
    if (vebs_context_create(&g_ctx) != VEBS_OK || vebs_context_set_i32(g_ctx, VEBS_CONTEXT_THREADS, 0) != VEBS_OK)
        return -1;
    g_head = load_head();
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    if (g_head.rest)
        head_free(&g_head);
    vebs_context_destroy(g_ctx);
    return 0;
}

static void test_thin_cheek(void **state)
{
    (void)state;
    check_target(&g_head, "thin_cheek_a");
}

static void test_identity_b(void **state)
{
    (void)state;
    check_target(&g_head, "identity_b");
}

/* The part-pair classes of issue 22 from a by-part table (parts.txt labels): skin-skin, skin / mouth
 * socket, skin / eye sockets, socket-socket (mouth and eye sockets among themselves). */
#define CLASSES 4
#define PARTS 9
static void pair_classes(vebs_intersector *isect, const double *x, uint32_t n, uint64_t *classes)
{
    uint64_t t[PARTS * PARTS];
    CHECK_OK(vebs_intersector_update(isect, x, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_count_by_part(isect, 0, PARTS, t));
    classes[0] = t[0], classes[1] = t[2], classes[2] = t[3];
    classes[3] = t[2 * PARTS + 2] + t[2 * PARTS + 3] + t[3 * PARTS + 3];
}

/* ONE_SIDED (issue 22) on a target of the template's topology: no shape and class with more
 * intersecting pairs than plain transfer by more than max(2, 5% of plain's) (a count moves by a few
 * with any tiny change of geometry); the lips open within 5% of plain transfer. With `fresh_goal`
 * (thin_cheek_a): no new skin / mouth-socket pair on a shape whose source has none (plain transfer has
 * some: the check is not vacuous), and mouthClose at most its source's count; identity_b misses those
 * two (mouthShrugLower keeps plain's 32 new pairs at the mouth's corners, where no virtual edge joins
 * skin and socket: docs/energy.md), so they are printed there, not asserted. With `rms_goal`
 * (identity_b, the goal there): the skin (vertices 0..SKIN_LAST) within 0.01 cm RMS of plain
 * transfer on every shape where plain transfer has no new skin / mouth-socket pair. */
#define SKIN_LAST 9408u
static void check_one_sided(const head *h, const char *name, int fresh_goal, int rms_goal)
{
    uint32_t n = h->n, k = h->count;
    uint64_t bytes = 24 * (uint64_t)n;
    vebs_mesh *target = load_target(name);
    vebs_corr *corr = NULL;
    vebs_solver *plain = NULL, *solver = NULL;
    vebs_vedges *ve = assembled_pair(h, target, VEBS_VE_MODE_ONE_SIDED, &corr, &plain, &solver);
    double *plain_out = malloc(3 * (size_t)n * k * sizeof *plain_out), *out = malloc(3 * (size_t)n * k * sizeof *out);
    CHECK_OK(vebs_solver_solve_batch(plain, k, h->shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, plain_out, n, bytes, 24,
                                     VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_solver_solve_batch(solver, k, h->shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, n, bytes, 24,
                                     VEBS_TYPE_FLOAT64));
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(g_ctx, target, &isect));
    CHECK_OK(vebs_intersector_set_labels(isect, h->parts, n));
    uint32_t close = shape_index(h, "mouthClose");
    uint64_t plain_fresh_total = 0, fresh_total = 0;
    double worst_rms = 0;
    for (uint32_t s = 0; s < k; s++) {
        const double *src = h->shapes + 3 * (size_t)n * s;
        uint64_t source[CLASSES], p[CLASSES], o[CLASSES], fresh = 0, plain_fresh = 0;
        pair_classes(isect, src, n, source);
        CHECK_OK(vebs_intersector_set_reference(isect, src, n, 24, VEBS_TYPE_FLOAT64));
        pair_classes(isect, plain_out + 3 * (size_t)n * s, n, p);
        CHECK_OK(vebs_intersector_count(isect, SKIN, MOUTH_SOCKET, 1, &plain_fresh));
        pair_classes(isect, out + 3 * (size_t)n * s, n, o);
        CHECK_OK(vebs_intersector_count(isect, SKIN, MOUTH_SOCKET, 1, &fresh));
        for (int c = 0; c < CLASSES; c++)
            if ((double)o[c] > (double)p[c] + fmax(2, 0.05 * (double)p[c]))
                fail_msg("%s, class %d: %llu pairs, plain transfer %llu", h->names[s], c, (unsigned long long)o[c],
                         (unsigned long long)p[c]);
        if (source[1] == 0) {
            plain_fresh_total += plain_fresh, fresh_total += fresh;
            if (fresh_goal && fresh != 0)
                fail_msg("%s: %llu new skin / mouth-socket pairs", h->names[s], (unsigned long long)fresh);
        }
        if (s == close) {
            print_message("%s mouthClose: %llu skin / mouth-socket pairs, the source %llu\n", name,
                          (unsigned long long)o[1], (unsigned long long)source[1]);
            assert_true(!fresh_goal || o[1] <= source[1]);
        }
        if (plain_fresh == 0) {
            const double *x = out + 3 * (size_t)n * s, *y = plain_out + 3 * (size_t)n * s;
            double sum = 0;
            for (size_t i = 0; i < 3 * (size_t)(SKIN_LAST + 1); i++)
                sum += (x[i] - y[i]) * (x[i] - y[i]);
            worst_rms = fmax(worst_rms, sqrt(sum / (SKIN_LAST + 1)));
        }
    }
    print_message("%s: new skin / mouth-socket pairs where the source has none: plain %llu, one-sided %llu; skin "
                  "RMS from plain at most %.4f cm where plain has none\n",
                  name, (unsigned long long)plain_fresh_total, (unsigned long long)fresh_total, worst_rms);
    assert_true(!rms_goal || worst_rms <= 0.01);
    /* Plain transfer has new pairs there: the check is not vacuous. */
    assert_true(!fresh_goal || plain_fresh_total >= 20);
    vebs_intersector_destroy(isect);
    const char *open_shapes[2] = {"jawOpen", "mouthFunnel"};
    for (int i = 0; i < 2; i++) {
        uint32_t s = shape_index(h, open_shapes[i]);
        double p = opening(plain_out + 3 * (size_t)n * s), v = opening(out + 3 * (size_t)n * s);
        print_message("%s: lip opening %.4f cm plain, %.4f cm one-sided\n", open_shapes[i], p, v);
        assert_true(fabs(v / p - 1) <= 0.05);
    }
    free(plain_out), free(out);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(plain);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(target);
}

static void test_one_sided_thin_cheek(void **state)
{
    (void)state;
    check_one_sided(&g_head, "thin_cheek_a", 1, 0);
}

static void test_one_sided_identity_b(void **state)
{
    (void)state;
    check_one_sided(&g_head, "identity_b", 0, 1);
}

/* `vebs transfer` with its defaults on two shapes: the OBJs it writes read back as the library's
 * results (9 significant digits), keep the target's polygons, and the report holds what it should. */
static void test_cli(void **state)
{
    (void)state;
    const char *cli = getenv("VEBS_CLI");
    if (cli == NULL || cli[0] == '\0')
        skip();
    char *rest = test_ict_path("FaceXModel/generic_neutral_mesh.obj"), *jaw = test_ict_path("FaceXModel/jawOpen.obj");
    char *pucker = test_ict_path("FaceXModel/mouthPucker.obj"), *target = test_ict_path("targets/thin_cheek_a.obj");
    char *out = test_tmp_path("transfer_cli"), *report = test_tmp_path("transfer_cli.json");
    char parts[4096], command[16384];
    snprintf(parts, sizeof parts, "%s/ict-facekit/parts.txt", getenv("VEBS_DATA_DIR"));
    snprintf(command, sizeof command,
             "'%s' transfer --source-rest '%s' --source '%s' --source '%s' --target '%s' --out '%s' --report '%s' "
             "--parts '%s' --opening %u %u > /dev/null",
             cli, rest, jaw, pucker, target, out, report, parts, UPPER_LIP, LOWER_LIP);
    assert_int_equal(system(command), 0);
    /* The library's own results with the same defaults. */
    vebs_mesh *target_mesh = test_load_obj(target);
    uint32_t n = g_head.n;
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_corr_identity(g_ctx, g_head.rest, target_mesh, &corr));
    CHECK_OK(vebs_solver_create(g_ctx, g_head.rest, target_mesh, corr, &solver));
    /* vebs transfer detects on the target in the solver's frame (vebs_solver_copy_working_target). */
    double *working = malloc(3 * (size_t)n * sizeof *working);
    vebs_mesh *working_mesh = NULL;
    CHECK_OK(vebs_solver_copy_working_target(solver, working, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_mesh_with_positions(target_mesh, working, n, 24, VEBS_TYPE_FLOAT64, &working_mesh));
    free(working);
    vebs_vedges *ve = test_default_vedges(g_ctx, working_mesh);
    vebs_mesh_destroy(working_mesh);
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    CHECK_OK(vebs_solver_assemble(solver));
    const char *names[2] = {"jawOpen", "mouthPucker"};
    double *expected = malloc(3 * (size_t)n * sizeof *expected);
    int64_t polygons = 0, written_polygons = 0;
    CHECK_OK(vebs_mesh_get_i64(target_mesh, VEBS_MESH_POLYGON_COUNT, &polygons));
    for (int i = 0; i < 2; i++) {
        uint32_t s = shape_index(&g_head, names[i]);
        CHECK_OK(vebs_solver_solve(solver, g_head.shapes + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64, NULL, expected, n,
                                   24, VEBS_TYPE_FLOAT64));
        char file[4096];
        snprintf(file, sizeof file, "%s/%s.obj", out, names[i]);
        vebs_mesh *written = test_load_obj(file);
        CHECK_OK(vebs_mesh_get_i64(written, VEBS_MESH_POLYGON_COUNT, &written_polygons));
        assert_int_equal(written_polygons, polygons);
        double *p = test_positions(written, NULL);
        for (size_t j = 0; j < 3 * (size_t)n; j++)
            assert_true(fabs(p[j] - expected[j]) <= 1e-8 * (1 + fabs(expected[j])));
        free(p);
        vebs_mesh_destroy(written);
    }
    /* The report: counts, timings, and per-shape measures. */
    FILE *f = fopen(report, "r");
    assert_non_null(f);
    static char text[1 << 20];
    size_t size = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[size] = '\0';
    const char *keys[] = {"\"virtual_edges_used\"", "\"factor_nonzeros\"", "\"assemble_factorize\"", "\"solve_batch\"",
                          "\"new_intersecting_pairs\"", "\"part_pairs\"", "\"opening\"", "\"jawOpen.obj\"",
                          "\"mouthPucker.obj\"", "\"closing-relative\"", "\"shapes\": 2"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (strstr(text, keys[i]) == NULL)
            fail_msg("the report lacks %s", keys[i]);
    free(expected);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(target_mesh);
    free(rest), free(jaw), free(pucker), free(target), free(out), free(report);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_thin_cheek),
        cmocka_unit_test(test_identity_b),
        cmocka_unit_test(test_one_sided_thin_cheek),
        cmocka_unit_test(test_one_sided_identity_b),
        cmocka_unit_test(test_cli),
    };
    if (test_ict_program_skipped())
        return TEST_SKIPPED;
    return cmocka_run_group_tests(tests, setup, teardown);
}
