/* The solver under concurrency and in bulk: eight threads solving on one assembled solver give the
 * single-thread results bit for bit, as do other context thread counts; a batch equals one solve per
 * shape (across chunk boundaries, strides and float output); given gradients equal to the source's
 * reproduce the transfer; progress cancels assembly and batches; every allocation, CHOLMOD's
 * included, goes through the context's allocator and is returned. */
#include "common.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* A closed, bumpy double-walled tube: the outer wall over an inner wall, several shapes of it. */
typedef struct {
    uint32_t n, m, ring, rings;
    double *p;
    uint32_t *t;
} tube;

static tube make_tube(uint32_t ring, uint32_t rings, double inner)
{
    tube T;
    T.ring = ring, T.rings = rings;
    T.n = 2 * ring * rings;
    T.m = 2 * 2 * ring * (rings - 1);
    T.p = malloc(3 * T.n * sizeof *T.p);
    T.t = malloc(3 * T.m * sizeof *T.t);
    uint32_t k = 0;
    for (uint32_t wall = 0; wall < 2; wall++) {
        double r = wall ? inner : 1.0;
        for (uint32_t j = 0; j < rings; j++)
            for (uint32_t i = 0; i < ring; i++) {
                uint32_t v = wall * ring * rings + j * ring + i;
                double a = 6.283185307179586 * i / ring, z = 4.0 * j / (rings - 1);
                double bump = 1 + 0.1 * sin(3 * a) * cos(2 * z);
                T.p[3 * v] = r * bump * cos(a);
                T.p[3 * v + 1] = r * bump * sin(a);
                T.p[3 * v + 2] = z;
            }
        for (uint32_t j = 0; j + 1 < rings; j++)
            for (uint32_t i = 0; i < ring; i++) {
                uint32_t base = wall * ring * rings;
                uint32_t a = base + j * ring + i, b = base + j * ring + (i + 1) % ring;
                uint32_t c = a + ring, d = b + ring;
                uint32_t q[6] = {a, b, d, a, d, c};
                memcpy(T.t + 3 * k, q, sizeof q);
                k += 2;
            }
    }
    return T;
}

static void pose_of(const tube *T, int shape, double *out)
{
    for (uint32_t v = 0; v < T->n; v++) {
        const double *p = T->p + 3 * v;
        double s = 0.05 * (shape + 1);
        out[3 * v] = p[0] * (1 + s * sin(p[2] + shape));
        out[3 * v + 1] = p[1] * (1 - s * cos(2 * p[2]));
        out[3 * v + 2] = p[2] + s * p[0] * p[1];
    }
}

typedef struct {
    tube src, tgt;
    vebs_context *ctx;
    vebs_mesh *source, *target;
    vebs_corr *corr;
    vebs_vedges *ve;
    vebs_solver *solver;
} rig;

static void rig_make(rig *R, vebs_context *ctx, uint32_t ring, uint32_t rings)
{
    R->ctx = ctx;
    R->src = make_tube(ring, rings, 0.8);
    R->tgt = make_tube(ring, rings, 0.9);
    for (uint32_t v = 0; v < R->tgt.n; v++)
        R->tgt.p[3 * v] *= 1.2;
    CHECK_OK(vebs_mesh_create(ctx, R->src.p, R->src.n, 24, VEBS_TYPE_FLOAT64, R->src.t, R->src.m, 12, &R->source));
    CHECK_OK(vebs_mesh_create(ctx, R->tgt.p, R->tgt.n, 24, VEBS_TYPE_FLOAT64, R->tgt.t, R->tgt.m, 12, &R->target));
    CHECK_OK(vebs_corr_identity(ctx, R->source, R->target, &R->corr));
    CHECK_OK(vebs_solver_create(ctx, R->source, R->target, R->corr, &R->solver));
    /* Virtual edges from every other outer vertex to the inner one below it. */
    uint32_t half = R->tgt.n / 2, count = 0;
    uint32_t *pairs = malloc(half * sizeof *pairs);
    for (uint32_t v = 0; v < half; v += 2, count++)
        pairs[2 * count] = v, pairs[2 * count + 1] = v + half;
    CHECK_OK(vebs_vedges_from_pairs(ctx, R->target, pairs, count, &R->ve));
    free(pairs);
    CHECK_OK(vebs_solver_set_vedges(R->solver, R->ve));
}

static void rig_free(rig *R)
{
    vebs_solver_destroy(R->solver);
    vebs_vedges_destroy(R->ve);
    vebs_corr_destroy(R->corr);
    vebs_mesh_destroy(R->source);
    vebs_mesh_destroy(R->target);
    free(R->src.p), free(R->src.t), free(R->tgt.p), free(R->tgt.t);
}

#define SHAPES 40

typedef struct {
    const rig *R;
    const double *poses; /* SHAPES poses */
    double *out;         /* SHAPES results */
    int first, step;
    int32_t status;
} worker;

static void *solve_some(void *arg)
{
    worker *w = arg;
    uint32_t n = w->R->src.n;
    w->status = VEBS_OK;
    for (int round = 0; round < 3; round++)
        for (int s = w->first; s < SHAPES && w->status == VEBS_OK; s += w->step)
            w->status = vebs_solver_solve(w->R->solver, w->poses + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64, NULL,
                                          w->out + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64);
    return NULL;
}

static double *all_poses(const rig *R)
{
    double *poses = malloc(3 * (size_t)R->src.n * SHAPES * sizeof *poses);
    for (int s = 0; s < SHAPES; s++)
        pose_of(&R->src, s, poses + 3 * (size_t)R->src.n * s);
    return poses;
}

static void test_threads_bitwise(void **state)
{
    (void)state;
    rig R;
    rig_make(&R, NULL, 48, 40);
    CHECK_OK(vebs_solver_assemble(R.solver));
    uint32_t n = R.src.n;
    double *poses = all_poses(&R);
    size_t size = 3 * (size_t)n * SHAPES * sizeof(double);
    double *single = malloc(size), *threaded = malloc(size);
    worker one = {&R, poses, single, 0, 1, 0};
    solve_some(&one);
    CHECK_OK(one.status);
    memset(threaded, 0, size);
    pthread_t threads[8];
    worker workers[8];
    for (int i = 0; i < 8; i++) {
        workers[i] = (worker){&R, poses, threaded, i, 8, 0};
        assert_int_equal(pthread_create(&threads[i], NULL, solve_some, &workers[i]), 0);
    }
    for (int i = 0; i < 8; i++) {
        pthread_join(threads[i], NULL);
        CHECK_OK(workers[i].status);
    }
    assert_memory_equal(single, threaded, size);
    /* Other context thread counts give the same bits too (per-index writes, fixed summation order). */
    for (int32_t count = 2; count <= 3; count++) {
        vebs_context *ctx = NULL;
        CHECK_OK(vebs_context_create(&ctx));
        CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, count));
        rig T;
        rig_make(&T, ctx, 48, 40);
        CHECK_OK(vebs_solver_assemble(T.solver));
        worker w = {&T, poses, threaded, 0, 1, 0};
        memset(threaded, 0, size);
        solve_some(&w);
        CHECK_OK(w.status);
        assert_memory_equal(single, threaded, size);
        rig_free(&T);
        vebs_context_destroy(ctx);
    }
    free(poses), free(single), free(threaded);
    rig_free(&R);
}

/* A batch (two chunks of the multi-right-hand-side solve) equals one solve per shape; float output and
 * interleaved strides land where they should. */
static void test_batch_equals_single(void **state)
{
    (void)state;
    rig R;
    rig_make(&R, NULL, 32, 24);
    CHECK_OK(vebs_solver_assemble(R.solver));
    uint32_t n = R.src.n;
    double *poses = all_poses(&R);
    size_t size = 3 * (size_t)n * SHAPES * sizeof(double);
    double *single = malloc(size), *batch = malloc(size);
    for (int s = 0; s < SHAPES; s++)
        CHECK_OK(vebs_solver_solve(R.solver, poses + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64, NULL,
                                   single + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_solver_solve_batch(R.solver, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, batch,
                                     n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    double scale = 0, worst = 0;
    for (size_t i = 0; i < 3 * (size_t)n * SHAPES; i++) {
        scale = fmax(scale, fabs(single[i]));
        worst = fmax(worst, fabs(single[i] - batch[i]));
    }
    assert_true(worst <= 1e-12 * scale);
    /* Float output, 16-byte vertex stride, shapes interleaved vertex by vertex. */
    float *interleaved = malloc((size_t)n * SHAPES * 16);
    CHECK_OK(vebs_solver_solve_batch(R.solver, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL,
                                     interleaved, n, 16 * (uint64_t)n, 16, VEBS_TYPE_FLOAT32));
    for (int s = 0; s < SHAPES; s++)
        for (uint32_t v = 0; v < n; v++)
            for (int c = 0; c < 3; c++) {
                float f = interleaved[4 * ((size_t)n * s + v) + c];
                assert_true(fabs(f - single[3 * ((size_t)n * s + v) + c]) <= 1e-6 * (1 + scale));
            }
    /* The source's own gradients, given per triangle, reproduce the transfer exactly. */
    uint32_t m = R.tgt.m;
    double *gradients = malloc(9 * (size_t)m * 2 * sizeof *gradients);
    for (int s = 0; s < 2; s++) {
        const double *pose = poses + 3 * (size_t)n * s;
        for (uint32_t t = 0; t < m; t++) {
            /* S = V' V^-1 with V = [v2 - v1, v3 - v1, c / sqrt|c|], computed here by Cramer's rule. */
            double V[2][9];
            for (int k = 0; k < 2; k++) {
                const double *q = k ? pose : R.src.p;
                const uint32_t *tri = R.src.t + 3 * t;
                double e1[3], e2[3], c[3];
                for (int j = 0; j < 3; j++)
                    e1[j] = q[3 * tri[1] + j] - q[3 * tri[0] + j], e2[j] = q[3 * tri[2] + j] - q[3 * tri[0] + j];
                c[0] = e1[1] * e2[2] - e1[2] * e2[1], c[1] = e1[2] * e2[0] - e1[0] * e2[2], c[2] = e1[0] * e2[1] - e1[1] * e2[0];
                double l = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
                for (int j = 0; j < 3; j++)
                    V[k][3 * j] = e1[j], V[k][3 * j + 1] = e2[j], V[k][3 * j + 2] = c[j] / sqrt(l);
            }
            const double *A = V[0];
            double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
                         A[2] * (A[3] * A[7] - A[4] * A[6]);
            double inv[9];
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) {
                    /* inverse[r][c] = cofactor[c][r] / det */
                    int r0 = (c + 1) % 3, r1 = (c + 2) % 3, c0 = (r + 1) % 3, c1 = (r + 2) % 3;
                    inv[3 * r + c] = (A[3 * r0 + c0] * A[3 * r1 + c1] - A[3 * r0 + c1] * A[3 * r1 + c0]) / det;
                }
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++)
                    gradients[9 * ((size_t)m * s + t) + 3 * r + c] =
                        V[1][3 * r] * inv[c] + V[1][3 * r + 1] * inv[3 + c] + V[1][3 * r + 2] * inv[6 + c];
        }
    }
    double *given = malloc(3 * (size_t)n * 2 * sizeof *given);
    CHECK_OK(vebs_solver_solve_gradients(R.solver, 2, gradients, m, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64,
                                         NULL, given, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    for (size_t i = 0; i < 3 * (size_t)n * 2; i++)
        assert_true(fabs(given[i] - single[i]) <= 1e-10 * scale);
    assert_int_equal(vebs_solver_solve_gradients(R.solver, 1, gradients, m - 1, poses, n, 0, 24, VEBS_TYPE_FLOAT64, NULL,
                                                 given, n, 0, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_MISMATCH);
    gradients[9 * 5 + 4] = NAN;
    assert_int_equal(vebs_solver_solve_gradients(R.solver, 1, gradients, m, poses, n, 0, 24, VEBS_TYPE_FLOAT64, NULL,
                                                 given, n, 0, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "triangle 5"));
    /* No shapes: nothing to do. */
    CHECK_OK(vebs_solver_solve_batch(R.solver, 0, NULL, n, 0, 24, VEBS_TYPE_FLOAT64, NULL, NULL, 0, 0, 24,
                                     VEBS_TYPE_FLOAT64));
    free(given), free(gradients), free(interleaved), free(poses), free(single), free(batch);
    rig_free(&R);
}

typedef struct {
    int calls, cancel_at;
    int32_t stage_seen;
} progress_state;

static int32_t progress(void *user, int32_t stage, double fraction)
{
    progress_state *p = user;
    assert_true(fraction >= 0 && fraction <= 1);
    p->stage_seen = stage;
    return ++p->calls >= p->cancel_at;
}

static void test_cancel(void **state)
{
    (void)state;
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    progress_state p = {0, 1, 0};
    CHECK_OK(vebs_context_set_progress(ctx, progress, &p));
    rig R;
    rig_make(&R, ctx, 24, 12);
    assert_int_equal(vebs_solver_assemble(R.solver), VEBS_ERROR_CANCELLED);
    assert_int_equal(p.stage_seen, VEBS_STAGE_ASSEMBLE);
    int32_t assembled = 1;
    CHECK_OK(vebs_solver_get_i32(R.solver, VEBS_SOLVER_ASSEMBLED, &assembled));
    assert_int_equal(assembled, 0);
    p.calls = 0, p.cancel_at = 1000;
    CHECK_OK(vebs_solver_assemble(R.solver));
    /* A batch of two chunks reports at its start and after each chunk; cancel at the start. */
    uint32_t n = R.src.n;
    double *poses = all_poses(&R), *out = malloc(3 * (size_t)n * SHAPES * sizeof *out);
    p.calls = 0, p.cancel_at = 1;
    assert_int_equal(vebs_solver_solve_batch(R.solver, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL,
                                             out, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_CANCELLED);
    assert_int_equal(p.stage_seen, VEBS_STAGE_SOLVE);
    p.calls = 0, p.cancel_at = 1000;
    CHECK_OK(vebs_solver_solve_batch(R.solver, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                     24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    assert_int_equal(p.calls, 3);
    free(poses), free(out);
    rig_free(&R);
    vebs_context_destroy(ctx);
}

/* A counting allocator: every allocation of the solver, CHOLMOD's included, passes through it and is
 * returned by the end. */
typedef struct {
    int64_t live, calls;
    int64_t bytes;
} counter;

static void *count_malloc(void *user, uint64_t size)
{
    counter *c = user;
    uint64_t *p = malloc(size + 16);
    if (!p)
        return NULL;
    p[0] = size;
    __atomic_add_fetch(&c->live, 1, __ATOMIC_RELAXED);
    __atomic_add_fetch(&c->calls, 1, __ATOMIC_RELAXED);
    __atomic_add_fetch(&c->bytes, (int64_t)size, __ATOMIC_RELAXED);
    return p + 2;
}

static void count_free(void *user, void *pointer)
{
    counter *c = user;
    if (!pointer)
        return;
    uint64_t *p = (uint64_t *)pointer - 2;
    __atomic_sub_fetch(&c->live, 1, __ATOMIC_RELAXED);
    __atomic_sub_fetch(&c->bytes, (int64_t)p[0], __ATOMIC_RELAXED);
    free(p);
}

static void *count_realloc(void *user, void *pointer, uint64_t size)
{
    if (pointer == NULL)
        return count_malloc(user, size);
    counter *c = user;
    uint64_t *p = (uint64_t *)pointer - 2, old = p[0];
    uint64_t *q = realloc(p, size + 16);
    if (!q)
        return NULL;
    q[0] = size;
    __atomic_add_fetch(&c->bytes, (int64_t)size - (int64_t)old, __ATOMIC_RELAXED);
    return q + 2;
}

static void test_allocations_routed(void **state)
{
    (void)state;
    counter c = {0, 0, 0};
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_allocator(ctx, count_malloc, count_realloc, count_free, &c));
    rig R;
    rig_make(&R, ctx, 40, 30);
    int64_t before = c.bytes;
    CHECK_OK(vebs_solver_assemble(R.solver));
    int64_t nonzeros = 0;
    CHECK_OK(vebs_solver_get_i64(R.solver, VEBS_SOLVER_NONZERO_COUNT, &nonzeros));
    /* The factor's values (8 bytes per nonzero at least) live in this allocator. */
    assert_true(c.bytes - before >= 8 * nonzeros);
    uint32_t n = R.src.n;
    double *poses = all_poses(&R), *out = malloc(3 * (size_t)n * SHAPES * sizeof *out);
    /* The first batch and single solve leave their buffers with the solver (one set each); the same
     * solves again allocate nothing and return what they take. */
    int64_t calls = 0, live = 0;
    for (int round = 0; round < 3; round++) {
        CHECK_OK(vebs_solver_solve_batch(R.solver, SHAPES, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL,
                                         out, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_solver_solve(R.solver, poses, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64));
        if (round > 0) {
            assert_int_equal(c.live, live);
            assert_int_equal(c.calls, calls);
        }
        live = c.live, calls = c.calls;
    }
    /* Assembling again drops them (they were made for the old factor). */
    int64_t kept = c.live;
    CHECK_OK(vebs_solver_assemble(R.solver));
    assert_true(c.live < kept);
    rig_free(&R);
    vebs_context_destroy(ctx);
    assert_int_equal(c.live, 0);
    assert_int_equal(c.bytes, 0);
    free(poses), free(out);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_threads_bitwise),
        cmocka_unit_test(test_batch_equals_single),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_allocations_routed),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
