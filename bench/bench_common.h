/* What every benchmark program needs: wall and CPU clocks (on this shared machine CPU time is the
 * fairer figure beside wall time), the load average to print with them, failing loudly on a library
 * error, and reading meshes and their positions that way. Header-only, since every bench program is a
 * single .c file. */
#ifndef VEBS_BENCH_COMMON_H
#define VEBS_BENCH_COMMON_H

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ict_expressions.h" /* tests/: the template's expression names, shared with the tests */
#include "vebs/vebs.h"

/* Monotonic wall-clock seconds. */
static inline double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* CPU seconds of the whole process, all its threads: not inflated when other jobs share the cores. */
static inline double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The 1-minute load average (-1 when /proc cannot be read). */
static inline double load_average(void)
{
    double load = -1;
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf", &load) != 1)
            load = -1;
        fclose(f);
    }
    return load;
}

/* The median of n values (sorts them in place). */
static inline double bench_median(double *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && v[j] < v[j - 1]; j--) {
            double x = v[j];
            v[j] = v[j - 1], v[j - 1] = x;
        }
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Exits with the library's message when a call failed. */
/* The process's peak resident memory (VmHWM of /proc/self/status) in kB; -1 where there is none. */
static inline long vm_hwm_kb(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, "VmHWM:", 6) == 0)
            kb = strtol(line + 6, NULL, 10);
    if (f)
        fclose(f);
    return kb;
}

static inline void check(int32_t status, const char *what)
{
    if (status < 0) {
        fprintf(stderr, "%s: %s: %s: %s\n", program_invocation_short_name, what, vebs_status_string(status),
                vebs_last_error_message());
        exit(1);
    }
}

/* malloc that exits with a message when memory runs out. */
static inline void *xmalloc(size_t size)
{
    void *p = malloc(size ? size : 1);
    if (p == NULL) {
        fprintf(stderr, "%s: out of memory (%zu bytes)\n", program_invocation_short_name, size);
        exit(1);
    }
    return p;
}

/* dir/name, newly allocated (exits when out of memory). */
static inline char *join(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *s = malloc(n);
    if (s == NULL)
        exit(1);
    snprintf(s, n, "%s/%s", dir, name);
    return s;
}

/* The mesh of the OBJ dir/file (exits with the library's message when it cannot be read). */
static inline vebs_mesh *load_obj(vebs_context *ctx, const char *dir, const char *file)
{
    char *path = join(dir, file);
    vebs_mesh *mesh = NULL;
    check(vebs_obj_read(ctx, path, &mesh), path);
    free(path);
    return mesh;
}

/* The positions of a mesh as packed doubles, newly allocated; the vertex count goes to *count unless
 * it is NULL (exits when out of memory). */
static inline double *copy_positions(const vebs_mesh *mesh, uint32_t *count)
{
    int64_t n = 0;
    check(vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n), "vebs_mesh_get_i64");
    double *p = malloc(3 * (size_t)n * sizeof *p + 1);
    if (p == NULL)
        exit(1);
    check(vebs_mesh_copy_positions(mesh, p, (uint32_t)n, 24, VEBS_TYPE_FLOAT64), "vebs_mesh_copy_positions");
    if (count)
        *count = (uint32_t)n;
    return p;
}

/* The ICT folder from argv[1] or $VEBS_ICT_DIR, the part labels from argv[2] or
 * $VEBS_DATA_DIR/ict-facekit/parts.txt (into `parts`, `size` bytes). Prints the usage and returns 0
 * when there is no ICT folder. */
static inline int ict_arguments(int argc, char **argv, const char **ict, char *parts, size_t size)
{
    const char *data = getenv("VEBS_DATA_DIR");
    *ict = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    if (argc > 2)
        snprintf(parts, size, "%s", argv[2]);
    else
        snprintf(parts, size, "%s/ict-facekit/parts.txt", data ? data : ".");
    if (*ict == NULL)
        fprintf(stderr, "usage: %s ICT_DIR [PARTS.txt]  (or set VEBS_ICT_DIR and VEBS_DATA_DIR)\n",
                program_invocation_short_name);
    return *ict != NULL;
}

/* The ICT template: its neutral, its 57 expressions as packed doubles and the part of every vertex. */
typedef struct {
    uint32_t n, m, count;
    char **names;    /* file names without .obj */
    double *shapes;  /* count poses, 3n each */
    vebs_mesh *rest; /* the template neutral */
    int32_t *parts;
} template_set;

/* Reads ICT_DIR/FaceXModel (neutral and expressions) and the part labels (exits on any failure). */
static inline void load_template(vebs_context *ctx, const char *ict, const char *parts_path, template_set *t)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/FaceXModel", ict);
    t->names = ict_expressions_list(path, &t->count);
    if (t->names == NULL) {
        fprintf(stderr, "%s: cannot open %s\n", program_invocation_short_name, path);
        exit(1);
    }
    t->rest = load_obj(ctx, path, "generic_neutral_mesh.obj");
    int64_t n = 0, m = 0;
    vebs_mesh_get_i64(t->rest, VEBS_MESH_VERTEX_COUNT, &n);
    vebs_mesh_get_i64(t->rest, VEBS_MESH_TRIANGLE_COUNT, &m);
    t->n = (uint32_t)n, t->m = (uint32_t)m;
    t->shapes = xmalloc(3 * (size_t)t->n * t->count * sizeof(double));
    for (uint32_t s = 0; s < t->count; s++) {
        snprintf(path, sizeof path, "%s/FaceXModel/%s.obj", ict, t->names[s]);
        vebs_mesh *shape;
        check(vebs_obj_read(ctx, path, &shape), path);
        check(vebs_mesh_copy_positions(shape, t->shapes + 3 * (size_t)t->n * s, t->n, 24, VEBS_TYPE_FLOAT64), path);
        vebs_mesh_destroy(shape);
    }
    t->parts = xmalloc(t->n * sizeof *t->parts);
    uint32_t count = 0;
    check(vebs_labels_read(ctx, parts_path, t->parts, t->n, &count), parts_path);
    if (count != t->n) {
        fprintf(stderr, "%s: %s has %u labels for %u vertices\n", program_invocation_short_name, parts_path, count,
                t->n);
        exit(1);
    }
}

static inline void free_template(template_set *t)
{
    ict_expressions_free(t->names, t->count);
    free(t->shapes), free(t->parts);
    vebs_mesh_destroy(t->rest);
}

/* The index of the expression `name` (exits when there is none). */
static inline int shape_index(const template_set *t, const char *name)
{
    for (uint32_t s = 0; s < t->count; s++)
        if (strcmp(t->names[s], name) == 0)
            return (int)s;
    fprintf(stderr, "%s: no shape %s\n", program_invocation_short_name, name);
    exit(1);
}

#define THIN_EDGES 0.4 /* the CLI's default spacing, in mean target edge lengths */

/* Virtual edges of `target` as the product detects them: tau_d from vebs_vedges_estimate_tau_d_auto and
 * the other detection defaults (whole mesh), then thinned at `spacing` (mesh units; negative: THIN_EDGES
 * x the mean edge length, the CLI's default; 0: not thinned). The unthinned set goes to `*all_pairs`
 * (newly allocated, `*all_count` edges) when all_pairs is not NULL; tau_d, the spacing used and the
 * detected count go to the other outputs. */
static inline vebs_vedges *detect_vedges(vebs_context *ctx, const vebs_mesh *target, double spacing,
                                         uint32_t **all_pairs, uint32_t *all_count, double *tau_d, double *thin,
                                         int64_t *detected)
{
    vebs_vedges *ve;
    double h;
    check(vebs_vedges_estimate_tau_d_auto(target, tau_d), "tau_d");
    check(vebs_mesh_get_f64(target, VEBS_MESH_MEAN_EDGE_LENGTH, &h), "mean edge");
    *thin = spacing < 0 ? THIN_EDGES * h : spacing;
    check(vebs_vedges_create(ctx, target, &ve), "vedges");
    check(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, *tau_d), "tau_d");
    check(vebs_vedges_detect(ve), "detection");
    check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, detected), "edge count");
    if (all_pairs) {
        *all_count = (uint32_t)*detected;
        *all_pairs = xmalloc(2 * (size_t)*all_count * sizeof **all_pairs);
        check(vebs_vedges_copy_pairs(ve, *all_pairs, *all_count), "pairs");
    }
    if (*thin > 0)
        check(vebs_vedges_thin(ve, *thin), "thinning");
    return ve;
}

/* A region of the paper's Table 3: its virtual edges (pairs of vertex indices). */
typedef struct {
    const char *name;
    uint32_t count;
    uint32_t *pairs;
} region;

static inline int in_nostrils(const double *q) { return fabs(q[0]) < 2 && q[1] > 0 && q[1] < 2.5 && q[2] > 9.5; }

/* Regions of the paper's Table 3 from the (unthinned) virtual edges `pairs` of the target rest `x0`:
 * eyes (eyelid skin, part 0, against eyeball, part 6), nose (skin against skin, both ends in the
 * nostril box |x| < 2, 0 < y < 2.5, z > 9.5 cm), mouth-cheek (cheek skin, |x| > 2.5 cm, against the
 * mouth socket, part 2). Each region's pairs are newly allocated. */
static inline void make_regions(const template_set *t, const double *x0, const uint32_t *pairs, uint32_t count,
                                region *regions)
{
    static const char *names[3] = {"eyes", "nose", "mouth-cheek"};
    for (int r = 0; r < 3; r++) {
        regions[r].name = names[r];
        regions[r].count = 0;
        regions[r].pairs = xmalloc(2 * (size_t)count * sizeof(uint32_t));
    }
    for (uint32_t e = 0; e < count; e++) {
        uint32_t a = pairs[2 * e], b = pairs[2 * e + 1];
        int32_t pa = t->parts[a], pb = t->parts[b];
        int r = -1;
        if ((pa == 0 && pb == 6) || (pa == 6 && pb == 0))
            r = 0;
        else if (pa == 0 && pb == 0 && in_nostrils(x0 + 3 * (size_t)a) && in_nostrils(x0 + 3 * (size_t)b))
            r = 1;
        else if ((pa == 0 && pb == 2 && fabs(x0[3 * (size_t)a]) > 2.5) || (pa == 2 && pb == 0 && fabs(x0[3 * (size_t)b]) > 2.5))
            r = 2;
        if (r >= 0) {
            regions[r].pairs[2 * regions[r].count] = a;
            regions[r].pairs[2 * regions[r].count + 1] = b;
            regions[r].count++;
        }
    }
}

#endif
