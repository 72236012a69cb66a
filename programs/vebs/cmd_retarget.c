/*
 * vebs retarget: replays a performance captured on the template onto a target (its options: the
 * table OPTIONS below, which `vebs retarget --help` prints).
 *
 * The template's shapes are the OBJs of DIR (file-name order; the rest mesh is skipped if it is
 * there); DIR_OF_B holds the target's neutral as neutral.obj (or --target-rest) and one OBJ per template
 * shape under the template shape's file name. Frames are the OBJs of FRAMES_DIR in file-name order,
 * fitted in template weights (vebs_retarget_fit, in chunks continued with the previous weights), or
 * rows of a weights CSV. Each frame is synthesised on the target (vebs_blend_shapes) and written as
 * OUT/<frame>.obj like the target's rest file. With --parts, every frame's intersecting triangle pairs
 * between parts P and Q (default 0,2: ICT's skin and mouth socket) that the rest pose lacks are
 * counted on the source frame and on the target frame, and frames where the target has more are
 * reported.
 */
#include "cli_files.h"
#include "cli_gltf.h"
#include "cli_json.h"
#include "cli_messages.h"
#include "cli_options.h"
#include "cli_shared_options.h"
#include "cli_progress.h"
#include "cli_weights.h" /* W.csv lines */
#include "commands.h"
#include "vebs/vebs.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define COMMAND "retarget"
#define CHUNK 64 /* frames read, fitted and written at a time */

typedef struct {
    const char *source_rest, *source_dir, *target_dir, *target_rest, *frames_dir, *weights_csv, *out_dir;
    const char *csv_out, *glb, *parts, *target_parts, *report;
    double lambda, mu, fps;
    int has_lambda, has_mu;
    int32_t threads, part_p, part_q;
    cli_gltf_options gltf; /* --unit, --no-normals, --sparse */
} options;

typedef struct {
    char *name;
    double fit_rms; /* RMS distance of the frame from its fitted blend (NAN with --weights) */
    uint64_t source_pairs, target_pairs;
} frame_row;

typedef struct {
    vebs_context *ctx;
    vebs_mesh *a0, *b0;
    vebs_mesh **a, **b;
    char **shape_names; /* file stems */
    uint32_t n, nv_source, nv_target;
    char **frame_files;  /* --frames: full paths (NULL-terminated list) */
    uint32_t frame_count;
    frame_row *rows;
    double *weights;     /* frame_count x n */
    vebs_retarget *rt;
    vebs_intersector *source_isect, *target_isect;
    char *target_rest_path;
    double *chunk_frames, *source_frame, *target_frame;
} state;

static void state_free(state *s)
{
    vebs_intersector_destroy(s->source_isect);
    vebs_intersector_destroy(s->target_isect);
    vebs_retarget_destroy(s->rt);
    for (uint32_t i = 0; i < s->n; i++) {
        if (s->a)
            vebs_mesh_destroy(s->a[i]);
        if (s->b)
            vebs_mesh_destroy(s->b[i]);
        if (s->shape_names)
            free(s->shape_names[i]);
    }
    free(s->a), free(s->b), free(s->shape_names);
    vebs_mesh_destroy(s->a0);
    vebs_mesh_destroy(s->b0);
    cli_free_list(s->frame_files);
    for (uint32_t f = 0; s->rows && f < s->frame_count; f++)
        free(s->rows[f].name);
    free(s->rows), free(s->weights), free(s->target_rest_path);
    free(s->chunk_frames), free(s->source_frame), free(s->target_frame);
    vebs_context_destroy(s->ctx);
}

/* --part-pair P,Q */
static int take_part_pair(const char *command, const char *v, void *into)
{
    options *o = into;
    char *comma = strchr(v, ',');
    char p[32];
    if (comma == NULL || comma - v >= (ptrdiff_t)sizeof p)
        return cli_usage_error(command, "--part-pair needs two part numbers P,Q, not '%s'", v);
    memcpy(p, v, (size_t)(comma - v));
    p[comma - v] = '\0';
    if (cli_parse_i32(p, &o->part_p) != 0 || cli_parse_i32(comma + 1, &o->part_q) != 0 || o->part_p < 0 ||
        o->part_q < 0)
        return cli_usage_error(command, "--part-pair needs two part numbers P,Q, not '%s'", v);
    return 0;
}

#define NUMBER_OPTION(option, letter, field, flag, text)                                                  \
    {.kind = CLI_F64, .name = option, .value = letter, .help = text, .offset = offsetof(options, field),  \
     .given = flag, .min = -INFINITY, .max = INFINITY, .invalid = option " needs a number, not '%s'"}

static const cli_option OPTIONS[] = {
    {.kind = CLI_TEXT, .name = "--source-rest", .value = "A0.obj", .flags = CLI_REQUIRED,
     .help = "the template's neutral", .offset = offsetof(options, source_rest)},
    {.kind = CLI_TEXT, .name = "--source-dir", .value = "DIR", .flags = CLI_REQUIRED,
     .help = "the template's blendshapes (every OBJ but the rest mesh), name order",
     .offset = offsetof(options, source_dir)},
    {.kind = CLI_TEXT, .name = "--target-dir", .value = "DIR_OF_B", .flags = CLI_REQUIRED,
     .help = "the target's neutral.obj and one OBJ per template shape, same names",
     .offset = offsetof(options, target_dir)},
    {.kind = CLI_TEXT, .name = "--target-rest", .value = "B0.obj",
     .help = "the target's neutral, when it is not DIR_OF_B/neutral.obj", .offset = offsetof(options, target_rest)},
    {.kind = CLI_TEXT, .name = "--frames", .value = "FRAMES_DIR", .flags = CLI_REQUIRED,
     .help = "the performance: OBJs on the template, in file-name order", .offset = offsetof(options, frames_dir)},
    {.kind = CLI_TEXT, .name = "--weights", .value = "W.csv", .flags = CLI_REQUIRED | CLI_OR,
     .help = "or its weights: first line frame,<shape>,..., then <frame>,<w>,... (missing shape columns mean 0)",
     .offset = offsetof(options, weights_csv)},
    {.kind = CLI_TEXT, .name = "--out", .value = "DIR", .flags = CLI_REQUIRED,
     .help = "the target frames, OUT/<frame>.obj", .offset = offsetof(options, out_dir)},
    {.kind = CLI_TEXT, .name = "--csv", .value = "W_OUT.csv", .help = "write the fitted weights in the same format",
     .offset = offsetof(options, csv_out)},
    {.kind = CLI_TEXT, .name = "--glb", .value = "OUT.glb",
     .help = "write the target with one morph target per shape and the weights as an animation at --fps F "
             "frames per second",
     .offset = offsetof(options, glb)},
    {.kind = CLI_F64, .name = "--fps", .value = "F", .help = "the animation's frames per second (default 30)",
     .offset = offsetof(options, fps), .min = DBL_TRUE_MIN, .max = INFINITY, /* positive */
     .invalid = "--fps needs a number, not '%s'", .outside = "--fps must be positive, not '%s'"},
    CLI_GLTF_OPTIONS(options, gltf),
    NUMBER_OPTION("--lambda", "L", lambda, CLI_GIVEN(options, has_lambda), NULL),
    NUMBER_OPTION("--mu", "M", mu, CLI_GIVEN(options, has_mu),
                  "ridge and temporal weights of the fit (defaults 1e-7, 1e-6; see docs/retargeting.md)"),
    {.kind = CLI_TEXT, .name = "--parts", .value = "PARTS.txt",
     .help = "per-vertex part labels of the template: count the intersecting triangle pairs between two parts "
             "that the rest pose lacks, per frame",
     .offset = offsetof(options, parts)},
    {.kind = CLI_TEXT, .name = "--target-parts", .value = "FILE",
     .help = "the target's labels (default: --parts, same topology)", .offset = offsetof(options, target_parts)},
    {.kind = CLI_CUSTOM, .name = "--part-pair", .value = "P,Q",
     .help = "the two parts (default 0,2: ICT skin against mouth socket)", .take = take_part_pair},
    CLI_THREADS_OPTION(options, threads),
    {.kind = CLI_TEXT, .name = "--report", .value = "R.json",
     .help = "counts, parameters, timings and per-frame figures", .offset = offsetof(options, report)},
};

static int parse_options(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    cli_gltf_defaults(&o->gltf);
    o->fps = 30;
    o->part_p = 0, o->part_q = 2;
    int code = cli_parse(&cmd_retarget, argc, argv, o);
    if (code != 0)
        return code;
    if (!o->source_rest || !o->source_dir || !o->target_dir || !o->out_dir)
        return cli_usage_error(COMMAND, "--source-rest, --source-dir, --target-dir and --out are required");
    if (!o->frames_dir == !o->weights_csv)
        return cli_usage_error(COMMAND, "give exactly one of --frames FRAMES_DIR and --weights W.csv");
    return 0;
}

static int same_file(const char *a, const char *b)
{
    struct stat x, y;
    return stat(a, &x) == 0 && stat(b, &y) == 0 && x.st_dev == y.st_dev && x.st_ino == y.st_ino;
}

static int load_mesh(state *s, const char *path, vebs_mesh **out)
{
    int32_t status = vebs_obj_read(s->ctx, path, out);
    return status < 0 ? cli_fail(COMMAND, path, status) : 0;
}

/* The template's rest and shapes, and the target's rest and one shape per template shape. */
static int load_shapes(state *s, const options *o)
{
    if (load_mesh(s, o->source_rest, &s->a0))
        return 1;
    s->nv_source = cli_vertex_count(s->a0);
    char **files = cli_list_obj(o->source_dir);
    if (files == NULL) {
        fprintf(stderr, "vebs %s: cannot read the folder %s: %s\n", COMMAND, o->source_dir, strerror(errno));
        return 1;
    }
    uint32_t count = 0;
    for (char **p = files; *p; p++)
        count++;
    s->a = calloc(count + 1, sizeof *s->a);
    s->b = calloc(count + 1, sizeof *s->b);
    s->shape_names = calloc(count + 1, sizeof *s->shape_names);
    if (!s->a || !s->b || !s->shape_names) {
        cli_free_list(files);
        fprintf(stderr, "vebs %s: out of memory\n", COMMAND);
        return 1;
    }
    s->target_rest_path = o->target_rest ? strdup(o->target_rest) : cli_join(o->target_dir, "neutral.obj");
    if (load_mesh(s, s->target_rest_path, &s->b0)) {
        cli_free_list(files);
        return 1;
    }
    s->nv_target = cli_vertex_count(s->b0);
    int rc = 0;
    for (char **p = files; *p && rc == 0; p++) {
        if (same_file(*p, o->source_rest))
            continue;
        uint32_t i = s->n++;
        s->shape_names[i] = cli_stem(*p);
        char file[4096];
        snprintf(file, sizeof file, "%s/%s.obj", o->target_dir, s->shape_names[i]);
        if ((rc = load_mesh(s, *p, &s->a[i])) != 0 || (rc = load_mesh(s, file, &s->b[i])) != 0)
            break;
        if (cli_vertex_count(s->a[i]) != s->nv_source) {
            fprintf(stderr, "vebs %s: %s has %u vertices, but the template rest %s has %u\n", COMMAND, *p,
                    cli_vertex_count(s->a[i]), o->source_rest, s->nv_source);
            rc = 1;
        } else if (cli_vertex_count(s->b[i]) != s->nv_target) {
            fprintf(stderr, "vebs %s: %s has %u vertices, but the target rest %s has %u\n", COMMAND, file,
                    cli_vertex_count(s->b[i]), s->target_rest_path, s->nv_target);
            rc = 1;
        }
    }
    cli_free_list(files);
    if (rc == 0 && s->n == 0) {
        fprintf(stderr, "vebs %s: %s holds no template shape (no OBJ besides the rest mesh)\n", COMMAND, o->source_dir);
        rc = 1;
    }
    return rc;
}

/* ---- weights CSV ------------------------------------------------------------------------------ */

/* Reads W.csv: header "frame,<shape>,...", rows "<frame>,<w>,..."; shape columns are matched by name
 * (a template shape without a column gets 0). */
static int read_weights(state *s, const char *path)
{
    char *text = cli_read_text(path);
    if (text == NULL) {
        if (errno == ENOMEM)
            fprintf(stderr, "vebs %s: out of memory reading %s\n", COMMAND, path);
        else
            fprintf(stderr, "vebs %s: cannot open %s: %s\n", COMMAND, path, strerror(errno));
        return 1;
    }
    int rc = 0;
    uint32_t columns = 0, line_no = 0, field_capacity = s->n + 2;
    int32_t *column_shape = NULL; /* shape of each header column (column 0: the frame name) */
    char **fields = malloc(field_capacity * sizeof *fields);
    size_t row_capacity = 0;
    for (char *line = text, *next; rc == 0 && line && *line; line = next) {
        next = strchr(line, '\n');
        if (next)
            *next++ = '\0';
        line_no++;
        char *probe = line;
        while (*probe == ' ' || *probe == '\t' || *probe == '\r')
            probe++;
        if (*probe == '\0')
            continue; /* blank line */
        uint32_t count = cli_weights_split(line, fields, field_capacity);
        if (column_shape == NULL) {
            if (count > field_capacity || count < 1) {
                fprintf(stderr, "vebs %s: %s line %u: the header has %u columns, but there are only %u template "
                        "shapes\n", COMMAND, path, line_no, count > 0 ? count - 1 : 0, s->n);
                rc = 1;
                break;
            }
            columns = count;
            column_shape = malloc(columns * sizeof *column_shape);
            for (uint32_t c = 1; column_shape && c < columns && rc == 0; c++) {
                column_shape[c] = -1;
                for (uint32_t i = 0; i < s->n; i++)
                    if (strcmp(fields[c], s->shape_names[i]) == 0)
                        column_shape[c] = (int32_t)i;
                for (uint32_t d = 1; d < c && column_shape[c] >= 0; d++)
                    if (column_shape[d] == column_shape[c]) {
                        fprintf(stderr, "vebs %s: %s line %u: shape '%s' has two columns (%u and %u)\n", COMMAND,
                                path, line_no, fields[c], d + 1, c + 1);
                        rc = 1;
                    }
                if (column_shape[c] < 0 && rc == 0) {
                    fprintf(stderr, "vebs %s: %s line %u, column %u: '%s' is not a template shape (no %s.obj in "
                            "the source folder)\n", COMMAND, path, line_no, c + 1, fields[c], fields[c]);
                    rc = 1;
                }
            }
            continue;
        }
        if (count != columns) {
            fprintf(stderr, "vebs %s: %s line %u has %u fields, but the header has %u\n", COMMAND, path, line_no,
                    count, columns);
            rc = 1;
            break;
        }
        if (s->frame_count == row_capacity) {
            row_capacity = row_capacity ? 2 * row_capacity : 256;
            frame_row *rows = realloc(s->rows, row_capacity * sizeof *rows);
            double *w = rows ? realloc(s->weights, row_capacity * s->n * sizeof *w) : NULL;
            if (rows)
                s->rows = rows;
            if (w)
                s->weights = w;
            if (!rows || !w) {
                fprintf(stderr, "vebs %s: out of memory reading %s\n", COMMAND, path);
                rc = 1;
                break;
            }
        }
        uint32_t t = s->frame_count;
        double *w = s->weights + (size_t)t * s->n;
        memset(&s->rows[t], 0, sizeof s->rows[t]);
        memset(w, 0, s->n * sizeof *w);
        s->rows[t].name = strdup(fields[0]);
        s->rows[t].fit_rms = NAN;
        s->frame_count++;
        if (fields[0][0] == '\0' || strchr(fields[0], '/')) {
            fprintf(stderr, "vebs %s: %s line %u: '%s' cannot name an output file\n", COMMAND, path, line_no,
                    fields[0]);
            rc = 1;
        }
        for (uint32_t c = 1; c < columns && rc == 0; c++)
            if (cli_parse_f64(fields[c], &w[column_shape[c]]) != 0) {
                fprintf(stderr, "vebs %s: %s line %u, column %u: '%s' is not a number\n", COMMAND, path, line_no,
                        c + 1, fields[c]);
                rc = 1;
            }
    }
    if (rc == 0 && column_shape == NULL) {
        fprintf(stderr, "vebs %s: %s is empty (expected a header line frame,<shape>,...)\n", COMMAND, path);
        rc = 1;
    }
    if (rc == 0 && s->frame_count == 0) {
        fprintf(stderr, "vebs %s: %s has a header but no frame rows\n", COMMAND, path);
        rc = 1;
    }
    free(column_shape);
    free(fields);
    free(text);
    return rc;
}

/* The shortest of %.15g / %.17g that reads back to the same double. */
static void format_weight(double w, char *buffer, size_t size)
{
    snprintf(buffer, size, "%.15g", w);
    if (strtod(buffer, NULL) != w)
        snprintf(buffer, size, "%.17g", w);
}

static int write_weights(const state *s, const char *path)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        fprintf(stderr, "vebs %s: cannot write %s: %s\n", COMMAND, path, strerror(errno));
        return 1;
    }
    fputs("frame", f);
    for (uint32_t i = 0; i < s->n; i++)
        fprintf(f, ",%s", s->shape_names[i]);
    fputc('\n', f);
    for (uint32_t t = 0; t < s->frame_count; t++) {
        fputs(s->rows[t].name, f);
        for (uint32_t i = 0; i < s->n; i++) {
            char number[40];
            format_weight(s->weights[(size_t)t * s->n + i], number, sizeof number);
            fprintf(f, ",%s", number);
        }
        fputc('\n', f);
    }
    if (fclose(f) != 0) {
        fprintf(stderr, "vebs %s: writing %s failed\n", COMMAND, path);
        return 1;
    }
    return 0;
}

/* ---- per-frame work ----------------------------------------------------------------------------- */

static int32_t *read_labels(const char *path, uint32_t expected, const char *what)
{
    uint32_t count = 0;
    int32_t status = vebs_labels_read(NULL, path, NULL, 0, &count);
    if (status < 0) {
        cli_fail(COMMAND, path, status);
        return NULL;
    }
    if (count != expected) {
        fprintf(stderr, "vebs %s: %s has %u labels, but the %s has %u vertices\n", COMMAND, path, count, what,
                expected);
        return NULL;
    }
    int32_t *labels = malloc((count ? count : 1) * sizeof *labels);
    if (labels && (status = vebs_labels_read(NULL, path, labels, count, &count)) < 0) {
        cli_fail(COMMAND, path, status);
        free(labels);
        return NULL;
    }
    return labels;
}

static int setup_intersectors(state *s, const options *o)
{
    int32_t *source_labels = read_labels(o->parts, s->nv_source, "template");
    int32_t *target_labels = source_labels ? read_labels(o->target_parts ? o->target_parts : o->parts, s->nv_target,
                                                         "target") : NULL;
    int32_t status = VEBS_OK;
    if (target_labels) {
        if ((status = vebs_intersector_create(s->ctx, s->a0, &s->source_isect)) < 0 ||
            (status = vebs_intersector_set_labels(s->source_isect, source_labels, s->nv_source)) < 0 ||
            (status = vebs_intersector_create(s->ctx, s->b0, &s->target_isect)) < 0 ||
            (status = vebs_intersector_set_labels(s->target_isect, target_labels, s->nv_target)) < 0)
            cli_fail(COMMAND, "setting up the intersection counts", status);
    }
    int ok = target_labels != NULL && status >= 0;
    free(source_labels);
    free(target_labels);
    return ok ? 0 : 1;
}

static int32_t new_pairs(vebs_intersector *is, const double *positions, uint32_t nv, const options *o,
                         uint64_t *count)
{
    int32_t status = vebs_intersector_update(is, positions, nv, 24, VEBS_TYPE_FLOAT64);
    return status < 0 ? status : vebs_intersector_count(is, o->part_p, o->part_q, 1, count);
}

/* Frame t: the source frame (given, or blended from the CSV weights), the target frame, its OBJ, its
 * fit residual and intersection counts. */
static int replay_frame(state *s, const options *o, uint32_t t, const double *given, double *seconds)
{
    const double *w = s->weights + (size_t)t * s->n;
    frame_row *row = &s->rows[t];
    double t0 = cli_now();
    int32_t status = vebs_blend_shapes(s->a0, (const vebs_mesh *const *)s->a, s->n, w, s->n, s->source_frame,
                                       s->nv_source, 24, VEBS_TYPE_FLOAT64);
    if (status >= 0)
        status = vebs_blend_shapes(s->b0, (const vebs_mesh *const *)s->b, s->n, w, s->n, s->target_frame, s->nv_target,
                                   24, VEBS_TYPE_FLOAT64);
    if (status < 0)
        return cli_fail(COMMAND, row->name, status);
    if (given) {
        double sum = 0;
        for (size_t k = 0; k < 3 * (size_t)s->nv_source; k++)
            sum += (given[k] - s->source_frame[k]) * (given[k] - s->source_frame[k]);
        row->fit_rms = sqrt(sum / s->nv_source);
    }
    char name[4096];
    snprintf(name, sizeof name, "%s/%s.obj", o->out_dir, row->name);
    vebs_mesh *m = NULL;
    status = vebs_mesh_with_positions(s->b0, s->target_frame, s->nv_target, 24, VEBS_TYPE_FLOAT64, &m);
    if (status >= 0)
        status = vebs_obj_write_like(m, s->target_rest_path, name, 0);
    vebs_mesh_destroy(m);
    if (status < 0)
        return cli_fail(COMMAND, name, status);
    seconds[1] += cli_now() - t0;
    if (s->source_isect) {
        t0 = cli_now();
        status = new_pairs(s->source_isect, given ? given : s->source_frame, s->nv_source, o, &row->source_pairs);
        if (status >= 0)
            status = new_pairs(s->target_isect, s->target_frame, s->nv_target, o, &row->target_pairs);
        if (status < 0)
            return cli_fail(COMMAND, row->name, status);
        seconds[2] += cli_now() - t0;
    }
    return 0;
}

/* Frames from FRAMES_DIR, CHUNK at a time: read, fit (continuing from the previous chunk's last
 * weights), replay. */
static int run_frames(state *s, const options *o, double *seconds)
{
    s->frame_files = cli_list_obj(o->frames_dir);
    if (s->frame_files == NULL) {
        fprintf(stderr, "vebs %s: cannot read the folder %s: %s\n", COMMAND, o->frames_dir, strerror(errno));
        return 1;
    }
    uint32_t count = 0;
    for (char **p = s->frame_files; *p; p++)
        count++;
    if (count == 0) {
        fprintf(stderr, "vebs %s: %s holds no OBJ frame\n", COMMAND, o->frames_dir);
        return 1;
    }
    s->rows = calloc(count, sizeof *s->rows);
    s->weights = malloc((size_t)count * s->n * sizeof *s->weights);
    s->chunk_frames = malloc((size_t)CHUNK * 3 * s->nv_source * sizeof *s->chunk_frames);
    if (!s->rows || !s->weights || !s->chunk_frames) {
        fprintf(stderr, "vebs %s: out of memory\n", COMMAND);
        return 1;
    }
    s->frame_count = count;
    for (uint32_t t = 0; t < count; t++) {
        s->rows[t].name = cli_stem(s->frame_files[t]);
        if (s->rows[t].name == NULL) {
            fprintf(stderr, "vebs %s: out of memory\n", COMMAND);
            return 1;
        }
    }
    size_t frame_doubles = 3 * (size_t)s->nv_source;
    for (uint32_t first = 0; first < count; first += CHUNK) {
        uint32_t chunk = count - first < CHUNK ? count - first : CHUNK;
        double t0 = cli_now();
        for (uint32_t k = 0; k < chunk; k++) {
            const char *path = s->frame_files[first + k];
            vebs_mesh *m = NULL;
            if (load_mesh(s, path, &m))
                return 1;
            uint32_t nv = cli_vertex_count(m);
            int32_t status = nv == s->nv_source ? vebs_mesh_copy_positions(m, s->chunk_frames + k * frame_doubles,
                                                                           nv, 24, VEBS_TYPE_FLOAT64) : VEBS_OK;
            vebs_mesh_destroy(m);
            if (nv != s->nv_source) {
                fprintf(stderr, "vebs %s: frame %s has %u vertices, but the template has %u\n", COMMAND, path, nv,
                        s->nv_source);
                return 1;
            }
            if (status < 0)
                return cli_fail(COMMAND, path, status);
        }
        seconds[3] += cli_now() - t0;
        t0 = cli_now();
        int32_t status = vebs_retarget_fit(s->rt, chunk, s->chunk_frames, s->nv_source, frame_doubles * 8, 24,
                                           VEBS_TYPE_FLOAT64, first ? s->weights + (size_t)(first - 1) * s->n : NULL,
                                           s->weights + (size_t)first * s->n, (uint64_t)chunk * s->n);
        if (status < 0)
            return cli_fail(COMMAND, "fitting the frames", status);
        if (status > 0)
            fprintf(stderr, "vebs %s: warning: %s: %s\n", COMMAND, vebs_status_string(status), vebs_last_error_message());
        seconds[0] += cli_now() - t0;
        for (uint32_t k = 0; k < chunk; k++)
            if (replay_frame(s, o, first + k, s->chunk_frames + k * frame_doubles, seconds))
                return 1;
    }
    return 0;
}

static int write_glb(const state *s, const options *o)
{
    vebs_gltf *g = NULL;
    double *positions = malloc(3 * (size_t)s->nv_target * sizeof *positions);
    double *times = malloc(s->frame_count * sizeof *times);
    int32_t status = positions && times ? cli_gltf_create(s->ctx, s->b0, s->target_rest_path, "vebs retarget", &o->gltf, &g)
                                        : VEBS_ERROR_OUT_OF_MEMORY;
    for (uint32_t i = 0; i < s->n && status >= 0; i++) {
        status = vebs_mesh_copy_positions(s->b[i], positions, s->nv_target, 24, VEBS_TYPE_FLOAT64);
        if (status >= 0)
            status = vebs_gltf_add_morph(g, s->shape_names[i], positions, s->nv_target, 24, VEBS_TYPE_FLOAT64);
    }
    for (uint32_t t = 0; times && t < s->frame_count; t++)
        times[t] = t / o->fps;
    if (status >= 0)
        status = vebs_gltf_set_animation(g, "performance", times, s->frame_count, s->weights, s->n);
    if (status >= 0)
        status = vebs_gltf_write(g, o->glb);
    vebs_gltf_destroy(g);
    free(positions);
    free(times);
    return status < 0 ? cli_fail(COMMAND, o->glb, status) : 0;
}

static int write_report(const state *s, const options *o, const double *seconds, uint32_t penetrating)
{
    cli_json j;
    if (cli_report_open(&j, COMMAND, o->report) != 0)
        return 1;
    cli_json_object(&j, "inputs");
    cli_json_string(&j, "source_rest", o->source_rest);
    cli_json_string(&j, "source_dir", o->source_dir);
    cli_json_string(&j, "target_dir", o->target_dir);
    if (o->frames_dir)
        cli_json_string(&j, "frames", o->frames_dir);
    else
        cli_json_string(&j, "weights", o->weights_csv);
    cli_json_end_object(&j);
    cli_json_object(&j, "counts");
    cli_json_integer(&j, "frames", s->frame_count);
    cli_json_integer(&j, "shapes", s->n);
    cli_json_integer(&j, "source_vertices", s->nv_source);
    cli_json_integer(&j, "target_vertices", s->nv_target);
    if (s->source_isect)
        cli_json_integer(&j, "penetrating_frames", penetrating);
    cli_json_end_object(&j);
    cli_json_object(&j, "options");
    if (s->rt) {
        double lambda = 0, mu = 0;
        vebs_retarget_get_f64(s->rt, VEBS_RETARGET_LAMBDA, &lambda);
        vebs_retarget_get_f64(s->rt, VEBS_RETARGET_MU, &mu);
        cli_json_number(&j, "lambda", lambda);
        cli_json_number(&j, "mu", mu);
    }
    cli_json_integer(&j, "threads", o->threads);
    cli_json_end_object(&j);
    if (s->source_isect) { /* the pair the frames' counts are of */
        cli_report_part_pair(&j, "between", o->part_p, o->part_q, NULL);
        cli_json_end_object(&j);
    }
    cli_json_object(&j, "seconds");
    cli_json_number(&j, "load", seconds[3]);
    cli_json_number(&j, "fit", seconds[0]);
    cli_json_number(&j, "synthesise_and_write", seconds[1]);
    cli_json_number(&j, "intersect", seconds[2]);
    cli_json_number(&j, "total", seconds[4]);
    cli_json_end_object(&j);
    cli_json_array(&j, "frames");
    for (uint32_t t = 0; t < s->frame_count; t++) {
        const frame_row *r = &s->rows[t];
        cli_json_object(&j, NULL);
        cli_json_string(&j, "name", r->name);
        if (o->frames_dir)
            cli_json_number(&j, "fit_rms", r->fit_rms);
        if (s->source_isect) {
            cli_json_integer(&j, "source_new_intersecting_pairs", (int64_t)r->source_pairs);
            cli_json_integer(&j, "new_intersecting_pairs", (int64_t)r->target_pairs);
            cli_json_integer(&j, "penetrates", r->target_pairs > r->source_pairs);
        }
        cli_json_end_object(&j);
    }
    cli_json_end_array(&j);
    return cli_report_close(&j, COMMAND, o->report);
}

static int run(state *s, const options *o)
{
    double start = cli_now(), seconds[5] = {0}; /* fit, synthesise+write, intersect, load, total */
    int32_t status;
    if ((status = vebs_context_create(&s->ctx)) < 0)
        return cli_fail(COMMAND, "context", status);
    if ((status = vebs_context_set_i32(s->ctx, VEBS_CONTEXT_THREADS, o->threads)) < 0)
        return cli_fail(COMMAND, "--threads", status);
    if (load_shapes(s, o))
        return 1;
    if (cli_make_dir(o->out_dir) != 0) {
        fprintf(stderr, "vebs %s: cannot create the folder %s: %s\n", COMMAND, o->out_dir, strerror(errno));
        return 1;
    }
    if (o->parts && setup_intersectors(s, o))
        return 1;
    s->source_frame = malloc(3 * (size_t)s->nv_source * sizeof *s->source_frame);
    s->target_frame = malloc(3 * (size_t)s->nv_target * sizeof *s->target_frame);
    if (!s->source_frame || !s->target_frame) {
        fprintf(stderr, "vebs %s: out of memory\n", COMMAND);
        return 1;
    }
    seconds[3] = cli_now() - start;
    if (o->frames_dir) {
        if ((status = vebs_retarget_create(s->ctx, s->a0, (const vebs_mesh *const *)s->a, s->n, &s->rt)) < 0)
            return cli_fail(COMMAND, "building the template basis", status);
        if (o->has_lambda && (status = vebs_retarget_set_f64(s->rt, VEBS_RETARGET_LAMBDA, o->lambda)) < 0)
            return cli_fail(COMMAND, "--lambda", status);
        if (o->has_mu && (status = vebs_retarget_set_f64(s->rt, VEBS_RETARGET_MU, o->mu)) < 0)
            return cli_fail(COMMAND, "--mu", status);
        if (run_frames(s, o, seconds))
            return 1;
    } else {
        if (o->has_lambda || o->has_mu)
            fprintf(stderr, "vebs %s: note: --lambda and --mu only apply to --frames (weights are given)\n", COMMAND);
        if (read_weights(s, o->weights_csv))
            return 1;
        for (uint32_t t = 0; t < s->frame_count; t++)
            if (replay_frame(s, o, t, NULL, seconds))
                return 1;
    }
    if (o->csv_out && write_weights(s, o->csv_out))
        return 1;
    if (o->glb && write_glb(s, o))
        return 1;
    uint32_t penetrating = 0;
    for (uint32_t t = 0; t < s->frame_count; t++)
        penetrating += s->rows[t].target_pairs > s->rows[t].source_pairs;
    seconds[4] = cli_now() - start;
    if (o->report && write_report(s, o, seconds, penetrating))
        return 1;
    printf("%u frames, %u shapes: %u target frames written to %s\n", s->frame_count, s->n, s->frame_count, o->out_dir);
    if (s->rt)
        printf("fit: %.3f s (%.0f frames/s)\n", seconds[0], seconds[0] > 0 ? s->frame_count / seconds[0] : 0.0);
    if (s->source_isect) {
        printf("frames where the target has more new part %d / part %d intersecting pairs than the source: %u",
               o->part_p, o->part_q, penetrating);
        for (uint32_t t = 0, shown = 0; t < s->frame_count && shown < 10; t++)
            if (s->rows[t].target_pairs > s->rows[t].source_pairs)
                printf("%s%s", shown++ ? ", " : " (", s->rows[t].name);
        printf("%s\n", penetrating > 10 ? ", ...)" : penetrating ? ")" : "");
    }
    return 0;
}

static int run_command(int argc, char **argv)
{
    options o;
    int rc = parse_options(argc, argv, &o);
    if (rc != 0)
        return rc;
    state s;
    memset(&s, 0, sizeof s);
    rc = run(&s, &o);
    state_free(&s);
    return rc;
}

const cli_command cmd_retarget = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description =
        "  fits each frame of a performance on the template in template blendshape weights and replays\n"
        "  it on the target: OUT/<frame>.obj, written like the target's rest file\n",
    .unknown = "unknown option '%s' (see vebs retarget --help)",
};
