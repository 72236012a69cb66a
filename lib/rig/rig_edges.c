/* Example-based rigging's virtual-edge targets from the examples. In the transfer a virtual edge
 * e = (a, b) pulls the target's edge vector x_a - x_b towards g_e = e0 + o_e, the offset o_e following
 * the template shape's gap motion (the solver's mode, lib/transfer/rhs.c). In the rig the examples
 * show how this person's gaps move, and a target that follows the template's motion overrides them
 * where the two differ (the mouth). So the edge offsets are fitted like the frames
 * (rig.c), per edge e over the examples j and the used shapes i:
 *
 *     E_e(o) = sum_j | y_je - sum_i w_ji o_ie |^2 + beta sum_i c_ie | o_ie - p_ie |^2,
 *
 * y_je = (S_j,a - S_j,b) - e0 the example's edge change, p_ie the solver mode's offset from the
 * template shape A_i (what the transfer uses), c_ie = ((1 + delta) / (kappa + delta))^theta with
 * delta = |p_ie| / h (h the target's mean edge), the frames' stiffness with the edge change in mean
 * edges: hard where the template leaves the gap alone, soft where it moves it. A shape no example uses
 * keeps o_ie = p_ie.
 *
 * The examples may close a gap through the other layer (a thin-cheeked person's examples penetrate),
 * so a used shape's fitted target keeps a floor, measured across the layers: u is the mean of the
 * unit rest normals of B0 at a and b, each turned to point along e0 (from b's layer to a's). The
 * template shape keeps the relative gap r = ((p'_a - p'_b) . u) / ((p_a - p_b) . u) along u (p and p'
 * the corresponding points on the template's rest and on A_i). Where both dot products are positive
 * (the template's layers stay apart at this pair), the target keeps at least f min(r, 1) (e0 . u),
 * f = VEBS_RIG_VE_FLOOR: when (e0 + o) . u is below it, o gains the difference along u, which leaves
 * the fitted sliding (across u) as it is. Where the template's own pair crosses along u (parts that
 * slide past each other, such as the teeth and the mouth socket when the jaw opens), there is no
 * floor: the examples' motion is followed there. A shape no example uses keeps the prior, which is
 * the transfer's target. */
#include "base/parallel.h"
#include "rig/rig.h"

#include <math.h>
#include <string.h>

/* The displacement of target vertex v's corresponding point in the template shape `positions`. */
static void point_displacement(const vebs_rig *rig, const double *positions, uint32_t v, double *d)
{
    double moved[3], rest[3];
    vebs__corr_point(vebs__solver_corr(rig->solver), positions, v, moved);
    vebs__corr_point(vebs__solver_corr(rig->solver), vebs__solver_source(rig->solver)->positions, v, rest);
    for (int c = 0; c < 3; c++)
        d[c] = moved[c] - rest[c];
}

static void edge_prior(const vebs_rig *rig, const vebs__rig_elements *set, uint32_t e, uint32_t shape, double *p,
                       double *c)
{
    uint32_t a = set->edges[2 * (size_t)e], b = set->edges[2 * (size_t)e + 1];
    const double *ai = rig->shapes[shape]->positions;
    double da[3], db[3];
    point_displacement(rig, ai, a, da);
    point_displacement(rig, ai, b, db);
    vebs__vedge_offset(rig->solver, vebs__solver_mode(rig->solver), a, b, da, db, p);
    *c = vebs__rig_stiffness(rig, sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) / vebs__solver_mean_edge(rig->solver));
}

static void edge_residuals(const vebs_rig *rig, const vebs__rig_elements *set, uint32_t e, double *r)
{
    size_t a = 3 * (size_t)set->edges[2 * (size_t)e], b = 3 * (size_t)set->edges[2 * (size_t)e + 1];
    const double *x0 = vebs__solver_target(rig->solver)->positions;
    uint32_t m = rig->example_count;
    for (uint32_t j = 0; j < m; j++) {
        const double *x = rig->examples[j]->positions;
        for (int q = 0; q < 3; q++)
            r[(size_t)q * m + j] = (x[a + q] - x[b + q]) - (x0[a + q] - x0[b + q]);
    }
}

void vebs__rig_edge_elements(const vebs_rig *rig, vebs__rig_elements *set)
{
    const vebs__system *sys = vebs__solver_system(rig->solver);
    *set = (vebs__rig_elements){sys->edge_count, 3, NULL, sys->edges, edge_prior, edge_residuals};
}

typedef struct {
    const vebs_rig *rig;
    const vebs__rig_fit *fit;
    uint32_t shape;
    double *offsets;
} target_job;

/* The floor of edge e = (a, b) for the template shape `positions` (see the top of the file): u (unit)
 * and the least (e0 + o) . u, or 0 when the edge has no floor (no normal, or the template's own gap
 * does not stay open along u). */
static int edge_floor(const vebs_rig *rig, uint32_t a, uint32_t b, const double *positions, double *u, double *least)
{
    const vebs_solver *solver = rig->solver;
    const double *x0 = vebs__solver_target(solver)->positions, *a0 = vebs__solver_source(solver)->positions;
    const double *na = rig->target_normals + 3 * (size_t)a, *nb = rig->target_normals + 3 * (size_t)b;
    double e0[3], sa = 0, sb = 0, length = 0;
    for (int q = 0; q < 3; q++) {
        e0[q] = x0[3 * (size_t)a + q] - x0[3 * (size_t)b + q];
        sa += e0[q] * na[q], sb += e0[q] * nb[q];
    }
    for (int q = 0; q < 3; q++) {
        u[q] = (sa < 0 ? -na[q] : na[q]) + (sb < 0 ? -nb[q] : nb[q]);
        length += u[q] * u[q];
    }
    if (length == 0)
        return 0;
    length = sqrt(length);
    double pa[3], pb[3], qa[3], qb[3], rest = 0, before = 0, after = 0;
    vebs__corr_point(vebs__solver_corr(solver), a0, a, pa);
    vebs__corr_point(vebs__solver_corr(solver), a0, b, pb);
    vebs__corr_point(vebs__solver_corr(solver), positions, a, qa);
    vebs__corr_point(vebs__solver_corr(solver), positions, b, qb);
    for (int q = 0; q < 3; q++) {
        u[q] /= length;
        rest += e0[q] * u[q];
        before += (pa[q] - pb[q]) * u[q];
        after += (qa[q] - qb[q]) * u[q];
    }
    if (before <= 0 || after <= 0)
        return 0;
    *least = rig->ve_floor * rest * (after < before ? after / before : 1);
    return 1;
}

static void target_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const target_job *job = arg;
    const vebs__rig_fit *fit = job->fit;
    const double *x0 = vebs__solver_target(job->rig->solver)->positions;
    const double *positions = job->rig->shapes[job->shape]->positions;
    int used = fit->row_of[job->shape] != UINT32_MAX;
    (void)worker;
    for (uint32_t e = begin; e < end; e++) {
        double *o = job->offsets + 3 * (size_t)e, u[3], least = 0, now = 0;
        vebs__rig_offset(job->rig, fit, e, job->shape, o);
        uint32_t a = fit->set->edges[2 * (size_t)e], b = fit->set->edges[2 * (size_t)e + 1];
        if (!used || !edge_floor(job->rig, a, b, positions, u, &least))
            continue;
        for (int q = 0; q < 3; q++)
            now += (x0[3 * (size_t)a + q] - x0[3 * (size_t)b + q] + o[q]) * u[q];
        if (now < least)
            for (int q = 0; q < 3; q++)
                o[q] += (least - now) * u[q];
    }
}

void vebs__rig_edge_targets(const vebs_rig *rig, const vebs__rig_fit *fit, uint32_t shape, double *offsets)
{
    target_job job = {rig, fit, shape, offsets};
    vebs__parallel_for(rig->base.ctx, fit->set->count, 1024, target_range, &job);
}
