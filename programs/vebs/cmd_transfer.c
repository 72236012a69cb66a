/*
 * vebs transfer: the library's main job from files. Reads the template's neutral and blendshapes and a
 * target neutral of the same topology, detects virtual edges on the target (or reads them), transfers
 * every shape with one factorization (vebs_solver_solve_batch), writes one OBJ per shape written like
 * the target's OBJ (its quads, uv and groups kept), and optionally a JSON report with counts, timings
 * and per-shape measures. The defaults are the product (docs/energy.md): tau_d from
 * vebs_vedges_estimate_tau_d_auto, the detection's other defaults, thinning at 0.4 x the target's
 * mean edge length, CLOSING_RELATIVE mode, alpha 1, eps 1e-3.
 */
#include "cli_blas.h"     /* OpenBLAS on one thread */
#include "cli_check.h"    /* inputs readable, outputs writable, before anything is loaded */
#include "cli_corr.h"     /* other topology: --markers, --source-vertices */
#include "cli_files.h"
#include "cli_gltf.h"
#include "cli_gltf_input.h" /* --template, glTF targets */
#include "cli_json.h"
#include "cli_part_names.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_same_vertices.h"
#include "cli_shapes.h"        /* --include, --exclude, --shapes */ /* the template's vertices, other triangles: --triangle-pairs */
#include "cli_transfer.h" /* the transfer options, virtual edges, solver settings, context */
#include "commands.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAX_SOURCES 4096
/* Significant digits of written coordinates: every float32 value round-trips, and writing takes a
 * fifth of the time of the shortest round-trip text of the doubles. */
#define OBJ_DIGITS 9

typedef struct {
    const char *source_rest, *source_dir, *target, *out, *report, *parts;
    const char *sources[MAX_SOURCES];
    int source_count;
    cli_transfer_options t; /* --ve, --ve-mode, --alpha, --eps, --tau-d, --tau-f, --per-vertex, --thin,
                               --ve-edges, --pins, --threads */
    int have_opening;
    uint32_t opening[2];
    const char *glb; /* --glb: the results as glTF morph targets (write_glb) */
    cli_gltf_options gltf; /* --unit, --no-normals, --lines, --sparse */
    cli_corr_options corr; /* other topology */
    const char *triangle_pairs; /* --triangle-pairs: the template's vertices, other triangles */
    cli_shape_options shapes;   /* --include, --exclude, --shapes: which shapes of --source-dir */
    int quiet;                  /* --quiet: no progress on stderr */
    int compare_plain;          /* --compare-plain: plain transfer's new pairs beside the result's */
    cli_gltf_input_options in; /* --template, --template-mesh, --target-mesh */
} options;

/* --include GLOB, --exclude GLOB: one more pattern on the shape names of --source-dir. */
static int take_include(const char *command, const char *value, void *into)
{
    return cli_shapes_add(command, "--include", value, &((options *)into)->shapes);
}

static int take_exclude(const char *command, const char *value, void *into)
{
    return cli_shapes_add(command, "--exclude", value, &((options *)into)->shapes);
}

/* --source FILE: one more source shape. */
static int take_source(const char *command, const char *value, void *into)
{
    options *o = into;
    if (o->source_count == MAX_SOURCES)
        return cli_usage_error(command, "more than %d --source files", MAX_SOURCES);
    o->sources[o->source_count++] = value;
    return 0;
}

static const cli_option OPTIONS[] = {
    {.kind = CLI_TEXT, .name = "--source-rest", .value = "S0.obj",
     .help = "the template's neutral", .offset = offsetof(options, source_rest)},
    {.kind = CLI_TEXT, .name = "--source-dir", .value = "DIR",
     .help = "the source shapes: every *.obj in DIR except S0 itself (sorted by name)",
     .offset = offsetof(options, source_dir)},
    {.kind = CLI_CUSTOM, .name = "--source", .value = "FILE", .flags = CLI_OR | CLI_REPEAT,
     .help = "or one source shape (repeat for more)", .take = take_source},
    {.kind = CLI_CUSTOM, .name = "--include", .value = "GLOB", .flags = CLI_REPEAT,
     .help = "of --source-dir, only the shapes whose name (file name without .obj) matches (repeat for more)",
     .take = take_include},
    {.kind = CLI_CUSTOM, .name = "--exclude", .value = "GLOB", .flags = CLI_REPEAT,
     .help = "of --source-dir, not the shapes whose name matches (repeat for more); identity components "
             "(identity000...) are left out unless --include names them",
     .take = take_exclude},
    {.kind = CLI_TEXT, .name = "--shapes", .value = "FILE",
     .help = "of --source-dir, the shapes named in FILE (one name a line, '#' comments)",
     .offset = offsetof(options, shapes.shapes_file)},
    CLI_GLTF_INPUT_OPTIONS(options, in),
    {.kind = CLI_TEXT, .name = "--target", .value = "T.obj", .flags = CLI_REQUIRED,
     .help = "the target's neutral (an OBJ, or a glTF character file: .glb, .gltf)", .offset = offsetof(options, target)},
    {.kind = CLI_TEXT, .name = "--out", .value = "DIR",
     .help = "the results, DIR/<name>.obj (an OBJ target; not needed with --glb)", .offset = offsetof(options, out)},
    CLI_TRANSFER_OPTIONS(options, t),
    {.kind = CLI_TEXT, .name = "--report", .value = "REPORT.json",
     .help = "JSON report: counts, timings, per-shape measures", .offset = offsetof(options, report)},
    {.kind = CLI_FLAG, .name = "--quiet",
     .help = "no progress on stderr (by default a bar on a terminal, otherwise one line per stage)",
     .offset = offsetof(options, quiet)},
    {.kind = CLI_FLAG, .name = "--compare-plain",
     .help = "with --parts or --report: also solve plain transfer (the same, without virtual edges) and "
             "count its new intersecting pairs beside the result's",
     .offset = offsetof(options, compare_plain)},
    {.kind = CLI_TEXT, .name = "--parts", .value = "PARTS.txt",
     .help = "one part label per target vertex: new intersecting triangle pairs (absent from the source "
             "shape) by part pair in the report",
     .offset = offsetof(options, parts)},
    {.kind = CLI_I32_PAIR, .name = "--opening", .value = "A B",
     .help = "report the distance of vertices A and B in every result (e.g. lips)",
     .offset = offsetof(options, opening), .given = CLI_GIVEN(options, have_opening), .min = 0,
     .max = INT32_MAX, .invalid = "--opening needs two vertex indices A B (0-based)"},
    {.kind = CLI_TEXT, .name = "--glb", .value = "OUT.glb",
     .help = "also write the target with one morph target per result, its uv and vertex normals; a "
             "glTF target: that file again with the results added to its mesh (docs/gltf.md)",
     .offset = offsetof(options, glb)},
    CLI_GLTF_OPTIONS(options, gltf),
    CLI_GLTF_LINES_OPTION(options, gltf),
    {.kind = CLI_HEADING, .value = "other-topology options",
     .help = "a target of another topology (docs/correspondence.md):"},
    CLI_CORR_INPUT_OPTIONS(options, corr, 0),
    {.kind = CLI_TEXT, .name = "--triangle-pairs", .value = "PAIRS.txt",
     .help = "a target with the template's vertices and other triangles: use these (source triangle, target "
             "triangle) pairs (the pairs file of vebs correspond) instead of retriangulating the template",
     .offset = offsetof(options, triangle_pairs)},
    CLI_CORR_FIT_OPTIONS(options, corr),
};

static int parse(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    cli_transfer_defaults(&o->t);
    cli_corr_defaults(&o->corr);
    cli_gltf_defaults(&o->gltf);
    o->corr.align = 1; /* the marker fit starts from the template moved onto the target (--align) */
    int code = cli_parse(&cmd_transfer, argc, argv, o);
    if (code != 0)
        return code;
    if ((code = cli_gltf_input_check("transfer", o->source_rest, o->source_dir || o->source_count, o->target, o->out,
                                     o->glb, &o->gltf, &o->in)) != 0)
        return code;
    if (!o->in.template_path && !o->source_dir == !o->source_count)
        return cli_usage_error("transfer", "give either --source-dir DIR or one or more --source FILE");
    if (!o->source_dir && cli_shapes_given(&o->shapes))
        return cli_usage_error("transfer", "--include, --exclude and --shapes choose among --source-dir's shapes");
    if (o->t.align == VEBS_ALIGN_NONE)
        o->corr.align = 0;
    if (o->compare_plain && !o->t.ve)
        return cli_usage_error("transfer", "--compare-plain compares virtual edges with plain transfer: drop --ve off");
    if (o->compare_plain && !o->parts && !o->report)
        return cli_usage_error("transfer", "--compare-plain counts intersecting pairs: give --parts or --report");
    if (o->triangle_pairs && o->corr.markers_path)
        return cli_usage_error("transfer", "--triangle-pairs and --markers are two correspondences: give one");
    return cli_transfer_check("transfer", &o->t);
}

/* ---- The run ---------------------------------------------------------------------------------- */

typedef struct {
    char *name; /* file name, e.g. jawOpen.obj */
    uint64_t source_pairs, pairs, new_pairs, plain_new_pairs;
    uint64_t *by_part; /* 4 tables of parts x parts (upper triangle): source, result, new, plain's new */
    double opening, source_opening;
} shape_result;

typedef struct {
    options o;
    vebs_context *ctx;
    vebs_mesh *source_rest, *target;
    cli_gltf_inputs gltf; /* the glTF template and target files, when they are glTF */
    cli_source cut; /* other topology: the source rest as used (cut to --source-vertices) */
    vebs_vedges *ve;
    vebs_corr *corr;
    vebs_solver *solver;
    int measured; /* the pairs were counted (measure) */
    char **listed;
    const char **paths;
    uint32_t shape_count, ns, nt, parts;
    double *source, *out, *plain; /* plain: with --compare-plain, plain transfer's results */
    int32_t *labels;
    shape_result *results;
    int64_t detected, used_edges, unknowns, nonzeros, degenerate, pin_count;
    int retriangulated; /* the template was retriangulated like the target */
    uint32_t identity_skipped; /* identity components of --source-dir left out */
    double tau_d, thin;
    cli_alignment alignment;
    cli_part_names part_names; /* of --parts */
    struct {
        double load, detect, thin, create, assemble, solve, write, measure, total;
    } seconds;
    cli_progress_bar bar;
} run;

static void run_free(run *r)
{
    cli_part_names_free(&r->part_names);
    for (uint32_t s = 0; r->results && s < r->shape_count; s++) {
        free(r->results[s].name);
        free(r->results[s].by_part);
    }
    free(r->results);
    vebs_solver_destroy(r->solver);
    vebs_corr_destroy(r->corr);
    vebs_vedges_destroy(r->ve);
    cli_source_free(&r->cut);
    cli_gltf_inputs_free(&r->gltf);
    vebs_mesh_destroy(r->source_rest);
    vebs_mesh_destroy(r->target);
    vebs_context_destroy(r->ctx);
    cli_free_list(r->listed);
    free(r->paths);
    free(r->source);
    free(r->out);
    free(r->plain);
    free(r->labels);
}

/* The source shapes to read: --source files, or --source-dir's chosen with --include, --exclude and
 * --shapes (before anything is loaded). */
static int select_sources(run *r)
{
    const options *o = &r->o;
    if (o->in.template_path) /* the template's morph targets, listed once it is read (load) */
        return 0;
    if (o->source_dir) {
        r->listed = cli_list_obj(o->source_dir);
        if (r->listed == NULL) {
            fprintf(stderr, "vebs transfer: --source-dir %s: %s\n", o->source_dir, strerror(errno));
            return 1;
        }
        return cli_shapes_select("transfer", o->source_dir, r->listed, o->source_rest, &o->shapes, &r->paths,
                                 &r->shape_count, &r->identity_skipped);
    }
    r->paths = malloc((size_t)o->source_count * sizeof *r->paths);
    if (r->paths == NULL)
        return cli_usage_error("transfer", "out of memory listing the source shapes");
    for (int i = 0; i < o->source_count; i++)
        r->paths[r->shape_count++] = o->sources[i];
    return 0;
}

/* Before anything is loaded: every input can be read and every output written, so that a wrong path
 * fails at once, naming its flag. */
static int check_first(const run *r)
{
    const options *o = &r->o;
    int bad = cli_check_readable("transfer", "--source-rest", o->source_rest) ||
              cli_check_readable("transfer", "--template", o->in.template_path) ||
              cli_check_readable("transfer", "--target", o->target) ||
              cli_check_readable("transfer", "--markers", o->corr.markers_path) ||
              cli_check_readable("transfer", "--triangle-pairs", o->triangle_pairs) ||
              cli_check_readable("transfer", "--parts", o->parts) || cli_check_readable("transfer", "--pins", o->t.pins) ||
              cli_check_readable("transfer", "--ve-edges", o->t.ve_edges);
    for (uint32_t s = 0; !bad && s < r->shape_count; s++)
        bad = cli_check_readable("transfer", o->source_dir ? "--source-dir" : "--source", r->paths[s]);
    return bad || cli_check_writable_dir("transfer", "--out", o->out) ||
           cli_check_writable_file("transfer", "--report", o->report) ||
           cli_check_writable_file("transfer", "--glb", o->glb);
}

static int load(run *r)
{
    const options *o = &r->o;
    int32_t status;
    int code = cli_gltf_read_inputs("transfer", r->ctx, o->source_rest, o->target, o->gltf.unit, &o->in, &r->gltf,
                                    &r->source_rest, &r->target);
    if (code != 0)
        return code;
    int64_t ns = 0, nt = 0;
    vebs_mesh_get_i64(r->source_rest, VEBS_MESH_VERTEX_COUNT, &ns);
    vebs_mesh_get_i64(r->target, VEBS_MESH_VERTEX_COUNT, &nt);
    /* Other topology: the source as used is the cut; shapes are read whole (ns) and cut (r->ns). */
    code = cli_corr_cut("transfer", r->source_rest, &o->corr, &r->cut);
    if (code != 0)
        return code;
    r->ns = r->cut.vertex_count, r->nt = (uint32_t)nt;
    if (o->in.template_path && /* the glTF template's morph targets, as <name>.obj */
        (code = cli_gltf_template_names("transfer", &o->in, &r->gltf, &r->listed, &r->paths, &r->shape_count)) != 0)
        return code;
    size_t shape_size = 3 * (size_t)r->ns;
    r->source = malloc(shape_size * r->shape_count * sizeof *r->source);
    r->out = malloc(3 * (size_t)r->nt * r->shape_count * sizeof *r->out);
    r->results = calloc(r->shape_count, sizeof *r->results);
    if (!r->source || !r->out || !r->results)
        return cli_usage_error("transfer", "out of memory for %u shapes", r->shape_count);
    if (o->in.template_path) {
        for (uint32_t s = 0; s < r->shape_count; s++)
            r->results[s].name = strdup(r->listed[s]);
        return cli_gltf_template_positions("transfer", &o->in, &r->gltf, &r->cut, r->source);
    }
    double *whole = r->cut.old_index ? malloc(3 * (size_t)ns * sizeof *whole) : NULL; /* other topology */
    if (r->cut.old_index && whole == NULL)
        return cli_usage_error("transfer", "out of memory reading the source shapes");
    if (whole == NULL) { /* the source rest's topology: every file's positions at once, files in parallel */
        uint32_t failed = UINT32_MAX;
        status = vebs_obj_read_positions(r->ctx, r->paths, r->shape_count, r->ns, r->source,
                                         24 * (uint64_t)r->ns, 24, VEBS_TYPE_FLOAT64, &failed);
        if (status < 0)
            return cli_fail("transfer", failed < r->shape_count ? r->paths[failed] : o->source_dir, status);
    }
    for (uint32_t s = 0; s < r->shape_count; s++) {
        vebs_mesh *shape = NULL;
        if (whole == NULL) {
            const char *base = strrchr(r->paths[s], '/');
            r->results[s].name = strdup(base ? base + 1 : r->paths[s]);
            continue;
        }
        if ((status = vebs_obj_read(r->ctx, r->paths[s], &shape)) < 0) {
            free(whole);
            return cli_fail("transfer", r->paths[s], status);
        }
        int64_t n = 0;
        vebs_mesh_get_i64(shape, VEBS_MESH_VERTEX_COUNT, &n);
        if (n != ns) {
            vebs_mesh_destroy(shape);
            free(whole);
            return cli_usage_error("transfer", "%s has %lld vertices, the source rest %lld", r->paths[s], (long long)n,
                                   (long long)ns);
        }
        if (whole) { /* other topology: the cut's vertices of the whole shape */
            vebs_mesh_copy_positions(shape, whole, (uint32_t)ns, 24, VEBS_TYPE_FLOAT64);
            cli_source_cut_positions(&r->cut, whole, r->source + shape_size * s);
        } else
            vebs_mesh_copy_positions(shape, r->source + shape_size * s, r->ns, 24, VEBS_TYPE_FLOAT64);
        vebs_mesh_destroy(shape);
        const char *base = strrchr(r->paths[s], '/');
        r->results[s].name = strdup(base ? base + 1 : r->paths[s]);
    }
    free(whole);
    return 0;
}

/* Virtual edges: read, or detected with the automatic tau_d and thinned, on the target in the frame the
 * solver works in (so that they do not depend on the target's units and pose). */
static int virtual_edges(run *r)
{
    cli_vedges_info info;
    vebs_mesh *working = NULL;
    if (cli_transfer_working_mesh("transfer", r->solver, r->target, &working) != 0)
        return 1;
    int code = cli_transfer_vedges("transfer", r->ctx, working, &r->o.t, &r->ve, &info);
    vebs_mesh_destroy(working);
    r->detected = info.detected, r->tau_d = info.tau_d, r->thin = info.thin;
    r->seconds.detect = info.detect_seconds, r->seconds.thin = info.thin_seconds;
    return code;
}

static int transfer(run *r)
{
    const options *o = &r->o;
    int32_t status;
    double t0 = cli_now();
    const char *what = "correspondence";
    /* Other topology: the marker correspondence when --markers is given. */
    if (o->corr.markers_path && cli_corr_build("transfer", r->ctx, &r->cut, r->target, &o->corr, &r->corr) != 0)
        return 1;
    if (!r->corr && cli_corr_same_vertices("transfer", r->ctx, &r->cut, r->target, o->triangle_pairs, &r->corr,
                                           &r->retriangulated) != 0)
        return 1;
    if ((what = "solver", status = vebs_solver_create(r->ctx, r->cut.mesh, r->target, r->corr, &r->solver)) < 0)
        return cli_fail("transfer", what, status);
    if (vebs_solver_set_i32(r->solver, VEBS_SOLVER_ALIGN, o->t.align) < 0)
        return cli_fail("transfer", "--align", VEBS_ERROR_INVALID_ARGUMENT);
    if (cli_transfer_alignment("transfer", r->solver, &o->t, &r->alignment) != 0)
        return 1;
    if (o->t.ve && virtual_edges(r) != 0)
        return 1;
    if (cli_transfer_configure("transfer", r->ctx, r->solver, r->ve, &o->t, &r->pin_count) != 0)
        return 1;
    double t1 = cli_now();
    r->seconds.create = t1 - t0 - r->seconds.detect - r->seconds.thin;
    if ((status = vebs_solver_assemble(r->solver)) < 0)
        return cli_fail("transfer", "assembly", status);
    if (status == VEBS_WARNING_DEGENERATE)
        fprintf(stderr, "vebs transfer: warning: %s\n", vebs_last_error_message());
    double t2 = cli_now();
    r->seconds.assemble = t2 - t1;
    uint64_t source_stride = 24 * (uint64_t)r->ns, out_stride = 24 * (uint64_t)r->nt;
    if ((status = vebs_solver_solve_batch(r->solver, r->shape_count, r->source, r->ns, source_stride, 24,
                                          VEBS_TYPE_FLOAT64, NULL, r->out, r->nt, out_stride, 24, VEBS_TYPE_FLOAT64)) < 0)
        return cli_fail("transfer", "solving", status);
    r->seconds.solve = cli_now() - t2;
    vebs_solver_get_i64(r->solver, VEBS_SOLVER_VEDGE_COUNT, &r->used_edges);
    vebs_solver_get_i64(r->solver, VEBS_SOLVER_UNKNOWN_COUNT, &r->unknowns);
    vebs_solver_get_i64(r->solver, VEBS_SOLVER_NONZERO_COUNT, &r->nonzeros);
    vebs_solver_get_i64(r->solver, VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT, &r->degenerate);
    return 0;
}

static int write_results(run *r)
{
    double t0 = cli_now();
    cli_progress_stage(&r->bar, "writing");
    if (cli_make_dir(r->o.out) != 0) {
        perror(r->o.out);
        return 1;
    }
    /* Every result at once, files in parallel on the context's threads, the target read once. */
    char **paths = calloc(r->shape_count ? r->shape_count : 1, sizeof *paths);
    int32_t status = paths ? VEBS_OK : VEBS_ERROR_OUT_OF_MEMORY;
    for (uint32_t s = 0; s < r->shape_count && status >= 0; s++)
        if ((paths[s] = cli_join(r->o.out, r->results[s].name)) == NULL)
            status = VEBS_ERROR_OUT_OF_MEMORY;
    uint32_t failed = UINT32_MAX;
    if (status >= 0)
        status = vebs_obj_write_like_many(r->ctx, r->o.target, (const char *const *)paths, r->shape_count, r->out,
                                          r->nt, 24 * (uint64_t)r->nt, 24, VEBS_TYPE_FLOAT64, OBJ_DIGITS, &failed);
    int code = status < 0 ? cli_fail("transfer", failed < r->shape_count ? paths[failed] : r->o.out, status) : 0;
    for (uint32_t s = 0; paths && s < r->shape_count; s++)
        free(paths[s]);
    free(paths);
    if (code == 0 && r->bar.enabled)
        cli_progress_draw("writing", 1);
    r->seconds.write = cli_now() - t0;
    return code;
}

/* ---- glTF: the target neutral with one morph target per result, named by its file without .obj,
 * its uv, area-weighted normals, and with --lines the virtual edges used as a node of lines
 * (lib/io/gltf.c, programs/vebs/cli_gltf.c, docs/gltf.md). */
/* A glTF target (cli_gltf_input.c): the result names checked before the solve (`write` 0), or the
 * character file written again with the results added (`write` 1). */
static int glb_character(run *r, int write)
{
    const char **names = malloc((r->shape_count ? r->shape_count : 1) * sizeof *names);
    for (uint32_t s = 0; names && s < r->shape_count; s++)
        names[s] = r->results[s].name;
    int code = !names ? cli_usage_error("transfer", "out of memory")
               : write ? cli_gltf_write_character("transfer", &r->gltf, r->out, r->nt, r->shape_count, names, r->o.glb)
                       : cli_gltf_check_names("transfer", r->o.target, &r->gltf, r->shape_count, names);
    free(names);
    return code;
}

static int write_glb(run *r)
{
    if (r->gltf.target)
        return glb_character(r, 1);
    vebs_gltf *g = NULL;
    int32_t status = cli_gltf_create(r->ctx, r->target, r->o.target, "vebs transfer", &r->o.gltf, &g);
    for (uint32_t s = 0; s < r->shape_count && status >= 0; s++) {
        char *name = cli_stem(r->results[s].name);
        status = name ? vebs_gltf_add_morph(g, name, r->out + 3 * (size_t)r->nt * s, r->nt, 24, VEBS_TYPE_FLOAT64)
                      : VEBS_ERROR_OUT_OF_MEMORY;
        free(name);
    }
    int64_t edges = 0;
    if (status >= 0 && r->ve && r->o.gltf.lines)
        status = vebs_vedges_get_i64(r->ve, VEBS_VE_EDGE_COUNT, &edges);
    uint32_t *pairs = edges > 0 ? malloc(2 * (size_t)edges * sizeof *pairs) : NULL;
    if (status >= 0 && edges > 0)
        status = pairs ? vebs_vedges_copy_pairs(r->ve, pairs, (uint32_t)edges) : VEBS_ERROR_OUT_OF_MEMORY;
    if (status >= 0 && edges > 0)
        status = vebs_gltf_set_lines(g, "virtual edges", pairs, (uint32_t)edges);
    if (status >= 0)
        status = vebs_gltf_write(g, r->o.glb);
    free(pairs);
    vebs_gltf_destroy(g);
    return status < 0 ? cli_fail("transfer", r->o.glb, status) : 0;
}

/* Per shape: the intersecting triangle pairs of the source shape and of the result, and those of the
 * result that the source shape does not have (same topology, so pairs compare by triangle indices),
 * by part pair when labels are given; and the opening between two vertices. */
static int count_pairs(const run *r, const vebs_intersector *isect, shape_result *res, int table, int only_new,
                       uint64_t *total)
{
    int32_t status = vebs_intersector_count(isect, -1, -1, only_new, total);
    if (status >= 0 && r->parts)
        status = vebs_intersector_count_by_part(isect, only_new, r->parts,
                                                res->by_part + (size_t)table * r->parts * r->parts);
    return status < 0 ? cli_fail("transfer", res->name, status) : 0;
}

/* --compare-plain: the same solver without its virtual edges, assembled again, solves every shape. */
static int solve_plain(run *r)
{
    int32_t status = VEBS_OK;
    r->plain = malloc(3 * (size_t)r->nt * r->shape_count * sizeof *r->plain);
    if (r->plain == NULL)
        return cli_usage_error("transfer", "out of memory for plain transfer's results");
    uint64_t source_stride = 24 * (uint64_t)r->ns, out_stride = 24 * (uint64_t)r->nt;
    if ((status = vebs_solver_set_vedges(r->solver, NULL)) < 0 || (status = vebs_solver_assemble(r->solver)) < 0 ||
        (status = vebs_solver_solve_batch(r->solver, r->shape_count, r->source, r->ns, source_stride, 24,
                                          VEBS_TYPE_FLOAT64, NULL, r->plain, r->nt, out_stride, 24, VEBS_TYPE_FLOAT64)) < 0)
        return cli_fail("transfer", "--compare-plain", status);
    return 0;
}

/* The measuring runs on worker threads, each with its own intersector (one per thread, vebs.h) on a
 * context with its share of the threads, each taking the next shape not yet taken (a shared counter:
 * shapes differ in cost, so fixed blocks left one thread waiting for the other). Each source shape is
 * searched incrementally against the worker's previous one; the pairs are a property of each pose,
 * whatever the reference (docs/measures.md), so the counts do not depend on the order, the split or
 * the thread count. */
typedef struct {
    run *r;
    vebs_context *ctx; /* the worker's own (NULL: the run's) */
    uint32_t *next;    /* atomic, shared by the workers: the next shape to measure */
    int draws;         /* the worker on the calling thread: it draws the progress bar */
    int code;
} measure_block;

static int measure_shapes(measure_block *b)
{
    run *r = b->r;
    const options *o = &r->o;
    vebs_context *ctx = b->ctx ? b->ctx : r->ctx;
    vebs_intersector *isect = NULL;
    int32_t status;
    int code = 0;
    if ((status = vebs_intersector_create(ctx, r->target, &isect)) < 0 ||
        (r->labels && (status = vebs_intersector_set_labels(isect, r->labels, r->nt)) < 0))
        code = cli_fail("transfer", "intersector", status);
    uint32_t s;
    while (code == 0 && (s = __atomic_fetch_add(b->next, 1, __ATOMIC_RELAXED)) < r->shape_count) {
        shape_result *res = &r->results[s];
        const double *src = r->source + 3 * (size_t)r->ns * s, *out = r->out + 3 * (size_t)r->nt * s;
        if (r->parts && (res->by_part = calloc(4 * (size_t)r->parts * r->parts, sizeof *res->by_part)) == NULL) {
            code = cli_usage_error("transfer", "out of memory");
            break;
        }
        /* Other topology: the source's triangles are not the target's, so the reference is the target
         * rest (set at creation) and there is no source count. */
        if (!o->corr.markers_path &&
            ((status = vebs_intersector_update(isect, src, r->ns, 24, VEBS_TYPE_FLOAT64)) < 0 ||
             (status = vebs_intersector_set_reference(isect, src, r->ns, 24, VEBS_TYPE_FLOAT64)) < 0)) {
            code = cli_fail("transfer", res->name, status);
            break;
        }
        if (!o->corr.markers_path && (code = count_pairs(r, isect, res, 0, 0, &res->source_pairs)) != 0)
            break;
        if ((status = vebs_intersector_update(isect, out, r->nt, 24, VEBS_TYPE_FLOAT64)) < 0) {
            code = cli_fail("transfer", res->name, status);
            break;
        }
        if ((code = count_pairs(r, isect, res, 1, 0, &res->pairs)) != 0 ||
            (code = count_pairs(r, isect, res, 2, 1, &res->new_pairs)) != 0)
            break;
        if (r->plain) {
            if ((status = vebs_intersector_update(isect, r->plain + 3 * (size_t)r->nt * s, r->nt, 24,
                                                  VEBS_TYPE_FLOAT64)) < 0) {
                code = cli_fail("transfer", res->name, status);
                break;
            }
            if ((code = count_pairs(r, isect, res, 3, 1, &res->plain_new_pairs)) != 0)
                break;
        }
        if (o->have_opening &&
            ((status = vebs_measure_separation(out, r->nt, 24, VEBS_TYPE_FLOAT64, o->opening, 1, &res->opening)) < 0 ||
             (!o->corr.markers_path && /* other topology: A and B are target vertices */
              (status = vebs_measure_separation(src, r->ns, 24, VEBS_TYPE_FLOAT64, o->opening, 1, &res->source_opening)) < 0))) {
            code = cli_fail("transfer", "--opening", status);
            break;
        }
        if (b->draws && r->bar.enabled)
            cli_progress_draw("measuring", (double)(s + 1) / r->shape_count);
    }
    if (code != 0) /* the other workers take no further shape */
        __atomic_store_n(b->next, r->shape_count, __ATOMIC_RELAXED);
    vebs_intersector_destroy(isect);
    return code;
}

static void *measure_thread(void *arg)
{
    measure_block *b = arg;
    b->code = measure_shapes(b);
    return NULL;
}

/* Workers: the context's threads in use, at most one per shape; each worker's context gets
 * threads / workers of them for its searches. One worker measures on the run's context. */
static int measure_in_blocks(run *r)
{
    int32_t threads = 1;
    vebs_context_get_i32(r->ctx, VEBS_CONTEXT_THREADS_IN_USE, &threads);
    uint32_t workers = (uint32_t)threads < r->shape_count ? (uint32_t)threads : r->shape_count, next = 0;
    if (workers <= 1) {
        measure_block one = {.r = r, .next = &next, .draws = 1};
        return measure_shapes(&one);
    }
    measure_block *blocks = calloc(workers, sizeof *blocks);
    pthread_t *ids = calloc(workers, sizeof *ids);
    int code = blocks && ids ? 0 : cli_usage_error("transfer", "out of memory");
    for (uint32_t w = 0; w < workers && code == 0; w++) {
        measure_block *b = &blocks[w];
        b->r = r, b->draws = w == 0, b->next = &next;
        int32_t status = vebs_context_create(&b->ctx);
        if (status == VEBS_OK)
            status = vebs_context_set_i32(b->ctx, VEBS_CONTEXT_THREADS, threads / (int32_t)workers);
        if (status != VEBS_OK)
            code = cli_fail("transfer", "context", status);
    }
    uint32_t started = 0; /* blocks 1 .. started-1 run on their own threads, block 0 on this one */
    for (started = 1; code == 0 && started < workers; started++)
        if (pthread_create(&ids[started], NULL, measure_thread, &blocks[started]) != 0)
            break;
    if (code == 0) /* workers that got no thread run here after worker 0 (which leaves them no shape) */
        for (uint32_t w = 0; w < workers; w++)
            if (w == 0 || w >= started)
                blocks[w].code = measure_shapes(&blocks[w]);
    for (uint32_t w = 1; code == 0 && w < started; w++)
        pthread_join(ids[w], NULL);
    for (uint32_t w = 0; blocks && w < workers; w++) {
        code = code ? code : blocks[w].code;
        vebs_context_destroy(blocks[w].ctx);
    }
    free(blocks);
    free(ids);
    return code;
}

static int measure(run *r)
{
    const options *o = &r->o;
    int32_t status;
    double t0 = cli_now();
    if (o->compare_plain && solve_plain(r) != 0)
        return 1;
    /* The solves are done: the factor and the solver's buffers (about 30 MB on ICT) go before the
     * intersectors come, which keeps the peak memory of a run with the report near a plain run's. */
    vebs_solver_destroy(r->solver);
    r->solver = NULL;
    cli_progress_stage(&r->bar, "measuring");
    r->bar.stage = VEBS_STAGE_INTERSECT; /* the library's intersection stage is this one */
    if (o->parts) {
        uint32_t count = 0;
        r->labels = malloc((size_t)r->nt * sizeof *r->labels);
        status = r->labels ? vebs_labels_read(r->ctx, o->parts, r->labels, r->nt, &count) : VEBS_ERROR_OUT_OF_MEMORY;
        if (status < 0)
            return cli_fail("transfer", o->parts, status);
        if (count != r->nt)
            return cli_usage_error("transfer", "%s has %u labels for the target's %u vertices", o->parts, count, r->nt);
        int32_t most = 0;
        for (uint32_t v = 0; v < r->nt; v++)
            most = r->labels[v] > most ? r->labels[v] : most;
        r->parts = (uint32_t)most + 1;
    }
    if (measure_in_blocks(r) != 0)
        return 1;
    r->measured = 1;
    r->seconds.measure = cli_now() - t0;
    return 0;
}

static int write_report(const run *r)
{
    const options *o = &r->o;
    cli_json j;
    if (cli_report_open(&j, "transfer", o->report) != 0)
        return 1;
    cli_json_object(&j, "inputs");
    cli_json_string(&j, o->in.template_path ? "template" : "source_rest",
                    o->in.template_path ? o->in.template_path : o->source_rest);
    cli_json_string(&j, "target", o->target);
    if (o->corr.source_ranges) /* other topology */
        cli_json_string(&j, "source_vertex_ranges", o->corr.source_ranges);
    if (o->corr.markers_path) {
        int64_t pairs = 0, identity = 0;
        double mean = 0, max = 0;
        vebs_corr_get_i64(r->corr, VEBS_CORR_PAIR_COUNT, &pairs);
        vebs_corr_get_i64(r->corr, VEBS_CORR_IDENTITY_PAIR_COUNT, &identity);
        vebs_corr_get_f64(r->corr, VEBS_CORR_FIT_MEAN_DISTANCE, &mean);
        vebs_corr_get_f64(r->corr, VEBS_CORR_FIT_MAX_DISTANCE, &max);
        cli_json_string(&j, "markers", o->corr.markers_path);
        cli_json_integer(&j, "correspondence_pairs", pairs);
        cli_json_integer(&j, "identity_pairs", identity);
        cli_json_number(&j, "fit_mean_distance", mean);
        cli_json_number(&j, "fit_max_distance", max);
    }
    cli_json_end_object(&j);
    cli_json_object(&j, "options");
    cli_json_string(&j, "ve", o->t.ve ? "on" : "off");
    cli_json_string(&j, "ve_mode", cli_ve_mode_name(o->t.mode));
    cli_json_number(&j, "alpha", o->t.alpha);
    cli_json_number(&j, "eps", o->t.eps);
    cli_json_string(&j, "align", cli_align_mode_name(o->t.align));
    if (o->t.ve_edges)
        cli_json_string(&j, "ve_edges", o->t.ve_edges);
    else {
        cli_json_number(&j, "tau_d", r->tau_d);
        cli_json_string(&j, "tau_d_from", o->t.detection.have_tau_d ? "given" : "vebs_vedges_estimate_tau_d_auto");
        cli_json_number(&j, "tau_f", o->t.detection.tau_f);
        cli_json_integer(&j, "per_vertex", o->t.detection.per_vertex);
        cli_json_number(&j, "thin", r->thin);
    }
    int32_t threads = 0;
    vebs_context_get_i32(r->ctx, VEBS_CONTEXT_THREADS, &threads);
    cli_json_integer(&j, "threads", threads);
    cli_json_end_object(&j);
    cli_json_object(&j, "alignment");
    cli_json_number(&j, "scale", r->alignment.scale);
    cli_json_number(&j, "rotation_degrees", r->alignment.angle);
    cli_json_array(&j, "translation");
    for (int c = 0; c < 3; c++)
        cli_json_number(&j, NULL, r->alignment.translation[c]);
    cli_json_end_array(&j);
    cli_json_string(&j, "applied", r->alignment.applied ? "yes" : "no");
    cli_json_end_object(&j);
    cli_json_object(&j, "counts");
    cli_json_integer(&j, "source_vertices", r->ns);
    cli_json_integer(&j, "target_vertices", r->nt);
    cli_json_integer(&j, "shapes", r->shape_count);
    cli_json_integer(&j, "virtual_edges_detected", r->detected);
    cli_json_integer(&j, "virtual_edges_used", r->used_edges);
    cli_json_integer(&j, "unknowns", r->unknowns);
    cli_json_integer(&j, "factor_nonzeros", r->nonzeros);
    cli_json_integer(&j, "degenerate_triangles", r->degenerate);
    cli_json_integer(&j, "pins", r->pin_count);
    cli_json_end_object(&j);
    cli_json_object(&j, "seconds");
    cli_json_number(&j, "load", r->seconds.load);
    cli_json_number(&j, "detect", r->seconds.detect);
    cli_json_number(&j, "thin", r->seconds.thin);
    cli_json_number(&j, "create", r->seconds.create);
    cli_json_number(&j, "assemble_factorize", r->seconds.assemble);
    cli_json_number(&j, "solve_batch", r->seconds.solve);
    cli_json_number(&j, "solve_per_shape", r->seconds.solve / r->shape_count);
    cli_json_number(&j, "write", r->seconds.write);
    cli_json_number(&j, "measure", r->seconds.measure);
    cli_json_number(&j, "total", r->seconds.total);
    cli_json_end_object(&j);
    cli_json_array(&j, "shapes");
    for (uint32_t s = 0; s < r->shape_count; s++) {
        const shape_result *res = &r->results[s];
        cli_json_object(&j, NULL);
        cli_json_string(&j, "name", res->name);
        cli_json_string(&j, "source", r->paths[s]);
        if (r->measured) {
            cli_json_integer(&j, "source_intersecting_pairs", (int64_t)res->source_pairs);
            cli_json_integer(&j, "intersecting_pairs", (int64_t)res->pairs);
            cli_json_integer(&j, "new_intersecting_pairs", (int64_t)res->new_pairs);
            if (r->plain)
                cli_json_integer(&j, "plain_new_intersecting_pairs", (int64_t)res->plain_new_pairs);
        }
        if (res->by_part) {
            size_t table = (size_t)r->parts * r->parts;
            cli_json_array(&j, "part_pairs");
            for (uint32_t a = 0; a < r->parts; a++)
                for (uint32_t b = a; b < r->parts; b++) {
                    size_t i = (size_t)a * r->parts + b;
                    if (!res->by_part[i] && !res->by_part[table + i] && !res->by_part[3 * table + i])
                        continue;
                    cli_report_part_pair(&j, NULL, a, b, &r->part_names);
                    cli_json_integer(&j, "source_intersecting_pairs", (int64_t)res->by_part[i]);
                    cli_json_integer(&j, "intersecting_pairs", (int64_t)res->by_part[table + i]);
                    cli_json_integer(&j, "new_intersecting_pairs", (int64_t)res->by_part[2 * table + i]);
                    if (r->plain)
                        cli_json_integer(&j, "plain_new_intersecting_pairs", (int64_t)res->by_part[3 * table + i]);
                    cli_json_end_object(&j);
                }
            cli_json_end_array(&j);
        }
        if (o->have_opening) {
            cli_json_number(&j, "opening", res->opening);
            cli_json_number(&j, "source_opening", res->source_opening);
        }
        cli_json_end_object(&j);
    }
    cli_json_end_array(&j);
    return cli_report_close(&j, "transfer", o->report);
}

/* Over all shapes: the sum of cell i of part-pair table k (cell 0 of no table: the whole-head new
 * pairs, or with k 3 plain transfer's) and in *with how many shapes have any. */
static uint64_t sum_over_shapes(const run *r, int by_part, size_t k, size_t i, uint32_t *with)
{
    size_t table = (size_t)r->parts * r->parts;
    uint64_t sum = 0;
    *with = 0;
    for (uint32_t s = 0; s < r->shape_count; s++) {
        const shape_result *res = &r->results[s];
        uint64_t n = by_part ? res->by_part[k * table + i] : k == 3 ? res->plain_new_pairs : res->new_pairs;
        sum += n;
        *with += n != 0;
    }
    return sum;
}

/* With --compare-plain, plain transfer's figure beside the result's, ending the line. */
static void print_plain(const run *r, int by_part, size_t i)
{
    uint32_t with = 0;
    if (r->plain) {
        uint64_t plain = sum_over_shapes(r, by_part, 3, i, &with);
        printf("; plain transfer %llu in %u shapes", (unsigned long long)plain, with);
    }
    printf("\n");
}

/* The summary's intersecting pairs: with --parts naming skin and mouth_socket or eye_socket
 * ('# part N name'), skin's new pairs against each socket over all shapes and the shapes that have
 * them; otherwise (and said so with --parts) the whole-head total of new pairs. With --compare-plain,
 * plain transfer's beside them. */
static void print_pairs(const run *r)
{
    static const char *const sockets[] = {"mouth_socket", "eye_socket"};
    int32_t skin = cli_part_names_find(&r->part_names, "skin");
    size_t table = (size_t)r->parts * r->parts;
    int named = 0;
    for (size_t k = 0; skin >= 0 && (uint32_t)skin < r->parts && k < 2; k++) {
        int32_t socket = cli_part_names_find(&r->part_names, sockets[k]);
        if (socket < 0 || (uint32_t)socket >= r->parts)
            continue;
        size_t i = skin < socket ? (size_t)skin * r->parts + socket : (size_t)socket * r->parts + skin;
        uint32_t with = 0;
        uint64_t sum = sum_over_shapes(r, 1, 2, i, &with);
        char label[64];
        snprintf(label, sizeof label, "new skin/%s", sockets[k]);
        printf("%-24s %llu over all shapes (pairs absent from the source shape), in %u of %u shapes",
               label, (unsigned long long)sum, with, r->shape_count);
        for (uint32_t s = 0, listed = 0; s < r->shape_count && listed < 5; s++)
            if (r->results[s].by_part[2 * table + i]) {
                printf("%s %s %llu", listed++ ? "," : ":", r->results[s].name,
                       (unsigned long long)r->results[s].by_part[2 * table + i]);
            }
        printf("%s", with > 5 ? ", ..." : "");
        print_plain(r, 1, i);
        named++;
    }
    if (named)
        return;
    if (r->o.parts)
        printf("%-24s %s names no skin and mouth_socket or eye_socket part ('# part N name' lines, see "
               "docs/reports.md): the whole-head total\n", "parts", r->o.parts);
    uint32_t with = 0;
    uint64_t total = sum_over_shapes(r, 0, 2, 0, &with);
    printf("%-24s %llu over all shapes (pairs absent from the source shape)", "new intersecting pairs",
           (unsigned long long)total);
    print_plain(r, 0, 0);
}

static int run_command(int argc, char **argv)
{
    run r;
    memset(&r, 0, sizeof r);
    int code = parse(argc, argv, &r.o);
    if (code != 0)
        return code;
    cli_blas_one_thread();
    double start = cli_now();
    if ((code = cli_transfer_context("transfer", &r.o.t, &r.bar, &r.ctx)) != 0)
        goto done;
    r.bar.command = "transfer";
    r.bar.lines = !r.bar.enabled && !r.o.quiet;
    if (r.o.quiet)
        r.bar.enabled = 0;
    cli_progress_stage(&r.bar, "loading");
    if ((code = select_sources(&r)) != 0 || (code = check_first(&r)) != 0 ||
        (r.o.parts && (code = cli_part_names_read("transfer", r.o.parts, &r.part_names)) != 0) ||
        (code = load(&r)) != 0 || (r.gltf.target && (code = glb_character(&r, 0)) != 0))
        goto done;
    cli_gltf_scale_shapes(&r.gltf, r.source, (size_t)r.ns * r.shape_count); /* OBJ and glTF: one unit */
    r.seconds.load = cli_now() - start;
    double after_load = cli_now();
    if ((code = transfer(&r)) != 0 || (r.o.out && (code = write_results(&r)) != 0))
        goto done;
    double glb_start = cli_now();
    if (r.o.glb && (code = write_glb(&r)) != 0)
        goto done;
    r.seconds.write += cli_now() - glb_start;
    double transfer_seconds = cli_now() - after_load;
    if ((r.o.report || r.o.parts || r.o.have_opening) && (code = measure(&r)) != 0)
        goto done;
    r.seconds.total = cli_now() - start;
    printf("%-24s %u shapes, %u target vertices\n", "transferred", r.shape_count, r.nt);
    if (r.identity_skipped)
        printf("%-24s %u identity components of %s left out (--include 'identity*' takes them)\n", "skipped",
               r.identity_skipped, r.o.source_dir);
    if (r.retriangulated)
        printf("%-24s the target's own: the template retriangulated like it (same vertices)\n", "triangles");
    else if (r.o.triangle_pairs)
        printf("%-24s pairs from %s\n", "triangles", r.o.triangle_pairs);
    if (r.o.t.ve)
        printf("%-24s %lld %s, %lld used (%s, alpha %g)\n", "virtual edges", (long long)r.detected,
               r.o.t.ve_edges ? "read" : "detected", (long long)r.used_edges, cli_ve_mode_name(r.o.t.mode), r.o.t.alpha);
    printf("%-24s %s (--align %s%s): estimated scale %.6g, rotation %.4g degrees, translation (%.6g, %.6g, "
           "%.6g)\n",
           "alignment", r.alignment.applied ? "applied" : "not applied", cli_align_mode_name(r.o.t.align),
           r.o.t.align == VEBS_ALIGN_AUTO ? (r.alignment.applied ? ", clearly away from the identity"
                                                                 : ", near the identity")
                                          : "",
           r.alignment.scale, r.alignment.angle, r.alignment.translation[0], r.alignment.translation[1],
           r.alignment.translation[2]);
    printf("%-24s %lld unknowns, %lld factor nonzeros\n", "system", (long long)r.unknowns, (long long)r.nonzeros);
    /* The stages cover the run from the context's creation to the last measure: their sum is the wall
     * time but for the few statements between them. */
    double stages = r.seconds.load + r.seconds.create + r.seconds.detect + r.seconds.thin + r.seconds.assemble +
                    r.seconds.solve + r.seconds.write + r.seconds.measure;
    printf("%-24s load %.3f s, correspond %.3f s, detect %.3f s, assemble %.3f s, solve %.3f s (%.2f ms a "
           "shape), write %.3f s, measure %.3f s: %.3f s of %.3f s wall\n",
           "time", r.seconds.load, r.seconds.create, r.seconds.detect + r.seconds.thin, r.seconds.assemble,
           r.seconds.solve, 1e3 * r.seconds.solve / r.shape_count, r.seconds.write, r.seconds.measure, stages,
           r.seconds.total);
    printf("%-24s %.3f s after loading\n", "transfer total", transfer_seconds);
    if (r.measured)
        print_pairs(&r);
    if (r.o.out)
        printf("%-24s %s\n", "results in", r.o.out);
    if (r.o.glb)
        printf("%-24s %s (vebs view %s shows it)\n", "glTF", r.o.glb, r.o.glb);
    if (r.o.report && (code = write_report(&r)) == 0)
        printf("%-24s %s\n", "report", r.o.report);
done:
    run_free(&r);
    return code;
}

const cli_command cmd_transfer = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description = "  transfers every source blendshape (the same topology as S0) onto the target T (the same\n"
                   "  topology) by deformation transfer with virtual-edge constraints, and writes DIR/<name>.obj\n"
                   "  for each, written like T.obj. See docs/energy.md. The template may be a glTF file instead\n"
                   "  (--template T.glb: its mesh and morph targets), the target a glTF character (C.glb), which\n"
                   "  --glb OUT.glb writes again with the results added to its mesh (docs/gltf.md).\n",
    .notes = "  with --markers, intersecting pairs are counted against the target rest pose (the source's\n"
             "  triangles are not the target's), and --opening measures the result only\n",
    .unknown = "unknown option %s (see vebs transfer --help)",
    .unexpected = "unexpected argument '%s' (see vebs transfer --help)",
};
