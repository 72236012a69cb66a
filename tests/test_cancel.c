/* Cancellation through the progress hook, on the demo head, with one thread and with two: for each long
 * call (detection, thinning, assembly, a batch solve, intersector update, marker correspondence,
 * retargeting fit, rig run) the hook returns nonzero at its k-th call, for every k the uncancelled
 * call reaches (or a spread of them when there are many). The call must return VEBS_ERROR_CANCELLED
 * with a message, call the hook no more after it cancelled (it stops within one progress step),
 * call it only from the calling thread, free what it allocated, keep the handle's previous state,
 * and the handle must give the uncancelled results bit for bit when the call is made again.
 * With one thread every hook call comes in the same order on every run, so every chosen k must be
 * reached; with two, the calling thread's share of the work varies with timing, so a run may end
 * before hook call k, and only what a cancelled run did is checked (no verdict depends on load). */
#include "common.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    long calls, cancel_at, after_cancel, wrong_thread;
    double first, last; /* the fractions of the first and the last call */
    int cancelled;
    pthread_t caller;
} hook;

static int32_t progress(void *user, int32_t stage, double fraction)
{
    hook *h = user;
    (void)stage;
    if (h->calls == 0)
        h->first = fraction;
    h->last = fraction;
    if (!pthread_equal(pthread_self(), h->caller))
        h->wrong_thread++;
    if (h->cancelled) {
        h->after_cancel++;
        return 1;
    }
    if (h->calls++ == h->cancel_at) {
        h->cancelled = 1;
        return 1;
    }
    return 0;
}

#define SHAPES 40 /* more than one 32-shape chunk of a batch solve */

typedef struct {
    test_allocator alloc;
    hook h;
    vebs_context *ctx;
    vebs_mesh *source, *target, *shapes[4], *fit_source, *fit_target;
    vebs_vedges *ve;
    vebs_corr *corr, *fit;
    vebs_solver *solver;
    vebs_intersector *isect;
    vebs_retarget *rt;
    vebs_rig *rig;
    uint32_t n, fit_n;
    double *poses, *out, *weights;
} demo;

static void demo_make(demo *d, int32_t threads)
{
    memset(d, 0, sizeof *d);
    test_allocator_init(&d->alloc, -1);
    d->ctx = test_allocator_context(&d->alloc, threads);
    d->h.cancel_at = -1;
    d->h.caller = pthread_self();
    CHECK_OK(vebs_context_set_progress(d->ctx, progress, &d->h));
    CHECK_OK(vebs_demo_template(d->ctx, -1, &d->source));
    CHECK_OK(vebs_demo_target(d->ctx, &d->target));
    int64_t n = 0;
    CHECK_OK(vebs_mesh_get_i64(d->target, VEBS_MESH_VERTEX_COUNT, &n));
    d->n = (uint32_t)n;
    size_t n3 = 3 * (size_t)n;
    d->poses = malloc(SHAPES * n3 * sizeof(double));
    d->out = malloc(SHAPES * n3 * sizeof(double));
    d->weights = malloc(SHAPES * 4 * sizeof(double));
    assert_true(d->poses && d->out && d->weights);
    int32_t count = 0;
    CHECK_OK(vebs_demo_shape_count(&count));
    for (int s = 0; s < SHAPES; s++) {
        vebs_mesh *shape = NULL;
        CHECK_OK(vebs_demo_template(d->ctx, s % count, &shape));
        CHECK_OK(vebs_mesh_copy_positions(shape, d->poses + s * n3, d->n, 24, VEBS_TYPE_FLOAT64));
        if (s < 4)
            d->shapes[s] = shape;
        else
            vebs_mesh_destroy(shape);
    }
    CHECK_OK(vebs_vedges_create(d->ctx, d->target, &d->ve));
    double tau_d = 0;
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(d->target, &tau_d));
    CHECK_OK(vebs_vedges_set_f64(d->ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_corr_identity(d->ctx, d->source, d->target, &d->corr));
    CHECK_OK(vebs_solver_create(d->ctx, d->source, d->target, d->corr, &d->solver));
    CHECK_OK(vebs_intersector_create(d->ctx, d->target, &d->isect));
    CHECK_OK(vebs_retarget_create(d->ctx, d->source, (const vebs_mesh *const *)d->shapes, 4, &d->rt));
    /* The marker fit runs on the mouth region (vertices 0..1499 of the skin), source onto target. */
    const uint32_t ranges[2] = {0, 1499};
    CHECK_OK(vebs_mesh_subset(d->source, ranges, 1, NULL, 0, &d->fit_source));
    CHECK_OK(vebs_mesh_subset(d->target, ranges, 1, NULL, 0, &d->fit_target));
    CHECK_OK(vebs_mesh_get_i64(d->fit_source, VEBS_MESH_VERTEX_COUNT, &n));
    d->fit_n = (uint32_t)n;
}

static void demo_free(demo *d)
{
    vebs_rig_destroy(d->rig);
    vebs_retarget_destroy(d->rt);
    vebs_intersector_destroy(d->isect);
    vebs_solver_destroy(d->solver);
    vebs_corr_destroy(d->corr);
    vebs_corr_destroy(d->fit);
    vebs_vedges_destroy(d->ve);
    for (int s = 0; s < 4; s++)
        vebs_mesh_destroy(d->shapes[s]);
    vebs_mesh_destroy(d->source), vebs_mesh_destroy(d->target);
    vebs_mesh_destroy(d->fit_source), vebs_mesh_destroy(d->fit_target);
    vebs_context_destroy(d->ctx);
    assert_int_equal(d->alloc.live, 0);
    free(d->poses), free(d->out), free(d->weights);
}

enum { OP_DETECT, OP_THIN, OP_ASSEMBLE, OP_SOLVE, OP_INTERSECT, OP_CORRESPOND, OP_RETARGET, OP_RIG, OP_COUNT };
static const char *const g_op_names[OP_COUNT] = {"vebs_vedges_detect", "vebs_vedges_thin", "vebs_solver_assemble",
                                                  "vebs_solver_solve_batch", "vebs_intersector_update",
                                                  "vebs_corr_from_markers", "vebs_retarget_fit", "vebs_rig_run"};

static int32_t run_op(demo *d, int op)
{
    uint32_t n = d->n;
    switch (op) {
    case OP_DETECT: return vebs_vedges_detect(d->ve);
    case OP_THIN: return vebs_vedges_thin(d->ve, 0.3);
    case OP_ASSEMBLE: return vebs_solver_assemble(d->solver);
    case OP_SOLVE:
        return vebs_solver_solve_batch(d->solver, SHAPES, d->poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL,
                                       d->out, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64);
    case OP_INTERSECT: return vebs_intersector_update(d->isect, d->out, n, 24, VEBS_TYPE_FLOAT64);
    case OP_CORRESPOND: {
        const uint32_t markers[] = {0, 0, 700, 700, 1400, 1400, 1100, 1100};
        vebs_corr *fit = (vebs_corr *)0x1;
        int32_t status = vebs_corr_from_markers(d->ctx, d->fit_source, d->fit_target, markers, 4, NULL, &fit);
        if (status < 0) {
            assert_null(fit);
            return status;
        }
        vebs_corr_destroy(d->fit);
        d->fit = fit;
        return status;
    }
    case OP_RETARGET:
        return vebs_retarget_fit(d->rt, SHAPES, d->poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, d->weights,
                                 SHAPES * 4);
    default: return vebs_rig_run(d->rig);
    }
}

/* What an operation produced, for comparison: its handle's visible state. */
typedef struct {
    uint64_t hash;
    int64_t count;
} snapshot;

static snapshot take(demo *d, int op)
{
    snapshot s = {TEST_FNV_OFFSET, 0};
    switch (op) {
    case OP_DETECT:
    case OP_THIN: {
        CHECK_OK(vebs_vedges_get_i64(d->ve, VEBS_VE_EDGE_COUNT, &s.count));
        uint32_t *pairs = malloc(2 * ((size_t)s.count + 1) * sizeof *pairs);
        CHECK_OK(vebs_vedges_copy_pairs(d->ve, pairs, (uint32_t)s.count));
        s.hash = test_fnv(s.hash, pairs, 2 * (size_t)s.count * sizeof *pairs);
        free(pairs);
        break;
    }
    case OP_ASSEMBLE: {
        int32_t assembled = 0;
        CHECK_OK(vebs_solver_get_i32(d->solver, VEBS_SOLVER_ASSEMBLED, &assembled));
        CHECK_OK(vebs_solver_get_i64(d->solver, VEBS_SOLVER_NONZERO_COUNT, &s.count));
        s.hash = test_fnv(s.hash, &assembled, sizeof assembled);
        if (assembled) { /* the assembly in force solves as before */
            double *x = malloc(3 * (size_t)d->n * sizeof *x);
            CHECK_OK(vebs_solver_solve(d->solver, d->poses, d->n, 24, VEBS_TYPE_FLOAT64, NULL, x, d->n, 24,
                                       VEBS_TYPE_FLOAT64));
            s.hash = test_fnv(s.hash, x, 3 * (size_t)d->n * sizeof *x);
            free(x);
        }
        break;
    }
    case OP_SOLVE: s.hash = test_fnv(s.hash, d->out, SHAPES * 3 * (size_t)d->n * sizeof(double)); break;
    case OP_INTERSECT: {
        uint64_t count = 0, written = 0;
        CHECK_OK(vebs_intersector_count(d->isect, -1, -1, 0, &count));
        uint32_t *pairs = malloc(2 * (count + 1) * sizeof *pairs);
        CHECK_OK(vebs_intersector_copy_pairs(d->isect, -1, -1, 0, pairs, count, &written));
        s.count = (int64_t)count;
        s.hash = test_fnv(s.hash, pairs, 2 * count * sizeof *pairs);
        free(pairs);
        break;
    }
    case OP_CORRESPOND: {
        s.count = d->fit != NULL;
        if (d->fit) {
            uint32_t *v = malloc(3 * (size_t)d->fit_n * sizeof *v);
            double *w = malloc(3 * (size_t)d->fit_n * sizeof *w);
            int64_t pairs = 0;
            CHECK_OK(vebs_corr_get_i64(d->fit, VEBS_CORR_PAIR_COUNT, &pairs));
            CHECK_OK(vebs_corr_copy_vertex_points(d->fit, v, w, d->fit_n));
            s.hash = test_fnv(s.hash, &pairs, sizeof pairs);
            s.hash = test_fnv(s.hash, v, 3 * (size_t)d->fit_n * sizeof *v);
            s.hash = test_fnv(s.hash, w, 3 * (size_t)d->fit_n * sizeof *w);
            free(v), free(w);
        }
        break;
    }
    case OP_RETARGET: s.hash = test_fnv(s.hash, d->weights, SHAPES * 4 * sizeof(double)); break;
    default: {
        int64_t rounds = 0;
        CHECK_OK(vebs_rig_get_i64(d->rig, VEBS_RIG_ROUNDS_RUN, &rounds));
        s.count = rounds;
        if (rounds >= 0) {
            double *x = malloc(3 * (size_t)d->n * sizeof *x), w[4];
            for (uint32_t shape = 0; shape < 4; shape++) {
                CHECK_OK(vebs_rig_copy_shape(d->rig, shape, x, d->n, 24, VEBS_TYPE_FLOAT64));
                s.hash = test_fnv(s.hash, x, 3 * (size_t)d->n * sizeof *x);
            }
            CHECK_OK(vebs_rig_copy_weights(d->rig, w, 4));
            s.hash = test_fnv(s.hash, w, sizeof w);
            free(x);
        }
        break;
    }
    }
    return s;
}

/* Runs `op` once uncancelled (returning its hook calls and result), then cancelled at hook call k for
 * every chosen k, checking each time; `deterministic` (one thread) requires every k to be reached. */
static void check_op(demo *d, int op, int deterministic)
{
    hook *h = &d->h;
    h->calls = 0, h->cancel_at = -1, h->cancelled = 0, h->after_cancel = 0;
    int32_t status = run_op(d, op);
    if (status < 0)
        fail_msg("%s: %s: %s", g_op_names[op], vebs_status_string(status), vebs_last_error_message());
    long calls = h->calls;
    snapshot done = take(d, op);
    /* Whatever share of the work the calling thread did, it reports the start and the end. */
    assert_true(calls >= 2);
    if (h->first != 0.0 || h->last != 1.0)
        fail_msg("%s reported %g first and %g last (0 and 1 expected)", g_op_names[op], h->first, h->last);
    long tried = 0, unreached = 0;
    for (long k = 0; k < calls; k++) {
        if (calls > 24 && k > 2 && k < calls - 2 && k % (calls / 12) != 0)
            continue;
        snapshot start = take(d, op);
        long live = d->alloc.live;
        h->calls = 0, h->cancel_at = k, h->cancelled = 0, h->after_cancel = 0;
        status = run_op(d, op);
        if (!h->cancelled && status >= 0) {
            /* With worker threads the calling thread's share of the work, and so its number of hook
             * calls, varies from run to run: this run ended before hook call k. */
            if (deterministic)
                fail_msg("%s on one thread made %ld hook calls, then ended before call %ld", g_op_names[op], calls, k);
            unreached++;
            continue;
        }
        if (status != VEBS_ERROR_CANCELLED)
            fail_msg("%s cancelled at hook call %ld of %ld returned %s: %s", g_op_names[op], k, calls,
                     vebs_status_string(status), vebs_last_error_message());
        assert_non_null(strstr(vebs_last_error_message(), "cancelled"));
        if (h->after_cancel != 0)
            fail_msg("%s cancelled at hook call %ld: the hook was called %ld more times", g_op_names[op], k,
                     h->after_cancel);
        if (d->alloc.live != live)
            fail_msg("%s cancelled at hook call %ld: %ld blocks more live than before", g_op_names[op], k,
                     d->alloc.live - live);
        snapshot kept = take(d, op);
        if (op != OP_SOLVE && (kept.hash != start.hash || kept.count != start.count))
            fail_msg("%s cancelled at hook call %ld changed the handle's state", g_op_names[op], k);
        tried++;
    }
    assert_int_equal(h->wrong_thread, 0);
    /* Made again without cancelling: the same result as the first uncancelled call. */
    h->calls = 0, h->cancel_at = -1, h->cancelled = 0;
    status = run_op(d, op);
    if (status < 0)
        fail_msg("%s after cancelled calls: %s: %s", g_op_names[op], vebs_status_string(status),
                 vebs_last_error_message());
    snapshot again = take(d, op);
    if (again.hash != done.hash || again.count != done.count)
        fail_msg("%s after %ld cancelled calls differs from the uncancelled result", g_op_names[op], tried);
    print_message("  %-24s %3ld progress calls; cancelled at %ld of them (%ld not reached in that run): "
                  "VEBS_ERROR_CANCELLED, no call after, state kept, nothing leaked\n",
                  g_op_names[op], calls, tried, unreached);
}

static void cancel_every_long_call(int32_t threads)
{
    demo d;
    demo_make(&d, threads);
    int deterministic = threads == 1;
    print_message("  %d thread%s:\n", threads, threads == 1 ? "" : "s");
    check_op(&d, OP_DETECT, deterministic);
    check_op(&d, OP_THIN, deterministic);
    CHECK_OK(vebs_solver_set_vedges(d.solver, d.ve));
    check_op(&d, OP_ASSEMBLE, deterministic);
    check_op(&d, OP_SOLVE, deterministic);
    check_op(&d, OP_INTERSECT, deterministic);
    check_op(&d, OP_CORRESPOND, deterministic);
    check_op(&d, OP_RETARGET, deterministic);
    const vebs_mesh *examples[1] = {d.target};
    const double initial[4] = {0.2, 0, 0, 0};
    CHECK_OK(vebs_rig_create(d.ctx, d.solver, (const vebs_mesh *const *)d.shapes, 4, examples, 1, initial, 4, &d.rig));
    CHECK_OK(vebs_rig_set_i32(d.rig, VEBS_RIG_ROUNDS, 2));
    check_op(&d, OP_RIG, deterministic);
    demo_free(&d);
}

static void test_cancel_every_long_call_one_thread(void **state)
{
    (void)state;
    cancel_every_long_call(1);
}

static void test_cancel_every_long_call_two_threads(void **state)
{
    (void)state;
    cancel_every_long_call(2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cancel_every_long_call_one_thread),
        cmocka_unit_test(test_cancel_every_long_call_two_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
