/* Growth of the pipeline with the mesh: the ICT head (neutral, targets/thin_cheek_a.obj and the first
 * SHAPES expressions) subdivided by midpoint subdivision 0, 1 and 2 times (each triangle into four at
 * its edge midpoints: about 4x and 16x the vertices), then the stages of `vebs transfer` on each:
 *   load      the target OBJ read (mesh built) and the SHAPES source OBJs read (positions only),
 *   detect    tau_d (automatic), detection and thinning at 0.4 x the mean edge, as the CLI's defaults,
 *   assemble  identity correspondence, solver, assembly and factorization,
 *   solve     the SHAPES shapes as one batch (per shape) and one single solve,
 *   write     the SHAPES results written like the target's OBJ.
 * Per stage: wall seconds, CPU seconds (all threads) and the peak resident memory during the stage
 * (VmHWM, reset before each stage through /proc/self/clear_refs), then the fitted exponent b of
 * time ~ n^b between the levels (n the vertex count). The files are written once per level, untimed,
 * into a temporary folder (VEBS_BENCH_TMP or /tmp), and removed.
 * Usage: bench_growth [ICT_DIR [SHAPES]]  (or VEBS_ICT_DIR; SHAPES defaults to 8). */
#include "bench_common.h"

#include <unistd.h>

#define LEVELS 3
#define STAGES 6

static const char *STAGE_NAMES[STAGES] = {"load", "detect", "assemble", "solve (per shape)", "solve (single)",
                                          "write"};

/* Resets VmHWM to the current resident size (Linux 4.0 and later; otherwise the peak only grows). */
static void reset_hwm(void)
{
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (f) {
        fputs("5", f);
        fclose(f);
    }
}

typedef struct {
    uint64_t key; /* min << 32 | max of an edge's ends */
    uint32_t slot; /* corner 3t + i: the edge from corner i to corner i + 1 of triangle t */
} edge_slot;

static int compare_edge_slots(const void *a, const void *b)
{
    const edge_slot *x = a, *y = b;
    return x->key < y->key ? -1 : x->key > y->key ? 1 : (x->slot > y->slot) - (x->slot < y->slot);
}

/* One midpoint subdivision of (n vertices, m triangles): the new triangles (4 m), the new vertex of every
 * corner's edge (`mid`, 3 m), and the ends of each new vertex's edge (`ends`, 2 per edge); returns the
 * new vertex count n + edges. */
static uint32_t subdivide(uint32_t n, uint32_t m, const uint32_t *tri, uint32_t **new_tri, uint32_t **ends)
{
    edge_slot *slots = xmalloc(3 * (size_t)m * sizeof *slots);
    uint32_t *mid = xmalloc(3 * (size_t)m * sizeof *mid);
    for (uint32_t t = 0; t < m; t++)
        for (int i = 0; i < 3; i++) {
            uint64_t a = tri[3 * (size_t)t + i], b = tri[3 * (size_t)t + (i + 1) % 3];
            slots[3 * (size_t)t + i].key = a < b ? a << 32 | b : b << 32 | a;
            slots[3 * (size_t)t + i].slot = 3 * t + (uint32_t)i;
        }
    qsort(slots, 3 * (size_t)m, sizeof *slots, compare_edge_slots);
    *ends = xmalloc(2 * 3 * (size_t)m * sizeof **ends);
    uint32_t edges = 0;
    for (size_t k = 0; k < 3 * (size_t)m; k++) {
        if (k == 0 || slots[k].key != slots[k - 1].key) {
            (*ends)[2 * (size_t)edges] = (uint32_t)(slots[k].key >> 32);
            (*ends)[2 * (size_t)edges + 1] = (uint32_t)slots[k].key;
            edges++;
        }
        mid[slots[k].slot] = n + edges - 1;
    }
    *new_tri = xmalloc(12 * (size_t)m * sizeof **new_tri);
    for (uint32_t t = 0; t < m; t++) {
        uint32_t a = tri[3 * (size_t)t], b = tri[3 * (size_t)t + 1], c = tri[3 * (size_t)t + 2];
        uint32_t ab = mid[3 * (size_t)t], bc = mid[3 * (size_t)t + 1], ca = mid[3 * (size_t)t + 2];
        uint32_t four[12] = {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca};
        memcpy(*new_tri + 12 * (size_t)t, four, sizeof four);
    }
    free(slots);
    free(mid);
    return n + edges;
}

/* The positions on the subdivided mesh: the old vertices, then each edge's midpoint. */
static double *subdivide_positions(const double *p, uint32_t n, uint32_t new_n, const uint32_t *ends)
{
    double *q = xmalloc(3 * (size_t)new_n * sizeof *q);
    memcpy(q, p, 3 * (size_t)n * sizeof *q);
    for (uint32_t e = 0; e < new_n - n; e++)
        for (int c = 0; c < 3; c++)
            q[3 * ((size_t)n + e) + c] =
                0.5 * (p[3 * (size_t)ends[2 * (size_t)e] + c] + p[3 * (size_t)ends[2 * (size_t)e + 1] + c]);
    return q;
}

typedef struct {
    uint32_t n, m;
    double wall[STAGES], cpu[STAGES], peak_mb[STAGES];
    int64_t edges, nonzeros;
} level_result;

static vebs_mesh *mesh_of(vebs_context *ctx, const double *p, uint32_t n, const uint32_t *tri, uint32_t m)
{
    vebs_mesh *mesh;
    check(vebs_mesh_create(ctx, p, n, 24, VEBS_TYPE_FLOAT64, tri, m, 12, &mesh), "mesh");
    return mesh;
}

static void stage_begin(double *w, double *c)
{
    reset_hwm();
    *w = now(), *c = cpu_now();
}

static void stage_end(level_result *r, int stage, double w, double c)
{
    r->wall[stage] = now() - w, r->cpu[stage] = cpu_now() - c;
    r->peak_mb[stage] = vm_hwm_kb() / 1024.0;
}

static void run_level(vebs_context *ctx, const char *tmp, int level, const double *rest, const double *target,
                      const double *shapes, uint32_t n, uint32_t m, const uint32_t *tri, uint32_t count,
                      level_result *r)
{
    r->n = n, r->m = m;
    /* The files, untimed. */
    char target_path[4096], **paths = xmalloc(count * sizeof *paths), **outs = xmalloc(count * sizeof *outs);
    snprintf(target_path, sizeof target_path, "%s/growth%d_target.obj", tmp, level);
    vebs_mesh *mesh = mesh_of(ctx, target, n, tri, m);
    check(vebs_obj_write(mesh, target_path, 9), target_path);
    vebs_mesh_destroy(mesh);
    for (uint32_t s = 0; s < count; s++) {
        paths[s] = xmalloc(4096), outs[s] = xmalloc(4096);
        snprintf(paths[s], 4096, "%s/growth%d_shape%u.obj", tmp, level, s);
        snprintf(outs[s], 4096, "%s/growth%d_result%u.obj", tmp, level, s);
        mesh = mesh_of(ctx, shapes + 3 * (size_t)n * s, n, tri, m);
        check(vebs_obj_write(mesh, paths[s], 9), paths[s]);
        vebs_mesh_destroy(mesh);
    }
    vebs_mesh *rest_mesh = mesh_of(ctx, rest, n, tri, m);
    double *source = xmalloc(3 * (size_t)n * count * sizeof *source), *out = xmalloc(3 * (size_t)n * count * sizeof *out);
    uint64_t shape_bytes = 24 * (uint64_t)n;
    double w, c;

    stage_begin(&w, &c);
    vebs_mesh *target_mesh;
    check(vebs_obj_read(ctx, target_path, &target_mesh), target_path);
    check(vebs_obj_read_positions(ctx, (const char *const *)paths, count, n, source, shape_bytes, 24,
                                  VEBS_TYPE_FLOAT64, NULL),
          "shapes");
    stage_end(r, 0, w, c);

    stage_begin(&w, &c);
    double tau_d, thin;
    int64_t detected;
    vebs_vedges *ve = detect_vedges(ctx, target_mesh, -1, NULL, NULL, &tau_d, &thin, &detected);
    check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &r->edges), "edges");
    stage_end(r, 1, w, c);
    printf("  level %d: %u vertices, %u triangles; tau_d %.4f (automatic), %lld edges detected, %lld after "
           "thinning at %.4f\n",
           level, n, m, tau_d, (long long)detected, (long long)r->edges, thin);

    stage_begin(&w, &c);
    vebs_corr *corr;
    vebs_solver *solver;
    check(vebs_corr_identity(ctx, rest_mesh, target_mesh, &corr), "corr");
    check(vebs_solver_create(ctx, rest_mesh, target_mesh, corr, &solver), "solver");
    check(vebs_solver_set_vedges(solver, ve), "vedges");
    check(vebs_solver_assemble(solver), "assemble");
    check(vebs_solver_get_i64(solver, VEBS_SOLVER_NONZERO_COUNT, &r->nonzeros), "nonzeros");
    stage_end(r, 2, w, c);

    stage_begin(&w, &c);
    check(vebs_solver_solve_batch(solver, count, source, n, shape_bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                  shape_bytes, 24, VEBS_TYPE_FLOAT64),
          "batch");
    stage_end(r, 3, w, c);
    r->wall[3] /= count, r->cpu[3] /= count;

    stage_begin(&w, &c);
    check(vebs_solver_solve(solver, source, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24, VEBS_TYPE_FLOAT64), "solve");
    stage_end(r, 4, w, c);

    stage_begin(&w, &c);
    check(vebs_obj_write_like_many(ctx, target_path, (const char *const *)outs, count, out, n, shape_bytes, 24,
                                   VEBS_TYPE_FLOAT64, 9, NULL),
          "write");
    stage_end(r, 5, w, c);

    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(target_mesh);
    vebs_mesh_destroy(rest_mesh);
    unlink(target_path);
    for (uint32_t s = 0; s < count; s++) {
        unlink(paths[s]), unlink(outs[s]);
        free(paths[s]), free(outs[s]);
    }
    free(paths), free(outs), free(source), free(out);
}

int main(int argc, char **argv)
{
    const char *ict = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    uint32_t count = argc > 2 ? (uint32_t)atoi(argv[2]) : 8;
    const char *tmp = getenv("VEBS_BENCH_TMP") ? getenv("VEBS_BENCH_TMP") : "/tmp";
    if (ict == NULL || count == 0) {
        fprintf(stderr, "usage: bench_growth ICT_DIR [SHAPES]  (or set VEBS_ICT_DIR)\n");
        return 2;
    }
    vebs_context *ctx;
    check(vebs_context_create(&ctx), "context");
    check(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0), "threads");
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/FaceXModel", ict);
    uint32_t all = 0;
    char **names = ict_expressions_list(dir, &all);
    if (names == NULL || all < count) {
        fprintf(stderr, "bench_growth: %s has %u expressions, %u asked\n", dir, all, count);
        return 1;
    }
    vebs_mesh *neutral = load_obj(ctx, dir, "generic_neutral_mesh.obj");
    char path[4096];
    snprintf(path, sizeof path, "%s/targets/thin_cheek_a.obj", ict);
    vebs_mesh *target_mesh;
    check(vebs_obj_read(ctx, path, &target_mesh), path);
    uint32_t n, m;
    double *rest = copy_positions(neutral, &n), *target = copy_positions(target_mesh, &n);
    int64_t m64 = 0;
    vebs_mesh_get_i64(neutral, VEBS_MESH_TRIANGLE_COUNT, &m64);
    m = (uint32_t)m64;
    uint32_t *tri = xmalloc(3 * (size_t)m * sizeof *tri);
    check(vebs_mesh_copy_triangles(neutral, tri, m), "triangles");
    double *shapes = xmalloc(3 * (size_t)n * count * sizeof *shapes);
    for (uint32_t s = 0; s < count; s++) {
        char file[512];
        snprintf(file, sizeof file, "%s.obj", names[s]);
        vebs_mesh *shape = load_obj(ctx, dir, file);
        check(vebs_mesh_copy_positions(shape, shapes + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64), file);
        vebs_mesh_destroy(shape);
    }
    vebs_mesh_destroy(neutral);
    vebs_mesh_destroy(target_mesh);
    printf("ICT head onto thin_cheek_a, %u shapes, all cores; load average %.1f\n", count, load_average());
    level_result results[LEVELS];
    for (int level = 0; level < LEVELS; level++) {
        run_level(ctx, tmp, level, rest, target, shapes, n, m, tri, count, &results[level]);
        if (level + 1 == LEVELS)
            break;
        uint32_t *new_tri, *ends;
        uint32_t new_n = subdivide(n, m, tri, &new_tri, &ends);
        double *p = subdivide_positions(rest, n, new_n, ends);
        free(rest), rest = p;
        p = subdivide_positions(target, n, new_n, ends);
        free(target), target = p;
        double *q = xmalloc(3 * (size_t)new_n * count * sizeof *q);
        for (uint32_t s = 0; s < count; s++) {
            p = subdivide_positions(shapes + 3 * (size_t)n * s, n, new_n, ends);
            memcpy(q + 3 * (size_t)new_n * s, p, 3 * (size_t)new_n * sizeof *p);
            free(p);
        }
        free(shapes), shapes = q;
        free(tri), free(ends);
        tri = new_tri, n = new_n, m *= 4;
    }
    printf("\n%-18s", "stage");
    for (int level = 0; level < LEVELS; level++)
        printf("  level %d (%7u v): wall s [CPU s] peak MB", level, results[level].n);
    printf("   exponent b (wall, level 0 to %d; CPU)\n", LEVELS - 1);
    for (int stage = 0; stage < STAGES; stage++) {
        printf("%-18s", STAGE_NAMES[stage]);
        for (int level = 0; level < LEVELS; level++)
            printf("  %19.4f [%7.4f] %7.1f", results[level].wall[stage], results[level].cpu[stage],
                   results[level].peak_mb[stage]);
        double ratio_n = log((double)results[LEVELS - 1].n / results[0].n);
        printf("   %.2f; %.2f\n", log(results[LEVELS - 1].wall[stage] / results[0].wall[stage]) / ratio_n,
               log(results[LEVELS - 1].cpu[stage] / results[0].cpu[stage]) / ratio_n);
    }
    printf("virtual edges: ");
    for (int level = 0; level < LEVELS; level++)
        printf("%lld%s", (long long)results[level].edges, level + 1 < LEVELS ? ", " : "");
    printf("; factor nonzeros: ");
    for (int level = 0; level < LEVELS; level++)
        printf("%lld%s", (long long)results[level].nonzeros, level + 1 < LEVELS ? ", " : "");
    double ratio_n = log((double)results[LEVELS - 1].n / results[0].n);
    printf(" (exponent %.2f)\n", log((double)results[LEVELS - 1].nonzeros / results[0].nonzeros) / ratio_n);
    printf("(the goal: at most 1.2 for load, detection, assembly, each solve and writing; the factorization "
           "of a surface mesh by nested dissection costs about n^1.5 flops. tau_d is an absolute length: the "
           "automatic one is max(diagonal / 32, 4 h), and while the diagonal term holds, the candidates per "
           "vertex grow as the mesh is refined, so detection may grow faster than n.)\n");
    ict_expressions_free(names, all);
    free(rest), free(target), free(shapes), free(tri);
    vebs_context_destroy(ctx);
    return 0;
}
