/* Marker correspondence, Sumner and Popovic 2004, section 5: the source rest mesh is deformed toward
 * the target by a sequence of linear least-squares solves with the markers as hard constraints, then
 * the triangle pairs and the per-vertex corresponding points are read off the fitted source
 * (corr_pairs.c). Also the options handle and the fit's queries. docs/correspondence.md states the
 * method and its defaults.
 *
 * The unknowns are the deformed source vertices u_v (markers excluded: they are fixed at their target
 * vertex) and one free fourth vertex u_t per source triangle. Triangle t = (1, 2, 3) deforms by the
 * affine map T_t = [u2 - u1, u3 - u1, u_t - u1] V_t^-1, V_t its rest frame with the fourth vertex of
 * geometry/gradients.h. T_t is linear in the unknowns, and row x of T_t involves coordinate x alone, so one
 * matrix serves x, y and z. The energy of a solve is
 *
 *     E = w_S sum_{t, t' sharing an edge} ||T_t - T_t'||_F^2      (smoothness: neighbours deform alike)
 *       + w_I sum_t ||T_t - I||_F^2                                (deformations near the identity)
 *       + w_C sum_{v valid} ||u_v - c_v||^2 / h^2                  (closeness to the target)
 *
 * with c_v the closest valid point of vertex v on the target surface (nearest point of a triangle whose
 * normal lies within 90 degrees of v's deformed normal, within the cut-off distance), taken at the
 * previous solve's positions, and h the mean source rest edge length, so that w_C is independent of the
 * mesh's units (E_S and E_I are dimensionless). The first solve has w_C = 0; the schedule then raises
 * w_C. Only the diagonal of the matrix and the right-hand side change between solves, so the sparsity
 * pattern is fixed: analysed once, refactorized per step. */
#include "base/parallel.h"
#include "base/params.h"
#include "base/union_find.h"
#include "corr/corr_pairs.h"
#include "geometry/closest_point.h"
#include "geometry/edge_triangles.h"
#include "geometry/gradients.h"
#include "geometry/normals.h"
#include "geometry/similarity.h"
#include "numeric/cholmod_factor.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SCHEDULE 64
#define DEFAULT_W_SMOOTH 1.0
#define DEFAULT_W_IDENTITY 0.001
/* The paper raises w_C "from 1.0 to 5000 in four steps". */
static const double DEFAULT_SCHEDULE[] = {1.0, 50.0, 500.0, 5000.0};
/* Default centroid threshold: this many times the larger mean edge length of fitted source and target. */
#define THRESHOLD_EDGES 2.0

/* ---- Options ----------------------------------------------------------------------------------- */

struct vebs_corr_options {
    vebs_context *ctx;
    double w_smooth, w_identity, cutoff, threshold;
    double align; /* VEBS_CORR_OPTION_ALIGN: 1 starts the fit from the source moved by the markers' similarity */
    uint32_t schedule_count;
    double schedule[MAX_SCHEDULE];
};

static void options_defaults(vebs_corr_options *o)
{
    o->w_smooth = DEFAULT_W_SMOOTH;
    o->w_identity = DEFAULT_W_IDENTITY;
    o->cutoff = 0;
    o->threshold = 0;
    o->schedule_count = sizeof DEFAULT_SCHEDULE / sizeof DEFAULT_SCHEDULE[0];
    memcpy(o->schedule, DEFAULT_SCHEDULE, sizeof DEFAULT_SCHEDULE);
}

VEBS_API int32_t vebs_corr_options_create(vebs_context *ctx, vebs_corr_options **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    ctx = vebs__context_or_default(ctx);
    vebs_corr_options *o = vebs__calloc(ctx, 1, sizeof *o);
    if (o == NULL)
        return vebs__out_of_memory("correspondence options");
    o->ctx = ctx;
    vebs__context_retain(ctx);
    options_defaults(o);
    *out = o;
    return VEBS_OK;
}

VEBS_API void vebs_corr_options_destroy(vebs_corr_options *options)
{
    if (options == NULL)
        return;
    vebs_context *ctx = options->ctx;
    vebs__free(ctx, options);
    vebs__context_release(ctx);
}

static const vebs__param PARAMS[] = {
    {VEBS_CORR_OPTION_W_SMOOTH, VEBS__PARAM_F64, "VEBS_CORR_OPTION_W_SMOOTH", 1e-12, 1e12,
     offsetof(vebs_corr_options, w_smooth), 0, NULL},
    {VEBS_CORR_OPTION_W_IDENTITY, VEBS__PARAM_F64, "VEBS_CORR_OPTION_W_IDENTITY", 1e-12, 1e12,
     offsetof(vebs_corr_options, w_identity), 0, NULL},
    {VEBS_CORR_OPTION_CUTOFF, VEBS__PARAM_F64, "VEBS_CORR_OPTION_CUTOFF", 0, 1e300, offsetof(vebs_corr_options, cutoff),
     0, NULL},
    {VEBS_CORR_OPTION_CENTROID_THRESHOLD, VEBS__PARAM_F64, "VEBS_CORR_OPTION_CENTROID_THRESHOLD", 0, 1e300,
     offsetof(vebs_corr_options, threshold), 0, NULL},
    {VEBS_CORR_OPTION_ALIGN, VEBS__PARAM_F64, "VEBS_CORR_OPTION_ALIGN", 0, 1, offsetof(vebs_corr_options, align), 0,
     NULL},
};
static const vebs__param_table TABLE = VEBS__PARAM_TABLE("vebs_corr_options", "options", PARAMS, VEBS__PARAM_F64);

VEBS_API int32_t vebs_corr_options_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    return vebs__param_bounds(&TABLE, key, min_value, max_value);
}

VEBS_API int32_t vebs_corr_options_set_f64(vebs_corr_options *options, int32_t key, double value)
{
    return vebs__param_set_f64(&TABLE, options, key, value, NULL);
}

VEBS_API int32_t vebs_corr_options_get_f64(const vebs_corr_options *options, int32_t key, double *value)
{
    return vebs__param_get_f64(&TABLE, options, key, value, NULL);
}

VEBS_API int32_t vebs_corr_options_set_schedule(vebs_corr_options *options, const double *weights, uint32_t count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(options);
    if (count > MAX_SCHEDULE)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_corr_options_set_schedule: %u steps; at most %d", count,
                          MAX_SCHEDULE);
    if (count > 0)
        VEBS__CHECK_NULL(weights);
    for (uint32_t i = 0; i < count; i++) {
        if (!isfinite(weights[i]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_corr_options_set_schedule: weight %u is not finite", i);
        if (!(weights[i] > 0) || weights[i] > 1e12)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "vebs_corr_options_set_schedule: weight %u is %g; weights lie in (0, 1e12]", i,
                              weights[i]);
    }
    options->schedule_count = count;
    if (count)
        memcpy(options->schedule, weights, count * sizeof *weights);
    return VEBS_OK;
}

VEBS_API int32_t vebs_corr_options_copy_schedule(const vebs_corr_options *options, double *out, uint32_t capacity,
                                                 uint32_t *count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(options);
    VEBS__CHECK_NULL(count);
    *count = options->schedule_count;
    if (out == NULL)
        return VEBS_OK;
    if (capacity < options->schedule_count)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "vebs_corr_options_copy_schedule: %u steps do not fit in %u",
                          options->schedule_count, capacity);
    memcpy(out, options->schedule, options->schedule_count * sizeof *out);
    return VEBS_OK;
}

/* ---- The fit ------------------------------------------------------------------------------------ */

#define KIND_FREE 0   /* an unknown of the system */
#define KIND_MARKER 1 /* fixed at its target vertex */
#define KIND_LOOSE 2  /* in no non-degenerate triangle: only E_C reaches it (u_v = c_v when valid) */

typedef struct {
    int32_t col, row; /* upper triangle: row <= col */
    double value;
} triplet;

typedef struct {
    vebs_context *ctx;
    const vebs_mesh *source, *target;
    const vebs_corr_options *options;
    uint32_t n, m;           /* source vertices, triangles */
    double h;                /* mean source rest edge length */
    uint8_t *kind;           /* per vertex: KIND_* */
    int32_t *unknown;        /* per vertex: its unknown, or -1 */
    int32_t *fourth;         /* per triangle: the unknown of its fourth vertex, or -1 when degenerate */
    double *inverse;         /* V^-1 per triangle (9 each) */
    uint8_t *degenerate;
    uint32_t unknown_count;
    /* The matrix's upper triangle in compressed columns; `base` holds w_S E_S + w_I E_I. */
    int32_t *column_start, *row;
    double *base, *value;
    int32_t *diagonal;       /* per vertex unknown (index < vertex unknowns): position of its diagonal entry */
    uint32_t vertex_unknowns;
    double *rhs_base;        /* 3 columns of unknown_count: E_I's targets and the markers moved over */
    double *rhs;             /* per step */
    uint32_t factorizations; /* numeric factorizations done */
    /* Triplets while assembling. */
    triplet *triplets;
    size_t triplet_count, triplet_capacity;
    /* State of the iteration. */
    double *x;               /* current positions (3 per source vertex) */
    double *normals;         /* current vertex normals */
    double *closest;         /* closest valid target point per vertex (3 each) */
    uint8_t *valid;          /* per vertex: closest point found */
    uint8_t *factored_valid; /* `valid` when the factor was last computed */
    double factored_weight;  /* w_C then (-1 before the first factorization) */
    vebs__bvh target_bvh;
} fit_state;

/* G = D V^-1 with D the 4x3 map from the corners (u1, u2, u3, u4) to the frame's columns: row i of G
 * holds corner i's coefficients in T's three columns, T[x][r] = sum_i G[i][r] u_i[x]. */
static void corner_coefficients(const double *inverse, double *g)
{
    for (int r = 0; r < 3; r++) {
        g[3 + r] = inverse[r];
        g[6 + r] = inverse[3 + r];
        g[9 + r] = inverse[6 + r];
        g[r] = -(inverse[r] + inverse[3 + r] + inverse[6 + r]);
    }
}

/* One least-squares term, weight * sum_x sum_r (sum_i C[i][r] u_i[x] - b[x][r])^2 over k distinct slots:
 * slot i is unknown var[i], or (var[i] < 0) the fixed position fixed[i]. Adds weight * C C^T to the
 * matrix between unknowns and weight * C (b - C_fixed^T u_fixed) to the right-hand side (b NULL: 0). */
static void add_term(fit_state *f, int k, const int32_t *var, const double *const *fixed, const double *c,
                     const double *b, double weight)
{
    for (int i = 0; i < k; i++) {
        if (var[i] < 0)
            continue;
        for (int j = 0; j < k; j++) {
            if (var[j] < var[i])
                continue;
            double s = c[3 * i] * c[3 * j] + c[3 * i + 1] * c[3 * j + 1] + c[3 * i + 2] * c[3 * j + 2];
            triplet *t = &f->triplets[f->triplet_count++];
            t->col = var[j], t->row = var[i], t->value = weight * s;
        }
        for (int x = 0; x < 3; x++) {
            double sum = 0;
            for (int r = 0; r < 3; r++) {
                double target = b ? b[3 * x + r] : 0;
                for (int j = 0; j < k; j++)
                    if (var[j] < 0)
                        target -= c[3 * j + r] * fixed[j][x];
                sum += c[3 * i + r] * target;
            }
            f->rhs_base[(size_t)x * f->unknown_count + (size_t)var[i]] += weight * sum;
        }
    }
}

/* A triangle's four corner slots: its vertices and its fourth vertex. */
static void triangle_slots(const fit_state *f, uint32_t t, int32_t *var, const double **fixed, uint32_t *key)
{
    const uint32_t *tri = f->source->topo->triangles + 3 * (size_t)t;
    for (int k = 0; k < 3; k++) {
        var[k] = f->unknown[tri[k]];
        fixed[k] = f->x + 3 * (size_t)tri[k];
        key[k] = tri[k];
    }
    var[3] = f->fourth[t];
    fixed[3] = NULL;
    key[3] = f->n + t;
}

/* E_I: w_I ||T_t - I||^2, b[x][r] = delta_xr. */
static void add_identity(fit_state *f, uint32_t t)
{
    static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    int32_t var[4];
    const double *fixed[4];
    uint32_t key[4];
    double g[12];
    triangle_slots(f, t, var, fixed, key);
    corner_coefficients(f->inverse + 9 * (size_t)t, g);
    add_term(f, 4, var, fixed, g, identity, f->options->w_identity);
}

/* E_S: w_S ||T_s - T_t||^2 for triangles sharing an edge; the shared vertices' coefficients merge. */
static void add_smooth(fit_state *f, uint32_t s, uint32_t t)
{
    int32_t var[8], vt[4];
    const double *fixed[8], *ft[4];
    uint32_t key[8], kt[4];
    double c[24], gs[12], gt[12];
    triangle_slots(f, s, var, fixed, key);
    triangle_slots(f, t, vt, ft, kt);
    corner_coefficients(f->inverse + 9 * (size_t)s, gs);
    corner_coefficients(f->inverse + 9 * (size_t)t, gt);
    memcpy(c, gs, sizeof gs);
    int k = 4;
    for (int j = 0; j < 4; j++) {
        int at = -1;
        for (int i = 0; i < 4; i++)
            if (key[i] == kt[j])
                at = i;
        if (at < 0) {
            at = k++;
            var[at] = vt[j], fixed[at] = ft[j], key[at] = kt[j];
            c[3 * at] = c[3 * at + 1] = c[3 * at + 2] = 0;
        }
        for (int r = 0; r < 3; r++)
            c[3 * at + r] -= gt[3 * j + r];
    }
    add_term(f, k, var, fixed, c, NULL, f->options->w_smooth);
}

static int compare_row(const void *a, const void *b)
{
    const triplet *x = a, *y = b;
    return (x->row > y->row) - (x->row < y->row);
}

/* Compressed columns from the triplets: counting sort by column, rows sorted within a column, equal
 * entries summed in triplet order (so the values do not depend on anything but the mesh). */
static int32_t compress(fit_state *f)
{
    vebs_context *ctx = f->ctx;
    uint32_t n = f->unknown_count;
    size_t count = f->triplet_count;
    if (count > INT32_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "the fit's matrix has more than 2^31 entries");
    int32_t *start = vebs__calloc(ctx, (size_t)n + 1, sizeof *start);
    triplet *sorted = vebs__malloc_array(ctx, count, sizeof *sorted);
    if (!start || !sorted) {
        vebs__free(ctx, start), vebs__free(ctx, sorted);
        return vebs__out_of_memory("the fit's matrix");
    }
    for (size_t i = 0; i < count; i++)
        start[f->triplets[i].col + 1]++;
    for (uint32_t j = 0; j < n; j++)
        start[j + 1] += start[j];
    for (size_t i = 0; i < count; i++)
        sorted[start[f->triplets[i].col]++] = f->triplets[i];
    for (uint32_t j = n; j > 0; j--)
        start[j] = start[j - 1];
    start[0] = 0;
    /* Merge within each column (stable sort keeps the triplet order among equal rows). */
    size_t kept = 0;
    for (uint32_t j = 0; j < n; j++) {
        triplet *col = sorted + start[j];
        size_t len = (size_t)(start[j + 1] - start[j]);
        /* Insertion sort: stable, and columns hold a few dozen entries. */
        for (size_t a = 1; a < len; a++) {
            triplet t = col[a];
            size_t b = a;
            while (b > 0 && compare_row(&col[b - 1], &t) > 0) {
                col[b] = col[b - 1];
                b--;
            }
            col[b] = t;
        }
        start[j] = (int32_t)kept;
        for (size_t a = 0; a < len; a++) {
            if (a > 0 && col[a].row == sorted[kept - 1].row)
                sorted[kept - 1].value += col[a].value;
            else
                sorted[kept++] = col[a];
        }
    }
    start[n] = (int32_t)kept;
    f->column_start = start;
    f->row = vebs__malloc_array(ctx, kept, sizeof *f->row);
    f->base = vebs__malloc_array(ctx, kept, sizeof *f->base);
    f->value = vebs__malloc_array(ctx, kept, sizeof *f->value);
    if (!f->row || !f->base || !f->value) {
        vebs__free(ctx, sorted);
        return vebs__out_of_memory("the fit's matrix");
    }
    for (size_t i = 0; i < kept; i++) {
        f->row[i] = sorted[i].row;
        f->base[i] = sorted[i].value;
    }
    vebs__free(ctx, sorted);
    /* Every vertex unknown has its diagonal from E_I (it lies in a non-degenerate triangle). */
    for (uint32_t j = 0; j < f->vertex_unknowns; j++) {
        f->diagonal[j] = -1;
        for (int32_t i = start[j]; i < start[j + 1]; i++)
            if (f->row[i] == (int32_t)j)
                f->diagonal[j] = i;
        if (f->diagonal[j] < 0)
            return vebs__fail(VEBS_ERROR_INTERNAL, "the fit's matrix lacks the diagonal of unknown %u", j);
    }
    return VEBS_OK;
}

/* E_I for every non-degenerate triangle, E_S for every pair of them sharing an edge. */
static int32_t assemble(fit_state *f)
{
    vebs_context *ctx = f->ctx;
    const vebs__topology *topo = f->source->topo;
    uint32_t *edge_start, *edge_triangles;
    int32_t status = vebs__edge_triangles(ctx, topo, f->degenerate, &edge_start, &edge_triangles);
    if (status != VEBS_OK)
        return status;
    uint64_t pair_count = 0;
    for (uint32_t e = 0; e < topo->edge_count; e++) {
        uint64_t k = edge_start[e + 1] - edge_start[e];
        pair_count += k * (k - 1) / 2;
    }
    /* At most 8 distinct slots per E_S term (36 upper entries) and 4 per E_I term (10). */
    f->triplet_capacity = (size_t)pair_count * 36 + (size_t)f->m * 10;
    f->triplets = vebs__malloc_array(ctx, f->triplet_capacity, sizeof *f->triplets);
    if (f->triplets == NULL)
        status = vebs__out_of_memory("the fit's matrix entries");
    if (status == VEBS_OK) {
        for (uint32_t t = 0; t < f->m; t++)
            if (!f->degenerate[t])
                add_identity(f, t);
        for (uint32_t e = 0; e < topo->edge_count; e++)
            for (uint32_t i = edge_start[e]; i < edge_start[e + 1]; i++)
                for (uint32_t j = i + 1; j < edge_start[e + 1]; j++)
                    add_smooth(f, edge_triangles[i], edge_triangles[j]);
        status = compress(f);
    }
    vebs__free(ctx, f->triplets);
    f->triplets = NULL;
    vebs__free(ctx, edge_start), vebs__free(ctx, edge_triangles);
    return status;
}

/* ---- Closest valid points ------------------------------------------------------------------------ */

typedef struct {
    fit_state *f;
    double cutoff;
} closest_job;

static void closest_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    (void)worker;
    closest_job *job = arg;
    fit_state *f = job->f;
    for (uint32_t v = begin; v < end; v++) {
        f->valid[v] = 0;
        if (f->kind[v] == KIND_MARKER)
            continue;
        vebs__surface_point hit;
        /* A loose vertex has no triangle and so no normal: its closest point is unrestricted. */
        const double *direction = f->kind[v] == KIND_LOOSE ? NULL : f->normals + 3 * (size_t)v;
        if (vebs__closest_point(&f->target_bvh, f->target->positions, f->x + 3 * (size_t)v, direction, job->cutoff,
                                &hit)) {
            f->valid[v] = 1;
            memcpy(f->closest + 3 * (size_t)v, hit.point, sizeof hit.point);
        }
    }
}

static void find_closest(fit_state *f)
{
    vebs__vertex_normals(f->x, f->n, f->source->topo->triangles, f->m, f->normals);
    closest_job job = {f, f->options->cutoff > 0 ? f->options->cutoff : INFINITY};
    vebs__parallel_for(f->ctx, f->n, 256, closest_range, &job);
}

/* ---- Checks ------------------------------------------------------------------------------------ */

/* Every part of the source joined through non-degenerate triangles needs a marker: the first solve
 * (no E_C) fixes each part's translation by its markers alone. */
static int32_t check_parts_marked(fit_state *f)
{
    vebs_context *ctx = f->ctx;
    uint32_t *parent = vebs__union_find_create(ctx, f->n);
    uint8_t *marked = vebs__calloc(ctx, f->n, 1);
    if (!parent || !marked) {
        vebs__free(ctx, parent), vebs__free(ctx, marked);
        return vebs__out_of_memory("the fit's part check");
    }
    for (uint32_t t = 0; t < f->m; t++) {
        if (f->degenerate[t])
            continue;
        const uint32_t *tri = f->source->topo->triangles + 3 * (size_t)t;
        for (int k = 1; k < 3; k++)
            vebs__union_find_unite(parent, tri[0], tri[k]);
    }
    for (uint32_t v = 0; v < f->n; v++)
        if (f->kind[v] == KIND_MARKER)
            marked[vebs__union_find_root(parent, v)] = 1;
    int32_t status = VEBS_OK;
    for (uint32_t v = 0; v < f->n && status == VEBS_OK; v++)
        if (f->kind[v] == KIND_FREE && !marked[vebs__union_find_root(parent, v)]) {
            uint32_t size = 0, root = vebs__union_find_root(parent, v);
            for (uint32_t w = v; w < f->n; w++)
                size += vebs__union_find_root(parent, w) == root;
            status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                                "vebs_corr_from_markers: the connected part of the source holding vertex %u (%u "
                                "vertices) has no marker; give it one, or cut the source to its marked part "
                                "(vebs_mesh_subset)",
                                v, size);
        }
    vebs__free(ctx, parent), vebs__free(ctx, marked);
    return status;
}

static int32_t check_markers(const vebs_mesh *source, const vebs_mesh *target, const uint32_t *markers,
                             uint32_t marker_count, uint32_t *marker_of)
{
    uint32_t ns = source->topo->vertex_count, nt = target->topo->vertex_count;
    if (marker_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_corr_from_markers: no marker pairs given");
    for (uint32_t v = 0; v < ns; v++)
        marker_of[v] = UINT32_MAX;
    for (uint32_t i = 0; i < marker_count; i++) {
        uint32_t s = markers[2 * (size_t)i], t = markers[2 * (size_t)i + 1];
        if (s >= ns)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "marker %u names source vertex %u, but the source has %u", i,
                              s, ns);
        if (t >= nt)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "marker %u names target vertex %u, but the target has %u", i,
                              t, nt);
        if (marker_of[s] != UINT32_MAX && marker_of[s] != t)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "marker %u ties source vertex %u to target vertex %u, but an earlier marker ties it "
                              "to target vertex %u",
                              i, s, t, marker_of[s]);
        marker_of[s] = t;
    }
    return VEBS_OK;
}

/* ---- Driver ------------------------------------------------------------------------------------ */

static void fit_free(fit_state *f)
{
    vebs_context *ctx = f->ctx;
    vebs__free(ctx, f->kind), vebs__free(ctx, f->unknown), vebs__free(ctx, f->fourth);
    vebs__free(ctx, f->inverse), vebs__free(ctx, f->degenerate);
    vebs__free(ctx, f->column_start), vebs__free(ctx, f->row), vebs__free(ctx, f->base), vebs__free(ctx, f->value);
    vebs__free(ctx, f->diagonal), vebs__free(ctx, f->rhs_base), vebs__free(ctx, f->rhs);
    vebs__free(ctx, f->triplets);
    vebs__free(ctx, f->x), vebs__free(ctx, f->normals), vebs__free(ctx, f->closest), vebs__free(ctx, f->valid);
    vebs__free(ctx, f->factored_valid);
    vebs__bvh_free(ctx, &f->target_bvh);
}

/* Classifies vertices, numbers the unknowns (vertex unknowns first, in vertex order, then the fourth
 * vertices in triangle order) and places the markers. */
static int32_t setup(fit_state *f, const uint32_t *markers, uint32_t marker_count)
{
    vebs_context *ctx = f->ctx;
    uint32_t n = f->n, m = f->m;
    f->kind = vebs__malloc(ctx, n);
    f->unknown = vebs__malloc_array(ctx, n, sizeof *f->unknown);
    f->fourth = vebs__malloc_array(ctx, m, sizeof *f->fourth);
    f->inverse = vebs__malloc_array(ctx, 9 * (size_t)m, sizeof *f->inverse);
    f->degenerate = vebs__malloc(ctx, m);
    f->x = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *f->x);
    f->normals = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *f->normals);
    f->closest = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *f->closest);
    f->valid = vebs__calloc(ctx, n, 1);
    f->factored_valid = vebs__calloc(ctx, n, 1);
    uint32_t *marker_of = vebs__malloc_array(ctx, n, sizeof *marker_of);
    if (!f->kind || !f->unknown || !f->fourth || !f->inverse || !f->degenerate || !f->x || !f->normals ||
        !f->closest || !f->valid || !f->factored_valid || !marker_of) {
        vebs__free(ctx, marker_of);
        return vebs__out_of_memory("the fit");
    }
    int32_t status = check_markers(f->source, f->target, markers, marker_count, marker_of);
    if (status != VEBS_OK) {
        vebs__free(ctx, marker_of);
        return status;
    }
    const double *p = f->source->positions;
    const uint32_t *triangles = f->source->topo->triangles;
    vebs__rest_inverse_frames(p, triangles, m, f->inverse, f->degenerate);
    memset(f->kind, KIND_LOOSE, n);
    for (uint32_t t = 0; t < m; t++)
        if (!f->degenerate[t])
            for (int k = 0; k < 3; k++)
                f->kind[triangles[3 * (size_t)t + k]] = KIND_FREE;
    memcpy(f->x, p, 3 * (size_t)n * sizeof *f->x);
    for (uint32_t v = 0; v < n; v++)
        if (marker_of[v] != UINT32_MAX) {
            f->kind[v] = KIND_MARKER;
            memcpy(f->x + 3 * (size_t)v, f->target->positions + 3 * (size_t)marker_of[v], 3 * sizeof *f->x);
        }
    vebs__free(ctx, marker_of);
    uint32_t u = 0;
    for (uint32_t v = 0; v < n; v++)
        f->unknown[v] = f->kind[v] == KIND_FREE ? (int32_t)u++ : -1;
    f->vertex_unknowns = u;
    for (uint32_t t = 0; t < m; t++)
        f->fourth[t] = f->degenerate[t] ? -1 : (int32_t)u++;
    if (u > INT32_MAX / 3)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "the fit has %u unknowns, too many for CHOLMOD's 32-bit indices", u);
    f->unknown_count = u;
    status = check_parts_marked(f);
    if (status != VEBS_OK)
        return status;
    f->diagonal = vebs__malloc_array(ctx, f->vertex_unknowns, sizeof *f->diagonal);
    f->rhs_base = vebs__calloc(ctx, 3 * (size_t)u, sizeof *f->rhs_base);
    f->rhs = vebs__malloc_array(ctx, 3 * (size_t)u, sizeof *f->rhs);
    if (!f->diagonal || !f->rhs_base || !f->rhs)
        return vebs__out_of_memory("the fit's system");
    return VEBS_OK;
}

/* One solve with closeness weight w (0: the first solve, without E_C). */
static int32_t step(fit_state *f, double w, vebs__cholmod **factor, vebs__cholmod_work **work)
{
    uint32_t N = f->unknown_count;
    size_t nnz = (size_t)f->column_start[N];
    memcpy(f->value, f->base, nnz * sizeof *f->value);
    memcpy(f->rhs, f->rhs_base, 3 * (size_t)N * sizeof *f->rhs);
    double wc = w / (f->h * f->h);
    if (w > 0) {
        find_closest(f);
        for (uint32_t v = 0; v < f->n; v++) {
            if (!f->valid[v] || f->kind[v] != KIND_FREE)
                continue;
            int32_t j = f->unknown[v];
            f->value[f->diagonal[j]] += wc;
            for (int x = 0; x < 3; x++)
                f->rhs[(size_t)x * N + (size_t)j] += wc * f->closest[3 * (size_t)v + x];
        }
    }
    /* The matrix depends on w_C and the valid set alone: when both are as at the last factorization
     * (a repeated weight whose closest points stayed valid), the factor is reused as it is. */
    int32_t status = VEBS_OK;
    uint32_t failed = UINT32_MAX;
    int same = *factor != NULL && w == f->factored_weight && memcmp(f->valid, f->factored_valid, f->n) == 0;
    if (*factor == NULL)
        status = vebs__cholmod_factorize(f->ctx, N, f->column_start, f->row, f->value, factor, &failed);
    else if (!same)
        status = vebs__cholmod_refactorize(*factor, f->column_start, f->row, f->value, &failed);
    if (status == VEBS_OK && !same) {
        f->factored_weight = w;
        memcpy(f->factored_valid, f->valid, f->n);
        f->factorizations++;
    }
    if (status == VEBS_OK && *work == NULL)
        status = vebs__cholmod_work_create(*factor, work);
    const double *solution = NULL;
    if (status == VEBS_OK)
        status = vebs__cholmod_solve(*work, f->rhs, 3, &solution);
    if (status != VEBS_OK)
        return status;
    for (uint32_t v = 0; v < f->n; v++) {
        if (f->kind[v] == KIND_FREE) {
            for (int x = 0; x < 3; x++)
                f->x[3 * (size_t)v + x] = solution[(size_t)x * N + (size_t)f->unknown[v]];
        } else if (f->kind[v] == KIND_LOOSE && w > 0 && f->valid[v]) {
            memcpy(f->x + 3 * (size_t)v, f->closest + 3 * (size_t)v, 3 * sizeof *f->x);
        }
    }
    for (size_t i = 0; i < 3 * (size_t)f->n; i++)
        if (!isfinite(f->x[i]))
            return vebs__fail(VEBS_ERROR_NUMERICAL, "vebs_corr_from_markers: the fit produced a non-finite position "
                                                    "at source vertex %zu",
                              i / 3);
    return VEBS_OK;
}

/* Distances of the fitted source vertices to the target surface (unrestricted closest points). */
typedef struct {
    const fit_state *f;
    double *distance;
} distance_job;

static void distance_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    (void)worker;
    distance_job *job = arg;
    for (uint32_t v = begin; v < end; v++) {
        vebs__surface_point hit;
        vebs__closest_point(&job->f->target_bvh, job->f->target->positions, job->f->x + 3 * (size_t)v, NULL,
                            INFINITY, &hit);
        job->distance[v] = hit.distance;
    }
}

/* Reads the pairs and points off the fitted source and builds the correspondence with its record. */
static int32_t finish(fit_state *f, vebs_corr **out)
{
    vebs_context *ctx = f->ctx;
    const vebs_mesh *target = f->target;
    uint32_t nt = target->topo->vertex_count;
    vebs__corr_fit *record = vebs__calloc(ctx, 1, sizeof *record);
    double *distance = vebs__malloc_array(ctx, f->n > nt ? f->n : nt, sizeof *distance);
    uint32_t *vertices = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *vertices);
    double *weights = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *weights);
    uint32_t *pairs = NULL, pair_count = 0;
    int32_t status = VEBS_OK;
    if (!record || !distance || !vertices || !weights)
        status = vebs__out_of_memory("the fit's results");
    if (status == VEBS_OK)
        status = vebs__mesh_with_positions(f->source, f->x, &record->fitted);
    if (status == VEBS_OK) {
        distance_job job = {f, distance};
        vebs__parallel_for(ctx, f->n, 256, distance_range, &job);
        double sum = 0, sum2 = 0, max = 0;
        for (uint32_t v = 0; v < f->n; v++) {
            sum += distance[v], sum2 += distance[v] * distance[v];
            max = distance[v] > max ? distance[v] : max;
        }
        record->mean_distance = sum / f->n;
        record->rms_distance = sqrt(sum2 / f->n);
        record->max_distance = max;
        for (uint32_t v = 0; v < f->n; v++)
            record->matched_count += f->valid[v];
        /* threshold: the option, or THRESHOLD_EDGES times the larger mean edge (fitted source, target). */
        double h = record->fitted->mean_edge_length > target->mean_edge_length ? record->fitted->mean_edge_length
                                                                                : target->mean_edge_length;
        record->threshold = f->options->threshold > 0 ? f->options->threshold : THRESHOLD_EDGES * h;
        status = vebs__corr_match_triangles(ctx, f->source->topo, f->x, target, record->threshold, &pairs,
                                            &pair_count);
    }
    if (status == VEBS_OK)
        status = vebs__corr_closest_points(ctx, f->x, f->source->topo->triangles, f->m, target, vertices, weights,
                                           distance);
    if (status == VEBS_OK) {
        double sum = 0, max = 0;
        for (uint32_t v = 0; v < nt; v++) {
            sum += distance[v];
            max = distance[v] > max ? distance[v] : max;
        }
        record->target_mean_distance = sum / nt;
        record->target_max_distance = max;
        record->step_count = 1 + f->options->schedule_count;
        record->factorization_count = f->factorizations;
        status = vebs__corr_build(ctx, f->source, target, pairs, pair_count, vertices, weights, out);
    }
    if (status == VEBS_OK) {
        (*out)->fit = record;
        record = NULL;
    }
    vebs__corr_fit_free(ctx, record);
    vebs__free(ctx, distance), vebs__free(ctx, vertices), vebs__free(ctx, weights), vebs__free(ctx, pairs);
    return status;
}

/* The source rest moved onto the target's frame by the similarity that maps the source markers onto
 * the target markers best (geometry/similarity.h), so that the fit starts in the target's units and
 * pose: its identity and smoothness terms see only the shape difference, and a moved, turned or
 * scaled target gives the moved, turned or scaled fit. NULL (no error) when no similarity follows
 * from the markers (fewer than 3 valid ones, on a line, mirrored): the fit then starts from the
 * source as it is, and the solver's own estimate reports the problem. */
static vebs_mesh *aligned_source(const vebs_mesh *source, const vebs_mesh *target, const uint32_t *markers,
                                 uint32_t count)
{
    vebs_context *ctx = source->base.ctx;
    uint32_t ns = source->topo->vertex_count, nt = target->topo->vertex_count;
    double *from = vebs__malloc_array(ctx, 3 * (size_t)(count ? count : 1), sizeof *from);
    double *to = vebs__malloc_array(ctx, 3 * (size_t)(count ? count : 1), sizeof *to);
    double *moved = vebs__malloc_array(ctx, 3 * (size_t)ns, sizeof *moved);
    vebs_mesh *out = NULL;
    uint32_t used = 0;
    for (uint32_t i = 0; from && to && moved && i < count; i++) {
        uint32_t a = markers[2 * (size_t)i], b = markers[2 * (size_t)i + 1];
        if (a >= ns || b >= nt)
            continue; /* setup() names it */
        memcpy(from + 3 * (size_t)used, source->positions + 3 * (size_t)a, 3 * sizeof *from);
        memcpy(to + 3 * (size_t)used, target->positions + 3 * (size_t)b, 3 * sizeof *to);
        used++;
    }
    vebs__similarity T;
    if (from && to && moved && vebs__similarity_estimate(from, to, NULL, used, "the markers", &T) == VEBS_OK) {
        for (uint32_t v = 0; v < ns; v++)
            vebs__similarity_apply(&T, source->positions + 3 * (size_t)v, moved + 3 * (size_t)v);
        if (vebs__mesh_with_positions(source, moved, &out) != VEBS_OK)
            out = NULL;
    }
    vebs__clear_error();
    vebs__free(ctx, from), vebs__free(ctx, to), vebs__free(ctx, moved);
    return out;
}

VEBS_API int32_t vebs_corr_from_markers(vebs_context *ctx, const vebs_mesh *source_rest, const vebs_mesh *target_rest,
                                        const uint32_t *markers, uint32_t marker_count,
                                        const vebs_corr_options *options, vebs_corr **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(source_rest);
    VEBS__CHECK_NULL(target_rest);
    VEBS__CHECK_NULL(markers);
    ctx = vebs__context_or_default(ctx);
    vebs_corr_options defaults;
    if (options == NULL) {
        options_defaults(&defaults);
        options = &defaults;
    }
    fit_state f;
    memset(&f, 0, sizeof f);
    f.ctx = ctx;
    vebs_mesh *aligned = options->align >= 0.5 ? aligned_source(source_rest, target_rest, markers, marker_count) : NULL;
    f.source = aligned ? aligned : source_rest;
    f.target = target_rest;
    f.options = options;
    f.n = source_rest->topo->vertex_count;
    f.m = source_rest->topo->triangle_count;
    f.h = f.source->mean_edge_length;
    if (!(f.h > 0)) {
        vebs_mesh_destroy(aligned);
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_corr_from_markers: the source rest mesh has no edge "
                                                       "of positive length");
    }
    if (f.m == 0 || target_rest->topo->triangle_count == 0) {
        vebs_mesh_destroy(aligned);
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_corr_from_markers: the %s mesh has no triangles",
                          f.m == 0 ? "source" : "target");
    }
    int32_t status = vebs__progress(ctx, VEBS_STAGE_CORRESPOND, 0.0);
    if (status == VEBS_OK)
        status = setup(&f, markers, marker_count);
    if (status == VEBS_OK)
        status = vebs__bvh_build(ctx, target_rest->topo->triangles, target_rest->topo->triangle_count,
                                 target_rest->positions, &f.target_bvh);
    if (status == VEBS_OK)
        status = assemble(&f);
    vebs__cholmod *factor = NULL;
    vebs__cholmod_work *work = NULL;
    uint32_t steps = 1 + options->schedule_count;
    for (uint32_t k = 0; k < steps && status == VEBS_OK; k++) {
        status = step(&f, k == 0 ? 0 : options->schedule[k - 1], &factor, &work);
        if (status == VEBS_OK)
            status = vebs__progress(ctx, VEBS_STAGE_CORRESPOND, (double)(k + 1) / (steps + 1));
    }
    vebs__cholmod_work_destroy(work);
    vebs__cholmod_destroy(factor);
    if (status == VEBS_OK)
        status = finish(&f, out);
    if (status == VEBS_OK && aligned) {
        /* The correspondence is of the host's source: its pairs and barycentric points do not
         * depend on the frame the fit ran in (the fit's record stays in the target's). */
        vebs__object_retain(&source_rest->base);
        vebs_mesh_destroy((*out)->source);
        (*out)->source = (vebs_mesh *)source_rest;
    }
    if (status == VEBS_OK)
        status = vebs__progress(ctx, VEBS_STAGE_CORRESPOND, 1.0);
    if (status != VEBS_OK) {
        vebs_corr_destroy(*out);
        *out = NULL;
    }
    fit_free(&f);
    vebs_mesh_destroy(aligned);
    return status;
}
