/*
 * vebs rig: example-based facial rigging with virtual edges (docs/rig.md). Reads the template's neutral
 * and blendshapes, the target neutral, the target's example poses and a CSV of initial weights, refines
 * the transferred blendshapes so that they reproduce the examples (vebs_rig_run), and writes
 * OUT/<shape>.obj (written like the target OBJ) and OUT/weights.csv (the fitted weights, in the input's
 * format). The transfer options apply to the solver that starts and rebuilds the shapes; virtual edges
 * are on by default.
 */
#include "cli_files.h"
#include "cli_json.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_transfer.h"
#include "cli_weights.h"
#include "commands.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define COMMAND "rig"
/* Significant digits of written coordinates, as vebs transfer writes them. */
#define OBJ_DIGITS 9

/* The rig's real parameters, given on the command line by key: its name in VEBS_RIG_<id>, the option,
 * its value and report key, and its help (NULL: said on the next one's line). */
#define RIG_PARAMETERS(X)                                                                                \
    X(TOLERANCE, "--tolerance", "T", "tolerance",                                                        \
      "stop after a round whose change is below T (default 0: every round)")                             \
    X(BETA_START, "--beta-start", "B", "beta_start", NULL)                                               \
    X(BETA_END, "--beta-end", "B", "beta_end", "prior weight of the blendshape step (default 0.5 -> 0.002)") \
    X(ETA_START, "--eta-start", "E", "eta_start", NULL)                                                  \
    X(ETA_END, "--eta-end", "E", "eta_end",                                                              \
      "prior weight of the weight step (default 10 -> 1); both geometric over the rounds, linear when a " \
      "start or end is 0")                                                                               \
    X(KAPPA, "--kappa", "K", "kappa", NULL)                                                              \
    X(THETA, "--theta", "T", "theta", "the prior's stiffness c = ((1 + d) / (K + d))^T (default 0.1, 2)")      \
    X(VE_FLOOR, "--ve-floor", "F", "ve_floor",                                                           \
      "with --ve-targets examples: a virtual edge keeps at least F of the gap its template keeps, "       \
      "relative to the rest (default 0.5)")

enum {
#define RIG_INDEX(id, option, letter, report, text) RIG_##id,
    RIG_PARAMETERS(RIG_INDEX)
#undef RIG_INDEX
    RIG_OPTION_COUNT
};

static const struct {
    const char *name, *report_key;
    int32_t key;
} RIG_OPTIONS[] = {
#define RIG_KEY(id, option, letter, report, text) {option, report, VEBS_RIG_##id},
    RIG_PARAMETERS(RIG_KEY)
#undef RIG_KEY
};

typedef struct {
    const char *source_rest, *source_dir, *target, *examples, *weights, *out, *report;
    cli_transfer_options transfer;
    int32_t rounds, weight_norm, ve_targets, weight_fit;
    int have_rounds, have_weight_norm, have_ve_targets, have_weight_fit;
    double values[RIG_OPTION_COUNT];
    int given[RIG_OPTION_COUNT];
} options;

static const cli_choice WEIGHT_NORMS[] = {{"edges", VEBS_RIG_NORM_EDGES}, {"vertices", VEBS_RIG_NORM_VERTICES}, {NULL, 0}};
static const cli_choice VE_TARGETS[] = {{"template", VEBS_RIG_VE_TEMPLATE}, {"examples", VEBS_RIG_VE_EXAMPLES}, {NULL, 0}};
static const cli_choice WEIGHT_FITS[] = {{"anchored", VEBS_RIG_FIT_ANCHORED}, {"free", VEBS_RIG_FIT_FREE}, {NULL, 0}};

static const cli_option OPTIONS[] = {
    {.kind = CLI_TEXT, .name = "--source-rest", .value = "A0.obj", .flags = CLI_REQUIRED,
     .help = "the template's neutral", .offset = offsetof(options, source_rest)},
    {.kind = CLI_TEXT, .name = "--source-dir", .value = "DIR", .flags = CLI_REQUIRED,
     .help = "the template's blendshapes: every *.obj in DIR except A0 (by name)",
     .offset = offsetof(options, source_dir)},
    {.kind = CLI_TEXT, .name = "--target", .value = "B0.obj", .flags = CLI_REQUIRED,
     .help = "the target's neutral", .offset = offsetof(options, target)},
    {.kind = CLI_TEXT, .name = "--examples", .value = "EXDIR", .flags = CLI_REQUIRED,
     .help = "the example poses: every *.obj in EXDIR (B0's topology)", .offset = offsetof(options, examples)},
    {.kind = CLI_TEXT, .name = "--weights", .value = "W.csv", .flags = CLI_REQUIRED,
     .help = "initial weights: first line example,<shape>,<shape>,... (shape = template file name without "
             ".obj), then <example>,<w>,... (example = file name without .obj); absent rows or columns mean 0; "
             "values in [0, 1]",
     .offset = offsetof(options, weights)},
    {.kind = CLI_TEXT, .name = "--out", .value = "OUT", .flags = CLI_REQUIRED,
     .help = "the results: OUT/<shape>.obj and OUT/weights.csv", .offset = offsetof(options, out)},
    {.kind = CLI_TEXT, .name = "--report", .value = "R.json",
     .help = "counts, options, timings, per-shape and per-example figures", .offset = offsetof(options, report)},
    {.kind = CLI_HEADING, .value = "rig options", .help = "rig options (the defaults are the library's):"},
    {.kind = CLI_I32, .name = "--rounds", .value = "N", .help = "rounds of the alternation (default 10)",
     .offset = offsetof(options, rounds), .given = CLI_GIVEN(options, have_rounds), .min = INT32_MIN,
     .max = INT32_MAX, .invalid = "--rounds needs a count, not '%s'"},
#define RIG_ROW(id, option, letter, report, text)                                                        \
    {.kind = CLI_F64, .name = option, .value = letter, .help = text,                                     \
     .offset = offsetof(options, values[RIG_##id]), .given = CLI_GIVEN(options, given[RIG_##id]),        \
     .min = -INFINITY, .max = INFINITY, .invalid = option " needs a number, not '%s'"},
    RIG_PARAMETERS(RIG_ROW)
#undef RIG_ROW
    {.kind = CLI_CHOICE, .name = "--weight-norm", .value = "N",
     .help = "the weight step's norm: edges (the target's edge vectors, default) or vertices (its vertex "
             "positions), in units of its mean edge length",
     .offset = offsetof(options, weight_norm), .given = CLI_GIVEN(options, have_weight_norm),
     .choices = WEIGHT_NORMS, .invalid = "--weight-norm is edges or vertices, not '%s'"},
    {.kind = CLI_CHOICE, .name = "--ve-targets", .value = "S",
     .help = "where the virtual edges' targets come from: examples (fitted to the examples' gaps, kept "
             "above --ve-floor; default) or template (the template shape's gap motion, as in the transfer)",
     .offset = offsetof(options, ve_targets), .given = CLI_GIVEN(options, have_ve_targets),
     .choices = VE_TARGETS, .invalid = "--ve-targets is examples or template, not '%s'"},
    {.kind = CLI_CHOICE, .name = "--weight-fit", .value = "F",
     .help = "the weight fit: anchored (only the weights a guess has nonzero, each shape's scale held to "
             "its transfer's; default) or free (every weight, the scale free)",
     .offset = offsetof(options, weight_fit), .given = CLI_GIVEN(options, have_weight_fit),
     .choices = WEIGHT_FITS, .invalid = "--weight-fit is anchored or free, not '%s'"},
    {.kind = CLI_HEADING, .value = "transfer options", .help = "transfer options:"},
    CLI_TRANSFER_OPTIONS(options, transfer),
};

static int parse(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    cli_transfer_defaults(&o->transfer);
    /* Every detected edge: the examples pull the shapes harder than the template's sources do, and on
     * the ICT head's thin-cheeked target the transfer's thinned set lets mouthClose reach more skin /
     * mouth-socket pairs than its template shape has (docs/rig.md). */
    o->transfer.default_thin_edges = 0;
    int code = cli_parse(&cmd_rig, argc, argv, o);
    if (code != 0)
        return code;
    if (!o->source_rest || !o->source_dir || !o->target || !o->examples || !o->weights || !o->out)
        return cli_usage_error(COMMAND, "--source-rest, --source-dir, --target, --examples, --weights and --out "
                                        "are required (see --help)");
    return cli_transfer_check(COMMAND, &o->transfer);
}

typedef struct {
    options o;
    vebs_context *ctx;
    vebs_mesh *source_rest, *target;
    vebs_mesh **shapes, **examples;
    char **shape_names, **example_names; /* file stems */
    uint32_t n, m, nt;
    double *initial, *fitted;            /* m x n */
    vebs_vedges *ve;
    vebs_corr *corr;
    vebs_solver *solver;
    vebs_rig *rig;
    cli_vedges_info ve_info;
    int64_t used_edges, unknowns, pin_count;
    double *b0;                          /* the target rest, packed */
    double *transferred, *refined;       /* n shapes of nt vertices, packed (refined always, transferred
                                            with --report) */
    struct {
        double load, assemble, rig, write, total;
    } seconds;
    cli_progress_bar bar;
} run;

static void free_names(char **names, uint32_t count)
{
    for (uint32_t k = 0; names && k < count; k++)
        free(names[k]);
    free(names);
}

static void run_free(run *r)
{
    for (uint32_t i = 0; r->shapes && i < r->n; i++)
        vebs_mesh_destroy(r->shapes[i]);
    for (uint32_t j = 0; r->examples && j < r->m; j++)
        vebs_mesh_destroy(r->examples[j]);
    free(r->shapes), free(r->examples);
    free_names(r->shape_names, r->n);
    free_names(r->example_names, r->m);
    free(r->initial), free(r->fitted), free(r->b0), free(r->transferred), free(r->refined);
    vebs_rig_destroy(r->rig);
    vebs_solver_destroy(r->solver);
    vebs_corr_destroy(r->corr);
    vebs_vedges_destroy(r->ve);
    vebs_mesh_destroy(r->source_rest);
    vebs_mesh_destroy(r->target);
    vebs_context_destroy(r->ctx);
}

/* The OBJs of `dir` (except `skip`, when given) with their stems; each must have `vertices` vertices. */
static int load_folder(run *r, const char *dir, const char *skip, uint32_t vertices, const char *what,
                       vebs_mesh ***meshes, char ***names, uint32_t *count)
{
    char **files = cli_list_obj(dir);
    if (files == NULL) {
        fprintf(stderr, "vebs %s: cannot read the folder %s: %s\n", COMMAND, dir, strerror(errno));
        return 1;
    }
    uint32_t listed = 0;
    while (files[listed])
        listed++;
    *meshes = calloc(listed + 1, sizeof **meshes);
    *names = calloc(listed + 1, sizeof **names);
    int rc = !*meshes || !*names ? cli_usage_error(COMMAND, "out of memory listing %s", dir) : 0;
    for (uint32_t k = 0; rc == 0 && k < listed; k++) {
        if (skip && cli_same_file(files[k], skip))
            continue;
        vebs_mesh *mesh = NULL;
        int32_t status = vebs_obj_read(r->ctx, files[k], &mesh);
        if (status < 0) {
            rc = cli_fail(COMMAND, files[k], status);
            break;
        }
        (*meshes)[*count] = mesh;
        (*names)[(*count)++] = cli_stem(files[k]);
        if (cli_vertex_count(mesh) != vertices) {
            fprintf(stderr, "vebs %s: %s has %u vertices, but the %s has %u\n", COMMAND, files[k],
                    cli_vertex_count(mesh), what, vertices);
            rc = 1;
        }
    }
    if (rc == 0 && *count == 0) {
        fprintf(stderr, "vebs %s: %s holds no OBJ file%s\n", COMMAND, dir, skip ? " besides the rest mesh" : "");
        rc = 1;
    }
    cli_free_list(files);
    return rc;
}

/* W.csv into the initial weights: rows name examples, columns name template shapes; absent rows and
 * columns are 0. */
static int read_initial_weights(run *r)
{
    cli_weights_table table;
    int rc = cli_weights_read(COMMAND, r->o.weights, "example", &table);
    if (rc != 0)
        return rc;
    r->initial = calloc((size_t)r->m * r->n, sizeof *r->initial);
    int *column_shape = calloc(table.columns + 1, sizeof *column_shape);
    if (!r->initial || !column_shape)
        rc = cli_usage_error(COMMAND, "out of memory");
    for (uint32_t c = 0; rc == 0 && c < table.columns; c++) {
        column_shape[c] = -1;
        for (uint32_t i = 0; i < r->n; i++)
            if (strcmp(table.column_names[c], r->shape_names[i]) == 0)
                column_shape[c] = (int)i;
        if (column_shape[c] < 0) {
            fprintf(stderr, "vebs %s: %s, column %u: '%s' is not a template shape (no %s.obj in %s)\n", COMMAND,
                    r->o.weights, c + 2, table.column_names[c], table.column_names[c], r->o.source_dir);
            rc = 1;
        }
    }
    for (uint32_t row = 0; rc == 0 && row < table.rows; row++) {
        int example = -1;
        for (uint32_t j = 0; j < r->m; j++)
            if (strcmp(table.row_names[row], r->example_names[j]) == 0)
                example = (int)j;
        if (example < 0) {
            fprintf(stderr, "vebs %s: %s: row '%s' names no example (no %s.obj in %s)\n", COMMAND, r->o.weights,
                    table.row_names[row], table.row_names[row], r->o.examples);
            rc = 1;
        }
        for (uint32_t c = 0; rc == 0 && c < table.columns; c++) {
            double w = table.values[(size_t)row * table.columns + c];
            if (!(w >= 0 && w <= 1)) {
                fprintf(stderr, "vebs %s: %s: example '%s', shape '%s': the weight %g is outside [0, 1]\n", COMMAND,
                        r->o.weights, table.row_names[row], table.column_names[c], w);
                rc = 1;
            }
            r->initial[(size_t)example * r->n + column_shape[c]] = w;
        }
    }
    free(column_shape);
    cli_weights_free(&table);
    return rc;
}

static int load(run *r)
{
    const options *o = &r->o;
    int32_t status;
    if ((status = vebs_obj_read(r->ctx, o->source_rest, &r->source_rest)) < 0)
        return cli_fail(COMMAND, o->source_rest, status);
    if ((status = vebs_obj_read(r->ctx, o->target, &r->target)) < 0)
        return cli_fail(COMMAND, o->target, status);
    r->nt = cli_vertex_count(r->target);
    if (load_folder(r, o->source_dir, o->source_rest, cli_vertex_count(r->source_rest), "template rest", &r->shapes,
                    &r->shape_names, &r->n) != 0 ||
        load_folder(r, o->examples, NULL, r->nt, "target", &r->examples, &r->example_names, &r->m) != 0)
        return 1;
    return read_initial_weights(r);
}

static int build_solver(run *r)
{
    const options *o = &r->o;
    int32_t status;
    const char *what = "correspondence";
    if (o->transfer.ve && cli_transfer_vedges(COMMAND, r->ctx, r->target, &o->transfer, &r->ve, &r->ve_info) != 0)
        return 1;
    if ((status = vebs_corr_identity(r->ctx, r->source_rest, r->target, &r->corr)) < 0 ||
        (what = "solver", status = vebs_solver_create(r->ctx, r->source_rest, r->target, r->corr, &r->solver)) < 0)
        return cli_fail(COMMAND, what, status);
    if (cli_transfer_configure(COMMAND, r->ctx, r->solver, r->ve, &o->transfer, &r->pin_count) != 0)
        return 1;
    double t0 = cli_now();
    if ((status = vebs_solver_assemble(r->solver)) < 0)
        return cli_fail(COMMAND, "assembly", status);
    if (status == VEBS_WARNING_DEGENERATE)
        fprintf(stderr, "vebs %s: warning: %s\n", COMMAND, vebs_last_error_message());
    r->seconds.assemble = cli_now() - t0;
    vebs_solver_get_i64(r->solver, VEBS_SOLVER_VEDGE_COUNT, &r->used_edges);
    vebs_solver_get_i64(r->solver, VEBS_SOLVER_UNKNOWN_COUNT, &r->unknowns);
    return 0;
}

static int rig(run *r)
{
    const options *o = &r->o;
    int32_t status = vebs_rig_create(r->ctx, r->solver, (const vebs_mesh *const *)r->shapes, r->n,
                                     (const vebs_mesh *const *)r->examples, r->m, r->initial,
                                     (uint64_t)r->m * r->n, &r->rig);
    if (status < 0)
        return cli_fail(COMMAND, "rig", status);
    if (o->have_rounds && (status = vebs_rig_set_i32(r->rig, VEBS_RIG_ROUNDS, o->rounds)) < 0)
        return cli_fail(COMMAND, "--rounds", status);
    if (o->have_weight_norm && (status = vebs_rig_set_i32(r->rig, VEBS_RIG_WEIGHT_NORM, o->weight_norm)) < 0)
        return cli_fail(COMMAND, "--weight-norm", status);
    if (o->have_ve_targets && (status = vebs_rig_set_i32(r->rig, VEBS_RIG_VE_TARGETS, o->ve_targets)) < 0)
        return cli_fail(COMMAND, "--ve-targets", status);
    if (o->have_weight_fit && (status = vebs_rig_set_i32(r->rig, VEBS_RIG_WEIGHT_FIT, o->weight_fit)) < 0)
        return cli_fail(COMMAND, "--weight-fit", status);
    for (size_t k = 0; k < RIG_OPTION_COUNT; k++)
        if (o->given[k] && (status = vebs_rig_set_f64(r->rig, RIG_OPTIONS[k].key, o->values[k])) < 0)
            return cli_fail(COMMAND, RIG_OPTIONS[k].name, status);
    double t0 = cli_now();
    status = vebs_rig_run(r->rig);
    if (status < 0)
        return cli_fail(COMMAND, "rigging", status);
    if (status == VEBS_WARNING_NOT_CONVERGED)
        fprintf(stderr, "vebs %s: warning: %s\n", COMMAND, vebs_last_error_message());
    r->seconds.rig = cli_now() - t0;
    r->refined = malloc(3 * (size_t)r->nt * r->n * sizeof *r->refined);
    r->fitted = malloc((size_t)r->m * r->n * sizeof *r->fitted);
    if (!r->refined || !r->fitted)
        return cli_usage_error(COMMAND, "out of memory for the results");
    for (uint32_t i = 0; i < r->n; i++)
        if ((status = vebs_rig_copy_shape(r->rig, i, r->refined + 3 * (size_t)r->nt * i, r->nt, 24,
                                          VEBS_TYPE_FLOAT64)) < 0)
            return cli_fail(COMMAND, r->shape_names[i], status);
    if ((status = vebs_rig_copy_weights(r->rig, r->fitted, (uint64_t)r->m * r->n)) < 0)
        return cli_fail(COMMAND, "weights", status);
    return 0;
}

static int write_results(run *r)
{
    double t0 = cli_now();
    if (cli_make_dir(r->o.out) != 0) {
        fprintf(stderr, "vebs %s: cannot create %s: %s\n", COMMAND, r->o.out, strerror(errno));
        return 1;
    }
    for (uint32_t i = 0; i < r->n; i++) {
        char file[1024];
        snprintf(file, sizeof file, "%s.obj", r->shape_names[i]);
        char *path = cli_join(r->o.out, file);
        vebs_mesh *mesh = NULL;
        int32_t status = vebs_mesh_with_positions(r->target, r->refined + 3 * (size_t)r->nt * i, r->nt, 24,
                                                  VEBS_TYPE_FLOAT64, &mesh);
        if (status >= 0)
            status = vebs_obj_write_like(mesh, r->o.target, path, OBJ_DIGITS);
        vebs_mesh_destroy(mesh);
        int code = status < 0 ? cli_fail(COMMAND, path, status) : 0;
        free(path);
        if (code)
            return code;
        if (r->bar.enabled)
            cli_progress_draw("writing", (double)(i + 1) / r->n);
    }
    char *path = cli_join(r->o.out, "weights.csv");
    int code = cli_weights_write(COMMAND, path, "example", r->example_names, r->m, r->shape_names, r->n, r->fitted);
    free(path);
    r->seconds.write = cli_now() - t0;
    return code;
}

static double rms_distance(const double *a, const double *b, uint32_t vertices)
{
    double sum = 0;
    for (size_t k = 0; k < 3 * (size_t)vertices; k++)
        sum += (a[k] - b[k]) * (a[k] - b[k]);
    return sqrt(sum / vertices);
}

/* The report: how far the rig moved each shape from its transfer, and each example's fit. */
static int write_report(run *r)
{
    const options *o = &r->o;
    uint32_t ns = cli_vertex_count(r->source_rest), n = r->n, nt = r->nt;
    double *source = malloc(3 * (size_t)ns * n * sizeof *source);
    double *blend = malloc(3 * (size_t)nt * sizeof *blend), *example = malloc(3 * (size_t)nt * sizeof *example);
    r->transferred = malloc(3 * (size_t)nt * n * sizeof *r->transferred);
    r->b0 = malloc(3 * (size_t)nt * sizeof *r->b0);
    if (!source || !blend || !example || !r->transferred || !r->b0) {
        free(source), free(blend), free(example);
        return cli_usage_error(COMMAND, "out of memory for the report");
    }
    int32_t status = vebs_mesh_copy_positions(r->target, r->b0, nt, 24, VEBS_TYPE_FLOAT64);
    for (uint32_t i = 0; status >= 0 && i < n; i++)
        status = vebs_mesh_copy_positions(r->shapes[i], source + 3 * (size_t)ns * i, ns, 24, VEBS_TYPE_FLOAT64);
    if (status >= 0)
        status = vebs_solver_solve_batch(r->solver, n, source, ns, 24 * (uint64_t)ns, 24, VEBS_TYPE_FLOAT64, NULL,
                                         r->transferred, nt, 24 * (uint64_t)nt, 24, VEBS_TYPE_FLOAT64);
    free(source);
    if (status < 0) {
        free(blend), free(example);
        return cli_fail(COMMAND, "the transfer for the report", status);
    }
    cli_json j;
    if (cli_report_open(&j, COMMAND, o->report) != 0) {
        free(blend), free(example);
        return 1;
    }
    cli_json_object(&j, "inputs");
    cli_json_string(&j, "source_rest", o->source_rest);
    cli_json_string(&j, "source_dir", o->source_dir);
    cli_json_string(&j, "target", o->target);
    cli_json_string(&j, "examples", o->examples);
    cli_json_string(&j, "weights", o->weights);
    cli_json_end_object(&j);
    cli_json_object(&j, "options");
    cli_json_string(&j, "ve", o->transfer.ve ? "on" : "off");
    cli_json_string(&j, "ve_mode", cli_ve_mode_name(o->transfer.mode));
    cli_json_number(&j, "alpha", o->transfer.alpha);
    cli_json_number(&j, "eps", o->transfer.eps);
    if (o->transfer.ve && o->transfer.ve_edges)
        cli_json_string(&j, "ve_edges", o->transfer.ve_edges);
    else if (o->transfer.ve) {
        cli_json_number(&j, "tau_d", r->ve_info.tau_d);
        cli_json_number(&j, "tau_f", o->transfer.detection.tau_f);
        cli_json_integer(&j, "per_vertex", o->transfer.detection.per_vertex);
        cli_json_number(&j, "thin", r->ve_info.thin);
    }
    int32_t rounds = 0;
    vebs_rig_get_i32(r->rig, VEBS_RIG_ROUNDS, &rounds);
    cli_json_integer(&j, "rounds", rounds);
    int32_t norm = 0;
    vebs_rig_get_i32(r->rig, VEBS_RIG_WEIGHT_NORM, &norm);
    cli_json_string(&j, "weight_norm", norm == VEBS_RIG_NORM_VERTICES ? "vertices" : "edges");
    int32_t targets = 0;
    vebs_rig_get_i32(r->rig, VEBS_RIG_VE_TARGETS, &targets);
    cli_json_string(&j, "ve_targets", targets == VEBS_RIG_VE_TEMPLATE ? "template" : "examples");
    int32_t fit = 0;
    vebs_rig_get_i32(r->rig, VEBS_RIG_WEIGHT_FIT, &fit);
    cli_json_string(&j, "weight_fit", fit == VEBS_RIG_FIT_FREE ? "free" : "anchored");
    for (size_t k = 0; k < RIG_OPTION_COUNT; k++) {
        double value = 0;
        vebs_rig_get_f64(r->rig, RIG_OPTIONS[k].key, &value);
        cli_json_number(&j, RIG_OPTIONS[k].report_key, value);
    }
    int32_t threads = 0;
    vebs_context_get_i32(r->ctx, VEBS_CONTEXT_THREADS, &threads);
    cli_json_integer(&j, "threads", threads);
    cli_json_end_object(&j);
    int64_t rounds_run = 0;
    double change = 0, residual = 0;
    vebs_rig_get_i64(r->rig, VEBS_RIG_ROUNDS_RUN, &rounds_run);
    vebs_rig_get_f64(r->rig, VEBS_RIG_CHANGE, &change);
    vebs_rig_get_f64(r->rig, VEBS_RIG_RESIDUAL_RMS, &residual);
    cli_json_object(&j, "counts");
    cli_json_integer(&j, "target_vertices", nt);
    cli_json_integer(&j, "shapes", n);
    cli_json_integer(&j, "examples", r->m);
    cli_json_integer(&j, "virtual_edges_detected", r->ve_info.detected);
    cli_json_integer(&j, "virtual_edges_used", r->used_edges);
    cli_json_integer(&j, "unknowns", r->unknowns);
    cli_json_integer(&j, "pins", r->pin_count);
    cli_json_integer(&j, "rounds_run", rounds_run);
    cli_json_number(&j, "last_change", change);
    cli_json_number(&j, "residual_rms", residual);
    cli_json_end_object(&j);
    cli_json_object(&j, "seconds");
    cli_json_number(&j, "load", r->seconds.load);
    cli_json_number(&j, "detect", r->ve_info.detect_seconds + r->ve_info.thin_seconds);
    cli_json_number(&j, "assemble_factorize", r->seconds.assemble);
    cli_json_number(&j, "rig", r->seconds.rig);
    cli_json_number(&j, "write", r->seconds.write);
    cli_json_number(&j, "total", r->seconds.total);
    cli_json_end_object(&j);
    cli_json_array(&j, "shapes");
    for (uint32_t i = 0; i < n; i++) {
        int64_t users = 0;
        for (uint32_t e = 0; e < r->m; e++)
            users += r->fitted[(size_t)e * n + i] != 0;
        cli_json_object(&j, NULL);
        cli_json_string(&j, "name", r->shape_names[i]);
        cli_json_integer(&j, "examples_using_it", users);
        cli_json_number(&j, "rms_from_transfer", rms_distance(r->refined + 3 * (size_t)nt * i,
                                                              r->transferred + 3 * (size_t)nt * i, nt));
        cli_json_end_object(&j);
    }
    cli_json_end_array(&j);
    cli_json_array(&j, "examples");
    for (uint32_t e = 0; status >= 0 && e < r->m; e++) {
        const double *w = r->fitted + (size_t)e * n, *w0 = r->initial + (size_t)e * n;
        /* blend = B0 + sum_i w_i (B_i - B0), against the example. */
        vebs_mesh_copy_positions(r->target, blend, nt, 24, VEBS_TYPE_FLOAT64);
        vebs_mesh_copy_positions(r->examples[e], example, nt, 24, VEBS_TYPE_FLOAT64);
        for (uint32_t i = 0; i < n; i++)
            for (size_t k = 0; w[i] != 0 && k < 3 * (size_t)nt; k++)
                blend[k] += w[i] * (r->refined[3 * (size_t)nt * i + k] - r->b0[k]);
        cli_json_object(&j, NULL);
        cli_json_string(&j, "name", r->example_names[e]);
        cli_json_number(&j, "residual_rms", rms_distance(blend, example, nt));
        cli_json_object(&j, "weights");
        for (uint32_t i = 0; i < n; i++)
            if (w[i] != 0)
                cli_json_number(&j, r->shape_names[i], w[i]);
        cli_json_end_object(&j);
        cli_json_object(&j, "initial_weights");
        for (uint32_t i = 0; i < n; i++)
            if (w0[i] != 0)
                cli_json_number(&j, r->shape_names[i], w0[i]);
        cli_json_end_object(&j);
        cli_json_end_object(&j);
    }
    cli_json_end_array(&j);
    free(blend), free(example);
    return cli_report_close(&j, COMMAND, o->report);
}

static int run_command(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int code = parse(argc, argv, &r.o);
    if (code != 0)
        return code;
    double start = cli_now();
    if ((code = cli_transfer_context(COMMAND, &r.o.transfer, &r.bar, &r.ctx)) != 0)
        goto done;
    if ((code = load(&r)) != 0)
        goto done;
    r.seconds.load = cli_now() - start;
    if ((code = build_solver(&r)) != 0 || (code = rig(&r)) != 0 || (code = write_results(&r)) != 0)
        goto done;
    r.seconds.total = cli_now() - start;
    int64_t rounds_run = 0;
    double residual = 0;
    vebs_rig_get_i64(r.rig, VEBS_RIG_ROUNDS_RUN, &rounds_run);
    vebs_rig_get_f64(r.rig, VEBS_RIG_RESIDUAL_RMS, &residual);
    printf("%-24s %u shapes from %u examples, %u target vertices\n", "rigged", r.n, r.m, r.nt);
    if (r.o.transfer.ve)
        printf("%-24s %lld detected, %lld used (%s, alpha %g)\n", "virtual edges", (long long)r.ve_info.detected,
               (long long)r.used_edges, cli_ve_mode_name(r.o.transfer.mode), r.o.transfer.alpha);
    printf("%-24s %lld rounds, examples' RMS residual %.6g\n", "fit", (long long)rounds_run, residual);
    printf("%-24s detect %.3f s, assemble %.3f s, rig %.3f s, write %.3f s\n", "time",
           r.ve_info.detect_seconds + r.ve_info.thin_seconds, r.seconds.assemble, r.seconds.rig, r.seconds.write);
    printf("%-24s %s (and weights.csv)\n", "results in", r.o.out);
    if (r.o.report && (code = write_report(&r)) == 0)
        printf("%-24s %s\n", "report", r.o.report);
done:
    run_free(&r);
    return code;
}

const cli_command cmd_rig = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description =
        "  refines the target's blendshapes, transferred from the template's, so that they reproduce the\n"
        "  target's example poses (Li, Weise and Pauly 2010, with virtual edges; docs/rig.md). Writes\n"
        "  OUT/<shape>.obj for every template shape, written like B0.obj, and OUT/weights.csv.\n",
    .unknown = "unknown option %s (see vebs rig --help)",
    .unexpected = "unexpected argument '%s' (see vebs rig --help)",
};
