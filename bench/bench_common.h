/* What every benchmark program needs: wall and CPU clocks (on this shared machine CPU time is the
 * fairer figure beside wall time), the load average to print with them, failing loudly on a library
 * error, and reading meshes and their positions that way. Header-only, since every bench program is a
 * single .c file. */
#ifndef VEBS_BENCH_COMMON_H
#define VEBS_BENCH_COMMON_H

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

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

/* Exits with the library's message when a call failed. */
static inline void check(int32_t status, const char *what)
{
    if (status < 0) {
        fprintf(stderr, "%s: %s: %s: %s\n", program_invocation_short_name, what, vebs_status_string(status),
                vebs_last_error_message());
        exit(1);
    }
}

/* dir/name, newly allocated (exits when out of memory). */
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

#endif
