/* The intersector: self-intersecting triangle pairs of the poses of one mesh, found with a triangle
 * tree (geometry/bvh.c) and the exact test (geometry/tri_tri.c), counted overall, between labelled parts, and relative
 * to a reference pose.
 *
 * A search refits the tree to the pose, splits the traversal of overlapping leaf pairs into tasks run
 * on the context's workers (one parallel loop; the calling thread reports progress after each of its
 * tasks), and within each overlapping leaf pair tests the triangle pairs whose boxes overlap and that
 * share no vertex index. Pairs are kept as sorted keys (s << 32 | t, s < t),
 * so the result does not depend on the schedule.
 *
 * Searches after the first are incremental against the reference pose R, whose pairs P(R) are known.
 * A triangle is moved when one of its vertices differs from R bitwise (in the stored coordinates).
 * Whether a pair is a pair (boxes, shared vertices, the exact test) is a function of the six corners
 * and the three-index triangles alone, so for a pose X
 *     P(X) = { (s, t) in P(R) : s, t both unmoved }  u  { (s, t) in P(X) : s or t moved },
 * the two parts disjoint. Only the second part is searched: a node is active when a moved triangle
 * is below it, the traversal drops node pairs with no active side, and within a leaf pair the
 * triangle pairs of two unmoved triangles are skipped. Both parts are sorted: one merge. Since P(R)
 * was itself found this way from an earlier reference (or by the first, full search), the result is
 * the full search's, pair for pair. */
#include "base/parallel.h"
#include "base/sort.h"
#include "geometry/bvh.h"
#include "geometry/mesh.h"
#include "geometry/predicates.h"
#include "geometry/tri_tri.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* Tasks per worker: enough to balance uneven subtrees. */
#define TASKS_PER_WORKER 32
/* Most triangles in a leaf of the intersector's tree: with the box tests over a leaf's lanes
 * vectorised, leaves of 32 took 0.93 of the time of leaves of 16 on the ICT poses (48 and 64: more
 * again; bench/README.md). */
#define LEAF_SIZE 32

struct vebs_intersector {
    vebs_context *ctx;
    const vebs_mesh *mesh;
    uint32_t vertex_count, triangle_count;
    vebs__bvh bvh;
    double *scratch;        /* the pose being searched, packed xyz, range-normalised */
    double *current;        /* the pose of the current pairs, as it was searched (a copy of scratch) */
    double *reference_pose; /* the pose of the reference pairs, as it was searched */
    uint8_t *vertex_moved;  /* search scratch, per vertex: differs from the reference pose */
    uint8_t *moved;         /* search scratch, per triangle id: a vertex moved */
    uint8_t *slot_moved;    /* search scratch, per tree slot: its triangle moved; lane_stride, zero-padded */
    float *lanes;           /* per search: the tree's slot boxes slot-major (6 x lane_stride, padded) */
    vebs__plane *planes;    /* per search: each slot's triangle plane (its corners in the tree's order) */
    uint32_t *leaf_shared;  /* per slot: the lanes of its leaf whose triangles share a vertex with it */
    uint32_t *lane_corners; /* the slots' corners slot-major (3 x lane_stride, padded) */
    size_t lane_stride;     /* triangle_count + LEAF_SIZE */
    uint8_t *node_moved;    /* search scratch, per tree node: a moved triangle below it */
    uint64_t *pairs;        /* current pairs, sorted keys */
    uint8_t *is_new;        /* per current pair: absent from the reference */
    uint64_t pair_count, new_count, candidate_count;
    uint64_t *reference;    /* reference pairs, sorted keys */
    uint64_t reference_count;
    int32_t *part;          /* per triangle: its part, -1 for none; NULL without labels */
    int32_t part_count;     /* 1 + the largest label */
};

static uint32_t key_first(uint64_t key) { return (uint32_t)(key >> 32); }
static uint32_t key_second(uint64_t key) { return (uint32_t)key; }

/* ------------------------------------------------------------------------------------------------ */
/* Search                                                                                            */
/* ------------------------------------------------------------------------------------------------ */

typedef struct {
    uint64_t *keys;
    size_t count, capacity;
    uint64_t candidates;
    int32_t status;
    char padding[64]; /* keeps workers' counters on separate cache lines */
} worker_result;

typedef struct {
    vebs_context *ctx;
    const vebs__bvh *bvh;
    const uint8_t *node_active; /* per node: a moved triangle below; NULL: every pair is searched */
    const float *lanes;          /* the boxes slot-major: lo x, y, z, hi x, y, z, each lane_stride floats */
    const uint32_t *lane_corners; /* the corners slot-major: 3 x lane_stride */
    const uint8_t *lane_active;   /* per slot: its triangle moved (zero past the last slot) */
    const vebs__plane *planes;    /* per slot: its triangle's plane in this pose */
    const uint32_t *leaf_shared;  /* per slot: the lanes of its own leaf that share a vertex with it */
    size_t lane_stride;           /* slots + LEAF_SIZE of padding */
    int32_t all_active;           /* a full search: every pair is searched */
    const double *positions;
    const uint32_t *tasks; /* 2 node ids per task */
    uint32_t task_count;
    worker_result *results;
    pthread_t caller;      /* the thread that called: the only one that reports progress */
    uint32_t done;         /* atomic: tasks finished */
    int32_t stop;          /* atomic: cancelled, or a worker failed */
    int32_t progress;      /* the caller's status from the progress hook */
    int32_t reported_all;  /* the caller's last report was the whole (it finished the last task) */
} search_job;

typedef struct {
    const search_job *job;
    worker_result *result;
    uint64_t candidates;
} leaf_visit;

static void append_key(vebs_context *ctx, worker_result *r, uint64_t key)
{
    if (r->status != VEBS_OK)
        return;
    if (r->count == r->capacity) {
        size_t capacity = r->capacity ? 2 * r->capacity : 256;
        uint64_t *grown = vebs__realloc(ctx, r->keys, capacity * sizeof *grown);
        if (grown == NULL) {
            r->status = VEBS_ERROR_OUT_OF_MEMORY;
            return;
        }
        r->keys = grown, r->capacity = capacity;
    }
    r->keys[r->count++] = key;
}

/* Lane y of a leaf is its slot index + y; a set of lanes is a mask, bit y for lane y. */
static const uint32_t LANE_BIT[LEAF_SIZE] = {
    1u << 0,  1u << 1,  1u << 2,  1u << 3,  1u << 4,  1u << 5,  1u << 6,  1u << 7,  1u << 8,  1u << 9,  1u << 10,
    1u << 11, 1u << 12, 1u << 13, 1u << 14, 1u << 15, 1u << 16, 1u << 17, 1u << 18, 1u << 19, 1u << 20, 1u << 21,
    1u << 22, 1u << 23, 1u << 24, 1u << 25, 1u << 26, 1u << 27, 1u << 28, 1u << 29, 1u << 30, 1u << 31};

/* The lanes of a leaf of `count` triangles. */
static uint32_t leaf_lanes(uint32_t count) { return count >= LEAF_SIZE ? ~0u : (1u << count) - 1; }

/* The lowest lane of a nonempty mask. */
static uint32_t lowest_lane(uint32_t mask)
{
#if defined(__GNUC__)
    return (uint32_t)__builtin_ctz(mask);
#else
    uint32_t y = 0;
    while (!(mask & 1u))
        mask >>= 1, y++;
    return y;
#endif
}

/* The lanes whose closed box shares a point with the box (lo, hi): a fixed trip count over the
 * slot-major copies of the boxes, each lane's six comparisons anded (bitwise: no branch) and its bit
 * or-ed in, which the compiler vectorises. Lanes past the leaf's end are other leaves' slots (or the
 * zero padding): callers mask them off. */
static VEBS__ALWAYS_INLINE uint32_t lanes_touching(const float *restrict lanes, size_t stride,
                                                  const float *restrict lo, const float *restrict hi)
{
    const float *lx = lanes, *ly = lanes + stride, *lz = lanes + 2 * stride, *hx = lanes + 3 * stride,
                *hy = lanes + 4 * stride, *hz = lanes + 5 * stride;
    uint32_t mask = 0;
    for (uint32_t y = 0; y < LEAF_SIZE; y++)
        mask |= LANE_BIT[y] & -(uint32_t)((lo[0] <= hx[y]) & (lx[y] <= hi[0]) & (lo[1] <= hy[y]) & (ly[y] <= hi[1]) &
                                          (lo[2] <= hz[y]) & (lz[y] <= hi[2]));
    return mask;
}

/* The lanes whose triangle shares a vertex index with u (its three corners), from the corners
 * slot-major (3 x stride). */
static VEBS__ALWAYS_INLINE uint32_t lanes_sharing(const uint32_t *restrict corners, size_t stride,
                                                  const uint32_t *restrict u)
{
    const uint32_t *c0 = corners, *c1 = corners + stride, *c2 = corners + 2 * stride;
    uint32_t mask = 0;
    for (uint32_t y = 0; y < LEAF_SIZE; y++)
        mask |= LANE_BIT[y] & -(uint32_t)((u[0] == c0[y]) | (u[1] == c0[y]) | (u[2] == c0[y]) | (u[0] == c1[y]) |
                                          (u[1] == c1[y]) | (u[2] == c1[y]) | (u[0] == c2[y]) | (u[1] == c2[y]) |
                                          (u[2] == c2[y]));
    return mask;
}

/* The lanes whose flag is set. */
static uint32_t lanes_flagged(const uint8_t *restrict flags)
{
    uint32_t mask = 0;
    for (uint32_t y = 0; y < LEAF_SIZE; y++)
        mask |= LANE_BIT[y] & -(uint32_t)(flags[y] != 0);
    return mask;
}

/* The triangle pairs of one pair of leaves (a == b: the pairs within one leaf). Between two leaves,
 * only triangles of a that touch b's box can pair; with an incremental search, a pair needs a moved
 * side. For each such triangle of a, the box test against all of b's lanes gives the mask of its
 * partners, whose bits are visited in order: the shared vertex test, then the exact test with the
 * two triangles' planes of this pose (computed once per slot). The tests over lanes have no branch
 * (mispredicted branches were most of the cost). */
VEBS__WIDE_VECTORS static void visit_leaf_pair(void *arg, uint32_t a, uint32_t b)
{
    leaf_visit *lv = arg;
    const search_job *job = lv->job;
    const vebs__bvh *bvh = job->bvh;
    const double *p = job->positions;
    const vebs__plane *planes = job->planes;
    const vebs__bvh_node *na = &bvh->nodes[a], *nb = &bvh->nodes[b];
    const size_t stride = job->lane_stride;
    const float *lanes_b = job->lanes + nb->index;
    const uint8_t *active = job->lane_active;
    const uint32_t *cb = job->lane_corners + nb->index;
    uint32_t xs = leaf_lanes(na->count), in_b = leaf_lanes(nb->count), active_b = in_b;
    if (!job->all_active) {
        active_b &= lanes_flagged(active + nb->index);
        if (active_b == 0)
            xs &= lanes_flagged(active + na->index);
    }
    if (a != b)
        xs &= lanes_touching(job->lanes + na->index, stride, nb->box, nb->box + 3);
    for (; xs != 0; xs &= xs - 1) {
        uint32_t x = lowest_lane(xs), i = na->index + x;
        const float *bi = bvh->boxes + 6 * (size_t)i;
        const uint32_t *u = bvh->corners + 3 * (size_t)i;
        uint32_t hits = lanes_touching(lanes_b, stride, bi, bi + 3) & (job->all_active | active[i] ? in_b : active_b);
        uint32_t kept = hits;
        if (a == b) {
            kept &= ~1u << x & ~job->leaf_shared[i]; /* the lanes after x that share no vertex with it */
        } else if (kept != 0) {
            kept &= ~lanes_sharing(cb, stride, u);
        }
        for (; kept != 0; kept &= kept - 1) {
            uint32_t j = nb->index + lowest_lane(kept);
            lv->candidates++;
            const uint32_t *v = bvh->corners + 3 * (size_t)j;
            if (vebs__tri_tri_planes(p + 3 * (size_t)u[0], p + 3 * (size_t)u[1], p + 3 * (size_t)u[2], &planes[i],
                                     p + 3 * (size_t)v[0], p + 3 * (size_t)v[1], p + 3 * (size_t)v[2], &planes[j])) {
                uint64_t s = bvh->order[i], t = bvh->order[j];
                append_key(job->ctx, lv->result, s < t ? (s << 32 | t) : (t << 32 | s));
            }
        }
    }
}

/* Tasks [begin, end): after each, the calling thread reports progress (its hook may cancel), and
 * every worker stops early once any has stopped. */
static void run_tasks(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    search_job *job = arg;
    leaf_visit lv = {job, &job->results[worker], 0};
    int caller = pthread_equal(pthread_self(), job->caller);
    for (uint32_t k = begin; k < end && !__atomic_load_n(&job->stop, __ATOMIC_RELAXED); k++) {
        int32_t status = vebs__bvh_task_pairs(job->bvh, job->node_active, job->tasks[2 * k],
                                              job->tasks[2 * k + 1], visit_leaf_pair, &lv);
        if (status != VEBS_OK)
            lv.result->status = status;
        uint32_t done = __atomic_add_fetch(&job->done, 1, __ATOMIC_RELAXED);
        if (caller && status == VEBS_OK && job->progress == VEBS_OK) {
            status = job->progress = vebs__progress(job->ctx, VEBS_STAGE_INTERSECT, (double)done / job->task_count);
            job->reported_all = done == job->task_count;
        }
        if (status != VEBS_OK || lv.result->status != VEBS_OK)
            __atomic_store_n(&job->stop, 1, __ATOMIC_RELAXED);
    }
    lv.result->candidates += lv.candidates;
}

/* Flags the triangles of isect->scratch that moved from the reference pose (per triangle id, per
 * slot, per node); 1 when any did. */
static int mark_moved(vebs_intersector *isect)
{
    const double *x = isect->scratch, *r = isect->reference_pose;
    for (uint32_t v = 0; v < isect->vertex_count; v++)
        isect->vertex_moved[v] = memcmp(x + 3 * (size_t)v, r + 3 * (size_t)v, 3 * sizeof *x) != 0;
    const uint32_t *tri = isect->mesh->topo->triangles;
    uint8_t any = 0;
    for (uint32_t t = 0; t < isect->triangle_count; t++) {
        const uint32_t *c = tri + 3 * (size_t)t;
        isect->moved[t] = isect->vertex_moved[c[0]] | isect->vertex_moved[c[1]] | isect->vertex_moved[c[2]];
        any |= isect->moved[t];
    }
    for (uint32_t slot = 0; slot < isect->triangle_count; slot++)
        isect->slot_moved[slot] = isect->moved[isect->bvh.order[slot]];
    vebs__bvh_mark_nodes(&isect->bvh, isect->slot_moved, isect->node_moved);
    return any;
}

/* The pairs found among the moved triangles (sorted, each with a moved side) and the reference's
 * pairs of two unmoved triangles, merged into one sorted array (from ctx); NULL when out of memory. */
static uint64_t *merge_unmoved_reference(vebs_intersector *isect, const uint64_t *found, size_t found_count,
                                         size_t *count)
{
    const uint8_t *m = isect->moved;
    size_t kept = 0;
    for (uint64_t r = 0; r < isect->reference_count; r++)
        kept += !(m[key_first(isect->reference[r])] | m[key_second(isect->reference[r])]);
    uint64_t *all = vebs__malloc_array(isect->ctx, found_count + kept, sizeof *all);
    if (all == NULL)
        return NULL;
    size_t n = 0, f = 0;
    for (uint64_t r = 0; r < isect->reference_count; r++) {
        uint64_t key = isect->reference[r];
        if (m[key_first(key)] | m[key_second(key)])
            continue;
        while (f < found_count && found[f] < key)
            all[n++] = found[f++];
        all[n++] = key;
    }
    while (f < found_count)
        all[n++] = found[f++];
    *count = n;
    return all;
}

/* The refitted slot boxes copied slot-major for the leaf loop (the padding stays zero), and each
 * slot's plane in the pose being searched. */
static void fill_lanes(vebs_intersector *isect)
{
    const float *boxes = isect->bvh.boxes;
    const double *p = isect->scratch;
    for (size_t slot = 0; slot < isect->triangle_count; slot++) {
        for (int c = 0; c < 6; c++)
            isect->lanes[c * isect->lane_stride + slot] = boxes[6 * slot + c];
        const uint32_t *u = isect->bvh.corners + 3 * slot;
        vebs__plane_of(p + 3 * (size_t)u[0], p + 3 * (size_t)u[1], p + 3 * (size_t)u[2], &isect->planes[slot]);
    }
}

/* Finds the intersecting pairs of isect->scratch: sorted keys into *keys (from ctx). `incremental`:
 * from the reference's pairs, searching only pairs with a moved triangle; 0: a full search. */
static int32_t search(vebs_intersector *isect, int incremental, uint64_t **keys, uint64_t *count,
                      uint64_t *candidates)
{
    vebs_context *ctx = isect->ctx;
    *keys = NULL;
    *count = 0;
    *candidates = 0;
    vebs__bvh_refit(&isect->bvh, isect->scratch);
    const uint8_t *node_active = NULL;
    fill_lanes(isect);
    uint32_t threads = (uint32_t)vebs__context_threads(ctx);
    uint32_t *tasks = NULL, task_count = 0;
    int32_t status = VEBS_OK;
    if (incremental)
        node_active = isect->node_moved;
    /* nothing moved: no task, the reference's pairs are the pose's */
    if (!incremental || mark_moved(isect))
        status = vebs__bvh_self_tasks(ctx, &isect->bvh, node_active, TASKS_PER_WORKER * threads, &tasks, &task_count);
    if (status != VEBS_OK)
        return status;
    worker_result *results = vebs__calloc(ctx, threads, sizeof *results);
    if (results == NULL) {
        vebs__free(ctx, tasks);
        return vebs__out_of_memory("the search's per-thread results");
    }
    status = vebs__progress(ctx, VEBS_STAGE_INTERSECT, 0.0);
    if (status == VEBS_OK) {
        search_job job = {.ctx = ctx,
                          .bvh = &isect->bvh,
                          .node_active = node_active,
                          .lanes = isect->lanes,
                          .lane_corners = isect->lane_corners,
                          .lane_active = isect->slot_moved,
                          .planes = isect->planes,
                          .leaf_shared = isect->leaf_shared,
                          .lane_stride = isect->lane_stride,
                          .all_active = !incremental,
                          .positions = isect->scratch,
                          .tasks = tasks,
                          .task_count = task_count,
                          .results = results,
                          .caller = pthread_self(),
                          .progress = VEBS_OK};
        if (task_count > 0)
            vebs__parallel_for(ctx, task_count, 1, run_tasks, &job);
        status = job.progress;
        /* The workers may have taken every task the caller did not report: the whole is reported once
         * all are done, so every search reports its start and its end on the calling thread. */
        if (status == VEBS_OK && !job.reported_all)
            status = vebs__progress(ctx, VEBS_STAGE_INTERSECT, 1.0);
        for (uint32_t w = 0; w < threads && status == VEBS_OK; w++)
            if (results[w].status == VEBS_ERROR_OUT_OF_MEMORY)
                status = vebs__out_of_memory("intersecting pairs");
            else if (results[w].status != VEBS_OK)
                status = vebs__fail(results[w].status, "triangle tree traversal failed (internal error)");
    }
    size_t total = 0;
    for (uint32_t w = 0; w < threads; w++) {
        total += results[w].count;
        *candidates += results[w].candidates;
    }
    uint64_t *found = NULL;
    if (status == VEBS_OK && (found = vebs__malloc_array(ctx, total, sizeof *found)) == NULL)
        status = vebs__out_of_memory("intersecting pairs");
    if (status == VEBS_OK) {
        size_t at = 0;
        for (uint32_t w = 0; w < threads; w++) {
            if (results[w].count > 0) /* keys is NULL for a worker that found none */
                memcpy(found + at, results[w].keys, results[w].count * sizeof *found);
            at += results[w].count;
        }
        status = vebs__sort_u64(ctx, found, total, 1); /* radix: the keys are distinct */
        if (status != VEBS_OK) {
            vebs__free(ctx, found);
            found = NULL;
        } else if (incremental) {
            uint64_t *merged = merge_unmoved_reference(isect, found, total, &total);
            vebs__free(ctx, found);
            if ((found = merged) == NULL)
                status = vebs__out_of_memory("intersecting pairs");
        }
        *keys = found;
        *count = status == VEBS_OK ? total : 0;
    }
    for (uint32_t w = 0; w < threads; w++)
        vebs__free(ctx, results[w].keys);
    vebs__free(ctx, results);
    vebs__free(ctx, tasks);
    return status;
}

/* Marks each current pair that is not in the reference (both sorted: one merge). */
static void mark_new(vebs_intersector *isect)
{
    uint64_t r = 0;
    isect->new_count = 0;
    for (uint64_t i = 0; i < isect->pair_count; i++) {
        while (r < isect->reference_count && isect->reference[r] < isect->pairs[i])
            r++;
        isect->is_new[i] = !(r < isect->reference_count && isect->reference[r] == isect->pairs[i]);
        isect->new_count += isect->is_new[i];
    }
}

/* Copies a host pose into the scratch array: validated, finite, |x| <= 2^300, and magnitudes below
 * 2^-280 flushed to 0 (the predicates' range). NULL positions: the mesh's own. */
static int32_t load_pose(vebs_intersector *isect, const void *positions, uint32_t count, uint32_t stride,
                         int32_t type, const char *name)
{
    int32_t status;
    if (positions == NULL) {
        memcpy(isect->scratch, isect->mesh->positions, 3 * (size_t)isect->vertex_count * sizeof(double));
    } else {
        if ((status = vebs__check_positions(positions, count, stride, type, name)) != VEBS_OK)
            return status;
        if (count != isect->vertex_count)
            return vebs__fail(VEBS_ERROR_MISMATCH, "%s: %u vertices given, but the mesh has %u", name, count,
                              isect->vertex_count);
        if ((status = vebs__import_positions(positions, count, stride, type, isect->scratch, name)) != VEBS_OK)
            return status;
    }
    for (size_t i = 0; i < 3 * (size_t)isect->vertex_count; i++) {
        double x = fabs(isect->scratch[i]);
        if (x > VEBS__PREDICATE_MAX)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "%s: vertex %zu has coordinate %c = %g, beyond the exact predicates' range "
                              "of +-2^300 (rescale the mesh)",
                              name, i / 3, "xyz"[i % 3], isect->scratch[i]);
        if (x < VEBS__PREDICATE_MIN)
            isect->scratch[i] = 0.0;
    }
    return VEBS_OK;
}

/* ------------------------------------------------------------------------------------------------ */
/* Public calls                                                                                      */
/* ------------------------------------------------------------------------------------------------ */

VEBS_API void vebs_intersector_destroy(vebs_intersector *isect)
{
    if (isect == NULL)
        return;
    vebs_context *ctx = isect->ctx;
    vebs__bvh_free(ctx, &isect->bvh);
    vebs__free(ctx, isect->scratch);
    vebs__free(ctx, isect->current);
    vebs__free(ctx, isect->reference_pose);
    vebs__free(ctx, isect->vertex_moved);
    vebs__free(ctx, isect->moved);
    vebs__free(ctx, isect->slot_moved);
    vebs__free(ctx, isect->lanes);
    vebs__free(ctx, isect->planes);
    vebs__free(ctx, isect->leaf_shared);
    vebs__free(ctx, isect->lane_corners);
    vebs__free(ctx, isect->node_moved);
    vebs__free(ctx, isect->pairs);
    vebs__free(ctx, isect->is_new);
    vebs__free(ctx, isect->reference);
    vebs__free(ctx, isect->part);
    vebs_mesh_destroy((vebs_mesh *)isect->mesh);
    vebs__free(ctx, isect);
    vebs__context_release(ctx);
}

VEBS_API int32_t vebs_intersector_create(vebs_context *ctx, const vebs_mesh *mesh, vebs_intersector **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(mesh);
    ctx = vebs__context_or_default(ctx);
    vebs_intersector *isect = vebs__calloc(ctx, 1, sizeof *isect);
    if (isect == NULL)
        return vebs__out_of_memory("an intersector");
    isect->ctx = ctx;
    vebs__context_retain(ctx);
    isect->mesh = mesh;
    vebs__object_retain(&mesh->base);
    isect->vertex_count = mesh->topo->vertex_count;
    isect->triangle_count = mesh->topo->triangle_count;
    int32_t status = VEBS_OK;
    isect->scratch = vebs__malloc_array(ctx, 3 * (size_t)isect->vertex_count, sizeof *isect->scratch);
    isect->current = vebs__malloc_array(ctx, 3 * (size_t)isect->vertex_count, sizeof *isect->current);
    isect->reference_pose = vebs__malloc_array(ctx, 3 * (size_t)isect->vertex_count, sizeof *isect->reference_pose);
    isect->vertex_moved = vebs__malloc(ctx, isect->vertex_count);
    isect->moved = vebs__malloc(ctx, isect->triangle_count);
    isect->lane_stride = (size_t)isect->triangle_count + LEAF_SIZE;
    isect->slot_moved = vebs__calloc(ctx, isect->lane_stride, 1);
    isect->lanes = vebs__calloc(ctx, 6 * isect->lane_stride, sizeof *isect->lanes);
    isect->lane_corners = vebs__calloc(ctx, 3 * isect->lane_stride, sizeof *isect->lane_corners);
    isect->planes = vebs__malloc_array(ctx, isect->triangle_count, sizeof *isect->planes);
    if (!isect->scratch || !isect->current || !isect->reference_pose || !isect->vertex_moved || !isect->moved ||
        !isect->slot_moved || !isect->lanes || !isect->lane_corners || (!isect->planes && isect->triangle_count > 0))
        status = vebs__out_of_memory("the intersector's positions");
    if (status == VEBS_OK)
        status = load_pose(isect, NULL, 0, 0, 0, "mesh positions");
    if (status == VEBS_OK)
        status = vebs__bvh_build_leaves(ctx, mesh->topo->triangles, isect->triangle_count, isect->scratch, LEAF_SIZE,
                                        &isect->bvh);
    if (status == VEBS_OK && (isect->node_moved = vebs__malloc(ctx, isect->bvh.node_count)) == NULL)
        status = vebs__out_of_memory("the triangle tree");
    for (size_t slot = 0; status == VEBS_OK && slot < isect->triangle_count; slot++)
        for (int c = 0; c < 3; c++)
            isect->lane_corners[c * isect->lane_stride + slot] = isect->bvh.corners[3 * slot + c];
    if (status == VEBS_OK &&
        (isect->leaf_shared = vebs__malloc_array(ctx, isect->triangle_count, sizeof *isect->leaf_shared)) == NULL &&
        isect->triangle_count > 0)
        status = vebs__out_of_memory("the triangle tree");
    for (uint32_t k = 0; status == VEBS_OK && k < isect->bvh.node_count; k++) {
        const vebs__bvh_node *leaf = &isect->bvh.nodes[k];
        if (leaf->count & VEBS__BVH_INNER)
            continue;
        for (uint32_t slot = leaf->index; slot < leaf->index + leaf->count; slot++)
            isect->leaf_shared[slot] = lanes_sharing(isect->lane_corners + leaf->index, isect->lane_stride,
                                                     isect->bvh.corners + 3 * (size_t)slot) &
                                       leaf_lanes(leaf->count);
    }
    if (status == VEBS_OK)
        status = search(isect, 0, &isect->pairs, &isect->pair_count, &isect->candidate_count);
    if (status == VEBS_OK) {
        isect->is_new = vebs__calloc(ctx, isect->pair_count, 1);
        isect->reference = vebs__malloc_array(ctx, isect->pair_count, sizeof *isect->reference);
        if (!isect->is_new || !isect->reference)
            status = vebs__out_of_memory("intersecting pairs");
    }
    if (status != VEBS_OK) {
        vebs_intersector_destroy(isect);
        return status;
    }
    memcpy(isect->reference, isect->pairs, isect->pair_count * sizeof *isect->pairs);
    isect->reference_count = isect->pair_count;
    memcpy(isect->current, isect->scratch, 3 * (size_t)isect->vertex_count * sizeof *isect->current);
    memcpy(isect->reference_pose, isect->scratch, 3 * (size_t)isect->vertex_count * sizeof *isect->current);
    *out = isect;
    return VEBS_OK;
}

VEBS_API int32_t vebs_intersector_set_labels(vebs_intersector *isect, const int32_t *labels, uint32_t count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    vebs_context *ctx = isect->ctx;
    if (labels == NULL) {
        if (count != 0)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "labels is NULL but count is %u", count);
        vebs__free(ctx, isect->part);
        isect->part = NULL;
        isect->part_count = 0;
        return VEBS_OK;
    }
    if (count != isect->vertex_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "%u labels given, but the mesh has %u vertices", count,
                          isect->vertex_count);
    int32_t largest = -1;
    for (uint32_t v = 0; v < count; v++) {
        if (labels[v] < -1)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                              "vertex %u has label %d; labels are >= 0, or -1 for no part", v, labels[v]);
        largest = labels[v] > largest ? labels[v] : largest;
    }
    if (largest == INT32_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "label %d is too large (the limit is %d)", largest, INT32_MAX - 1);
    int32_t *part = vebs__malloc_array(ctx, isect->triangle_count, sizeof *part);
    if (part == NULL)
        return vebs__out_of_memory("triangle parts");
    const uint32_t *tri = isect->mesh->topo->triangles;
    for (uint32_t t = 0; t < isect->triangle_count; t++) {
        int32_t l = labels[tri[3 * (size_t)t]];
        part[t] = l == labels[tri[3 * (size_t)t + 1]] && l == labels[tri[3 * (size_t)t + 2]] ? l : -1;
    }
    vebs__free(ctx, isect->part);
    isect->part = part;
    isect->part_count = largest + 1;
    return VEBS_OK;
}

VEBS_API int32_t vebs_intersector_set_reference(vebs_intersector *isect, const void *positions,
                                                uint32_t count, uint32_t stride, int32_t type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    int32_t status = load_pose(isect, positions, count, stride, type, "reference positions");
    uint64_t *keys = NULL, n = 0, candidates = 0;
    /* The pose of the current pairs again (a source shape counted, then made the reference): its
     * pairs are copied instead of searched a second time; the search is deterministic, so they are
     * the pairs a search would find. */
    int same = status == VEBS_OK &&
               memcmp(isect->scratch, isect->current, 3 * (size_t)isect->vertex_count * sizeof *isect->current) == 0;
    if (same && isect->pair_count > 0) {
        if ((keys = vebs__malloc_array(isect->ctx, isect->pair_count, sizeof *keys)) == NULL)
            return vebs__out_of_memory("intersecting pairs");
        memcpy(keys, isect->pairs, isect->pair_count * sizeof *keys);
        n = isect->pair_count;
    } else if (status == VEBS_OK && !same) {
        status = search(isect, 1, &keys, &n, &candidates);
    }
    if (status != VEBS_OK)
        return status;
    vebs__free(isect->ctx, isect->reference);
    isect->reference = keys;
    isect->reference_count = n;
    memcpy(isect->reference_pose, isect->scratch, 3 * (size_t)isect->vertex_count * sizeof *isect->reference_pose);
    mark_new(isect);
    return VEBS_OK;
}

VEBS_API int32_t vebs_intersector_update(vebs_intersector *isect, const void *positions, uint32_t count,
                                         uint32_t stride, int32_t type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    VEBS__CHECK_NULL(positions);
    int32_t status = load_pose(isect, positions, count, stride, type, "positions");
    uint64_t *keys = NULL, n = 0, candidates = 0;
    uint8_t *is_new = NULL;
    if (status == VEBS_OK)
        status = search(isect, 1, &keys, &n, &candidates);
    if (status == VEBS_OK && (is_new = vebs__malloc(isect->ctx, (size_t)n)) == NULL) {
        vebs__free(isect->ctx, keys);
        status = vebs__out_of_memory("intersecting pairs");
    }
    if (status != VEBS_OK)
        return status;
    vebs__free(isect->ctx, isect->pairs);
    vebs__free(isect->ctx, isect->is_new);
    isect->pairs = keys;
    isect->is_new = is_new;
    isect->pair_count = n;
    isect->candidate_count = candidates;
    memcpy(isect->current, isect->scratch, 3 * (size_t)isect->vertex_count * sizeof *isect->current);
    mark_new(isect);
    return VEBS_OK;
}

/* Validates the filter arguments shared by count and copy. */
static int32_t check_filter(const vebs_intersector *isect, int32_t part_p, int32_t part_q, int32_t only_new,
                            const char *call)
{
    if (part_p < -1 || part_q < -1)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: part %d is not a part (>= 0) or -1 (any)", call,
                          part_p < -1 ? part_p : part_q);
    if ((part_p >= 0 || part_q >= 0) && isect->part == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: parts %d and %d were asked for, but no labels are set "
                          "(vebs_intersector_set_labels)",
                          call, part_p, part_q);
    if (only_new != 0 && only_new != 1)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: only_new is %d; it must be 0 or 1", call, only_new);
    return VEBS_OK;
}

static int part_is(int32_t part, int32_t wanted) { return wanted == -1 || part == wanted; }

static int pair_selected(const vebs_intersector *isect, uint64_t i, int32_t part_p, int32_t part_q,
                         int32_t only_new)
{
    if (only_new && !isect->is_new[i])
        return 0;
    if (part_p == -1 && part_q == -1)
        return 1;
    int32_t s = isect->part[key_first(isect->pairs[i])], t = isect->part[key_second(isect->pairs[i])];
    return (part_is(s, part_p) && part_is(t, part_q)) || (part_is(s, part_q) && part_is(t, part_p));
}

VEBS_API int32_t vebs_intersector_count(const vebs_intersector *isect, int32_t part_p, int32_t part_q,
                                        int32_t only_new, uint64_t *count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    VEBS__CHECK_NULL(count);
    int32_t status = check_filter(isect, part_p, part_q, only_new, "vebs_intersector_count");
    if (status != VEBS_OK)
        return status;
    uint64_t n = 0;
    for (uint64_t i = 0; i < isect->pair_count; i++)
        n += (uint64_t)pair_selected(isect, i, part_p, part_q, only_new);
    *count = n;
    return VEBS_OK;
}

VEBS_API int32_t vebs_intersector_copy_pairs(const vebs_intersector *isect, int32_t part_p, int32_t part_q,
                                             int32_t only_new, uint32_t *out, uint64_t capacity,
                                             uint64_t *written)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    VEBS__CHECK_NULL(written);
    *written = 0;
    if (out == NULL && capacity > 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "out is NULL but capacity is %llu",
                          (unsigned long long)capacity);
    uint64_t needed;
    int32_t status = vebs_intersector_count(isect, part_p, part_q, only_new, &needed);
    if (status != VEBS_OK)
        return status;
    if (needed > capacity) {
        *written = needed;
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "%llu pairs match, but the output holds %llu",
                          (unsigned long long)needed, (unsigned long long)capacity);
    }
    uint64_t n = 0;
    for (uint64_t i = 0; i < isect->pair_count; i++)
        if (pair_selected(isect, i, part_p, part_q, only_new)) {
            out[2 * n] = key_first(isect->pairs[i]);
            out[2 * n + 1] = key_second(isect->pairs[i]);
            n++;
        }
    *written = n;
    return VEBS_OK;
}

VEBS_API int32_t vebs_intersector_count_by_part(const vebs_intersector *isect, int32_t only_new,
                                                uint32_t label_count, uint64_t *counts)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    VEBS__CHECK_NULL(counts);
    if (label_count < 1 || label_count > 65536)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "label_count %u is outside 1..65536", label_count);
    int32_t status = check_filter(isect, -1, -1, only_new, "vebs_intersector_count_by_part");
    if (status != VEBS_OK)
        return status;
    if (isect->part == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_intersector_count_by_part: no labels are set (vebs_intersector_set_labels)");
    memset(counts, 0, (size_t)label_count * label_count * sizeof *counts);
    for (uint64_t i = 0; i < isect->pair_count; i++) {
        if (only_new && !isect->is_new[i])
            continue;
        int32_t s = isect->part[key_first(isect->pairs[i])], t = isect->part[key_second(isect->pairs[i])];
        if (s < 0 || t < 0 || (uint32_t)s >= label_count || (uint32_t)t >= label_count)
            continue;
        uint32_t lo = (uint32_t)(s < t ? s : t), hi = (uint32_t)(s < t ? t : s);
        counts[(size_t)lo * label_count + hi]++;
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_intersector_get_i64(const vebs_intersector *isect, int32_t key, int64_t *value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(isect);
    VEBS__CHECK_NULL(value);
    switch (key) {
    case VEBS_INTERSECTOR_TRIANGLE_COUNT: *value = isect->triangle_count; return VEBS_OK;
    case VEBS_INTERSECTOR_PAIR_COUNT: *value = (int64_t)isect->pair_count; return VEBS_OK;
    case VEBS_INTERSECTOR_NEW_PAIR_COUNT: *value = (int64_t)isect->new_count; return VEBS_OK;
    case VEBS_INTERSECTOR_REFERENCE_PAIR_COUNT: *value = (int64_t)isect->reference_count; return VEBS_OK;
    case VEBS_INTERSECTOR_CANDIDATE_COUNT: *value = (int64_t)isect->candidate_count; return VEBS_OK;
    case VEBS_INTERSECTOR_NODE_COUNT: *value = isect->bvh.node_count; return VEBS_OK;
    case VEBS_INTERSECTOR_PART_COUNT: *value = isect->part_count; return VEBS_OK;
    default: return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "the intersector has no query %d", key);
    }
}
