/*
 * vebs demo [--out DIR] [--threads N]: the library's main job on its embedded head, with no files.
 * Builds the template expressions and the thin-cheeked target, detects virtual edges on the target
 * (tau_d from vebs_vedges_estimate_tau_d_auto, the other thresholds at their defaults), transfers every
 * expression plainly and with virtual edges (default CLOSING_RELATIVE mode, alpha 1), and measures
 * each result: skin-against-mouth-socket intersecting triangle pairs that the target's rest pose does
 * not have, and the mouth opening (distance of the lips' midpoints). Prints a table, writes every
 * mesh as OBJ under DIR and a JSON report.
 */
#include "cli_files.h"
#include "cli_json.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_shared_options.h"
#include "cli_progress.h"
#include "commands.h"
#include "vebs/vebs.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define DEMO_PARTS 4 /* skin, head and neck, mouth socket, eye sockets */

typedef struct {
    char name[32];
    uint64_t source_pairs, plain_pairs, ve_pairs, source_eye_pairs, plain_eye_pairs, ve_eye_pairs;
    double source_opening, plain_opening, ve_opening;
    double plain_seconds, ve_seconds;
    double deviation[3]; /* max, mean, rms of VE against plain */
} shape_row;

typedef struct {
    vebs_context *ctx;
    vebs_mesh *source_rest, *target;
    vebs_vedges *ve;
    vebs_corr *corr;
    vebs_solver *plain, *constrained;
    vebs_intersector *source_isect, *target_isect;
    int32_t *labels;
    double *source, *plain_out, *ve_out;
    shape_row *rows;
} demo_state;

static void demo_free(demo_state *s)
{
    vebs_intersector_destroy(s->source_isect);
    vebs_intersector_destroy(s->target_isect);
    vebs_solver_destroy(s->plain);
    vebs_solver_destroy(s->constrained);
    vebs_corr_destroy(s->corr);
    vebs_vedges_destroy(s->ve);
    vebs_mesh_destroy(s->source_rest);
    vebs_mesh_destroy(s->target);
    vebs_context_destroy(s->ctx);
    free(s->labels);
    free(s->source);
    free(s->plain_out);
    free(s->ve_out);
    free(s->rows);
}

typedef struct {
    const char *out_dir;
    int32_t threads;
} options;

static const cli_option OPTIONS[] = {
    {.kind = CLI_TEXT, .name = "--out", .value = "DIR", .help = "the folder written (default ./vebs-demo)",
     .offset = offsetof(options, out_dir)},
    CLI_THREADS_OPTION(options, threads),
};

/* Writes positions on the target's topology as DIR/sub/name.obj (shortest round-trip digits). */
static int write_obj(const vebs_mesh *like, const double *positions, uint32_t n, const char *dir,
                     const char *sub, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s%s%s.obj", dir, sub, sub[0] ? "/" : "", name);
    vebs_mesh *m = NULL;
    int32_t status = vebs_mesh_with_positions(like, positions, n, 24, VEBS_TYPE_FLOAT64, &m);
    if (status >= 0)
        status = vebs_obj_write(m, path, 0);
    vebs_mesh_destroy(m);
    return status < 0 ? cli_fail("demo", path, status) : 0;
}

static double lip_distance(const double *p, uint32_t a, uint32_t b)
{
    double d[3] = {p[3 * a] - p[3 * b], p[3 * a + 1] - p[3 * b + 1], p[3 * a + 2] - p[3 * b + 2]};
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* New skin-against-mouth-socket and skin-against-eye-socket pairs of a pose. */
static int32_t count_pairs(vebs_intersector *is, const double *p, uint32_t n, uint64_t *mouth, uint64_t *eyes)
{
    int32_t status = vebs_intersector_update(is, p, n, 24, VEBS_TYPE_FLOAT64);
    if (status >= 0)
        status = vebs_intersector_count(is, 0, 2, 1, mouth);
    if (status >= 0)
        status = vebs_intersector_count(is, 0, 3, 1, eyes);
    return status;
}

/* The demo head's parts (vebs_demo_labels), named as the summaries look for them. */
static char *demo_part_names[DEMO_PARTS] = {"skin", "head_and_neck", "mouth_socket", "eye_socket"};
static const cli_part_names DEMO_PART_NAMES = {.count = DEMO_PARTS, .names = demo_part_names};

/* The report (docs/reports.md): per shape, the skin against mouth socket (parts 0, 2) and skin
 * against eye sockets (0, 3) pairs absent from the rest pose, of the source shape, plain transfer and
 * the result with virtual edges. */
static int write_report(const char *path, const demo_state *s, int32_t shapes, uint32_t n, int64_t triangles,
                        int64_t edges, const double *params, const double *times, int32_t threads)
{
    cli_json j;
    if (cli_report_open(&j, "demo", path) != 0)
        return 1;
    cli_json_object(&j, "counts");
    cli_json_integer(&j, "vertices", n);
    cli_json_integer(&j, "triangles", triangles);
    cli_json_integer(&j, "shapes", shapes);
    cli_json_integer(&j, "virtual_edges", edges);
    cli_json_end_object(&j);
    cli_json_object(&j, "options");
    cli_json_number(&j, "tau_d", params[0]);
    cli_json_number(&j, "tau_f", params[1]);
    cli_json_integer(&j, "per_vertex", (int64_t)params[2]);
    cli_json_number(&j, "alpha", params[3]);
    cli_json_number(&j, "eps", params[4]);
    cli_json_string(&j, "ve_mode", "closing-relative"); /* as vebs transfer --ve-mode names it */
    cli_json_number(&j, "thin", 0);                       /* every detected edge kept */
    cli_json_integer(&j, "threads", threads);
    cli_json_end_object(&j);
    cli_json_object(&j, "seconds");
    cli_json_number(&j, "build", times[0]);
    cli_json_number(&j, "detect", times[1]);
    cli_json_number(&j, "assemble_plain", times[2]);
    cli_json_number(&j, "assemble_ve", times[3]);
    cli_json_number(&j, "solve_plain", times[4]);
    cli_json_number(&j, "solve_ve", times[5]);
    cli_json_number(&j, "measure", times[6]);
    cli_json_number(&j, "total", times[7]);
    cli_json_end_object(&j);
    cli_json_array(&j, "shapes");
    for (int32_t k = 0; k < shapes; k++) {
        const shape_row *r = &s->rows[k];
        cli_json_object(&j, NULL);
        cli_json_string(&j, "name", r->name);
        cli_json_array(&j, "part_pairs");
        cli_report_part_pair(&j, NULL, 0, 2, &DEMO_PART_NAMES);
        cli_json_integer(&j, "source_new_intersecting_pairs", (int64_t)r->source_pairs);
        cli_json_integer(&j, "plain_new_intersecting_pairs", (int64_t)r->plain_pairs);
        cli_json_integer(&j, "new_intersecting_pairs", (int64_t)r->ve_pairs);
        cli_json_end_object(&j);
        cli_report_part_pair(&j, NULL, 0, 3, &DEMO_PART_NAMES);
        cli_json_integer(&j, "source_new_intersecting_pairs", (int64_t)r->source_eye_pairs);
        cli_json_integer(&j, "plain_new_intersecting_pairs", (int64_t)r->plain_eye_pairs);
        cli_json_integer(&j, "new_intersecting_pairs", (int64_t)r->ve_eye_pairs);
        cli_json_end_object(&j);
        cli_json_end_array(&j);
        cli_json_object(&j, "lip_opening");
        cli_json_number(&j, "source", r->source_opening);
        cli_json_number(&j, "plain", r->plain_opening);
        cli_json_number(&j, "ve", r->ve_opening);
        cli_json_number(&j, "ve_over_plain", r->ve_opening / r->plain_opening);
        cli_json_end_object(&j);
        cli_json_object(&j, "ve_deviation_from_plain");
        cli_json_number(&j, "max", r->deviation[0]);
        cli_json_number(&j, "mean", r->deviation[1]);
        cli_json_number(&j, "rms", r->deviation[2]);
        cli_json_end_object(&j);
        cli_json_object(&j, "seconds");
        cli_json_number(&j, "solve_plain", r->plain_seconds);
        cli_json_number(&j, "solve_ve", r->ve_seconds);
        cli_json_end_object(&j);
        cli_json_end_object(&j);
    }
    cli_json_end_array(&j);
    return cli_report_close(&j, "demo", path);
}

static int run(demo_state *s, const char *out_dir, int32_t threads)
{
    double t_start = cli_now(), times[8] = {0};
    int32_t status, shapes = 0;
    if ((status = vebs_context_create(&s->ctx)) < 0)
        return cli_fail("demo", "context", status);
    if ((status = vebs_context_set_i32(s->ctx, VEBS_CONTEXT_THREADS, threads)) < 0)
        return cli_fail("demo", "--threads", status);
    uint32_t n = 0, lip_upper = 0, lip_lower = 0;
    vebs_demo_shape_count(&shapes);
    if ((status = vebs_demo_template(s->ctx, -1, &s->source_rest)) < 0 ||
        (status = vebs_demo_target(s->ctx, &s->target)) < 0 || (status = vebs_demo_labels(NULL, 0, &n)) < 0 ||
        (status = vebs_demo_lip_pair(&lip_upper, &lip_lower)) < 0)
        return cli_fail("demo", "building the demo head", status);
    s->labels = malloc(n * sizeof *s->labels);
    s->source = malloc((size_t)shapes * n * 3 * sizeof(double));
    s->plain_out = malloc((size_t)shapes * n * 3 * sizeof(double));
    s->ve_out = malloc((size_t)shapes * n * 3 * sizeof(double));
    s->rows = calloc((size_t)shapes, sizeof *s->rows);
    if (!s->labels || !s->source || !s->plain_out || !s->ve_out || !s->rows) {
        fprintf(stderr, "vebs demo: out of memory\n");
        return 1;
    }
    if ((status = vebs_demo_labels(s->labels, n, &n)) < 0)
        return cli_fail("demo", "labels", status);
    for (int32_t k = 0; k < shapes; k++) {
        vebs_mesh *m = NULL;
        vebs_demo_shape_name(k, s->rows[k].name, sizeof s->rows[k].name);
        status = vebs_demo_template(s->ctx, k, &m);
        if (status >= 0)
            status = vebs_mesh_copy_positions(m, s->source + (size_t)k * n * 3, n, 24, VEBS_TYPE_FLOAT64);
        vebs_mesh_destroy(m);
        if (status < 0)
            return cli_fail("demo", s->rows[k].name, status);
    }
    times[0] = cli_now() - t_start;

    /* detection on the target rest */
    double params[5] = {0, 0, 0, 0, 0}, t = cli_now();
    int32_t per_vertex = 0;
    if ((status = vebs_vedges_create(s->ctx, s->target, &s->ve)) < 0 ||
        (status = vebs_vedges_estimate_tau_d_auto(s->target, &params[0])) < 0 ||
        (status = vebs_vedges_set_f64(s->ve, VEBS_VE_TAU_D, params[0])) < 0 || (status = vebs_vedges_detect(s->ve)) < 0)
        return cli_fail("demo", "virtual-edge detection", status);
    times[1] = cli_now() - t;
    int64_t edges = 0, triangles = 0;
    vebs_vedges_get_i64(s->ve, VEBS_VE_EDGE_COUNT, &edges);
    vebs_vedges_get_f64(s->ve, VEBS_VE_TAU_F, &params[1]);
    vebs_vedges_get_i32(s->ve, VEBS_VE_PER_VERTEX, &per_vertex);
    params[2] = per_vertex;
    vebs_mesh_get_i64(s->target, VEBS_MESH_TRIANGLE_COUNT, &triangles);
    uint64_t by_label[DEMO_PARTS * DEMO_PARTS] = {0};
    vebs_vedges_count_by_label(s->ve, s->labels, n, DEMO_PARTS, by_label);

    /* two solvers on one correspondence: plain, and with the virtual edges */
    if ((status = vebs_corr_identity(s->ctx, s->source_rest, s->target, &s->corr)) < 0 ||
        (status = vebs_solver_create(s->ctx, s->source_rest, s->target, s->corr, &s->plain)) < 0 ||
        (status = vebs_solver_create(s->ctx, s->source_rest, s->target, s->corr, &s->constrained)) < 0 ||
        (status = vebs_solver_set_vedges(s->constrained, s->ve)) < 0)
        return cli_fail("demo", "solver", status);
    vebs_solver_get_f64(s->constrained, VEBS_SOLVER_ALPHA, &params[3]);
    vebs_solver_get_f64(s->constrained, VEBS_SOLVER_EPS, &params[4]);
    t = cli_now();
    if ((status = vebs_solver_assemble(s->plain)) < 0)
        return cli_fail("demo", "assembling the plain transfer", status);
    times[2] = cli_now() - t, t = cli_now();
    if ((status = vebs_solver_assemble(s->constrained)) < 0)
        return cli_fail("demo", "assembling the transfer with virtual edges", status);
    times[3] = cli_now() - t;
    for (int32_t k = 0; k < shapes; k++) {
        size_t at = (size_t)k * n * 3;
        shape_row *r = &s->rows[k];
        t = cli_now();
        status = vebs_solver_solve(s->plain, s->source + at, n, 24, VEBS_TYPE_FLOAT64, NULL, s->plain_out + at, n,
                                   24, VEBS_TYPE_FLOAT64);
        r->plain_seconds = cli_now() - t, t = cli_now();
        if (status >= 0)
            status = vebs_solver_solve(s->constrained, s->source + at, n, 24, VEBS_TYPE_FLOAT64, NULL,
                                       s->ve_out + at, n, 24, VEBS_TYPE_FLOAT64);
        r->ve_seconds = cli_now() - t;
        if (status < 0)
            return cli_fail("demo", r->name, status);
        times[4] += r->plain_seconds, times[5] += r->ve_seconds;
    }

    /* measures: pairs new against each rest pose, openings, deviation of VE from plain */
    t = cli_now();
    if ((status = vebs_intersector_create(s->ctx, s->source_rest, &s->source_isect)) < 0 ||
        (status = vebs_intersector_set_labels(s->source_isect, s->labels, n)) < 0 ||
        (status = vebs_intersector_create(s->ctx, s->target, &s->target_isect)) < 0 ||
        (status = vebs_intersector_set_labels(s->target_isect, s->labels, n)) < 0)
        return cli_fail("demo", "intersector", status);
    for (int32_t k = 0; k < shapes; k++) {
        size_t at = (size_t)k * n * 3;
        shape_row *r = &s->rows[k];
        if ((status = count_pairs(s->source_isect, s->source + at, n, &r->source_pairs, &r->source_eye_pairs)) < 0 ||
            (status = count_pairs(s->target_isect, s->plain_out + at, n, &r->plain_pairs, &r->plain_eye_pairs)) < 0 ||
            (status = count_pairs(s->target_isect, s->ve_out + at, n, &r->ve_pairs, &r->ve_eye_pairs)) < 0 ||
            (status = vebs_measure_deviation(s->ctx, s->ve_out + at, s->plain_out + at, n, 24, VEBS_TYPE_FLOAT64,
                                             NULL, 0, r->deviation)) < 0)
            return cli_fail("demo", r->name, status);
        r->source_opening = lip_distance(s->source + at, lip_upper, lip_lower);
        r->plain_opening = lip_distance(s->plain_out + at, lip_upper, lip_lower);
        r->ve_opening = lip_distance(s->ve_out + at, lip_upper, lip_lower);
    }
    times[6] = cli_now() - t;

    printf("libvebs demo: %u vertices, %lld triangles, %d template expressions; target lining at 27%% depth\n", n,
           (long long)triangles, shapes);
    printf("virtual edges: %lld (tau_d %.3g cm estimated, tau_f %.3g, k %d): %llu skin-mouth socket, %llu "
           "skin-eye socket, %llu skin-skin; detection %.1f ms\n",
           (long long)edges, params[0], params[1], per_vertex, (unsigned long long)by_label[0 * DEMO_PARTS + 2],
           (unsigned long long)by_label[0 * DEMO_PARTS + 3], (unsigned long long)by_label[0], 1e3 * times[1]);
    printf("assemble + factorize: plain %.1f ms, with virtual edges %.1f ms\n\n", 1e3 * times[2], 1e3 * times[3]);
    printf("%-12s | %-21s | %-29s | %-15s\n", "", "new skin-socket pairs", "lip opening (cm)", "solve (ms)");
    printf("%-12s | %6s %6s %7s | %6s %6s %6s %8s | %7s %7s\n", "shape", "source", "plain", "with VE", "source",
           "plain", "VE", "VE/plain", "plain", "VE");
    uint64_t plain_total = 0, ve_total = 0, plain_eyes = 0, ve_eyes = 0;
    for (int32_t k = 0; k < shapes; k++) {
        const shape_row *r = &s->rows[k];
        printf("%-12s | %6llu %6llu %7llu | %6.3f %6.3f %6.3f %8.3f | %7.2f %7.2f\n", r->name,
               (unsigned long long)r->source_pairs, (unsigned long long)r->plain_pairs, (unsigned long long)r->ve_pairs,
               r->source_opening, r->plain_opening, r->ve_opening, r->ve_opening / r->plain_opening,
               1e3 * r->plain_seconds, 1e3 * r->ve_seconds);
        plain_total += r->plain_pairs, ve_total += r->ve_pairs;
        plain_eyes += r->plain_eye_pairs, ve_eyes += r->ve_eye_pairs;
    }
    printf("\nnew intersecting pairs summed over the shapes: skin against mouth socket plain %llu, with virtual "
           "edges %llu; skin against eye sockets plain %llu, with virtual edges %llu\n",
           (unsigned long long)plain_total, (unsigned long long)ve_total, (unsigned long long)plain_eyes,
           (unsigned long long)ve_eyes);

    /* outputs */
    static const char *const subdirs[] = {"", "template", "plain", "ve"};
    for (size_t d = 0; d < sizeof subdirs / sizeof subdirs[0]; d++) {
        char path[4096];
        snprintf(path, sizeof path, "%s%s%s", out_dir, subdirs[d][0] ? "/" : "", subdirs[d]);
        if (cli_make_dir(path) != 0) {
            fprintf(stderr, "vebs demo: cannot create folder %s\n", path);
            return 1;
        }
    }
    double *rest = malloc((size_t)n * 3 * sizeof *rest);
    if (rest == NULL) {
        fprintf(stderr, "vebs demo: out of memory\n");
        return 1;
    }
    vebs_mesh_copy_positions(s->source_rest, rest, n, 24, VEBS_TYPE_FLOAT64);
    int failed = write_obj(s->target, rest, n, out_dir, "template", "neutral");
    vebs_mesh_copy_positions(s->target, rest, n, 24, VEBS_TYPE_FLOAT64);
    failed = failed || write_obj(s->target, rest, n, out_dir, "", "target");
    free(rest);
    for (int32_t k = 0; k < shapes && !failed; k++) {
        size_t at = (size_t)k * n * 3;
        failed = write_obj(s->target, s->source + at, n, out_dir, "template", s->rows[k].name) ||
                 write_obj(s->target, s->plain_out + at, n, out_dir, "plain", s->rows[k].name) ||
                 write_obj(s->target, s->ve_out + at, n, out_dir, "ve", s->rows[k].name);
    }
    if (failed)
        return 1;
    char path[4096];
    snprintf(path, sizeof path, "%s/vedges.txt", out_dir);
    if ((status = vebs_vedges_write(s->ve, path)) < 0)
        return cli_fail("demo", path, status);
    snprintf(path, sizeof path, "%s/labels.txt", out_dir);
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "vebs demo: cannot write %s\n", path);
        return 1;
    }
    fprintf(f, "# part of each vertex: 0 skin, 1 head and neck, 2 mouth socket, 3 eye sockets\n");
    for (uint32_t k = 0; k < DEMO_PART_NAMES.count; k++)
        fprintf(f, "# part %u %s\n", k, DEMO_PART_NAMES.names[k]);
    for (uint32_t v = 0; v < n; v++)
        fprintf(f, "%d\n", s->labels[v]);
    if (fclose(f) != 0) {
        fprintf(stderr, "vebs demo: cannot write %s\n", path);
        return 1;
    }
    snprintf(path, sizeof path, "%s/report.json", out_dir);
    times[7] = cli_now() - t_start;
    if (write_report(path, s, shapes, n, triangles, edges, params, times, threads) != 0)
        return 1;
    printf("wrote %s/: template/, plain/, ve/ (%d OBJ each), target.obj, vedges.txt, labels.txt, report.json\n",
           out_dir, shapes);
    return 0;
}

static int run_command(int argc, char **argv)
{
    options o = {.out_dir = "vebs-demo", .threads = 0};
    int code = cli_parse(&cmd_demo, argc, argv, &o);
    if (code != 0)
        return code;
    demo_state s;
    memset(&s, 0, sizeof s);
    code = run(&s, o.out_dir, o.threads);
    demo_free(&s);
    return code;
}

const cli_command cmd_demo = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description = "  runs detection and transfer, plain and with virtual edges, on the embedded demo head\n"
                   "  (a template with a mouth cavity, eye pockets and expressions, and a thin-cheeked target);\n"
                   "  prints a table and writes DIR (default ./vebs-demo): template/, plain/, ve/ (one OBJ per\n"
                   "  shape), target.obj, vedges.txt, labels.txt and report.json\n",
    .unknown = "unknown option '%s'",
    .usage_after_unknown = 1,
};
