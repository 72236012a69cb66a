/* Expression retargeting: the weight-fitting handle (vebs_retarget) and blendshape synthesis
 * (vebs_blend_shapes). The energy and its normal equations are in retarget.h. */
#include "retarget/retarget.h"

#include "base/parallel.h"
#include "base/params.h"
#include "numeric/bounded_lsq.h"

#include <cblas.h>
#include <math.h>
#include <string.h>

#define DEFAULT_LAMBDA 1e-7
#define DEFAULT_MU 1e-6
#define MAX_WEIGHT 1e12 /* bound of lambda and mu: beyond it the data term is lost in rounding */
#define MAX_SHAPES 65535u
/* Residual doubles per block of the fit (32 MB, 52 ICT frames): about the size of the ICT head's basis
 * D, where the benchmark's dgemm rate levels off. */
#define BLOCK_DOUBLES (4u << 20)

static void free_shapes(const vebs_mesh **shapes, uint32_t count, vebs_context *ctx)
{
    if (shapes == NULL)
        return;
    for (uint32_t i = 0; i < count; i++)
        vebs_mesh_destroy((vebs_mesh *)shapes[i]);
    vebs__free(ctx, (void *)shapes);
}

/* The basis D (offsets A_i - A0 on the fit vertices, one column per shape) and its Gram matrix
 * G = D^T D (dsyrk fills the upper triangle; the lower is mirrored so rows can be read whole).
 * Replaces rt's on success; leaves rt untouched on failure. */
static int32_t build_basis(vebs_retarget *rt, uint32_t *fit_vertices, uint32_t fit_count)
{
    vebs_context *ctx = rt->base.ctx;
    size_t rows = 3 * (size_t)fit_count, n = rt->shape_count;
    if (rows > SIZE_MAX / sizeof(double) / n)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "a basis of %u vertices by %u shapes does not fit in memory",
                          fit_count, rt->shape_count);
    double *basis = vebs__malloc_array(ctx, rows * n, sizeof *basis);
    double *gram = vebs__malloc_array(ctx, n * n, sizeof *gram);
    double *rest_products = vebs__calloc(ctx, n, sizeof *rest_products);
    if (!basis || !gram || !rest_products) {
        vebs__free(ctx, basis);
        vebs__free(ctx, gram);
        vebs__free(ctx, rest_products);
        vebs__free(ctx, fit_vertices);
        return vebs__out_of_memory("the retargeting basis");
    }
    const double *a0 = rt->rest->positions;
    for (size_t i = 0; i < n; i++) {
        const double *ai = rt->shapes[i]->positions;
        double *column = basis + i * rows;
        for (uint32_t k = 0; k < fit_count; k++) {
            size_t v = 3 * (size_t)fit_vertices[k];
            for (int c = 0; c < 3; c++)
                column[3 * (size_t)k + c] = ai[v + c] - a0[v + c];
        }
    }
    cblas_dsyrk(CblasColMajor, CblasUpper, CblasTrans, (int)n, (int)rows, 1.0, basis, (int)rows, 0.0, gram,
                (int)n);
    for (size_t j = 0; j < n; j++)
        for (size_t i = j + 1; i < n; i++)
            gram[j * n + i] = gram[i * n + j];
    /* D^T A0, for frames whose products are taken straight from the host's array (all vertices). */
    if (fit_count == rt->vertex_count)
        cblas_dgemv(CblasColMajor, CblasTrans, (int)rows, (int)n, 1.0, basis, (int)rows, a0, 1, 0.0,
                    rest_products, 1);
    vebs__free(ctx, rt->basis);
    vebs__free(ctx, rt->gram);
    vebs__free(ctx, rt->rest_products);
    vebs__free(ctx, rt->fit_vertices);
    rt->basis = basis;
    rt->gram = gram;
    rt->rest_products = rest_products;
    rt->fit_vertices = fit_vertices;
    rt->fit_count = fit_count;
    return VEBS_OK;
}

/* BLAS takes int dimensions: 3 rows per vertex must fit. The n x n Gram matrix and the solver's
 * workspace bound the shape count. */
static int32_t check_sizes(uint32_t vertex_count, uint32_t shape_count)
{
    if (3 * (uint64_t)vertex_count > INT32_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u vertices exceed what BLAS can index", vertex_count);
    if (shape_count > MAX_SHAPES)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u shapes: a fit takes at most %u", shape_count, MAX_SHAPES);
    return VEBS_OK;
}

static int32_t all_vertices(vebs_context *ctx, uint32_t count, uint32_t **out)
{
    uint32_t *v = vebs__malloc_array(ctx, count, sizeof *v);
    if (v == NULL)
        return vebs__out_of_memory("the fit vertex list");
    for (uint32_t i = 0; i < count; i++)
        v[i] = i;
    *out = v;
    return VEBS_OK;
}

VEBS_API int32_t vebs_retarget_create(vebs_context *ctx, const vebs_mesh *source_rest,
                                      const vebs_mesh *const *shapes, uint32_t shape_count,
                                      vebs_retarget **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(source_rest);
    if (shape_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_retarget_create: no template shapes (shape_count is 0)");
    VEBS__CHECK_NULL(shapes);
    uint32_t n = source_rest->topo->vertex_count;
    int32_t status = check_sizes(n, shape_count); /* before reading shape_count entries of shapes */
    if (status != VEBS_OK)
        return status;
    for (uint32_t i = 0; i < shape_count; i++) {
        if (shapes[i] == NULL)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_retarget_create: shape %u is NULL", i);
        if (shapes[i]->topo->vertex_count != n)
            return vebs__fail(VEBS_ERROR_MISMATCH,
                              "vebs_retarget_create: shape %u has %u vertices, but the rest mesh has %u", i,
                              shapes[i]->topo->vertex_count, n);
    }
    ctx = vebs__context_or_default(ctx);
    vebs_retarget *rt = vebs__calloc(ctx, 1, sizeof *rt);
    const vebs_mesh **kept = vebs__calloc(ctx, shape_count, sizeof *kept);
    if (!rt || !kept) {
        vebs__free(ctx, rt);
        vebs__free(ctx, (void *)kept);
        return vebs__out_of_memory("a retargeting handle");
    }
    vebs__object_init(&rt->base, ctx);
    rt->rest = source_rest;
    vebs__object_retain(&source_rest->base);
    for (uint32_t i = 0; i < shape_count; i++) {
        kept[i] = shapes[i];
        vebs__object_retain(&shapes[i]->base);
    }
    rt->shapes = kept;
    rt->shape_count = shape_count;
    rt->vertex_count = n;
    rt->lambda = DEFAULT_LAMBDA;
    rt->mu = DEFAULT_MU;
    uint32_t *fit = NULL;
    status = all_vertices(ctx, n, &fit);
    if (status == VEBS_OK)
        status = build_basis(rt, fit, n);
    if (status != VEBS_OK) {
        vebs_retarget_destroy(rt);
        return status;
    }
    *out = rt;
    return VEBS_OK;
}

VEBS_API void vebs_retarget_destroy(vebs_retarget *rt)
{
    if (rt == NULL || !vebs__object_release(&rt->base))
        return;
    vebs_context *ctx = rt->base.ctx;
    free_shapes(rt->shapes, rt->shape_count, ctx);
    vebs_mesh_destroy((vebs_mesh *)rt->rest);
    vebs__free(ctx, rt->fit_vertices);
    vebs__free(ctx, rt->basis);
    vebs__free(ctx, rt->gram);
    vebs__free(ctx, rt->rest_products);
    vebs__free(ctx, rt);
    vebs__context_release(ctx);
}

static const vebs__param PARAMS[] = {
    {VEBS_RETARGET_LAMBDA, VEBS__PARAM_F64, "VEBS_RETARGET_LAMBDA", 0, MAX_WEIGHT, offsetof(vebs_retarget, lambda), 0,
     NULL},
    {VEBS_RETARGET_MU, VEBS__PARAM_F64, "VEBS_RETARGET_MU", 0, MAX_WEIGHT, offsetof(vebs_retarget, mu), 0, NULL},
};
static const vebs__param_table TABLE = VEBS__PARAM_TABLE("vebs_retarget", "rt", PARAMS, VEBS__PARAM_F64);

VEBS_API int32_t vebs_retarget_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    return vebs__param_bounds(&TABLE, key, min_value, max_value);
}

VEBS_API int32_t vebs_retarget_set_f64(vebs_retarget *rt, int32_t key, double value)
{
    return vebs__param_set_f64(&TABLE, rt, key, value, NULL);
}

VEBS_API int32_t vebs_retarget_get_f64(const vebs_retarget *rt, int32_t key, double *value)
{
    return vebs__param_get_f64(&TABLE, rt, key, value, NULL);
}

VEBS_API int32_t vebs_retarget_get_i64(const vebs_retarget *rt, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rt);
    VEBS__CHECK_NULL(value);
    if (key == VEBS_RETARGET_SHAPE_COUNT)
        *value = rt->shape_count;
    else if (key == VEBS_RETARGET_VERTEX_COUNT)
        *value = rt->vertex_count;
    else if (key == VEBS_RETARGET_FIT_VERTEX_COUNT)
        *value = rt->fit_count;
    else
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "retargeting has no i64 query %d", key);
    return VEBS_OK;
}

VEBS_API int32_t vebs_retarget_set_mask(vebs_retarget *rt, const uint8_t *mask, uint32_t count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rt);
    uint32_t *fit = NULL;
    if (mask == NULL) {
        int32_t status = all_vertices(rt->base.ctx, rt->vertex_count, &fit);
        return status != VEBS_OK ? status : build_basis(rt, fit, rt->vertex_count);
    }
    if (count != rt->vertex_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_retarget_set_mask: the mask has %u bytes, but the template "
                          "has %u vertices", count, rt->vertex_count);
    uint32_t k = 0;
    for (uint32_t v = 0; v < count; v++)
        k += mask[v] != 0;
    if (k == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_retarget_set_mask: the mask selects no vertex");
    fit = vebs__malloc_array(rt->base.ctx, k, sizeof *fit);
    if (fit == NULL)
        return vebs__out_of_memory("the fit vertex list");
    k = 0;
    for (uint32_t v = 0; v < count; v++)
        if (mask[v])
            fit[k++] = v;
    return build_basis(rt, fit, k);
}

uint32_t vebs__retarget_block_frames(const vebs_retarget *rt)
{
    size_t per_frame = 3 * (size_t)rt->fit_count;
    size_t frames = BLOCK_DOUBLES / (per_frame ? per_frame : 1);
    return frames < 1 ? 1 : frames > 256 ? 256 : (uint32_t)frames;
}

/* Nonzero when the frames can be multiplied by D^T where they lie: every vertex fitted, packed
 * doubles (stride 24) aligned for double, whole frames apart. */
static int frames_direct(const vebs_retarget *rt, uint32_t frame_count, const void *positions, uint64_t frame_stride,
                         uint32_t stride, int32_t type)
{
    uint64_t frame_bytes = 24 * (uint64_t)rt->vertex_count;
    return rt->fit_count == rt->vertex_count && type == VEBS_TYPE_FLOAT64 && stride == 24 &&
           ((uintptr_t)positions & 7) == 0 && frame_stride % 8 == 0 && frame_stride / 8 <= INT32_MAX &&
           (frame_count == 1 || frame_stride >= frame_bytes);
}

/* The residual conversion of one block, run per frame on the context's threads (each frame's column
 * is written by the worker that owns it): r = F - A0 on the fit vertices, in the host's type (the
 * loops are split by type so each one inlines). */
typedef struct {
    const vebs_retarget *rt;
    const unsigned char *positions;
    uint64_t frame_stride;
    uint32_t stride;
    int32_t type;
    double *residuals;
} residual_job;

static void residual_frames(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    (void)worker;
    const residual_job *j = arg;
    const vebs_retarget *rt = j->rt;
    const double *a0 = rt->rest->positions;
    size_t rows = 3 * (size_t)rt->fit_count;
    for (uint32_t f = begin; f < end; f++) {
        const unsigned char *frame = j->positions + f * j->frame_stride;
        double *r = j->residuals + f * rows;
        if (j->type == VEBS_TYPE_FLOAT64) {
            for (uint32_t k = 0; k < rt->fit_count; k++) {
                uint32_t v = rt->fit_vertices[k];
                double p[3];
                memcpy(p, frame + (size_t)v * j->stride, sizeof p);
                for (int c = 0; c < 3; c++)
                    r[3 * (size_t)k + c] = p[c] - a0[3 * (size_t)v + c];
            }
        } else {
            for (uint32_t k = 0; k < rt->fit_count; k++) {
                uint32_t v = rt->fit_vertices[k];
                float p[3];
                memcpy(p, frame + (size_t)v * j->stride, sizeof p);
                for (int c = 0; c < 3; c++)
                    r[3 * (size_t)k + c] = (double)p[c] - a0[3 * (size_t)v + c];
            }
        }
    }
}

/* Why frame f's products are not finite: its first non-finite fit vertex, or an overflow. */
static int32_t bad_frame(const vebs_retarget *rt, const unsigned char *frame, uint32_t stride, int32_t type,
                         uint32_t f)
{
    for (uint32_t k = 0; k < rt->fit_count; k++) {
        double p[3];
        vebs__read_position(frame, stride, type, rt->fit_vertices[k], p);
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "frame %u: vertex %u has a non-finite coordinate", f,
                              rt->fit_vertices[k]);
    }
    return vebs__fail(VEBS_ERROR_NUMERICAL, "frame %u: the product with the basis overflows (coordinates near "
                      "the limit of double)", f);
}

int32_t vebs__retarget_products(const vebs_retarget *rt, uint32_t frame_count, const void *positions,
                                uint64_t frame_stride, uint32_t stride, int32_t type, uint32_t first_frame,
                                double *residuals, double *products)
{
    /* products = D^T (F - A0): either D^T F straight from the host's packed doubles minus D^T A0
     * (computed once), or D^T R on residuals converted here. D is rows x n, column-major. */
    int rows = (int)(3 * rt->fit_count), n = (int)rt->shape_count;
    int direct = frames_direct(rt, frame_count, positions, frame_stride, stride, type);
    const double *columns = positions;
    int ld = frame_count == 1 ? rows : (int)(frame_stride / 8);
    if (!direct) {
        residual_job job = {rt, positions, frame_stride, stride, type, residuals};
        vebs__parallel_for(rt->base.ctx, frame_count, 1, residual_frames, &job);
        columns = residuals;
        ld = rows;
    }
    if (frame_count == 1)
        cblas_dgemv(CblasColMajor, CblasTrans, rows, n, 1.0, rt->basis, rows, columns, 1, 0.0, products, 1);
    else
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, n, (int)frame_count, rows, 1.0, rt->basis, rows,
                    columns, ld, 0.0, products, n);
    /* Every product sums every fit coordinate (times 0 where a shape does not move it, and 0 * NaN and
     * 0 * Inf are NaN), so a frame has a non-finite fit coordinate exactly when its products are not
     * finite (or they overflowed): one check of n values per frame instead of one per coordinate. */
    for (uint32_t f = 0; f < frame_count; f++) {
        double *p = products + (size_t)f * n;
        int finite = 1;
        for (int i = 0; i < n; i++) {
            if (direct)
                p[i] -= rt->rest_products[i];
            finite &= isfinite(p[i]) != 0;
        }
        if (!finite)
            return bad_frame(rt, (const unsigned char *)positions + f * frame_stride, stride, type, first_frame + f);
    }
    return VEBS_OK;
}

size_t vebs__retarget_work_size(const vebs_retarget *rt)
{
    return rt->shape_count * sizeof(double) + vebs__bounded_lsq_work_size(rt->shape_count);
}

int32_t vebs__retarget_solve(const vebs_retarget *rt, uint32_t frame_count, const double *products,
                             const double *previous, double *weights, void *work, uint32_t first_frame,
                             uint64_t *iterations)
{
    size_t n = rt->shape_count;
    double *linear = work;
    void *lsq_work = linear + n;
    int32_t result = VEBS_OK;
    for (uint32_t f = 0; f < frame_count; f++) {
        /* The normal equations of frame f (retarget.h): H = G + (lambda + mu) I, c = D^T r + mu w_prev;
         * without a previous frame, H = G + lambda I and c = D^T r. Warm start: w_prev (or 0). */
        double *w = weights + f * n;
        const double *p = products + f * n;
        double shift = rt->lambda;
        memcpy(linear, p, n * sizeof *linear);
        if (previous) {
            shift += rt->mu;
            for (size_t i = 0; i < n; i++)
                linear[i] += rt->mu * previous[i];
            memcpy(w, previous, n * sizeof *w);
        } else {
            memset(w, 0, n * sizeof *w);
        }
        uint32_t steps = 0;
        int32_t status = vebs__bounded_lsq_solve(rt->shape_count, rt->gram, shift, linear, w, lsq_work, &steps);
        if (iterations)
            *iterations += steps;
        if (status < 0 || (status > 0 && result == VEBS_OK)) {
            /* Named by its frame: an error ends the sequence, the first warning is kept and it goes on. */
            int32_t named = vebs__fail_within(status, "frame %u", first_frame + f);
            if (status < 0)
                return named;
            result = named;
        }
        previous = w;
    }
    return result;
}

VEBS_API int32_t vebs_retarget_fit(const vebs_retarget *rt, uint32_t frame_count, const void *positions,
                                   uint32_t vertex_count, uint64_t frame_stride, uint32_t stride, int32_t type,
                                   const double *previous_weights, double *weights, uint64_t weight_capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rt);
    if (frame_count == 0)
        return VEBS_OK;
    VEBS__CHECK_NULL(weights);
    int32_t status = vebs__check_positions(positions, vertex_count, stride, type, "vebs_retarget_fit positions");
    if (status != VEBS_OK)
        return status;
    if (vertex_count != rt->vertex_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_retarget_fit: frames have %u vertices, but the template has %u",
                          vertex_count, rt->vertex_count);
    size_t n = rt->shape_count;
    if (weight_capacity / n < frame_count)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL,
                          "vebs_retarget_fit: %u frames of %u weights need %llu doubles, but the capacity is %llu",
                          frame_count, rt->shape_count, (unsigned long long)frame_count * n,
                          (unsigned long long)weight_capacity);
    if (previous_weights)
        for (size_t i = 0; i < n; i++)
            if (!isfinite(previous_weights[i]))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_retarget_fit: previous weight %zu is not finite", i);

    vebs_context *ctx = rt->base.ctx;
    uint32_t block = vebs__retarget_block_frames(rt);
    if (block > frame_count)
        block = frame_count;
    size_t rows = 3 * (size_t)rt->fit_count;
    int direct = frames_direct(rt, frame_count, positions, frame_stride, stride, type);
    double *residuals = direct ? NULL : vebs__malloc_array(ctx, rows * block, sizeof *residuals);
    double *products = vebs__malloc_array(ctx, n * block, sizeof *products);
    void *work = vebs__malloc(ctx, vebs__retarget_work_size(rt));
    if ((!direct && !residuals) || !products || !work) {
        vebs__free(ctx, residuals);
        vebs__free(ctx, products);
        vebs__free(ctx, work);
        return vebs__out_of_memory("the retargeting workspace");
    }
    int32_t result = VEBS_OK;
    const double *previous = previous_weights;
    for (uint32_t first = 0; first < frame_count && result >= 0; first += block) {
        uint32_t count = frame_count - first < block ? frame_count - first : block;
        status = vebs__progress(ctx, VEBS_STAGE_RETARGET, (double)first / frame_count);
        if (status == VEBS_OK)
            status = vebs__retarget_products(rt, count, (const unsigned char *)positions + first * frame_stride,
                                             frame_stride, stride, type, first, residuals, products);
        if (status == VEBS_OK)
            status = vebs__retarget_solve(rt, count, products, previous, weights + first * n, work, first, NULL);
        if (status < 0 || result == VEBS_OK)
            result = status; /* an error ends the fit; the first warning is kept */
        previous = weights + ((size_t)first + count - 1) * n;
    }
    if (result >= 0) {
        status = vebs__progress(ctx, VEBS_STAGE_RETARGET, 1.0);
        if (status != VEBS_OK)
            result = status;
    }
    vebs__free(ctx, residuals);
    vebs__free(ctx, products);
    vebs__free(ctx, work);
    return result;
}

/* Synthesis: target = B0 + sum_i w_i (B_i - B0), accumulated shape by shape (shapes whose weight is 0
 * are skipped, so a few active shapes cost a few passes over the vertices). */
VEBS_API int32_t vebs_blend_shapes(const vebs_mesh *rest, const vebs_mesh *const *shapes, uint32_t shape_count,
                                   const double *weights, uint32_t weight_count, void *out, uint32_t out_capacity,
                                   uint32_t out_stride, int32_t out_type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rest);
    if (shape_count > 0) {
        VEBS__CHECK_NULL(shapes);
        VEBS__CHECK_NULL(weights);
    }
    if (weight_count != shape_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_blend_shapes: %u weights for %u shapes", weight_count,
                          shape_count);
    uint32_t nv = rest->topo->vertex_count;
    int32_t status = vebs__check_positions(out, out_capacity, out_stride, out_type, "vebs_blend_shapes output");
    if (status != VEBS_OK)
        return status;
    if (out_capacity < nv)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "vebs_blend_shapes: the output holds %u vertices, the mesh "
                          "has %u", out_capacity, nv);
    for (uint32_t i = 0; i < shape_count; i++) {
        if (shapes[i] == NULL)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_blend_shapes: shape %u is NULL", i);
        if (shapes[i]->topo->vertex_count != nv)
            return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_blend_shapes: shape %u has %u vertices, the rest mesh %u",
                              i, shapes[i]->topo->vertex_count, nv);
        if (!isfinite(weights[i]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_blend_shapes: weight %u is not finite", i);
    }
    size_t count = 3 * (size_t)nv;
    double *sum = vebs__malloc_array(rest->base.ctx, count, sizeof *sum);
    if (sum == NULL)
        return vebs__out_of_memory("a blended frame");
    const double *b0 = rest->positions;
    memcpy(sum, b0, count * sizeof *sum);
    for (uint32_t i = 0; i < shape_count; i++) {
        double wi = weights[i];
        if (wi == 0)
            continue;
        const double *bi = shapes[i]->positions;
        for (size_t k = 0; k < count; k++)
            sum[k] += wi * (bi[k] - b0[k]);
    }
    for (size_t k = 0; k < count; k++)
        if (!isfinite(sum[k])) {
            vebs__free(rest->base.ctx, sum);
            return vebs__fail(VEBS_ERROR_NUMERICAL, "vebs_blend_shapes: vertex %zu overflows (weights too large)",
                              k / 3);
        }
    vebs__export_positions(sum, nv, out, out_stride, out_type);
    vebs__free(rest->base.ctx, sum);
    return VEBS_OK;
}
