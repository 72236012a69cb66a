/* Correspondences: the struct every transfer reads, its validating builder, the identity
 * correspondence for source and target of one topology, and every public query (vebs_corr_get_*,
 * vebs_corr_copy_*, vebs_corr_fitted_source), whichever builder made the correspondence. */
#include "corr/corr.h"

#include <math.h>
#include <string.h>

void vebs__corr_fit_free(vebs_context *ctx, vebs__corr_fit *fit)
{
    if (fit == NULL)
        return;
    vebs_mesh_destroy(fit->fitted);
    vebs__free(ctx, fit);
}

static int32_t need_fit(const vebs_corr *corr, const char *what)
{
    if (corr->fit == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: this correspondence was not made by vebs_corr_from_markers, so it has no fit", what);
    return VEBS_OK;
}

static void corr_free(vebs_corr *c)
{
    vebs_context *ctx = c->base.ctx;
    vebs_mesh_destroy(c->source);
    vebs_mesh_destroy(c->target);
    vebs__free(ctx, c->pairs);
    vebs__free(ctx, c->point_vertices);
    vebs__free(ctx, c->point_weights);
    vebs__corr_fit_free(ctx, c->fit);
    vebs__free(ctx, c);
    vebs__context_release(ctx);
}

static int32_t check_parts(const vebs_mesh *source, const vebs_mesh *target, const uint32_t *pairs,
                           uint32_t pair_count, const uint32_t *point_vertices, const double *point_weights)
{
    uint32_t ns = source->topo->vertex_count, ms = source->topo->triangle_count;
    uint32_t nt = target->topo->vertex_count, mt = target->topo->triangle_count;
    for (uint32_t i = 0; i < pair_count; i++) {
        uint32_t s = pairs[2 * (size_t)i], t = pairs[2 * (size_t)i + 1];
        if (s != VEBS__CORR_IDENTITY_SOURCE && s >= ms)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                              "correspondence pair %u names source triangle %u, but the source has %u", i, s, ms);
        if (t >= mt)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                              "correspondence pair %u names target triangle %u, but the target has %u", i, t, mt);
    }
    for (uint32_t v = 0; v < nt; v++) {
        double sum = 0;
        for (int k = 0; k < 3; k++) {
            uint32_t s = point_vertices[3 * (size_t)v + k];
            double w = point_weights[3 * (size_t)v + k];
            if (s >= ns)
                return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                                  "target vertex %u corresponds to source vertex %u, but the source has %u", v,
                                  s, ns);
            if (!isfinite(w))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "target vertex %u has a non-finite weight", v);
            sum += w;
        }
        if (fabs(sum - 1) > 1e-9)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "the weights of target vertex %u sum to %.17g instead of 1", v, sum);
    }
    return VEBS_OK;
}

int32_t vebs__corr_build(vebs_context *ctx, const vebs_mesh *source, const vebs_mesh *target,
                         const uint32_t *pairs, uint32_t pair_count, const uint32_t *point_vertices,
                         const double *point_weights, vebs_corr **out)
{
    *out = NULL;
    if (pair_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "a correspondence needs at least one triangle pair");
    int32_t status = check_parts(source, target, pairs, pair_count, point_vertices, point_weights);
    if (status != VEBS_OK)
        return status;
    uint32_t nt = target->topo->vertex_count;
    vebs_corr *c = vebs__calloc(ctx, 1, sizeof *c);
    if (c == NULL)
        return vebs__out_of_memory("a correspondence");
    vebs__object_init(&c->base, ctx);
    vebs__object_retain(&source->base);
    vebs__object_retain(&target->base);
    c->source = (vebs_mesh *)source;
    c->target = (vebs_mesh *)target;
    c->pair_count = pair_count;
    c->pairs = vebs__malloc_array(ctx, 2 * (size_t)pair_count, sizeof *c->pairs);
    c->point_vertices = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *c->point_vertices);
    c->point_weights = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *c->point_weights);
    if (!c->pairs || !c->point_vertices || !c->point_weights) {
        corr_free(c);
        return vebs__out_of_memory("the correspondence's pairs and points");
    }
    memcpy(c->pairs, pairs, 2 * (size_t)pair_count * sizeof *pairs);
    memcpy(c->point_vertices, point_vertices, 3 * (size_t)nt * sizeof *point_vertices);
    memcpy(c->point_weights, point_weights, 3 * (size_t)nt * sizeof *point_weights);
    *out = c;
    return VEBS_OK;
}

/* p_v = sum_k w_k s_{i_k}: the barycentric combination of up to three source vertices. */
void vebs__corr_point(const vebs_corr *corr, const double *source_positions, uint32_t v, double *xyz)
{
    vebs__corr_point_lanes(corr, source_positions, 1, v, xyz);
}

/* Identity: triangle t of the source to triangle t of the target; target vertex v corresponds to
 * source vertex v with weight 1. */
void vebs__corr_identity_points(uint32_t n, uint32_t *vertices, double *weights)
{
    for (uint32_t v = 0; v < n; v++) {
        vertices[3 * (size_t)v] = vertices[3 * (size_t)v + 1] = vertices[3 * (size_t)v + 2] = v;
        weights[3 * (size_t)v] = 1, weights[3 * (size_t)v + 1] = weights[3 * (size_t)v + 2] = 0;
    }
}

VEBS_API int32_t vebs_corr_identity(vebs_context *ctx, const vebs_mesh *source_rest,
                                    const vebs_mesh *target_rest, vebs_corr **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(source_rest);
    VEBS__CHECK_NULL(target_rest);
    ctx = vebs__context_or_default(ctx);
    if (!vebs__same_topology(source_rest, target_rest))
        return vebs__fail(VEBS_ERROR_MISMATCH,
                          "vebs_corr_identity: the source (%u vertices, %u triangles) and the target (%u "
                          "vertices, %u triangles) do not share one topology; use vebs_corr_from_vertices for "
                          "the same vertices triangulated otherwise, or a marker correspondence",
                          source_rest->topo->vertex_count, source_rest->topo->triangle_count,
                          target_rest->topo->vertex_count, target_rest->topo->triangle_count);
    uint32_t n = target_rest->topo->vertex_count, m = target_rest->topo->triangle_count;
    uint32_t *pairs = vebs__malloc_array(ctx, 2 * (size_t)m, sizeof *pairs);
    uint32_t *vertices = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *vertices);
    double *weights = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *weights);
    int32_t status = VEBS_OK;
    if (!pairs || !vertices || !weights) {
        status = vebs__out_of_memory("the identity correspondence");
    } else {
        for (uint32_t t = 0; t < m; t++)
            pairs[2 * (size_t)t] = pairs[2 * (size_t)t + 1] = t;
        vebs__corr_identity_points(n, vertices, weights);
        status = vebs__corr_build(ctx, source_rest, target_rest, pairs, m, vertices, weights, out);
    }
    vebs__free(ctx, pairs);
    vebs__free(ctx, vertices);
    vebs__free(ctx, weights);
    return status;
}

VEBS_API void vebs_corr_destroy(vebs_corr *corr)
{
    if (corr && vebs__object_release(&corr->base))
        corr_free(corr);
}

VEBS_API int32_t vebs_corr_get_i64(const vebs_corr *corr, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(corr);
    VEBS__CHECK_NULL(value);
    int32_t status;
    switch (key) {
    case VEBS_CORR_PAIR_COUNT: *value = corr->pair_count; return VEBS_OK;
    case VEBS_CORR_IDENTITY_PAIR_COUNT: {
        int64_t n = 0;
        for (uint32_t i = 0; i < corr->pair_count; i++)
            n += corr->pairs[2 * (size_t)i] == VEBS__CORR_IDENTITY_SOURCE;
        *value = n;
        return VEBS_OK;
    }
    case VEBS_CORR_MATCHED_VERTEX_COUNT:
    case VEBS_CORR_STEP_COUNT:
    case VEBS_CORR_FACTORIZATION_COUNT:
        if ((status = need_fit(corr, "vebs_corr_get_i64")) != VEBS_OK)
            return status;
        *value = key == VEBS_CORR_STEP_COUNT ? corr->fit->step_count
                 : key == VEBS_CORR_MATCHED_VERTEX_COUNT ? corr->fit->matched_count
                                                         : corr->fit->factorization_count;
        return VEBS_OK;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_corr_get_i64: no query with key %d", key);
    }
}

VEBS_API int32_t vebs_corr_get_f64(const vebs_corr *corr, int32_t key, double *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(corr);
    VEBS__CHECK_NULL(value);
    if (key < VEBS_CORR_FIT_MEAN_DISTANCE || key > VEBS_CORR_CENTROID_THRESHOLD)
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_corr_get_f64: no query with key %d", key);
    int32_t status = need_fit(corr, "vebs_corr_get_f64");
    if (status != VEBS_OK)
        return status;
    const vebs__corr_fit *f = corr->fit;
    switch (key) {
    case VEBS_CORR_FIT_MEAN_DISTANCE: *value = f->mean_distance; break;
    case VEBS_CORR_FIT_RMS_DISTANCE: *value = f->rms_distance; break;
    case VEBS_CORR_FIT_MAX_DISTANCE: *value = f->max_distance; break;
    case VEBS_CORR_TARGET_MEAN_DISTANCE: *value = f->target_mean_distance; break;
    case VEBS_CORR_TARGET_MAX_DISTANCE: *value = f->target_max_distance; break;
    default: *value = f->threshold; break;
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_corr_copy_pairs(const vebs_corr *corr, uint32_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(corr);
    VEBS__CHECK_NULL(out);
    if (capacity < corr->pair_count)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "vebs_corr_copy_pairs: %u pairs do not fit in %u",
                          corr->pair_count, capacity);
    memcpy(out, corr->pairs, 2 * (size_t)corr->pair_count * sizeof *out);
    return VEBS_OK;
}

VEBS_API int32_t vebs_corr_copy_vertex_points(const vebs_corr *corr, uint32_t *vertices, double *weights,
                                              uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(corr);
    VEBS__CHECK_NULL(vertices);
    VEBS__CHECK_NULL(weights);
    uint32_t nt = corr->target->topo->vertex_count;
    if (capacity < nt)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL,
                          "vebs_corr_copy_vertex_points: the target has %u vertices, the buffers hold %u", nt,
                          capacity);
    memcpy(vertices, corr->point_vertices, 3 * (size_t)nt * sizeof *vertices);
    memcpy(weights, corr->point_weights, 3 * (size_t)nt * sizeof *weights);
    return VEBS_OK;
}

VEBS_API int32_t vebs_corr_fitted_source(const vebs_corr *corr, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(corr);
    int32_t status = need_fit(corr, "vebs_corr_fitted_source");
    if (status != VEBS_OK)
        return status;
    vebs__object_retain(&corr->fit->fitted->base);
    *out = corr->fit->fitted;
    return VEBS_OK;
}
