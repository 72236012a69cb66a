/* vebs detect MESH.obj: virtual-edge detection (and optional thinning), written as an edges file and,
 * to look at next to the mesh, as OBJ line elements. */
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_progress.h"
#include "cli_shared_options.h"
#include "commands.h"
#include "vebs/vebs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_RANGES 1024

typedef struct {
    const char *mesh_path, *out_path, *lines_path, *parts_path, *mask_text;
    cli_detection_options detection;
    int32_t cross, threads;
    int have_pick;
    uint32_t pick[2];
} options;

static const cli_option OPTIONS[] = {
    {.kind = CLI_OPERAND, .value = "MESH.obj", .flags = CLI_REQUIRED, .help = "the mesh",
     .offset = offsetof(options, mesh_path)},
    {.kind = CLI_TEXT, .name = "--out", .alias = "-o", .value = "EDGES.txt", .flags = CLI_REQUIRED,
     .help = "the edges: one 'a b' pair per line (0-based, anchor first), '#' header",
     .offset = offsetof(options, out_path)},
    CLI_DETECTION_OPTIONS(options, detection),
    {.kind = CLI_I32_PAIR, .name = "--pick", .value = "A B",
     .help = "instead of --tau-d: tau_d = 1.25 x the distance of vertices A and B (0-based), picked on "
             "either side of the thinnest region to protect",
     .offset = offsetof(options, pick), .given = CLI_GIVEN(options, have_pick), .min = 0, .max = INT32_MAX,
     .invalid = "--pick needs two vertex indices A B (0-based)"},
    {.kind = CLI_TEXT, .name = "--mask", .value = "RANGES",
     .help = "only vertices in the ranges may be endpoints, e.g. 0-14061,21451-24590",
     .offset = offsetof(options, mask_text)},
    {.kind = CLI_I32, .name = "--cross-components", .value = "0|1",
     .help = "1 (default): pairs between connected components count; 0: they do not",
     .offset = offsetof(options, cross), .min = 0, .max = 1,
     .invalid = "--cross-components is 0 or 1, not '%s'"},
    {.kind = CLI_TEXT, .name = "--lines", .value = "OUT.obj",
     .help = "the mesh's vertices with the edges as 'l' elements (Blender, MeshLab)",
     .offset = offsetof(options, lines_path)},
    {.kind = CLI_TEXT, .name = "--parts", .value = "PARTS.txt",
     .help = "print the edge counts by part pair (one integer label per vertex)",
     .offset = offsetof(options, parts_path)},
    CLI_THREADS_OPTION(options, threads),
};

static int parse(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    cli_detection_defaults(&o->detection);
    o->cross = 1;
    int code = cli_parse(&cmd_detect, argc, argv, o);
    if (code != 0)
        return code;
    if (o->mesh_path == NULL)
        return cli_usage_error("detect", "no mesh given (see vebs detect --help)");
    if (o->out_path == NULL && o->lines_path == NULL)
        return cli_usage_error("detect", "nothing to write: give -o EDGES.txt and/or --lines OUT.obj");
    if (o->detection.have_tau_d && o->have_pick)
        return cli_usage_error("detect", "give --tau-d or --pick, not both");
    return 0;
}

/* The mesh's vertices and the edges as OBJ line elements (1-based). */
static int write_lines(const char *path, const vebs_mesh *mesh, const uint32_t *pairs, int64_t count)
{
    int64_t n = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n);
    double *p = malloc(3 * (size_t)n * sizeof *p);
    if (p == NULL)
        return cli_usage_error("detect", "out of memory writing %s", path);
    vebs_mesh_copy_positions(mesh, p, (uint32_t)n, 24, VEBS_TYPE_FLOAT64);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        free(p);
        perror(path);
        return 1;
    }
    fprintf(f, "# vebs detect: %lld virtual edges as line elements over the mesh's %lld vertices\n", (long long)count,
            (long long)n);
    for (int64_t v = 0; v < n; v++)
        fprintf(f, "v %.17g %.17g %.17g\n", p[3 * v], p[3 * v + 1], p[3 * v + 2]);
    for (int64_t e = 0; e < count; e++)
        fprintf(f, "l %u %u\n", pairs[2 * e] + 1, pairs[2 * e + 1] + 1);
    free(p);
    if (fclose(f) != 0) {
        perror(path);
        return 1;
    }
    return 0;
}

static int print_parts(const char *path, const vebs_vedges *ve, uint32_t n)
{
    int32_t *labels = malloc((size_t)n * sizeof *labels);
    uint32_t count = 0;
    int32_t status = labels ? vebs_labels_read(NULL, path, labels, n, &count) : VEBS_ERROR_OUT_OF_MEMORY;
    if (status == VEBS_OK && count != n) {
        free(labels);
        fprintf(stderr, "vebs detect: %s has %u labels for %u vertices\n", path, count, n);
        return 1;
    }
    int32_t most = 0;
    for (uint32_t v = 0; status == VEBS_OK && v < n; v++)
        most = labels[v] > most ? labels[v] : most;
    uint32_t parts = (uint32_t)most + 1;
    uint64_t *table = status == VEBS_OK ? calloc((size_t)parts * parts, sizeof *table) : NULL;
    if (status == VEBS_OK && table == NULL)
        status = VEBS_ERROR_OUT_OF_MEMORY;
    if (status == VEBS_OK)
        status = vebs_vedges_count_by_label(ve, labels, n, parts, table);
    if (status != VEBS_OK) {
        free(labels), free(table);
        return cli_fail("detect", path, status);
    }
    printf("%-22s part a - part b: edges\n", "by part pair");
    for (uint32_t a = 0; a < parts; a++)
        for (uint32_t b = a; b < parts; b++)
            if (table[(size_t)a * parts + b])
                printf("%-22s %u - %u: %llu\n", "", a, b, (unsigned long long)table[(size_t)a * parts + b]);
    free(labels), free(table);
    return 0;
}

static int run_command(int argc, char **argv)
{
    options o;
    int code = parse(argc, argv, &o);
    if (code != 0)
        return code;
    vebs_context *ctx = NULL;
    vebs_mesh *mesh = NULL;
    vebs_vedges *ve = NULL;
    uint32_t *pairs = NULL;
    int32_t status = vebs_context_create(&ctx);
    const char *what = "context";
    if (status == VEBS_OK)
        status = vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, o.threads);
    if (status == VEBS_OK)
        what = o.mesh_path, status = vebs_obj_read(ctx, o.mesh_path, &mesh);
    if (status < 0)
        goto fail;
    int64_t n = 0, components = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n);
    vebs_mesh_get_i64(mesh, VEBS_MESH_COMPONENT_COUNT, &components);
    cli_detection_options *d = &o.detection;
    const char *tau_d_source = "given";
    what = "tau_d";
    if (o.have_pick) {
        status = vebs_vedges_estimate_tau_d(mesh, o.pick[0], o.pick[1], &d->tau_d);
        tau_d_source = "1.25 x the picked pair";
    } else if (!d->have_tau_d) {
        status = vebs_vedges_estimate_tau_d_auto(mesh, &d->tau_d);
        tau_d_source = "automatic: max(bounding diagonal / 32, 4 x mean edge)";
    }
    if (status != VEBS_OK || (status = vebs_vedges_create(ctx, mesh, &ve)) != VEBS_OK)
        goto fail;
    if ((status = vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, d->tau_d)) != VEBS_OK)
        goto fail;
    what = "--tau-f";
    if ((status = vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, d->tau_f)) != VEBS_OK)
        goto fail;
    what = "--per-vertex";
    if ((status = vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, d->per_vertex)) != VEBS_OK)
        goto fail;
    what = "--cross-components";
    if ((status = vebs_vedges_set_i32(ve, VEBS_VE_CROSS_COMPONENTS, o.cross)) != VEBS_OK)
        goto fail;
    if (o.mask_text) {
        static uint32_t ranges[2 * MAX_RANGES];
        int count = cli_parse_ranges(o.mask_text, ranges, MAX_RANGES);
        if (count <= 0) {
            code = cli_usage_error("detect", "--mask needs vertex ranges like 0-14061,21451-24590, not '%s'",
                                   o.mask_text);
            goto done;
        }
        what = "--mask";
        if ((status = vebs_vedges_set_ranges(ve, ranges, (uint32_t)count)) != VEBS_OK)
            goto fail;
    }
    printf("%-22s %lld vertices, %lld connected components\n", "mesh", (long long)n, (long long)components);
    printf("%-22s %.6g (%s)\n", "tau_d", d->tau_d, tau_d_source);
    printf("%-22s tau_f %.6g, per vertex %d, cross components %d, mask %s\n", "parameters", d->tau_f, d->per_vertex,
           o.cross, o.mask_text ? o.mask_text : "none");
    double t0 = cli_now();
    what = "detection";
    if ((status = vebs_vedges_detect(ve)) != VEBS_OK)
        goto fail;
    double t1 = cli_now();
    int64_t detected = 0, count = 0, vertices = 0;
    vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &detected);
    printf("%-22s %lld edges in %.3f s\n", "detected", (long long)detected, t1 - t0);
    if (d->thin != 0) {
        what = "--thin";
        if ((status = vebs_vedges_thin(ve, d->thin)) != VEBS_OK)
            goto fail;
    }
    vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &count);
    vebs_vedges_get_i64(ve, VEBS_VE_VERTEX_COUNT, &vertices);
    if (d->thin != 0)
        printf("%-22s %lld edges at spacing %.6g\n", "thinned", (long long)count, d->thin);
    printf("%-22s %lld\n", "vertices on edges", (long long)vertices);
    if (o.parts_path && (code = print_parts(o.parts_path, ve, (uint32_t)n)) != 0)
        goto done;
    if (o.out_path) {
        what = o.out_path;
        if ((status = vebs_vedges_write(ve, o.out_path)) != VEBS_OK)
            goto fail;
        printf("%-22s %s\n", "edges written to", o.out_path);
    }
    if (o.lines_path) {
        pairs = malloc(2 * (size_t)count * sizeof *pairs + 1);
        what = "edges";
        if (pairs == NULL)
            status = VEBS_ERROR_OUT_OF_MEMORY;
        if (status != VEBS_OK || (status = vebs_vedges_copy_pairs(ve, pairs, (uint32_t)count)) != VEBS_OK)
            goto fail;
        if ((code = write_lines(o.lines_path, mesh, pairs, count)) != 0)
            goto done;
        printf("%-22s %s\n", "lines written to", o.lines_path);
    }
    code = 0;
    goto done;
fail:
    code = cli_fail("detect", what, status);
done:
    free(pairs);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(mesh);
    vebs_context_destroy(ctx);
    return code;
}

const cli_command cmd_detect = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description =
        "  finds the virtual edges of MESH: pairs of vertices closer than tau_d in space but farther than\n"
        "  tau_f times that apart along the surface (two layers of a thin region); each vertex keeps its\n"
        "  K nearest (default 3). See docs/virtual-edges.md.\n",
    .unknown = "unknown option %s (see vebs detect --help)",
    .extra = "one mesh only: '%s' is extra",
};
