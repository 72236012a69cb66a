/* Welding the vertices that a glTF exporter split.
 *
 * glTF has one index per vertex, so an exporter writes a vertex once per distinct (uv, normal,
 * material) at its corners: a mesh read back has cuts along its seams, which the virtual-edge detection
 * would take for separate layers. The weld joins such copies again, and only such copies:
 *
 * 1. Candidates: file vertices i, j with |x_i - x_j|_inf <= tol, tol = 1e-6 x the diagonal of the
 *    mesh's bounding box, whose normals (when both are given) agree within 1e-3 per component and whose
 *    positions in every morph target agree within tol too. An exporter computes normals on the unsplit
 *    mesh and writes the same normal into every copy; two separate layers that touch (lips at the
 *    mouth corners) have normals of their own, and they part in the shapes that open the mouth.
 *    Candidates are found on a grid of cells of size tol (the 27 cells around a vertex), each vertex
 *    compared with the first vertex of each candidate group found so far.
 * 2. Manifold refinement: a candidate group stays joined only through shared edges. With the groups
 *    welded, a welded edge (a, b) that has exactly two triangles, running in opposite directions (the
 *    two sides of a seam), joins the copies of a at its two ends, and those of b; copies joined through
 *    no such edge are parted again (two fans meeting at a point are not one vertex), and a group that
 *    would make a triangle collapse (two corners in it) is parted whole. Parting a group can change the
 *    edges of its neighbours, so this repeats until no group changes (each pass only parts groups).
 *
 * The result: weld[i], the mesh vertex of file vertex i, numbered in order of each group's first file
 * vertex (first_file). The rewrite gives every copy of a mesh vertex the same morph delta. */
#include "io/gltf_file.h"

#include "base/sort.h"
#include "base/union_find.h"

#include <math.h>
#include <string.h>

#define NORMAL_TOLERANCE 1e-3
#define GRID_BITS 20

typedef struct {
    const double *x, *normals, *morphs;
    uint32_t n, morph_count;
    double tol;
} weld_input;

static int compatible(const weld_input *in, uint32_t i, uint32_t j)
{
    const double *a = in->x + 3 * (size_t)i, *b = in->x + 3 * (size_t)j;
    for (int c = 0; c < 3; c++)
        if (fabs(a[c] - b[c]) > in->tol)
            return 0;
    if (in->normals) {
        const double *m = in->normals + 3 * (size_t)i, *q = in->normals + 3 * (size_t)j;
        int given = (m[0] || m[1] || m[2]) && (q[0] || q[1] || q[2]);
        for (int c = 0; given && c < 3; c++)
            if (fabs(m[c] - q[c]) > NORMAL_TOLERANCE)
                return 0;
    }
    for (uint32_t k = 0; k < in->morph_count; k++) {
        const double *m = in->morphs + ((size_t)k * in->n + i) * 3, *q = in->morphs + ((size_t)k * in->n + j) * 3;
        for (int c = 0; c < 3; c++)
            if (fabs(m[c] - q[c]) > in->tol)
                return 0;
    }
    return 1;
}

/* The first record (key, vertex) with key >= `key` in the sorted records. */
static size_t lower_bound(const uint64_t *records, size_t count, uint64_t key)
{
    size_t lo = 0, hi = count;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (records[2 * mid] < key)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* Step 1: candidate groups into `parent` (a union-find forest). */
static int32_t candidates(vebs_context *ctx, const weld_input *in, uint32_t *parent)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < 3 * (size_t)in->n; i++)
        lo[i % 3] = fmin(lo[i % 3], in->x[i]), hi[i % 3] = fmax(hi[i % 3], in->x[i]);
    double cell = in->tol > 0 ? in->tol : 1.0;
    uint64_t *records = vebs__malloc_array(ctx, 2 * (size_t)in->n, sizeof *records);
    int64_t *cells = vebs__malloc_array(ctx, 3 * (size_t)in->n, sizeof *cells);
    if (!records || !cells) {
        vebs__free(ctx, records);
        vebs__free(ctx, cells);
        return vebs__out_of_memory("the glTF weld");
    }
    const int64_t top = ((int64_t)1 << GRID_BITS) - 1;
    for (uint32_t v = 0; v < in->n; v++) {
        uint64_t key = 0;
        for (int c = 0; c < 3; c++) {
            double k = floor((in->x[3 * (size_t)v + c] - lo[c]) / cell);
            cells[3 * (size_t)v + c] = k > (double)top ? top : (int64_t)k;
            key = key << GRID_BITS | (uint64_t)cells[3 * (size_t)v + c];
        }
        records[2 * (size_t)v] = key, records[2 * (size_t)v + 1] = v;
    }
    int32_t status = vebs__sort_u64(ctx, records, in->n, 2);
    for (uint32_t v = 0; v < in->n && status == VEBS_OK; v++) {
        const int64_t *k = cells + 3 * (size_t)v;
        for (int d = 0; d < 27; d++) {
            int64_t q[3] = {k[0] + d % 3 - 1, k[1] + d / 3 % 3 - 1, k[2] + d / 9 - 1};
            if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] > top || q[1] > top || q[2] > top)
                continue;
            uint64_t key = (uint64_t)q[0] << 2 * GRID_BITS | (uint64_t)q[1] << GRID_BITS | (uint64_t)q[2];
            for (size_t r = lower_bound(records, in->n, key); r < in->n && records[2 * r] == key; r++) {
                uint32_t u = (uint32_t)records[2 * r + 1];
                /* compare with the first vertex of each group only (its root), and once per pair */
                if (u < v && parent[u] == u && vebs__union_find_root(parent, v) != u && compatible(in, u, v))
                    vebs__union_find_unite(parent, u, v);
            }
        }
    }
    vebs__free(ctx, records);
    vebs__free(ctx, cells);
    return status;
}

/* Step 2, one pass: the groups of `group` (roots, per file vertex) refined into `next`; returns the
 * number of file vertices whose root changed, or a negative status. */
static int64_t refine(vebs_context *ctx, const uint32_t *triangles, uint32_t triangle_count, uint32_t n,
                      const uint32_t *group, uint32_t *next, uint64_t *records, uint8_t *parted)
{
    size_t edges = 3 * (size_t)triangle_count;
    memset(parted, 0, n);
    for (uint32_t v = 0; v < n; v++)
        next[v] = v;
    for (size_t e = 0; e < edges; e++) {
        size_t t = e / 3;
        uint32_t a = group[triangles[e]], b = group[triangles[3 * t + (e % 3 + 1) % 3]];
        if (a == b)
            parted[a] = 1; /* the triangle would collapse: this group is parted whole */
        uint64_t lo = a < b ? a : b, hi = a < b ? b : a;
        records[2 * e] = lo << 32 | hi;
        records[2 * e + 1] = (uint64_t)e << 1 | (a < b);
    }
    int32_t status = vebs__sort_u64(ctx, records, edges, 2);
    if (status != VEBS_OK)
        return status;
    for (size_t r = 0; r < edges;) {
        size_t s = r + 1;
        while (s < edges && records[2 * s] == records[2 * r])
            s++;
        if (s - r == 2 && (records[2 * r + 1] & 1) != (records[2 * r + 3] & 1)) {
            size_t e1 = (size_t)(records[2 * r + 1] >> 1), e2 = (size_t)(records[2 * r + 3] >> 1);
            uint32_t p1 = triangles[e1], q1 = triangles[3 * (e1 / 3) + (e1 % 3 + 1) % 3];
            uint32_t p2 = triangles[e2], q2 = triangles[3 * (e2 / 3) + (e2 % 3 + 1) % 3];
            /* e1 runs a -> b, e2 runs b -> a: p1 and q2 are copies of a, q1 and p2 copies of b */
            if (!parted[group[p1]])
                vebs__union_find_unite(next, p1, q2);
            if (!parted[group[q1]])
                vebs__union_find_unite(next, q1, p2);
        }
        r = s;
    }
    int64_t changed = 0;
    for (uint32_t v = 0; v < n; v++) {
        next[v] = vebs__union_find_root(next, v);
        changed += next[v] != group[v];
    }
    return changed;
}

int32_t vebs__gltf_weld(vebs_context *ctx, vebs__gltf_mesh *m, const uint32_t *triangles, uint32_t triangle_count,
                        const double *normals, const double *morphs, uint32_t morph_count, uint32_t *vertex_count)
{
    uint32_t n = m->file_count;
    weld_input in = {m->file_positions, normals, morphs, n, morph_count, 0};
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < 3 * (size_t)n; i++)
        lo[i % 3] = fmin(lo[i % 3], in.x[i]), hi[i % 3] = fmax(hi[i % 3], in.x[i]);
    double diagonal = n ? sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                               (hi[2] - lo[2]) * (hi[2] - lo[2]))
                        : 0;
    in.tol = 1e-6 * diagonal;
    uint32_t *group = vebs__union_find_create(ctx, n ? n : 1);
    uint32_t *next = vebs__malloc_array(ctx, n ? n : 1, sizeof *next);
    uint64_t *records = vebs__malloc_array(ctx, 6 * (size_t)triangle_count + 2, sizeof *records);
    uint8_t *parted = vebs__malloc(ctx, n ? n : 1);
    m->weld = vebs__malloc_array(ctx, n ? n : 1, sizeof *m->weld);
    m->first_file = vebs__malloc_array(ctx, n ? n : 1, sizeof *m->first_file);
    int32_t status = group && next && records && parted && m->weld && m->first_file
                         ? VEBS_OK : vebs__out_of_memory("the glTF weld");
    if (status == VEBS_OK)
        status = candidates(ctx, &in, group);
    if (status == VEBS_OK) {
        for (uint32_t v = 0; v < n; v++)
            group[v] = vebs__union_find_root(group, v);
        for (;;) {
            int64_t changed = refine(ctx, triangles, triangle_count, n, group, next, records, parted);
            if (changed < 0) {
                status = (int32_t)changed;
                break;
            }
            uint32_t *swap = group;
            group = next, next = swap;
            if (changed == 0)
                break;
        }
    }
    if (status == VEBS_OK) {
        uint32_t count = 0;
        for (uint32_t v = 0; v < n; v++) {
            if (group[v] == v)
                m->first_file[count++] = v;
            m->weld[v] = m->weld[group[v]]; /* the root is the smallest index: numbered already */
            if (group[v] == v)
                m->weld[v] = count - 1;
        }
        *vertex_count = count;
    }
    vebs__free(ctx, group);
    vebs__free(ctx, next);
    vebs__free(ctx, records);
    vebs__free(ctx, parted);
    return status;
}
