/* AABB tree over triangles: median-split build, bottom-up refit, and the self-overlap traversal
 * (which pairs of leaves have overlapping boxes), split into tasks. Boxes come from the exact minima
 * and maxima of the vertex coordinates and overlap is tested on closed boxes, so two triangles that
 * share even one point always have overlapping boxes all the way up the tree. A traversal may be
 * restricted to the pairs with an "active" side (a node is active when a flagged slot is below it):
 * every pair of leaves below two inactive nodes is inactive on both sides, so such node pairs are
 * dropped without descending. */
#include "geometry/bvh.h"

#include <string.h>

#define STACK_SIZE 256

typedef struct {
    const double *centroids; /* 3 per triangle: sums of the corners (three times the centroid) */
    uint32_t *order;
    vebs__bvh_node *nodes;
    uint32_t node_count, leaf_size;
} builder;

/* Orders slots by centroid coordinate along `axis`, then by triangle id, so every key is distinct
 * and the split is the same on every platform. */
static int slot_less(const builder *b, int axis, uint32_t x, uint32_t y)
{
    double cx = b->centroids[3 * (size_t)x + axis], cy = b->centroids[3 * (size_t)y + axis];
    return cx < cy || (cx == cy && x < y);
}

static void swap_slots(uint32_t *order, uint32_t i, uint32_t j)
{
    uint32_t t = order[i];
    order[i] = order[j];
    order[j] = t;
}

/* Quickselect: afterwards order[lo..k) <= order[k] <= order(k..hi) in slot_less order. The pivot is the
 * median of the first, middle and last slots. */
static void select_kth(const builder *b, int axis, uint32_t lo, uint32_t hi, uint32_t k)
{
    uint32_t *o = b->order;
    while (hi - lo > 3) {
        uint32_t mid = lo + (hi - lo) / 2, last = hi - 1;
        if (slot_less(b, axis, o[mid], o[lo]))
            swap_slots(o, mid, lo);
        if (slot_less(b, axis, o[last], o[lo]))
            swap_slots(o, last, lo);
        if (slot_less(b, axis, o[last], o[mid]))
            swap_slots(o, last, mid);
        /* o[lo] <= o[mid] <= o[last] are sentinels for both scans: partition (lo, last) around the
         * pivot o[mid], parked at last - 1 (at least four slots, so lo < mid < last) */
        swap_slots(o, mid, last - 1);
        uint32_t pivot = o[last - 1], i = lo, j = last - 1;
        for (;;) {
            while (slot_less(b, axis, o[++i], pivot)) {
            }
            while (slot_less(b, axis, pivot, o[--j])) {
            }
            if (i >= j)
                break;
            swap_slots(o, i, j);
        }
        swap_slots(o, i, last - 1);
        if (i == k)
            return;
        if (k < i)
            hi = i;
        else
            lo = i + 1;
    }
    /* at most three slots left: insertion sort */
    for (uint32_t i = lo + 1; i < hi; i++)
        for (uint32_t j = i; j > lo && slot_less(b, axis, o[j], o[j - 1]); j--)
            swap_slots(o, j, j - 1);
}

static void build_range(builder *b, uint32_t lo, uint32_t hi)
{
    uint32_t id = b->node_count++;
    vebs__bvh_node *node = &b->nodes[id];
    if (hi - lo <= b->leaf_size) {
        node->index = lo;
        node->count = hi - lo;
        return;
    }
    double cmin[3], cmax[3];
    for (int c = 0; c < 3; c++)
        cmin[c] = cmax[c] = b->centroids[3 * (size_t)b->order[lo] + c];
    for (uint32_t s = lo + 1; s < hi; s++)
        for (int c = 0; c < 3; c++) {
            double x = b->centroids[3 * (size_t)b->order[s] + c];
            cmin[c] = x < cmin[c] ? x : cmin[c];
            cmax[c] = x > cmax[c] ? x : cmax[c];
        }
    int axis = 0;
    for (int c = 1; c < 3; c++)
        if (cmax[c] - cmin[c] > cmax[axis] - cmin[axis])
            axis = c;
    uint32_t mid = lo + (hi - lo) / 2;
    select_kth(b, axis, lo, hi, mid);
    node->count = VEBS__BVH_INNER | (hi - lo);
    build_range(b, lo, mid);
    b->nodes[id].index = b->node_count;
    build_range(b, mid, hi);
}

int32_t vebs__bvh_build(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count,
                        const double *positions, vebs__bvh *bvh)
{
    return vebs__bvh_build_leaves(ctx, triangles, triangle_count, positions, VEBS__BVH_LEAF_SIZE, bvh);
}

int32_t vebs__bvh_build_leaves(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count,
                               const double *positions, uint32_t leaf_size, vebs__bvh *bvh)
{
    memset(bvh, 0, sizeof *bvh);
    bvh->triangle_count = triangle_count;
    if (triangle_count == 0)
        return VEBS_OK;
    size_t n = triangle_count;
    double *centroids = vebs__malloc_array(ctx, 3 * n, sizeof *centroids);
    bvh->nodes = vebs__malloc_array(ctx, 2 * n - 1, sizeof *bvh->nodes);
    bvh->order = vebs__malloc_array(ctx, n, sizeof *bvh->order);
    bvh->corners = vebs__malloc_array(ctx, 3 * n, sizeof *bvh->corners);
    bvh->boxes = vebs__malloc_array(ctx, 6 * n, sizeof *bvh->boxes);
    if (!centroids || !bvh->nodes || !bvh->order || !bvh->corners || !bvh->boxes) {
        vebs__free(ctx, centroids);
        vebs__bvh_free(ctx, bvh);
        return vebs__out_of_memory("the triangle tree");
    }
    for (uint32_t t = 0; t < triangle_count; t++) {
        bvh->order[t] = t;
        for (int c = 0; c < 3; c++)
            centroids[3 * (size_t)t + c] = positions[3 * (size_t)triangles[3 * (size_t)t] + c] +
                                           positions[3 * (size_t)triangles[3 * (size_t)t + 1] + c] +
                                           positions[3 * (size_t)triangles[3 * (size_t)t + 2] + c];
    }
    builder b = {centroids, bvh->order, bvh->nodes, 0, leaf_size ? leaf_size : 1};
    build_range(&b, 0, triangle_count);
    bvh->node_count = b.node_count;
    vebs__free(ctx, centroids);
    for (size_t s = 0; s < n; s++)
        memcpy(bvh->corners + 3 * s, triangles + 3 * (size_t)bvh->order[s], 3 * sizeof(uint32_t));
    vebs__bvh_refit(bvh, positions);
    return VEBS_OK;
}

void vebs__bvh_free(vebs_context *ctx, vebs__bvh *bvh)
{
    vebs__free(ctx, bvh->nodes);
    vebs__free(ctx, bvh->order);
    vebs__free(ctx, bvh->corners);
    vebs__free(ctx, bvh->boxes);
    memset(bvh, 0, sizeof *bvh);
}

/* Boxes are stored as floats converted with the default rounding to nearest. That conversion is
 * monotone (x <= y implies (float)x <= (float)y, infinities included), so whenever two exact double
 * boxes overlap (every lo <= the other's hi), their float boxes overlap too, and a node's float box
 * (min and max over its children) is the float conversion of its exact box. Box tests may therefore
 * pass a few more pairs than exact boxes would, never fewer: no contact is lost. */
void vebs__bvh_refit(vebs__bvh *bvh, const double *positions)
{
    for (uint32_t s = 0; s < bvh->triangle_count; s++) {
        const uint32_t *v = bvh->corners + 3 * (size_t)s;
        const double *p0 = positions + 3 * (size_t)v[0], *p1 = positions + 3 * (size_t)v[1],
                     *p2 = positions + 3 * (size_t)v[2];
        float *box = bvh->boxes + 6 * (size_t)s;
        for (int c = 0; c < 3; c++) {
            double lo = p0[c], hi = p0[c];
            lo = p1[c] < lo ? p1[c] : lo;
            hi = p1[c] > hi ? p1[c] : hi;
            lo = p2[c] < lo ? p2[c] : lo;
            hi = p2[c] > hi ? p2[c] : hi;
            box[c] = (float)lo;
            box[3 + c] = (float)hi;
        }
    }
    for (uint32_t i = bvh->node_count; i-- > 0;) {
        vebs__bvh_node *node = &bvh->nodes[i];
        if (!(node->count & VEBS__BVH_INNER)) {
            const float *box = bvh->boxes + 6 * (size_t)node->index;
            memcpy(node->box, box, sizeof node->box);
            for (uint32_t s = 1; s < node->count; s++) {
                box += 6;
                for (int c = 0; c < 3; c++) {
                    node->box[c] = box[c] < node->box[c] ? box[c] : node->box[c];
                    node->box[3 + c] = box[3 + c] > node->box[3 + c] ? box[3 + c] : node->box[3 + c];
                }
            }
        } else {
            const float *l = bvh->nodes[i + 1].box, *r = bvh->nodes[node->index].box;
            for (int c = 0; c < 3; c++) {
                node->box[c] = l[c] < r[c] ? l[c] : r[c];
                node->box[3 + c] = l[3 + c] > r[3 + c] ? l[3 + c] : r[3 + c];
            }
        }
    }
}

void vebs__bvh_mark_nodes(const vebs__bvh *bvh, const uint8_t *slot_flags, uint8_t *node_flags)
{
    for (uint32_t i = bvh->node_count; i-- > 0;) {
        const vebs__bvh_node *node = &bvh->nodes[i];
        uint8_t flag = 0;
        if (node->count & VEBS__BVH_INNER)
            flag = node_flags[i + 1] | node_flags[node->index];
        else
            for (uint32_t s = node->index; s < node->index + node->count; s++)
                flag |= slot_flags[s];
        node_flags[i] = flag;
    }
}

/* Closed boxes of nodes a and b share a point (bitwise &: one branch, not six). */
static inline int overlap(const vebs__bvh *bvh, uint32_t a, uint32_t b)
{
    const float *x = bvh->nodes[a].box, *y = bvh->nodes[b].box;
    return (x[0] <= y[3]) & (y[0] <= x[3]) & (x[1] <= y[4]) & (y[1] <= x[4]) & (x[2] <= y[5]) & (y[2] <= x[5]);
}

/* Node pair (x, y) is kept: its boxes overlap (x == y always does) and, with flags, a side is active. */
static inline int keep_pair(const vebs__bvh *bvh, const uint8_t *active, uint32_t x, uint32_t y)
{
    return (active == NULL || (active[x] | active[y])) && (x == y || overlap(bvh, x, y));
}

/* The children pairs of task (a, b), at most three, those that keep_pair keeps. Returns their
 * number; (a, b) must not be final. Self pairs split into both children with themselves and with
 * each other; other pairs split the inner node with more triangles below it (the inner one when the
 * other is a leaf), which keeps the two sides of a pair alike in size. */
static int expand(const vebs__bvh *bvh, const uint8_t *active, uint32_t a, uint32_t b, uint32_t out[6])
{
    const vebs__bvh_node *na = &bvh->nodes[a], *nb = &bvh->nodes[b];
    uint32_t pairs[6];
    int candidates;
    if (a == b) {
        uint32_t l = a + 1, r = na->index;
        pairs[0] = l, pairs[1] = l, pairs[2] = r, pairs[3] = r, pairs[4] = l, pairs[5] = r;
        candidates = 3;
    } else {
        int split_a = !(nb->count & VEBS__BVH_INNER) || ((na->count & VEBS__BVH_INNER) && na->count >= nb->count);
        uint32_t keep = split_a ? b : a, inner = split_a ? a : b;
        uint32_t children[2] = {inner + 1, bvh->nodes[inner].index};
        for (int c = 0; c < 2; c++) {
            pairs[2 * c] = split_a ? children[c] : keep;
            pairs[2 * c + 1] = split_a ? keep : children[c];
        }
        candidates = 2;
    }
    int n = 0;
    for (int c = 0; c < candidates; c++)
        if (keep_pair(bvh, active, pairs[2 * c], pairs[2 * c + 1])) {
            out[2 * n] = pairs[2 * c], out[2 * n + 1] = pairs[2 * c + 1];
            n++;
        }
    return n;
}

/* A pair that no longer splits: a leaf with itself, or two leaves. */
static int is_final(const vebs__bvh *bvh, uint32_t a, uint32_t b)
{
    return !((bvh->nodes[a].count | bvh->nodes[b].count) & VEBS__BVH_INNER);
}

int32_t vebs__bvh_self_tasks(vebs_context *ctx, const vebs__bvh *bvh, const uint8_t *active, uint32_t target,
                             uint32_t **tasks, uint32_t *task_count)
{
    *tasks = NULL;
    *task_count = 0;
    if (bvh->node_count == 0)
        return VEBS_OK;
    /* Breadth-first: a FIFO of pairs still to split at [head, tail); pairs that cannot split collect
     * at the front [0, done) (done <= head: each was consumed first). While fewer than `target` pairs
     * are live, a split adds at most three: compacting the FIFO against the done block whenever the
     * next split might not fit keeps everything within target + 4 slots. */
    if (target == 0)
        target = 1;
    size_t capacity = (size_t)target + 4;
    uint32_t *q = vebs__malloc_array(ctx, 2 * capacity, sizeof *q);
    if (q == NULL)
        return vebs__out_of_memory("the traversal tasks");
    size_t done = 0, head = 0, tail = keep_pair(bvh, active, 0, 0);
    q[0] = q[1] = 0;
    while (head < tail && done + (tail - head) < target) {
        uint32_t a = q[2 * head], b = q[2 * head + 1], children[6];
        head++;
        if (is_final(bvh, a, b)) {
            q[2 * done] = a, q[2 * done + 1] = b;
            done++;
            continue;
        }
        int n = expand(bvh, active, a, b, children);
        if (tail + (size_t)n > capacity) {
            memmove(q + 2 * done, q + 2 * head, 2 * (tail - head) * sizeof *q);
            tail = done + (tail - head);
            head = done;
        }
        memcpy(q + 2 * tail, children, 2 * (size_t)n * sizeof *q);
        tail += (size_t)n;
    }
    /* [0, done) and [head, tail) are the tasks; close the gap. */
    memmove(q + 2 * done, q + 2 * head, 2 * (tail - head) * sizeof *q);
    *tasks = q;
    *task_count = (uint32_t)(done + tail - head);
    return VEBS_OK;
}

int32_t vebs__bvh_task_pairs(const vebs__bvh *bvh, const uint8_t *active, uint32_t a, uint32_t b,
                             vebs__bvh_leaf_pair_fn fn, void *arg)
{
    uint32_t stack[2 * STACK_SIZE];
    stack[0] = a, stack[1] = b;
    int top = 1;
    while (top > 0) {
        top--;
        uint32_t x = stack[2 * top], y = stack[2 * top + 1], children[6];
        if (is_final(bvh, x, y)) {
            fn(arg, x, y);
            continue;
        }
        int n = expand(bvh, active, x, y, children);
        if (top + n > STACK_SIZE)
            return vebs__fail(VEBS_ERROR_INTERNAL, "triangle tree traversal: stack of %d pairs overflowed",
                              STACK_SIZE);
        for (int c = 0; c < 2 * n; c++)
            stack[2 * top + c] = children[c];
        top += n;
    }
    return VEBS_OK;
}
