/* The right-hand sides of the transfer's normal equations, one per shape (the b terms derived at the
 * top of assembly.c: transfer, virtual edges, anchor, pinned columns), with their scratch. */
#include "base/parallel.h"
#include "geometry/gradients.h"
#include "transfer/solver.h"

#include <math.h>
#include <string.h>

/* The right-hand side is built for the displacement u = x - x0 from the target rest: H u = b - H x0.
 * The target rest has zero transfer residual for S = I and zero virtual-edge residual for g = e0, so
 * each term's share of b - H x0 is its share of b with S - I, g - e0 and delta in place of S, g and
 * x0 + delta. Every one of these is formed from differences (geometry/gradients.h), so the rest pose gives
 * u = 0 exactly and the result's rounding does not grow with the mesh's distance from the origin.
 *
 * Shapes in lanes: up to VEBS__RHS_LANES shapes are built at once, their source positions and
 * displacements lane-interleaved (coordinate c of vertex v of lane l at [(3 v + c) lanes + l]), and so
 * are every per-vertex and per-edge sum, so that one pass over the triangles, the edges and the rows
 * reads the shared data (triangles, pair operators, rest frames, corner and edge lists) once for all
 * the lanes, and the lanes' arithmetic is contiguous. Each lane gets exactly the operations of a
 * shape built alone, in the same order: a shape's bits depend neither on its lane nor on the others. */

#define LANES VEBS__RHS_LANES

/* Virtual edges a worker takes at a time. */
#define EDGE_CHUNK 512

/* One shape at a time (`one_shape`) needs one lane of the sums (and in the gradient mode the corner
 * terms); more need the lanes' buffers. */
int32_t vebs__rhs_scratch_alloc(const vebs_solver *s, const vebs__system *sys, int32_t one_shape,
                                vebs__rhs_scratch *scratch)
{
    vebs_context *ctx = s->base.ctx;
    uint32_t m = s->target->topo->triangle_count;
    size_t lanes3 = 3 * (size_t)(one_shape ? 1 : LANES), ns = s->source->topo->vertex_count,
           nt = s->target->topo->vertex_count;
    int gradient_mode = s->mode == VEBS_VE_MODE_GRADIENT && sys->edge_count > 0;
    memset(scratch, 0, sizeof *scratch);
    if (one_shape && gradient_mode) /* the parallel path's corner terms: only the gradient mode writes them */
        scratch->corner_terms = vebs__malloc_array(ctx, 9 * (size_t)m, sizeof(double));
    scratch->vertex_sums = vebs__malloc_array(ctx, lanes3 * nt, sizeof(double));
    /* Zeroed: a group of fewer shapes than lanes computes its empty lanes from finite values. */
    if (!one_shape) {
        scratch->source = vebs__calloc(ctx, lanes3 * ns, sizeof(double));
        scratch->displacement = vebs__calloc(ctx, lanes3 * ns, sizeof(double));
    }
    scratch->edge_offsets = vebs__malloc_array(ctx, lanes3 * (sys->edge_count ? sys->edge_count : 1), sizeof(double));
    if (gradient_mode)
        scratch->gradient_offsets = vebs__malloc_array(ctx, 9 * (size_t)m, sizeof(double));
    if ((one_shape && gradient_mode && !scratch->corner_terms) || !scratch->vertex_sums ||
        (!one_shape && (!scratch->source || !scratch->displacement)) || !scratch->edge_offsets ||
        (gradient_mode && !scratch->gradient_offsets)) {
        vebs__rhs_scratch_free(s, scratch);
        return vebs__out_of_memory("the right-hand side's scratch");
    }
    return VEBS_OK;
}

void vebs__rhs_scratch_free(const vebs_solver *s, vebs__rhs_scratch *scratch)
{
    vebs__free(s->base.ctx, scratch->corner_terms);
    vebs__free(s->base.ctx, scratch->vertex_sums);
    vebs__free(s->base.ctx, scratch->source);
    vebs__free(s->base.ctx, scratch->displacement);
    vebs__free(s->base.ctx, scratch->gradient_offsets);
    vebs__free(s->base.ctx, scratch->edge_offsets);
    memset(scratch, 0, sizeof *scratch);
}

typedef struct {
    const vebs_solver *s;
    const vebs__system *sys;
    const vebs__shape *shapes;          /* `count` shapes in lanes 0 .. count - 1 (only their pins are read) */
    uint32_t count, lanes;              /* lanes: 1, or LANES */
    const double *source, *displacement; /* lane-interleaved (one lane: the shape's own packed arrays) */
    double *terms;     /* corner terms (the parallel path, one lane) or vertex sums (lane-interleaved) */
    double *gradients; /* D_t out (one lane; NULL outside the gradient mode) */
    double *offsets;   /* g_e - e0 per system edge, lane-interleaved */
    double *b;         /* lane l, column c, row r: b[l shape_stride + c column_stride + position[r]] */
    const uint32_t *position;
    size_t column_stride, shape_stride;
} rhs_job;

/* D_t = R_t - k_t I = sum over t's valid pairs of S_s - I (zero for an identity pair), or
 * k_t (G_t - I) for given gradients. */
static void gradient_offset(const vebs_solver *s, const vebs__shape *shape, uint32_t t, double *d)
{
    double k = s->target_weight[t];
    memset(d, 0, 9 * sizeof *d);
    if (k == 0)
        return;
    if (shape->gradients) {
        for (int i = 0; i < 9; i++)
            d[i] = k * (shape->gradients[9 * (size_t)t + i] - (i % 4 == 0));
        return;
    }
    for (uint32_t p = s->pair_start[t]; p < s->pair_start[t + 1]; p++) {
        uint32_t src = s->pair_source[p];
        if (src == VEBS__CORR_IDENTITY_SOURCE)
            continue;
        double g[9];
        vebs__gradient_offset(shape->source, shape->displacement, s->source->topo->triangles + 3 * (size_t)src,
                              s->source_fourth + 3 * (size_t)src, s->source_inverse + 9 * (size_t)src, g);
        for (int i = 0; i < 9; i++)
            d[i] += g[i];
    }
}

/* Per triangle, in triangle order: the transfer term's share of each corner's row for every lane,
 * out[(3 i + c) lanes + l] = q_i . D_t[c,:], from the source frame changes and the pair operators
 * (solver.c: q_i . (S - I)[c,:] = ((V' - V) W)[c][i]), or (one lane) from D_t itself when gradients
 * are given or the gradient mode needs D_t (never in lanes: vebs__rhs_queue builds those shapes
 * alone, and the test of `lanes` tells the compiler so). `lanes` is a constant at each call, so that
 * the lanes' loops are unrolled and vectorised. */
static VEBS__ALWAYS_INLINE void triangle_terms(const rhs_job *j, uint32_t t, uint32_t lanes, double *out)
{
    const vebs_solver *s = j->s;
    const vebs__shape *shape = j->shapes;
    const uint32_t *source_triangles = s->source->topo->triangles;
    if (lanes == 1 && (shape->gradients || j->gradients)) {
        double d[9];
        gradient_offset(s, shape, t, d);
        if (j->gradients)
            memcpy(j->gradients + 9 * (size_t)t, d, sizeof d);
        const double *q = s->target_operator + 9 * (size_t)t;
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++)
                out[3 * i + c] = q[3 * i] * d[3 * c] + q[3 * i + 1] * d[3 * c + 1] + q[3 * i + 2] * d[3 * c + 2];
        return;
    }
    memset(out, 0, 9 * lanes * sizeof *out);
    for (uint32_t p = s->pair_start[t]; p < s->pair_start[t + 1]; p++) {
        uint32_t src = s->pair_source[p];
        if (src == VEBS__CORR_IDENTITY_SOURCE)
            continue;
        const double *w = s->pair_operator + 9 * (size_t)p;
        double v[9 * LANES];
        vebs__frame_change_lanes(j->source, j->displacement, lanes, source_triangles + 3 * (size_t)src,
                                 s->source_fourth + 3 * (size_t)src, v);
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++) {
                const double *v0 = v + 3 * c * lanes, *v1 = v0 + lanes, *v2 = v1 + lanes;
                double *o = out + (3 * i + c) * lanes;
                for (uint32_t l = 0; l < lanes; l++)
                    o[l] += v0[l] * w[i] + v1[l] * w[3 + i] + v2[l] * w[6 + i];
            }
    }
}

VEBS__WIDE_VECTORS static void triangle_terms_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const rhs_job *j = arg;
    (void)worker;
    for (uint32_t t = begin; t < end; t++)
        triangle_terms(j, t, 1, j->terms + 9 * (size_t)t);
}

void vebs__gradient_offsets(const vebs_solver *s, const vebs__shape *shape, double *offsets)
{
    for (uint32_t t = 0; t < s->target->topo->triangle_count; t++)
        gradient_offset(s, shape, t, offsets + 9 * (size_t)t);
}

/* g_e - e0 for the three modes (docs/energy.md), e0 = x0_a - x0_b on the target rest:
 *   GRADIENT:         g = 1/2 (Sbar_a + Sbar_b) e0, so g - e0 = 1/2 ((Sbar_a - I) + (Sbar_b - I)) e0.
 *   SOURCE_RELATIVE:  u0 = p_a - p_b, u1 = p'_a - p'_b (the corresponding source points at rest and
 *                     deformed), d = u1 - u0 (the difference of the points' displacements),
 *                     ratio = min(1, |e0| / |u0|), g - e0 = ratio d.
 *   CLOSING_RELATIVE: d = d_par + d_perp along u0; when d . u0 < 0 (the gap closes)
 *                     g - e0 = ratio d_par + d_perp, otherwise d.
 * ratio = 1 when |u0| = 0. The gradient mode runs with one lane. */
/* The source-relative and closing-relative offset for the points' displacement difference d. */
static VEBS__ALWAYS_INLINE void relative_offset(int32_t mode, const double *u0, double u0u0, double ratio,
                                                const double *d, double *g)
{
    double du = d[0] * u0[0] + d[1] * u0[1] + d[2] * u0[2];
    for (int c = 0; c < 3; c++) {
        if (mode == VEBS_VE_MODE_SOURCE_RELATIVE) {
            g[c] = ratio * d[c];
        } else if (du < 0) {
            double along = du / u0u0 * u0[c];
            g[c] = ratio * along + (d[c] - along);
        } else {
            g[c] = d[c];
        }
    }
}

static VEBS__ALWAYS_INLINE void vedge_offsets_lanes(const rhs_job *j, uint32_t begin, uint32_t end, uint32_t lanes)
{
    const vebs_solver *s = j->s;
    const double *x0 = s->target->positions, *rest = s->rest_points;
    for (uint32_t e = begin; e < end; e++) {
        uint32_t a = j->sys->edges[2 * (size_t)e], b = j->sys->edges[2 * (size_t)e + 1];
        double e0[3], *g = j->offsets + 3 * (size_t)lanes * e;
        for (int c = 0; c < 3; c++)
            e0[c] = x0[3 * (size_t)a + c] - x0[3 * (size_t)b + c];
        if (s->mode == VEBS_VE_MODE_GRADIENT) {
            double sa[9], sb[9];
            vebs__vertex_mean_gradient(s->corner_start, s->corners, j->gradients, s->target_weight, a, sa);
            vebs__vertex_mean_gradient(s->corner_start, s->corners, j->gradients, s->target_weight, b, sb);
            for (int r = 0; r < 3; r++)
                g[r] = 0.5 * ((sa[3 * r] + sb[3 * r]) * e0[0] + (sa[3 * r + 1] + sb[3 * r + 1]) * e0[1] +
                              (sa[3 * r + 2] + sb[3 * r + 2]) * e0[2]);
            continue;
        }
        double da[3 * LANES], db[3 * LANES], u0[3];
        vebs__corr_point_lanes(s->corr, j->displacement, lanes, a, da);
        vebs__corr_point_lanes(s->corr, j->displacement, lanes, b, db);
        for (int c = 0; c < 3; c++)
            u0[c] = rest[3 * (size_t)a + c] - rest[3 * (size_t)b + c];
        double u0u0 = u0[0] * u0[0] + u0[1] * u0[1] + u0[2] * u0[2];
        double e0e0 = e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2];
        double ratio = u0u0 > e0e0 ? sqrt(e0e0 / u0u0) : 1;
        for (uint32_t l = 0; l < lanes; l++) {
            double d[3], o[3];
            for (int c = 0; c < 3; c++)
                d[c] = da[c * lanes + l] - db[c * lanes + l];
            relative_offset(s->mode, u0, u0u0, ratio, d, o);
            for (int c = 0; c < 3; c++)
                g[c * lanes + l] = o[c];
        }
    }
}

void vebs__vedge_offset(const vebs_solver *s, int32_t mode, uint32_t a, uint32_t b, const double *da,
                        const double *db, double *offset)
{
    const double *x0 = s->target->positions, *rest = s->rest_points;
    double e0[3], u0[3], d[3];
    for (int c = 0; c < 3; c++) {
        e0[c] = x0[3 * (size_t)a + c] - x0[3 * (size_t)b + c];
        u0[c] = rest[3 * (size_t)a + c] - rest[3 * (size_t)b + c];
        d[c] = da[c] - db[c];
    }
    double u0u0 = u0[0] * u0[0] + u0[1] * u0[1] + u0[2] * u0[2];
    double e0e0 = e0[0] * e0[0] + e0[1] * e0[1] + e0[2] * e0[2];
    relative_offset(mode, u0, u0u0, u0u0 > e0e0 ? sqrt(e0e0 / u0u0) : 1, d, offset);
}

VEBS__WIDE_VECTORS static void vedge_offsets_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    (void)worker;
    vedge_offsets_lanes(arg, begin, end, 1);
}

static rhs_job one_shape_job(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape)
{
    rhs_job j = {s, sys, shape, 1, 1, shape->source, shape->displacement, NULL, NULL, NULL, NULL, NULL, 0, 0};
    return j;
}

void vebs__vedge_offsets(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape,
                         double *gradient_offsets, double *offsets)
{
    rhs_job j = one_shape_job(s, sys, shape);
    j.gradients = gradient_offsets, j.offsets = offsets;
    vebs__parallel_for(s->base.ctx, sys->edge_count, EDGE_CHUNK, vedge_offsets_range, &j);
}

void vebs__default_pin(const vebs_solver *s, const double *displacement, uint32_t v, double *xyz)
{
    double moved[3];
    vebs__corr_point(s->corr, displacement, v, moved);
    for (int c = 0; c < 3; c++)
        xyz[c] = s->target->positions[3 * (size_t)v + c] + moved[c];
}

/* Row r (vertex v) of b - H x0: sum over v's corners of their transfer terms + sum over v's edges of
 * +-w_e (g_e - e0) (the shape's given offsets, or the mode's) + w delta_v - sum over pinned columns
 * H_rp (x_p - x0_p). One row per index, summed in a fixed order, so the result does not depend on the
 * thread count. */
/* Row r after its corners' sums `acc` (lane-interleaved): the edges', the anchor's and the pinned
 * columns' terms, then the row of every real lane written out. */
static VEBS__ALWAYS_INLINE void finish_row(const rhs_job *j, uint32_t r, uint32_t lanes, double *acc)
{
    const vebs_solver *s = j->s;
    const vebs__system *sys = j->sys;
    const double *x0 = s->target->positions;
    uint32_t v = sys->vertex_of[r];
    for (uint32_t i = sys->vertex_edge_start[v]; i < sys->vertex_edge_start[v + 1]; i++) {
        uint32_t e = sys->vertex_edges[i] / 2;
        double w = sys->vertex_edges[i] % 2 ? -sys->edge_weight[e] : sys->edge_weight[e];
        const double *offset = j->offsets + 3 * (size_t)lanes * e;
        for (uint32_t k = 0; k < 3 * lanes; k++)
            acc[k] += w * offset[k];
    }
    if (sys->anchor_weight > 0) {
        double delta[3 * LANES];
        vebs__corr_point_lanes(s->corr, j->displacement, lanes, v, delta);
        for (uint32_t k = 0; k < 3 * lanes; k++)
            acc[k] += sys->anchor_weight * delta[k];
    }
    for (uint32_t i = sys->pin_start[r]; i < sys->pin_start[r + 1]; i++) {
        uint32_t slot = sys->pin_slot[i], p = s->pins[slot];
        for (uint32_t l = 0; l < j->count; l++)
            for (int c = 0; c < 3; c++)
                acc[c * lanes + l] -= sys->pin_value[i] * (j->shapes[l].pins[3 * (size_t)slot + c] - x0[3 * (size_t)p + c]);
    }
    for (uint32_t l = 0; l < j->count; l++)
        for (int c = 0; c < 3; c++)
            j->b[l * j->shape_stride + c * j->column_stride + j->position[r]] = acc[c * lanes + l];
}

VEBS__WIDE_VECTORS static void rhs_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const rhs_job *j = arg;
    const vebs_solver *s = j->s;
    (void)worker;
    for (uint32_t r = begin; r < end; r++) {
        uint32_t v = j->sys->vertex_of[r];
        double acc[3] = {0, 0, 0};
        for (uint32_t i = s->corner_start[v]; i < s->corner_start[v + 1]; i++) {
            const double *term = j->terms + 3 * (size_t)s->corners[i];
            acc[0] += term[0], acc[1] += term[1], acc[2] += term[2];
        }
        finish_row(j, r, 1, acc);
    }
}

/* The calling thread alone: each triangle's terms are added into its corners' vertex sums as they are
 * made, in triangle order, which is the order of every vertex's corner list (geometry/incidence.h):
 * the same sums in the same order as the parallel path's gather, without the 9-per-triangle array
 * written and read back at random. Then the edges and the rows. */
/* The sums of the target vertices lo .. hi - 1 (zeroed first): every triangle with a corner among
 * them, in triangle order, adds its terms into those corners' sums. */
static VEBS__ALWAYS_INLINE void vertex_sums(const rhs_job *j, uint32_t lanes, uint32_t lo, uint32_t hi)
{
    const vebs_solver *s = j->s;
    const uint32_t *triangles = s->target->topo->triangles;
    size_t width = 3 * (size_t)lanes;
    memset(j->terms + width * lo, 0, width * (hi - lo) * sizeof *j->terms);
    for (uint32_t t = 0; t < s->target->topo->triangle_count; t++) {
        const uint32_t *c = triangles + 3 * (size_t)t;
        int mine[3] = {c[0] >= lo && c[0] < hi, c[1] >= lo && c[1] < hi, c[2] >= lo && c[2] < hi};
        if (!(mine[0] | mine[1] | mine[2]))
            continue;
        double terms[9 * LANES];
        triangle_terms(j, t, lanes, terms);
        for (int i = 0; i < 3; i++)
            if (mine[i]) {
                double *sum = j->terms + width * c[i];
                for (uint32_t k = 0; k < width; k++)
                    sum[k] += terms[3 * i * lanes + k];
            }
    }
}

static VEBS__ALWAYS_INLINE void rhs_serial(const rhs_job *j, uint32_t lanes)
{
    vertex_sums(j, lanes, 0, j->s->target->topo->vertex_count);
    if (j->shapes->edge_offsets == NULL)
        vedge_offsets_lanes(j, 0, j->sys->edge_count, lanes);
    for (uint32_t r = 0; r < j->sys->unknown_count; r++)
        finish_row(j, r, lanes, j->terms + 3 * (size_t)lanes * j->sys->vertex_of[r]);
}

/* One shape on the context's threads without the corner terms written out: worker w owns the target
 * vertices [w nt / W, (w + 1) nt / W) and goes over every triangle in triangle order, adding the
 * terms of those with a corner it owns into its own vertices' sums (a triangle across two ranges is
 * computed by both). So every vertex's sum is made in triangle order, exactly as rhs_serial makes it.
 * The virtual edges' offsets are further items of the same loop, then the rows in a loop of their
 * own. Not in the gradient mode, whose edges read the triangles' gradients. */
typedef struct {
    const rhs_job *j;
    uint32_t ranges; /* vertex ranges: items 0 .. ranges - 1; edge chunks after them */
} split_job;

VEBS__WIDE_VECTORS static void split_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const split_job *sj = arg;
    const rhs_job *j = sj->j;
    uint32_t nt = j->s->target->topo->vertex_count;
    (void)worker;
    for (uint32_t item = begin; item < end; item++) {
        if (item >= sj->ranges) {
            uint32_t first = (item - sj->ranges) * EDGE_CHUNK, last = first + EDGE_CHUNK;
            vedge_offsets_lanes(j, first, last < j->sys->edge_count ? last : j->sys->edge_count, 1);
        } else {
            vertex_sums(j, 1, (uint32_t)((uint64_t)nt * item / sj->ranges),
                        (uint32_t)((uint64_t)nt * (item + 1) / sj->ranges));
        }
    }
}

VEBS__WIDE_VECTORS static void rows_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const rhs_job *j = arg;
    (void)worker;
    for (uint32_t r = begin; r < end; r++)
        finish_row(j, r, 1, j->terms + 3 * (size_t)j->sys->vertex_of[r]);
}

/* Every index is computed alone, so the serial path (a worker that already has shapes of its own)
 * gives the same bits as the parallel one. */
static VEBS__WIDE_VECTORS void rhs_one(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape,
                                        vebs__rhs_scratch *scratch, int32_t parallel, const uint32_t *position,
                                        double *b, size_t column_stride)
{
    rhs_job j = one_shape_job(s, sys, shape);
    j.gradients = scratch->gradient_offsets, j.offsets = scratch->edge_offsets;
    if (shape->edge_offsets) /* given (the rig's): read, never written */
        j.offsets = (double *)shape->edge_offsets;
    j.b = b, j.position = position, j.column_stride = column_stride;
    if (parallel && j.gradients == NULL) {
        j.terms = scratch->vertex_sums;
        uint32_t edge_chunks = shape->edge_offsets ? 0 : (sys->edge_count + EDGE_CHUNK - 1) / EDGE_CHUNK;
        split_job sj = {&j, vebs__parallel_workers(s->base.ctx, s->target->topo->vertex_count, 4096)};
        vebs__parallel_for(s->base.ctx, sj.ranges + edge_chunks, 1, split_range, &sj);
        vebs__parallel_for(s->base.ctx, sys->unknown_count, 2048, rows_range, &j);
        return;
    }
    if (parallel) {
        j.terms = scratch->corner_terms;
        vebs__parallel_for(s->base.ctx, s->target->topo->triangle_count, 4096, triangle_terms_range, &j);
        if (shape->edge_offsets == NULL)
            vebs__parallel_for(s->base.ctx, sys->edge_count, EDGE_CHUNK, vedge_offsets_range, &j);
        vebs__parallel_for(s->base.ctx, sys->unknown_count, 2048, rhs_range, &j);
        return;
    }
    j.terms = scratch->vertex_sums;
    rhs_serial(&j, 1);
}

void vebs__rhs(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape, vebs__rhs_scratch *scratch,
               int32_t parallel, const uint32_t *position, double *b, size_t column_stride)
{
    rhs_one(s, sys, shape, scratch, parallel, position, b, column_stride);
}

/* Lanes apply to groups of more than one shape without given gradients outside the gradient mode;
 * the others are built one at a time as each is loaded. */
int32_t vebs__rhs_queue(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape, uint32_t lane,
                        uint32_t count, vebs__rhs_scratch *scratch, const uint32_t *position, double *b,
                        size_t column_stride)
{
    if (count == 1 || shape->gradients || shape->edge_offsets || scratch->gradient_offsets) {
        vebs__rhs(s, sys, shape, scratch, 0, position, b, column_stride);
        return 0;
    }
    size_t values = 3 * (size_t)s->source->topo->vertex_count;
    for (size_t i = 0; i < values; i++) {
        scratch->source[i * LANES + lane] = shape->source[i];
        scratch->displacement[i * LANES + lane] = shape->displacement[i];
    }
    return 1;
}

static VEBS__WIDE_VECTORS void rhs_lanes(const rhs_job *j) { rhs_serial(j, LANES); }

void vebs__rhs_lanes(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shapes, uint32_t count,
                     vebs__rhs_scratch *scratch, const uint32_t *position, double *b, size_t column_stride,
                     size_t shape_stride)
{
    rhs_job j = {s, sys, shapes, count, LANES, scratch->source, scratch->displacement, scratch->vertex_sums, NULL,
                 scratch->edge_offsets, b, position, column_stride, shape_stride};
    rhs_lanes(&j);
}
