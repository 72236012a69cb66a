/* vebs check MESH.obj: self-intersections of a mesh, overall, new relative to a reference pose, and
 * between labelled parts. */
#include "cli_json.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_progress.h"
#include "cli_shared_options.h"
#include "commands.h"
#include "vebs/vebs.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

/* The table by part pair is printed for at most this many parts. */
#define MAX_TABLE_PARTS 256

typedef struct {
    const char *mesh_path, *reference_path, *parts_path, *report_path;
    int between;
    int32_t part[2], threads; /* --between P Q */
} options;

static const cli_option OPTIONS[] = {
    {.kind = CLI_OPERAND, .value = "MESH.obj", .flags = CLI_REQUIRED, .help = "the mesh",
     .offset = offsetof(options, mesh_path)},
    {.kind = CLI_TEXT, .name = "--reference", .value = "REF.obj",
     .help = "a pose of MESH (same topology): also count the pairs absent from it",
     .offset = offsetof(options, reference_path)},
    {.kind = CLI_TEXT, .name = "--parts", .value = "PARTS.txt",
     .help = "part labels, one integer per vertex and line ('#' comments): also count the pairs by part pair",
     .offset = offsetof(options, parts_path)},
    {.kind = CLI_I32_PAIR, .name = "--between", .value = "P Q",
     .help = "count the pairs of a triangle in part P and one in part Q (-1: any); needs --parts",
     .offset = offsetof(options, part), .given = CLI_GIVEN(options, between), .min = -1, .max = INT32_MAX,
     .invalid = "--between needs two part labels >= 0 (or -1 for any), not '%s %s'",
     .missing = "--between needs two part labels P Q"},
    {.kind = CLI_TEXT, .name = "--report", .value = "R.json",
     .help = "write the counts as JSON (\"total\", \"new\", \"between\", \"between_new\", \"by_part\")",
     .offset = offsetof(options, report_path)},
    CLI_THREADS_OPTION(options, threads),
};

static int parse(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    int code = cli_parse(&cmd_check, argc, argv, o);
    if (code != 0)
        return code;
    if (o->mesh_path == NULL)
        return cli_usage_error("check", "no mesh given (see vebs check --help)");
    if (o->between && o->parts_path == NULL)
        return cli_usage_error("check", "--between needs --parts PARTS.txt");
    return 0;
}

/* Reads `path` as a pose of `mesh`: same vertex count and triangle list. Returns an exit code. */
static int read_reference(const char *path, const vebs_mesh *mesh, vebs_mesh **out)
{
    int32_t status = vebs_obj_read(NULL, path, out);
    if (status < 0)
        return cli_fail("check", path, status);
    int64_t nv = 0, nt = 0, rv = 0, rt = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &nv);
    vebs_mesh_get_i64(mesh, VEBS_MESH_TRIANGLE_COUNT, &nt);
    vebs_mesh_get_i64(*out, VEBS_MESH_VERTEX_COUNT, &rv);
    vebs_mesh_get_i64(*out, VEBS_MESH_TRIANGLE_COUNT, &rt);
    int same = nv == rv && nt == rt;
    if (same) {
        uint32_t *a = malloc(3 * (size_t)nt * sizeof *a + 1), *b = malloc(3 * (size_t)nt * sizeof *b + 1);
        if (a == NULL || b == NULL) {
            free(a);
            free(b);
            fprintf(stderr, "vebs check: out of memory\n");
            return 1;
        }
        vebs_mesh_copy_triangles(mesh, a, (uint32_t)nt);
        vebs_mesh_copy_triangles(*out, b, (uint32_t)nt);
        same = memcmp(a, b, 3 * (size_t)nt * sizeof *a) == 0;
        free(a);
        free(b);
    }
    if (!same) {
        fprintf(stderr,
                "vebs check: %s: not a pose of the mesh: %lld vertices and %lld triangles (the mesh: %lld and "
                "%lld), or other triangles\n",
                path, (long long)rv, (long long)rt, (long long)nv, (long long)nt);
        return 1;
    }
    return 0;
}

/* Reads the label file, one per vertex. Returns an exit code. */
static int read_parts(const char *path, uint32_t vertices, int32_t **labels)
{
    uint32_t count = 0;
    int32_t status = vebs_labels_read(NULL, path, NULL, 0, &count);
    if (status < 0)
        return cli_fail("check", path, status);
    if (count != vertices) {
        fprintf(stderr, "vebs check: %s: %u labels, but the mesh has %u vertices (one label per vertex)\n", path,
                count, vertices);
        return 1;
    }
    *labels = malloc((size_t)count * sizeof **labels + 1);
    if (*labels == NULL) {
        fprintf(stderr, "vebs check: out of memory\n");
        return 1;
    }
    status = vebs_labels_read(NULL, path, *labels, count, &count);
    if (status < 0)
        return cli_fail("check", path, status);
    return 0;
}

typedef struct {
    uint64_t total, fresh, between, between_fresh;
    int32_t parts;         /* table size, 0 when not printed */
    uint64_t *table, *fresh_table;
} counts;

static int gather(vebs_intersector *isect, const options *o, int has_labels, counts *c)
{
    int32_t status;
    memset(c, 0, sizeof *c);
    if ((status = vebs_intersector_count(isect, -1, -1, 0, &c->total)) < 0 ||
        (o->reference_path && (status = vebs_intersector_count(isect, -1, -1, 1, &c->fresh)) < 0) ||
        (o->between && (status = vebs_intersector_count(isect, o->part[0], o->part[1], 0, &c->between)) < 0) ||
        (o->between && o->reference_path &&
         (status = vebs_intersector_count(isect, o->part[0], o->part[1], 1, &c->between_fresh)) < 0))
        return cli_fail("check", "counting pairs", status);
    if (!has_labels)
        return 0;
    int64_t parts = 0;
    vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_PART_COUNT, &parts);
    if (parts < 1 || parts > MAX_TABLE_PARTS)
        return 0;
    c->parts = (int32_t)parts;
    c->table = calloc((size_t)parts * (size_t)parts, sizeof *c->table);
    c->fresh_table = calloc((size_t)parts * (size_t)parts, sizeof *c->fresh_table);
    if (c->table == NULL || c->fresh_table == NULL) {
        fprintf(stderr, "vebs check: out of memory\n");
        return 1;
    }
    if ((status = vebs_intersector_count_by_part(isect, 0, (uint32_t)parts, c->table)) < 0 ||
        (o->reference_path &&
         (status = vebs_intersector_count_by_part(isect, 1, (uint32_t)parts, c->fresh_table)) < 0))
        return cli_fail("check", "counting pairs by part", status);
    return 0;
}

static void print_counts(const options *o, const counts *c, int64_t vertices, int64_t triangles, int has_labels)
{
    printf("%-34s %s (%lld vertices, %lld triangles)\n", "mesh", o->mesh_path, (long long)vertices,
           (long long)triangles);
    printf("%-34s %llu\n", "intersecting pairs", (unsigned long long)c->total);
    if (o->reference_path)
        printf("%-34s %llu (reference %s)\n", "new (absent from the reference)", (unsigned long long)c->fresh,
               o->reference_path);
    if (o->between) {
        char label[64];
        snprintf(label, sizeof label, "between parts %d and %d", o->part[0], o->part[1]);
        printf("%-34s %llu", label, (unsigned long long)c->between);
        if (o->reference_path)
            printf(" (new %llu)", (unsigned long long)c->between_fresh);
        printf("\n");
    }
    if (has_labels && c->parts == 0)
        printf("(more than %d parts: no table by part pair)\n", MAX_TABLE_PARTS);
    if (c->parts == 0)
        return;
    printf("by part pair (both triangles in a part):\n  %6s %6s %10s%s\n", "part", "part", "pairs",
           o->reference_path ? "        new" : "");
    uint64_t listed = 0;
    for (int32_t a = 0; a < c->parts; a++)
        for (int32_t b = a; b < c->parts; b++) {
            uint64_t n = c->table[(size_t)a * c->parts + b];
            if (n == 0)
                continue;
            listed += n;
            printf("  %6d %6d %10llu", a, b, (unsigned long long)n);
            if (o->reference_path)
                printf(" %10llu", (unsigned long long)c->fresh_table[(size_t)a * c->parts + b]);
            printf("\n");
        }
    printf("  %-24s %llu\n", "with a triangle in no part", (unsigned long long)(c->total - listed));
}

/* The report (docs/reports.md): part pairs as "part_pairs" entries, every count of intersecting
 * triangle pairs named intersecting_pairs, those absent from the reference new_intersecting_pairs. */
static int write_report(const options *o, const counts *c, const cli_part_names *names, int64_t vertices,
                        int64_t triangles, double seconds)
{
    cli_json j;
    if (cli_report_open(&j, "check", o->report_path) != 0)
        return 1;
    cli_json_object(&j, "inputs");
    cli_json_string(&j, "mesh", o->mesh_path);
    if (o->reference_path)
        cli_json_string(&j, "reference", o->reference_path);
    if (o->parts_path)
        cli_json_string(&j, "parts", o->parts_path);
    cli_json_end_object(&j);
    cli_json_object(&j, "options");
    cli_json_integer(&j, "threads", o->threads);
    cli_json_end_object(&j);
    cli_json_object(&j, "counts");
    cli_json_integer(&j, "vertices", vertices);
    cli_json_integer(&j, "triangles", triangles);
    cli_json_integer(&j, "intersecting_pairs", (int64_t)c->total);
    if (o->reference_path)
        cli_json_integer(&j, "new_intersecting_pairs", (int64_t)c->fresh);
    cli_json_end_object(&j);
    if (o->between) {
        cli_report_part_pair(&j, "between", o->part[0], o->part[1], names);
        cli_json_integer(&j, "intersecting_pairs", (int64_t)c->between);
        if (o->reference_path)
            cli_json_integer(&j, "new_intersecting_pairs", (int64_t)c->between_fresh);
        cli_json_end_object(&j);
    }
    if (c->parts > 0) {
        cli_json_array(&j, "part_pairs");
        for (int32_t a = 0; a < c->parts; a++)
            for (int32_t b = a; b < c->parts; b++) {
                uint64_t n = c->table[(size_t)a * c->parts + b];
                if (n == 0)
                    continue;
                cli_report_part_pair(&j, NULL, a, b, names);
                cli_json_integer(&j, "intersecting_pairs", (int64_t)n);
                if (o->reference_path)
                    cli_json_integer(&j, "new_intersecting_pairs", (int64_t)c->fresh_table[(size_t)a * c->parts + b]);
                cli_json_end_object(&j);
            }
        cli_json_end_array(&j);
    }
    cli_json_object(&j, "seconds");
    cli_json_number(&j, "total", seconds);
    cli_json_end_object(&j);
    return cli_report_close(&j, "check", o->report_path);
}

static int run_command(int argc, char **argv)
{
    options o;
    int code = parse(argc, argv, &o);
    if (code != 0)
        return code;
    double start = cli_now();
    vebs_context *ctx = NULL;
    vebs_mesh *mesh = NULL, *reference = NULL;
    vebs_intersector *isect = NULL;
    int32_t *labels = NULL;
    double *positions = NULL;
    counts c = {0};
    cli_part_names names = {0};
    int32_t status;
    int64_t vertices = 0, triangles = 0;
    if ((status = vebs_context_create(&ctx)) < 0 ||
        (status = vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, o.threads)) < 0) {
        code = cli_fail("check", "creating a context", status);
        goto done;
    }
    if ((status = vebs_obj_read(ctx, o.mesh_path, &mesh)) < 0) {
        code = cli_fail("check", o.mesh_path, status);
        goto done;
    }
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &vertices);
    vebs_mesh_get_i64(mesh, VEBS_MESH_TRIANGLE_COUNT, &triangles);
    if ((o.reference_path && (code = read_reference(o.reference_path, mesh, &reference)) != 0) ||
        (o.parts_path && ((code = read_parts(o.parts_path, (uint32_t)vertices, &labels)) != 0 ||
                          (code = cli_part_names_read("check", o.parts_path, &names)) != 0)))
        goto done;
    if ((status = vebs_intersector_create(ctx, mesh, &isect)) < 0) {
        code = cli_fail("check", o.mesh_path, status);
        goto done;
    }
    if (reference) {
        positions = malloc((size_t)vertices * 3 * sizeof *positions + 1);
        if (positions == NULL) {
            fprintf(stderr, "vebs check: out of memory\n");
            code = 1;
            goto done;
        }
        vebs_mesh_copy_positions(reference, positions, (uint32_t)vertices, 24, VEBS_TYPE_FLOAT64);
        if ((status = vebs_intersector_set_reference(isect, positions, (uint32_t)vertices, 24,
                                                     VEBS_TYPE_FLOAT64)) < 0) {
            code = cli_fail("check", o.reference_path, status);
            goto done;
        }
    }
    if (labels && (status = vebs_intersector_set_labels(isect, labels, (uint32_t)vertices)) < 0) {
        code = cli_fail("check", o.parts_path, status);
        goto done;
    }
    if ((code = gather(isect, &o, labels != NULL, &c)) != 0)
        goto done;
    print_counts(&o, &c, vertices, triangles, labels != NULL);
    if (o.report_path)
        code = write_report(&o, &c, &names, vertices, triangles, cli_now() - start);
done:
    cli_part_names_free(&names);
    free(c.table);
    free(c.fresh_table);
    free(positions);
    free(labels);
    vebs_intersector_destroy(isect);
    vebs_mesh_destroy(reference);
    vebs_mesh_destroy(mesh);
    vebs_context_destroy(ctx);
    return code;
}

const cli_command cmd_check = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description = "  counts the intersecting triangle pairs of MESH (closed triangles that share a point and\n"
                   "  no vertex index), those absent from REF (same topology), and with part labels the pairs\n"
                   "  by part pair.\n",
    .unknown = "unknown option %s (see vebs check --help)",
    .extra = "one mesh only: '%s' is extra",
};
