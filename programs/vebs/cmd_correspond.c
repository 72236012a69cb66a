/* vebs correspond --source S.obj --target T.obj --markers M.txt: the marker correspondence for a target
 * of another topology, written for inspection: the fitted source (the source deformed onto the target),
 * the triangle pairs, every target vertex's corresponding source point, and a JSON report. */
#include "cli_corr.h"
#include "cli_json.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_progress.h"
#include "cli_shared_options.h"
#include "commands.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *source_path, *target_path, *fit_path, *pairs_path, *points_path, *report_path;
    int32_t threads;
    cli_corr_options corr;
} options;

static const cli_option OPTIONS[] = {
    {.kind = CLI_TEXT, .name = "--source", .value = "S.obj", .flags = CLI_REQUIRED,
     .help = "the source mesh", .offset = offsetof(options, source_path)},
    {.kind = CLI_TEXT, .name = "--target", .value = "T.obj", .flags = CLI_REQUIRED,
     .help = "the target mesh, of another topology", .offset = offsetof(options, target_path)},
    CLI_CORR_INPUT_OPTIONS(options, corr, CLI_REQUIRED),
    {.kind = CLI_TEXT, .name = "--fit", .value = "FIT.obj",
     .help = "the fitted source: the source's polygons at the fitted positions",
     .offset = offsetof(options, fit_path)},
    {.kind = CLI_TEXT, .name = "--pairs", .value = "PAIRS.txt",
     .help = "one 'source_triangle target_triangle' pair per line (0-based; source -1: the identity "
             "deformation, for a target triangle nothing matched)",
     .offset = offsetof(options, pairs_path)},
    {.kind = CLI_TEXT, .name = "--points", .value = "POINTS.txt",
     .help = "per target vertex 'target_vertex s0 s1 s2 w0 w1 w2': its corresponding point on the source as "
             "three source vertices and barycentric weights (source vertices in the source file's numbering)",
     .offset = offsetof(options, points_path)},
    {.kind = CLI_TEXT, .name = "--report", .value = "REPORT.json", .help = "counts, timings and residuals as JSON",
     .offset = offsetof(options, report_path)},
    CLI_THREADS_OPTION(options, threads),
    {.kind = CLI_HEADING, .value = "fit options", .help = "fit options:"},
    CLI_CORR_FIT_OPTIONS(options, corr),
};

static int parse(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    cli_corr_defaults(&o->corr);
    int code = cli_parse(&cmd_correspond, argc, argv, o);
    if (code != 0)
        return code;
    if (!o->source_path || !o->target_path || !o->corr.markers_path)
        return cli_usage_error("correspond", "--source, --target and --markers are needed (see vebs correspond --help)");
    return 0;
}

static FILE *open_text(const char *path)
{
    FILE *f = fopen(path, "w");
    if (f == NULL)
        perror(path);
    return f;
}

static int close_text(FILE *f, const char *path)
{
    if (fclose(f) != 0) {
        perror(path);
        return 1;
    }
    return 0;
}

static int write_pairs(const char *path, const vebs_corr *corr)
{
    int64_t n = 0;
    vebs_corr_get_i64(corr, VEBS_CORR_PAIR_COUNT, &n);
    uint32_t *pairs = malloc(2 * (size_t)n * sizeof *pairs);
    FILE *f = pairs ? open_text(path) : NULL;
    if (f == NULL) {
        free(pairs);
        return 1;
    }
    vebs_corr_copy_pairs(corr, pairs, (uint32_t)n);
    fprintf(f, "# source_triangle target_triangle (0-based; -1: the identity deformation): %lld pairs\n", (long long)n);
    for (int64_t i = 0; i < n; i++) {
        if (pairs[2 * i] == 0xffffffffu)
            fprintf(f, "-1 %u\n", pairs[2 * i + 1]);
        else
            fprintf(f, "%u %u\n", pairs[2 * i], pairs[2 * i + 1]);
    }
    free(pairs);
    return close_text(f, path);
}

static int write_points(const char *path, const vebs_corr *corr, const cli_source *source, uint32_t target_n)
{
    uint32_t *vertices = malloc(3 * (size_t)target_n * sizeof *vertices);
    double *weights = malloc(3 * (size_t)target_n * sizeof *weights);
    FILE *f = vertices && weights ? open_text(path) : NULL;
    if (f == NULL) {
        free(vertices), free(weights);
        return 1;
    }
    vebs_corr_copy_vertex_points(corr, vertices, weights, target_n);
    fprintf(f, "# target_vertex s0 s1 s2 w0 w1 w2: the point sum_k w_k * source vertex s_k (0-based, source file "
               "numbering)\n");
    for (uint32_t v = 0; v < target_n; v++) {
        uint32_t s[3];
        for (int k = 0; k < 3; k++)
            s[k] = source->old_index ? source->old_index[vertices[3 * v + k]] : vertices[3 * v + k];
        fprintf(f, "%u %u %u %u %.17g %.17g %.17g\n", v, s[0], s[1], s[2], weights[3 * v], weights[3 * v + 1],
                weights[3 * v + 2]);
    }
    free(vertices), free(weights);
    return close_text(f, path);
}

static int write_report(const char *path, const options *o, const vebs_corr *corr, const cli_source *source,
                        const vebs_mesh *target, double load_seconds, double fit_seconds,
                        double total_seconds)
{
    cli_json j;
    if (cli_report_open(&j, "correspond", path) != 0)
        return 1;
    cli_json_object(&j, "inputs");
    cli_json_string(&j, "source", o->source_path);
    cli_json_string(&j, "target", o->target_path);
    cli_json_string(&j, "markers", o->corr.markers_path);
    if (o->corr.source_ranges)
        cli_json_string(&j, "source_vertex_ranges", o->corr.source_ranges);
    cli_json_end_object(&j);
    cli_json_object(&j, "options");
    cli_json_integer(&j, "threads", o->threads);
    cli_json_end_object(&j);
    int64_t v = 0;
    cli_json_object(&j, "counts");
    cli_json_integer(&j, "source_vertices", source->vertex_count);
    vebs_mesh_get_i64(source->mesh, VEBS_MESH_TRIANGLE_COUNT, &v);
    cli_json_integer(&j, "source_triangles", v);
    vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &v);
    cli_json_integer(&j, "target_vertices", v);
    vebs_mesh_get_i64(target, VEBS_MESH_TRIANGLE_COUNT, &v);
    cli_json_integer(&j, "target_triangles", v);
    static const struct {
        int32_t key;
        const char *name;
    } counts[] = {{VEBS_CORR_PAIR_COUNT, "pairs"},
                  {VEBS_CORR_IDENTITY_PAIR_COUNT, "identity_pairs"},
                  {VEBS_CORR_MATCHED_VERTEX_COUNT, "matched_vertices"},
                  {VEBS_CORR_STEP_COUNT, "solves"},
                  {VEBS_CORR_FACTORIZATION_COUNT, "factorizations"}},
      reals[] = {{VEBS_CORR_FIT_MEAN_DISTANCE, "fit_mean_distance"},
                 {VEBS_CORR_FIT_RMS_DISTANCE, "fit_rms_distance"},
                 {VEBS_CORR_FIT_MAX_DISTANCE, "fit_max_distance"},
                 {VEBS_CORR_TARGET_MEAN_DISTANCE, "target_mean_distance"},
                 {VEBS_CORR_TARGET_MAX_DISTANCE, "target_max_distance"},
                 {VEBS_CORR_CENTROID_THRESHOLD, "centroid_threshold"}};
    for (size_t k = 0; k < sizeof counts / sizeof counts[0]; k++) {
        vebs_corr_get_i64(corr, counts[k].key, &v);
        cli_json_integer(&j, counts[k].name, v);
    }
    cli_json_end_object(&j);
    cli_json_object(&j, "residuals");
    for (size_t k = 0; k < sizeof reals / sizeof reals[0]; k++) {
        double x = 0;
        vebs_corr_get_f64(corr, reals[k].key, &x);
        cli_json_number(&j, reals[k].name, x);
    }
    cli_json_end_object(&j);
    cli_json_object(&j, "seconds");
    cli_json_number(&j, "load", load_seconds);
    cli_json_number(&j, "correspond", fit_seconds);
    cli_json_number(&j, "total", total_seconds);
    cli_json_end_object(&j);
    return cli_report_close(&j, "correspond", path);
}

static int run_command(int argc, char **argv)
{
    options o;
    int code = parse(argc, argv, &o);
    if (code != 0)
        return code;
    vebs_context *ctx = NULL;
    vebs_mesh *source = NULL, *target = NULL;
    vebs_corr *corr = NULL;
    cli_source cut;
    memset(&cut, 0, sizeof cut);
    double t0 = cli_now();
    int32_t status = vebs_context_create(&ctx);
    if (status == VEBS_OK)
        status = vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, o.threads);
    if (status < 0)
        return cli_fail("correspond", "context", status);
    if ((status = vebs_obj_read(ctx, o.source_path, &source)) < 0)
        code = cli_fail("correspond", o.source_path, status);
    else if ((status = vebs_obj_read(ctx, o.target_path, &target)) < 0)
        code = cli_fail("correspond", o.target_path, status);
    else
        code = cli_corr_cut("correspond", source, &o.corr, &cut);
    double t1 = cli_now();
    if (code == 0)
        code = cli_corr_build("correspond", ctx, &cut, target, &o.corr, &corr);
    double t2 = cli_now();
    if (code == 0) {
        int64_t pairs = 0, identity = 0, matched = 0, mt = 0, nt = 0;
        double mean = 0, rms = 0, max = 0, tmean = 0, tmax = 0;
        vebs_corr_get_i64(corr, VEBS_CORR_PAIR_COUNT, &pairs);
        vebs_corr_get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT, &identity);
        vebs_corr_get_i64(corr, VEBS_CORR_MATCHED_VERTEX_COUNT, &matched);
        vebs_corr_get_f64(corr, VEBS_CORR_FIT_MEAN_DISTANCE, &mean);
        vebs_corr_get_f64(corr, VEBS_CORR_FIT_RMS_DISTANCE, &rms);
        vebs_corr_get_f64(corr, VEBS_CORR_FIT_MAX_DISTANCE, &max);
        vebs_corr_get_f64(corr, VEBS_CORR_TARGET_MEAN_DISTANCE, &tmean);
        vebs_corr_get_f64(corr, VEBS_CORR_TARGET_MAX_DISTANCE, &tmax);
        vebs_mesh_get_i64(target, VEBS_MESH_TRIANGLE_COUNT, &mt);
        vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &nt);
        printf("correspondence        %.3f s (load %.3f s)\n", t2 - t1, t1 - t0);
        printf("fit to target         mean %.6g, rms %.6g, max %.6g (mesh units); %lld of %u vertices matched\n",
               mean, rms, max, (long long)matched, cut.vertex_count);
        printf("target to fit         mean %.6g, max %.6g\n", tmean, tmax);
        printf("pairs                 %lld; target triangles matched by nothing (identity): %lld of %lld\n",
               (long long)pairs, (long long)identity, (long long)mt);
        if (o.fit_path) {
            vebs_mesh *fitted = NULL;
            status = vebs_corr_fitted_source(corr, &fitted);
            if (status == VEBS_OK)
                status = vebs_obj_write(fitted, o.fit_path, 0);
            vebs_mesh_destroy(fitted);
            if (status < 0)
                code = cli_fail("correspond", o.fit_path, status);
        }
        if (code == 0 && o.pairs_path)
            code = write_pairs(o.pairs_path, corr);
        if (code == 0 && o.points_path)
            code = write_points(o.points_path, corr, &cut, (uint32_t)nt);
        if (code == 0 && o.report_path)
            code = write_report(o.report_path, &o, corr, &cut, target, t1 - t0, t2 - t1, cli_now() - t0);
    }
    vebs_corr_destroy(corr);
    cli_source_free(&cut);
    vebs_mesh_destroy(source);
    vebs_mesh_destroy(target);
    vebs_context_destroy(ctx);
    return code;
}

const cli_command cmd_correspond = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description =
        "  deforms the source onto the target with the markers held (Sumner and Popovic 2004, section 5),\n"
        "  pairs the triangles of the fit with the target's, and prints the fit's residuals.\n",
    .unknown = "unknown argument %s (see vebs correspond --help)",
};
