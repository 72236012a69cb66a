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
 * u = 0 exactly and the result's rounding does not grow with the mesh's distance from the origin. */

int32_t vebs__rhs_scratch_alloc(const vebs_solver *s, const vebs__system *sys, vebs__rhs_scratch *scratch)
{
    uint32_t m = s->target->topo->triangle_count;
    int gradient_mode = s->mode == VEBS_VE_MODE_GRADIENT && sys->edge_count > 0;
    memset(scratch, 0, sizeof *scratch);
    scratch->corner_terms = vebs__malloc_array(s->base.ctx, 9 * (size_t)m, sizeof(double));
    scratch->vertex_sums = vebs__malloc_array(s->base.ctx, 3 * (size_t)s->target->topo->vertex_count, sizeof(double));
    scratch->edge_offsets = vebs__malloc_array(s->base.ctx, 3 * (size_t)(sys->edge_count ? sys->edge_count : 1),
                                               sizeof(double));
    if (gradient_mode)
        scratch->gradient_offsets = vebs__malloc_array(s->base.ctx, 9 * (size_t)m, sizeof(double));
    if (!scratch->corner_terms || !scratch->vertex_sums || !scratch->edge_offsets || (gradient_mode && !scratch->gradient_offsets)) {
        vebs__rhs_scratch_free(s, scratch);
        return vebs__out_of_memory("the right-hand side's scratch");
    }
    return VEBS_OK;
}

void vebs__rhs_scratch_free(const vebs_solver *s, vebs__rhs_scratch *scratch)
{
    vebs__free(s->base.ctx, scratch->corner_terms);
    vebs__free(s->base.ctx, scratch->vertex_sums);
    vebs__free(s->base.ctx, scratch->gradient_offsets);
    vebs__free(s->base.ctx, scratch->edge_offsets);
    memset(scratch, 0, sizeof *scratch);
}

typedef struct {
    const vebs_solver *s;
    const vebs__system *sys;
    const vebs__shape *shape;
    const vebs__rhs_scratch *scratch;
    double *gradients; /* D_t out (may be NULL) */
    double *out;
    const uint32_t *position; /* row r of b goes to out[position[r] + c * column_stride] */
    size_t column_stride;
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

/* Per triangle, in triangle order: the transfer term's share of each corner's row,
 * corner_terms[3 (3t + i) + c] = q_i . D_t[c,:], from the source frame changes and the pair operators
 * (solver.c: q_i . (S - I)[c,:] = ((V' - V) W)[c][i]), or from D_t itself when gradients are given or
 * the gradient mode needs D_t. */
static void triangle_terms(const rhs_job *j, uint32_t t, double *out)
{
    const vebs_solver *s = j->s;
    const vebs__shape *shape = j->shape;
    const uint32_t *source_triangles = s->source->topo->triangles;
    if (shape->gradients || j->gradients) {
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
    memset(out, 0, 9 * sizeof *out);
    for (uint32_t p = s->pair_start[t]; p < s->pair_start[t + 1]; p++) {
        uint32_t src = s->pair_source[p];
        if (src == VEBS__CORR_IDENTITY_SOURCE)
            continue;
        const double *w = s->pair_operator + 9 * (size_t)p;
        double v[9];
        vebs__frame_change(shape->source, shape->displacement, source_triangles + 3 * (size_t)src,
                           s->source_fourth + 3 * (size_t)src, v);
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++)
                out[3 * i + c] += v[3 * c] * w[i] + v[3 * c + 1] * w[3 + i] + v[3 * c + 2] * w[6 + i];
    }
}

static void triangle_terms_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const rhs_job *j = arg;
    (void)worker;
    for (uint32_t t = begin; t < end; t++)
        triangle_terms(j, t, j->scratch->corner_terms + 9 * (size_t)t);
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
 * ratio = 1 when |u0| = 0. */
static void vedge_offsets_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const rhs_job *j = arg;
    const vebs_solver *s = j->s;
    const double *x0 = s->target->positions;
    (void)worker;
    for (uint32_t e = begin; e < end; e++) {
        uint32_t a = j->sys->edges[2 * (size_t)e], b = j->sys->edges[2 * (size_t)e + 1];
        double e0[3], *g = j->out + 3 * (size_t)e;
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
        double da[3], db[3];
        vebs__corr_point(s->corr, j->shape->displacement, a, da);
        vebs__corr_point(s->corr, j->shape->displacement, b, db);
        vebs__vedge_offset(s, s->mode, a, b, da, db, g);
    }
}

void vebs__vedge_offset(const vebs_solver *s, int32_t mode, uint32_t a, uint32_t b, const double *da,
                        const double *db, double *g)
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
    double ratio = u0u0 > e0e0 ? sqrt(e0e0 / u0u0) : 1;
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

void vebs__vedge_offsets(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape,
                         double *gradient_offsets, double *offsets)
{
    rhs_job j = {s, sys, shape, NULL, gradient_offsets, offsets, NULL, 0};
    vebs__parallel_for(s->base.ctx, sys->edge_count, 512, vedge_offsets_range, &j);
}

void vebs__default_pin(const vebs_solver *s, const double *displacement, uint32_t v, double *xyz)
{
    double moved[3];
    vebs__corr_point(s->corr, displacement, v, moved);
    for (int c = 0; c < 3; c++)
        xyz[c] = s->target->positions[3 * (size_t)v + c] + moved[c];
}

/* Row r (vertex v) of b - H x0: sum over v's corners of their transfer terms + sum over v's edges of
 * +-w_e (g_e - e0) (the shape's given offsets, or the mode's) + w delta_v - sum over pinned columns H_rp (x_p - x0_p). One row per index, summed
 * in a fixed order, so the result does not depend on the thread count. */
/* Row r after its corners' sum `acc`: the edges', the anchor's and the pinned columns' terms, then
 * the row written out. */
static void finish_row(const rhs_job *j, uint32_t r, double *acc)
{
    const vebs_solver *s = j->s;
    const vebs__system *sys = j->sys;
    const double *offsets = j->shape->edge_offsets ? j->shape->edge_offsets : j->scratch->edge_offsets;
    const double *x0 = s->target->positions;
    uint32_t v = sys->vertex_of[r];
    for (uint32_t i = sys->vertex_edge_start[v]; i < sys->vertex_edge_start[v + 1]; i++) {
        uint32_t e = sys->vertex_edges[i] / 2;
        double w = sys->vertex_edges[i] % 2 ? -sys->edge_weight[e] : sys->edge_weight[e];
        for (int c = 0; c < 3; c++)
            acc[c] += w * offsets[3 * (size_t)e + c];
    }
    if (sys->anchor_weight > 0) {
        double delta[3];
        vebs__corr_point(s->corr, j->shape->displacement, v, delta);
        for (int c = 0; c < 3; c++)
            acc[c] += sys->anchor_weight * delta[c];
    }
    for (uint32_t i = sys->pin_start[r]; i < sys->pin_start[r + 1]; i++) {
        uint32_t p = s->pins[sys->pin_slot[i]];
        for (int c = 0; c < 3; c++)
            acc[c] -= sys->pin_value[i] * (j->shape->pins[3 * (size_t)sys->pin_slot[i] + c] - x0[3 * (size_t)p + c]);
    }
    for (int c = 0; c < 3; c++)
        j->out[j->position[r] + c * j->column_stride] = acc[c];
}

static void rhs_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const rhs_job *j = arg;
    const vebs_solver *s = j->s;
    const double *terms = j->scratch->corner_terms;
    (void)worker;
    for (uint32_t r = begin; r < end; r++) {
        uint32_t v = j->sys->vertex_of[r];
        double acc[3] = {0, 0, 0};
        for (uint32_t i = s->corner_start[v]; i < s->corner_start[v + 1]; i++) {
            const double *term = terms + 3 * (size_t)s->corners[i];
            acc[0] += term[0], acc[1] += term[1], acc[2] += term[2];
        }
        finish_row(j, r, acc);
    }
}

/* Every index is computed alone, so the serial path (a worker that already has a shape of its own)
 * gives the same bits as the parallel one. The serial path adds each triangle's terms into its
 * corners' vertex sums as it makes them, in triangle order, which is the order of every vertex's
 * corner list (geometry/incidence.h): the same sums in the same order as the gather, without the
 * 9-per-triangle array written and read back at random. */
void vebs__rhs(const vebs_solver *s, const vebs__system *sys, const vebs__shape *shape, vebs__rhs_scratch *scratch,
               int32_t parallel, const uint32_t *position, double *b, size_t column_stride)
{
    uint32_t m = s->target->topo->triangle_count;
    rhs_job j = {s, sys, shape, scratch, scratch->gradient_offsets, scratch->edge_offsets, NULL, 0};
    rhs_job rows = {s, sys, shape, scratch, NULL, b, position, column_stride};
    if (parallel) {
        vebs__parallel_for(s->base.ctx, m, 4096, triangle_terms_range, &j);
        if (shape->edge_offsets == NULL)
            vebs__parallel_for(s->base.ctx, sys->edge_count, 512, vedge_offsets_range, &j);
        vebs__parallel_for(s->base.ctx, sys->unknown_count, 2048, rhs_range, &rows);
        return;
    }
    const uint32_t *triangles = s->target->topo->triangles;
    double *sums = scratch->vertex_sums;
    memset(sums, 0, 3 * (size_t)s->target->topo->vertex_count * sizeof *sums);
    for (uint32_t t = 0; t < m; t++) {
        double terms[9];
        triangle_terms(&j, t, terms);
        for (int i = 0; i < 3; i++) {
            double *sum = sums + 3 * (size_t)triangles[3 * (size_t)t + i];
            sum[0] += terms[3 * i], sum[1] += terms[3 * i + 1], sum[2] += terms[3 * i + 2];
        }
    }
    if (shape->edge_offsets == NULL)
        vedge_offsets_range(&j, 0, sys->edge_count, 0);
    for (uint32_t r = 0; r < sys->unknown_count; r++)
        finish_row(&rows, r, sums + 3 * (size_t)sys->vertex_of[r]);
}
