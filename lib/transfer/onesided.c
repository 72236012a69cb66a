/* One-sided virtual edges: plain transfer, corrected only where a gap closes beyond its floor.
 *
 * For an edge e = (a, b) with target rest vector e0 = x0_a - x0_b, the relative gap of a solution x
 * (displacement u = x - x0) is the gap along e0 against the rest gap,
 *     r_e(x) = (x_a - x_b) . e0 / |e0|^2 = 1 + (u_a - u_b) . e0 / |e0|^2,
 * measured in the target's own frame; its source pair (u0 = p_a - p_b at rest, d the difference of
 * the points' displacements) has r_s = 1 + d . u0 / |u0|^2 in the source's. With r = min(1, r_s), the
 * floor is
 *     f_e = min(r, phi r)            (phi = VEBS_SOLVER_VE_FLOOR)
 * phi times how far the source's own gap stays open, never above phi times the rest gap; where the
 * source's pair passes through (r < 0) the target may pass as deep as the source, no deeper. Only
 * two scalars cross from the source to the target, so no source vector is split against a target
 * direction it does not share (a turned or thicker double layer is measured against itself). Edges
 * shorter than VEBS__ONESIDED_MIN_GAP h join layers in contact (eyelashes on the lids, lips at rest,
 * the mouth socket on the teeth), where a relative gap measures nothing: they have no floor.
 *
 * With x_p the plain transfer (no virtual edges: H_0 x_p = b_0) and t_e >= 0 per edge, the solution
 * minimises the energy of the other modes with g_e = (x_p,a - x_p,b) + t_e e0: every edge holds the
 * plain transfer's relative vector, raised along e0 by t_e (times the rest gap). Since
 * H_all x_p = b_0 + sum_e w_e (x_p,a - x_p,b) (+ on a's row, - on b's), its normal equations are
 *     H_all (x - x_p) = sum_e w_e t_e e0 (+ on a's row, - on b's),     w_e = alpha / |e0|^2,
 * one solve against the shared factor of H_all per right-hand side (x, y and z separate), and
 * t = 0 gives x_p back exactly. The active set A = { e : t_e > 0 } starts from the edges below their
 * floor in x_p, t_e = f_e - r_e(x_p); after each solve every edge still below its floor by more than
 * the tolerance joins A or has its t_e raised, until none is, or the cap. The soft term moves a gap
 * less than asked (its neighbours hold their plain vectors), so the raise is the shortfall divided by
 * the edge's response to its previous raise, the secant (r_k - r_(k-1)) / (t_k - t_(k-1)) capped
 * at 1 (an edge raised for the first time: the mean response of the shape's raised edges, or 1).
 * An edge whose response falls below MIN_RESPONSE is frozen, and no raise takes t_e above
 * MAX_TARGET: where the gap does not open when pushed (a lip rolling over the other) the push stays
 * bounded, and the edge counts as unmet. t only grows, so an edge once active stays active; a shape stops when no
 * edge that may still move is short of its floor. */
#include "transfer/onesided.h"

#include <math.h>
#include <string.h>

/* An edge whose gap answered a raise of its t_e by less than this fraction of it is frozen (never
 * raised again): pushing it harder would only deform its surroundings. */
#define MIN_RESPONSE 0.1
/* No raise takes t_e above this, in rest gaps (the first t_e, the plain solution's shortfall, may be
 * larger). */
#define MAX_TARGET 2.0

void vebs__onesided_floors(const vebs_solver *s, const vebs__system *sys, const double *displacement,
                           double fraction, double *floors)
{
    const double *rest = s->rest_points, *x0 = s->target->positions;
    double min_gap = VEBS__ONESIDED_MIN_GAP * s->mean_edge;
    for (uint32_t e = 0; e < sys->edge_count; e++) {
        uint32_t a = sys->edges[2 * (size_t)e], b = sys->edges[2 * (size_t)e + 1];
        double da[3], db[3], du = 0, uu = 0, ee = 0;
        vebs__corr_point(s->corr, displacement, a, da);
        vebs__corr_point(s->corr, displacement, b, db);
        for (int c = 0; c < 3; c++) {
            double u0 = rest[3 * (size_t)a + c] - rest[3 * (size_t)b + c];
            double e0 = x0[3 * (size_t)a + c] - x0[3 * (size_t)b + c];
            du += (da[c] - db[c]) * u0;
            uu += u0 * u0;
            ee += e0 * e0;
        }
        if (ee < min_gap * min_gap) {
            floors[e] = -HUGE_VAL;
            continue;
        }
        double r = uu > 0 ? 1 + du / uu : 1;
        r = r < 1 ? r : 1;
        floors[e] = r < fraction * r ? r : fraction * r;
    }
}

/* The difference u_a - u_b of one shape's displacement (rows at position[], coordinate columns
 * `stride` apart) along e0 / |e0|^2; a pinned endpoint does not move. */
static double gap_change(const vebs__system *sys, const double *rest, const uint32_t *position, size_t stride,
                         const double *u, uint32_t e)
{
    uint32_t a = sys->edges[2 * (size_t)e], b = sys->edges[2 * (size_t)e + 1];
    uint32_t ra = sys->unknown_of[a], rb = sys->unknown_of[b];
    double dot = 0, ee = 0;
    for (int c = 0; c < 3; c++) {
        double e0 = rest[3 * (size_t)a + c] - rest[3 * (size_t)b + c];
        double ua = ra != UINT32_MAX ? u[c * stride + position[ra]] : 0;
        double ub = rb != UINT32_MAX ? u[c * stride + position[rb]] : 0;
        dot += (ua - ub) * e0;
        ee += e0 * e0;
    }
    return dot / ee;
}

/* Right-hand side sum_e w_e t_e e0 (+ on a's row, - on b's) into 3 columns of y (rows at position[]). */
static void correction_rhs(const vebs__system *sys, const double *rest, const uint32_t *position, size_t stride,
                           const double *t, double *y)
{
    memset(y, 0, 3 * stride * sizeof *y);
    for (uint32_t e = 0; e < sys->edge_count; e++) {
        if (t[e] == 0)
            continue;
        uint32_t a = sys->edges[2 * (size_t)e], b = sys->edges[2 * (size_t)e + 1];
        uint32_t ra = sys->unknown_of[a], rb = sys->unknown_of[b];
        double f = sys->edge_weight[e] * t[e];
        for (int c = 0; c < 3; c++) {
            double e0 = rest[3 * (size_t)a + c] - rest[3 * (size_t)b + c];
            if (ra != UINT32_MAX)
                y[c * stride + position[ra]] += f * e0;
            if (rb != UINT32_MAX)
                y[c * stride + position[rb]] -= f * e0;
        }
    }
}

int32_t vebs__onesided_correct(vebs_context *ctx, const vebs__system *sys, const double *rest,
                               const uint32_t *position, size_t stride, uint32_t count, const double *floors,
                               double *u, double *targets, vebs__onesided_stats *stats)
{
    uint32_t edges = sys->edge_count, n = sys->unknown_count;
    stats->shapes += count;
    if (targets)
        memset(targets, 0, (size_t)edges * count * sizeof *targets);
    if (edges == 0 || n == 0 || count == 0)
        return VEBS_OK;
    double *plain_gap = vebs__malloc_array(ctx, (size_t)edges * count, sizeof *plain_gap);
    double *t = vebs__calloc(ctx, (size_t)edges * count, sizeof *t);
    uint32_t *live = vebs__malloc_array(ctx, count, sizeof *live);
    uint32_t *solves = vebs__calloc(ctx, count, sizeof *solves);
    uint32_t *own = vebs__malloc_array(ctx, n, sizeof *own);
    double *y = vebs__malloc_array(ctx, 3 * (size_t)n * count, sizeof *y);
    double *shortfall = vebs__malloc_array(ctx, edges, sizeof *shortfall);
    double *last_gap = vebs__malloc_array(ctx, (size_t)edges * count, sizeof *last_gap);
    double *last_raise = vebs__malloc_array(ctx, (size_t)edges * count, sizeof *last_raise);
    vebs__cholmod_work *work = NULL;
    int32_t status = VEBS_OK;
    if (!plain_gap || !t || !live || !solves || !own || !y || !shortfall || !last_gap || !last_raise) {
        status = vebs__out_of_memory("the one-sided correction's buffers");
        goto done;
    }
    const int32_t *perm = vebs__cholmod_permutation(sys->factor);
    for (uint32_t i = 0; i < n; i++)
        own[perm[i]] = i;
    /* The plain solution's gaps and the first active set. */
    uint32_t live_count = 0;
    for (uint32_t j = 0; j < count; j++) {
        const double *uj = u + 3 * stride * j, *f = floors + (size_t)edges * j;
        double *g = plain_gap + (size_t)edges * j, *tj = t + (size_t)edges * j;
        int below = 0;
        for (uint32_t e = 0; e < edges; e++) {
            g[e] = 1 + gap_change(sys, rest, position, stride, uj, e);
            if (g[e] < f[e] - VEBS__ONESIDED_TOLERANCE)
                tj[e] = f[e] - g[e], below = 1;
        }
        memcpy(last_gap + (size_t)edges * j, g, edges * sizeof *g);
        memcpy(last_raise + (size_t)edges * j, tj, edges * sizeof *tj);
        if (below)
            live[live_count++] = j;
    }
    stats->corrected += live_count;
    if (live_count > 0)
        status = vebs__cholmod_work_create(sys->factor, &work);
    /* Solve the live shapes together; a shape leaves once every edge meets its floor, and its
     * correction is added to u. */
    for (uint32_t iteration = 0; status == VEBS_OK && live_count > 0; iteration++) {
        for (uint32_t k = 0; k < live_count; k++)
            correction_rhs(sys, rest, own, n, t + (size_t)edges * live[k], y + 3 * (size_t)n * k);
        status = vebs__cholmod_solve_permuted(work, y, 3 * live_count);
        if (status != VEBS_OK)
            break;
        uint32_t kept = 0;
        for (uint32_t k = 0; k < live_count; k++) {
            uint32_t j = live[k];
            const double *yk = y + 3 * (size_t)n * k, *f = floors + (size_t)edges * j;
            const double *g = plain_gap + (size_t)edges * j;
            double *tj = t + (size_t)edges * j, *lg = last_gap + (size_t)edges * j;
            double *lr = last_raise + (size_t)edges * j;
            double response_sum = 0;
            uint32_t raised = 0;
            int below = 0, movable = 0;
            solves[j]++;
            /* Shortfalls; each raised edge's response (in lr; a frozen edge keeps lr < 0) and gap (lg). */
            for (uint32_t e = 0; e < edges; e++) {
                double r = g[e] + gap_change(sys, rest, own, n, yk, e);
                shortfall[e] = r < f[e] - VEBS__ONESIDED_TOLERANCE ? f[e] - r : 0;
                below |= shortfall[e] > 0;
                if (lr[e] > 0) {
                    double response = (r - lg[e]) / lr[e];
                    lr[e] = response < MIN_RESPONSE ? -1 : response > 1 ? 1 : response;
                    if (lr[e] > 0)
                        response_sum += lr[e], raised++;
                }
                movable |= shortfall[e] > 0 && lr[e] >= 0 && tj[e] < MAX_TARGET;
                lg[e] = r;
            }
            if (movable && solves[j] < VEBS__ONESIDED_MAX_ITERATIONS) {
                double mean = raised ? response_sum / raised : 1;
                for (uint32_t e = 0; e < edges; e++) {
                    if (lr[e] < 0)
                        continue;
                    double raise = shortfall[e] > 0 ? shortfall[e] / (lr[e] > 0 ? lr[e] : mean) : 0;
                    raise = tj[e] + raise > MAX_TARGET ? fmax(0, MAX_TARGET - tj[e]) : raise;
                    tj[e] += raise;
                    lr[e] = raise;
                }
                live[kept++] = j;
                continue;
            }
            stats->unmet += below != 0;
            double *uj = u + 3 * stride * j;
            for (int c = 0; c < 3; c++)
                for (uint32_t r = 0; r < n; r++)
                    uj[c * stride + position[r]] += yk[c * (size_t)n + own[r]];
        }
        live_count = kept;
    }
    for (uint32_t j = 0; status == VEBS_OK && j < count; j++) {
        stats->solves += solves[j];
        if (solves[j] > stats->max_solves)
            stats->max_solves = solves[j];
        for (uint32_t e = 0; e < edges; e++)
            stats->active += t[(size_t)edges * j + e] > 0;
    }
done:
    vebs__cholmod_work_destroy(work);
    vebs__free(ctx, plain_gap);
    vebs__free(ctx, live);
    vebs__free(ctx, solves);
    vebs__free(ctx, own);
    vebs__free(ctx, y);
    vebs__free(ctx, shortfall);
    vebs__free(ctx, last_gap);
    vebs__free(ctx, last_raise);
    if (status == VEBS_OK && targets)
        memcpy(targets, t, (size_t)edges * count * sizeof *t);
    vebs__free(ctx, t);
    return status;
}

int32_t vebs__onesided_plain_system(vebs_solver *s, vebs__system **out)
{
    uint32_t edges = s->vedge_count;
    s->vedge_count = 0;
    int32_t status = vebs__assemble(s, out);
    s->vedge_count = edges;
    return status;
}
