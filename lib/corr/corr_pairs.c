/* Correspondence from geometry: triangle pairs by centroid proximity searched both ways, every target
 * vertex's closest point on the source, the host-pairs correspondence (vebs_corr_from_pairs), and the
 * per-vertex query. */
#include "corr/corr_pairs.h"

#include "base/parallel.h"
#include "geometry/bvh.h"
#include "geometry/closest_point.h"
#include "geometry/edge_triangles.h"
#include "geometry/incidence.h"
#include "geometry/normals.h"
#include "geometry/spatial_grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* (b - a) x (c - a) of one triangle. */
static void triangle_normal(const double *p, const uint32_t *tri, double *n)
{
    vebs__triangle_area2(p, tri, n);
}

/* Centroids and test normals of a mesh's triangles (3 doubles each): n_t = (b - a) x (c - a), unless
 * n_t . s_t < 0 (or n_t = 0) for s_t the sum of the normals of the triangles sharing an edge with t: then
 * s_t. */
static int32_t centroids_normals(vebs_context *ctx, const vebs__topology *topo, const double *p, double *centroids,
                                 double *normals)
{
    uint32_t count = topo->triangle_count;
    double *own = vebs__malloc_array(ctx, 3 * (size_t)count, sizeof *own);
    uint32_t *edge_start, *edge_triangles;
    if (own == NULL)
        return vebs__out_of_memory("triangle normals");
    int32_t status = vebs__edge_triangles(ctx, topo, NULL, &edge_start, &edge_triangles);
    if (status != VEBS_OK) {
        vebs__free(ctx, own);
        return status;
    }
    for (uint32_t t = 0; t < count; t++) {
        const uint32_t *tri = topo->triangles + 3 * (size_t)t;
        for (int c = 0; c < 3; c++)
            centroids[3 * (size_t)t + c] = (p[3 * (size_t)tri[0] + c] + p[3 * (size_t)tri[1] + c] +
                                            p[3 * (size_t)tri[2] + c]) / 3;
        triangle_normal(p, tri, own + 3 * (size_t)t);
    }
    /* s_t accumulates over each edge's triangle list: every other triangle on an edge of t. */
    memset(normals, 0, 3 * (size_t)count * sizeof *normals);
    for (uint32_t e = 0; e < topo->edge_count; e++)
        for (uint32_t i = edge_start[e]; i < edge_start[e + 1]; i++)
            for (uint32_t j = edge_start[e]; j < edge_start[e + 1]; j++)
                if (i != j)
                    for (int c = 0; c < 3; c++)
                        normals[3 * (size_t)edge_triangles[i] + c] += own[3 * (size_t)edge_triangles[j] + c];
    for (uint32_t t = 0; t < count; t++) {
        double *n = own + 3 * (size_t)t, *s = normals + 3 * (size_t)t;
        int zero = n[0] == 0 && n[1] == 0 && n[2] == 0;
        if (!(zero || dot3(n, s) < 0))
            s[0] = n[0], s[1] = n[1], s[2] = n[2];
    }
    vebs__free(ctx, own), vebs__free(ctx, edge_start), vebs__free(ctx, edge_triangles);
    return VEBS_OK;
}

/* ---- Closest compatible triangle, one direction ------------------------------------------------ */

typedef struct {
    uint32_t *ids;
    double *distances;
    uint32_t capacity;
    int32_t status;
} worker_buffer;

typedef struct {
    vebs_context *ctx;
    const double *from_centroids, *from_normals;
    const double *to_normals;
    const vebs__grid *to_grid; /* over the other side's centroids */
    double threshold;
    uint32_t *best;            /* per `from` triangle: its match, or UINT32_MAX */
    worker_buffer *buffers;
} match_job;

static int grow(vebs_context *ctx, worker_buffer *b, uint32_t needed)
{
    uint32_t *ids = vebs__malloc_array(ctx, needed, sizeof *ids);
    double *d = vebs__malloc_array(ctx, needed, sizeof *d);
    if (!ids || !d) {
        vebs__free(ctx, ids);
        vebs__free(ctx, d);
        return 0;
    }
    vebs__free(ctx, b->ids);
    vebs__free(ctx, b->distances);
    b->ids = ids, b->distances = d, b->capacity = needed;
    return 1;
}

static void match_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    match_job *job = arg;
    worker_buffer *b = &job->buffers[worker];
    for (uint32_t f = begin; f < end && b->status == VEBS_OK; f++) {
        const double *q = job->from_centroids + 3 * (size_t)f, *n = job->from_normals + 3 * (size_t)f;
        uint32_t found = vebs__grid_within(job->to_grid, q, job->threshold, b->ids, b->distances, b->capacity);
        if (found > b->capacity) {
            if (!grow(job->ctx, b, found)) {
                b->status = VEBS_ERROR_OUT_OF_MEMORY;
                return;
            }
            vebs__grid_within(job->to_grid, q, job->threshold, b->ids, b->distances, b->capacity);
        }
        uint32_t best = UINT32_MAX;
        double best_d = INFINITY;
        for (uint32_t i = 0; i < found; i++) {
            uint32_t t = b->ids[i];
            if (!(dot3(n, job->to_normals + 3 * (size_t)t) > 0))
                continue;
            if (b->distances[i] < best_d || (b->distances[i] == best_d && t < best)) {
                best_d = b->distances[i];
                best = t;
            }
        }
        job->best[f] = best;
    }
}

/* best[f] for every `from` triangle against the `to` side, in parallel (results per index). */
static int32_t match_one_way(vebs_context *ctx, const double *from_centroids, const double *from_normals,
                             uint32_t from_count, const double *to_centroids, const double *to_normals,
                             uint32_t to_count, double threshold, uint32_t *best)
{
    vebs__grid grid;
    int32_t status = vebs__grid_build(ctx, to_centroids, NULL, to_count, threshold, &grid);
    if (status != VEBS_OK)
        return status;
    uint32_t workers = vebs__parallel_workers(ctx, from_count, 256);
    worker_buffer *buffers = vebs__calloc(ctx, workers, sizeof *buffers);
    if (buffers == NULL) {
        vebs__grid_free(&grid);
        return vebs__out_of_memory("triangle matching buffers");
    }
    for (uint32_t w = 0; w < workers && status == VEBS_OK; w++)
        if (!grow(ctx, &buffers[w], 256))
            status = vebs__out_of_memory("triangle matching buffers");
    if (status == VEBS_OK) {
        match_job job = {ctx, from_centroids, from_normals, to_normals, &grid, threshold, best, buffers};
        vebs__parallel_for(ctx, from_count, 256, match_range, &job);
        for (uint32_t w = 0; w < workers; w++)
            if (buffers[w].status != VEBS_OK)
                status = vebs__out_of_memory("triangle matching buffers");
    }
    for (uint32_t w = 0; w < workers; w++) {
        vebs__free(ctx, buffers[w].ids);
        vebs__free(ctx, buffers[w].distances);
    }
    vebs__free(ctx, buffers);
    vebs__grid_free(&grid);
    return status;
}

static int compare_pair(const void *a, const void *b)
{
    const uint32_t *x = a, *y = b;
    if (x[1] != y[1])
        return (x[1] > y[1]) - (x[1] < y[1]);
    return (x[0] > y[0]) - (x[0] < y[0]);
}

/* Sorts pairs by (target, source), drops repeats, and appends (identity, t) for every target triangle
 * without a pair. `pairs` must have room for `count + target_triangle_count` pairs. Returns the count. */
static uint32_t finish_pairs(uint32_t *pairs, uint32_t count, uint32_t target_triangle_count, uint8_t *covered)
{
    qsort(pairs, count, 2 * sizeof *pairs, compare_pair);
    uint32_t kept = 0;
    for (uint32_t i = 0; i < count; i++) {
        if (kept && pairs[2 * (size_t)(kept - 1)] == pairs[2 * (size_t)i] &&
            pairs[2 * (size_t)(kept - 1) + 1] == pairs[2 * (size_t)i + 1])
            continue;
        pairs[2 * (size_t)kept] = pairs[2 * (size_t)i];
        pairs[2 * (size_t)kept + 1] = pairs[2 * (size_t)i + 1];
        kept++;
    }
    memset(covered, 0, target_triangle_count);
    for (uint32_t i = 0; i < kept; i++)
        covered[pairs[2 * (size_t)i + 1]] = 1;
    uint32_t n = kept;
    for (uint32_t t = 0; t < target_triangle_count; t++)
        if (!covered[t]) {
            pairs[2 * (size_t)n] = VEBS__CORR_IDENTITY_SOURCE;
            pairs[2 * (size_t)n + 1] = t;
            n++;
        }
    /* The identity pairs sort last within their target triangle (their source is UINT32_MAX). */
    qsort(pairs, n, 2 * sizeof *pairs, compare_pair);
    return n;
}

int32_t vebs__corr_match_triangles(vebs_context *ctx, const vebs__topology *source, const double *source_positions,
                                   const vebs_mesh *target, double threshold, uint32_t **pairs, uint32_t *pair_count)
{
    *pairs = NULL;
    *pair_count = 0;
    uint32_t ms = source->triangle_count, mt = target->topo->triangle_count;
    if ((uint64_t)ms + 2 * (uint64_t)mt > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%u source and %u target triangles give too many pairs", ms, mt);
    double *sc = vebs__malloc_array(ctx, 3 * (size_t)ms, sizeof *sc);
    double *sn = vebs__malloc_array(ctx, 3 * (size_t)ms, sizeof *sn);
    double *tc = vebs__malloc_array(ctx, 3 * (size_t)mt, sizeof *tc);
    double *tn = vebs__malloc_array(ctx, 3 * (size_t)mt, sizeof *tn);
    uint32_t *best_t = vebs__malloc_array(ctx, ms, sizeof *best_t);
    uint32_t *best_s = vebs__malloc_array(ctx, mt, sizeof *best_s);
    uint32_t *out = vebs__malloc_array(ctx, 2 * ((size_t)ms + 2 * (size_t)mt), sizeof *out);
    uint8_t *covered = vebs__malloc(ctx, mt);
    int32_t status = VEBS_OK;
    if (!sc || !sn || !tc || !tn || !best_t || !best_s || !out || !covered)
        status = vebs__out_of_memory("triangle matching");
    if (status == VEBS_OK)
        status = centroids_normals(ctx, source, source_positions, sc, sn);
    if (status == VEBS_OK)
        status = centroids_normals(ctx, target->topo, target->positions, tc, tn);
    if (status == VEBS_OK)
        status = match_one_way(ctx, sc, sn, ms, tc, tn, mt, threshold, best_t);
    if (status == VEBS_OK)
        status = match_one_way(ctx, tc, tn, mt, sc, sn, ms, threshold, best_s);
    if (status == VEBS_OK) {
        uint32_t n = 0;
        for (uint32_t s = 0; s < ms; s++)
            if (best_t[s] != UINT32_MAX)
                out[2 * (size_t)n] = s, out[2 * (size_t)n + 1] = best_t[s], n++;
        for (uint32_t t = 0; t < mt; t++)
            if (best_s[t] != UINT32_MAX)
                out[2 * (size_t)n] = best_s[t], out[2 * (size_t)n + 1] = t, n++;
        *pair_count = finish_pairs(out, n, mt, covered);
        *pairs = out;
        out = NULL;
    }
    vebs__free(ctx, sc), vebs__free(ctx, sn), vebs__free(ctx, tc), vebs__free(ctx, tn);
    vebs__free(ctx, best_t), vebs__free(ctx, best_s), vebs__free(ctx, out), vebs__free(ctx, covered);
    return status;
}

/* ---- Closest points of the target vertices on the source --------------------------------------- */

typedef struct {
    const vebs__bvh *bvh;
    const double *source_positions;
    const uint32_t *source_triangles;
    const double *target_positions, *target_normals;
    uint32_t *vertices;
    double *weights, *distances;
} closest_job;

static void closest_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    (void)worker;
    closest_job *job = arg;
    for (uint32_t v = begin; v < end; v++) {
        const double *q = job->target_positions + 3 * (size_t)v;
        vebs__surface_point hit;
        /* A valid (normal-compatible) point when there is one, else the plain closest point; the tree
         * is never empty, so the second query always answers. */
        if (!vebs__closest_point(job->bvh, job->source_positions, q, job->target_normals + 3 * (size_t)v, INFINITY,
                                 &hit))
            vebs__closest_point(job->bvh, job->source_positions, q, NULL, INFINITY, &hit);
        const uint32_t *tri = job->source_triangles + 3 * (size_t)hit.triangle;
        for (int k = 0; k < 3; k++) {
            job->vertices[3 * (size_t)v + k] = tri[k];
            job->weights[3 * (size_t)v + k] = hit.weights[k];
        }
        if (job->distances)
            job->distances[v] = hit.distance;
    }
}

int32_t vebs__corr_closest_points(vebs_context *ctx, const double *source_positions, const uint32_t *source_triangles,
                                  uint32_t source_triangle_count, const vebs_mesh *target, uint32_t *vertices,
                                  double *weights, double *distances)
{
    uint32_t nt = target->topo->vertex_count;
    if (source_triangle_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "the source has no triangles to correspond to");
    double *normals = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *normals);
    if (normals == NULL)
        return vebs__out_of_memory("target vertex normals");
    vebs__vertex_normals(target->positions, nt, target->topo->triangles, target->topo->triangle_count, normals);
    vebs__bvh bvh;
    int32_t status = vebs__bvh_build(ctx, source_triangles, source_triangle_count, source_positions, &bvh);
    if (status == VEBS_OK) {
        closest_job job = {&bvh, source_positions, source_triangles, target->positions, normals, vertices, weights,
                           distances};
        vebs__parallel_for(ctx, nt, 128, closest_range, &job);
        vebs__bvh_free(ctx, &bvh);
    }
    vebs__free(ctx, normals);
    return status;
}

/* ---- Host pairs ------------------------------------------------------------------------------- */

/* Corresponding points from host pairs, where no fit placed the source on the target: target vertex v
 * takes the closest point (source rest against target rest) on the source triangles paired with the
 * target triangles at v, so the point lies on a triangle the host matched even when the two rests are
 * not aligned; a vertex whose triangles have only identity pairs (or none) takes its closest point on
 * the whole source as in vebs__corr_closest_points. */
static int32_t points_from_pairs(vebs_context *ctx, const vebs_mesh *source, const vebs_mesh *target,
                                 const uint32_t *pairs, uint32_t pair_count, uint32_t *vertices, double *weights)
{
    const vebs__topology *ts = source->topo, *tt = target->topo;
    uint32_t nt = tt->vertex_count, mt = tt->triangle_count;
    int32_t status = vebs__corr_closest_points(ctx, source->positions, ts->triangles, ts->triangle_count, target,
                                               vertices, weights, NULL);
    if (status != VEBS_OK)
        return status;
    uint32_t *start = vebs__calloc(ctx, (size_t)mt + 1, sizeof *start);
    uint32_t *sources = vebs__malloc_array(ctx, pair_count, sizeof *sources);
    uint32_t *corner_start = NULL, *corners = NULL;
    if (!start || !sources) {
        vebs__free(ctx, start), vebs__free(ctx, sources);
        return vebs__out_of_memory("the pairs of each target triangle");
    }
    status = vebs__vertex_corners(ctx, tt->triangles, mt, nt, &corner_start, &corners);
    if (status == VEBS_OK) {
        uint32_t n = 0;
        for (uint32_t i = 0; i < pair_count; i++)
            if (pairs[2 * (size_t)i] != VEBS__CORR_IDENTITY_SOURCE)
                start[pairs[2 * (size_t)i + 1] + 1]++;
        for (uint32_t t = 0; t < mt; t++)
            start[t + 1] += start[t];
        /* pairs are sorted by target triangle, so the sources fill in order. */
        for (uint32_t i = 0; i < pair_count; i++)
            if (pairs[2 * (size_t)i] != VEBS__CORR_IDENTITY_SOURCE)
                sources[n++] = pairs[2 * (size_t)i];
        for (uint32_t v = 0; v < nt; v++) {
            const double *q = target->positions + 3 * (size_t)v;
            double best = INFINITY;
            uint32_t best_s = UINT32_MAX;
            double best_w[3] = {0, 0, 0};
            for (uint32_t c = corner_start[v]; c < corner_start[v + 1]; c++) {
                uint32_t t = corners[c] / 3;
                for (uint32_t i = start[t]; i < start[t + 1]; i++) {
                    uint32_t s = sources[i];
                    const uint32_t *tri = ts->triangles + 3 * (size_t)s;
                    double w[3], p[3];
                    double d2 = vebs__closest_on_triangle(source->positions + 3 * (size_t)tri[0],
                                                          source->positions + 3 * (size_t)tri[1],
                                                          source->positions + 3 * (size_t)tri[2], q, w, p);
                    if (d2 < best || (d2 == best && s < best_s)) {
                        best = d2, best_s = s;
                        best_w[0] = w[0], best_w[1] = w[1], best_w[2] = w[2];
                    }
                }
            }
            if (best_s == UINT32_MAX)
                continue;
            for (int k = 0; k < 3; k++) {
                vertices[3 * (size_t)v + k] = ts->triangles[3 * (size_t)best_s + k];
                weights[3 * (size_t)v + k] = best_w[k];
            }
        }
    }
    vebs__free(ctx, start), vebs__free(ctx, sources), vebs__free(ctx, corner_start), vebs__free(ctx, corners);
    return status;
}

VEBS_API int32_t vebs_corr_from_pairs(vebs_context *ctx, const vebs_mesh *source_rest, const vebs_mesh *target_rest,
                                      const uint32_t *pairs, uint32_t pair_count, vebs_corr **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(source_rest);
    VEBS__CHECK_NULL(target_rest);
    VEBS__CHECK_NULL(pairs);
    ctx = vebs__context_or_default(ctx);
    uint32_t ms = source_rest->topo->triangle_count, mt = target_rest->topo->triangle_count;
    uint32_t nt = target_rest->topo->vertex_count;
    if (pair_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_corr_from_pairs: no triangle pairs given");
    if ((uint64_t)pair_count + mt > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_corr_from_pairs: %u pairs are too many", pair_count);
    for (uint32_t i = 0; i < pair_count; i++) {
        uint32_t s = pairs[2 * (size_t)i], t = pairs[2 * (size_t)i + 1];
        if (s >= ms || t >= mt)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                              "pair %u is (source triangle %u, target triangle %u), but the source has %u "
                              "triangles and the target %u",
                              i, s, t, ms, mt);
    }
    uint32_t *all = vebs__malloc_array(ctx, 2 * ((size_t)pair_count + mt), sizeof *all);
    uint8_t *covered = vebs__malloc(ctx, mt);
    uint32_t *vertices = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *vertices);
    double *weights = vebs__malloc_array(ctx, 3 * (size_t)nt, sizeof *weights);
    int32_t status = VEBS_OK;
    if (!all || !covered || !vertices || !weights)
        status = vebs__out_of_memory("a correspondence from pairs");
    if (status == VEBS_OK) {
        memcpy(all, pairs, 2 * (size_t)pair_count * sizeof *all);
        uint32_t n = finish_pairs(all, pair_count, mt, covered);
        status = points_from_pairs(ctx, source_rest, target_rest, all, n, vertices, weights);
        if (status == VEBS_OK)
            status = vebs__corr_build(ctx, source_rest, target_rest, all, n, vertices, weights, out);
    }
    vebs__free(ctx, all), vebs__free(ctx, covered), vebs__free(ctx, vertices), vebs__free(ctx, weights);
    return status;
}
