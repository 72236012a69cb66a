/* Self-intersection search on the ICT head (52,220 triangles): tree build, refit, one all-pairs search
 * of a pose, and all template expressions checked by the full search and by the incremental one
 * (against the neutral as reference: only pairs with a moved triangle), in the same run, with their
 * pairs compared pose by pose, on one and on all worker threads; counts by part pair for the neutral
 * and jawOpen.
 * Usage: bench_intersect [ICT_DIR [PARTS.txt]]  (or VEBS_ICT_DIR, and VEBS_DATA_DIR/ict-facekit/parts.txt). */
#include "bench_common.h"
#include "geometry/bvh.h"
#include "ict_expressions.h"
#include "geometry/mesh.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define REPEATS 15
#define SWEEPS 5
#define PARTS 9

static const char *PART_NAMES[PARTS] = {"skin",  "head", "mouth socket", "eye sockets", "gums+tongue",
                                        "teeth", "eyeballs", "lacrimal etc", "eyelashes"};

/* The template's expression files (ict_expressions.h) as paths in dir, sorted. */
static char **shape_files(const char *dir, uint32_t *count)
{
    char **files = ict_expressions_list(dir, count);
    if (files == NULL) {
        fprintf(stderr, "bench_intersect: cannot open %s\n", dir);
        exit(1);
    }
    for (uint32_t s = 0; s < *count; s++) {
        char name[260];
        snprintf(name, sizeof name, "%s.obj", files[s]);
        free(files[s]);
        files[s] = join(dir, name);
    }
    return files;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, compare_doubles);
    return t[n / 2];
}

static void print_parts(vebs_intersector *isect, const char *title)
{
    uint64_t table[PARTS * PARTS], total = 0;
    int64_t pairs = 0;
    check(vebs_intersector_count_by_part(isect, 0, PARTS, table), "counts by part");
    check(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_PAIR_COUNT, &pairs), "pair count");
    printf("\n%s: %lld intersecting pairs; by part pair (parts with both triangles in a part):\n", title,
           (long long)pairs);
    for (int a = 0; a < PARTS; a++)
        for (int b = a; b < PARTS; b++)
            if (table[a * PARTS + b]) {
                printf("  %-13s x %-13s %8llu\n", PART_NAMES[a], PART_NAMES[b],
                       (unsigned long long)table[a * PARTS + b]);
                total += table[a * PARTS + b];
            }
    printf("  %-29s %8llu\n", "(a triangle on a part border)", (unsigned long long)((uint64_t)pairs - total));
    printf("  %-29s %8llu\n", "skin x mouth socket", (unsigned long long)table[0 * PARTS + 2]);
}

int main(int argc, char **argv)
{
    const char *ict = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    if (ict == NULL) {
        fprintf(stderr, "usage: bench_intersect ICT_DIR [PARTS.txt]  (or set VEBS_ICT_DIR)\n");
        return 2;
    }
    char parts_path[1024] = "";
    if (argc > 2)
        snprintf(parts_path, sizeof parts_path, "%s", argv[2]);
    else if (getenv("VEBS_DATA_DIR"))
        snprintf(parts_path, sizeof parts_path, "%s/ict-facekit/parts.txt", getenv("VEBS_DATA_DIR"));
    char dir[1024], neutral_path[1100], jaw_path[1100];
    snprintf(dir, sizeof dir, "%s/FaceXModel", ict);
    snprintf(neutral_path, sizeof neutral_path, "%s/generic_neutral_mesh.obj", dir);
    snprintf(jaw_path, sizeof jaw_path, "%s/jawOpen.obj", dir);

    vebs_mesh *neutral = NULL;
    check(vebs_obj_read(NULL, neutral_path, &neutral), neutral_path);
    int64_t vertices = 0, triangles = 0;
    vebs_mesh_get_i64(neutral, VEBS_MESH_VERTEX_COUNT, &vertices);
    vebs_mesh_get_i64(neutral, VEBS_MESH_TRIANGLE_COUNT, &triangles);
    uint32_t shape_count = 0;
    char **files = shape_files(dir, &shape_count);
    double **poses = malloc(shape_count * sizeof *poses);
    int jaw = -1;
    for (uint32_t s = 0; s < shape_count; s++) {
        vebs_mesh *m = NULL;
        check(vebs_obj_read(NULL, files[s], &m), files[s]);
        poses[s] = copy_positions(m, NULL);
        vebs_mesh_destroy(m);
        if (strcmp(files[s], jaw_path) == 0)
            jaw = (int)s;
    }
    double *rest = copy_positions(neutral, NULL);
    double load[3] = {0, 0, 0};
    getloadavg(load, 3);
    printf("ICT head: %lld vertices, %lld triangles, %u expression shapes; load average %.2f on %ld cores\n",
           (long long)vertices, (long long)triangles, shape_count, load[0], sysconf(_SC_NPROCESSORS_ONLN));

    /* Tree build and refit alone (internal calls). */
    double t_build[REPEATS], t_refit[REPEATS * 4];
    vebs__bvh bvh;
    for (int r = 0; r < REPEATS; r++) {
        double t0 = now();
        check(vebs__bvh_build(vebs__default_context(), neutral->topo->triangles, (uint32_t)triangles,
                              neutral->positions, &bvh),
              "tree build");
        t_build[r] = now() - t0;
        if (r + 1 < REPEATS)
            vebs__bvh_free(vebs__default_context(), &bvh);
    }
    for (int r = 0; r < REPEATS * 4; r++) {
        double t0 = now();
        vebs__bvh_refit(&bvh, poses[(uint32_t)r % shape_count]);
        t_refit[r] = now() - t0;
    }
    uint32_t nodes = bvh.node_count;
    vebs__bvh_free(vebs__default_context(), &bvh);
    double build = median(t_build, REPEATS), refit = median(t_refit, REPEATS * 4);
    printf("tree: %u nodes, leaves of at most %d triangles\n", nodes, VEBS__BVH_LEAF_SIZE);
    printf("  build (once per topology)   %8.2f ms\n", 1e3 * build);
    printf("  refit (per pose)            %8.3f ms   goal < 5 ms: %s (%.2f of it)\n", 1e3 * refit,
           refit < 5e-3 ? "met" : "MISSED", refit / 5e-3);

    int32_t labels_ok = 0;
    int32_t *labels = malloc((size_t)vertices * sizeof *labels);
    uint32_t label_count = 0;
    if (parts_path[0] && vebs_labels_read(NULL, parts_path, labels, (uint32_t)vertices, &label_count) == VEBS_OK &&
        label_count == (uint32_t)vertices)
        labels_ok = 1;

    /* The full search's stand-in: a reference with every coordinate moved (the neutral plus 2^-20),
     * so every triangle of every pose is moved and every pair is searched. */
    double *shifted = malloc(3 * (size_t)vertices * sizeof *shifted);
    for (size_t i = 0; i < 3 * (size_t)vertices; i++)
        shifted[i] = rest[i] + 0x1p-20;
    uint64_t moved_triangles = 0;
    for (uint32_t s = 0; s < shape_count; s++)
        for (int64_t t = 0; t < triangles; t++) {
            const uint32_t *c = neutral->topo->triangles + 3 * (size_t)t;
            int m = 0;
            for (int k = 0; k < 3; k++)
                m |= memcmp(poses[s] + 3 * (size_t)c[k], rest + 3 * (size_t)c[k], 3 * sizeof(double)) != 0;
            moved_triangles += (uint64_t)m;
        }
    printf("the %u poses move %.1f%% of the triangles from the neutral (a vertex differs bitwise), %.0f a pose\n",
           shape_count, 100.0 * (double)moved_triangles / ((double)shape_count * (double)triangles),
           (double)moved_triangles / shape_count);

    int32_t thread_counts[2] = {1, 0};
    double sweep_1[2] = {0, 0};
    for (int tc = 0; tc < 2; tc++) {
        vebs_context *ctx = NULL;
        check(vebs_context_create(&ctx), "context");
        check(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, thread_counts[tc]), "threads");
        int32_t threads = 0;
        vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS, &threads);
        printf("\nthreads %d (VEBS_CONTEXT_THREADS %d):\n", threads == 0 ? (int)vebs__context_threads(ctx) : threads,
               thread_counts[tc]);
        /* full: reference `shifted`; incremental: reference the neutral (the default at creation) */
        vebs_intersector *isect[2] = {NULL, NULL};
        double t0 = now();
        check(vebs_intersector_create(ctx, neutral, &isect[1]), "intersector");
        double t_create = now() - t0;
        check(vebs_intersector_create(ctx, neutral, &isect[0]), "intersector");
        check(vebs_intersector_set_reference(isect[0], shifted, (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64), "shifted");
        int64_t pairs = 0, candidates = 0;
        vebs_intersector_get_i64(isect[1], VEBS_INTERSECTOR_PAIR_COUNT, &pairs);
        vebs_intersector_get_i64(isect[1], VEBS_INTERSECTOR_CANDIDATE_COUNT, &candidates);
        double t_search[REPEATS], c_search[REPEATS];
        for (int r = 0; r < REPEATS; r++) {
            t0 = now();
            double c0 = cpu_now();
            check(vebs_intersector_update(isect[0], rest, (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64), "update");
            t_search[r] = now() - t0;
            c_search[r] = cpu_now() - c0;
        }
        double search = median(t_search, REPEATS), search_cpu = median(c_search, REPEATS);
        if (labels_ok)
            for (int i = 0; i < 2; i++)
                check(vebs_intersector_set_labels(isect[i], labels, (uint32_t)vertices), "labels");
        /* Sweeps of the 57 poses, full and incremental alternating; every pose's pairs compared. */
        double t_sweep[2][SWEEPS], c_sweep[2][SWEEPS];
        uint64_t tests[2] = {0, 0}, new_total = 0, skin_mouth = 0, worst_new = 0, differ = 0;
        int worst = 0;
        for (int r = 0; r < SWEEPS; r++)
            for (int mode = 0; mode < 2; mode++) {
                t0 = now();
                double c0 = cpu_now();
                for (uint32_t s = 0; s < shape_count; s++)
                    check(vebs_intersector_update(isect[mode], poses[s], (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64),
                          files[s]);
                t_sweep[mode][r] = now() - t0;
                c_sweep[mode][r] = cpu_now() - c0;
            }
        for (uint32_t s = 0; s < shape_count; s++) {
            uint64_t n[2] = {0, 0}, hash[2];
            for (int mode = 0; mode < 2; mode++) {
                check(vebs_intersector_update(isect[mode], poses[s], (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64),
                      files[s]);
                int64_t c = 0;
                vebs_intersector_get_i64(isect[mode], VEBS_INTERSECTOR_CANDIDATE_COUNT, &c);
                tests[mode] += (uint64_t)c;
                vebs_intersector_count(isect[mode], -1, -1, 0, &n[mode]);
                uint32_t *list = malloc((2 * n[mode] + 2) * sizeof *list);
                uint64_t written = 0;
                check(vebs_intersector_copy_pairs(isect[mode], -1, -1, 0, list, n[mode], &written), "pairs");
                hash[mode] = 1469598103934665603ull;
                for (uint64_t i = 0; i < 2 * written; i++)
                    hash[mode] = (hash[mode] ^ list[i]) * 1099511628211ull;
                free(list);
            }
            differ += n[0] != n[1] || hash[0] != hash[1];
            uint64_t fresh = 0, sm = 0;
            vebs_intersector_count(isect[1], -1, -1, 1, &fresh);
            if (labels_ok)
                vebs_intersector_count(isect[1], 0, 2, 0, &sm);
            new_total += fresh;
            skin_mouth += sm;
            if (sm && tc == 1)
                printf("  %s: %llu skin x mouth socket pairs\n", files[s] + strlen(dir) + 1, (unsigned long long)sm);
            if (fresh > worst_new)
                worst_new = fresh, worst = (int)s;
        }
        double sweep[2], sweep_cpu[2];
        for (int mode = 0; mode < 2; mode++)
            sweep[mode] = median(t_sweep[mode], SWEEPS), sweep_cpu[mode] = median(c_sweep[mode], SWEEPS);
        if (tc == 0)
            sweep_1[0] = sweep[0], sweep_1[1] = sweep[1];
        printf("  create (build + first search) %8.2f ms\n", 1e3 * t_create);
        printf("  all pairs of the neutral      %8.2f ms (cpu %.2f ms)   goal < 50 ms: %s (%.2f of it); %lld pairs "
               "from %lld exact tests (full search)\n",
               1e3 * search, 1e3 * search_cpu, search < 0.05 ? "met" : "MISSED", search / 0.05, (long long)pairs,
               (long long)candidates);
        printf("  %u poses, full search         %8.1f ms (cpu %.1f ms), %.2f ms a pose, %.0f exact tests a pose\n",
               shape_count, 1e3 * sweep[0], 1e3 * sweep_cpu[0], 1e3 * sweep[0] / shape_count,
               (double)tests[0] / shape_count);
        printf("  %u poses, incremental         %8.1f ms (cpu %.1f ms), %.2f ms a pose, %.0f exact tests a pose\n",
               shape_count, 1e3 * sweep[1], 1e3 * sweep_cpu[1], 1e3 * sweep[1] / shape_count,
               (double)tests[1] / shape_count);
        printf("  incremental / full: wall %.2f, cpu %.2f, exact tests %.2f (medians of %d sweeps, alternating); "
               "poses whose pairs differ: %llu\n",
               sweep[1] / sweep[0], sweep_cpu[1] / sweep_cpu[0], (double)tests[1] / (double)tests[0], SWEEPS,
               (unsigned long long)differ);
        printf("  %u poses (incremental)        goal < 3 s: %s (%.2f of it)\n", shape_count,
               sweep[1] < 3.0 ? "met" : "MISSED", sweep[1] / 3.0);
        printf("  new pairs vs the neutral: %llu over all poses, most in %s (%llu)\n",
               (unsigned long long)new_total, files[worst] + strlen(dir) + 1, (unsigned long long)worst_new);
        if (labels_ok)
            printf("  skin x mouth socket pairs over all poses: %llu\n", (unsigned long long)skin_mouth);
        printf("  ratios: search / refit %.1f, a full pose / search %.2f\n", search / refit,
               sweep[0] / shape_count / search);
        if (tc == 1)
            printf("  speed-up over one thread: full %.2fx, incremental %.2fx\n", sweep_1[0] / sweep[0],
                   sweep_1[1] / sweep[1]);
        if (tc == 1 && labels_ok) {
            check(vebs_intersector_update(isect[1], rest, (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64), "neutral");
            print_parts(isect[1], "neutral");
            if (jaw >= 0) {
                check(vebs_intersector_update(isect[1], poses[jaw], (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64),
                      "jawOpen");
                print_parts(isect[1], "jawOpen");
            }
        }
        for (int i = 0; i < 2; i++)
            vebs_intersector_destroy(isect[i]);
        vebs_context_destroy(ctx);
    }
    free(shifted);
    if (!labels_ok)
        printf("\n(no part labels: pass PARTS.txt or set VEBS_DATA_DIR for the tables by part pair)\n");
    for (uint32_t s = 0; s < shape_count; s++) {
        free(poses[s]);
        free(files[s]);
    }
    free(poses);
    free(files);
    free(rest);
    free(labels);
    vebs_mesh_destroy(neutral);
    return 0;
}
