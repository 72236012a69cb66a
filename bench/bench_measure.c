/* The searches of `vebs transfer --report --parts` alone, on one thread: per shape, as the command's
 * measuring does in one block, the source shape searched against the previous one (its reference)
 * and the result against its source shape, on an intersector of thin_cheek_a; the process CPU time
 * of the source searches and of the result searches, and a hash of every pose's pairs and new-pair
 * count (equal hashes: the same pairs, pose for pose, as another build).
 * Usage: bench_measure ICT_DIR RESULTS_DIR [REPEATS]   (RESULTS_DIR: the 57 OBJs of
 * `vebs transfer --source-dir ICT_DIR/FaceXModel --target ICT_DIR/targets/thin_cheek_a.obj --out`). */
#include "bench_common.h"

/* FNV-1a over the pose's pairs and its new-pair count. */
static uint64_t hash_pairs(const vebs_intersector *isect, uint64_t h)
{
    uint64_t n = 0, written = 0, fresh = 0;
    check(vebs_intersector_count(isect, -1, -1, 0, &n), "count");
    uint32_t *pairs = malloc((2 * n + 2) * sizeof *pairs);
    if (pairs == NULL) {
        fprintf(stderr, "bench_measure: out of memory\n");
        exit(1);
    }
    check(vebs_intersector_copy_pairs(isect, -1, -1, 0, pairs, n, &written), "pairs");
    for (uint64_t i = 0; i < 2 * written; i++)
        h = (h ^ pairs[i]) * 1099511628211ull;
    check(vebs_intersector_count(isect, -1, -1, 1, &fresh), "new pairs");
    free(pairs);
    return (h ^ fresh) * 1099511628211ull;
}

static double *read_positions(const char *path)
{
    vebs_mesh *m = NULL;
    check(vebs_obj_read(NULL, path, &m), path);
    double *p = copy_positions(m, NULL);
    vebs_mesh_destroy(m);
    return p;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: bench_measure ICT_DIR RESULTS_DIR [REPEATS]\n");
        return 2;
    }
    int repeats = argc > 3 ? atoi(argv[3]) : 3;
    char dir[1024], path[2048];
    snprintf(dir, sizeof dir, "%s/FaceXModel", argv[1]);
    uint32_t n = 0;
    char **names = ict_expressions_list(dir, &n);
    if (names == NULL) {
        fprintf(stderr, "bench_measure: cannot open %s\n", dir);
        return 1;
    }
    vebs_mesh *target = NULL;
    snprintf(path, sizeof path, "%s/targets/thin_cheek_a.obj", argv[1]);
    check(vebs_obj_read(NULL, path, &target), path);
    int64_t vertices = 0;
    vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &vertices);
    double **source = malloc(n * sizeof *source), **result = malloc(n * sizeof *result);
    for (uint32_t s = 0; s < n; s++) {
        snprintf(path, sizeof path, "%s/%s.obj", dir, names[s]);
        source[s] = read_positions(path);
        snprintf(path, sizeof path, "%s/%s.obj", argv[2], names[s]);
        result[s] = read_positions(path);
    }
    vebs_context *ctx = NULL;
    check(vebs_context_create(&ctx), "context");
    printf("%u shapes onto thin_cheek_a, one thread; load average %.2f\n", n, load_average());
    for (int r = 0; r < repeats; r++) {
        vebs_intersector *isect = NULL;
        double c0 = cpu_now();
        check(vebs_intersector_create(ctx, target, &isect), "intersector");
        double c_create = cpu_now() - c0, c_source = 0, c_result = 0;
        uint64_t h = 1469598103934665603ull;
        for (uint32_t s = 0; s < n; s++) {
            c0 = cpu_now();
            check(vebs_intersector_update(isect, source[s], (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64), names[s]);
            check(vebs_intersector_set_reference(isect, source[s], (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64), names[s]);
            c_source += cpu_now() - c0;
            h = hash_pairs(isect, h);
            c0 = cpu_now();
            check(vebs_intersector_update(isect, result[s], (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64), names[s]);
            c_result += cpu_now() - c0;
            h = hash_pairs(isect, h);
        }
        vebs_intersector_destroy(isect);
        printf("  repeat %d: CPU create %.1f ms, sources %.1f ms, results %.1f ms, both %.1f ms; pairs hash %016llx\n",
               r + 1, 1e3 * c_create, 1e3 * c_source, 1e3 * c_result, 1e3 * (c_source + c_result),
               (unsigned long long)h);
    }
    vebs_context_destroy(ctx);
    vebs_mesh_destroy(target);
    for (uint32_t s = 0; s < n; s++)
        free(source[s]), free(result[s]);
    free(source), free(result);
    ict_expressions_free(names, n);
    return 0;
}
