/* Threads: 8 threads solve at once on one assembled solver (single solves and batch solves, each its
 * own output) while 4 more threads each run a whole pipeline of their own (context with 2 workers,
 * detection, thinning, correspondence, solver, assembly, batch solve, intersector, GLB) on meshes
 * shared with everyone (built meshes are immutable and shareable). Every result must equal the
 * single-threaded one bit for bit. tests/check_tsan.sh runs this program under ThreadSanitizer. */
#include "common.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SHAPES 6
#define SOLVERS 8
#define PIPELINES 4
#define ROUNDS 2

typedef struct {
    vebs_mesh *source, *target, *shapes[SHAPES];
    vebs_solver *solver; /* assembled, shared by the solving threads */
    uint32_t n;
    double *poses;       /* SHAPES source poses */
    double *batch;       /* single-threaded batch results */
    double *single;      /* single-threaded one-shape results */
    uint64_t pipeline_hash;
} shared;

typedef struct {
    const shared *s;
    int index;
    int32_t status;  /* first failing status */
    char what[160];  /* what differed or failed */
} task;

static void fail_task(task *t, int32_t status, const char *what)
{
    if (t->what[0] == '\0') {
        t->status = status;
        snprintf(t->what, sizeof t->what, "%s: %s", what, status ? vebs_last_error_message() : "");
    }
}

/* A whole pipeline on the shared meshes with a context of its own; returns a hash of its outputs. */
static int32_t pipeline(const shared *s, uint64_t *hash)
{
    uint32_t n = s->n;
    size_t n3 = 3 * (size_t)n;
    uint64_t h = TEST_FNV_OFFSET;
    vebs_context *ctx = NULL;
    vebs_vedges *ve = NULL;
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    vebs_intersector *isect = NULL;
    vebs_gltf *gltf = NULL;
    double *out = malloc(SHAPES * n3 * sizeof *out), tau_d = 0;
    uint32_t *pairs = NULL;
    uint8_t *glb = NULL;
    int64_t m = 0;
    uint64_t count = 0, size = 0;
    int32_t status = vebs_context_create(&ctx);
#define STEP(call)                                                                                  \
    if (status >= 0)                                                                                \
    status = (call)
    STEP(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 2));
    STEP(vebs_vedges_create(ctx, s->target, &ve));
    STEP(vebs_vedges_estimate_tau_d_auto(s->target, &tau_d));
    STEP(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    STEP(vebs_vedges_detect(ve));
    STEP(vebs_vedges_thin(ve, 0.3));
    STEP(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    if (status >= 0 && (pairs = malloc(2 * ((size_t)m + 1) * sizeof *pairs)) == NULL)
        status = VEBS_ERROR_OUT_OF_MEMORY;
    STEP(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    STEP(vebs_corr_identity(ctx, s->source, s->target, &corr));
    STEP(vebs_solver_create(ctx, s->source, s->target, corr, &solver));
    STEP(vebs_solver_set_vedges(solver, ve));
    STEP(vebs_solver_assemble(solver));
    STEP(vebs_solver_solve_batch(solver, SHAPES, s->poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    STEP(vebs_intersector_create(ctx, s->target, &isect));
    STEP(vebs_intersector_update(isect, out, n, 24, VEBS_TYPE_FLOAT64));
    STEP(vebs_intersector_count(isect, -1, -1, 1, &count));
    STEP(vebs_gltf_create(ctx, s->target, "threads", &gltf));
    for (int k = 0; k < SHAPES; k++) {
        char name[16];
        snprintf(name, sizeof name, "shape%d", k);
        STEP(vebs_gltf_add_morph(gltf, name, out + k * n3, n, 24, VEBS_TYPE_FLOAT64));
    }
    STEP(vebs_gltf_set_lines(gltf, "virtual edges", pairs, (uint32_t)m));
    STEP(vebs_gltf_write_memory(gltf, NULL, 0, &size));
    if (status >= 0 && (glb = malloc(size)) == NULL)
        status = VEBS_ERROR_OUT_OF_MEMORY;
    STEP(vebs_gltf_write_memory(gltf, glb, size, &size));
#undef STEP
    if (status >= 0) {
        h = test_fnv(h, pairs, 2 * (size_t)m * sizeof *pairs);
        h = test_fnv(h, out, SHAPES * n3 * sizeof *out);
        h = test_fnv(h, &count, sizeof count);
        h = test_fnv(h, glb, size);
        *hash = h;
    }
    /* Parents first: the children keep them alive. */
    vebs_context_destroy(ctx);
    vebs_vedges_destroy(ve);
    vebs_corr_destroy(corr);
    vebs_gltf_destroy(gltf);
    vebs_intersector_destroy(isect);
    vebs_solver_destroy(solver);
    free(out), free(pairs), free(glb);
    return status;
}

static void *solve_thread(void *arg)
{
    task *t = arg;
    const shared *s = t->s;
    uint32_t n = s->n;
    size_t n3 = 3 * (size_t)n;
    double *out = malloc(SHAPES * n3 * sizeof *out);
    if (out == NULL) {
        fail_task(t, VEBS_ERROR_OUT_OF_MEMORY, "buffer");
        return NULL;
    }
    for (int round = 0; round < ROUNDS; round++) {
        /* Each thread starts at another shape, so different shapes are solved at the same time. */
        for (int j = 0; j < SHAPES; j++) {
            int k = (j + t->index) % SHAPES;
            int32_t status = vebs_solver_solve(s->solver, s->poses + k * n3, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24,
                                               VEBS_TYPE_FLOAT64);
            if (status != VEBS_OK)
                fail_task(t, status, "vebs_solver_solve");
            else if (memcmp(out, s->single + k * n3, n3 * sizeof *out) != 0)
                fail_task(t, 0, "a single solve differs from the single-threaded one");
        }
        int32_t status = vebs_solver_solve_batch(s->solver, SHAPES, s->poses, n, 24 * (uint64_t)n, 24,
                                                 VEBS_TYPE_FLOAT64, NULL, out, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64);
        if (status != VEBS_OK)
            fail_task(t, status, "vebs_solver_solve_batch");
        else if (memcmp(out, s->batch, SHAPES * n3 * sizeof *out) != 0)
            fail_task(t, 0, "a batch solve differs from the single-threaded one");
        int64_t unknowns = 0;
        int32_t assembled = 0;
        if (vebs_solver_get_i64(s->solver, VEBS_SOLVER_UNKNOWN_COUNT, &unknowns) != VEBS_OK ||
            vebs_solver_get_i32(s->solver, VEBS_SOLVER_ASSEMBLED, &assembled) != VEBS_OK || !assembled)
            fail_task(t, 0, "solver queries");
    }
    free(out);
    return NULL;
}

static void *pipeline_thread(void *arg)
{
    task *t = arg;
    uint64_t hash = 0;
    int32_t status = pipeline(t->s, &hash);
    if (status < 0)
        fail_task(t, status, "the pipeline");
    else if (hash != t->s->pipeline_hash)
        fail_task(t, 0, "the pipeline's outputs differ from the single-threaded run");
    return NULL;
}

static void test_shared_solver_and_parallel_pipelines(void **state)
{
    (void)state;
    shared s;
    memset(&s, 0, sizeof s);
    CHECK_OK(vebs_demo_template(NULL, -1, &s.source));
    CHECK_OK(vebs_demo_target(NULL, &s.target));
    int64_t n = 0;
    CHECK_OK(vebs_mesh_get_i64(s.target, VEBS_MESH_VERTEX_COUNT, &n));
    s.n = (uint32_t)n;
    size_t n3 = 3 * (size_t)n;
    s.poses = malloc(SHAPES * n3 * sizeof(double));
    s.batch = malloc(SHAPES * n3 * sizeof(double));
    s.single = malloc(SHAPES * n3 * sizeof(double));
    assert_true(s.poses && s.batch && s.single);
    for (int k = 0; k < SHAPES; k++) {
        CHECK_OK(vebs_demo_template(NULL, k, &s.shapes[k]));
        CHECK_OK(vebs_mesh_copy_positions(s.shapes[k], s.poses + k * n3, s.n, 24, VEBS_TYPE_FLOAT64));
    }
    /* The shared solver, with virtual edges, and the single-threaded references. */
    vebs_vedges *ve = NULL;
    vebs_corr *corr = NULL;
    double tau_d = 0;
    CHECK_OK(vebs_vedges_create(NULL, s.target, &ve));
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(s.target, &tau_d));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_corr_identity(NULL, s.source, s.target, &corr));
    CHECK_OK(vebs_solver_create(NULL, s.source, s.target, corr, &s.solver));
    CHECK_OK(vebs_solver_set_vedges(s.solver, ve));
    CHECK_OK(vebs_solver_assemble(s.solver));
    CHECK_OK(vebs_solver_solve_batch(s.solver, SHAPES, s.poses, s.n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL,
                                     s.batch, s.n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    for (int k = 0; k < SHAPES; k++)
        CHECK_OK(vebs_solver_solve(s.solver, s.poses + k * n3, s.n, 24, VEBS_TYPE_FLOAT64, NULL, s.single + k * n3, s.n,
                                   24, VEBS_TYPE_FLOAT64));
    CHECK_OK(pipeline(&s, &s.pipeline_hash));

    task tasks[SOLVERS + PIPELINES];
    pthread_t threads[SOLVERS + PIPELINES];
    for (int i = 0; i < SOLVERS + PIPELINES; i++) {
        memset(&tasks[i], 0, sizeof tasks[i]);
        tasks[i].s = &s;
        tasks[i].index = i;
        assert_int_equal(pthread_create(&threads[i], NULL, i < SOLVERS ? solve_thread : pipeline_thread, &tasks[i]), 0);
    }
    for (int i = 0; i < SOLVERS + PIPELINES; i++)
        pthread_join(threads[i], NULL);
    for (int i = 0; i < SOLVERS + PIPELINES; i++)
        if (tasks[i].what[0])
            fail_msg("%s thread %d: %s (%s)", i < SOLVERS ? "solving" : "pipeline", i, tasks[i].what,
                     vebs_status_string(tasks[i].status));
    print_message("  %d threads x %d rounds of %d single solves and a %d-shape batch on one solver, and %d whole "
                  "pipelines at the same time: all equal to the single-threaded results bit for bit\n",
                  SOLVERS, ROUNDS, SHAPES, SHAPES, PIPELINES);
    vebs_solver_destroy(s.solver);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    for (int k = 0; k < SHAPES; k++)
        vebs_mesh_destroy(s.shapes[k]);
    vebs_mesh_destroy(s.source), vebs_mesh_destroy(s.target);
    free(s.poses), free(s.batch), free(s.single);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shared_solver_and_parallel_pipelines),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
