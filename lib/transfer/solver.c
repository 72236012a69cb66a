/* The transfer solver handle: what is fixed at creation (rest frames, gradient operators, the
 * correspondence grouped by target triangle), the settings and their stale tracking, assembly, and
 * the solves (one shape, a batch of shapes as one multi-right-hand-side solve, or given per-triangle
 * gradients). The energy and its normal equations are in assembly.c and docs/energy.md. */
#include "transfer/solver.h"
#include "transfer/onesided.h"

#include "base/parallel.h"
#include "base/params.h"
#include "geometry/gradients.h"
#include "geometry/incidence.h"
#include "vedges/vedges.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

/* Shapes per multi-right-hand-side solve in a batch: 3 columns each. Beyond this the supernodal
 * BLAS-3 kernels gain little and the dense blocks only cost memory. */
#define BATCH_CHUNK 32
#define PARAMETER_MAX 1e9

static void unprepare(vebs_solver *s);
static void drop_cache(const vebs_solver *s);

static void solver_free(vebs_solver *s)
{
    vebs_context *ctx = s->base.ctx;
    drop_cache(s);
    vebs__system_free(ctx, s->system);
    vebs__system_free(ctx, s->plain_system);
    vebs__free(ctx, s->pins);
    vebs__free(ctx, s->vedges);
    unprepare(s);
    vebs__free(ctx, s->rest_points);
    vebs_corr_destroy(s->corr);
    vebs_mesh_destroy(s->source);
    vebs_mesh_destroy(s->target);
    vebs_mesh_destroy(s->rest_target);
    vebs__free(ctx, s);
    vebs__context_release(ctx);
}

static int same_mesh(const vebs_mesh *a, const vebs_mesh *b)
{
    return a == b || (vebs__same_topology(a, b) &&
                      memcmp(a->positions, b->positions, 3 * (size_t)a->topo->vertex_count * sizeof(double)) == 0);
}

/* Groups the correspondence's pairs by target triangle, keeping the valid ones (neither rest triangle
 * degenerate); k_t is their count, and a triangle with none is left out of the transfer term. */
static int32_t group_pairs(vebs_solver *s, const uint8_t *target_degenerate)
{
    vebs_context *ctx = s->base.ctx;
    const vebs_corr *corr = s->corr;
    uint32_t m = s->target->topo->triangle_count;
    s->pair_start = vebs__calloc(ctx, (size_t)m + 1, sizeof *s->pair_start);
    s->pair_source = vebs__malloc_array(ctx, corr->pair_count, sizeof *s->pair_source);
    s->target_weight = vebs__malloc_array(ctx, m, sizeof *s->target_weight);
    if (!s->pair_start || !s->pair_source || !s->target_weight)
        return vebs__out_of_memory("the correspondence by target triangle");
    for (int pass = 0; pass < 2; pass++) {
        for (uint32_t i = 0; i < corr->pair_count; i++) {
            uint32_t src = corr->pairs[2 * (size_t)i], t = corr->pairs[2 * (size_t)i + 1];
            if (target_degenerate[t] || (src != VEBS__CORR_IDENTITY_SOURCE && s->source_degenerate[src]))
                continue;
            if (pass == 0)
                s->pair_start[t + 1]++;
            else
                s->pair_source[s->pair_start[t]++] = src;
        }
        if (pass == 0)
            for (uint32_t t = 0; t < m; t++)
                s->pair_start[t + 1] += s->pair_start[t];
    }
    for (uint32_t t = m; t > 0; t--)
        s->pair_start[t] = s->pair_start[t - 1];
    s->pair_start[0] = 0;
    s->excluded_count = 0;
    for (uint32_t t = 0; t < m; t++) {
        s->target_weight[t] = s->pair_start[t + 1] - s->pair_start[t];
        s->excluded_count += s->target_weight[t] == 0;
    }
    return VEBS_OK;
}

/* W = V_s^-1 Q_t^T for every valid pair: the transfer term's share of corner i of target triangle t
 * for coordinate c is q_i . S[c,:] = sum_k V'[c][k] W[k][i] (S = V' V_s^-1), so a solve needs only
 * the deformed source frame V' per pair. For an identity pair (S = I) W = Q_t^T. */
static int32_t pair_operators(vebs_solver *s)
{
    uint32_t m = s->target->topo->triangle_count, count = s->pair_start[m];
    s->pair_operator = vebs__malloc_array(s->base.ctx, 9 * (size_t)(count ? count : 1), sizeof *s->pair_operator);
    if (s->pair_operator == NULL)
        return vebs__out_of_memory("the pair operators");
    for (uint32_t t = 0; t < m; t++) {
        const double *q = s->target_operator + 9 * (size_t)t;
        for (uint32_t p = s->pair_start[t]; p < s->pair_start[t + 1]; p++) {
            uint32_t src = s->pair_source[p];
            const double *inv = src == VEBS__CORR_IDENTITY_SOURCE ? NULL : s->source_inverse + 9 * (size_t)src;
            double *w = s->pair_operator + 9 * (size_t)p;
            for (int k = 0; k < 3; k++)
                for (int i = 0; i < 3; i++)
                    w[3 * k + i] = inv ? inv[3 * k] * q[3 * i] + inv[3 * k + 1] * q[3 * i + 1] + inv[3 * k + 2] * q[3 * i + 2]
                                       : q[3 * i + k];
        }
    }
    return VEBS_OK;
}

/* Everything that depends on the rest meshes and the correspondence alone. */
static int32_t prepare(vebs_solver *s)
{
    vebs_context *ctx = s->base.ctx;
    const vebs__topology *st = s->source->topo, *tt = s->target->topo;
    s->source_inverse = vebs__malloc_array(ctx, 9 * (size_t)st->triangle_count, sizeof(double));
    s->source_fourth = vebs__malloc_array(ctx, 3 * (size_t)st->triangle_count, sizeof(double));
    s->source_degenerate = vebs__malloc_array(ctx, st->triangle_count, 1);
    s->target_operator = vebs__malloc_array(ctx, 9 * (size_t)tt->triangle_count, sizeof(double));
    uint8_t *target_degenerate = vebs__malloc_array(ctx, tt->triangle_count, 1);
    if (!s->source_inverse || !s->source_fourth || !s->source_degenerate || !s->target_operator ||
        !target_degenerate) {
        vebs__free(ctx, target_degenerate);
        return vebs__out_of_memory("the rest frames");
    }
    vebs__rest_inverse_frames(s->source->positions, st->triangles, st->triangle_count, s->source_inverse,
                              s->source_degenerate);
    for (uint32_t t = 0; t < st->triangle_count; t++) {
        double frame[9];
        vebs__frame(s->source->positions, st->triangles + 3 * (size_t)t, frame);
        for (int r = 0; r < 3; r++)
            s->source_fourth[3 * (size_t)t + r] = frame[3 * r + 2];
    }
    /* The target's inverse frames go through target_operator and become q1, q2, q3 in place. */
    vebs__rest_inverse_frames(s->target->positions, tt->triangles, tt->triangle_count, s->target_operator,
                              target_degenerate);
    for (uint32_t t = 0; t < tt->triangle_count; t++) {
        double inverse[9];
        memcpy(inverse, s->target_operator + 9 * (size_t)t, sizeof inverse);
        vebs__gradient_operator(inverse, s->target_operator + 9 * (size_t)t);
    }
    int32_t status = group_pairs(s, target_degenerate);
    vebs__free(ctx, target_degenerate);
    if (status == VEBS_OK)
        status = pair_operators(s);
    if (status != VEBS_OK)
        return status;
    return vebs__vertex_corners(ctx, tt->triangles, tt->triangle_count, tt->vertex_count, &s->corner_start,
                                &s->corners);
}

/* Frees what prepare() made, so that it can run again on another working frame. */
static void unprepare(vebs_solver *s)
{
    vebs_context *ctx = s->base.ctx;
    vebs__free(ctx, s->source_inverse);
    vebs__free(ctx, s->source_fourth);
    vebs__free(ctx, s->source_degenerate);
    vebs__free(ctx, s->target_operator);
    vebs__free(ctx, s->target_weight);
    vebs__free(ctx, s->pair_start);
    vebs__free(ctx, s->pair_source);
    vebs__free(ctx, s->pair_operator);
    vebs__free(ctx, s->corner_start);
    vebs__free(ctx, s->corners);
    s->source_inverse = s->source_fourth = s->target_operator = s->target_weight = s->pair_operator = NULL;
    s->source_degenerate = NULL;
    s->pair_start = s->pair_source = s->corner_start = s->corners = NULL;
}

/* The alignment (docs/energy.md, "Units and pose"): the similarity T = (s, R, t) that maps the
 * corresponding source points p_v onto the host's target vertices x_v best in the weighted least
 * squares sense (every target vertex weighs 1). The transfer is solved on the working target
 * T^-1(x): there the source's deformation gradients, its displacements (the anchor, the pins'
 * defaults, the virtual-edge targets of every mode) and the mean edge h are all in the source's frame
 * and units, so nothing else needs converting; a result y comes back as T(y) = s R y + t. For a
 * moved, turned and scaled copy T'(x) of a target the estimate is T' T and the working target is the
 * same, so the results are the unmoved ones mapped by T' (up to rounding). */
/* VEBS_ALIGN_AUTO's dead zone: a different person of the template's model gives an estimate near,
 * not at, the identity (thin_cheek_a: scale 0.996, 2 degrees), and solving in that frame changes
 * near-contacts of the mouth for no gain. The estimate is applied only when it is clearly away from
 * the identity: |s - 1| > ALIGN_SCALE_OFF, a rotation angle above ALIGN_ANGLE_OFF degrees, or the
 * centroid c of the corresponding source points moved by |s R c + t - c| > ALIGN_SHIFT_OFF times the
 * target's bounding-box diagonal. */
#define ALIGN_SCALE_OFF 0.05
#define ALIGN_ANGLE_OFF 5.0
#define ALIGN_SHIFT_OFF 0.05

static int alignment_is_clear(const vebs__similarity *T, const double *points, uint32_t n, double diagonal)
{
    double c[3] = {0, 0, 0}, moved[3], shift = 0;
    for (uint32_t v = 0; v < n; v++)
        for (int k = 0; k < 3; k++)
            c[k] += points[3 * (size_t)v + k] / n;
    vebs__similarity_apply(T, c, moved);
    for (int k = 0; k < 3; k++)
        shift += (moved[k] - c[k]) * (moved[k] - c[k]);
    return fabs(T->scale - 1) > ALIGN_SCALE_OFF || vebs__similarity_angle(T) > ALIGN_ANGLE_OFF ||
           sqrt(shift) > ALIGN_SHIFT_OFF * diagonal;
}

static int32_t estimate_alignment(vebs_solver *s)
{
    vebs_context *ctx = s->base.ctx;
    uint32_t n = s->rest_target->topo->vertex_count;
    s->rest_points = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *s->rest_points);
    if (s->rest_points == NULL)
        return vebs__out_of_memory("the corresponding source points");
    for (uint32_t v = 0; v < n; v++)
        vebs__corr_point(s->corr, s->source->positions, v, s->rest_points + 3 * (size_t)v);
    s->estimate_status = vebs__similarity_estimate(s->rest_points, s->rest_target->positions, NULL, n,
                                                   "aligning the target to the source", &s->estimate);
    /* Points that coincide with their partners need no alignment, even when no similarity follows
     * from them (all on one line): the identity, exactly. */
    if (s->estimate_status != VEBS_OK &&
        memcmp(s->rest_points, s->rest_target->positions, 3 * (size_t)n * sizeof(double)) == 0)
        s->estimate_status = VEBS_OK;
    if (s->estimate_status != VEBS_OK) {
        snprintf(s->estimate_message, sizeof s->estimate_message, "%s", vebs_last_error_message());
        vebs__similarity_identity(&s->estimate);
        vebs__clear_error();
    }
    /* A target already in the source's frame (the estimate is the identity up to rounding) is solved
     * as given, so that its results are bit for bit those of VEBS_ALIGN_NONE. */
    const vebs_mesh *t = s->rest_target;
    double size = 0, off = fabs(s->estimate.scale - 1);
    for (int c = 0; c < 3; c++)
        size += (t->bounds_max[c] - t->bounds_min[c]) * (t->bounds_max[c] - t->bounds_min[c]);
    size = sqrt(size) > 0 ? sqrt(size) : 1;
    for (int c = 0; c < 3; c++)
        off = fmax(off, fabs(s->estimate.translation[c]) / size);
    for (int i = 0; i < 9; i++)
        off = fmax(off, fabs(s->estimate.rotation[i] - (i % 4 == 0)));
    if (off < 1e-12)
        vebs__similarity_identity(&s->estimate);
    s->estimate_clear = alignment_is_clear(&s->estimate, s->rest_points, n, size);
    return VEBS_OK;
}

/* Makes the working target for the current VEBS_SOLVER_ALIGN and everything prepared on it. */
static int32_t set_frame(vebs_solver *s)
{
    vebs_context *ctx = s->base.ctx;
    if (s->align == VEBS_ALIGN_ALWAYS || (s->align == VEBS_ALIGN_AUTO && s->estimate_clear))
        s->frame = s->estimate;
    else
        vebs__similarity_identity(&s->frame);
    uint32_t n = s->rest_target->topo->vertex_count;
    double *working = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *working);
    if (working == NULL)
        return vebs__out_of_memory("the target in the source's frame");
    for (uint32_t v = 0; v < n; v++)
        vebs__similarity_unapply(&s->frame, s->rest_target->positions + 3 * (size_t)v, working + 3 * (size_t)v);
    vebs_mesh *mesh = NULL;
    int32_t status = vebs__mesh_with_positions(s->rest_target, working, &mesh);
    vebs__free(ctx, working);
    if (status != VEBS_OK)
        return status;
    vebs_mesh_destroy(s->target);
    s->target = mesh;
    s->mean_edge = mesh->mean_edge_length;
    unprepare(s);
    return prepare(s);
}

VEBS_API int32_t vebs_solver_create(vebs_context *ctx, const vebs_mesh *source_rest, const vebs_mesh *target_rest,
                                    const vebs_corr *corr, vebs_solver **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(source_rest);
    VEBS__CHECK_NULL(target_rest);
    VEBS__CHECK_NULL(corr);
    ctx = vebs__context_or_default(ctx);
    if (!same_mesh(corr->source, source_rest) || !same_mesh(corr->target, target_rest))
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_solver_create: the correspondence was made from other "
                                               "meshes than this source and target rest");
    if (!(target_rest->mean_edge_length > 0))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_solver_create: the target rest mesh has zero mean edge length");
    vebs_solver *s = vebs__calloc(ctx, 1, sizeof *s);
    if (s == NULL)
        return vebs__out_of_memory("a solver");
    vebs__object_init(&s->base, ctx);
    vebs__object_retain(&source_rest->base);
    vebs__object_retain(&target_rest->base);
    vebs__object_retain(&corr->base);
    s->source = (vebs_mesh *)source_rest;
    s->rest_target = (vebs_mesh *)target_rest;
    s->corr = (vebs_corr *)corr;
    s->alpha = 1;
    s->eps = 1e-3;
    s->mode = VEBS_VE_MODE_CLOSING_RELATIVE;
    s->ve_floor = 0.8;
    s->align = VEBS_ALIGN_AUTO;
    s->state = VEBS__SOLVER_NOT_ASSEMBLED;
    int32_t status = estimate_alignment(s);
    if (status == VEBS_OK)
        status = set_frame(s);
    if (status != VEBS_OK) {
        solver_free(s);
        return status;
    }
    *out = s;
    return VEBS_OK;
}

VEBS_API void vebs_solver_destroy(vebs_solver *solver)
{
    if (solver && vebs__object_release(&solver->base))
        solver_free(solver);
}

/* ---- Settings -------------------------------------------------------------------------------- */

static void mark_stale(vebs_solver *s)
{
    if (s->state == VEBS__SOLVER_ASSEMBLED)
        s->state = VEBS__SOLVER_STALE;
}

/* alpha and eps enter the matrix, so a change makes an assembled solver stale; the mode and the floor
 * enter only the solves (ONE_SIDED also needs the plain system: vebs_solver_set_i32). */
static const vebs__param PARAMS[] = {
    {VEBS_SOLVER_ALPHA, VEBS__PARAM_F64, "VEBS_SOLVER_ALPHA", 0, PARAMETER_MAX, offsetof(vebs_solver, alpha), 1, NULL},
    {VEBS_SOLVER_EPS, VEBS__PARAM_F64, "VEBS_SOLVER_EPS", 0, PARAMETER_MAX, offsetof(vebs_solver, eps), 1, NULL},
    {VEBS_SOLVER_VE_MODE, VEBS__PARAM_I32, "VEBS_SOLVER_VE_MODE", VEBS_VE_MODE_GRADIENT, VEBS_VE_MODE_ONE_SIDED,
     offsetof(vebs_solver, mode), 0,
     "must be VEBS_VE_MODE_GRADIENT (1), _SOURCE_RELATIVE (2), _CLOSING_RELATIVE (3) or _ONE_SIDED (4)"},
    {VEBS_SOLVER_ALIGN, VEBS__PARAM_I32, "VEBS_SOLVER_ALIGN", VEBS_ALIGN_NONE, VEBS_ALIGN_ALWAYS,
     offsetof(vebs_solver, align), 1, "must be VEBS_ALIGN_NONE (0), VEBS_ALIGN_AUTO (1) or VEBS_ALIGN_ALWAYS (2)"},
    {VEBS_SOLVER_VE_FLOOR, VEBS__PARAM_F64, "VEBS_SOLVER_VE_FLOOR", 0, 1, offsetof(vebs_solver, ve_floor), 0, NULL},
};
static const vebs__param_table TABLE = VEBS__PARAM_TABLE("vebs_solver", "solver", PARAMS, VEBS__PARAM_F64);

VEBS_API int32_t vebs_solver_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    return vebs__param_bounds(&TABLE, key, min_value, max_value);
}

VEBS_API int32_t vebs_solver_set_f64(vebs_solver *solver, int32_t key, double value)
{
    int stale = 0;
    int32_t status = vebs__param_set_f64(&TABLE, solver, key, value, &stale);
    if (stale)
        mark_stale(solver);
    return status;
}

/* True when the solves need the plain system (ONE_SIDED with virtual edges in the system). */
static int needs_plain(const vebs_solver *s, const vebs__system *sys)
{
    return s->mode == VEBS_VE_MODE_ONE_SIDED && sys && sys->edge_count > 0;
}

VEBS_API int32_t vebs_solver_set_i32(vebs_solver *solver, int32_t key, int32_t value)
{
    int changed = 0;
    int32_t status = vebs__param_set_i32(&TABLE, solver, key, value, &changed);
    if (status != VEBS_OK)
        return status;
    if (!changed) {
        /* The mode: ONE_SIDED needs the plain system, which an assembly in another mode did not make. */
        if (needs_plain(solver, solver->system) && solver->plain_system == NULL)
            mark_stale(solver);
        return status;
    }
    /* Only the alignment marks stale: the working target changes, and with it the whole matrix. */
    status = set_frame(solver);
    solver->state = VEBS__SOLVER_NOT_ASSEMBLED;
    drop_cache(solver);
    vebs__system_free(solver->base.ctx, solver->system);
    vebs__system_free(solver->base.ctx, solver->plain_system);
    solver->system = NULL;
    solver->plain_system = NULL;
    return status;
}

/* The solver's real queries: the similarity estimated at creation. */
static int solver_query_f64(const void *object, int32_t key, double *value)
{
    const vebs__similarity *T = &((const vebs_solver *)object)->estimate;
    switch (key) {
    case VEBS_SOLVER_ALIGN_SCALE: *value = T->scale; return 1;
    case VEBS_SOLVER_ALIGN_ANGLE: *value = vebs__similarity_angle(T); return 1;
    case VEBS_SOLVER_ALIGN_TX: *value = T->translation[0]; return 1;
    case VEBS_SOLVER_ALIGN_TY: *value = T->translation[1]; return 1;
    case VEBS_SOLVER_ALIGN_TZ: *value = T->translation[2]; return 1;
    default: return 0;
    }
}

VEBS_API int32_t vebs_solver_get_f64(const vebs_solver *solver, int32_t key, double *value)
{
    return vebs__param_get_f64(&TABLE, solver, key, value, solver_query_f64);
}

/* The solver's integer queries: whether its system is assembled, whether it works in the aligned
 * frame. */
static int solver_query_i32(const void *object, int32_t key, int32_t *value)
{
    const vebs_solver *solver = object;
    if (key == VEBS_SOLVER_ALIGNED)
        *value = solver->align == VEBS_ALIGN_ALWAYS || (solver->align == VEBS_ALIGN_AUTO && solver->estimate_clear);
    else if (key == VEBS_SOLVER_ASSEMBLED)
        *value = solver->state == VEBS__SOLVER_ASSEMBLED;
    else
        return 0;
    return 1;
}

VEBS_API int32_t vebs_solver_get_i32(const vebs_solver *solver, int32_t key, int32_t *value)
{
    return vebs__param_get_i32(&TABLE, solver, key, value, solver_query_i32);
}

VEBS_API int32_t vebs_solver_get_i64(const vebs_solver *solver, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    VEBS__CHECK_NULL(value);
    const vebs__system *sys = solver->system;
    switch (key) {
    case VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT: *value = solver->excluded_count; return VEBS_OK;
    case VEBS_SOLVER_VEDGE_COUNT: *value = sys ? sys->edge_count : solver->vedge_count; return VEBS_OK;
    case VEBS_SOLVER_UNKNOWN_COUNT: *value = sys ? sys->unknown_count : 0; return VEBS_OK;
    case VEBS_SOLVER_NONZERO_COUNT:
        *value = sys && sys->factor ? vebs__cholmod_nonzeros(sys->factor) : 0;
        return VEBS_OK;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_solver_get_i64: no query with key %d", key);
    }
}

VEBS_API int32_t vebs_solver_copy_alignment(const vebs_solver *solver, double *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, 13, "values (scale, rotation, translation)");
    if (status != VEBS_OK)
        return status;
    out[0] = solver->estimate.scale;
    memcpy(out + 1, solver->estimate.rotation, 9 * sizeof *out);
    memcpy(out + 10, solver->estimate.translation, 3 * sizeof *out);
    if (solver->estimate_status != VEBS_OK)
        return vebs__fail(solver->estimate_status, "%s", solver->estimate_message);
    return VEBS_OK;
}

VEBS_API int32_t vebs_solver_copy_working_target(const vebs_solver *solver, void *out, uint32_t capacity,
                                                 uint32_t stride, int32_t type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    VEBS__CHECK_NULL(out);
    return vebs__copy_positions_out(solver->target->positions, solver->target->topo->vertex_count, out, capacity,
                                    stride, type, __func__);
}

VEBS_API int32_t vebs_solver_copy_triangle_flags(const vebs_solver *solver, uint8_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    VEBS__CHECK_NULL(out);
    uint32_t m = solver->target->topo->triangle_count;
    if (capacity < m)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL,
                          "vebs_solver_copy_triangle_flags: the target's %u triangles do not fit in %u", m, capacity);
    for (uint32_t t = 0; t < m; t++)
        out[t] = solver->target_weight[t] == 0;
    return VEBS_OK;
}

VEBS_API int32_t vebs_solver_set_vedges(vebs_solver *solver, const vebs_vedges *ve)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    vebs_context *ctx = solver->base.ctx;
    uint32_t *pairs = NULL;
    uint32_t count = 0;
    if (ve) {
        const vebs_mesh *mesh = vebs__vedges_mesh(ve);
        if (!vebs__same_topology(mesh, solver->target))
            return vebs__fail(VEBS_ERROR_MISMATCH,
                              "vebs_solver_set_vedges: the virtual edges were made on a mesh of %u vertices and "
                              "%u triangles that does not share the target rest's topology",
                              mesh->topo->vertex_count, mesh->topo->triangle_count);
        int64_t edges = 0;
        int32_t status = vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edges);
        if (status != VEBS_OK)
            return status;
        count = (uint32_t)edges;
        pairs = vebs__malloc_array(ctx, 2 * (size_t)(count ? count : 1), sizeof *pairs);
        if (pairs == NULL)
            return vebs__out_of_memory("the solver's copy of the virtual edges");
        if (count && (status = vebs_vedges_copy_pairs(ve, pairs, count)) != VEBS_OK) {
            vebs__free(ctx, pairs);
            return status;
        }
    }
    vebs__free(ctx, solver->vedges);
    solver->vedges = pairs;
    solver->vedge_count = count;
    mark_stale(solver);
    return VEBS_OK;
}

VEBS_API int32_t vebs_solver_set_pins(vebs_solver *solver, const uint32_t *vertices, uint32_t count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    if (count > 0 && vertices == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_solver_set_pins: vertices is NULL but count is %u", count);
    vebs_context *ctx = solver->base.ctx;
    uint32_t n = solver->target->topo->vertex_count;
    if (count > n)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_solver_set_pins: %u pins but the target has %u vertices",
                          count, n);
    uint32_t *pins = vebs__malloc_array(ctx, count ? count : 1, sizeof *pins);
    uint32_t *seen = vebs__malloc_array(ctx, n, sizeof *seen);
    int32_t status = VEBS_OK;
    if (!pins || !seen)
        status = vebs__out_of_memory("the pins");
    for (uint32_t v = 0; status == VEBS_OK && v < n; v++)
        seen[v] = UINT32_MAX;
    for (uint32_t i = 0; status == VEBS_OK && i < count; i++) {
        uint32_t v = vertices[i];
        if (v >= n)
            status = vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "pin %u is vertex %u, but the target has %u vertices", i, v, n);
        else if (seen[v] != UINT32_MAX)
            status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vertex %u is pinned twice (pins %u and %u)", v, seen[v], i);
        else
            seen[v] = i, pins[i] = v;
    }
    vebs__free(ctx, seen);
    if (status != VEBS_OK) {
        vebs__free(ctx, pins);
        return status;
    }
    vebs__free(ctx, solver->pins);
    solver->pins = pins;
    solver->pin_count = count;
    mark_stale(solver);
    return VEBS_OK;
}

VEBS_API int32_t vebs_solver_assemble(vebs_solver *solver)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    /* With every triangle left out the transfer term is empty and a solve would only copy the source
     * displacements through the anchor: refused rather than returned as a result with a warning. */
    if (solver->excluded_count == solver->target->topo->triangle_count)
        return vebs__fail(VEBS_ERROR_EMPTY,
                          "all %u target triangles have a degenerate rest frame (or only degenerate source "
                          "partners): nothing is left to transfer",
                          solver->excluded_count);
    if (solver->align != VEBS_ALIGN_NONE && solver->estimate_status != VEBS_OK)
        return vebs__fail(solver->estimate_status, "%s (or set VEBS_SOLVER_ALIGN to VEBS_ALIGN_NONE)",
                          solver->estimate_message);
    vebs__system *sys = NULL, *plain = NULL;
    int32_t status = vebs__assemble(solver, &sys);
    if (status == VEBS_OK && needs_plain(solver, sys))
        status = vebs__onesided_plain_system(solver, &plain);
    if (status != VEBS_OK) {
        vebs__system_free(solver->base.ctx, sys);
        return status;
    }
    drop_cache(solver);
    vebs__system_free(solver->base.ctx, solver->system);
    vebs__system_free(solver->base.ctx, solver->plain_system);
    solver->system = sys;
    solver->plain_system = plain;
    solver->state = VEBS__SOLVER_ASSEMBLED;
    if (solver->excluded_count > 0)
        return vebs__fail(VEBS_WARNING_DEGENERATE,
                          "%u target triangles have a degenerate rest frame (or only degenerate source "
                          "partners) and were left out of the transfer term (vebs_solver_copy_triangle_flags)",
                          solver->excluded_count);
    return VEBS_OK;
}

/* ---- Solves ---------------------------------------------------------------------------------- */

typedef struct {
    uint32_t shape_count;
    const double *gradients;          /* NULL, or 9 per target triangle per shape */
    const double *edge_offsets;       /* NULL, or g_e - e0: 3 per system edge per shape */
    const unsigned char *source;
    uint64_t source_shape_stride;
    uint32_t source_stride;
    int32_t source_type;
    const double *pins;               /* NULL, or 3 per pin per shape */
    unsigned char *out;
    uint64_t out_shape_stride;
    uint32_t out_stride;
    int32_t out_type;
    int report_progress;
} solve_request;

static int32_t check_request(const vebs_solver *s, const solve_request *r, uint32_t source_count,
                             uint32_t out_capacity, uint32_t gradient_triangles)
{
    if (s->state == VEBS__SOLVER_NOT_ASSEMBLED)
        return vebs__fail(VEBS_ERROR_NOT_ASSEMBLED, "the solver is not assembled: call vebs_solver_assemble first");
    if (s->state == VEBS__SOLVER_STALE)
        return vebs__fail(VEBS_ERROR_STALE, "alpha, eps, the virtual edges or the pins changed, or the mode "
                                            "became ONE_SIDED, since the last vebs_solver_assemble: assemble "
                                            "again");
    uint32_t ns = s->source->topo->vertex_count, nt = s->target->topo->vertex_count;
    int32_t status = vebs__check_positions(r->source, source_count, r->source_stride, r->source_type,
                                           "source positions");
    if (status == VEBS_OK)
        status = vebs__check_positions(r->out, out_capacity, r->out_stride, r->out_type, "output positions");
    if (status != VEBS_OK)
        return status;
    if (r->source == NULL || r->out == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "source and output positions must not be NULL");
    if (source_count != ns)
        return vebs__fail(VEBS_ERROR_MISMATCH, "%u source positions given, but the source rest has %u vertices",
                          source_count, ns);
    if (out_capacity < nt)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "the output holds %u vertices, the target has %u",
                          out_capacity, nt);
    if (r->gradients && gradient_triangles != s->target->topo->triangle_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "gradients for %u triangles given, but the target has %u",
                          gradient_triangles, s->target->topo->triangle_count);
    uint64_t element = r->out_type == VEBS_TYPE_FLOAT32 ? 4 : 8;
    if (r->shape_count > 1 && r->out_shape_stride < (uint64_t)(nt - 1) * r->out_stride + 3 * element)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "the output shape stride %llu bytes is smaller than one shape's %u vertices",
                          (unsigned long long)r->out_shape_stride, nt);
    return VEBS_OK;
}

/* One worker's buffers for one shape at a time (and its right-hand sides' lanes). */
typedef struct {
    double *source;       /* the shape's source positions (ns * 3) */
    double *displacement; /* the same minus the source rest */
    double *gradients;    /* given gradients turned into the working frame (9 per target triangle), or NULL */
    double *result;       /* one shape's target positions (nt * 3) */
    vebs__rhs_scratch rhs;
} shape_buffers;

/* One chunk's buffers. */
typedef struct {
    int32_t *status;    /* per shape of the chunk: its loading's (then its storing's) status */
    double *b;          /* right-hand sides: unknowns x 3 columns per shape of the chunk */
    double *pins;       /* pin values of the chunk's shapes (3 per pin per shape) */
    double *floors;     /* ONE_SIDED: the floors of the chunk's shapes (edge_count each), else NULL */
} chunk_slot;

/* What a call's buffers are sized for (compared whole: zeroed before it is filled). */
typedef struct {
    const vebs__system *system; /* the system they serve (the cache is dropped before a system is freed) */
    uint32_t chunk, slots, workers;
    int32_t floors, gradient_mode, turned_gradients;
} buffers_key;

/* Per-call buffers: nothing is shared between calls, so calls may run at once on one solver. Two
 * chunk slots when there is more than one chunk: the next chunk is built in one while the other's is
 * solved. */
typedef struct {
    buffers_key key;      /* key.workers: shapes built at once, one per worker (1: one shape at a time, on
                           * all threads); key.slots: the chunk slots in use */
    shape_buffers *shape; /* one per worker */
    chunk_slot slot[2];
    uint32_t *position; /* per unknown: its row in the factor's permuted order (P^T), where its right-hand
                         * side is written and its solution read, so CHOLMOD permutes nothing */
    vebs__cholmod_work *work;
} solve_buffers;

/* The system whose right-hand sides are built and solved first: the plain one under ONE_SIDED (its
 * solutions are then corrected against the full system), else the full one. */
static const vebs__system *first_system(const vebs_solver *s)
{
    return needs_plain(s, s->system) ? s->plain_system : s->system;
}

static void free_buffers(const vebs_solver *s, solve_buffers *w)
{
    for (uint32_t k = 0; w->shape && k < w->key.workers; k++) {
        vebs__free(s->base.ctx, w->shape[k].source);
        vebs__free(s->base.ctx, w->shape[k].displacement);
        vebs__free(s->base.ctx, w->shape[k].gradients);
        vebs__free(s->base.ctx, w->shape[k].result);
        vebs__rhs_scratch_free(s, &w->shape[k].rhs);
    }
    vebs__free(s->base.ctx, w->shape);
    for (uint32_t k = 0; k < 2; k++) {
        vebs__free(s->base.ctx, w->slot[k].status);
        vebs__free(s->base.ctx, w->slot[k].b);
        vebs__free(s->base.ctx, w->slot[k].pins);
        vebs__free(s->base.ctx, w->slot[k].floors);
    }
    vebs__free(s->base.ctx, w->position);
    vebs__cholmod_work_destroy(w->work);
    memset(w, 0, sizeof *w);
}

/* A set of buffers and its handle (NULL: nothing). */
static void discard_buffers(const vebs_solver *s, solve_buffers *w)
{
    if (w == NULL)
        return;
    free_buffers(s, w);
    vebs__free(s->base.ctx, w);
}

static int frame_turns(const vebs_solver *s)
{
    const double *R = s->frame.rotation;
    return !(R[0] == 1 && R[4] == 1 && R[8] == 1 && R[1] == 0 && R[2] == 0 && R[3] == 0 && R[5] == 0 && R[6] == 0 &&
             R[7] == 0);
}

static buffers_key buffers_for(const vebs_solver *s, const solve_request *r, uint32_t chunk)
{
    buffers_key key;
    memset(&key, 0, sizeof key);
    key.system = first_system(s);
    key.chunk = chunk;
    key.slots = r->shape_count > chunk ? 2 : 1;
    key.workers = vebs__parallel_workers(s->base.ctx, chunk, 1);
    key.floors = needs_plain(s, s->system);
    key.gradient_mode = s->mode == VEBS_VE_MODE_GRADIENT && key.system->edge_count > 0;
    key.turned_gradients = r->gradients && frame_turns(s);
    return key;
}

static int32_t alloc_buffers(const vebs_solver *s, const solve_request *r, uint32_t chunk, solve_buffers *w)
{
    const vebs__system *sys = first_system(s);
    vebs_context *ctx = s->base.ctx;
    memset(w, 0, sizeof *w);
    w->key = buffers_for(s, r, chunk);
    size_t columns = 3 * (size_t)chunk, ns3 = 3 * (size_t)s->source->topo->vertex_count;
    w->shape = vebs__calloc(ctx, w->key.workers, sizeof *w->shape);
    w->position = vebs__malloc_array(ctx, sys->unknown_count ? sys->unknown_count : 1, sizeof *w->position);
    int32_t status = VEBS_OK;
    if (!w->shape || !w->position)
        status = vebs__out_of_memory("a solve's buffers");
    for (uint32_t k = 0; status == VEBS_OK && k < w->key.slots; k++) {
        chunk_slot *c = &w->slot[k];
        c->status = vebs__malloc_array(ctx, chunk, sizeof *c->status);
        c->b = vebs__malloc_array(ctx, columns * (sys->unknown_count ? sys->unknown_count : 1), sizeof(double));
        c->pins = vebs__malloc_array(ctx, columns * (s->pin_count ? s->pin_count : 1), sizeof(double));
        if (w->key.floors)
            c->floors = vebs__malloc_array(ctx, (size_t)chunk * s->system->edge_count, sizeof *c->floors);
        if (!c->status || !c->b || !c->pins || (w->key.floors && !c->floors))
            status = vebs__out_of_memory("a solve's buffers");
    }
    int turned_gradients = w->key.turned_gradients;
    for (uint32_t k = 0; status == VEBS_OK && k < w->key.workers; k++) {
        w->shape[k].source = vebs__malloc_array(ctx, ns3, sizeof(double));
        w->shape[k].displacement = vebs__malloc_array(ctx, ns3, sizeof(double));
        w->shape[k].result = vebs__malloc_array(ctx, 3 * (size_t)s->target->topo->vertex_count, sizeof(double));
        if (turned_gradients)
            w->shape[k].gradients = vebs__malloc_array(ctx, 9 * (size_t)s->target->topo->triangle_count, sizeof(double));
        if (!w->shape[k].source || !w->shape[k].displacement || !w->shape[k].result || (turned_gradients && !w->shape[k].gradients))
            status = vebs__out_of_memory("a solve's buffers");
        else
            status = vebs__rhs_scratch_alloc(s, sys, chunk == 1, &w->shape[k].rhs);
    }
    if (status == VEBS_OK && sys->factor) {
        const int32_t *perm = vebs__cholmod_permutation(sys->factor);
        for (uint32_t i = 0; i < sys->unknown_count; i++)
            w->position[perm[i]] = i;
    } else if (status == VEBS_OK) {
        for (uint32_t i = 0; i < sys->unknown_count; i++)
            w->position[i] = i;
    }
    if (status == VEBS_OK && sys->factor)
        status = vebs__cholmod_work_create(sys->factor, &w->work);
    if (status != VEBS_OK)
        free_buffers(s, w);
    return status;
}

/* A call's buffers: the solver's cached set when it was made for the same sizes (the last call's,
 * kept so that a call neither allocates nor faults in fresh pages: on ICT they are 20 MB a chunk
 * slot), else new ones. The cache holds one set for one shape and one for more, so that single and
 * batch solves in turn keep theirs; a call running at once with another finds the set taken and
 * allocates its own, and give_back keeps whichever set comes back last. */
static void **cache_of(const vebs_solver *s, uint32_t chunk) { return (void **)&s->solve_cache[chunk > 1]; }

static int32_t take_buffers(const vebs_solver *s, const solve_request *r, uint32_t chunk, solve_buffers **out)
{
    void **cache = cache_of(s, chunk);
    solve_buffers *w = __atomic_exchange_n(cache, NULL, __ATOMIC_ACQ_REL);
    buffers_key key = buffers_for(s, r, chunk);
    *out = NULL;
    if (w && memcmp(&w->key, &key, sizeof key) == 0) {
        *out = w;
        return VEBS_OK;
    }
    discard_buffers(s, w);
    w = vebs__malloc(s->base.ctx, sizeof *w);
    if (w == NULL)
        return vebs__out_of_memory("a solve's buffers");
    int32_t status = alloc_buffers(s, r, chunk, w);
    if (status != VEBS_OK) {
        vebs__free(s->base.ctx, w);
        return status;
    }
    *out = w;
    return VEBS_OK;
}

static void give_back(const vebs_solver *s, solve_buffers *w)
{
    discard_buffers(s, __atomic_exchange_n(cache_of(s, w->key.chunk), w, __ATOMIC_ACQ_REL));
}

/* Before the system the cached buffers were made for is freed (their CHOLMOD workspace refers to its
 * factor), and at the solver's end. Never while the solver solves (assembly may not run then). */
static void drop_cache(const vebs_solver *s)
{
    for (uint32_t chunk = 1; chunk <= 2; chunk++)
        discard_buffers(s, __atomic_exchange_n(cache_of(s, chunk), NULL, __ATOMIC_ACQ_REL));
}

/* Loads shape `index`: source positions (checked finite), given gradients (checked finite) and pin
 * values (given, checked finite, or the defaults) into `pins`. */
static int32_t load_shape(const vebs_solver *s, const solve_request *r, uint32_t index, shape_buffers *w,
                          double *pins, vebs__shape *shape)
{
    uint32_t ns = s->source->topo->vertex_count, m = s->target->topo->triangle_count;
    char name[64];
    snprintf(name, sizeof name, "shape %u: source positions", index);
    int32_t status = vebs__import_positions(r->source + index * r->source_shape_stride, ns, r->source_stride,
                                            r->source_type, w->source, name);
    if (status != VEBS_OK)
        return status;
    for (size_t i = 0; i < 3 * (size_t)ns; i++)
        w->displacement[i] = w->source[i] - s->source->positions[i];
    shape->source = w->source;
    shape->displacement = w->displacement;
    shape->gradients = r->gradients ? r->gradients + 9 * (size_t)m * index : NULL;
    shape->edge_offsets = r->edge_offsets ? r->edge_offsets + 3 * (size_t)s->system->edge_count * index : NULL;
    shape->pins = pins;
    if (shape->gradients)
        for (size_t i = 0; i < 9 * (size_t)m; i++)
            if (!isfinite(shape->gradients[i]))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "shape %u: the gradient of target triangle %zu is not finite",
                                  index, i / 9);
    /* Given gradients act on the host's target; in the working frame x' = R^T (x - t) / s the same
     * deformation is R^T G R (the scale cancels). */
    if (shape->gradients && w->gradients) {
        const double *R = s->frame.rotation;
        for (size_t t = 0; t < m; t++) {
            const double *g = shape->gradients + 9 * t;
            double gr[9], *out = w->gradients + 9 * t;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    gr[3 * i + j] = g[3 * i] * R[j] + g[3 * i + 1] * R[3 + j] + g[3 * i + 2] * R[6 + j];
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    out[3 * i + j] = R[i] * gr[j] + R[3 + i] * gr[3 + j] + R[6 + i] * gr[6 + j];
        }
        shape->gradients = w->gradients;
    }
    for (uint32_t p = 0; p < s->pin_count; p++) {
        if (r->pins == NULL) {
            vebs__default_pin(s, w->displacement, s->pins[p], pins + 3 * (size_t)p);
            continue;
        }
        const double *given = r->pins + 3 * ((size_t)index * s->pin_count + p);
        for (int c = 0; c < 3; c++) {
            if (!isfinite(given[c]))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "shape %u: the position of pin %u (vertex %u) is not finite",
                                  index, p, s->pins[p]);
            pins[3 * (size_t)p + c] = given[c];
        }
        vebs__similarity_unapply(&s->frame, pins + 3 * (size_t)p, pins + 3 * (size_t)p);
    }
    return VEBS_OK;
}

/* Unknowns from the solution columns (x = x0 + u), pinned vertices from their values; every coordinate
 * must be finite (VEBS_ERROR_NUMERICAL otherwise, before anything of this shape is written). The
 * solution is in the working frame: back in the host's frame T(x0' + u) = x0 + s R u (x0 the host's
 * target rest, T(x0') = x0), written so that u = 0 gives the rest exactly. */
static int32_t store_shape(const vebs_solver *s, const solve_request *r, uint32_t index, const double *x,
                           size_t column_stride, const uint32_t *position, const double *pins, double *result)
{
    const vebs__system *sys = s->system;
    uint32_t nt = s->target->topo->vertex_count;
    const double *x0 = s->rest_target->positions, *x0w = s->target->positions, *R = s->frame.rotation;
    double scale = s->frame.scale;
    for (uint32_t v = 0; v < nt; v++) {
        uint32_t u = sys->unknown_of[v];
        for (int c = 0; c < 3; c++)
            result[3 * (size_t)v + c] = u != UINT32_MAX ? x[position[u] + c * column_stride] : 0;
    }
    for (uint32_t p = 0; p < s->pin_count; p++)
        for (int c = 0; c < 3; c++)
            result[3 * (size_t)s->pins[p] + c] = pins[3 * (size_t)p + c] - x0w[3 * (size_t)s->pins[p] + c];
    for (uint32_t v = 0; v < nt; v++) {
        double *d = result + 3 * (size_t)v, moved[3];
        for (int c = 0; c < 3; c++)
            moved[c] = x0[3 * (size_t)v + c] + scale * (R[3 * c] * d[0] + R[3 * c + 1] * d[1] + R[3 * c + 2] * d[2]);
        for (int c = 0; c < 3; c++) {
            d[c] = moved[c];
            if (!isfinite(moved[c]))
                return vebs__fail(VEBS_ERROR_NUMERICAL,
                                  "shape %u: the solution at target vertex %u is not finite (are the source "
                                  "positions or gradients of extreme magnitude?)",
                                  index, v);
        }
    }
    /* Given pin values are the host's, and land exactly (not through the round trip). */
    for (uint32_t p = 0; r->pins && p < s->pin_count; p++)
        memcpy(result + 3 * (size_t)s->pins[p], r->pins + 3 * ((size_t)index * s->pin_count + p), 3 * sizeof *result);
    vebs__export_positions(result, nt, r->out + index * r->out_shape_stride, r->out_stride, r->out_type);
    return VEBS_OK;
}

static _Thread_local vebs__solve_phases t_phases;

vebs__solve_phases *vebs__solve_phases_this_thread(void) { return &t_phases; }

static double phase_clock(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Adds the time since *mark to *phase and moves the mark on. */
static void phase_end(double *phase, double *mark)
{
    double t = phase_clock();
    *phase += t - *mark;
    *mark = t;
}

/* Shapes `first + j` .. `first + j + count - 1` (count <= VEBS__RHS_LANES) into column blocks j .. of
 * the slot's b: each loaded (statuses into the slot) and put in its lane, then their right-hand
 * sides, on the context's threads when `parallel` (one shape), else on the calling thread (rhs.c: in
 * lanes, or one by one as each is loaded). `worker` picks the shape buffers. */
static void build_shapes(const vebs_solver *s, const solve_request *r, solve_buffers *w, chunk_slot *c, uint32_t first,
                         uint32_t j, uint32_t count, uint32_t worker, int32_t parallel)
{
    const vebs__system *sys = first_system(s);
    size_t unknowns = sys->unknown_count;
    vebs__shape shapes[VEBS__RHS_LANES];
    vebs__rhs_scratch *scratch = &w->shape[worker].rhs;
    double *b = c->b + 3 * unknowns * j;
    int32_t status = VEBS_OK, queued = 0;
    for (uint32_t k = 0; k < count; k++) {
        double *pins = c->pins + 3 * (size_t)s->pin_count * (j + k);
        if ((c->status[j + k] = load_shape(s, r, first + j + k, &w->shape[worker], pins, &shapes[k])) != VEBS_OK) {
            status = c->status[j + k];
            continue;
        }
        /* ONE_SIDED: the floors now, while the worker's buffers hold this shape's displacements. */
        if (c->floors)
            vebs__onesided_floors(s, s->system, shapes[k].displacement, s->ve_floor,
                                  c->floors + (size_t)s->system->edge_count * (j + k));
        if (parallel)
            vebs__rhs(s, sys, &shapes[k], scratch, 1, w->position, b, unknowns);
        else
            queued |= vebs__rhs_queue(s, sys, &shapes[k], k, count, scratch, w->position, b + 3 * unknowns * k,
                                      unknowns);
    }
    if (status == VEBS_OK && queued)
        vebs__rhs_lanes(s, sys, shapes, count, scratch, w->position, b, unknowns, 3 * unknowns);
}

typedef struct {
    const vebs_solver *s;
    const solve_request *r;
    solve_buffers *w;
    chunk_slot *slot;
    uint32_t first, count, group; /* the chunk's shapes, and shapes a worker builds at once */
} chunk_job;

/* A chunk's shapes spread over the workers, `group` shapes in lanes at a time: one parallel loop per
 * chunk, and every shape computed by the same serial code, so the bits do not depend on which worker
 * or lane built it. */
static void build_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const chunk_job *job = arg;
    for (uint32_t g = begin; g < end; g++) {
        uint32_t j = g * job->group, count = job->count - j < job->group ? job->count - j : job->group;
        build_shapes(job->s, job->r, job->w, job->slot, job->first, j, count, worker, 0);
    }
}

/* The build of shapes first .. first + count - 1 into `slot`: groups of up to VEBS__RHS_LANES, as
 * many groups as workers at least. */
static chunk_job chunk_build(const vebs_solver *s, const solve_request *r, solve_buffers *w, chunk_slot *slot,
                             uint32_t first, uint32_t count)
{
    uint32_t group = (count + w->key.workers - 1) / w->key.workers;
    group = group < VEBS__RHS_LANES ? group : VEBS__RHS_LANES;
    chunk_job job = {s, r, w, slot, first, count, group};
    return job;
}

static uint32_t chunk_groups(const chunk_job *job) { return (job->count + job->group - 1) / job->group; }

/* After a chunk's build: on a failure the first failing shape's status, the shape loaded again here
 * for its message (found on another thread). */
static int32_t chunk_built(const chunk_job *job)
{
    for (uint32_t j = 0; j < job->count; j++)
        if (job->slot->status[j] != VEBS_OK) {
            vebs__shape shape;
            int32_t status = load_shape(job->s, job->r, job->first + j, &job->w->shape[0],
                                        job->slot->pins + 3 * (size_t)job->s->pin_count * j, &shape);
            return status != VEBS_OK ? status : job->slot->status[j];
        }
    return VEBS_OK;
}

/* The right-hand sides of a chunk alone: one shape on all threads, more in groups on the workers. */
static int32_t build_chunk(const chunk_job *job)
{
    if (job->count == 1 && vebs__parallel_workers(job->s->base.ctx, 2, 1) > 1)
        build_shapes(job->s, job->r, job->w, job->slot, job->first, 0, 1, 0, 1);
    else
        vebs__parallel_for(job->s->base.ctx, chunk_groups(job), 1, build_range, (void *)job);
    return chunk_built(job);
}

/* A chunk's solve beside the next chunk's build: the items are the next chunk's groups; the calling
 * thread (worker 0) solves before its first item while the other workers take the groups, and joins
 * them when done. The solve stays on the calling thread because OpenBLAS sets up buffers for every
 * new thread that calls it (the library's workers are new threads each loop). Both run the code that
 * runs them alone, so nothing changes but the time. */
typedef struct {
    chunk_job next;
    vebs__cholmod_work *work;
    double *b;
    uint32_t columns, solved; /* solved: worker 0 only */
    int32_t status;
    double seconds; /* the solve's own wall time */
} overlap_job;

static void overlap_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    overlap_job *job = arg;
    if (worker == 0 && !job->solved) {
        double t = phase_clock();
        job->status = vebs__cholmod_solve_permuted(job->work, job->b, job->columns);
        job->seconds = phase_clock() - t;
        job->solved = 1;
    }
    build_range(&job->next, begin, end, worker);
}

/* Solves the chunk in `b` while the next one is built, on the calling thread: the solve's status, the
 * build's statuses left in its slot for chunk_built. */
static int32_t solve_beside(overlap_job *job)
{
    vebs__parallel_for(job->next.s->base.ctx, chunk_groups(&job->next), 1, overlap_range, job);
    if (!job->solved) /* the other workers took every group before the calling thread asked */
        overlap_range(job, 0, 0, 0);
    return job->status;
}

typedef struct {
    const vebs_solver *s;
    const solve_request *r;
    solve_buffers *w;
    chunk_slot *slot;
    uint32_t first, count; /* the chunk's shapes */
} finish_job;

static void store_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    finish_job *job = arg;
    size_t unknowns = job->s->system->unknown_count;
    for (uint32_t j = begin; j < end; j++)
        job->slot->status[j] = store_shape(job->s, job->r, job->first + j, job->slot->b + 3 * unknowns * j, unknowns,
                                           job->w->position, job->slot->pins + 3 * (size_t)job->s->pin_count * j,
                                           job->w->shape[worker].result);
}

/* The chunk's shapes stored on the context's threads, each worker with its own result buffer. The
 * first failing shape's status is returned, its message made again here. */
static int32_t store_chunk(finish_job *job)
{
    vebs__parallel_for(job->s->base.ctx, job->count, 1, store_range, job);
    for (uint32_t j = 0; j < job->count; j++)
        if (job->slot->status[j] != VEBS_OK) {
            store_range(job, j, j + 1, 0);
            return job->slot->status[j];
        }
    return VEBS_OK;
}

/* Chunks of BATCH_CHUNK shapes and the rest (57: 32 + 25). The split is part of the result: the BLAS
 * kernels' blocking depends on the column count, so another split changes the last bits (by about
 * 2e-15 of the bounding box on ICT). */
static int32_t solve_shapes(const vebs_solver *s, const solve_request *r)
{
    const vebs__system *sys = s->system;
    size_t unknowns = sys->unknown_count;
    uint32_t chunk = r->shape_count < BATCH_CHUNK ? r->shape_count : BATCH_CHUNK;
    vebs__solve_phases *ph = &t_phases;
    double mark = phase_clock();
    solve_buffers *w = NULL;
    int32_t status = take_buffers(s, r, chunk, &w);
    if (status == VEBS_OK && r->report_progress)
        status = vebs__progress(s->base.ctx, VEBS_STAGE_SOLVE, 0);
    phase_end(&ph->alloc, &mark);
    /* Chunk i is in slot i % 2; the first is built alone, every later one beside its predecessor's
     * solve. */
    chunk_job built = {0};
    if (status == VEBS_OK) {
        built = chunk_build(s, r, w, &w->slot[0], 0, chunk);
        status = build_chunk(&built);
        phase_end(&ph->rhs, &mark);
    }
    for (uint32_t first = 0, i = 0; status == VEBS_OK && first < r->shape_count; first += chunk, i++) {
        uint32_t count = r->shape_count - first < chunk ? r->shape_count - first : chunk;
        chunk_slot *slot = &w->slot[i % 2];
        finish_job job = {s, r, w, slot, first, count};
        uint32_t next = first + count, next_count = r->shape_count - next < chunk ? r->shape_count - next : chunk;
        if (next < r->shape_count && unknowns > 0) {
            overlap_job o = {chunk_build(s, r, w, &w->slot[(i + 1) % 2], next, next_count), w->work, slot->b,
                             3 * count, 0, VEBS_OK, 0};
            status = solve_beside(&o);
            built = o.next;
            ph->overlap_solve += o.seconds;
            phase_end(&ph->overlap, &mark);
        } else if (next < r->shape_count) {
            built = chunk_build(s, r, w, &w->slot[(i + 1) % 2], next, next_count);
        } else if (unknowns > 0) {
            status = vebs__cholmod_solve_permuted(w->work, slot->b, 3 * count);
            phase_end(&ph->solve, &mark);
        }
        if (status == VEBS_OK && slot->floors)
            status = vebs__onesided_correct(s->base.ctx, s->system, s->target->positions, w->position, unknowns,
                                            count, slot->floors, slot->b, NULL, &ph->onesided);
        phase_end(&ph->correct, &mark);
        if (status == VEBS_OK)
            status = store_chunk(&job);
        phase_end(&ph->store, &mark);
        /* The next chunk's build statuses (its build ran beside this chunk's solve, or runs now). */
        if (status == VEBS_OK && next < r->shape_count) {
            status = unknowns > 0 ? chunk_built(&built) : build_chunk(&built);
            phase_end(&ph->rhs, &mark);
        }
        ph->shapes += count, ph->chunks++;
        if (status == VEBS_OK && r->report_progress)
            status = vebs__progress(s->base.ctx, VEBS_STAGE_SOLVE, (double)(first + count) / r->shape_count);
        mark = phase_clock();
    }
    if (w)
        give_back(s, w);
    phase_end(&ph->alloc, &mark);
    return status;
}

VEBS_API int32_t vebs_solver_solve(const vebs_solver *solver, const void *source_positions, uint32_t source_count,
                                   uint32_t source_stride, int32_t source_type, const double *pin_positions,
                                   void *out, uint32_t out_capacity, uint32_t out_stride, int32_t out_type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    solve_request r = {1, NULL, NULL, source_positions, 0, source_stride, source_type, pin_positions,
                       out, 0, out_stride, out_type, 0};
    int32_t status = check_request(solver, &r, source_count, out_capacity, 0);
    return status == VEBS_OK ? solve_shapes(solver, &r) : status;
}

VEBS_API int32_t vebs_solver_solve_batch(const vebs_solver *solver, uint32_t shape_count,
                                         const void *source_positions, uint32_t source_count,
                                         uint64_t source_shape_stride, uint32_t source_stride, int32_t source_type,
                                         const double *pin_positions, void *out, uint32_t out_capacity,
                                         uint64_t out_shape_stride, uint32_t out_stride, int32_t out_type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    solve_request r = {shape_count, NULL, NULL, source_positions, source_shape_stride, source_stride, source_type,
                       pin_positions, out, out_shape_stride, out_stride, out_type, 1};
    if (shape_count == 0)
        return VEBS_OK;
    int32_t status = check_request(solver, &r, source_count, out_capacity, 0);
    return status == VEBS_OK ? solve_shapes(solver, &r) : status;
}

VEBS_API int32_t vebs_solver_solve_gradients(const vebs_solver *solver, uint32_t shape_count,
                                             const double *gradients, uint32_t triangle_count,
                                             const void *source_positions, uint32_t source_count,
                                             uint64_t source_shape_stride, uint32_t source_stride,
                                             int32_t source_type, const double *pin_positions, void *out,
                                             uint32_t out_capacity, uint64_t out_shape_stride, uint32_t out_stride,
                                             int32_t out_type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(solver);
    VEBS__CHECK_NULL(gradients);
    solve_request r = {shape_count, gradients, NULL, source_positions, source_shape_stride, source_stride, source_type,
                       pin_positions, out, out_shape_stride, out_stride, out_type, 1};
    if (shape_count == 0)
        return VEBS_OK;
    int32_t status = check_request(solver, &r, source_count, out_capacity, triangle_count);
    return status == VEBS_OK ? solve_shapes(solver, &r) : status;
}

int32_t vebs__solver_solve_targets(const vebs_solver *solver, uint32_t shape_count, const double *gradients,
                                   const double *edge_offsets, const double *source_positions, double *out)
{
    uint32_t ns = solver->source->topo->vertex_count, nt = solver->target->topo->vertex_count;
    solve_request r = {shape_count, gradients, edge_offsets, (const unsigned char *)source_positions, 24 * (uint64_t)ns, 24,
                       VEBS_TYPE_FLOAT64, NULL, (unsigned char *)out, 24 * (uint64_t)nt, 24, VEBS_TYPE_FLOAT64, 1};
    int32_t status = check_request(solver, &r, ns, nt, solver->target->topo->triangle_count);
    return status == VEBS_OK && shape_count > 0 ? solve_shapes(solver, &r) : status;
}
