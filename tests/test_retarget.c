/* Expression retargeting (lib/retarget/retarget.c): the fitted weights against the closed form of disjoint
 * shapes and the KKT conditions of the full energy computed from positions, masks, host layouts,
 * sequences split anywhere, threads, synthesis, every failure; on the ICT head a 300-frame synthetic
 * performance recovered within the bounds; and the `vebs retarget` command end to end. */
#include "common.h"

#include "ict_expressions.h"
#include "ict_skin_socket.h"
#include "synthetic_performance.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

/* A w x h grid of triangles with a little relief, so no two vertices coincide. */
static vebs_mesh *grid(uint32_t w, uint32_t h)
{
    uint32_t n = (w + 1) * (h + 1);
    double *p = malloc(3 * n * sizeof *p);
    uint32_t *t = malloc(6 * w * h * sizeof *t);
    assert_non_null(p), assert_non_null(t);
    for (uint32_t y = 0; y <= h; y++)
        for (uint32_t x = 0; x <= w; x++) {
            uint32_t v = y * (w + 1) + x;
            p[3 * v] = x, p[3 * v + 1] = y, p[3 * v + 2] = 0.1 * sin(x + 2.0 * y);
        }
    for (uint32_t y = 0, f = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++, f += 2) {
            uint32_t v = y * (w + 1) + x;
            uint32_t q[6] = {v, v + 1, v + w + 2, v, v + w + 2, v + w + 1};
            memcpy(t + 3 * f, q, sizeof q);
        }
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, n, 24, VEBS_TYPE_FLOAT64, t, 2 * w * h, 12, &mesh));
    free(p), free(t);
    return mesh;
}

/* n shapes on `rest`: shape i displaces vertices randomly; with `disjoint`, only the vertices
 * v = i mod n (so the offsets are orthogonal). Positions of shape i go to pos + i * 3 * nv. */
static vebs_mesh **make_shapes(const vebs_mesh *rest, uint32_t n, int disjoint, uint64_t seed, double **pos)
{
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv);
    vebs_mesh **shapes = malloc(n * sizeof *shapes);
    *pos = malloc((size_t)n * 3 * nv * sizeof **pos);
    assert_non_null(shapes), assert_non_null(*pos);
    uint64_t rng = seed;
    for (uint32_t i = 0; i < n; i++) {
        double *p = *pos + (size_t)i * 3 * nv;
        memcpy(p, a0, 3 * nv * sizeof *p);
        for (uint32_t v = 0; v < nv; v++)
            if (!disjoint || v % n == i)
                for (int c = 0; c < 3; c++)
                    p[3 * v + c] += test_rand_uniform(&rng) - 0.5;
        CHECK_OK(vebs_mesh_with_positions(rest, p, nv, 24, VEBS_TYPE_FLOAT64, &shapes[i]));
    }
    free(a0);
    return shapes;
}

static void destroy_shapes(vebs_mesh **shapes, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        vebs_mesh_destroy(shapes[i]);
    free(shapes);
}

/* Frames A0 + sum_i w_i (A_i - A0) + off-span noise, computed here from positions (not by the
 * library): `weights` frame after frame, `noise` uniform in [-noise, noise] per coordinate. */
static double *make_frames(const double *a0, const double *shape_pos, uint32_t nv, uint32_t n,
                           const double *weights, uint32_t frames, double noise, uint64_t seed)
{
    double *out = malloc((size_t)frames * 3 * nv * sizeof *out);
    assert_non_null(out);
    uint64_t rng = seed;
    for (uint32_t f = 0; f < frames; f++)
        for (size_t k = 0; k < 3 * (size_t)nv; k++) {
            double x = a0[k];
            for (uint32_t i = 0; i < n; i++)
                x += weights[(size_t)f * n + i] * (shape_pos[(size_t)i * 3 * nv + k] - a0[k]);
            out[(size_t)f * 3 * nv + k] = x + noise * (2 * test_rand_uniform(&rng) - 1);
        }
    return out;
}

static void random_weights(uint64_t seed, uint32_t count, double lo, double hi, double *w)
{
    uint64_t rng = seed;
    for (uint32_t k = 0; k < count; k++)
        w[k] = lo + (hi - lo) * test_rand_uniform(&rng);
}

static vebs_retarget *make_retarget(vebs_context *ctx, const vebs_mesh *rest, vebs_mesh **shapes, uint32_t n,
                                    double lambda, double mu)
{
    vebs_retarget *rt = NULL;
    CHECK_OK(vebs_retarget_create(ctx, rest, (const vebs_mesh *const *)shapes, n, &rt));
    CHECK_OK(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, lambda));
    CHECK_OK(vebs_retarget_set_f64(rt, VEBS_RETARGET_MU, mu));
    return rt;
}

static void fit(const vebs_retarget *rt, const double *frames, uint32_t count, uint32_t nv, const double *prev,
                double *w, uint32_t n)
{
    CHECK_OK(vebs_retarget_fit(rt, count, frames, nv, (uint64_t)nv * 24, 24, VEBS_TYPE_FLOAT64, prev, w,
                               (uint64_t)count * n));
}

/* The largest KKT violation of frame f's energy ||r - D w||^2 + lambda |w|^2 + mu |w - prev|^2
 * (prev NULL: no temporal term) on the vertices with mask[v] != 0 (mask NULL: all), computed from
 * positions in long double: half the gradient is g = D^T (D w - r) + lambda w + mu (w - prev); interior
 * weights need g = 0, weights at 0 need g >= 0, at 1 g <= 0. Relative to sum_j |H_ij| + |c_i|. */
static double kkt_violation(const double *a0, const double *shape_pos, uint32_t nv, uint32_t n,
                            const uint8_t *mask, const double *frame, double lambda, double mu,
                            const double *prev, const double *w)
{
    double worst = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (!(w[i] >= 0 && w[i] <= 1))
            return INFINITY;
        long double g = lambda * w[i] + (prev ? mu * (w[i] - prev[i]) : 0);
        double scale = lambda + (prev ? mu * (1 + fabs(prev[i])) : 0);
        for (uint32_t v = 0; v < nv; v++) {
            if (mask && !mask[v])
                continue;
            for (int c = 0; c < 3; c++) {
                size_t k = 3 * (size_t)v + c;
                long double di = shape_pos[(size_t)i * 3 * nv + k] - a0[k];
                long double residual = -(long double)(frame[k] - a0[k]);
                for (uint32_t j = 0; j < n; j++) {
                    long double dj = shape_pos[(size_t)j * 3 * nv + k] - a0[k];
                    residual += dj * w[j];
                    scale += (double)fabsl(di * dj);
                }
                g += di * residual;
                scale += (double)fabsl(di * (frame[k] - a0[k]));
            }
        }
        double v = w[i] == 0 ? fmax(0.0, (double)-g) : w[i] == 1 ? fmax(0.0, (double)g) : fabs((double)g);
        worst = fmax(worst, v / scale);
    }
    return worst;
}

static void test_disjoint_closed_form(void **state)
{
    (void)state;
    /* Orthogonal offsets make G diagonal, so each weight is its own 1-D problem:
     * w_i = clip((d_i . r + mu prev_i) / (|d_i|^2 + lambda + mu), 0, 1), mu = 0 for the first frame. */
    const uint32_t n = 5, frames = 24;
    const double lambda = 0.02, mu = 0.3;
    vebs_mesh *rest = grid(6, 6);
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 1, 5, &pos);
    double truth[24 * 5], w[24 * 5], ref[24 * 5];
    random_weights(8, frames * n, -0.4, 1.4, truth);
    double *f = make_frames(a0, pos, nv, n, truth, frames, 0.05, 9);
    vebs_retarget *rt = make_retarget(NULL, rest, shapes, n, lambda, mu);
    const double start[5] = {0.5, 0, 1, 0.25, 2.0}; /* a host's previous weights: clipped as warm start */
    for (int with_start = 0; with_start < 2; with_start++) {
        const double *host_prev = with_start ? start : NULL;
        fit(rt, f, frames, nv, host_prev, w, n);
        for (uint32_t t = 0; t < frames; t++) {
            const double *prev = t ? ref + (size_t)(t - 1) * n : host_prev;
            for (uint32_t i = 0; i < n; i++) {
                double dr = 0, dd = 0;
                for (size_t k = 0; k < 3 * (size_t)nv; k++) {
                    double d = pos[(size_t)i * 3 * nv + k] - a0[k];
                    dr += d * (f[(size_t)t * 3 * nv + k] - a0[k]);
                    dd += d * d;
                }
                double x = (dr + (prev ? mu * prev[i] : 0)) / (dd + lambda + (prev ? mu : 0));
                ref[t * n + i] = x < 0 ? 0 : x > 1 ? 1 : x;
                if (fabs(w[t * n + i] - ref[t * n + i]) > 1e-12)
                    fail_msg("start %d frame %u weight %u: %.15g, closed form %.15g", with_start, t, i,
                             w[t * n + i], ref[t * n + i]);
            }
        }
    }
    /* Both bounds were reached. */
    int lo = 0, hi = 0;
    for (uint32_t k = 0; k < frames * n; k++)
        lo += w[k] == 0, hi += w[k] == 1;
    assert_true(lo > 0 && hi > 0);
    vebs_retarget_destroy(rt);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    free(a0), free(pos), free(f);
}

static void test_overlapping_kkt_and_recovery(void **state)
{
    (void)state;
    const uint32_t n = 6, frames = 40;
    vebs_mesh *rest = grid(5, 4);
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 0, 17, &pos);
    double truth[40 * 6], w[40 * 6];
    /* Off-span frames with weights beyond the box: the answer is a true bounded optimum. */
    random_weights(3, frames * n, -0.5, 1.5, truth);
    double *f = make_frames(a0, pos, nv, n, truth, frames, 0.2, 4);
    vebs_retarget *rt = make_retarget(NULL, rest, shapes, n, 1e-3, 0.05);
    fit(rt, f, frames, nv, NULL, w, n);
    int bounded = 0;
    for (uint32_t t = 0; t < frames; t++) {
        double v = kkt_violation(a0, pos, nv, n, NULL, f + (size_t)t * 3 * nv, 1e-3, 0.05,
                                 t ? w + (size_t)(t - 1) * n : NULL, w + (size_t)t * n);
        if (v > 1e-12)
            fail_msg("frame %u: KKT violation %.3g", t, v);
        for (uint32_t i = 0; i < n; i++)
            bounded += w[t * n + i] == 0 || w[t * n + i] == 1;
    }
    assert_true(bounded > 20);
    /* In-span frames with weights in the box and no regularisation: recovered to rounding. */
    random_weights(5, frames * n, 0, 1, truth);
    for (uint32_t k = 0; k < frames * n; k += 7)
        truth[k] = k % 2 ? 1.0 : 0.0;
    free(f);
    f = make_frames(a0, pos, nv, n, truth, frames, 0, 0);
    CHECK_OK(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, 0));
    CHECK_OK(vebs_retarget_set_f64(rt, VEBS_RETARGET_MU, 0));
    fit(rt, f, frames, nv, NULL, w, n);
    for (uint32_t k = 0; k < frames * n; k++)
        if (fabs(w[k] - truth[k]) > 1e-12)
            fail_msg("weight %u of frame %u: %.15g, true %.15g", k % n, k / n, w[k], truth[k]);
    vebs_retarget_destroy(rt);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    free(a0), free(pos), free(f);
}

static void test_mask(void **state)
{
    (void)state;
    const uint32_t n = 4, frames = 10;
    vebs_mesh *rest = grid(6, 5);
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 0, 23, &pos);
    double truth[10 * 4], w[10 * 4], w2[10 * 4];
    random_weights(6, frames * n, -0.2, 1.2, truth);
    double *f = make_frames(a0, pos, nv, n, truth, frames, 0.1, 7);
    uint8_t *mask = calloc(nv, 1);
    assert_non_null(mask);
    uint32_t selected = 0;
    for (uint32_t v = 0; v < nv; v++)
        if (v % 3 != 1)
            mask[v] = 1, selected++;
    vebs_retarget *rt = make_retarget(NULL, rest, shapes, n, 1e-4, 0.01);
    CHECK_OK(vebs_retarget_set_mask(rt, mask, nv));
    int64_t count = 0;
    CHECK_OK(vebs_retarget_get_i64(rt, VEBS_RETARGET_FIT_VERTEX_COUNT, &count));
    assert_int_equal(count, selected);
    fit(rt, f, frames, nv, NULL, w, n);
    for (uint32_t t = 0; t < frames; t++)
        assert_true(kkt_violation(a0, pos, nv, n, mask, f + (size_t)t * 3 * nv, 1e-4, 0.01,
                                  t ? w + (size_t)(t - 1) * n : NULL, w + (size_t)t * n) <= 1e-12);
    /* Vertices outside the mask are not read: NaN there changes nothing, bit for bit. */
    for (uint32_t t = 0; t < frames; t++)
        for (uint32_t v = 0; v < nv; v++)
            if (!mask[v])
                f[(size_t)t * 3 * nv + 3 * v + 1] = NAN;
    fit(rt, f, frames, nv, NULL, w2, n);
    assert_memory_equal(w, w2, sizeof w);
    /* A masked vertex that is not finite is named (vertex 5 of frame 3: 5 % 3 != 1, in the mask). */
    f[(size_t)3 * 3 * nv + 3 * 5] = -INFINITY;
    assert_int_equal(vebs_retarget_fit(rt, frames, f, nv, (uint64_t)nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w2,
                                       frames * n),
                     VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "frame 3: vertex 5 "));
    f[(size_t)3 * 3 * nv + 3 * 5] = a0[3 * 5];
    /* Clearing the mask fits every vertex again, and now the NaN is read. */
    CHECK_OK(vebs_retarget_set_mask(rt, NULL, 0));
    CHECK_OK(vebs_retarget_get_i64(rt, VEBS_RETARGET_FIT_VERTEX_COUNT, &count));
    assert_int_equal(count, nv);
    assert_int_equal(vebs_retarget_fit(rt, frames, f, nv, (uint64_t)nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w2,
                                       frames * n),
                     VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "frame 0: vertex 1 "));
    /* Mask errors. */
    memset(mask, 0, nv);
    assert_int_equal(vebs_retarget_set_mask(rt, mask, nv), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_retarget_set_mask(rt, mask, nv - 1), VEBS_ERROR_MISMATCH);
    vebs_retarget_destroy(rt);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    free(a0), free(pos), free(f), free(mask);
}

static void test_host_layouts(void **state)
{
    (void)state;
    /* Float frames in an interleaved buffer (20-byte vertices, padded frames) fit exactly like the same
     * values as padded doubles (float to double is exact; both go through the residual conversion), and
     * like packed doubles (multiplied where they lie, D^T F - D^T A0) to rounding. */
    const uint32_t n = 3, frames = 7;
    vebs_mesh *rest = grid(4, 4);
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 0, 31, &pos);
    double truth[7 * 3], w[7 * 3], w2[7 * 3], w3[7 * 3];
    random_weights(10, frames * n, 0, 1, truth);
    double *f = make_frames(a0, pos, nv, n, truth, frames, 0.01, 11);
    const uint32_t stride = 20, dstride = 32;
    const uint64_t frame_stride = (uint64_t)nv * stride + 12, dframe_stride = (uint64_t)nv * dstride + 8;
    unsigned char *buffer = calloc(frames, frame_stride), *dbuffer = calloc(frames, dframe_stride);
    assert_non_null(buffer), assert_non_null(dbuffer);
    for (uint32_t t = 0; t < frames; t++)
        for (uint32_t v = 0; v < nv; v++) {
            float x[3];
            double d[3];
            for (int c = 0; c < 3; c++) {
                x[c] = (float)f[(size_t)t * 3 * nv + 3 * v + c];
                d[c] = f[(size_t)t * 3 * nv + 3 * v + c] = x[c];
            }
            memcpy(buffer + t * frame_stride + (size_t)v * stride, x, sizeof x);
            memcpy(dbuffer + t * dframe_stride + (size_t)v * dstride, d, sizeof d);
        }
    vebs_retarget *rt = make_retarget(NULL, rest, shapes, n, 1e-3, 1e-2);
    fit(rt, f, frames, nv, NULL, w, n);
    CHECK_OK(vebs_retarget_fit(rt, frames, buffer, nv, frame_stride, stride, VEBS_TYPE_FLOAT32, NULL, w2,
                               frames * n));
    CHECK_OK(vebs_retarget_fit(rt, frames, dbuffer, nv, dframe_stride, dstride, VEBS_TYPE_FLOAT64, NULL, w3,
                               frames * n));
    assert_memory_equal(w2, w3, sizeof w);
    for (uint32_t k = 0; k < frames * n; k++)
        assert_true(fabs(w[k] - w2[k]) < 1e-12);
    vebs_retarget_destroy(rt);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    free(a0), free(pos), free(f), free(buffer), free(dbuffer);
}

typedef struct {
    const vebs_retarget *rt;
    const double *frames;
    uint32_t count, nv, n;
    double *w;
} fit_job;

static void *fit_thread(void *arg)
{
    fit_job *j = arg;
    for (int r = 0; r < 3; r++)
        if (vebs_retarget_fit(j->rt, j->count, j->frames, j->nv, (uint64_t)j->nv * 24, 24, VEBS_TYPE_FLOAT64, NULL,
                              j->w, (uint64_t)j->count * j->n) != VEBS_OK)
            j->w[0] = NAN;
    return NULL;
}

static void test_sequences_and_threads(void **state)
{
    (void)state;
    const uint32_t n = 5, frames = 120;
    vebs_mesh *rest = grid(8, 8);
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 0, 41, &pos);
    double *truth = malloc(frames * n * sizeof *truth), *whole = malloc(frames * n * sizeof *whole);
    double *split = malloc(frames * n * sizeof *split), *other = malloc(frames * n * sizeof *other);
    assert_non_null(truth), assert_non_null(whole), assert_non_null(split), assert_non_null(other);
    perf_weights(12, frames, n, frames / 12, truth);
    double *f = make_frames(a0, pos, nv, n, truth, frames, 0.05, 13);
    vebs_retarget *rt = make_retarget(NULL, rest, shapes, n, 1e-3, 0.1);
    fit(rt, f, frames, nv, NULL, whole, n);
    /* Split anywhere, continuing with previous_weights; one frame per call too. Only the rounding of
     * the product (one dgemm per block against dgemv per frame) may differ. */
    const uint32_t cuts[] = {0, 1, 37, 38, 90, 120};
    for (size_t c = 0; c + 1 < sizeof cuts / sizeof cuts[0]; c++)
        fit(rt, f + (size_t)cuts[c] * 3 * nv, cuts[c + 1] - cuts[c], nv, cuts[c] ? split + (cuts[c] - 1) * n : NULL,
            split + (size_t)cuts[c] * n, n);
    for (uint32_t k = 0; k < frames * n; k++)
        assert_true(fabs(split[k] - whole[k]) < 1e-12);
    for (uint32_t t = 0; t < frames; t++)
        fit(rt, f + (size_t)t * 3 * nv, 1, nv, t ? other + (t - 1) * n : NULL, other + (size_t)t * n, n);
    for (uint32_t k = 0; k < frames * n; k++)
        assert_true(fabs(other[k] - whole[k]) < 1e-12);
    /* The context's thread count does not change a bit. */
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 3));
    vebs_retarget *rt3 = make_retarget(ctx, rest, shapes, n, 1e-3, 0.1);
    fit(rt3, f, frames, nv, NULL, other, n);
    assert_memory_equal(other, whole, frames * n * sizeof *whole);
    /* Threads sharing one fitter. */
    fit_job jobs[2] = {{rt3, f, frames, nv, n, other}, {rt3, f, frames, nv, n, split}};
    pthread_t threads[2];
    for (int i = 0; i < 2; i++)
        assert_int_equal(pthread_create(&threads[i], NULL, fit_thread, &jobs[i]), 0);
    for (int i = 0; i < 2; i++)
        pthread_join(threads[i], NULL);
    assert_memory_equal(other, whole, frames * n * sizeof *whole);
    assert_memory_equal(split, whole, frames * n * sizeof *whole);
    /* The host's handles may go first: the fitter keeps its meshes and context alive. */
    vebs_context_destroy(ctx);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    fit(rt3, f, frames, nv, NULL, other, n);
    assert_memory_equal(other, whole, frames * n * sizeof *whole);
    vebs_retarget_destroy(rt3);
    vebs_retarget_destroy(rt);
    free(a0), free(pos), free(f), free(truth), free(whole), free(split), free(other);
}

static void test_blend_shapes(void **state)
{
    (void)state;
    const uint32_t n = 4;
    vebs_mesh *rest = grid(3, 3);
    uint32_t nv = 0;
    double *b0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 0, 51, &pos);
    /* Weights outside [0, 1] are played as given (hosts may extrapolate). */
    const double w[4] = {0.5, -0.25, 0, 1.5};
    double *out = malloc(3 * nv * sizeof *out);
    float *outf = malloc(4 * nv * sizeof *outf);
    assert_non_null(out), assert_non_null(outf);
    CHECK_OK(vebs_blend_shapes(rest, (const vebs_mesh *const *)shapes, n, w, n, out, nv, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_blend_shapes(rest, (const vebs_mesh *const *)shapes, n, w, n, outf, nv, 16, VEBS_TYPE_FLOAT32));
    for (uint32_t v = 0; v < nv; v++)
        for (int c = 0; c < 3; c++) {
            double x = b0[3 * v + c];
            for (uint32_t i = 0; i < n; i++)
                x += w[i] * (pos[(size_t)i * 3 * nv + 3 * v + c] - b0[3 * v + c]);
            assert_true(fabs(out[3 * v + c] - x) < 1e-13);
            assert_true(outf[4 * v + c] == (float)out[3 * v + c]);
        }
    /* No shapes: the rest mesh. */
    CHECK_OK(vebs_blend_shapes(rest, NULL, 0, NULL, 0, out, nv, 24, VEBS_TYPE_FLOAT64));
    assert_memory_equal(out, b0, 3 * nv * sizeof *out);
    /* Failures. */
    const vebs_mesh *const *s = (const vebs_mesh *const *)shapes;
    assert_int_equal(vebs_blend_shapes(rest, s, n, w, n - 1, out, nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH);
    assert_int_equal(vebs_blend_shapes(rest, s, n, w, n, out, nv - 1, 24, VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_blend_shapes(rest, s, n, w, n, out, nv, 8, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_blend_shapes(NULL, s, n, w, n, out, nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    const double bad[4] = {0, NAN, 0, 0};
    assert_int_equal(vebs_blend_shapes(rest, s, n, bad, n, out, nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "weight 1"));
    vebs_mesh *small = grid(2, 2);
    const vebs_mesh *mixed[4] = {shapes[0], small, shapes[2], shapes[3]};
    assert_int_equal(vebs_blend_shapes(rest, mixed, n, w, n, out, nv, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "shape 1"));
    vebs_mesh_destroy(small);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    free(b0), free(pos), free(out), free(outf);
}

/* Progress hook: counts its calls and cancels once `fraction` reaches the threshold in `user`. */
typedef struct {
    int calls;
    double cancel_at;
} progress_probe;

static int32_t probe_progress(void *user, int32_t stage, double fraction)
{
    progress_probe *p = user;
    p->calls++;
    return stage == VEBS_STAGE_RETARGET && fraction >= p->cancel_at;
}

static void test_failures(void **state)
{
    (void)state;
    const uint32_t n = 3;
    vebs_mesh *rest = grid(3, 3), *small = grid(2, 2);
    uint32_t nv = 0;
    double *a0 = test_positions(rest, &nv), *pos = NULL;
    vebs_mesh **shapes = make_shapes(rest, n, 0, 61, &pos);
    const vebs_mesh *const *s = (const vebs_mesh *const *)shapes;
    vebs_retarget *rt = (vebs_retarget *)0x1;
    assert_int_equal(vebs_retarget_create(NULL, rest, s, 0, &rt), VEBS_ERROR_EMPTY);
    assert_null(rt);
    assert_int_equal(vebs_retarget_create(NULL, NULL, s, n, &rt), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_retarget_create(NULL, rest, NULL, n, &rt), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_retarget_create(NULL, rest, s, n, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    const vebs_mesh *mixed[3] = {shapes[0], shapes[1], small};
    assert_int_equal(vebs_retarget_create(NULL, rest, mixed, n, &rt), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "shape 2 has 9 vertices, but the rest mesh has 16"));
    CHECK_OK(vebs_retarget_create(NULL, rest, s, n, &rt));

    /* Parameters: defaults, bounds, rejections. */
    double v = 0, lo = 1, hi = 0;
    CHECK_OK(vebs_retarget_get_f64(rt, VEBS_RETARGET_LAMBDA, &v));
    assert_true(v == 1e-7);
    CHECK_OK(vebs_retarget_get_f64(rt, VEBS_RETARGET_MU, &v));
    assert_true(v == 1e-6);
    CHECK_OK(vebs_retarget_bounds_f64(VEBS_RETARGET_MU, &lo, &hi));
    assert_true(lo == 0 && hi >= 1e6);
    assert_int_equal(vebs_retarget_set_f64(rt, VEBS_RETARGET_MU, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, NAN), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, 2 * hi), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_retarget_set_f64(rt, 99, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_retarget_get_f64(rt, 99, &v), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_retarget_bounds_f64(99, &lo, &hi), VEBS_ERROR_UNKNOWN_KEY);
    int64_t i64 = 0;
    CHECK_OK(vebs_retarget_get_i64(rt, VEBS_RETARGET_SHAPE_COUNT, &i64));
    assert_int_equal(i64, n);
    CHECK_OK(vebs_retarget_get_i64(rt, VEBS_RETARGET_VERTEX_COUNT, &i64));
    assert_int_equal(i64, nv);
    assert_int_equal(vebs_retarget_get_i64(rt, VEBS_RETARGET_LAMBDA, &i64), VEBS_ERROR_UNKNOWN_KEY);

    /* Fit arguments. */
    double w[2 * 3];
    double frames[2 * 16 * 3];
    memcpy(frames, a0, 16 * 3 * sizeof *a0);
    memcpy(frames + 48, a0, 16 * 3 * sizeof *a0);
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 5),
                     VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv - 1, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6),
                     VEBS_ERROR_MISMATCH);
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 12, VEBS_TYPE_FLOAT64, NULL, w, 6),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_retarget_fit(rt, 2, NULL, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, NULL, 6),
                     VEBS_ERROR_INVALID_ARGUMENT);
    const double bad_prev[3] = {0, INFINITY, 0};
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, bad_prev, w, 6),
                     VEBS_ERROR_NON_FINITE);
    frames[48 + 3 * 5 + 2] = INFINITY;
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6),
                     VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "frame 1: vertex 5 "));
    frames[48 + 3 * 5 + 2] = a0[3 * 5 + 2];
    /* Finite coordinates so large that the product with the basis overflows. */
    for (int k = 0; k < 48; k++)
        frames[48 + k] = 1.5e308;
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6),
                     VEBS_ERROR_NUMERICAL);
    assert_non_null(strstr(vebs_last_error_message(), "frame 1: the product with the basis overflows"));
    memcpy(frames + 48, a0, 16 * 3 * sizeof *a0);
    CHECK_OK(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6));
    for (int k = 0; k < 6; k++)
        assert_true(w[k] == 0); /* rest frames have zero weights exactly */
    CHECK_OK(vebs_retarget_fit(rt, 0, NULL, nv, 0, 24, VEBS_TYPE_FLOAT64, NULL, NULL, 0));
    vebs_retarget_destroy(rt);
    vebs_retarget_destroy(NULL);

    /* A duplicated shape makes G singular: with no regularisation a frame whose warm start frees both
     * copies cannot be solved (the message names the frame), the default lambda resolves it. */
    const vebs_mesh *twins[3] = {shapes[0], shapes[0], shapes[1]};
    CHECK_OK(vebs_retarget_create(NULL, rest, twins, 3, &rt));
    const double prev[3] = {0.3, 0.3, 0};
    CHECK_OK(vebs_retarget_fit(rt, 1, frames, nv, 0, 24, VEBS_TYPE_FLOAT64, prev, w, 3));
    CHECK_OK(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, 0));
    CHECK_OK(vebs_retarget_set_f64(rt, VEBS_RETARGET_MU, 0));
    assert_int_equal(vebs_retarget_fit(rt, 1, frames, nv, 0, 24, VEBS_TYPE_FLOAT64, prev, w, 3),
                     VEBS_ERROR_NOT_POSITIVE_DEFINITE);
    assert_non_null(strstr(vebs_last_error_message(), "frame 0: "));
    vebs_retarget_destroy(rt);

    /* Progress from 0 to 1, and cancellation through the hook. */
    vebs_context *ctx = NULL;
    progress_probe probe = {0, 2.0};
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_progress(ctx, probe_progress, &probe));
    CHECK_OK(vebs_retarget_create(ctx, rest, s, n, &rt));
    CHECK_OK(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6));
    assert_true(probe.calls >= 2);
    probe.cancel_at = 0;
    assert_int_equal(vebs_retarget_fit(rt, 2, frames, nv, nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w, 6),
                     VEBS_ERROR_CANCELLED);
    vebs_retarget_destroy(rt);
    vebs_context_destroy(ctx);
    destroy_shapes(shapes, n);
    vebs_mesh_destroy(rest);
    vebs_mesh_destroy(small);
    free(a0), free(pos);
}

/* ---- ICT head ------------------------------------------------------------------------------- */

typedef struct {
    uint32_t n, nv;
    char **names;
    vebs_mesh *rest;
    vebs_mesh **shapes;
} ict_template;

/* The 57 template blendshapes (ict_expressions.h). */
static void load_ict(ict_template *t)
{
    char *dir = test_ict_path("FaceXModel");
    t->names = ict_expressions_list(dir, &t->n);
    assert_non_null(t->names);
    char path[1024];
    snprintf(path, sizeof path, "%s/generic_neutral_mesh.obj", dir);
    t->rest = test_load_obj(path);
    t->shapes = malloc(t->n * sizeof *t->shapes);
    for (uint32_t i = 0; i < t->n; i++) {
        snprintf(path, sizeof path, "%s/%s.obj", dir, t->names[i]);
        t->shapes[i] = test_load_obj(path);
    }
    int64_t nv = 0;
    CHECK_OK(vebs_mesh_get_i64(t->rest, VEBS_MESH_VERTEX_COUNT, &nv));
    t->nv = (uint32_t)nv;
    free(dir);
}

static void free_ict(ict_template *t)
{
    ict_expressions_free(t->names, t->n);
    destroy_shapes(t->shapes, t->n);
    vebs_mesh_destroy(t->rest);
}

static void test_ict_synthetic_performance(void **state)
{
    (void)state;
    test_require_ict();
    ict_template t;
    load_ict(&t);
    assert_int_equal(t.n, 57);
    assert_int_equal(t.nv, 26719);
    const uint32_t frames = 300, n = t.n, nv = t.nv;
    double *truth = malloc((size_t)frames * n * sizeof *truth), *w = malloc((size_t)frames * n * sizeof *w);
    double *f = malloc((size_t)frames * 3 * nv * sizeof *f);
    assert_non_null(truth), assert_non_null(w), assert_non_null(f);
    perf_weights(2024, frames, n, frames / 12, truth);
    for (uint32_t k = 0; k < frames; k++)
        CHECK_OK(vebs_blend_shapes(t.rest, (const vebs_mesh *const *)t.shapes, n, truth + (size_t)k * n, n,
                                   f + (size_t)k * 3 * nv, nv, 24, VEBS_TYPE_FLOAT64));
    vebs_retarget *rt = NULL;
    CHECK_OK(vebs_retarget_create(NULL, t.rest, (const vebs_mesh *const *)t.shapes, n, &rt));
    fit(rt, f, frames, nv, NULL, w, n);
    double max_err = 0, sum = 0;
    int active = 0;
    for (size_t k = 0; k < (size_t)frames * n; k++) {
        max_err = fmax(max_err, fabs(w[k] - truth[k]));
        active += truth[k] > 0;
    }
    print_message("ICT, 300 frames, %.1f shapes active per frame, defaults: noise-free max error %.3g\n",
                  (double)active / frames, max_err);
    assert_true(active > 2 * (int)frames && active < 8 * (int)frames); /* "a few active at a time" */
    assert_true(max_err <= 1e-6);
    perf_add_noise(77, 0.02, f, (size_t)frames * 3 * nv);
    fit(rt, f, frames, nv, NULL, w, n);
    max_err = 0;
    for (size_t k = 0; k < (size_t)frames * n; k++) {
        sum += fabs(w[k] - truth[k]);
        max_err = fmax(max_err, fabs(w[k] - truth[k]));
    }
    double mean = sum / ((double)frames * n);
    print_message("ICT with 0.02 cm Gaussian noise per coordinate: mean abs error %.4f, max %.3f\n", mean, max_err);
    assert_true(mean <= 0.02);
    vebs_retarget_destroy(rt);
    free_ict(&t);
    free(truth), free(w), free(f);
}

static void test_ict_thin_cheek_replay(void **state)
{
    (void)state;
    /* The performance replayed onto thin_cheek_a with its virtual-edge blendshapes (the library's
     * defaults): no frame may have skin / mouth-socket pairs that its template frame lacks, while the
     * plain transfer's blendshapes do produce such frames (so the check can fail). */
    test_require_ict();
    ict_template t;
    load_ict(&t);
    const uint32_t frames = 300, n = t.n, nv = t.nv;
    size_t shape_doubles = 3 * (size_t)nv;
    char *path = test_ict_path("targets/thin_cheek_a.obj");
    vebs_mesh *b0 = test_load_obj(path);
    free(path);
    double *truth = malloc((size_t)frames * n * sizeof *truth), *w = malloc((size_t)frames * n * sizeof *w);
    double *f = malloc(frames * shape_doubles * sizeof *f), *source = malloc(n * shape_doubles * sizeof *source);
    double *target[2] = {malloc(n * shape_doubles * sizeof(double)), malloc(n * shape_doubles * sizeof(double))};
    double *frame = malloc(shape_doubles * sizeof *frame);
    assert_non_null(truth), assert_non_null(w), assert_non_null(f), assert_non_null(source);
    assert_non_null(target[0]), assert_non_null(target[1]), assert_non_null(frame);
    perf_weights(2024, frames, n, frames / 12, truth);
    for (uint32_t k = 0; k < frames; k++)
        CHECK_OK(vebs_blend_shapes(t.rest, (const vebs_mesh *const *)t.shapes, n, truth + (size_t)k * n, n,
                                   f + k * shape_doubles, nv, 24, VEBS_TYPE_FLOAT64));
    vebs_retarget *rt = NULL;
    CHECK_OK(vebs_retarget_create(NULL, t.rest, (const vebs_mesh *const *)t.shapes, n, &rt));
    fit(rt, f, frames, nv, NULL, w, n);

    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0));
    vebs_vedges *ve = NULL;
    double tau_d = 0;
    CHECK_OK(vebs_vedges_create(ctx, b0, &ve));
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(b0, &tau_d));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    vebs_corr *corr = NULL;
    CHECK_OK(vebs_corr_identity(ctx, t.rest, b0, &corr));
    for (uint32_t i = 0; i < n; i++)
        CHECK_OK(vebs_mesh_copy_positions(t.shapes[i], source + i * shape_doubles, nv, 24, VEBS_TYPE_FLOAT64));
    vebs_mesh **shapes[2];
    for (int k = 0; k < 2; k++) {
        vebs_solver *solver = NULL;
        CHECK_OK(vebs_solver_create(ctx, t.rest, b0, corr, &solver));
        if (k == 1)
            CHECK_OK(vebs_solver_set_vedges(solver, ve));
        CHECK_OK(vebs_solver_assemble(solver));
        CHECK_OK(vebs_solver_solve_batch(solver, n, source, nv, shape_doubles * 8, 24, VEBS_TYPE_FLOAT64, NULL,
                                         target[k], nv, shape_doubles * 8, 24, VEBS_TYPE_FLOAT64));
        vebs_solver_destroy(solver);
        shapes[k] = malloc(n * sizeof *shapes[k]);
        assert_non_null(shapes[k]);
        for (uint32_t i = 0; i < n; i++)
            CHECK_OK(vebs_mesh_with_positions(b0, target[k] + i * shape_doubles, nv, 24, VEBS_TYPE_FLOAT64,
                                              &shapes[k][i]));
    }
    ict_skin_socket src, tgt;
    CHECK_OK(ict_skin_socket_init(&src, ctx, t.rest, nv));
    CHECK_OK(ict_skin_socket_init(&tgt, ctx, b0, nv));
    uint32_t ve_frames = 0, plain_frames = 0;
    for (uint32_t k = 0; k < frames; k++) {
        uint64_t s0 = 0, c = 0;
        CHECK_OK(ict_new_skin_socket_pairs(&src, f + k * shape_doubles, &s0));
        for (int set = 1; set >= 0; set--) {
            if (set == 0 && (plain_frames > 0 || s0 > 0))
                continue; /* one plain frame that the source lacks is enough to show the check bites */
            CHECK_OK(vebs_blend_shapes(b0, (const vebs_mesh *const *)shapes[set], n, w + (size_t)k * n, n, frame, nv, 24,
                                       VEBS_TYPE_FLOAT64));
            CHECK_OK(ict_new_skin_socket_pairs(&tgt, frame, &c));
            if (c > s0 && set == 1) {
                print_message("frame %u: %llu new skin / mouth-socket pairs with virtual edges, source %llu\n", k,
                              (unsigned long long)c, (unsigned long long)s0);
                ve_frames++;
            }
            plain_frames += set == 0 && c > 0;
        }
    }
    print_message("thin_cheek_a replay of 300 frames: %u frames penetrate with virtual edges; plain transfer "
                  "penetrates (first found after the source lacks it): %s\n", ve_frames, plain_frames ? "yes" : "no");
    assert_int_equal(ve_frames, 0);
    assert_true(plain_frames > 0);
    ict_skin_socket_free(&src);
    ict_skin_socket_free(&tgt);
    for (int k = 0; k < 2; k++) {
        destroy_shapes(shapes[k], n);
        free(target[k]);
    }
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    vebs_context_destroy(ctx);
    vebs_retarget_destroy(rt);
    vebs_mesh_destroy(b0);
    free_ict(&t);
    free(truth), free(w), free(f), free(source), free(frame);
}

/* ---- the vebs retarget command -------------------------------------------------------------- */

/* Two parallel 4 x 4 sheets: part 0 at z = 0 (vertices 0-24), part 2 at z = 1 (25-49). */
static vebs_mesh *two_sheets(double z_top)
{
    const uint32_t side = 5, nv = 2 * side * side;
    double p[3 * 50];
    uint32_t t[2 * 2 * 16 * 3], k = 0;
    for (uint32_t s = 0; s < 2; s++)
        for (uint32_t y = 0; y < side; y++)
            for (uint32_t x = 0; x < side; x++) {
                uint32_t v = s * side * side + y * side + x;
                p[3 * v] = x, p[3 * v + 1] = y, p[3 * v + 2] = s ? z_top : 0.0;
            }
    for (uint32_t s = 0; s < 2; s++)
        for (uint32_t y = 0; y + 1 < side; y++)
            for (uint32_t x = 0; x + 1 < side; x++) {
                uint32_t v = s * side * side + y * side + x;
                uint32_t q[6] = {v, v + 1, v + side + 1, v, v + side + 1, v + side};
                memcpy(t + k, q, sizeof q);
                k += 6;
            }
    vebs_mesh *m = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, nv, 24, VEBS_TYPE_FLOAT64, t, k / 3, 12, &m));
    return m;
}

/* rest with part 0's sheet moved: z += lift + tilt * x. */
static vebs_mesh *move_sheet(const vebs_mesh *rest, double lift, double tilt)
{
    uint32_t nv = 0;
    double *p = test_positions(rest, &nv);
    for (uint32_t v = 0; v < 25; v++)
        p[3 * v + 2] += lift + tilt * p[3 * v];
    vebs_mesh *m = NULL;
    CHECK_OK(vebs_mesh_with_positions(rest, p, nv, 24, VEBS_TYPE_FLOAT64, &m));
    free(p);
    return m;
}

static void write_obj(const vebs_mesh *m, const char *dir, const char *name)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    CHECK_OK(vebs_obj_write(m, path, 0));
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    static char buffer[1 << 16];
    size_t n = fread(buffer, 1, sizeof buffer - 1, f);
    buffer[n] = '\0';
    fclose(f);
    return buffer;
}

static int run_cli(const char *cli, const char *args, const char *log)
{
    char command[16384];
    snprintf(command, sizeof command, "'%s' retarget %s > '%s' 2>&1", cli, args, log);
    int rc = system(command);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static void test_cli(void **state)
{
    (void)state;
    const char *cli = getenv("VEBS_CLI");
    if (cli == NULL || cli[0] == '\0') {
        print_message("VEBS_CLI is not set: skipping the command-line test\n");
        skip();
    }
    char *root = test_tmp_path("retarget_cli");
    char dirs[6][512];
    const char *sub[6] = {"template", "target", "frames", "out", "out2", ""};
    char command[4096];
    snprintf(command, sizeof command, "rm -rf '%s'", root);
    assert_int_equal(system(command), 0);
    mkdir(root, 0755);
    for (int d = 0; d < 5; d++) {
        snprintf(dirs[d], sizeof dirs[d], "%s/%s", root, sub[d]);
        if (d < 3)
            mkdir(dirs[d], 0755);
    }
    /* Template: "lift" raises the bottom sheet by 0.3, "tilt" tilts it a little; neither reaches the
     * top sheet. The target's "tilt" tilts it by 0.5 per unit, through the top sheet. */
    vebs_mesh *a0 = two_sheets(1.0), *b0 = two_sheets(1.2);
    vebs_mesh *a_lift = move_sheet(a0, 0.3, 0), *a_tilt = move_sheet(a0, 0, 0.05);
    vebs_mesh *b_lift = move_sheet(b0, 0.3, 0), *b_tilt = move_sheet(b0, -0.5, 0.5);
    write_obj(a0, dirs[0], "neutral.obj"); /* the rest inside the shape folder is skipped */
    write_obj(a_lift, dirs[0], "lift.obj");
    write_obj(a_tilt, dirs[0], "tilt.obj");
    write_obj(b0, dirs[1], "neutral.obj");
    write_obj(b_lift, dirs[1], "lift.obj");
    write_obj(b_tilt, dirs[1], "tilt.obj");
    char parts[512], csv[512], csv_out[512], log[512], report[512], glb[512];
    snprintf(parts, sizeof parts, "%s/parts.txt", root);
    snprintf(csv, sizeof csv, "%s/w.csv", root);
    snprintf(csv_out, sizeof csv_out, "%s/fitted.csv", root);
    snprintf(log, sizeof log, "%s/log.txt", root);
    snprintf(report, sizeof report, "%s/report.json", root);
    snprintf(glb, sizeof glb, "%s/out.glb", root);
    FILE *f = fopen(parts, "wb");
    assert_non_null(f);
    fputs("# bottom sheet part 0, top sheet part 2\n", f);
    for (int v = 0; v < 50; v++)
        fprintf(f, "%d\n", v < 25 ? 0 : 2);
    fclose(f);
    /* Frames as weights (a missing column means 0; the first field's name is free), replayed on the
     * template itself to make performance frames. */
    write_text(csv, "frame,tilt,lift\r\nf0,0,0.5\r\nf1,1,0\r\n\r\nf2, 0.25 , 0.75\r\n");
    char args[8192];
    snprintf(args, sizeof args, "--source-rest '%s/neutral.obj' --source-dir '%s' --target-dir '%s' --weights '%s' "
             "--out '%s'", dirs[0], dirs[0], dirs[0], csv, dirs[2]);
    assert_int_equal(run_cli(cli, args, log), 0);
    /* Fit those frames and replay them on the target, with the penetration count and every output. */
    snprintf(args, sizeof args, "--source-rest '%s/neutral.obj' --source-dir '%s' --target-dir '%s' --frames '%s' "
             "--out '%s' --csv '%s' --report '%s' --parts '%s' --glb '%s' --lambda 0 --mu 0", dirs[0], dirs[0],
             dirs[1], dirs[2], dirs[3], csv_out, report, parts, glb);
    if (run_cli(cli, args, log) != 0)
        fail_msg("vebs retarget failed: %s", read_text(log));
    const double truth[3][2] = {{0.5, 0}, {0, 1}, {0.75, 0.25}}; /* (lift, tilt): shapes in name order */
    char *text = read_text(csv_out);
    assert_non_null(text);
    assert_true(strncmp(text, "frame,lift,tilt\n", 16) == 0);
    char *line = strchr(text, '\n') + 1;
    for (int t = 0; t < 3; t++) {
        char name[16];
        double w[2];
        assert_int_equal(sscanf(line, "%15[^,],%lf,%lf", name, &w[0], &w[1]), 3);
        char expected[4];
        snprintf(expected, sizeof expected, "f%d", t);
        assert_string_equal(name, expected);
        for (int i = 0; i < 2; i++)
            assert_true(fabs(w[i] - truth[t][i]) < 1e-12);
        line = strchr(line, '\n') + 1;
        /* The output frame is the target blend of those weights (OBJ digits round-trip exactly). */
        char path[1024];
        snprintf(path, sizeof path, "%s/f%d.obj", dirs[3], t);
        vebs_mesh *out = test_load_obj(path);
        uint32_t nv = 0;
        double *got = test_positions(out, &nv), *want = malloc(3 * nv * sizeof *want);
        const vebs_mesh *bs[2] = {b_lift, b_tilt};
        CHECK_OK(vebs_blend_shapes(b0, bs, 2, truth[t], 2, want, nv, 24, VEBS_TYPE_FLOAT64));
        for (uint32_t k = 0; k < 3 * nv; k++)
            assert_true(fabs(got[k] - want[k]) < 1e-10);
        free(got), free(want);
        vebs_mesh_destroy(out);
    }
    /* Only f1 (tilt 1) drives the target's bottom sheet through the top one; the source never does. */
    text = read_text(report);
    assert_non_null(text);
    assert_non_null(strstr(text, "\"penetrating_frames\": 1"));
    char *f1 = strstr(text, "\"name\": \"f1\"");
    assert_non_null(f1);
    assert_non_null(strstr(f1, "\"source_new_intersecting_pairs\": 0"));
    const char *target_key = "\"new_intersecting_pairs\": ";
    long target_pairs = strtol(strstr(f1, target_key) + strlen(target_key), NULL, 10);
    assert_true(target_pairs > 0);
    assert_true(strstr(f1, "\"penetrates\": 1") < strstr(f1, "\"name\": \"f2\""));
    text = read_text(glb);
    assert_non_null(text);
    assert_true(memcmp(text, "glTF", 4) == 0);

    /* The fitted CSV reads back as --weights: the same frames again. */
    snprintf(args, sizeof args, "--source-rest '%s/neutral.obj' --source-dir '%s' --target-dir '%s' --weights '%s' "
             "--out '%s'", dirs[0], dirs[0], dirs[1], csv_out, dirs[4]);
    assert_int_equal(run_cli(cli, args, log), 0);
    for (int t = 0; t < 3; t++) {
        char a[1024], b[1024];
        snprintf(a, sizeof a, "%s/f%d.obj", dirs[3], t);
        snprintf(b, sizeof b, "%s/f%d.obj", dirs[4], t);
        vebs_mesh *ma = test_load_obj(a), *mb = test_load_obj(b);
        uint32_t nv = 0;
        double *pa = test_positions(ma, &nv), *pb = test_positions(mb, &nv);
        for (uint32_t k = 0; k < 3 * nv; k++)
            assert_true(fabs(pa[k] - pb[k]) < 1e-12);
        free(pa), free(pb);
        vebs_mesh_destroy(ma), vebs_mesh_destroy(mb);
    }

    /* Failures name what is wrong. */
    write_text(csv, "frame,lift,smile\nf0,0,1\n");
    snprintf(args, sizeof args, "--source-rest '%s/neutral.obj' --source-dir '%s' --target-dir '%s' --weights '%s' "
             "--out '%s'", dirs[0], dirs[0], dirs[1], csv, dirs[4]);
    assert_int_equal(run_cli(cli, args, log), 1);
    assert_non_null(strstr(read_text(log), "line 1, column 3: 'smile' is not a template shape"));
    write_text(csv, "frame,lift\nf0,zero\n");
    assert_int_equal(run_cli(cli, args, log), 1);
    assert_non_null(strstr(read_text(log), "line 2, column 2: 'zero' is not a number"));
    snprintf(args, sizeof args, "--source-rest '%s/neutral.obj' --source-dir '%s' --target-dir '%s' --weights '%s' "
             "--out '%s'", dirs[0], dirs[0], dirs[2], csv, dirs[4]);
    assert_int_equal(run_cli(cli, args, log), 1); /* frames/ has no neutral.obj nor lift.obj */
    assert_non_null(strstr(read_text(log), "neutral.obj"));
    snprintf(args, sizeof args, "--source-rest '%s/neutral.obj' --source-dir '%s' --target-dir '%s' --out '%s'",
             dirs[0], dirs[0], dirs[1], dirs[4]);
    assert_int_equal(run_cli(cli, args, log), 2);
    assert_non_null(strstr(read_text(log), "exactly one of --frames"));

    vebs_mesh_destroy(a0), vebs_mesh_destroy(b0);
    vebs_mesh_destroy(a_lift), vebs_mesh_destroy(a_tilt), vebs_mesh_destroy(b_lift), vebs_mesh_destroy(b_tilt);
    free(root);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_disjoint_closed_form),
        cmocka_unit_test(test_overlapping_kkt_and_recovery),
        cmocka_unit_test(test_mask),
        cmocka_unit_test(test_host_layouts),
        cmocka_unit_test(test_sequences_and_threads),
        cmocka_unit_test(test_blend_shapes),
        cmocka_unit_test(test_failures),
        cmocka_unit_test(test_ict_synthetic_performance),
        cmocka_unit_test(test_ict_thin_cheek_replay),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
