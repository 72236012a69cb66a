/* An axis-aligned bounding-box tree over a mesh's triangles: its shape is built once per topology
 * (from one pose), its boxes are refitted to every pose of that topology, and it enumerates the pairs
 * of leaves whose boxes overlap, split into independent tasks for parallel traversal.
 * Boxes are floats (half the memory traffic of doubles) converted monotonically from the exact double
 * bounds, so box overlap stays a necessary condition for contact (see bvh.c). */
#ifndef VEBS_BVH_H
#define VEBS_BVH_H

#include "base/core.h"

/* Nodes in depth-first order: an inner node's left child follows it, so children come after
 * parents and a reverse sweep refits bottom-up. */
typedef struct {
    float box[6];   /* lo xyz, hi xyz */
    uint32_t index; /* leaf: first slot of its triangles; inner: its right child */
    uint32_t count; /* leaf: number of triangles (1 .. the leaf size of the build); inner: VEBS__BVH_INNER | the
                     * number of triangles below it */
} vebs__bvh_node;

#define VEBS__BVH_INNER 0x80000000u

typedef struct {
    uint32_t triangle_count, node_count;
    vebs__bvh_node *nodes;
    uint32_t *order;   /* triangle id of each slot (leaves own consecutive slots) */
    uint32_t *corners; /* 3 vertex ids per slot */
    float *boxes;      /* per slot: lo xyz, hi xyz of the triangle in the last refitted pose */
} vebs__bvh;

/* Most triangles in a leaf, by default (vebs__bvh_build). */
#define VEBS__BVH_LEAF_SIZE 16

/* Builds the tree for `triangle_count` triangles (3 vertex ids each) at `positions` (packed xyz) and
 * fits it to them. Splits at the median centroid along the widest axis of the centroids, so the depth
 * is at most 1 + log2(triangle_count) whatever the geometry. An empty mesh gives an empty tree. */
int32_t vebs__bvh_build(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count,
                        const double *positions, vebs__bvh *bvh);
/* The same with leaves of at most `leaf_size` (>= 1) triangles instead of VEBS__BVH_LEAF_SIZE. */
int32_t vebs__bvh_build_leaves(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count,
                               const double *positions, uint32_t leaf_size, vebs__bvh *bvh);
void vebs__bvh_free(vebs_context *ctx, vebs__bvh *bvh);
/* Refits every box to `positions` (same vertex numbering as at build). */
void vebs__bvh_refit(vebs__bvh *bvh, const double *positions);

/* Called for every pair of leaves (a, b) whose boxes overlap, and for every leaf with itself (a == b). */
typedef void (*vebs__bvh_leaf_pair_fn)(void *arg, uint32_t a, uint32_t b);

/* Per node: 1 when some slot below it has its flag set in `slot_flags` (one per slot), else 0; into
 * node_flags (one per node). A traversal given these flags skips the pairs of nodes that both have 0. */
void vebs__bvh_mark_nodes(const vebs__bvh *bvh, const uint8_t *slot_flags, uint8_t *node_flags);

/* A task is a pair of nodes (a, b): a == b stands for the pairs within one subtree, a != b for the
 * pairs between two disjoint subtrees. Splits the whole self-overlap traversal into at least
 * `target` tasks where the tree allows (fewer when it runs out of splits), dropping node pairs whose
 * boxes do not overlap, and with `active` (per node, from vebs__bvh_mark_nodes; NULL: every node)
 * the node pairs where neither side is active. `tasks` receives 2 node ids per task (allocated from
 * ctx, caller frees). The union of the tasks' leaf pairs is every overlapping leaf pair with an
 * active side exactly once. */
int32_t vebs__bvh_self_tasks(vebs_context *ctx, const vebs__bvh *bvh, const uint8_t *active, uint32_t target,
                             uint32_t **tasks, uint32_t *task_count);
/* Runs one task: calls fn for each overlapping leaf pair below it with an active side (`active` as
 * for the tasks), each unordered pair once. Returns VEBS_ERROR_INTERNAL if the traversal stack
 * overflows (it cannot for trees from vebs__bvh_build). */
int32_t vebs__bvh_task_pairs(const vebs__bvh *bvh, const uint8_t *active, uint32_t a, uint32_t b,
                             vebs__bvh_leaf_pair_fn fn, void *arg);

#endif
