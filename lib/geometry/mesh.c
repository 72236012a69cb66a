/* Mesh construction, validation and queries. */
#include "geometry/mesh.h"

#include "base/sort.h"
#include "base/union_find.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void topology_free(vebs__topology *t)
{
    if (t == NULL)
        return;
    vebs_context *ctx = t->base.ctx;
    vebs__free(ctx, t->triangles);
    vebs__free(ctx, t->triangle_polygon);
    vebs__free(ctx, t->polygon_sizes);
    vebs__free(ctx, t->polygon_offsets);
    vebs__free(ctx, t->polygon_indices);
    vebs__free(ctx, t->edges);
    vebs__free(ctx, t->adjacency_start);
    vebs__free(ctx, t->adjacency);
    vebs__free(ctx, t->adjacency_edge);
    vebs__free(ctx, t->components);
    vebs__free(ctx, t);
    vebs__context_release(ctx);
}

static void topology_release(vebs__topology *t)
{
    if (t && vebs__object_release(&t->base))
        topology_free(t);
}


/* Edges: every triangle side as a key (min << 32 | max), sorted; runs of equal keys are one edge, and
 * the run length is the number of triangles on it (1 boundary, 2 manifold, more non-manifold). */
static int32_t build_edges(vebs__topology *t)
{
    vebs_context *ctx = t->base.ctx;
    size_t sides = 3 * (size_t)t->triangle_count;
    uint64_t *keys = vebs__malloc_array(ctx, sides, sizeof *keys);
    if (keys == NULL)
        return vebs__out_of_memory("mesh edges");
    size_t k = 0;
    for (uint32_t f = 0; f < t->triangle_count; f++) {
        const uint32_t *v = t->triangles + 3 * (size_t)f;
        for (int s = 0; s < 3; s++) {
            uint64_t a = v[s], b = v[(s + 1) % 3];
            if (a == b)
                continue; /* a repeated corner is no edge */
            keys[k++] = a < b ? (a << 32 | b) : (b << 32 | a);
        }
    }
    int32_t status = vebs__sort_u64(ctx, keys, k, 1);
    if (status != VEBS_OK) {
        vebs__free(ctx, keys);
        return status;
    }
    uint32_t edge_count = 0;
    for (size_t i = 0; i < k;) {
        size_t j = i;
        while (j < k && keys[j] == keys[i])
            j++;
        if (j - i == 1)
            t->boundary_count++;
        else if (j - i > 2)
            t->nonmanifold_count++;
        keys[edge_count++] = keys[i];
        i = j;
    }
    t->edge_count = edge_count;
    t->edges = vebs__malloc_array(ctx, 2 * (size_t)edge_count, sizeof *t->edges);
    t->adjacency_start = vebs__calloc(ctx, (size_t)t->vertex_count + 1, sizeof *t->adjacency_start);
    t->adjacency = vebs__malloc_array(ctx, 2 * (size_t)edge_count, sizeof *t->adjacency);
    t->adjacency_edge = vebs__malloc_array(ctx, 2 * (size_t)edge_count, sizeof *t->adjacency_edge);
    if (!t->edges || !t->adjacency_start || !t->adjacency || !t->adjacency_edge) {
        vebs__free(ctx, keys);
        return vebs__out_of_memory("mesh adjacency");
    }
    for (uint32_t e = 0; e < edge_count; e++) {
        t->edges[2 * e] = (uint32_t)(keys[e] >> 32);
        t->edges[2 * e + 1] = (uint32_t)keys[e];
        t->adjacency_start[t->edges[2 * e] + 1]++;
        t->adjacency_start[t->edges[2 * e + 1] + 1]++;
    }
    vebs__free(ctx, keys);
    for (uint32_t v = 0; v < t->vertex_count; v++)
        t->adjacency_start[v + 1] += t->adjacency_start[v];
    /* Fill in edge order, so each vertex's neighbours come out sorted by edge id. */
    uint32_t *fill = vebs__malloc_array(ctx, t->vertex_count, sizeof *fill);
    if (fill == NULL)
        return vebs__out_of_memory("mesh adjacency");
    memcpy(fill, t->adjacency_start, t->vertex_count * sizeof *fill);
    for (uint32_t e = 0; e < edge_count; e++) {
        uint32_t a = t->edges[2 * e], b = t->edges[2 * e + 1];
        t->adjacency[fill[a]] = b, t->adjacency_edge[fill[a]++] = e;
        t->adjacency[fill[b]] = a, t->adjacency_edge[fill[b]++] = e;
    }
    vebs__free(ctx, fill);
    return VEBS_OK;
}

/* Components by union-find over the edges; ids in order of each component's lowest vertex. */
static int32_t build_components(vebs__topology *t)
{
    vebs_context *ctx = t->base.ctx;
    uint32_t n = t->vertex_count;
    t->components = vebs__malloc_array(ctx, n, sizeof *t->components);
    uint32_t *parent = vebs__union_find_create(ctx, n);
    if (!t->components || !parent) {
        vebs__free(ctx, parent);
        return vebs__out_of_memory("mesh components");
    }
    for (uint32_t e = 0; e < t->edge_count; e++)
        vebs__union_find_unite(parent, t->edges[2 * e], t->edges[2 * e + 1]);
    uint32_t count = 0;
    for (uint32_t v = 0; v < n; v++) {
        uint32_t r = vebs__union_find_root(parent, v);
        t->components[v] = r == v ? count++ : t->components[r];
    }
    t->component_count = count;
    vebs__free(ctx, parent);
    return VEBS_OK;
}

/* Duplicate triangles: same vertex set as an earlier triangle (any order). */
static int32_t count_duplicates(vebs__topology *t)
{
    vebs_context *ctx = t->base.ctx;
    uint32_t m = t->triangle_count;
    uint64_t *keys = vebs__malloc_array(ctx, 2 * (size_t)m, sizeof *keys);
    if (keys == NULL)
        return vebs__out_of_memory("duplicate-face check");
    for (uint32_t f = 0; f < m; f++) {
        uint32_t a = t->triangles[3 * f], b = t->triangles[3 * f + 1], c = t->triangles[3 * f + 2], s;
        if (a > b) s = a, a = b, b = s;
        if (b > c) s = b, b = c, c = s;
        if (a > b) s = a, a = b, b = s;
        keys[2 * f] = (uint64_t)a << 32 | b;
        keys[2 * f + 1] = c;
    }
    int32_t status = vebs__sort_u64(ctx, keys, m, 2); /* orders by (a,b) only */
    if (status != VEBS_OK) {
        vebs__free(ctx, keys);
        return status;
    }
    for (uint32_t i = 0; i < m;) {
        uint32_t j = i;
        while (j < m && keys[2 * j] == keys[2 * i])
            j++;
        for (uint32_t x = i + 1; x < j; x++)
            for (uint32_t y = i; y < x; y++)
                if (keys[2 * x + 1] == keys[2 * y + 1]) {
                    t->duplicate_count++;
                    break;
                }
        i = j;
    }
    vebs__free(ctx, keys);
    return VEBS_OK;
}

static int32_t build_topology(vebs_context *ctx, uint32_t n, const uint32_t *face_sizes,
                              uint32_t face_count, const uint32_t *indices, uint64_t index_count,
                              vebs__topology **out)
{
    *out = NULL;
    if (face_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "the mesh has no faces");
    if (face_count > VEBS_MAX_ELEMENTS || index_count > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u faces with %llu indices exceed the limit of %u",
                          face_count, (unsigned long long)index_count, VEBS_MAX_ELEMENTS);
    uint64_t triangles = 0, sum = 0;
    for (uint32_t f = 0; f < face_count; f++) {
        uint32_t s = face_sizes ? face_sizes[f] : 3;
        if (s < 3)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "face %u has %u vertices; a face needs at least 3",
                              f, s);
        sum += s;
        triangles += s - 2;
        if (sum > index_count)
            return vebs__fail(VEBS_ERROR_MISMATCH,
                              "face sizes add up to more than the %llu indices given (at face %u)",
                              (unsigned long long)index_count, f);
    }
    if (sum != index_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "face sizes add up to %llu, but %llu indices were given",
                          (unsigned long long)sum, (unsigned long long)index_count);
    if (triangles > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "the faces make %llu triangles, over the limit of %u",
                          (unsigned long long)triangles, VEBS_MAX_ELEMENTS);
    for (uint64_t i = 0; i < index_count; i++)
        if (indices[i] >= n) {
            uint64_t at = 0;
            uint32_t f = 0;
            while (face_sizes && at + face_sizes[f] <= i)
                at += face_sizes[f++];
            if (!face_sizes)
                f = (uint32_t)(i / 3);
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                              "%s %u references vertex %u, but the mesh has %u vertices",
                              face_sizes ? "face" : "triangle", f, indices[i], n);
        }

    vebs__topology *t = vebs__calloc(ctx, 1, sizeof *t);
    if (t == NULL)
        return vebs__out_of_memory("a mesh topology");
    vebs__object_init(&t->base, ctx);
    t->vertex_count = n;
    t->triangle_count = (uint32_t)triangles;
    t->polygon_count = face_count;
    t->polygon_index_count = index_count;
    t->triangles = vebs__malloc_array(ctx, 3 * (size_t)triangles, sizeof *t->triangles);
    t->triangle_polygon = vebs__malloc_array(ctx, (size_t)triangles, sizeof *t->triangle_polygon);
    t->polygon_sizes = vebs__malloc_array(ctx, face_count, sizeof *t->polygon_sizes);
    t->polygon_offsets = vebs__malloc_array(ctx, (size_t)face_count + 1, sizeof *t->polygon_offsets);
    t->polygon_indices = vebs__malloc_array(ctx, (size_t)index_count, sizeof *t->polygon_indices);
    int32_t status = VEBS_OK;
    if (!t->triangles || !t->triangle_polygon || !t->polygon_sizes || !t->polygon_offsets ||
        !t->polygon_indices) {
        status = vebs__out_of_memory("mesh faces");
        goto fail;
    }
    memcpy(t->polygon_indices, indices, (size_t)index_count * sizeof *indices);
    /* Fan triangulation from each polygon's first corner: it depends on topology alone, so a face
     * and its blendshapes (and a source and target of one topology) triangulate alike. */
    uint64_t at = 0;
    uint32_t tri = 0;
    for (uint32_t f = 0; f < face_count; f++) {
        uint32_t s = face_sizes ? face_sizes[f] : 3;
        t->polygon_sizes[f] = s;
        t->polygon_offsets[f] = at;
        for (uint32_t c = 1; c + 1 < s; c++, tri++) {
            t->triangles[3 * (size_t)tri] = indices[at];
            t->triangles[3 * (size_t)tri + 1] = indices[at + c];
            t->triangles[3 * (size_t)tri + 2] = indices[at + c + 1];
            t->triangle_polygon[tri] = f;
        }
        at += s;
    }
    t->polygon_offsets[face_count] = at;
    if ((status = build_edges(t)) != VEBS_OK || (status = build_components(t)) != VEBS_OK ||
        (status = count_duplicates(t)) != VEBS_OK)
        goto fail;
    for (uint32_t v = 0; v < n; v++)
        if (t->adjacency_start[v] == t->adjacency_start[v + 1])
            t->isolated_count++;
    *out = t;
    return VEBS_OK;
fail:
    topology_free(t);
    return status;
}

double vebs__triangle_area2(const double *p, const uint32_t *tri, double *n)
{
    const double *a = p + 3 * (size_t)tri[0], *b = p + 3 * (size_t)tri[1], *c = p + 3 * (size_t)tri[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double x[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    if (n)
        n[0] = x[0], n[1] = x[1], n[2] = x[2];
    return sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
}

/* Per-positions facts: bounds, mean edge length, degenerate triangles (area <= 1e-12 of the mean). */
static void measure(vebs_mesh *m)
{
    const vebs__topology *t = m->topo;
    const double *p = m->positions;
    for (int c = 0; c < 3; c++)
        m->bounds_min[c] = INFINITY, m->bounds_max[c] = -INFINITY;
    for (uint32_t v = 0; v < t->vertex_count; v++)
        for (int c = 0; c < 3; c++) {
            double x = p[3 * (size_t)v + c];
            m->bounds_min[c] = x < m->bounds_min[c] ? x : m->bounds_min[c];
            m->bounds_max[c] = x > m->bounds_max[c] ? x : m->bounds_max[c];
        }
    double sum = 0;
    for (uint32_t e = 0; e < t->edge_count; e++) {
        const double *a = p + 3 * (size_t)t->edges[2 * e], *b = p + 3 * (size_t)t->edges[2 * e + 1];
        sum += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
    }
    m->mean_edge_length = t->edge_count ? sum / t->edge_count : 0;
    double area_sum = 0;
    for (uint32_t f = 0; f < t->triangle_count; f++)
        area_sum += vebs__triangle_area2(p, t->triangles + 3 * (size_t)f, NULL);
    double limit = 1e-12 * area_sum / t->triangle_count;
    m->degenerate_count = 0;
    for (uint32_t f = 0; f < t->triangle_count; f++)
        if (vebs__triangle_area2(p, t->triangles + 3 * (size_t)f, NULL) <= limit)
            m->degenerate_count++;
}

static int32_t mesh_on_topology(vebs_context *ctx, vebs__topology *topo, const double *positions,
                                vebs_mesh **out)
{
    uint32_t n = topo->vertex_count;
    for (size_t i = 0; i < 3 * (size_t)n; i++)
        if (!isfinite(positions[i]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vertex %zu has a non-finite coordinate %c", i / 3,
                              "xyz"[i % 3]);
    vebs_mesh *m = vebs__calloc(ctx, 1, sizeof *m);
    double *p = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *p);
    if (!m || !p) {
        vebs__free(ctx, m);
        vebs__free(ctx, p);
        return vebs__out_of_memory("mesh positions");
    }
    memcpy(p, positions, 3 * (size_t)n * sizeof *p);
    vebs__object_init(&m->base, ctx);
    m->topo = topo;
    vebs__object_retain(&topo->base);
    m->positions = p;
    measure(m);
    *out = m;
    return VEBS_OK;
}

int32_t vebs__mesh_build(vebs_context *ctx, const double *positions, uint32_t vertex_count,
                         const uint32_t *face_sizes, uint32_t face_count, const uint32_t *indices,
                         uint64_t index_count, vebs_mesh **out)
{
    *out = NULL;
    if (vertex_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "the mesh has no vertices");
    if (vertex_count > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u vertices exceed the limit of %u", vertex_count,
                          VEBS_MAX_ELEMENTS);
    for (size_t i = 0; i < 3 * (size_t)vertex_count; i++)
        if (!isfinite(positions[i]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vertex %zu has a non-finite coordinate %c", i / 3,
                              "xyz"[i % 3]);
    vebs__topology *topo;
    int32_t status = build_topology(ctx, vertex_count, face_sizes, face_count, indices, index_count, &topo);
    if (status != VEBS_OK)
        return status;
    status = mesh_on_topology(ctx, topo, positions, out);
    topology_release(topo);
    return status;
}

int32_t vebs__mesh_with_positions(const vebs_mesh *base, const double *positions, vebs_mesh **out)
{
    return mesh_on_topology(base->base.ctx, base->topo, positions, out);
}

int vebs__same_topology(const vebs_mesh *a, const vebs_mesh *b)
{
    if (a->topo == b->topo)
        return 1;
    return a->topo->vertex_count == b->topo->vertex_count &&
           a->topo->triangle_count == b->topo->triangle_count &&
           memcmp(a->topo->triangles, b->topo->triangles,
                  3 * (size_t)a->topo->triangle_count * sizeof(uint32_t)) == 0;
}

/* Imports a host position array into a temporary packed double array. */
static int32_t import_host_positions(vebs_context *ctx, const void *positions, uint32_t vertex_count,
                                     uint32_t stride, int32_t type, double **out)
{
    *out = NULL;
    int32_t status = vebs__check_positions(positions, vertex_count, stride, type, "positions");
    if (status != VEBS_OK)
        return status;
    if (vertex_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "the mesh has no vertices");
    if (vertex_count > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u vertices exceed the limit of %u", vertex_count,
                          VEBS_MAX_ELEMENTS);
    double *p = vebs__malloc_array(ctx, 3 * (size_t)vertex_count, sizeof *p);
    if (p == NULL)
        return vebs__out_of_memory("mesh positions");
    status = vebs__import_positions(positions, vertex_count, stride, type, p, "positions");
    if (status != VEBS_OK) {
        vebs__free(ctx, p);
        return status;
    }
    *out = p;
    return VEBS_OK;
}

VEBS_API int32_t vebs_mesh_create(vebs_context *ctx, const void *positions, uint32_t vertex_count,
                                  uint32_t position_stride, int32_t position_type,
                                  const uint32_t *triangles, uint32_t triangle_count,
                                  uint32_t triangle_stride, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    ctx = vebs__context_or_default(ctx);
    if (triangle_count > 0 && triangles == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "triangles is NULL but triangle_count is %u",
                          triangle_count);
    if (triangle_stride < 12 || triangle_stride % 4 != 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "triangle_stride %u must be at least 12 bytes and a multiple of 4", triangle_stride);
    if (triangle_count > VEBS_MAX_ELEMENTS / 3)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u triangles exceed the limit of %u", triangle_count,
                          VEBS_MAX_ELEMENTS / 3);
    double *p;
    int32_t status = import_host_positions(ctx, positions, vertex_count, position_stride, position_type, &p);
    if (status != VEBS_OK)
        return status;
    uint32_t *packed = vebs__malloc_array(ctx, 3 * (size_t)triangle_count, sizeof *packed);
    if (packed == NULL) {
        vebs__free(ctx, p);
        return vebs__out_of_memory("mesh triangles");
    }
    for (uint32_t f = 0; f < triangle_count; f++)
        memcpy(packed + 3 * (size_t)f, (const unsigned char *)triangles + (size_t)f * triangle_stride,
               3 * sizeof *packed);
    status = vebs__mesh_build(ctx, p, vertex_count, NULL, triangle_count, packed, 3 * (uint64_t)triangle_count, out);
    vebs__free(ctx, packed);
    vebs__free(ctx, p);
    return status;
}

VEBS_API int32_t vebs_mesh_create_polygons(vebs_context *ctx, const void *positions,
                                           uint32_t vertex_count, uint32_t position_stride,
                                           int32_t position_type, const uint32_t *face_sizes,
                                           uint32_t face_count, const uint32_t *indices,
                                           uint64_t index_count, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    ctx = vebs__context_or_default(ctx);
    if ((face_count > 0 && face_sizes == NULL) || (index_count > 0 && indices == NULL))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "face_sizes or indices is NULL with a nonzero count");
    double *p;
    int32_t status = import_host_positions(ctx, positions, vertex_count, position_stride, position_type, &p);
    if (status != VEBS_OK)
        return status;
    status = vebs__mesh_build(ctx, p, vertex_count, face_sizes, face_count, indices, index_count, out);
    vebs__free(ctx, p);
    return status;
}

VEBS_API int32_t vebs_mesh_with_positions(const vebs_mesh *base, const void *positions,
                                          uint32_t vertex_count, uint32_t position_stride,
                                          int32_t position_type, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(base);
    if (vertex_count != base->topo->vertex_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "%u positions given for a mesh of %u vertices", vertex_count,
                          base->topo->vertex_count);
    double *p;
    int32_t status = import_host_positions(base->base.ctx, positions, vertex_count, position_stride, position_type, &p);
    if (status != VEBS_OK)
        return status;
    status = vebs__mesh_with_positions(base, p, out);
    vebs__free(base->base.ctx, p);
    return status;
}

VEBS_API int32_t vebs_mesh_subset(const vebs_mesh *mesh, const uint32_t *ranges, uint32_t range_count,
                                  uint32_t *old_index, uint32_t old_index_capacity, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(ranges);
    const vebs__topology *t = mesh->topo;
    vebs_context *ctx = mesh->base.ctx;
    if (range_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_mesh_subset: no vertex ranges given");
    for (uint32_t r = 0; r < range_count; r++)
        if (ranges[2 * r] > ranges[2 * r + 1] || ranges[2 * r + 1] >= t->vertex_count)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                              "range %u is [%u, %u]; ranges must be ordered and below the vertex count %u", r,
                              ranges[2 * r], ranges[2 * r + 1], t->vertex_count);
    uint32_t *new_index = vebs__malloc_array(ctx, t->vertex_count, sizeof *new_index);
    if (new_index == NULL)
        return vebs__out_of_memory("a vertex map");
    for (uint32_t v = 0; v < t->vertex_count; v++)
        new_index[v] = UINT32_MAX;
    for (uint32_t r = 0; r < range_count; r++)
        for (uint32_t v = ranges[2 * r]; v <= ranges[2 * r + 1]; v++)
            new_index[v] = 0;
    uint32_t n = 0;
    for (uint32_t v = 0; v < t->vertex_count; v++)
        if (new_index[v] == 0)
            new_index[v] = n++;
    int32_t status = VEBS_OK;
    if (old_index && old_index_capacity < n) {
        status = vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "old_index holds %u entries; the subset has %u vertices",
                            old_index_capacity, n);
        goto done;
    }
    double *p = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *p);
    uint32_t *sizes = vebs__malloc_array(ctx, t->polygon_count, sizeof *sizes);
    uint32_t *indices = vebs__malloc_array(ctx, (size_t)t->polygon_index_count, sizeof *indices);
    if (!p || !sizes || !indices) {
        status = vebs__out_of_memory("a sub-mesh");
        goto free_parts;
    }
    for (uint32_t v = 0; v < t->vertex_count; v++)
        if (new_index[v] != UINT32_MAX) {
            memcpy(p + 3 * (size_t)new_index[v], mesh->positions + 3 * (size_t)v, 3 * sizeof *p);
            if (old_index)
                old_index[new_index[v]] = v;
        }
    uint32_t faces = 0;
    uint64_t count = 0;
    for (uint32_t f = 0; f < t->polygon_count; f++) {
        const uint32_t *face = t->polygon_indices + t->polygon_offsets[f];
        uint32_t s = t->polygon_sizes[f], c = 0;
        while (c < s && new_index[face[c]] != UINT32_MAX)
            c++;
        if (c < s)
            continue;
        for (c = 0; c < s; c++)
            indices[count++] = new_index[face[c]];
        sizes[faces++] = s;
    }
    status = vebs__mesh_build(ctx, p, n, sizes, faces, indices, count, out);
free_parts:
    vebs__free(ctx, p);
    vebs__free(ctx, sizes);
    vebs__free(ctx, indices);
done:
    vebs__free(ctx, new_index);
    return status;
}

VEBS_API void vebs_mesh_destroy(vebs_mesh *mesh)
{
    if (mesh == NULL || !vebs__object_release(&mesh->base))
        return;
    vebs_context *ctx = mesh->base.ctx;
    topology_release(mesh->topo);
    vebs__free(ctx, mesh->positions);
    vebs__free(ctx, mesh);
    vebs__context_release(ctx);
}

VEBS_API int32_t vebs_mesh_get_i64(const vebs_mesh *mesh, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(value);
    const vebs__topology *t = mesh->topo;
    switch (key) {
    case VEBS_MESH_VERTEX_COUNT: *value = t->vertex_count; break;
    case VEBS_MESH_TRIANGLE_COUNT: *value = t->triangle_count; break;
    case VEBS_MESH_POLYGON_COUNT: *value = t->polygon_count; break;
    case VEBS_MESH_POLYGON_INDEX_COUNT: *value = (int64_t)t->polygon_index_count; break;
    case VEBS_MESH_EDGE_COUNT: *value = t->edge_count; break;
    case VEBS_MESH_COMPONENT_COUNT: *value = t->component_count; break;
    case VEBS_MESH_DEGENERATE_TRIANGLE_COUNT: *value = mesh->degenerate_count; break;
    case VEBS_MESH_DUPLICATE_TRIANGLE_COUNT: *value = t->duplicate_count; break;
    case VEBS_MESH_NONMANIFOLD_EDGE_COUNT: *value = t->nonmanifold_count; break;
    case VEBS_MESH_ISOLATED_VERTEX_COUNT: *value = t->isolated_count; break;
    case VEBS_MESH_BOUNDARY_EDGE_COUNT: *value = t->boundary_count; break;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_mesh_get_i64: no integer query with key %d", key);
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_mesh_get_f64(const vebs_mesh *mesh, int32_t key, double *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(value);
    switch (key) {
    case VEBS_MESH_MEAN_EDGE_LENGTH: *value = mesh->mean_edge_length; break;
    case VEBS_MESH_BOUNDING_DIAGONAL: {
        double s = 0;
        for (int c = 0; c < 3; c++)
            s += (mesh->bounds_max[c] - mesh->bounds_min[c]) * (mesh->bounds_max[c] - mesh->bounds_min[c]);
        *value = sqrt(s);
        break;
    }
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "vebs_mesh_get_f64: no real query with key %d", key);
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_mesh_bounds(const vebs_mesh *mesh, double *min_xyz, double *max_xyz)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(min_xyz);
    VEBS__CHECK_NULL(max_xyz);
    memcpy(min_xyz, mesh->bounds_min, sizeof mesh->bounds_min);
    memcpy(max_xyz, mesh->bounds_max, sizeof mesh->bounds_max);
    return VEBS_OK;
}

VEBS_API int32_t vebs_mesh_copy_positions(const vebs_mesh *mesh, void *out, uint32_t capacity,
                                          uint32_t stride, int32_t type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(out);
    return vebs__copy_positions_out(mesh->positions, mesh->topo->vertex_count, out, capacity, stride, type, __func__);
}

VEBS_API int32_t vebs_mesh_copy_triangles(const vebs_mesh *mesh, uint32_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, mesh->topo->triangle_count, "triangles");
    if (status == VEBS_OK)
        memcpy(out, mesh->topo->triangles, 3 * (size_t)mesh->topo->triangle_count * sizeof *out);
    return status;
}

VEBS_API int32_t vebs_mesh_copy_polygons(const vebs_mesh *mesh, uint32_t *face_sizes,
                                         uint32_t size_capacity, uint32_t *indices,
                                         uint64_t index_capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(face_sizes);
    VEBS__CHECK_NULL(indices);
    const vebs__topology *t = mesh->topo;
    int32_t status = vebs__check_capacity(size_capacity, t->polygon_count, "face sizes");
    if (status == VEBS_OK)
        status = vebs__check_capacity(index_capacity, t->polygon_index_count, "indices");
    if (status == VEBS_OK) {
        memcpy(face_sizes, t->polygon_sizes, t->polygon_count * sizeof *face_sizes);
        memcpy(indices, t->polygon_indices, (size_t)t->polygon_index_count * sizeof *indices);
    }
    return status;
}

VEBS_API int32_t vebs_mesh_copy_components(const vebs_mesh *mesh, uint32_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, mesh->topo->vertex_count, "vertices");
    if (status == VEBS_OK)
        memcpy(out, mesh->topo->components, mesh->topo->vertex_count * sizeof *out);
    return status;
}

VEBS_API int32_t vebs_mesh_copy_edges(const vebs_mesh *mesh, uint32_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(out);
    int32_t status = vebs__check_capacity(capacity, mesh->topo->edge_count, "edges");
    if (status == VEBS_OK)
        memcpy(out, mesh->topo->edges, 2 * (size_t)mesh->topo->edge_count * sizeof *out);
    return status;
}
