/* Virtual-edge sets: the handle, its parameters and queries, host-given pairs, and tau_d estimates. */
#include "vedges/vedges.h"

#include "geometry/geodesic.h"
#include "base/parallel.h"
#include "geometry/spatial_grid.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_TAU_D 1.5
#define DEFAULT_TAU_F 2.0
#define DEFAULT_PER_VERTEX 3
#define MAX_PER_VERTEX 64

static double distance(const double *p, uint32_t a, uint32_t b)
{
    const double *x = p + 3 * (size_t)a, *y = p + 3 * (size_t)b;
    double dx = x[0] - y[0], dy = x[1] - y[1], dz = x[2] - y[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

const vebs_mesh *vebs__vedges_mesh(const vebs_vedges *ve) { return ve->mesh; }

void vebs__vedges_retain(const vebs_vedges *ve) { vebs__ref_inc(&((vebs_vedges *)ve)->refs); }

static void free_lists(vebs_vedges *ve)
{
    vebs__free(ve->ctx, ve->list_start);
    vebs__free(ve->ctx, ve->list);
    vebs__free(ve->ctx, ve->list_distance);
    vebs__free(ve->ctx, ve->all_pairs);
    vebs__free(ve->ctx, ve->all_lengths);
    ve->list_start = ve->list = NULL;
    ve->list_distance = ve->all_lengths = NULL;
    ve->all_pairs = NULL;
    ve->all_count = 0;
}

int32_t vebs__vedges_set_current(vebs_vedges *ve, const uint32_t *pairs, const double *lengths,
                                 uint32_t count)
{
    uint32_t *p = vebs__malloc_array(ve->ctx, 2 * (size_t)count, sizeof *p);
    double *l = vebs__malloc_array(ve->ctx, count, sizeof *l);
    if (!p || !l) {
        vebs__free(ve->ctx, p);
        vebs__free(ve->ctx, l);
        return vebs__out_of_memory("virtual edges");
    }
    if (count) {
        memcpy(p, pairs, 2 * (size_t)count * sizeof *p);
        memcpy(l, lengths, count * sizeof *l);
    }
    vebs__free(ve->ctx, ve->pairs);
    vebs__free(ve->ctx, ve->lengths);
    ve->pairs = p;
    ve->lengths = l;
    ve->edge_count = count;
    return VEBS_OK;
}

int32_t vebs__vedges_set_detected(vebs_vedges *ve, uint32_t *list_start, uint32_t *list,
                                  double *list_distance, uint32_t *pairs, double *lengths, uint32_t count)
{
    int32_t status = vebs__vedges_set_current(ve, pairs, lengths, count);
    if (status != VEBS_OK) {
        vebs__free(ve->ctx, list_start);
        vebs__free(ve->ctx, list);
        vebs__free(ve->ctx, list_distance);
        vebs__free(ve->ctx, pairs);
        vebs__free(ve->ctx, lengths);
        return status;
    }
    free_lists(ve);
    ve->list_start = list_start;
    ve->list = list;
    ve->list_distance = list_distance;
    ve->all_pairs = pairs;
    ve->all_lengths = lengths;
    ve->all_count = count;
    ve->thin_radius = 0;
    return VEBS_OK;
}

VEBS_API int32_t vebs_vedges_create(vebs_context *ctx, const vebs_mesh *mesh, vebs_vedges **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(mesh);
    ctx = vebs__context_or_default(ctx);
    vebs_vedges *ve = vebs__calloc(ctx, 1, sizeof *ve);
    if (ve == NULL)
        return vebs__out_of_memory("a virtual-edge set");
    ve->refs = 1;
    ve->ctx = ctx;
    vebs__context_retain(ctx);
    ve->mesh = mesh;
    vebs__mesh_retain(mesh);
    ve->tau_d = DEFAULT_TAU_D;
    ve->tau_f = DEFAULT_TAU_F;
    ve->per_vertex = DEFAULT_PER_VERTEX;
    ve->cross_components = 1;
    int32_t status = vebs__vedges_set_current(ve, NULL, NULL, 0);
    if (status != VEBS_OK) {
        vebs_vedges_destroy(ve);
        return status;
    }
    *out = ve;
    return VEBS_OK;
}

VEBS_API void vebs_vedges_destroy(vebs_vedges *ve)
{
    if (ve == NULL || !vebs__ref_dec(&ve->refs))
        return;
    vebs_context *ctx = ve->ctx;
    free_lists(ve);
    vebs__free(ctx, ve->pairs);
    vebs__free(ctx, ve->lengths);
    vebs__free(ctx, ve->mask);
    vebs_mesh_destroy((vebs_mesh *)ve->mesh);
    vebs__free(ctx, ve);
    vebs__context_release(ctx);
}

static int compare_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* A list entry while sorting a vertex's partners: nearest first, ties by index. */
typedef struct {
    double d;
    uint32_t v;
} partner;

static int compare_partner(const void *a, const void *b)
{
    const partner *x = a, *y = b;
    if (x->d != y->d)
        return x->d < y->d ? -1 : 1;
    return (x->v > y->v) - (x->v < y->v);
}

/* Host pairs: each must join two distinct vertices of the mesh at distinct positions (a zero-length
 * edge has no direction to keep), and no unordered pair may repeat. */
static int32_t check_pairs(const vebs_mesh *mesh, const uint32_t *pairs, uint32_t count, vebs_context *ctx)
{
    uint32_t n = mesh->topo->vertex_count;
    for (uint32_t e = 0; e < count; e++) {
        uint32_t a = pairs[2 * (size_t)e], b = pairs[2 * (size_t)e + 1];
        if (a >= n || b >= n)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "pair %u is (%u, %u), but the mesh has %u vertices", e,
                              a, b, n);
        if (a == b)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "pair %u joins vertex %u to itself", e, a);
        if (distance(mesh->positions, a, b) == 0)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "pair %u joins vertices %u and %u, which are at the same position", e, a, b);
    }
    uint64_t *keys = vebs__malloc_array(ctx, count, sizeof *keys);
    if (keys == NULL)
        return vebs__out_of_memory("a pair check");
    for (uint32_t e = 0; e < count; e++) {
        uint64_t a = pairs[2 * (size_t)e], b = pairs[2 * (size_t)e + 1];
        keys[e] = a < b ? a << 32 | b : b << 32 | a;
    }
    qsort(keys, count, sizeof *keys, compare_u64);
    int32_t status = VEBS_OK;
    for (uint32_t e = 1; e < count && status == VEBS_OK; e++)
        if (keys[e] == keys[e - 1])
            status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "the pair of vertices %u and %u is given twice",
                                (uint32_t)(keys[e] >> 32), (uint32_t)keys[e]);
    vebs__free(ctx, keys);
    return status;
}

/* Partner lists of host pairs: every vertex lists all vertices it is paired with, nearest first. */
static int32_t lists_from_pairs(vebs_vedges *ve, const uint32_t *pairs, uint32_t count)
{
    vebs_context *ctx = ve->ctx;
    uint32_t n = ve->mesh->topo->vertex_count;
    const double *p = ve->mesh->positions;
    uint32_t *start = vebs__calloc(ctx, (size_t)n + 1, sizeof *start);
    uint32_t *list = vebs__malloc_array(ctx, 2 * (size_t)count, sizeof *list);
    double *dist = vebs__malloc_array(ctx, 2 * (size_t)count, sizeof *dist);
    uint32_t *all = vebs__malloc_array(ctx, 2 * (size_t)count, sizeof *all);
    double *lengths = vebs__malloc_array(ctx, count, sizeof *lengths);
    partner *sorted = vebs__malloc_array(ctx, 2 * (size_t)count, sizeof *sorted);
    uint32_t *fill = vebs__malloc_array(ctx, n, sizeof *fill);
    if (!start || !list || !dist || !all || !lengths || !sorted || !fill) {
        vebs__free(ctx, start), vebs__free(ctx, list), vebs__free(ctx, dist), vebs__free(ctx, all);
        vebs__free(ctx, lengths), vebs__free(ctx, sorted), vebs__free(ctx, fill);
        return vebs__out_of_memory("virtual-edge lists");
    }
    for (uint32_t e = 0; e < count; e++) {
        start[pairs[2 * (size_t)e] + 1]++;
        start[pairs[2 * (size_t)e + 1] + 1]++;
    }
    for (uint32_t v = 0; v < n; v++)
        start[v + 1] += start[v];
    memcpy(fill, start, n * sizeof *fill);
    for (uint32_t e = 0; e < count; e++) {
        uint32_t a = pairs[2 * (size_t)e], b = pairs[2 * (size_t)e + 1];
        double d = distance(p, a, b);
        sorted[fill[a]++] = (partner){d, b};
        sorted[fill[b]++] = (partner){d, a};
        all[2 * (size_t)e] = a, all[2 * (size_t)e + 1] = b;
        lengths[e] = d;
    }
    for (uint32_t v = 0; v < n; v++) {
        qsort(sorted + start[v], start[v + 1] - start[v], sizeof *sorted, compare_partner);
        for (uint32_t s = start[v]; s < start[v + 1]; s++)
            list[s] = sorted[s].v, dist[s] = sorted[s].d;
    }
    vebs__free(ctx, sorted);
    vebs__free(ctx, fill);
    return vebs__vedges_set_detected(ve, start, list, dist, all, lengths, count);
}

VEBS_API int32_t vebs_vedges_from_pairs(vebs_context *ctx, const vebs_mesh *mesh, const uint32_t *pairs,
                                        uint32_t pair_count, vebs_vedges **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(mesh);
    if (pair_count > 0 && pairs == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_vedges_from_pairs: pairs is NULL but pair_count is %u",
                          pair_count);
    if (pair_count > VEBS_MAX_ELEMENTS / 2)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u pairs exceed the limit of %u", pair_count,
                          VEBS_MAX_ELEMENTS / 2);
    ctx = vebs__context_or_default(ctx);
    int32_t status = check_pairs(mesh, pairs, pair_count, ctx);
    if (status != VEBS_OK)
        return status;
    vebs_vedges *ve;
    if ((status = vebs_vedges_create(ctx, mesh, &ve)) != VEBS_OK)
        return status;
    if ((status = lists_from_pairs(ve, pairs, pair_count)) != VEBS_OK) {
        vebs_vedges_destroy(ve);
        return status;
    }
    *out = ve;
    return VEBS_OK;
}

/* ---- parameters ---------------------------------------------------------------------------------- */

VEBS_API int32_t vebs_vedges_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(min_value);
    VEBS__CHECK_NULL(max_value);
    switch (key) {
    case VEBS_VE_TAU_D: *min_value = DBL_MIN, *max_value = DBL_MAX; break;
    case VEBS_VE_TAU_F: *min_value = nextafter(1.0, 2.0), *max_value = DBL_MAX; break;
    case VEBS_VE_PER_VERTEX: *min_value = 1, *max_value = MAX_PER_VERTEX; break;
    case VEBS_VE_CROSS_COMPONENTS: *min_value = 0, *max_value = 1; break;
    default:
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_vedges_bounds_f64: no virtual-edge parameter with key %d",
                          key);
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_vedges_set_f64(vebs_vedges *ve, int32_t key, double value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    if (!isfinite(value))
        return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_vedges_set_f64: key %d given a non-finite value", key);
    switch (key) {
    case VEBS_VE_TAU_D:
        if (!(value > 0))
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "VEBS_VE_TAU_D is a length and must be > 0, got %g", value);
        ve->tau_d = value;
        return VEBS_OK;
    case VEBS_VE_TAU_F:
        if (!(value > 1))
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "VEBS_VE_TAU_F is a ratio of geodesic to Euclidean distance and must be > 1 "
                              "(the paper uses 2 or more), got %g", value);
        ve->tau_f = value;
        return VEBS_OK;
    case VEBS_VE_PER_VERTEX:
    case VEBS_VE_CROSS_COMPONENTS:
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "key %d is an integer parameter: use vebs_vedges_set_i32", key);
    default:
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_vedges_set_f64: no real parameter with key %d", key);
    }
}

VEBS_API int32_t vebs_vedges_set_i32(vebs_vedges *ve, int32_t key, int32_t value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    switch (key) {
    case VEBS_VE_PER_VERTEX:
        if (value < 1 || value > MAX_PER_VERTEX)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "VEBS_VE_PER_VERTEX must be 1 to %d, got %d",
                              MAX_PER_VERTEX, value);
        ve->per_vertex = value;
        return VEBS_OK;
    case VEBS_VE_CROSS_COMPONENTS:
        if (value != 0 && value != 1)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "VEBS_VE_CROSS_COMPONENTS must be 0 or 1, got %d",
                              value);
        ve->cross_components = value;
        return VEBS_OK;
    case VEBS_VE_TAU_D:
    case VEBS_VE_TAU_F:
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "key %d is a real parameter: use vebs_vedges_set_f64", key);
    default:
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_vedges_set_i32: no integer parameter with key %d", key);
    }
}

VEBS_API int32_t vebs_vedges_get_f64(const vebs_vedges *ve, int32_t key, double *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(value);
    switch (key) {
    case VEBS_VE_TAU_D: *value = ve->tau_d; break;
    case VEBS_VE_TAU_F: *value = ve->tau_f; break;
    case VEBS_VE_THIN_RADIUS: *value = ve->thin_radius; break;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_vedges_get_f64: no real key %d", key);
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_vedges_get_i32(const vebs_vedges *ve, int32_t key, int32_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(value);
    switch (key) {
    case VEBS_VE_PER_VERTEX: *value = ve->per_vertex; break;
    case VEBS_VE_CROSS_COMPONENTS: *value = ve->cross_components; break;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_vedges_get_i32: no 32-bit integer key %d", key);
    }
    return VEBS_OK;
}

/* Vertices that are an endpoint of a current edge, marked in `flags` (vertex_count bytes). */
static uint32_t mark_endpoints(const vebs_vedges *ve, uint8_t *flags)
{
    memset(flags, 0, ve->mesh->topo->vertex_count);
    uint32_t count = 0;
    for (size_t i = 0; i < 2 * (size_t)ve->edge_count; i++)
        if (!flags[ve->pairs[i]]) {
            flags[ve->pairs[i]] = 1;
            count++;
        }
    return count;
}

VEBS_API int32_t vebs_vedges_get_i64(const vebs_vedges *ve, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(value);
    switch (key) {
    case VEBS_VE_EDGE_COUNT: *value = ve->edge_count; break;
    case VEBS_VE_CANDIDATE_COUNT: *value = ve->all_count; break;
    case VEBS_VE_VERTEX_COUNT: {
        uint8_t *flags = vebs__malloc(ve->ctx, ve->mesh->topo->vertex_count);
        if (flags == NULL)
            return vebs__out_of_memory("vertex flags");
        *value = mark_endpoints(ve, flags);
        vebs__free(ve->ctx, flags);
        break;
    }
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_vedges_get_i64: no 64-bit integer key %d", key);
    }
    return VEBS_OK;
}

/* ---- restriction to a vertex set ----------------------------------------------------------------- */

VEBS_API int32_t vebs_vedges_set_mask(vebs_vedges *ve, const uint8_t *mask, uint32_t count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    uint32_t n = ve->mesh->topo->vertex_count;
    if (mask == NULL) {
        vebs__free(ve->ctx, ve->mask);
        ve->mask = NULL;
        return VEBS_OK;
    }
    if (count != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "the mask has %u entries, but the mesh has %u vertices", count, n);
    uint8_t *copy = vebs__malloc(ve->ctx, n);
    if (copy == NULL)
        return vebs__out_of_memory("a vertex mask");
    for (uint32_t v = 0; v < n; v++)
        copy[v] = mask[v] != 0;
    vebs__free(ve->ctx, ve->mask);
    ve->mask = copy;
    return VEBS_OK;
}

VEBS_API int32_t vebs_vedges_set_ranges(vebs_vedges *ve, const uint32_t *ranges, uint32_t range_count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(ranges);
    uint32_t n = ve->mesh->topo->vertex_count;
    if (range_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_vedges_set_ranges: no vertex ranges given "
                                            "(use vebs_vedges_set_mask with NULL to clear the restriction)");
    for (uint32_t r = 0; r < range_count; r++)
        if (ranges[2 * (size_t)r] > ranges[2 * (size_t)r + 1] || ranges[2 * (size_t)r + 1] >= n)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                              "range %u is [%u, %u]; ranges must be ordered and below the vertex count %u", r,
                              ranges[2 * (size_t)r], ranges[2 * (size_t)r + 1], n);
    uint8_t *mask = vebs__calloc(ve->ctx, n, 1);
    if (mask == NULL)
        return vebs__out_of_memory("a vertex mask");
    for (uint32_t r = 0; r < range_count; r++)
        memset(mask + ranges[2 * (size_t)r], 1, (size_t)ranges[2 * (size_t)r + 1] - ranges[2 * (size_t)r] + 1);
    vebs__free(ve->ctx, ve->mask);
    ve->mask = mask;
    return VEBS_OK;
}

/* ---- results ------------------------------------------------------------------------------------- */

VEBS_API int32_t vebs_vedges_copy_pairs(const vebs_vedges *ve, uint32_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    if (ve->edge_count > 0)
        VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, ve->edge_count, "edges");
    if (status == VEBS_OK && ve->edge_count > 0)
        memcpy(out, ve->pairs, 2 * (size_t)ve->edge_count * sizeof *out);
    return status;
}

VEBS_API int32_t vebs_vedges_copy_lengths(const vebs_vedges *ve, double *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    if (ve->edge_count > 0)
        VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, ve->edge_count, "edge lengths");
    if (status == VEBS_OK && ve->edge_count > 0)
        memcpy(out, ve->lengths, (size_t)ve->edge_count * sizeof *out);
    return status;
}

VEBS_API int32_t vebs_vedges_copy_vertex_flags(const vebs_vedges *ve, uint8_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, ve->mesh->topo->vertex_count, "vertex flags");
    if (status == VEBS_OK)
        mark_endpoints(ve, out);
    return status;
}

VEBS_API int32_t vebs_vedges_count_by_label(const vebs_vedges *ve, const int32_t *labels,
                                            uint32_t vertex_count, uint32_t label_count,
                                            uint64_t *counts)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(counts);
    const vebs_topology *t = ve->mesh->topo;
    if (vertex_count != t->vertex_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_vedges_count_by_label: %u labels for a mesh of %u vertices",
                          vertex_count, t->vertex_count);
    if (label_count == 0 || (uint64_t)label_count * label_count > ((uint64_t)1 << 32))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_vedges_count_by_label: label_count must be 1 to 65536, got %u", label_count);
    for (uint32_t v = 0; v < vertex_count; v++) {
        int64_t label = labels ? labels[v] : (int64_t)t->components[v];
        if (label < 0 || label >= label_count)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vertex %u has label %lld, outside [0, %u)", v,
                              (long long)label, label_count);
    }
    memset(counts, 0, (size_t)label_count * label_count * sizeof *counts);
    for (uint32_t e = 0; e < ve->edge_count; e++) {
        uint32_t a = ve->pairs[2 * (size_t)e], b = ve->pairs[2 * (size_t)e + 1];
        uint32_t la = labels ? (uint32_t)labels[a] : t->components[a];
        uint32_t lb = labels ? (uint32_t)labels[b] : t->components[b];
        if (la > lb) {
            uint32_t s = la;
            la = lb, lb = s;
        }
        counts[(size_t)la * label_count + lb]++;
    }
    return VEBS_OK;
}

/* ---- detection ----------------------------------------------------------------------------------- */

/* Candidates of vertex i: every j != i with 0 < d_ij < tau_d and g_ij > tau_f d_ij, where d is the
 * Euclidean distance and g the edge-path distance (infinite across components; with
 * VEBS_VE_CROSS_COMPONENTS = 0 such pairs are not candidates at all). Each vertex keeps its k nearest
 * candidates (ties by index); the set is the union of the kept pairs.
 *
 * Per vertex: the Euclidean neighbours N(i) = {j : 0 < d_ij < tau_d} come from a uniform grid and are
 * taken nearest first, by (d, index). A Dijkstra from i runs only until every neighbour
 * it still needs is decided:
 *   - j in another component: a candidate at once;
 *   - j reached by a path no longer than tau_f d_ij (settled, or queued with that tentative distance,
 *     an upper bound on g_ij): not a candidate;
 *   - j settled with g_ij > tau_f d_ij: a candidate;
 *   - the front R (every unsettled vertex is at least R away) passes tau_f d_ij: g_ij >= R > tau_f d_ij,
 *     so j is a candidate whether it is settled later or never.
 * Neighbours are decided in (d, index) order, so the search stops as soon as k candidates are known,
 * or when the whole list is decided; and nothing beyond tau_f * tau_d is ever queued (anything not
 * reached by then has g > tau_f * d for every neighbour). */

typedef struct {
    double d;
    uint32_t v;
} neighbour;

static int neighbour_less(const neighbour *a, const neighbour *b)
{
    return a->d < b->d || (a->d == b->d && a->v < b->v);
}

/* Neighbours in (d, index) order without sorting them all: a counting sort into BUCKETS buckets by d
 * (monotone in d), each bucket then put in order by insertion only when the search first reaches it.
 * Most searches stop after a few of the nearest neighbours (k candidates found), and a bucket holds a
 * handful of the hundreds of neighbours a ball holds around teeth and eyes at tau_d = 1.5 cm. */
#define BUCKETS 64

static void insertion_sort(neighbour *a, uint32_t n)
{
    for (uint32_t i = 1; i < n; i++) {
        neighbour x = a[i];
        uint32_t j = i;
        while (j > 0 && neighbour_less(&x, &a[j - 1])) {
            a[j] = a[j - 1];
            j--;
        }
        a[j] = x;
    }
}

typedef struct {
    vebs__geodesic geo;
    uint32_t capacity;
    uint32_t *ids;
    double *distance;
    neighbour *gathered, *ordered;    /* a shell's neighbours as found, and bucketed */
    uint32_t bucket_start[BUCKETS + 1]; /* bucket b is ordered[bucket_start[b] .. bucket_start[b + 1]) */
} detect_scratch;

typedef struct {
    const vebs_vedges *ve;
    const vebs__grid *grid; /* the vertices that may be endpoints */
    detect_scratch *scratch; /* one per worker */
    uint32_t k;
    uint32_t *kept;         /* k per vertex */
    double *kept_distance;  /* k per vertex */
    uint8_t *kept_count;    /* per vertex */
    uint32_t done;          /* atomic: vertices finished */
    int32_t stop;           /* atomic: 1 after cancellation or failure */
    int32_t status;         /* written by worker 0 (cancellation) or the first failing worker */
    uint64_t examined;      /* atomic: Euclidean neighbours gathered by all searches (for the log) */
    uint64_t settled;       /* atomic: vertices settled by all searches (for the log) */
} detect_job;

static int grow_scratch(vebs_context *ctx, detect_scratch *s, uint32_t needed)
{
    uint32_t capacity = s->capacity ? s->capacity : 256;
    while (capacity < needed)
        capacity = capacity > UINT32_MAX / 2 ? needed : 2 * capacity;
    uint32_t *ids = vebs__realloc(ctx, s->ids, (size_t)capacity * sizeof *ids);
    if (ids)
        s->ids = ids;
    double *distance = vebs__realloc(ctx, s->distance, (size_t)capacity * sizeof *distance);
    if (distance)
        s->distance = distance;
    neighbour *gathered = vebs__realloc(ctx, s->gathered, (size_t)capacity * sizeof *gathered);
    if (gathered)
        s->gathered = gathered;
    neighbour *ordered = vebs__realloc(ctx, s->ordered, (size_t)capacity * sizeof *ordered);
    if (ordered)
        s->ordered = ordered;
    if (!ids || !distance || !gathered || !ordered)
        return 0;
    s->capacity = capacity;
    return 1;
}

/* The neighbours of shell [inner, outer) of vertex i into the scratch buckets; returns their count,
 * or UINT32_MAX when the scratch could not grow. */
static uint32_t shell_neighbours(const detect_job *job, detect_scratch *s, uint32_t i, double inner, double outer)
{
    const vebs_vedges *ve = job->ve;
    const uint32_t *component = ve->mesh->topo->components;
    const double *q = ve->mesh->positions + 3 * (size_t)i;
    uint32_t found = vebs__grid_within(job->grid, q, outer, s->ids, s->distance, s->capacity);
    if (found > s->capacity) {
        if (!grow_scratch(ve->ctx, s, found))
            return UINT32_MAX;
        found = vebs__grid_within(job->grid, q, outer, s->ids, s->distance, s->capacity);
    }
    uint32_t m = 0, *start = s->bucket_start;
    double scale = BUCKETS / (outer - inner);
    memset(start, 0, sizeof s->bucket_start);
    for (uint32_t a = 0; a < found; a++) {
        double d = s->distance[a];
        uint32_t j = s->ids[a];
        if (d > 0 && d >= inner && (ve->cross_components || component[j] == component[i])) {
            s->gathered[m++] = (neighbour){d, j};
            uint32_t b = (uint32_t)((d - inner) * scale);
            start[(b < BUCKETS ? b : BUCKETS - 1) + 1]++;
        }
    }
    for (uint32_t b = 0; b < BUCKETS; b++)
        start[b + 1] += start[b];
    uint32_t fill[BUCKETS];
    memcpy(fill, start, sizeof fill);
    for (uint32_t a = 0; a < m; a++) {
        uint32_t b = (uint32_t)((s->gathered[a].d - inner) * scale);
        s->ordered[fill[b < BUCKETS ? b : BUCKETS - 1]++] = s->gathered[a];
    }
    return m;
}

/* The k nearest candidates of vertex i into job->kept; returns 0 when scratch could not grow.
 * Neighbours are gathered in shells of radius tau_d/4, tau_d/2 and tau_d: around eyes and teeth a
 * ball of tau_d holds hundreds of vertices of other layers, and the k nearest candidates are usually
 * known within the first shell. The shells partition [0, tau_d), so the decisions are those of one
 * search over all neighbours in (d, index) order. */
static int detect_vertex(detect_job *job, detect_scratch *s, uint32_t i, uint64_t *examined, uint64_t *settled)
{
    const vebs_vedges *ve = job->ve;
    const uint32_t *component = ve->mesh->topo->components;
    uint32_t ci = component[i], k = job->k, kept = 0;
    uint32_t *out = job->kept + (size_t)i * k;
    double *out_distance = job->kept_distance + (size_t)i * k;
    double tau_f = ve->tau_f, inner = 0;
    int searching = 0; /* the Dijkstra from i is started when a neighbour first needs it */
    for (int shell = 0; shell < 3 && kept < k; shell++) {
        double outer = shell == 2 ? ve->tau_d : ldexp(ve->tau_d, shell - 2);
        uint32_t m = shell_neighbours(job, s, i, inner, outer);
        if (m == UINT32_MAX)
            return 0;
        *examined += m;
        inner = outer;
        uint32_t next = 0, bucket = 0; /* the nearest undecided neighbour; buckets below are in order */
        for (;;) {
            while (next < m && kept < k) {
                while (next == s->bucket_start[bucket]) { /* entering a bucket: order it */
                    insertion_sort(s->ordered + next, s->bucket_start[bucket + 1] - next);
                    bucket++;
                }
                const neighbour nb = s->ordered[next];
                double limit = tau_f * nb.d;
                int candidate = 1;
                if (component[nb.v] == ci) {
                    if (!searching) {
                        vebs__geodesic_start(&s->geo, i, tau_f * ve->tau_d);
                        searching = 1;
                    }
                    if (vebs__geodesic_reached(&s->geo, nb.v) <= limit)
                        candidate = 0; /* a path no longer than tau_f d is known (settled or queued) */
                    else if (vebs__geodesic_settled(&s->geo, nb.v) == INFINITY &&
                             !(vebs__geodesic_front(&s->geo) > limit))
                        break; /* undecided: the search must go on */
                }
                if (candidate) {
                    out[kept] = nb.v;
                    out_distance[kept++] = nb.d;
                }
                next++;
            }
            if (next == m || kept == k)
                break;
            vebs__geodesic_settle(&s->geo);
        }
    }
    if (searching)
        *settled += s->geo.settled_count;
    job->kept_count[i] = (uint8_t)kept;
    return 1;
}

static void detect_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    detect_job *job = arg;
    detect_scratch *s = &job->scratch[worker];
    uint64_t examined = 0, settled = 0;
    for (uint32_t a = begin; a < end; a++) {
        if (__atomic_load_n(&job->stop, __ATOMIC_RELAXED))
            return;
        if (!detect_vertex(job, s, job->grid->ids[a], &examined, &settled)) {
            if (__atomic_exchange_n(&job->stop, 1, __ATOMIC_ACQ_REL) == 0)
                job->status = VEBS_ERROR_OUT_OF_MEMORY;
            return;
        }
    }
    __atomic_fetch_add(&job->examined, examined, __ATOMIC_RELAXED);
    __atomic_fetch_add(&job->settled, settled, __ATOMIC_RELAXED);
    uint32_t done = __atomic_add_fetch(&job->done, end - begin, __ATOMIC_RELAXED);
    /* Worker 0 is the calling thread: the only one that may call the host's progress hook. */
    if (worker == 0 && vebs__progress(job->ve->ctx, VEBS_STAGE_DETECT, (double)done / job->grid->count) != VEBS_OK)
        if (__atomic_exchange_n(&job->stop, 1, __ATOMIC_ACQ_REL) == 0)
            job->status = VEBS_ERROR_CANCELLED;
}

/* The vertices that may be endpoints: the mask's, or all. */
static int32_t endpoint_grid(const vebs_vedges *ve, vebs__grid *grid)
{
    uint32_t n = ve->mesh->topo->vertex_count, count = 0;
    uint32_t *ids = vebs__malloc_array(ve->ctx, n, sizeof *ids);
    if (ids == NULL)
        return vebs__out_of_memory("the detection grid");
    for (uint32_t v = 0; v < n; v++)
        if (ve->mask == NULL || ve->mask[v])
            ids[count++] = v;
    /* Processing vertices in the grid's cell order keeps neighbouring searches in cache. */
    int32_t status = vebs__grid_build(ve->ctx, ve->mesh->positions, ids, count, ve->tau_d / 2, grid);
    vebs__free(ve->ctx, ids);
    return status;
}

/* Per-vertex kept candidates to CSR partner lists. */
static int32_t kept_to_lists(const detect_job *job, uint32_t n, uint32_t **start_out, uint32_t **list_out,
                             double **distance_out)
{
    vebs_context *ctx = job->ve->ctx;
    uint32_t *start = vebs__malloc_array(ctx, (size_t)n + 1, sizeof *start);
    if (start == NULL)
        return vebs__out_of_memory("virtual-edge lists");
    start[0] = 0;
    for (uint32_t v = 0; v < n; v++)
        start[v + 1] = start[v] + job->kept_count[v];
    uint32_t *list = vebs__malloc_array(ctx, start[n], sizeof *list);
    double *distance = vebs__malloc_array(ctx, start[n], sizeof *distance);
    if (!list || !distance) {
        vebs__free(ctx, start), vebs__free(ctx, list), vebs__free(ctx, distance);
        return vebs__out_of_memory("virtual-edge lists");
    }
    for (uint32_t v = 0; v < n; v++) {
        memcpy(list + start[v], job->kept + (size_t)v * job->k, job->kept_count[v] * sizeof *list);
        memcpy(distance + start[v], job->kept_distance + (size_t)v * job->k, job->kept_count[v] * sizeof *distance);
    }
    *start_out = start, *list_out = list, *distance_out = distance;
    return VEBS_OK;
}

VEBS_API int32_t vebs_vedges_detect(vebs_vedges *ve)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    vebs_context *ctx = ve->ctx;
    const vebs_mesh *mesh = ve->mesh;
    uint32_t n = mesh->topo->vertex_count;
    int32_t status = vebs__progress(ctx, VEBS_STAGE_DETECT, 0);
    if (status != VEBS_OK)
        return status;
    detect_job job = {.ve = ve, .k = (uint32_t)ve->per_vertex};
    vebs__grid grid = {0};
    double *length = NULL;
    uint32_t workers = 0, *start = NULL, *list = NULL, *pairs = NULL, count = 0;
    double *list_distance = NULL, *lengths = NULL;
    job.kept = vebs__malloc_array(ctx, (size_t)n * job.k, sizeof *job.kept);
    job.kept_distance = vebs__malloc_array(ctx, (size_t)n * job.k, sizeof *job.kept_distance);
    job.kept_count = vebs__calloc(ctx, n, 1);
    if (!job.kept || !job.kept_distance || !job.kept_count) {
        status = vebs__out_of_memory("virtual-edge detection");
        goto done;
    }
    if ((status = endpoint_grid(ve, &grid)) != VEBS_OK || (status = vebs__edge_lengths(ctx, mesh, &length)) != VEBS_OK)
        goto done;
    job.grid = &grid;
    const uint32_t grain = 64;
    uint32_t wanted = vebs__parallel_workers(ctx, grid.count, grain);
    job.scratch = vebs__calloc(ctx, wanted, sizeof *job.scratch);
    if (job.scratch == NULL) {
        status = vebs__out_of_memory("detection scratch");
        goto done;
    }
    for (; workers < wanted; workers++)
        if ((status = vebs__geodesic_init(ctx, mesh, length, &job.scratch[workers].geo)) != VEBS_OK ||
            !grow_scratch(ctx, &job.scratch[workers], 256)) {
            workers++;
            status = status != VEBS_OK ? status : vebs__out_of_memory("detection scratch");
            goto done;
        }
    vebs__parallel_for(ctx, grid.count, grain, detect_range, &job);
    if (job.stop) {
        /* The cancelling progress call set its own message on this thread. */
        status = job.status == VEBS_ERROR_CANCELLED ? VEBS_ERROR_CANCELLED
                                                    : vebs__out_of_memory("neighbour lists during detection");
        goto done;
    }
    vebs__log(ctx, VEBS_LOG_DEBUG,
              "virtual-edge detection: %u vertices searched, %llu Euclidean neighbours examined, %llu settled by "
              "Dijkstra", grid.count, (unsigned long long)job.examined, (unsigned long long)job.settled);
    if ((status = kept_to_lists(&job, n, &start, &list, &list_distance)) != VEBS_OK ||
        (status = vebs__vedges_thin_lists(ctx, mesh, start, list, list_distance, 0, &pairs, &lengths, &count)) !=
            VEBS_OK)
        goto done;
    status = vebs__progress(ctx, VEBS_STAGE_DETECT, 1);
    if (status == VEBS_OK) {
        status = vebs__vedges_set_detected(ve, start, list, list_distance, pairs, lengths, count);
        start = list = pairs = NULL;
        list_distance = lengths = NULL;
    }
done:
    for (uint32_t w = 0; w < workers; w++) {
        vebs__geodesic_free(&job.scratch[w].geo);
        vebs__free(ctx, job.scratch[w].ids);
        vebs__free(ctx, job.scratch[w].distance);
        vebs__free(ctx, job.scratch[w].gathered);
        vebs__free(ctx, job.scratch[w].ordered);
    }
    vebs__free(ctx, job.scratch);
    vebs__free(ctx, job.kept);
    vebs__free(ctx, job.kept_distance);
    vebs__free(ctx, job.kept_count);
    vebs__free(ctx, length);
    vebs__grid_free(&grid);
    vebs__free(ctx, start);
    vebs__free(ctx, list);
    vebs__free(ctx, list_distance);
    vebs__free(ctx, pairs);
    vebs__free(ctx, lengths);
    return status;
}

/* ---- threshold estimates ------------------------------------------------------------------------- */

/* The paper's workflow: the user picks a vertex on each side of the thinnest region to protect;
 * tau_d = 1.25 |a - b| leaves a margin so that pairs a little farther apart than the pick still count. */
VEBS_API int32_t vebs_vedges_estimate_tau_d(const vebs_mesh *mesh, uint32_t vertex_a, uint32_t vertex_b,
                                            double *tau_d)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(tau_d);
    uint32_t n = mesh->topo->vertex_count;
    if (vertex_a >= n || vertex_b >= n)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vertices %u and %u were picked, but the mesh has %u vertices",
                          vertex_a, vertex_b, n);
    double d = distance(mesh->positions, vertex_a, vertex_b);
    if (d == 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vertices %u and %u are at the same position: pick one vertex on each side of the "
                          "thin region", vertex_a, vertex_b);
    *tau_d = 1.25 * d;
    return VEBS_OK;
}

/* Automatic rule: tau_d = max(D / 32, 4 h), D the bounding-box diagonal and h the mean edge length.
 * D / 32 is the scale term: the thin regions of a face (cheek wall against the mouth cavity, eyelids,
 * nostril walls) are about a thirtieth of a head's size or less, in any unit (1.49 cm on the ICT
 * head's 47.5 cm diagonal), and it does not change when the same face is remeshed finer. 4 h is the
 * density floor: the partner of a vertex on the facing layer may sit up to about an edge length to
 * the side, so the ball must span a few edges to reach it on a coarse mesh. */
VEBS_API int32_t vebs_vedges_estimate_tau_d_auto(const vebs_mesh *mesh, double *tau_d)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(tau_d);
    double diagonal = 0;
    for (int c = 0; c < 3; c++)
        diagonal += (mesh->bounds_max[c] - mesh->bounds_min[c]) * (mesh->bounds_max[c] - mesh->bounds_min[c]);
    diagonal = sqrt(diagonal);
    double estimate = fmax(diagonal / 32, 4 * mesh->mean_edge_length);
    if (!(estimate > 0))
        return vebs__fail(VEBS_ERROR_EMPTY, "the mesh has no extent (all vertices coincide): no scale for tau_d");
    *tau_d = estimate;
    return VEBS_OK;
}
