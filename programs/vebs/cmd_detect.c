/* vebs detect MESH.obj: virtual-edge detection (and optional thinning), written as an edges file and,
 * to look at next to the mesh, as OBJ line elements. */
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_progress.h"
#include "vebs/vebs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_RANGES 1024

static void usage(FILE *f)
{
    fprintf(f,
            "usage: vebs detect MESH.obj -o EDGES.txt [--tau-d X | --pick A B] [--tau-f R] [--per-vertex K]\n"
            "                   [--thin R] [--mask RANGES] [--cross-components 0|1] [--lines OUT.obj]\n"
            "                   [--parts PARTS.txt] [--threads N]\n"
            "  finds the virtual edges of MESH: pairs of vertices closer than tau_d in space but farther than\n"
            "  tau_f times that apart along the surface (two layers of a thin region); each vertex keeps its\n"
            "  K nearest (default 3). See docs/virtual-edges.md.\n"
            "  --tau-d X          Euclidean threshold in mesh units (default: automatic, max(bounding\n"
            "                     diagonal / 32, 4 x mean edge length))\n"
            "  --pick A B         tau_d = 1.25 x the distance of vertices A and B (0-based), picked on\n"
            "                     either side of the thinnest region to protect\n"
            "  --tau-f R          geodesic / Euclidean ratio threshold, > 1 (default 2)\n"
            "  --thin R           thin to spacing R (mesh units; 0 = keep all, the default)\n"
            "  --mask RANGES      only vertices in the ranges may be endpoints, e.g. 0-14061,21451-24590\n"
            "  --cross-components 1 (default): pairs between connected components count; 0: they do not\n"
            "  -o, --out FILE     the edges: one 'a b' pair per line (0-based, anchor first), '#' header\n"
            "  --lines OUT.obj    the mesh's vertices with the edges as 'l' elements (Blender, MeshLab)\n"
            "  --parts PARTS.txt  print the edge counts by part pair (one integer label per vertex)\n"
            "  --threads N        worker threads (default 0: all cores)\n");
}

typedef struct {
    const char *mesh_path, *out_path, *lines_path, *parts_path, *mask_text;
    double tau_d, tau_f, thin;
    int32_t per_vertex, cross, threads, have_tau_d, have_pick;
    uint32_t pick[2];
} options;

static int parse_number(const char *option, const char *value, double *out)
{
    if (cli_parse_f64(value, out) != 0)
        return cli_usage_error("detect", "%s needs a number, not '%s'", option, value);
    return 0;
}

static int parse(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    o->tau_f = 2, o->per_vertex = 3, o->cross = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v;
        if (strcmp(a, "--pick") == 0) {
            int32_t x, y;
            if (i + 2 >= argc || cli_parse_i32(argv[i + 1], &x) != 0 || cli_parse_i32(argv[i + 2], &y) != 0 || x < 0 ||
                y < 0)
                return cli_usage_error("detect", "--pick needs two vertex indices A B (0-based)");
            o->pick[0] = (uint32_t)x, o->pick[1] = (uint32_t)y, o->have_pick = 1;
            i += 2;
            continue;
        }
        if (a[0] == '-' && strcmp(a, "-o") != 0 && (a[1] != '-' || a[2] == '\0'))
            return cli_usage_error("detect", "unknown option %s (see vebs detect --help)", a);
        if (a[0] != '-') {
            if (o->mesh_path)
                return cli_usage_error("detect", "one mesh only: '%s' is extra", a);
            o->mesh_path = a;
            continue;
        }
        if ((v = cli_arg_value(argc, argv, &i, "detect")) == NULL)
            return 2;
        int bad = 0;
        if (strcmp(a, "-o") == 0 || strcmp(a, "--out") == 0)
            o->out_path = v;
        else if (strcmp(a, "--lines") == 0)
            o->lines_path = v;
        else if (strcmp(a, "--parts") == 0)
            o->parts_path = v;
        else if (strcmp(a, "--mask") == 0)
            o->mask_text = v;
        else if (strcmp(a, "--tau-d") == 0)
            bad = parse_number(a, v, &o->tau_d), o->have_tau_d = 1;
        else if (strcmp(a, "--tau-f") == 0)
            bad = parse_number(a, v, &o->tau_f);
        else if (strcmp(a, "--thin") == 0)
            bad = parse_number(a, v, &o->thin);
        else if (strcmp(a, "--per-vertex") == 0)
            bad = cli_parse_i32(v, &o->per_vertex) != 0 ? cli_usage_error("detect", "--per-vertex needs a count") : 0;
        else if (strcmp(a, "--cross-components") == 0)
            bad = cli_parse_i32(v, &o->cross) != 0 || (o->cross != 0 && o->cross != 1)
                      ? cli_usage_error("detect", "--cross-components is 0 or 1, not '%s'", v)
                      : 0;
        else if (strcmp(a, "--threads") == 0)
            bad = cli_parse_i32(v, &o->threads) != 0 || o->threads < 0
                      ? cli_usage_error("detect", "--threads needs a count >= 0, not '%s'", v)
                      : 0;
        else
            return cli_usage_error("detect", "unknown option %s (see vebs detect --help)", a);
        if (bad)
            return bad;
    }
    if (o->mesh_path == NULL)
        return cli_usage_error("detect", "no mesh given (see vebs detect --help)");
    if (o->out_path == NULL && o->lines_path == NULL)
        return cli_usage_error("detect", "nothing to write: give -o EDGES.txt and/or --lines OUT.obj");
    if (o->have_tau_d && o->have_pick)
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

int cmd_detect(int argc, char **argv)
{
    if (argc >= 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
        usage(stdout);
        return 0;
    }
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
    const char *tau_d_source = "given";
    what = "tau_d";
    if (o.have_pick) {
        status = vebs_vedges_estimate_tau_d(mesh, o.pick[0], o.pick[1], &o.tau_d);
        tau_d_source = "1.25 x the picked pair";
    } else if (!o.have_tau_d) {
        status = vebs_vedges_estimate_tau_d_auto(mesh, &o.tau_d);
        tau_d_source = "automatic: max(bounding diagonal / 32, 4 x mean edge)";
    }
    if (status != VEBS_OK || (status = vebs_vedges_create(ctx, mesh, &ve)) != VEBS_OK)
        goto fail;
    if ((status = vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, o.tau_d)) != VEBS_OK)
        goto fail;
    what = "--tau-f";
    if ((status = vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, o.tau_f)) != VEBS_OK)
        goto fail;
    what = "--per-vertex";
    if ((status = vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, o.per_vertex)) != VEBS_OK)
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
    printf("%-22s %.6g (%s)\n", "tau_d", o.tau_d, tau_d_source);
    printf("%-22s tau_f %.6g, per vertex %d, cross components %d, mask %s\n", "parameters", o.tau_f, o.per_vertex,
           o.cross, o.mask_text ? o.mask_text : "none");
    double t0 = cli_now();
    what = "detection";
    if ((status = vebs_vedges_detect(ve)) != VEBS_OK)
        goto fail;
    double t1 = cli_now();
    int64_t detected = 0, count = 0, vertices = 0;
    vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &detected);
    printf("%-22s %lld edges in %.3f s\n", "detected", (long long)detected, t1 - t0);
    if (o.thin != 0) {
        what = "--thin";
        if ((status = vebs_vedges_thin(ve, o.thin)) != VEBS_OK)
            goto fail;
    }
    vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &count);
    vebs_vedges_get_i64(ve, VEBS_VE_VERTEX_COUNT, &vertices);
    if (o.thin != 0)
        printf("%-22s %lld edges at spacing %.6g\n", "thinned", (long long)count, o.thin);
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
