/* Example-based facial rigging (Li, Weise and Pauly 2010) with virtual edges: the handle, its
 * parameters, the blendshape step (a per-triangle fit in gradient space, then a rebuild of the
 * vertices by the transfer solver) and the alternation; the weight step is rig_weights.c. docs/rig.md
 * states the method and its schedules. */
#include "rig/rig.h"

#include "base/parallel.h"
#include "base/params.h"
#include "geometry/local_frames.h"
#include "geometry/normals.h"
#include "numeric/lapack.h"

#include <cblas.h>

#include <math.h>
#include <stddef.h>
#include <string.h>

/* Shapes per rebuild call: the solver's multi-right-hand-side solve takes 3 columns per shape, and
 * the gradients of a chunk take 9 doubles per target triangle per shape (60 MB for 16 shapes on the
 * ICT head). */
#define REBUILD_CHUNK 16
/* Target triangles per task of the per-triangle fit. */
#define FIT_GRAIN 64
#define MAX_ROUNDS 10000
/* Shapes and examples at most: a per-triangle system is dense in the smaller of the two counts. */
#define MAX_COUNT 65536

/* ---- Handle ---------------------------------------------------------------------------------- */

static void release_meshes(const vebs_mesh **meshes, uint32_t count, vebs_context *ctx)
{
    if (meshes == NULL)
        return;
    for (uint32_t i = 0; i < count; i++)
        vebs_mesh_destroy((vebs_mesh *)meshes[i]);
    vebs__free(ctx, (void *)meshes);
}

static void rig_free(vebs_rig *rig)
{
    vebs_context *ctx = rig->base.ctx;
    release_meshes(rig->shapes, rig->shape_count, ctx);
    release_meshes(rig->examples, rig->example_count, ctx);
    release_meshes((const vebs_mesh **)rig->results, rig->results ? rig->shape_count : 0, ctx);
    vebs__free(ctx, rig->initial_weights);
    vebs__free(ctx, rig->weights);
    vebs__free(ctx, rig->source_frames);
    vebs__free(ctx, rig->target_frames);
    vebs__free(ctx, rig->target_inverses);
    vebs__free(ctx, rig->target_ok);
    vebs__free(ctx, rig->pair_maps);
    vebs__free(ctx, rig->pair_identity);
    vebs__free(ctx, rig->moving);
    vebs__free(ctx, rig->target_normals);
    vebs_solver_destroy(rig->solver);
    vebs__free(ctx, rig);
    vebs__context_release(ctx);
}

/* Retains `count` (> 0) meshes into a new array; each must share `base`'s topology. */
static int32_t keep_meshes(vebs_context *ctx, const vebs_mesh *const *meshes, uint32_t count, const vebs_mesh *base,
                           const char *what, const char *base_name, const vebs_mesh ***out)
{
    *out = NULL;
    if (meshes == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_rig_create: the %s array is NULL", what);
    for (uint32_t i = 0; i < count; i++) {
        if (meshes[i] == NULL)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_rig_create: %s %u is NULL", what, i);
        if (!vebs__same_topology(meshes[i], base))
            return vebs__fail(VEBS_ERROR_MISMATCH,
                              "vebs_rig_create: %s %u (%u vertices, %u triangles) does not share the topology of "
                              "the %s (%u vertices, %u triangles)",
                              what, i, meshes[i]->topo->vertex_count, meshes[i]->topo->triangle_count, base_name,
                              base->topo->vertex_count, base->topo->triangle_count);
    }
    const vebs_mesh **kept = vebs__calloc(ctx, count, sizeof *kept);
    if (kept == NULL)
        return vebs__out_of_memory("the rig's mesh list");
    for (uint32_t i = 0; i < count; i++) {
        vebs__object_retain(&meshes[i]->base);
        kept[i] = meshes[i];
    }
    *out = kept;
    return VEBS_OK;
}

static void frame_prior(const vebs_rig *rig, const vebs__rig_elements *set, uint32_t t, uint32_t shape, double *p,
                        double *c);
static void frame_residuals(const vebs_rig *rig, const vebs__rig_elements *set, uint32_t t, double *r);

/* What the prior needs from the rest meshes and the template (see vebs_rig's fields). */
static int32_t prepare_frames(vebs_rig *rig)
{
    vebs_context *ctx = rig->base.ctx;
    const vebs_solver *solver = rig->solver;
    const vebs__topology *st = vebs__solver_source(solver)->topo, *tt = vebs__solver_target(solver)->topo;
    size_t pairs = vebs__solver_pair_first(solver, tt->triangle_count);
    double *source_inverses = vebs__malloc_array(ctx, 9 * (size_t)st->triangle_count, sizeof(double));
    uint8_t *source_ok = vebs__malloc_array(ctx, st->triangle_count, 1);
    uint8_t *vertex_moves = vebs__malloc_array(ctx, st->vertex_count, 1);
    rig->source_frames = vebs__malloc_array(ctx, 9 * (size_t)st->triangle_count, sizeof(double));
    rig->target_frames = vebs__malloc_array(ctx, 9 * (size_t)tt->triangle_count, sizeof(double));
    rig->target_inverses = vebs__malloc_array(ctx, 9 * (size_t)tt->triangle_count, sizeof(double));
    rig->target_ok = vebs__malloc_array(ctx, tt->triangle_count, 1);
    rig->pair_maps = vebs__malloc_array(ctx, 9 * (pairs ? pairs : 1), sizeof(double));
    rig->pair_identity = vebs__malloc_array(ctx, pairs ? pairs : 1, 1);
    rig->moving = vebs__malloc_array(ctx, (size_t)rig->shape_count * st->triangle_count, 1);
    rig->target_normals = vebs__malloc_array(ctx, 3 * (size_t)tt->vertex_count, sizeof(double));
    rig->frames = (vebs__rig_elements){tt->triangle_count, 9, rig->target_ok, NULL, frame_prior, frame_residuals};
    int32_t status = VEBS_OK;
    if (!source_inverses || !source_ok || !vertex_moves || !rig->source_frames || !rig->target_frames ||
        !rig->target_inverses || !rig->target_ok || !rig->pair_maps || !rig->pair_identity || !rig->moving ||
        !rig->target_normals)
        status = vebs__out_of_memory("the rig's rest frames");
    if (status == VEBS_OK) {
        vebs__local_frames(vebs__solver_source(solver)->positions, st->triangles, st->triangle_count,
                           rig->source_frames, source_inverses, source_ok);
        vebs__local_frames(vebs__solver_target(solver)->positions, tt->triangles, tt->triangle_count,
                           rig->target_frames, rig->target_inverses, rig->target_ok);
        for (uint32_t t = 0; t < tt->triangle_count; t++) {
            rig->target_ok[t] = rig->target_ok[t] && vebs__solver_target_weight(solver, t) > 0;
            for (uint32_t k = vebs__solver_pair_first(solver, t); k < vebs__solver_pair_first(solver, t + 1); k++) {
                uint32_t s = vebs__solver_pair_source(solver, k);
                rig->pair_identity[k] = s == VEBS__CORR_IDENTITY_SOURCE || !source_ok[s];
                if (!rig->pair_identity[k])
                    vebs__mul3(source_inverses + 9 * (size_t)s, rig->target_frames + 9 * (size_t)t,
                               rig->pair_maps + 9 * (size_t)k);
            }
        }
        vebs__vertex_normals(vebs__solver_target(solver)->positions, tt->vertex_count, tt->triangles,
                             tt->triangle_count, rig->target_normals);
        for (uint32_t v = 0; v < tt->vertex_count; v++) {
            double *n = rig->target_normals + 3 * (size_t)v, length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            for (int c = 0; c < 3; c++)
                n[c] = length > 0 ? n[c] / length : 0;
        }
        const double *a0 = vebs__solver_source(solver)->positions;
        for (uint32_t i = 0; i < rig->shape_count; i++) {
            const double *ai = rig->shapes[i]->positions;
            for (uint32_t v = 0; v < st->vertex_count; v++)
                vertex_moves[v] = memcmp(ai + 3 * (size_t)v, a0 + 3 * (size_t)v, 3 * sizeof *a0) != 0;
            uint8_t *moving = rig->moving + (size_t)i * st->triangle_count;
            for (uint32_t s = 0; s < st->triangle_count; s++) {
                const uint32_t *tri = st->triangles + 3 * (size_t)s;
                moving[s] = vertex_moves[tri[0]] | vertex_moves[tri[1]] | vertex_moves[tri[2]];
            }
        }
    }
    vebs__free(ctx, source_inverses);
    vebs__free(ctx, source_ok);
    vebs__free(ctx, vertex_moves);
    return status;
}

VEBS_API int32_t vebs_rig_create(vebs_context *ctx, const vebs_solver *solver, const vebs_mesh *const *shapes,
                                 uint32_t shape_count, const vebs_mesh *const *examples, uint32_t example_count,
                                 const double *initial_weights, uint64_t weight_count, vebs_rig **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(solver);
    if (shape_count == 0 || example_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_rig_create: %u template shapes and %u examples given; the rig needs "
                          "at least one of each", shape_count, example_count);
    if (shape_count > MAX_COUNT || example_count > MAX_COUNT)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_rig_create: %u template shapes and %u examples given; each may be "
                          "at most %d (the per-triangle systems are dense)", shape_count, example_count, MAX_COUNT);
    if ((uint64_t)shape_count * example_count != weight_count)
        return vebs__fail(VEBS_ERROR_MISMATCH,
                          "vebs_rig_create: %llu initial weights given, but %u examples of %u shapes need %llu",
                          (unsigned long long)weight_count, example_count, shape_count,
                          (unsigned long long)shape_count * example_count);
    VEBS__CHECK_NULL(initial_weights);
    for (uint64_t k = 0; k < weight_count; k++) {
        double w = initial_weights[k];
        if (!isfinite(w))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_rig_create: the initial weight of example %llu, shape %llu "
                              "is not finite", (unsigned long long)(k / shape_count),
                              (unsigned long long)(k % shape_count));
        if (w < 0 || w > 1)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "vebs_rig_create: the initial weight of example %llu, shape %llu is %g, outside [0, 1]",
                              (unsigned long long)(k / shape_count), (unsigned long long)(k % shape_count), w);
    }
    ctx = vebs__context_or_default(ctx);
    vebs_rig *rig = vebs__calloc(ctx, 1, sizeof *rig);
    if (rig == NULL)
        return vebs__out_of_memory("a rig");
    vebs__object_init(&rig->base, ctx);
    vebs__object_retain(&solver->base);
    rig->solver = (vebs_solver *)solver;
    rig->rounds = 10;
    rig->weight_norm = VEBS_RIG_NORM_EDGES;
    rig->tolerance = 0;
    rig->beta_start = 0.5, rig->beta_end = 0.002;
    rig->eta_start = 10, rig->eta_end = 1;
    rig->kappa = 0.1, rig->theta = 2;
    rig->ve_targets = VEBS_RIG_VE_EXAMPLES, rig->ve_floor = 0.5;
    rig->weight_fit = VEBS_RIG_FIT_ANCHORED;
    rig->rounds_run = -1;
    int32_t status = keep_meshes(ctx, shapes, shape_count, vebs__solver_source(solver), "template shape",
                                 "solver's source rest", &rig->shapes);
    if (status == VEBS_OK) {
        rig->shape_count = shape_count;
        status = keep_meshes(ctx, examples, example_count, vebs__solver_target(solver), "example",
                             "solver's target rest", &rig->examples);
    }
    if (status == VEBS_OK) {
        rig->example_count = example_count;
        rig->initial_weights = vebs__malloc_array(ctx, weight_count, sizeof *rig->initial_weights);
        if (rig->initial_weights == NULL)
            status = vebs__out_of_memory("the initial weights");
        else
            memcpy(rig->initial_weights, initial_weights, weight_count * sizeof *initial_weights);
    }
    if (status == VEBS_OK)
        status = prepare_frames(rig);
    if (status != VEBS_OK) {
        rig_free(rig);
        return status;
    }
    *out = rig;
    return VEBS_OK;
}

VEBS_API void vebs_rig_destroy(vebs_rig *rig)
{
    if (rig && vebs__object_release(&rig->base))
        rig_free(rig);
}

/* ---- Parameters ------------------------------------------------------------------------------ */

static const vebs__param PARAMS[] = {
    {VEBS_RIG_ROUNDS, VEBS__PARAM_I32, "VEBS_RIG_ROUNDS", 0, MAX_ROUNDS, offsetof(vebs_rig, rounds), 0, NULL},
    {VEBS_RIG_TOLERANCE, VEBS__PARAM_F64, "VEBS_RIG_TOLERANCE", 0, 1e9, offsetof(vebs_rig, tolerance), 0, NULL},
    {VEBS_RIG_BETA_START, VEBS__PARAM_F64, "VEBS_RIG_BETA_START", 1e-9, 1e9, offsetof(vebs_rig, beta_start), 0, NULL},
    {VEBS_RIG_BETA_END, VEBS__PARAM_F64, "VEBS_RIG_BETA_END", 1e-9, 1e9, offsetof(vebs_rig, beta_end), 0, NULL},
    {VEBS_RIG_ETA_START, VEBS__PARAM_F64, "VEBS_RIG_ETA_START", 0, 1e12, offsetof(vebs_rig, eta_start), 0, NULL},
    {VEBS_RIG_ETA_END, VEBS__PARAM_F64, "VEBS_RIG_ETA_END", 0, 1e12, offsetof(vebs_rig, eta_end), 0, NULL},
    {VEBS_RIG_KAPPA, VEBS__PARAM_F64, "VEBS_RIG_KAPPA", 1e-9, 1e9, offsetof(vebs_rig, kappa), 0, NULL},
    {VEBS_RIG_THETA, VEBS__PARAM_F64, "VEBS_RIG_THETA", 0, 16, offsetof(vebs_rig, theta), 0, NULL},
    {VEBS_RIG_WEIGHT_NORM, VEBS__PARAM_I32, "VEBS_RIG_WEIGHT_NORM", VEBS_RIG_NORM_EDGES, VEBS_RIG_NORM_VERTICES,
     offsetof(vebs_rig, weight_norm), 0, "must be VEBS_RIG_NORM_EDGES (1) or VEBS_RIG_NORM_VERTICES (2)"},
    {VEBS_RIG_VE_TARGETS, VEBS__PARAM_I32, "VEBS_RIG_VE_TARGETS", VEBS_RIG_VE_TEMPLATE, VEBS_RIG_VE_EXAMPLES,
     offsetof(vebs_rig, ve_targets), 0, "must be VEBS_RIG_VE_TEMPLATE (1) or VEBS_RIG_VE_EXAMPLES (2)"},
    {VEBS_RIG_VE_FLOOR, VEBS__PARAM_F64, "VEBS_RIG_VE_FLOOR", 0, 1, offsetof(vebs_rig, ve_floor), 0, NULL},
    {VEBS_RIG_WEIGHT_FIT, VEBS__PARAM_I32, "VEBS_RIG_WEIGHT_FIT", VEBS_RIG_FIT_FREE, VEBS_RIG_FIT_ANCHORED,
     offsetof(vebs_rig, weight_fit), 0, "must be VEBS_RIG_FIT_FREE (1) or VEBS_RIG_FIT_ANCHORED (2)"},
};
static const vebs__param_table TABLE = VEBS__PARAM_TABLE("vebs_rig", "rig", PARAMS, VEBS__PARAM_F64);

VEBS_API int32_t vebs_rig_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    return vebs__param_bounds(&TABLE, key, min_value, max_value);
}

VEBS_API int32_t vebs_rig_set_f64(vebs_rig *rig, int32_t key, double value)
{
    return vebs__param_set_f64(&TABLE, rig, key, value, NULL);
}

VEBS_API int32_t vebs_rig_set_i32(vebs_rig *rig, int32_t key, int32_t value)
{
    return vebs__param_set_i32(&TABLE, rig, key, value, NULL);
}

/* The rig's real queries: its last run's results. */
static int rig_query_f64(const void *object, int32_t key, double *value)
{
    const vebs_rig *rig = object;
    if (key == VEBS_RIG_CHANGE)
        *value = rig->change;
    else if (key == VEBS_RIG_RESIDUAL_RMS)
        *value = rig->residual_rms;
    else
        return 0;
    return 1;
}

VEBS_API int32_t vebs_rig_get_f64(const vebs_rig *rig, int32_t key, double *value)
{
    return vebs__param_get_f64(&TABLE, rig, key, value, rig_query_f64);
}

VEBS_API int32_t vebs_rig_get_i32(const vebs_rig *rig, int32_t key, int32_t *value)
{
    return vebs__param_get_i32(&TABLE, rig, key, value, NULL);
}

VEBS_API int32_t vebs_rig_get_i64(const vebs_rig *rig, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rig);
    VEBS__CHECK_NULL(value);
    switch (key) {
    case VEBS_RIG_SHAPE_COUNT: *value = rig->shape_count; return VEBS_OK;
    case VEBS_RIG_EXAMPLE_COUNT: *value = rig->example_count; return VEBS_OK;
    case VEBS_RIG_ROUNDS_RUN: *value = rig->rounds_run; return VEBS_OK;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_rig_get_i64: no query with key %d", key);
    }
}

/* ---- The prior ------------------------------------------------------------------------------- */

/* The template's prior on target triangle t for shape i: P_i (9 values) and the stiffness c_i. With
 * several correspondence pairs on t, the mean of the pairs' G = M(A_i) M(A0)^-1 and of their
 * |M(A_i) - M(A0)|_F (an identity pair counts G = I, 0).
 *
 * G = M(A_i) M(A0)^-1 maps the template's rest frame onto its deformed frame; applied to the target's
 * rest frame it predicts the target's: G M(B0), so the predicted offset is P = G M(B0) - M(B0), computed
 * as M(A_i) T - M(B0) with the pair's T = M(A0)^-1 M(B0). Where the shape leaves the source triangle
 * still (or the pair is an identity pair) G = I exactly, so that pair predicts M(B0) itself.
 * delta = |M(A_i) - M(A0)|_F measures how much the template moves there, and
 * c = ((1 + delta) / (kappa + delta))^theta weighs the prior: (1 / kappa)^theta where the template
 * is still, towards 1 where it moves a lot. */
static void frame_prior(const vebs_rig *rig, const vebs__rig_elements *set, uint32_t t, uint32_t shape, double *p,
                        double *c)
{
    (void)set;
    const vebs_solver *solver = rig->solver;
    const double *ai = rig->shapes[shape]->positions, *m0 = rig->target_frames + 9 * (size_t)t;
    const uint32_t *source_triangles = vebs__solver_source(solver)->topo->triangles;
    const uint8_t *moving = rig->moving + (size_t)shape * vebs__solver_source(solver)->topo->triangle_count;
    double sum[9] = {0}, delta = 0;
    uint32_t first = vebs__solver_pair_first(solver, t), last = vebs__solver_pair_first(solver, t + 1);
    for (uint32_t k = first; k < last; k++) {
        uint32_t s = vebs__solver_pair_source(solver, k);
        if (rig->pair_identity[k] || !moving[s]) {
            for (int q = 0; q < 9; q++)
                sum[q] += m0[q];
            continue;
        }
        double frame[9], predicted[9], d2 = 0;
        const double *rest = rig->source_frames + 9 * (size_t)s;
        vebs__local_frame(ai, source_triangles + 3 * (size_t)s, frame);
        vebs__mul3(frame, rig->pair_maps + 9 * (size_t)k, predicted);
        for (int q = 0; q < 9; q++) {
            sum[q] += predicted[q];
            d2 += (frame[q] - rest[q]) * (frame[q] - rest[q]);
        }
        delta += sqrt(d2);
    }
    double pairs = last > first ? (double)(last - first) : 1;
    for (int q = 0; q < 9; q++)
        p[q] = sum[q] / pairs - m0[q];
    delta /= pairs;
    *c = vebs__rig_stiffness(rig, delta);
}

/* R_j = M(S_j) - M(B0) on target triangle t. */
static void frame_residuals(const vebs_rig *rig, const vebs__rig_elements *set, uint32_t t, double *r)
{
    const uint32_t *tri = vebs__solver_target(rig->solver)->topo->triangles + 3 * (size_t)t;
    const double *m0 = rig->target_frames + 9 * (size_t)t;
    uint32_t m = rig->example_count;
    (void)set;
    for (uint32_t j = 0; j < m; j++) {
        double frame[9];
        vebs__local_frame(rig->examples[j]->positions, tri, frame);
        for (int q = 0; q < 9; q++)
            r[(size_t)q * m + j] = frame[q] - m0[q];
    }
}

double vebs__rig_stiffness(const vebs_rig *rig, double delta)
{
    double ratio = (1 + delta) / (rig->kappa + delta);
    return rig->theta == 2 ? ratio * ratio : pow(ratio, rig->theta);
}

/* ---- Blendshape step: the per-triangle fit --------------------------------------------------- */

/* On target triangle t, with R_j = M(S_j) - M(B0) (m examples), the offsets D_i (n shapes) minimise
 *
 *     E(D) = sum_j || R_j - sum_i w_ji D_i ||_F^2 + sum_i l_i || D_i - P_i ||_F^2,   l_i = beta c_i,
 *
 * and the nine entries of the 3x3 matrices separate: each is a least-squares problem in n unknowns
 * with the same matrix, so one factorisation serves nine right-hand sides. A shape no example uses
 * (w_ji = 0 for every j) decouples: D_i = P_i. Over the used shapes U (W_U the m x |U| weights,
 * L = diag(l_U)), the normal equations are
 *
 *     primal:  (W_U^T W_U + L) D_U = W_U^T R + L P_U                         (|U| x |U|),
 *
 * and, with E = D_U - P_U and Q = R - W_U P_U, the push-through identity
 * (W^T W + L)^-1 W^T = L^-1 W^T (W L^-1 W^T + I)^-1 gives the same minimiser as
 *
 *     dual:    (I + W_U L^-1 W_U^T) Z = Q  (m x m),   D_i = P_i + l_i^-1 sum_j w_ji Z_j.
 *
 * Both matrices are symmetric positive definite (L > 0); each triangle solves the smaller one with
 * LAPACK's dposv (Cholesky, nine right-hand sides) and keeps its solution, D_U or Z, from which any
 * shape's D_i is read back when that shape is rebuilt. With a few examples of many shapes, the usual
 * case, the dual system is the smaller: 20 x 20 instead of up to n x n. The products with W_U are
 * dense BLAS calls: the weight step leaves about a third of the weights nonzero, few enough to make a
 * sparse product pay only with indexing. */

typedef struct {
    double *p;      /* |U| x width: the priors of the used shapes (row u at width u) */
    double *lambda; /* |U| */
    double *r;      /* m x width, column-major: R_j entry q at r[q * m + j] */
    double *scaled; /* m x |U|, column-major: W_U L^-1/2 (dual) */
    double *a;      /* rows x rows, column-major: the system matrix (lower triangle) */
} fit_scratch;

typedef struct {
    const vebs_rig *rig;
    const vebs__rig_fit *fit;
    const double *dense; /* W_U: m x |U|, column-major */
    const double *gram;  /* primal: W_U^T W_U, |U| x |U|, column-major (lower triangle) */
    fit_scratch *scratch;
    uint32_t *failed;   /* per worker: the first triangle whose system was not positive definite */
} fit_job;

static void fit_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const fit_job *job = arg;
    const vebs_rig *rig = job->rig;
    const vebs__rig_fit *fit = job->fit;
    const vebs__rig_elements *set = fit->set;
    const fit_scratch *s = job->scratch + worker;
    uint32_t m = rig->example_count, rows = fit->rows, nu = fit->used_count, width = set->width;
    for (uint32_t t = begin; t < end; t++) {
        double *x = fit->solution + width * (size_t)rows * t;
        if (set->ok && !set->ok[t]) {
            memset(x, 0, width * (size_t)rows * sizeof *x);
            continue;
        }
        for (uint32_t u = 0; u < nu; u++) {
            double c;
            set->prior(rig, set, t, fit->used[u], s->p + width * (size_t)u, &c);
            s->lambda[u] = fit->beta * c;
        }
        set->residuals(rig, set, t, s->r);
        int mi = (int)m, nui = (int)nu, wi = (int)width;
        if (fit->form == VEBS__RIG_DUAL) {
            /* Right-hand side Q = R - W_U P_U; matrix I + W_U L^-1 W_U^T = I + (W_U L^-1/2)(W_U L^-1/2)^T. */
            memcpy(x, s->r, width * (size_t)m * sizeof *x);
            cblas_dgemm(CblasColMajor, CblasNoTrans, CblasTrans, mi, wi, nui, -1.0, job->dense, mi, s->p, wi, 1.0, x,
                        mi);
            for (uint32_t u = 0; u < nu; u++) {
                double scale = 1 / sqrt(s->lambda[u]);
                for (uint32_t j = 0; j < m; j++)
                    s->scaled[(size_t)u * m + j] = job->dense[(size_t)u * m + j] * scale;
            }
            memset(s->a, 0, (size_t)m * m * sizeof *s->a);
            for (uint32_t j = 0; j < m; j++)
                s->a[(size_t)j * m + j] = 1;
            cblas_dsyrk(CblasColMajor, CblasLower, CblasNoTrans, mi, nui, 1.0, s->scaled, mi, 1.0, s->a, mi);
        } else {
            /* Right-hand side W_U^T R + L P_U, matrix W_U^T W_U + L. */
            cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, nui, wi, mi, 1.0, job->dense, mi, s->r, mi, 0.0, x,
                        nui);
            memcpy(s->a, job->gram, (size_t)nu * nu * sizeof *s->a);
            for (uint32_t u = 0; u < nu; u++) {
                for (uint32_t q = 0; q < width; q++)
                    x[(size_t)q * nu + u] += s->lambda[u] * s->p[width * (size_t)u + q];
                s->a[(size_t)u * nu + u] += s->lambda[u];
            }
        }
        int n = (int)rows, info = 0;
        dposv_("L", &n, &wi, s->a, &n, x, &n, &info, 1);
        if (info != 0 && job->failed[worker] == UINT32_MAX)
            job->failed[worker] = t;
    }
}

void vebs__rig_fit_free(const vebs_rig *rig, vebs__rig_fit *fit)
{
    vebs__free(rig->base.ctx, fit->row_of);
    vebs__free(rig->base.ctx, fit->used);
    vebs__free(rig->base.ctx, fit->column_start);
    vebs__free(rig->base.ctx, fit->column_example);
    vebs__free(rig->base.ctx, fit->column_weight);
    vebs__free(rig->base.ctx, fit->solution);
    memset(fit, 0, sizeof *fit);
}

/* W by shape, the used shapes, the form, W_U dense and for the primal form its Gram matrix. */
static int32_t fit_layout(const vebs_rig *rig, const double *weights, vebs__rig_fit *fit, double **dense,
                          double **gram)
{
    vebs_context *ctx = rig->base.ctx;
    uint32_t n = rig->shape_count, m = rig->example_count;
    size_t nonzeros = 0;
    for (size_t k = 0; k < (size_t)m * n; k++)
        nonzeros += weights[k] != 0;
    fit->row_of = vebs__malloc_array(ctx, n, sizeof *fit->row_of);
    fit->used = vebs__malloc_array(ctx, n, sizeof *fit->used);
    fit->column_start = vebs__calloc(ctx, (size_t)n + 1, sizeof *fit->column_start);
    fit->column_example = vebs__malloc_array(ctx, nonzeros ? nonzeros : 1, sizeof *fit->column_example);
    fit->column_weight = vebs__malloc_array(ctx, nonzeros ? nonzeros : 1, sizeof *fit->column_weight);
    if (!fit->row_of || !fit->used || !fit->column_start || !fit->column_example || !fit->column_weight)
        return vebs__out_of_memory("the blendshape step's weights");
    size_t k = 0;
    for (uint32_t i = 0; i < n; i++) {
        fit->column_start[i] = (uint32_t)k;
        for (uint32_t j = 0; j < m; j++) {
            double w = weights[(size_t)j * n + i];
            if (w != 0) {
                fit->column_example[k] = j;
                fit->column_weight[k++] = w;
            }
        }
        fit->row_of[i] = UINT32_MAX;
        if (k > fit->column_start[i]) {
            fit->row_of[i] = fit->used_count;
            fit->used[fit->used_count++] = i;
        }
    }
    fit->column_start[n] = (uint32_t)k;
    uint32_t nu = fit->used_count;
    fit->form = m <= nu ? VEBS__RIG_DUAL : VEBS__RIG_PRIMAL;
    fit->rows = nu == 0 ? 0 : fit->form == VEBS__RIG_DUAL ? m : nu;
    if (fit->form == VEBS__RIG_DUAL)
        for (uint32_t i = 0; i < n; i++)
            fit->row_of[i] = fit->row_of[i] == UINT32_MAX ? UINT32_MAX : 0;
    *dense = vebs__malloc_array(ctx, (size_t)m * (nu ? nu : 1), sizeof **dense);
    if (*dense == NULL)
        return vebs__out_of_memory("the blendshape step's weights");
    for (uint32_t u = 0; u < nu; u++)
        for (uint32_t j = 0; j < m; j++)
            (*dense)[(size_t)u * m + j] = weights[(size_t)j * n + fit->used[u]];
    if (fit->form == VEBS__RIG_PRIMAL && nu > 0) {
        *gram = vebs__calloc(ctx, (size_t)nu * nu, sizeof **gram);
        if (*gram == NULL)
            return vebs__out_of_memory("the blendshape step's Gram matrix");
        cblas_dsyrk(CblasColMajor, CblasLower, CblasTrans, (int)nu, (int)m, 1.0, *dense, (int)m, 0.0, *gram, (int)nu);
    }
    return VEBS_OK;
}

int32_t vebs__rig_fit_frames(const vebs_rig *rig, const double *weights, double beta, vebs__rig_fit *fit)
{
    return vebs__rig_fit_elements(rig, &rig->frames, weights, beta, fit);
}

int32_t vebs__rig_fit_elements(const vebs_rig *rig, const vebs__rig_elements *set, const double *weights,
                               double beta, vebs__rig_fit *fit)
{
    vebs_context *ctx = rig->base.ctx;
    uint32_t triangles = set->count, m = rig->example_count, width = set->width;
    memset(fit, 0, sizeof *fit);
    fit->beta = beta;
    fit->set = set;
    double *dense = NULL, *gram = NULL;
    int32_t status = fit_layout(rig, weights, fit, &dense, &gram);
    uint32_t rows = fit->rows, nu = fit->used_count;
    if (status == VEBS_OK) {
        fit->solution = vebs__malloc_array(ctx, width * (size_t)(rows ? rows : 1) * (triangles ? triangles : 1),
                                           sizeof *fit->solution);
        if (fit->solution == NULL)
            status = vebs__out_of_memory("the blendshape step's per-triangle solutions");
    }
    if (status != VEBS_OK || rows == 0) {
        vebs__free(ctx, dense);
        vebs__free(ctx, gram);
        if (status != VEBS_OK)
            vebs__rig_fit_free(rig, fit);
        return status;
    }
    uint32_t workers = vebs__parallel_workers(ctx, triangles, FIT_GRAIN);
    fit_scratch *scratch = vebs__calloc(ctx, workers, sizeof *scratch);
    uint32_t *failed = vebs__malloc_array(ctx, workers, sizeof *failed);
    if (!scratch || !failed)
        status = vebs__out_of_memory("the blendshape step's scratch");
    for (uint32_t w = 0; status == VEBS_OK && w < workers; w++) {
        failed[w] = UINT32_MAX;
        scratch[w].p = vebs__malloc_array(ctx, width * (size_t)nu, sizeof(double));
        scratch[w].lambda = vebs__malloc_array(ctx, nu, sizeof(double));
        scratch[w].r = vebs__malloc_array(ctx, width * (size_t)m, sizeof(double));
        scratch[w].scaled = vebs__malloc_array(ctx, (size_t)m * nu, sizeof(double));
        scratch[w].a = vebs__malloc_array(ctx, (size_t)rows * rows, sizeof(double));
        if (!scratch[w].p || !scratch[w].lambda || !scratch[w].r || !scratch[w].scaled || !scratch[w].a)
            status = vebs__out_of_memory("the blendshape step's scratch");
    }
    if (status == VEBS_OK) {
        fit_job job = {rig, fit, dense, gram, scratch, failed};
        vebs__parallel_for(ctx, triangles, FIT_GRAIN, fit_range, &job);
        uint32_t first = UINT32_MAX;
        for (uint32_t w = 0; w < workers; w++)
            first = failed[w] < first ? failed[w] : first;
        if (first != UINT32_MAX)
            status = vebs__fail(VEBS_ERROR_NUMERICAL,
                                "the blendshape fit of %s %u is not positive definite to working "
                                "precision (extreme positions or parameters?)",
                                set->edges ? "virtual edge" : "target triangle", first);
    }
    for (uint32_t w = 0; scratch && w < workers; w++) {
        vebs__free(ctx, scratch[w].p);
        vebs__free(ctx, scratch[w].lambda);
        vebs__free(ctx, scratch[w].r);
        vebs__free(ctx, scratch[w].scaled);
        vebs__free(ctx, scratch[w].a);
    }
    vebs__free(ctx, scratch);
    vebs__free(ctx, failed);
    vebs__free(ctx, dense);
    vebs__free(ctx, gram);
    if (status != VEBS_OK)
        vebs__rig_fit_free(rig, fit);
    return status;
}

void vebs__rig_offset(const vebs_rig *rig, const vebs__rig_fit *fit, uint32_t e, uint32_t shape, double *d)
{
    const vebs__rig_elements *set = fit->set;
    uint32_t row = fit->row_of[shape], rows = fit->rows, width = set->width;
    const double *x = fit->solution + width * (size_t)rows * e;
    if (row != UINT32_MAX && fit->form == VEBS__RIG_PRIMAL) {
        for (uint32_t q = 0; q < width; q++)
            d[q] = x[(size_t)q * rows + row];
        return;
    }
    double c;
    set->prior(rig, set, e, shape, d, &c);
    if (row == UINT32_MAX)
        return;
    /* Dual: D_i = P_i + l_i^-1 sum_j w_ji Z_j. */
    double inverse = 1 / (fit->beta * c);
    for (uint32_t k = fit->column_start[shape]; k < fit->column_start[shape + 1]; k++) {
        double w = fit->column_weight[k] * inverse;
        const double *z = x + fit->column_example[k];
        for (uint32_t q = 0; q < width; q++)
            d[q] += w * z[(size_t)q * rows];
    }
}

/* ---- Blendshape step: the rebuild ------------------------------------------------------------ */

/* The target deformation of triangle t for shape i is the gradient that maps the rest frame onto the
 * fitted one: G = (M(B0) + D_i) M(B0)^-1 = I + D_i M(B0)^-1. The solver's transfer term reads it on the
 * triangle's plane, where it maps B0's edges onto the fitted edges exactly; its virtual-edge and
 * anchor terms take the template shape A_i as their source pose, as in the transfer. */
typedef struct {
    const vebs_rig *rig;
    const vebs__rig_fit *fit;
    const uint32_t *shapes; /* the chunk's shapes */
    uint32_t count;
    double *gradients;      /* count x triangles x 9 */
} gradient_job;

static void gradient_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const gradient_job *job = arg;
    const vebs_rig *rig = job->rig;
    size_t triangles = vebs__solver_target(rig->solver)->topo->triangle_count;
    (void)worker;
    for (uint32_t t = begin; t < end; t++)
        for (uint32_t s = 0; s < job->count; s++) {
            double *g = job->gradients + 9 * (s * triangles + t), d[9];
            if (!rig->target_ok[t]) {
                static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
                memcpy(g, identity, sizeof identity);
                continue;
            }
            vebs__rig_offset(rig, job->fit, t, job->shapes[s], d);
            vebs__mul3(d, rig->target_inverses + 9 * (size_t)t, g);
            g[0] += 1, g[4] += 1, g[8] += 1;
        }
}

/* Per-run buffers. */
typedef struct {
    vebs_mesh **results;   /* B_i being refined */
    double *weights;       /* m x n */
    double *source;        /* REBUILD_CHUNK template shapes, packed */
    double *out;           /* REBUILD_CHUNK target shapes, packed */
    double *gradients;     /* REBUILD_CHUNK x triangles x 9 */
    double *edge_offsets;  /* REBUILD_CHUNK x virtual edges x 3, with VEBS_RIG_VE_EXAMPLES */
    uint8_t *is_transfer;  /* per shape: its current B_i is its transfer */
    double *transfers;     /* n x 3 nt: the start transfers, which a shape no example uses is */
    uint32_t *chunk;       /* REBUILD_CHUNK shape indices */
} run_state;

static void run_state_free(const vebs_rig *rig, run_state *r)
{
    vebs_context *ctx = rig->base.ctx;
    release_meshes((const vebs_mesh **)r->results, r->results ? rig->shape_count : 0, ctx);
    vebs__free(ctx, r->weights);
    vebs__free(ctx, r->source);
    vebs__free(ctx, r->out);
    vebs__free(ctx, r->gradients);
    vebs__free(ctx, r->edge_offsets);
    vebs__free(ctx, r->is_transfer);
    vebs__free(ctx, r->transfers);
    vebs__free(ctx, r->chunk);
    memset(r, 0, sizeof *r);
}

/* Copies the chunk's template shapes into one array, as the solver takes a batch. */
static void load_sources(const vebs_rig *rig, run_state *r, uint32_t count)
{
    size_t size = 3 * (size_t)vebs__solver_source(rig->solver)->topo->vertex_count;
    for (uint32_t s = 0; s < count; s++)
        memcpy(r->source + s * size, rig->shapes[r->chunk[s]]->positions, size * sizeof(double));
}

/* Replaces the chunk's results by the solver's output; adds their squared vertex change to *change2. */
static int32_t store_results(const vebs_rig *rig, run_state *r, uint32_t count, double *change2)
{
    const vebs_mesh *b0 = vebs__solver_target(rig->solver);
    size_t size = 3 * (size_t)b0->topo->vertex_count;
    for (uint32_t s = 0; s < count; s++) {
        uint32_t i = r->chunk[s];
        const double *x = r->out + s * size;
        if (r->results[i] && change2) {
            const double *old = r->results[i]->positions;
            for (size_t k = 0; k < size; k++)
                *change2 += (x[k] - old[k]) * (x[k] - old[k]);
        }
        vebs_mesh *mesh = NULL;
        int32_t status = vebs__mesh_with_positions(b0, x, &mesh);
        if (status != VEBS_OK)
            return status;
        vebs_mesh_destroy(r->results[i]);
        r->results[i] = mesh;
    }
    return VEBS_OK;
}

/* Step 1: the transfer of every template shape, chunk by chunk. */
static int32_t transfer_all(const vebs_rig *rig, run_state *r)
{
    const vebs_solver *solver = rig->solver;
    uint32_t ns = vebs__solver_source(solver)->topo->vertex_count, nt = vebs__solver_target(solver)->topo->vertex_count;
    int32_t status = VEBS_OK;
    for (uint32_t first = 0; status >= 0 && first < rig->shape_count; first += REBUILD_CHUNK) {
        uint32_t count = rig->shape_count - first < REBUILD_CHUNK ? rig->shape_count - first : REBUILD_CHUNK;
        for (uint32_t s = 0; s < count; s++)
            r->chunk[s] = first + s;
        load_sources(rig, r, count);
        status = vebs_solver_solve_batch(solver, count, r->source, ns, 24 * (uint64_t)ns, 24, VEBS_TYPE_FLOAT64,
                                         NULL, r->out, nt, 24 * (uint64_t)nt, 24, VEBS_TYPE_FLOAT64);
        if (status >= 0)
            status = store_results(rig, r, count, NULL);
        if (status >= 0)
            memcpy(r->transfers + (size_t)first * 3 * nt, r->out, (size_t)count * 3 * nt * sizeof(double));
    }
    memset(r->is_transfer, 1, rig->shape_count);
    return status;
}

/* Whether the rebuild's virtual-edge targets come from the edge fit: VEBS_RIG_VE_EXAMPLES, a system
 * with virtual edges, and a mode whose targets follow the template's points (the gradient mode's
 * follow the rebuild's gradients already; ONE_SIDED's rebuild has no edge targets, only its
 * correction against the template shape's floors). */
static int edges_from_examples(const vebs_rig *rig)
{
    const vebs__system *sys = vebs__solver_system(rig->solver);
    int32_t mode = vebs__solver_mode(rig->solver);
    return rig->ve_targets == VEBS_RIG_VE_EXAMPLES && sys->edge_count > 0 && mode != VEBS_VE_MODE_GRADIENT &&
           mode != VEBS_VE_MODE_ONE_SIDED;
}

/* Step 2a: fit the frames (and with edges_from_examples the virtual edges), then rebuild every shape
 * whose frames can have changed: a shape some example uses, or one not yet rebuilt from its prior (a
 * shape no example uses has D_i = P_i in every round, so its rebuild would repeat). Adds the squared
 * vertex change to *change2. */
static int32_t blendshape_step(const vebs_rig *rig, run_state *r, double beta, double *change2)
{
    const vebs_solver *solver = rig->solver;
    uint32_t triangles = vebs__solver_target(solver)->topo->triangle_count;
    int with_edges = edges_from_examples(rig);
    vebs__rig_elements edges;
    vebs__rig_fit fit, edge_fit;
    memset(&edge_fit, 0, sizeof edge_fit);
    int32_t status = vebs__rig_fit_frames(rig, r->weights, beta, &fit);
    if (status != VEBS_OK)
        return status;
    if (with_edges) {
        vebs__rig_edge_elements(rig, &edges);
        status = vebs__rig_fit_elements(rig, &edges, r->weights, beta, &edge_fit);
        if (status != VEBS_OK) {
            vebs__rig_fit_free(rig, &fit);
            return status;
        }
    }
    size_t edge_size = with_edges ? 3 * (size_t)edges.count : 0;
    uint32_t next = 0;
    /* A shape no example uses is its transfer: one that an earlier round refined is put back. */
    size_t size = 3 * (size_t)vebs__solver_target(solver)->topo->vertex_count;
    for (uint32_t i = 0; status >= 0 && i < rig->shape_count; i++)
        if (fit.row_of[i] == UINT32_MAX && !r->is_transfer[i]) {
            memcpy(r->out, r->transfers + i * size, size * sizeof *r->out);
            r->chunk[0] = i;
            status = store_results(rig, r, 1, change2);
            r->is_transfer[i] = 1;
        }
    while (status >= 0) {
        uint32_t count = 0;
        for (; next < rig->shape_count && count < REBUILD_CHUNK; next++)
            if (fit.row_of[next] != UINT32_MAX)
                r->chunk[count++] = next;
        if (count == 0)
            break;
        gradient_job job = {rig, &fit, r->chunk, count, r->gradients};
        vebs__parallel_for(rig->base.ctx, triangles, 1024, gradient_range, &job);
        for (uint32_t s = 0; with_edges && s < count; s++)
            vebs__rig_edge_targets(rig, &edge_fit, r->chunk[s], r->edge_offsets + s * edge_size);
        load_sources(rig, r, count);
        status = vebs__solver_solve_targets(solver, count, r->gradients, with_edges ? r->edge_offsets : NULL,
                                            r->source, r->out);
        if (status >= 0)
            status = store_results(rig, r, count, change2);
        for (uint32_t s = 0; status >= 0 && s < count; s++)
            r->is_transfer[r->chunk[s]] = 0;
    }
    vebs__rig_fit_free(rig, &fit);
    if (with_edges)
        vebs__rig_fit_free(rig, &edge_fit);
    return status;
}

/* RMS over all example vertices of |S_j - (B0 + sum_i w_ji (B_i - B0))|. */
static int32_t residual_rms(const vebs_rig *rig, const run_state *r, double *rms)
{
    const vebs_mesh *b0 = vebs__solver_target(rig->solver);
    uint32_t n = rig->shape_count, nt = b0->topo->vertex_count;
    double *blend = vebs__malloc_array(rig->base.ctx, 3 * (size_t)nt, sizeof *blend), sum = 0;
    if (blend == NULL)
        return vebs__out_of_memory("the residual of the examples");
    int32_t status = VEBS_OK;
    for (uint32_t j = 0; status == VEBS_OK && j < rig->example_count; j++) {
        status = vebs_blend_shapes(b0, (const vebs_mesh *const *)r->results, n, r->weights + (size_t)j * n, n, blend,
                                   nt, 24, VEBS_TYPE_FLOAT64);
        const double *s = rig->examples[j]->positions;
        for (size_t k = 0; status == VEBS_OK && k < 3 * (size_t)nt; k++)
            sum += (s[k] - blend[k]) * (s[k] - blend[k]);
    }
    vebs__free(rig->base.ctx, blend);
    *rms = sqrt(sum / ((double)rig->example_count * nt));
    return status;
}

/* A schedule value of round k of `rounds`, from `start` (first round) to `end` (last round):
 * geometric, start (end / start)^(k / (rounds - 1)), so that every round divides it by the same
 * factor; linear when either value is 0 (eta may be). */
static double schedule(double start, double end, int32_t k, int32_t rounds)
{
    if (rounds <= 1 || k == 0)
        return start;
    if (k == rounds - 1)
        return end;
    double f = (double)k / (double)(rounds - 1);
    return start > 0 && end > 0 ? start * pow(end / start, f) : start + (end - start) * f;
}

static int32_t run_state_alloc(const vebs_rig *rig, run_state *r)
{
    vebs_context *ctx = rig->base.ctx;
    const vebs_solver *solver = rig->solver;
    size_t n = rig->shape_count, m = rig->example_count;
    size_t ns = vebs__solver_source(solver)->topo->vertex_count, nt = vebs__solver_target(solver)->topo->vertex_count;
    size_t triangles = vebs__solver_target(solver)->topo->triangle_count;
    memset(r, 0, sizeof *r);
    r->results = vebs__calloc(ctx, n, sizeof *r->results);
    r->weights = vebs__malloc_array(ctx, m * n, sizeof *r->weights);
    r->source = vebs__malloc_array(ctx, REBUILD_CHUNK * 3 * ns, sizeof *r->source);
    r->out = vebs__malloc_array(ctx, REBUILD_CHUNK * 3 * nt, sizeof *r->out);
    r->gradients = vebs__malloc_array(ctx, REBUILD_CHUNK * 9 * triangles, sizeof *r->gradients);
    r->is_transfer = vebs__calloc(ctx, n, 1);
    r->transfers = vebs__malloc_array(ctx, n * 3 * nt, sizeof *r->transfers);
    r->chunk = vebs__malloc_array(ctx, REBUILD_CHUNK, sizeof *r->chunk);
    if (edges_from_examples(rig))
        r->edge_offsets = vebs__malloc_array(ctx, REBUILD_CHUNK * 3 * (size_t)vebs__solver_system(solver)->edge_count,
                                             sizeof *r->edge_offsets);
    if (!r->results || !r->weights || !r->source || !r->out || !r->gradients || !r->is_transfer || !r->chunk ||
        !r->transfers || (edges_from_examples(rig) && !r->edge_offsets)) {
        run_state_free(rig, r);
        return vebs__out_of_memory("the rig's run buffers");
    }
    memcpy(r->weights, rig->initial_weights, m * n * sizeof *r->weights);
    return VEBS_OK;
}

VEBS_API int32_t vebs_rig_run(vebs_rig *rig)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rig);
    const vebs_solver *solver = rig->solver;
    if (vebs__solver_state(solver) == VEBS__SOLVER_NOT_ASSEMBLED)
        return vebs__fail(VEBS_ERROR_NOT_ASSEMBLED, "vebs_rig_run: the rig's solver is not assembled: call "
                                                    "vebs_solver_assemble first");
    if (vebs__solver_state(solver) == VEBS__SOLVER_STALE)
        return vebs__fail(VEBS_ERROR_STALE, "vebs_rig_run: the rig's solver changed since its last assembly: "
                                            "assemble it again");
    vebs_context *ctx = rig->base.ctx;
    int32_t rounds = rig->rounds;
    double steps = rounds + 1.0;
    run_state r;
    int32_t status = run_state_alloc(rig, &r);
    if (status == VEBS_OK)
        status = vebs__progress(ctx, VEBS_STAGE_RIG, 0);
    if (status == VEBS_OK)
        status = transfer_all(rig, &r);
    if (status >= 0)
        status = vebs__progress(ctx, VEBS_STAGE_RIG, 1 / steps);
    double change = 0, h = vebs__solver_mean_edge(solver);
    double vertices = (double)rig->shape_count * vebs__solver_target(solver)->topo->vertex_count;
    int32_t done = 0, converged = 0;
    for (; status >= 0 && done < rounds && !converged; done++) {
        double shape_change2 = 0, weight_change = 0;
        status = blendshape_step(rig, &r, schedule(rig->beta_start, rig->beta_end, done, rounds), &shape_change2);
        if (status >= 0)
            status = vebs__rig_weight_step(rig, (const vebs_mesh *const *)r.results,
                                           schedule(rig->eta_start, rig->eta_end, done, rounds), r.weights,
                                           &weight_change);
        if (status < 0)
            break;
        if (rig->weight_fit == VEBS_RIG_FIT_ANCHORED && done < rounds - 1)
            status = vebs__rig_anchor_weights(rig, (const vebs_mesh *const *)r.results, r.weights);
        if (status < 0)
            break;
        double shape_change = sqrt(shape_change2 / vertices) / h;
        change = shape_change > weight_change ? shape_change : weight_change;
        converged = rig->tolerance > 0 && change < rig->tolerance;
        status = vebs__progress(ctx, VEBS_STAGE_RIG, (done + 2) / steps);
    }
    double rms = 0;
    if (status >= 0)
        status = residual_rms(rig, &r, &rms);
    if (status < 0) {
        run_state_free(rig, &r);
        return status;
    }
    /* Commit. */
    release_meshes((const vebs_mesh **)rig->results, rig->results ? rig->shape_count : 0, ctx);
    vebs__free(ctx, rig->weights);
    rig->results = r.results;
    rig->weights = r.weights;
    r.results = NULL;
    r.weights = NULL;
    run_state_free(rig, &r);
    rig->rounds_run = done;
    rig->change = change;
    rig->residual_rms = rms;
    if (rig->tolerance > 0 && !converged && rounds > 0)
        return vebs__fail(VEBS_WARNING_NOT_CONVERGED,
                          "vebs_rig_run: the change of the last of %d rounds is %g, above the tolerance %g", rounds,
                          change, rig->tolerance);
    return VEBS_OK;
}

/* ---- Results --------------------------------------------------------------------------------- */

VEBS_API int32_t vebs_rig_copy_shape(const vebs_rig *rig, uint32_t shape, void *out, uint32_t capacity,
                                     uint32_t stride, int32_t type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rig);
    if (rig->results == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_rig_copy_shape: no results yet: call vebs_rig_run first");
    if (shape >= rig->shape_count)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vebs_rig_copy_shape: shape %u, but the rig has %u shapes", shape,
                          rig->shape_count);
    return vebs__copy_positions_out(rig->results[shape]->positions, vebs__solver_target(rig->solver)->topo->vertex_count,
                                    out, capacity, stride, type, __func__);
}

VEBS_API int32_t vebs_rig_copy_weights(const vebs_rig *rig, double *out, uint64_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rig);
    VEBS__CHECK_NULL(out);
    if (rig->weights == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_rig_copy_weights: no results yet: call vebs_rig_run first");
    uint64_t count = (uint64_t)rig->example_count * rig->shape_count;
    if (capacity < count)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "vebs_rig_copy_weights: %u examples of %u weights need %llu "
                          "doubles, but the capacity is %llu", rig->example_count, rig->shape_count,
                          (unsigned long long)count, (unsigned long long)capacity);
    memcpy(out, rig->weights, count * sizeof *out);
    return VEBS_OK;
}
