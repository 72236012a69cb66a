/* Determinism: the whole pipeline on the demo head (detection, thinning, assembly, batch and single
 * solves, intersector with part counts, marker correspondence, retargeting fit, rig, gap and deviation
 * measures, GLB export) gives bitwise-identical outputs run after run and for 1, 2, 3 and 8 worker
 * threads. Every output is hashed (FNV-1a over its bytes) and compared with the first run's. */
#include "common.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SHAPES 6

enum {
    OUT_DETECT, OUT_THIN, OUT_BATCH, OUT_SINGLE, OUT_PAIRS, OUT_PARTS, OUT_CORR, OUT_FIT, OUT_WEIGHTS,
    OUT_RIG, OUT_GAP, OUT_DEVIATION, OUT_GLB, OUT_COUNT
};
static const char *const g_names[OUT_COUNT] = {
    "detected edges", "thinned edges", "batch solve", "single solve", "intersecting pairs", "pairs by part",
    "marker correspondence", "fitted source", "retargeting weights", "rig shapes and weights", "gap",
    "deviation", "GLB file"};

typedef struct {
    uint64_t hash[OUT_COUNT];
    uint64_t size[OUT_COUNT];
} outputs;

static void add(outputs *o, int which, const void *data, size_t size)
{
    o->hash[which] = test_fnv(o->size[which] ? o->hash[which] : TEST_FNV_OFFSET, data, size);
    o->size[which] += size;
}

static uint32_t *copy_edges(vebs_vedges *ve, uint32_t *count)
{
    int64_t m = 0;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    uint32_t *pairs = malloc(2 * ((size_t)m + 1) * sizeof *pairs);
    assert_non_null(pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    *count = (uint32_t)m;
    return pairs;
}

static void pipeline(int32_t threads, outputs *o)
{
    memset(o, 0, sizeof *o);
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads));
    vebs_mesh *source = NULL, *target = NULL, *shapes[SHAPES];
    CHECK_OK(vebs_demo_template(ctx, -1, &source));
    CHECK_OK(vebs_demo_target(ctx, &target));
    uint32_t n = 0, label_count = 0, upper = 0, lower = 0;
    double *rest = test_positions(target, &n);
    size_t n3 = 3 * (size_t)n;
    double *poses = malloc(SHAPES * n3 * sizeof *poses), *out = malloc(SHAPES * n3 * sizeof *out);
    assert_true(poses && out);
    for (int s = 0; s < SHAPES; s++) {
        CHECK_OK(vebs_demo_template(ctx, s, &shapes[s]));
        CHECK_OK(vebs_mesh_copy_positions(shapes[s], poses + s * n3, n, 24, VEBS_TYPE_FLOAT64));
    }
    CHECK_OK(vebs_demo_labels(NULL, 0, &label_count));
    int32_t *labels = malloc(label_count * sizeof *labels);
    CHECK_OK(vebs_demo_labels(labels, label_count, &label_count));
    CHECK_OK(vebs_demo_lip_pair(&upper, &lower));

    /* Virtual edges, detected and thinned. */
    vebs_vedges *ve = NULL;
    double tau_d = 0;
    CHECK_OK(vebs_vedges_create(ctx, target, &ve));
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(target, &tau_d));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    uint32_t m = 0, *pairs = copy_edges(ve, &m);
    add(o, OUT_DETECT, pairs, 2 * (size_t)m * sizeof *pairs);
    free(pairs);
    CHECK_OK(vebs_vedges_thin(ve, 0.3));
    pairs = copy_edges(ve, &m);
    add(o, OUT_THIN, pairs, 2 * (size_t)m * sizeof *pairs);

    /* Transfer. */
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_corr_identity(ctx, source, target, &corr));
    CHECK_OK(vebs_solver_create(ctx, source, target, corr, &solver));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    CHECK_OK(vebs_solver_assemble(solver));
    CHECK_OK(vebs_solver_solve_batch(solver, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                     24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    add(o, OUT_BATCH, out, SHAPES * n3 * sizeof *out);
    double *single = malloc(n3 * sizeof *single);
    CHECK_OK(vebs_solver_solve(solver, poses + 2 * n3, n, 24, VEBS_TYPE_FLOAT64, NULL, single, n, 24, VEBS_TYPE_FLOAT64));
    add(o, OUT_SINGLE, single, n3 * sizeof *single);

    /* Self-intersections of the jawOpen result, counted by part. */
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(ctx, target, &isect));
    CHECK_OK(vebs_intersector_set_labels(isect, labels, n));
    CHECK_OK(vebs_intersector_update(isect, out, n, 24, VEBS_TYPE_FLOAT64));
    uint64_t count = 0, written = 0, by_part[16];
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 0, &count));
    uint32_t *ipairs = malloc(2 * (count + 1) * sizeof *ipairs);
    CHECK_OK(vebs_intersector_copy_pairs(isect, -1, -1, 0, ipairs, count, &written));
    add(o, OUT_PAIRS, ipairs, 2 * count * sizeof *ipairs);
    CHECK_OK(vebs_intersector_count_by_part(isect, 1, 4, by_part));
    add(o, OUT_PARTS, by_part, 16 * sizeof *by_part);

    /* Marker correspondence on the mouth region. */
    const uint32_t ranges[2] = {0, 1499}, markers[] = {0, 0, 700, 700, 1400, 1400, 1100, 1100};
    vebs_mesh *fit_source = NULL, *fit_target = NULL, *fitted = NULL;
    CHECK_OK(vebs_mesh_subset(source, ranges, 1, NULL, 0, &fit_source));
    CHECK_OK(vebs_mesh_subset(target, ranges, 1, NULL, 0, &fit_target));
    vebs_corr *fit = NULL;
    CHECK_OK(vebs_corr_from_markers(ctx, fit_source, fit_target, markers, 4, NULL, &fit));
    int64_t fit_pairs = 0, fit_n = 0;
    CHECK_OK(vebs_corr_get_i64(fit, VEBS_CORR_PAIR_COUNT, &fit_pairs));
    CHECK_OK(vebs_mesh_get_i64(fit_target, VEBS_MESH_VERTEX_COUNT, &fit_n));
    uint32_t *cp = malloc(2 * (size_t)fit_pairs * sizeof *cp), *cv = malloc(3 * (size_t)fit_n * sizeof *cv);
    double *cw = malloc(3 * (size_t)fit_n * sizeof *cw);
    CHECK_OK(vebs_corr_copy_pairs(fit, cp, (uint32_t)fit_pairs));
    CHECK_OK(vebs_corr_copy_vertex_points(fit, cv, cw, (uint32_t)fit_n));
    add(o, OUT_CORR, cp, 2 * (size_t)fit_pairs * sizeof *cp);
    add(o, OUT_CORR, cv, 3 * (size_t)fit_n * sizeof *cv);
    add(o, OUT_CORR, cw, 3 * (size_t)fit_n * sizeof *cw);
    CHECK_OK(vebs_corr_fitted_source(fit, &fitted));
    uint32_t fn = 0;
    double *fp = test_positions(fitted, &fn);
    add(o, OUT_FIT, fp, 3 * (size_t)fn * sizeof *fp);

    /* Retargeting the transferred shapes back into template weights, and a rig on them. */
    vebs_retarget *rt = NULL;
    CHECK_OK(vebs_retarget_create(ctx, source, (const vebs_mesh *const *)shapes, SHAPES, &rt));
    double weights[SHAPES * SHAPES];
    CHECK_OK(vebs_retarget_fit(rt, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, weights,
                               SHAPES * SHAPES));
    add(o, OUT_WEIGHTS, weights, sizeof weights);
    vebs_mesh *example = NULL;
    CHECK_OK(vebs_mesh_with_positions(target, out + n3, n, 24, VEBS_TYPE_FLOAT64, &example));
    const vebs_mesh *examples[1] = {example};
    double initial[SHAPES] = {0, 0.8, 0, 0, 0, 0};
    vebs_rig *rig = NULL;
    CHECK_OK(vebs_rig_create(ctx, solver, (const vebs_mesh *const *)shapes, SHAPES, examples, 1, initial, SHAPES, &rig));
    CHECK_OK(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, 2));
    CHECK_OK(vebs_rig_run(rig));
    for (uint32_t s = 0; s < SHAPES; s++) {
        CHECK_OK(vebs_rig_copy_shape(rig, s, single, n, 24, VEBS_TYPE_FLOAT64));
        add(o, OUT_RIG, single, n3 * sizeof *single);
    }
    CHECK_OK(vebs_rig_copy_weights(rig, initial, SHAPES));
    add(o, OUT_RIG, initial, sizeof initial);

    /* Measures: the gap of the skin against the mouth socket, deviations by part. */
    uint32_t *skin = malloc(n * sizeof *skin), *socket = malloc(n * sizeof *socket), ns = 0, nm = 0;
    for (uint32_t v = 0; v < n; v++) {
        if (labels[v] == 0)
            skin[ns++] = v;
        else if (labels[v] == 2)
            socket[nm++] = v;
    }
    double gap[VEBS_GAP_RESULT_COUNT], deviation[VEBS_DEVIATION_GROUP_SIZE * 5];
    CHECK_OK(vebs_measure_gap(ctx, rest, out, n, 24, VEBS_TYPE_FLOAT64, skin, ns, socket, nm, VEBS_GAP_NEAREST, gap));
    add(o, OUT_GAP, gap, sizeof gap);
    CHECK_OK(vebs_measure_deviation(ctx, rest, out, n, 24, VEBS_TYPE_FLOAT64, labels, 4, deviation));
    add(o, OUT_DEVIATION, deviation, sizeof deviation);

    /* The GLB: every transferred shape as a morph target, the edges as lines. */
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(ctx, target, "demo", &gltf));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1));
    for (int s = 0; s < SHAPES; s++) {
        char name[32];
        CHECK_OK(vebs_demo_shape_name(s, name, sizeof name));
        CHECK_OK(vebs_gltf_add_morph(gltf, name, out + s * n3, n, 24, VEBS_TYPE_FLOAT64));
    }
    CHECK_OK(vebs_gltf_set_lines(gltf, "virtual edges", pairs, m));
    uint64_t size = 0;
    CHECK_OK(vebs_gltf_write_memory(gltf, NULL, 0, &size));
    uint8_t *glb = malloc(size);
    CHECK_OK(vebs_gltf_write_memory(gltf, glb, size, &size));
    add(o, OUT_GLB, glb, size);

    vebs_gltf_destroy(gltf);
    vebs_rig_destroy(rig);
    vebs_retarget_destroy(rt);
    vebs_mesh_destroy(example);
    vebs_mesh_destroy(fitted);
    vebs_corr_destroy(fit);
    vebs_mesh_destroy(fit_source), vebs_mesh_destroy(fit_target);
    vebs_intersector_destroy(isect);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    for (int s = 0; s < SHAPES; s++)
        vebs_mesh_destroy(shapes[s]);
    vebs_mesh_destroy(source), vebs_mesh_destroy(target);
    vebs_context_destroy(ctx);
    free(rest), free(poses), free(out), free(single), free(labels), free(pairs), free(ipairs);
    free(cp), free(cv), free(cw), free(fp), free(skin), free(socket), free(glb);
}

static void test_bitwise_identical_for_any_thread_count(void **state)
{
    (void)state;
    const int32_t threads[] = {1, 1, 2, 3, 8};
    outputs first, o;
    pipeline(threads[0], &first);
    for (int k = 0; k < OUT_COUNT; k++)
        assert_true(first.size[k] > 0);
    for (size_t r = 1; r < sizeof threads / sizeof *threads; r++) {
        pipeline(threads[r], &o);
        for (int k = 0; k < OUT_COUNT; k++)
            if (o.hash[k] != first.hash[k] || o.size[k] != first.size[k])
                fail_msg("%s with %d threads (run %zu) differs from the first run with 1 thread", g_names[k],
                         threads[r], r);
    }
    print_message("  5 runs (threads 1, 1, 2, 3, 8) identical:\n");
    for (int k = 0; k < OUT_COUNT; k++)
        print_message("    %-24s %9llu bytes  FNV-1a %016llx\n", g_names[k], (unsigned long long)first.size[k],
                      (unsigned long long)first.hash[k]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bitwise_identical_for_any_thread_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
