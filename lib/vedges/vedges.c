/* Virtual-edge sets: the handle, its parameters and queries, and host-given pairs; detection and the
 * tau_d estimates are vedges_detect.c, thinning vedges_thin.c, the file format vedges_file.c. */
#include "vedges/vedges.h"

#include "base/params.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_TAU_D 1.5
#define DEFAULT_TAU_F 2.0
#define DEFAULT_PER_VERTEX 3
#define MAX_PER_VERTEX 64

const vebs_mesh *vebs__vedges_mesh(const vebs_vedges *ve) { return ve->mesh; }

static void free_lists(vebs_vedges *ve)
{
    vebs__free(ve->base.ctx, ve->list_start);
    vebs__free(ve->base.ctx, ve->list);
    vebs__free(ve->base.ctx, ve->list_distance);
    vebs__free(ve->base.ctx, ve->all_pairs);
    vebs__free(ve->base.ctx, ve->all_lengths);
    ve->list_start = ve->list = NULL;
    ve->list_distance = ve->all_lengths = NULL;
    ve->all_pairs = NULL;
    ve->all_count = 0;
}

int32_t vebs__vedges_set_current(vebs_vedges *ve, const uint32_t *pairs, const double *lengths,
                                 uint32_t count)
{
    uint32_t *p = vebs__malloc_array(ve->base.ctx, 2 * (size_t)count, sizeof *p);
    double *l = vebs__malloc_array(ve->base.ctx, count, sizeof *l);
    if (!p || !l) {
        vebs__free(ve->base.ctx, p);
        vebs__free(ve->base.ctx, l);
        return vebs__out_of_memory("virtual edges");
    }
    if (count) {
        memcpy(p, pairs, 2 * (size_t)count * sizeof *p);
        memcpy(l, lengths, count * sizeof *l);
    }
    vebs__free(ve->base.ctx, ve->pairs);
    vebs__free(ve->base.ctx, ve->lengths);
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
        vebs__free(ve->base.ctx, list_start);
        vebs__free(ve->base.ctx, list);
        vebs__free(ve->base.ctx, list_distance);
        vebs__free(ve->base.ctx, pairs);
        vebs__free(ve->base.ctx, lengths);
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
    vebs__object_init(&ve->base, ctx);
    ve->mesh = mesh;
    vebs__object_retain(&mesh->base);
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
    if (ve == NULL || !vebs__object_release(&ve->base))
        return;
    vebs_context *ctx = ve->base.ctx;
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
        if (vebs__vertex_distance(mesh->positions, a, b) == 0)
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
    vebs_context *ctx = ve->base.ctx;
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
        double d = vebs__vertex_distance(p, a, b);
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

/* TAU_D is any positive length (down to the smallest subnormal), TAU_F any ratio above 1. */
static const vebs__param PARAMS[] = {
    {VEBS_VE_TAU_D, VEBS__PARAM_F64, "VEBS_VE_TAU_D", DBL_TRUE_MIN, DBL_MAX, offsetof(vebs_vedges, tau_d), 0,
     "is a length and must be > 0"},
    {VEBS_VE_TAU_F, VEBS__PARAM_F64, "VEBS_VE_TAU_F", 1 + DBL_EPSILON /* nextafter(1, 2) */, DBL_MAX,
     offsetof(vebs_vedges, tau_f), 0, "is a ratio of geodesic to Euclidean distance and must be > 1 (the paper uses 2 "
     "or more)"},
    {VEBS_VE_PER_VERTEX, VEBS__PARAM_I32, "VEBS_VE_PER_VERTEX", 1, MAX_PER_VERTEX, offsetof(vebs_vedges, per_vertex), 0,
     NULL},
    {VEBS_VE_CROSS_COMPONENTS, VEBS__PARAM_I32, "VEBS_VE_CROSS_COMPONENTS", 0, 1,
     offsetof(vebs_vedges, cross_components), 0, "must be 0 or 1"},
};
static const vebs__param_table TABLE =
    VEBS__PARAM_TABLE("vebs_vedges", "ve", PARAMS, VEBS__PARAM_F64 | VEBS__PARAM_I32);

VEBS_API int32_t vebs_vedges_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    return vebs__param_bounds(&TABLE, key, min_value, max_value);
}

VEBS_API int32_t vebs_vedges_set_f64(vebs_vedges *ve, int32_t key, double value)
{
    return vebs__param_set_f64(&TABLE, ve, key, value, NULL);
}

VEBS_API int32_t vebs_vedges_set_i32(vebs_vedges *ve, int32_t key, int32_t value)
{
    return vebs__param_set_i32(&TABLE, ve, key, value, NULL);
}

/* The edge set's real query: the spacing its last thinning used. */
static int vedges_query_f64(const void *object, int32_t key, double *value)
{
    if (key != VEBS_VE_THIN_RADIUS)
        return 0;
    *value = ((const vebs_vedges *)object)->thin_radius;
    return 1;
}

VEBS_API int32_t vebs_vedges_get_f64(const vebs_vedges *ve, int32_t key, double *value)
{
    return vebs__param_get_f64(&TABLE, ve, key, value, vedges_query_f64);
}

VEBS_API int32_t vebs_vedges_get_i32(const vebs_vedges *ve, int32_t key, int32_t *value)
{
    return vebs__param_get_i32(&TABLE, ve, key, value, NULL);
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
        uint8_t *flags = vebs__malloc(ve->base.ctx, ve->mesh->topo->vertex_count);
        if (flags == NULL)
            return vebs__out_of_memory("vertex flags");
        *value = mark_endpoints(ve, flags);
        vebs__free(ve->base.ctx, flags);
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
        vebs__free(ve->base.ctx, ve->mask);
        ve->mask = NULL;
        return VEBS_OK;
    }
    if (count != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "the mask has %u entries, but the mesh has %u vertices", count, n);
    uint8_t *copy = vebs__malloc(ve->base.ctx, n);
    if (copy == NULL)
        return vebs__out_of_memory("a vertex mask");
    for (uint32_t v = 0; v < n; v++)
        copy[v] = mask[v] != 0;
    vebs__free(ve->base.ctx, ve->mask);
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
    uint8_t *mask = vebs__calloc(ve->base.ctx, n, 1);
    if (mask == NULL)
        return vebs__out_of_memory("a vertex mask");
    for (uint32_t r = 0; r < range_count; r++)
        memset(mask + ranges[2 * (size_t)r], 1, (size_t)ranges[2 * (size_t)r + 1] - ranges[2 * (size_t)r] + 1);
    vebs__free(ve->base.ctx, ve->mask);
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
    const vebs__topology *t = ve->mesh->topo;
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
