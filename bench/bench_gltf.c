/* glTF in and out on the ICT head (issue 15's goals), through the `vebs` program as a user runs it.
 *
 * Part A, speed: `vebs transfer` of the 57 ICT expressions onto thin_cheek_a, the OBJ path (--source-rest
 * and --source-dir of the 57 OBJs, --target thin_cheek_a.obj, --out DIR: 57 OBJs written) against the
 * glTF path (--template T.glb holding the neutral and the 57 shapes as morph targets, --target C.glb the
 * character with its uv, --glb OUT.glb: the character file again with 57 morph targets), repeats run
 * alternately, medians of wall time and of the CPU time of the process and its threads, and their
 * ratio. Both GLB inputs are written here by the library's exporter (vebs_gltf, metres, with uv and
 * normals), once, before the timing.
 * Part B, sizes: the 57-shape GLB of `vebs transfer --glb` (the export of main) dense with morph
 * normals (the default), sparse (--sparse 0) and quantized (--quantize), sparse without normals, and
 * the rewritten character file of part A.
 * Usage: bench_gltf [ICT_DIR [REPEATS]]  (or VEBS_ICT_DIR; the vebs program beside this one's folder,
 * or VEBS_CLI). */
#include "bench_common.h"

#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

extern char **environ;

/* Runs argv (NULL-terminated) with its output to `log`; wall and CPU seconds. Exits when it fails. */
static void run(char *const *argv, const char *log, double *wall, double *cpu)
{
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    double t0 = now();
    pid_t pid;
    if (posix_spawn(&pid, argv[0], &actions, NULL, argv, environ) != 0) {
        fprintf(stderr, "bench_gltf: cannot run %s\n", argv[0]);
        exit(1);
    }
    int status = 0;
    struct rusage usage;
    wait4(pid, &status, 0, &usage);
    *wall = now() - t0;
    *cpu = (double)usage.ru_utime.tv_sec + 1e-6 * (double)usage.ru_utime.tv_usec + (double)usage.ru_stime.tv_sec +
           1e-6 * (double)usage.ru_stime.tv_usec;
    posix_spawn_file_actions_destroy(&actions);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        fprintf(stderr, "bench_gltf: %s failed (see %s)\n", argv[1] ? argv[1] : argv[0], log);
        exit(1);
    }
}

static int compare(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *x, int n)
{
    qsort(x, (size_t)n, sizeof *x, compare);
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

static double megabytes(const char *path)
{
    struct stat s;
    return stat(path, &s) == 0 ? (double)s.st_size / 1e6 : -1;
}

/* The GLB of `mesh` (read from `obj`, in centimetres) with its uv and normals, in metres, and the
 * `count` shapes as morph targets (NULL: none). */
static void export(const vebs_mesh *mesh, const char *obj, const template_set *t, const char *path)
{
    vebs_gltf *g = NULL;
    check(vebs_gltf_create(NULL, mesh, "head", &g), "vebs_gltf_create");
    check(vebs_gltf_set_f64(g, VEBS_GLTF_UNIT_SCALE, 0.01), "unit");
    check(vebs_gltf_set_i32(g, VEBS_GLTF_NORMALS, 1), "normals");
    check(vebs_gltf_set_texcoords_obj(g, obj), obj);
    for (uint32_t s = 0; t && s < t->count; s++)
        check(vebs_gltf_add_morph(g, t->names[s], t->shapes + 3 * (size_t)t->n * s, t->n, 24, VEBS_TYPE_FLOAT64),
              t->names[s]);
    check(vebs_gltf_write(g, path), path);
    vebs_gltf_destroy(g);
}

int main(int argc, char **argv)
{
    const char *ict = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    int repeats = argc > 2 ? atoi(argv[2]) : 5;
    if (ict == NULL || repeats < 1) {
        fprintf(stderr, "usage: bench_gltf ICT_DIR [REPEATS]  (or set VEBS_ICT_DIR)\n");
        return 2;
    }
    char cli[4096], work[4096], path[4096];
    if (getenv("VEBS_CLI"))
        snprintf(cli, sizeof cli, "%s", getenv("VEBS_CLI"));
    else {
        snprintf(cli, sizeof cli, "%s", argv[0]);
        char *slash = strrchr(cli, '/');
        snprintf(slash ? slash : cli, sizeof cli - (size_t)(slash ? slash - cli : 0), "%s/../vebs", slash ? "" : ".");
    }
    snprintf(work, sizeof work, "%s/bench_gltf.work", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    mkdir(work, 0755);
    /* the template's 57 shapes as OBJ files (links) and as one GLB; the character as GLB */
    template_set t = {0};
    snprintf(path, sizeof path, "%s/FaceXModel", ict);
    t.names = ict_expressions_list(path, &t.count);
    if (t.names == NULL) {
        fprintf(stderr, "bench_gltf: cannot open %s\n", path);
        return 1;
    }
    char *neutral = join(path, "generic_neutral_mesh.obj"), *target = join(ict, "targets/thin_cheek_a.obj");
    char *shapes = join(work, "shapes"), *template_glb = join(work, "T.glb"), *character = join(work, "C.glb");
    mkdir(shapes, 0755);
    check(vebs_obj_read(NULL, neutral, &t.rest), neutral);
    int64_t n = 0;
    vebs_mesh_get_i64(t.rest, VEBS_MESH_VERTEX_COUNT, &n);
    t.n = (uint32_t)n;
    t.shapes = xmalloc(3 * (size_t)t.n * t.count * sizeof(double));
    for (uint32_t s = 0; s < t.count; s++) {
        char from[4096], to[4096];
        snprintf(from, sizeof from, "%s/FaceXModel/%s.obj", ict, t.names[s]);
        snprintf(to, sizeof to, "%s/%s.obj", shapes, t.names[s]);
        unlink(to);
        if (symlink(from, to) != 0) {
            perror(to);
            return 1;
        }
        vebs_mesh *shape = NULL;
        check(vebs_obj_read(NULL, from, &shape), from);
        vebs_mesh_copy_positions(shape, t.shapes + 3 * (size_t)t.n * s, t.n, 24, VEBS_TYPE_FLOAT64);
        vebs_mesh_destroy(shape);
    }
    export(t.rest, neutral, &t, template_glb);
    vebs_mesh *head = NULL;
    check(vebs_obj_read(NULL, target, &head), target);
    export(head, target, NULL, character);
    vebs_mesh_destroy(head);

    char *out_dir = join(work, "out"), *out_glb = join(work, "OUT.glb"), *log = join(work, "log.txt");
    char *obj_argv[] = {cli, "transfer", "--source-rest", neutral, "--source-dir", shapes, "--target", target,
                        "--out", out_dir, NULL};
    char *gltf_argv[] = {cli, "transfer", "--template", template_glb, "--target", character, "--glb", out_glb, NULL};
    double *wall = xmalloc(4 * (size_t)repeats * sizeof *wall), *cpu = wall + 2 * repeats;
    printf("bench_gltf: vebs transfer of %u shapes onto thin_cheek_a, %d repeats each, alternating (load %.2f)\n",
           t.count, repeats, load_average());
    for (int r = 0; r < repeats; r++) {
        run(obj_argv, log, &wall[r], &cpu[r]);
        run(gltf_argv, log, &wall[repeats + r], &cpu[repeats + r]);
    }
    double obj_wall = median(wall, repeats), gltf_wall = median(wall + repeats, repeats);
    double obj_cpu = median(cpu, repeats), gltf_cpu = median(cpu + repeats, repeats);
    printf("  OBJ path  (57 OBJ in, OBJ target, 57 OBJ out): median %.3f s wall, %.3f s CPU\n", obj_wall, obj_cpu);
    printf("  glTF path (T.glb, C.glb in, OUT.glb out):      median %.3f s wall, %.3f s CPU\n", gltf_wall, gltf_cpu);
    printf("  glTF / OBJ: %.3f wall, %.3f CPU (goal: <= 1.10)\n", gltf_wall / obj_wall, gltf_cpu / obj_cpu);

    printf("sizes of 57-shape GLBs (MB, 1e6 bytes):\n");
    printf("  %-52s %8.2f\n", "template T.glb (exporter, dense, normals, uv)", megabytes(template_glb));
    printf("  %-52s %8.2f\n", "character C.glb (exporter, no morph targets)", megabytes(character));
    printf("  %-52s %8.2f\n", "rewritten character OUT.glb (dense float deltas)", megabytes(out_glb));
    static const char *variants[][4] = {{"dense with morph normals (default)", NULL},
                                        {"sparse (--sparse 0) with normals", "--sparse", "0", NULL},
                                        {"sparse and quantized (--sparse 0 --quantize)", "--sparse", "0", "--quantize"},
                                        {"sparse, quantized, no normals", "--sparse", "0", "--quantize"}};
    for (int v = 0; v < 4; v++) {
        char glb[8192];
        snprintf(glb, sizeof glb, "%s/export%d.glb", work, v);
        char *argv_v[16] = {cli, "transfer", "--source-rest", neutral, "--source-dir", shapes, "--target", target,
                            "--out", out_dir, "--glb", glb};
        int k = 12;
        for (int i = 1; i < 4 && variants[v][i]; i++)
            argv_v[k++] = (char *)variants[v][i];
        if (v == 3)
            argv_v[k++] = "--no-normals";
        argv_v[k] = NULL;
        double w, c;
        run(argv_v, log, &w, &c);
        printf("  export %-45s %8.2f   (%s)\n", variants[v][0], megabytes(glb), glb);
    }
    free(wall), free(neutral), free(target), free(shapes), free(template_glb), free(character);
    free(out_dir), free(out_glb), free(log);
    ict_expressions_free(t.names, t.count);
    free(t.shapes);
    vebs_mesh_destroy(t.rest);
    return 0;
}
