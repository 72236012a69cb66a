/* The normal equations of the transfer energy (docs/energy.md): the matrix H = A^T A once per
 * assembly (here), the right-hand side A^T b once per shape (rhs.c). The three coordinates separate,
 * so one matrix serves x, y and z.
 *
 *   E(x) = sum_(s,t) || S_s - T_t(x) ||_F^2
 *        + alpha * sum_e || (x_a - x_b) - g_e ||^2 / |e0|^2
 *        + eps * sum_v || x_v - (x0_v + delta_v) ||^2 / h^2
 *
 * Transfer term. T_t = X_t V_t^-1, X_t = [x2 - x1, x3 - x1, x4 - x1]. Row c of T_t (coordinate c) is
 * x1 q1 + x2 q2 + x3 q3 + (x4 - x1) r3 (geometry/gradients.h): q_i in the triangle's plane, r3 along its
 * normal. The fourth vertex x4 of target triangle t appears in t's pairs alone, so it is eliminated
 * exactly: minimising over x4 removes the normal component of every residual, and the k_t pairs on t
 * leave, per coordinate, k_t || sum_i x_i q_i - Sbar_t[c,:] ||^2 up to a constant that does not depend
 * on x, with Sbar_t = (1 / k_t) sum over the pairs of S_s (q_i . n = 0). Hence
 *     H_ij += k_t q_i . q_j,   b_i += q_i . R_t[c,:],   R_t = sum over t's pairs of S_s.
 * The minimiser x is the minimiser of the full energy in (x, x4); x4 would be x1 plus the normal part
 * of the residual and is not computed.
 *
 * Virtual-edge term, w_e = alpha / |e0|^2:
 *     H_aa += w_e, H_bb += w_e, H_ab -= w_e,   b_a += w_e g_e, b_b -= w_e g_e.
 * Anchor term, w = eps / h^2:   H_vv += w,   b_v += w (x0_v + delta_v).
 * Pinned vertices are not unknowns: their columns move to the right-hand side, b_r -= H_rp x_p. */
#include "base/union_find.h"
#include "geometry/mesh.h"
#include "transfer/solver.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A virtual edge whose rest length is below this fraction of h is left out (its weight 1/|e0|^2
 * would be unbounded). */
#define MIN_EDGE_FRACTION 1e-9

void vebs__system_free(vebs_context *ctx, vebs__system *sys)
{
    if (sys == NULL)
        return;
    vebs__free(ctx, sys->unknown_of);
    vebs__free(ctx, sys->vertex_of);
    vebs__free(ctx, sys->pin_start);
    vebs__free(ctx, sys->pin_slot);
    vebs__free(ctx, sys->pin_value);
    vebs__free(ctx, sys->edges);
    vebs__free(ctx, sys->edge_weight);
    vebs__free(ctx, sys->vertex_edge_start);
    vebs__free(ctx, sys->vertex_edges);
    vebs__cholmod_destroy(sys->factor);
    vebs__free(ctx, sys);
}

/* ---- Matrix entries -------------------------------------------------------------------------- */

/* Visits every entry H_uv (target vertices u, v, both orders for u != v) of the full matrix before
 * pins are eliminated, in a fixed order: triangles, virtual edges, anchors. */
typedef void (*entry_fn)(void *arg, uint32_t u, uint32_t v, double value);

static void for_each_entry(const vebs_solver *s, const vebs__system *sys, entry_fn fn, void *arg)
{
    const vebs__topology *topo = s->target->topo;
    for (uint32_t t = 0; t < topo->triangle_count; t++) {
        double k = s->target_weight[t];
        if (k == 0)
            continue;
        const uint32_t *tri = topo->triangles + 3 * (size_t)t;
        const double *q = s->target_operator + 9 * (size_t)t;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                fn(arg, tri[i], tri[j],
                   k * (q[3 * i] * q[3 * j] + q[3 * i + 1] * q[3 * j + 1] + q[3 * i + 2] * q[3 * j + 2]));
    }
    for (uint32_t e = 0; e < sys->edge_count; e++) {
        uint32_t a = sys->edges[2 * (size_t)e], b = sys->edges[2 * (size_t)e + 1];
        double w = sys->edge_weight[e];
        fn(arg, a, a, w);
        fn(arg, b, b, w);
        fn(arg, a, b, -w);
        fn(arg, b, a, -w);
    }
    if (sys->anchor_weight > 0)
        for (uint32_t v = 0; v < topo->vertex_count; v++)
            fn(arg, v, v, sys->anchor_weight);
}

/* The upper triangle over the unknowns, in compressed columns, built in passes over the entries. */
typedef struct {
    const vebs__system *sys;
    const uint32_t *pin_slot_of; /* per vertex: its pin slot, or UINT32_MAX */
    int32_t *column_start;       /* unknown_count + 1 */
    int32_t *row;
    double *value;
    size_t *cursor;              /* per column (pattern) or per unknown (pins) */
    uint32_t *pin_slot;
    double *pin_value;
} matrix_build;

static void count_upper(void *arg, uint32_t u, uint32_t v, double value)
{
    matrix_build *m = arg;
    uint32_t ru = m->sys->unknown_of[u], rv = m->sys->unknown_of[v];
    (void)value;
    if (ru != UINT32_MAX && rv != UINT32_MAX && ru < rv)
        m->cursor[rv]++;
}

static void fill_upper(void *arg, uint32_t u, uint32_t v, double value)
{
    matrix_build *m = arg;
    uint32_t ru = m->sys->unknown_of[u], rv = m->sys->unknown_of[v];
    (void)value;
    if (ru != UINT32_MAX && rv != UINT32_MAX && ru < rv)
        m->row[m->cursor[rv]++] = (int32_t)ru;
}

static void add_upper(void *arg, uint32_t u, uint32_t v, double value)
{
    matrix_build *m = arg;
    uint32_t ru = m->sys->unknown_of[u], rv = m->sys->unknown_of[v];
    if (ru == UINT32_MAX || rv == UINT32_MAX || ru > rv)
        return;
    /* Binary search of row ru in the sorted column rv. */
    int32_t lo = m->column_start[rv], hi = m->column_start[rv + 1] - 1;
    while (lo < hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (m->row[mid] < (int32_t)ru)
            lo = mid + 1;
        else
            hi = mid;
    }
    m->value[lo] += value;
}

static void count_pins(void *arg, uint32_t u, uint32_t v, double value)
{
    matrix_build *m = arg;
    uint32_t ru = m->sys->unknown_of[u];
    (void)value;
    if (ru != UINT32_MAX && m->pin_slot_of[v] != UINT32_MAX)
        m->cursor[ru]++;
}

static void fill_pins(void *arg, uint32_t u, uint32_t v, double value)
{
    matrix_build *m = arg;
    uint32_t ru = m->sys->unknown_of[u];
    if (ru != UINT32_MAX && m->pin_slot_of[v] != UINT32_MAX) {
        size_t i = m->cursor[ru]++;
        m->pin_slot[i] = m->pin_slot_of[v];
        m->pin_value[i] = value;
    }
}

static int compare_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* Pattern: every column holds its diagonal and the distinct rows above it that some entry touches. */
static int32_t build_pattern(vebs_context *ctx, const vebs_solver *s, matrix_build *m)
{
    uint32_t n = m->sys->unknown_count;
    m->cursor = vebs__calloc(ctx, (size_t)n + 1, sizeof *m->cursor);
    m->column_start = vebs__malloc_array(ctx, (size_t)n + 1, sizeof *m->column_start);
    if (!m->cursor || !m->column_start)
        return vebs__out_of_memory("the system matrix's columns");
    for_each_entry(s, m->sys, count_upper, m);
    size_t total = 0;
    for (uint32_t j = 0; j < n; j++) {
        size_t c = m->cursor[j] + 1; /* + the diagonal */
        m->cursor[j] = total;
        total += c;
    }
    if (total > INT32_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "the system matrix has %zu entries, beyond 32-bit indices", total);
    m->row = vebs__malloc_array(ctx, total ? total : 1, sizeof *m->row);
    if (!m->row)
        return vebs__out_of_memory("the system matrix's rows");
    size_t *first = vebs__malloc_array(ctx, (size_t)n + 1, sizeof *first);
    if (!first)
        return vebs__out_of_memory("the system matrix's columns");
    memcpy(first, m->cursor, (size_t)n * sizeof *first);
    first[n] = total;
    for_each_entry(s, m->sys, fill_upper, m);
    /* Sort each column, append the diagonal, drop repeats, and compact. */
    size_t out = 0;
    for (uint32_t j = 0; j < n; j++) {
        int32_t *col = m->row + first[j];
        size_t count = m->cursor[j] - first[j];
        col[count++] = (int32_t)j;
        qsort(col, count, sizeof *col, compare_i32);
        m->column_start[j] = (int32_t)out;
        for (size_t i = 0; i < count; i++)
            if (i == 0 || col[i] != col[i - 1])
                m->row[out++] = col[i];
    }
    m->column_start[n] = (int32_t)out;
    vebs__free(ctx, first);
    m->value = vebs__calloc(ctx, out ? out : 1, sizeof *m->value);
    if (!m->value)
        return vebs__out_of_memory("the system matrix's values");
    for_each_entry(s, m->sys, add_upper, m);
    return VEBS_OK;
}

/* The columns of pinned vertices, per unknown: [pin_start[r], pin_start[r+1]). */
static int32_t build_pin_columns(vebs_context *ctx, const vebs_solver *s, vebs__system *sys, matrix_build *m)
{
    uint32_t n = sys->unknown_count;
    memset(m->cursor, 0, ((size_t)n + 1) * sizeof *m->cursor);
    for_each_entry(s, sys, count_pins, m);
    sys->pin_start = vebs__malloc_array(ctx, (size_t)n + 1, sizeof *sys->pin_start);
    if (!sys->pin_start)
        return vebs__out_of_memory("the pinned columns");
    size_t total = 0;
    for (uint32_t r = 0; r < n; r++) {
        size_t c = m->cursor[r];
        sys->pin_start[r] = (uint32_t)total;
        m->cursor[r] = total;
        total += c;
    }
    if (total > UINT32_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%zu entries couple unknowns to pins, beyond 32-bit indices", total);
    sys->pin_start[n] = (uint32_t)total;
    sys->pin_slot = vebs__malloc_array(ctx, total ? total : 1, sizeof *sys->pin_slot);
    sys->pin_value = vebs__malloc_array(ctx, total ? total : 1, sizeof *sys->pin_value);
    if (!sys->pin_slot || !sys->pin_value)
        return vebs__out_of_memory("the pinned columns");
    m->pin_slot = sys->pin_slot;
    m->pin_value = sys->pin_value;
    for_each_entry(s, sys, fill_pins, m);
    return VEBS_OK;
}

/* ---- Unknowns, edges and the singular case --------------------------------------------------- */

static int32_t number_unknowns(vebs_context *ctx, const vebs_solver *s, vebs__system *sys, uint32_t *pin_slot_of)
{
    uint32_t n = s->target->topo->vertex_count;
    for (uint32_t v = 0; v < n; v++)
        pin_slot_of[v] = UINT32_MAX;
    for (uint32_t i = 0; i < s->pin_count; i++)
        pin_slot_of[s->pins[i]] = i;
    sys->unknown_of = vebs__malloc_array(ctx, n, sizeof *sys->unknown_of);
    sys->vertex_of = vebs__malloc_array(ctx, n - s->pin_count ? n - s->pin_count : 1, sizeof *sys->vertex_of);
    if (!sys->unknown_of || !sys->vertex_of)
        return vebs__out_of_memory("the unknowns");
    uint32_t r = 0;
    for (uint32_t v = 0; v < n; v++) {
        sys->unknown_of[v] = pin_slot_of[v] == UINT32_MAX ? r : UINT32_MAX;
        if (pin_slot_of[v] == UINT32_MAX)
            sys->vertex_of[r++] = v;
    }
    sys->unknown_count = r;
    return VEBS_OK;
}

/* Virtual edges enter with w_e = alpha / |e0|^2; none when alpha = 0. */
static int32_t collect_edges(vebs_context *ctx, const vebs_solver *s, vebs__system *sys)
{
    uint32_t n = s->target->topo->vertex_count;
    const double *x0 = s->target->positions;
    double min_length = MIN_EDGE_FRACTION * s->mean_edge;
    uint32_t count = s->alpha > 0 ? s->vedge_count : 0;
    sys->edges = vebs__malloc_array(ctx, 2 * (size_t)(count ? count : 1), sizeof *sys->edges);
    sys->edge_weight = vebs__malloc_array(ctx, count ? count : 1, sizeof *sys->edge_weight);
    sys->vertex_edge_start = vebs__calloc(ctx, (size_t)n + 1, sizeof *sys->vertex_edge_start);
    sys->vertex_edges = vebs__malloc_array(ctx, 2 * (size_t)(count ? count : 1), sizeof *sys->vertex_edges);
    if (!sys->edges || !sys->edge_weight || !sys->vertex_edge_start || !sys->vertex_edges)
        return vebs__out_of_memory("the virtual edges of the system");
    uint32_t kept = 0;
    for (uint32_t e = 0; e < count; e++) {
        uint32_t a = s->vedges[2 * (size_t)e], b = s->vedges[2 * (size_t)e + 1];
        const double *pa = x0 + 3 * (size_t)a, *pb = x0 + 3 * (size_t)b;
        double d2 = (pa[0] - pb[0]) * (pa[0] - pb[0]) + (pa[1] - pb[1]) * (pa[1] - pb[1]) +
                    (pa[2] - pb[2]) * (pa[2] - pb[2]);
        if (a == b || !(sqrt(d2) > min_length))
            continue;
        sys->edges[2 * (size_t)kept] = a;
        sys->edges[2 * (size_t)kept + 1] = b;
        sys->edge_weight[kept++] = s->alpha / d2;
    }
    sys->edge_count = kept;
    for (size_t i = 0; i < 2 * (size_t)kept; i++)
        sys->vertex_edge_start[sys->edges[i] + 1]++;
    for (uint32_t v = 0; v < n; v++)
        sys->vertex_edge_start[v + 1] += sys->vertex_edge_start[v];
    for (size_t i = 0; i < 2 * (size_t)kept; i++)
        sys->vertex_edges[sys->vertex_edge_start[sys->edges[i]]++] = (uint32_t)i;
    for (uint32_t v = n; v > 0; v--)
        sys->vertex_edge_start[v] = sys->vertex_edge_start[v - 1];
    sys->vertex_edge_start[0] = 0;
    return VEBS_OK;
}

/* Without the anchor (eps = 0) the energy leaves each connected part's translation free: a part is
 * the closure of the target vertices under included triangles and virtual edges, and it is fixed only
 * when it holds a pinned vertex. Reported before factorizing, naming a vertex of the free part. */
static int32_t check_determined(vebs_context *ctx, const vebs_solver *s, const vebs__system *sys,
                                const uint32_t *pin_slot_of)
{
    if (sys->anchor_weight > 0 || sys->unknown_count == 0)
        return VEBS_OK;
    const vebs__topology *topo = s->target->topo;
    uint32_t n = topo->vertex_count;
    uint32_t *parent = vebs__union_find_create(ctx, n);
    uint8_t *fixed = vebs__calloc(ctx, n, 1);
    if (!parent || !fixed) {
        vebs__free(ctx, parent);
        vebs__free(ctx, fixed);
        return vebs__out_of_memory("the check for undetermined parts");
    }
    for (uint32_t t = 0; t < topo->triangle_count; t++)
        if (s->target_weight[t] != 0) {
            const uint32_t *tri = topo->triangles + 3 * (size_t)t;
            vebs__union_find_unite(parent, tri[0], tri[1]);
            vebs__union_find_unite(parent, tri[0], tri[2]);
        }
    for (uint32_t e = 0; e < sys->edge_count; e++)
        vebs__union_find_unite(parent, sys->edges[2 * (size_t)e], sys->edges[2 * (size_t)e + 1]);
    for (uint32_t v = 0; v < n; v++)
        if (pin_slot_of[v] != UINT32_MAX)
            fixed[vebs__union_find_root(parent, v)] = 1;
    int32_t status = VEBS_OK;
    for (uint32_t v = 0; v < n && status == VEBS_OK; v++)
        if (!fixed[vebs__union_find_root(parent, v)])
            status = vebs__fail(VEBS_ERROR_NOT_POSITIVE_DEFINITE,
                                "with eps = 0 the part of the target holding vertex %u has no pinned vertex, "
                                "so its position is undetermined: set VEBS_SOLVER_EPS > 0 or pin a vertex there",
                                v);
    vebs__free(ctx, parent);
    vebs__free(ctx, fixed);
    return status;
}

/* ---- Assembly -------------------------------------------------------------------------------- */

int32_t vebs__assemble(vebs_solver *s, vebs__system **out)
{
    vebs_context *ctx = s->base.ctx;
    *out = NULL;
    int32_t status = vebs__progress(ctx, VEBS_STAGE_ASSEMBLE, 0);
    if (status != VEBS_OK)
        return status;
    uint32_t n = s->target->topo->vertex_count;
    vebs__system *sys = vebs__calloc(ctx, 1, sizeof *sys);
    uint32_t *pin_slot_of = vebs__malloc_array(ctx, n, sizeof *pin_slot_of);
    matrix_build m;
    memset(&m, 0, sizeof m);
    if (!sys || !pin_slot_of) {
        status = vebs__out_of_memory("the system");
        goto done;
    }
    sys->anchor_weight = s->eps / (s->mean_edge * s->mean_edge);
    m.sys = sys;
    m.pin_slot_of = pin_slot_of;
    if ((status = number_unknowns(ctx, s, sys, pin_slot_of)) != VEBS_OK ||
        (status = collect_edges(ctx, s, sys)) != VEBS_OK ||
        (status = check_determined(ctx, s, sys, pin_slot_of)) != VEBS_OK ||
        (status = build_pattern(ctx, s, &m)) != VEBS_OK || (status = build_pin_columns(ctx, s, sys, &m)) != VEBS_OK ||
        (status = vebs__progress(ctx, VEBS_STAGE_ASSEMBLE, 0.25)) != VEBS_OK)
        goto done;
    if (sys->unknown_count > 0) {
        uint32_t failed = UINT32_MAX;
        status = vebs__cholmod_factorize(ctx, sys->unknown_count, m.column_start, m.row, m.value, &sys->factor,
                                         &failed);
        if (status == VEBS_ERROR_NOT_POSITIVE_DEFINITE && failed < sys->unknown_count)
            status = vebs__fail(status,
                                "the system matrix is not positive definite: the factorization broke down at "
                                "target vertex %u (check for non-finite or extreme rest positions)",
                                sys->vertex_of[failed]);
        if (status != VEBS_OK)
            goto done;
    }
    status = vebs__progress(ctx, VEBS_STAGE_ASSEMBLE, 1);
done:
    vebs__free(ctx, pin_slot_of);
    vebs__free(ctx, m.cursor);
    vebs__free(ctx, m.column_start);
    vebs__free(ctx, m.row);
    vebs__free(ctx, m.value);
    if (status != VEBS_OK)
        vebs__system_free(ctx, sys);
    else
        *out = sys;
    return status;
}
