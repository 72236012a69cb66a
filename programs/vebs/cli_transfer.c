#include "cli_transfer.h"
#include "cli_messages.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const cli_choice CLI_VE_SWITCH[] = {{"on", 1}, {"off", 0}, {NULL, 0}};
const cli_choice CLI_VE_MODES[] = {{"gradient", VEBS_VE_MODE_GRADIENT},
                                   {"source-relative", VEBS_VE_MODE_SOURCE_RELATIVE},
                                   {"closing-relative", VEBS_VE_MODE_CLOSING_RELATIVE},
                                   {"one-sided", VEBS_VE_MODE_ONE_SIDED},
                                   {NULL, 0}};
const cli_choice CLI_ALIGN_MODES[] = {
    {"auto", VEBS_ALIGN_AUTO}, {"none", VEBS_ALIGN_NONE}, {"always", VEBS_ALIGN_ALWAYS}, {NULL, 0}};

const char *cli_align_mode_name(int32_t align)
{
    for (const cli_choice *c = CLI_ALIGN_MODES; c->word; c++)
        if (c->number == align)
            return c->word;
    return "?";
}

void cli_transfer_defaults(cli_transfer_options *o)
{
    memset(o, 0, sizeof *o);
    o->ve = 1, o->mode = VEBS_VE_MODE_CLOSING_RELATIVE, o->alpha = 1, o->eps = 1e-3, o->align = VEBS_ALIGN_AUTO;
    cli_detection_defaults(&o->detection);
    o->default_thin_edges = CLI_DEFAULT_THIN_EDGES;
}

int cli_transfer_check(const char *command, const cli_transfer_options *o)
{
    if (o->ve_edges && (o->detection.have_tau_d || o->detection.have_thin))
        return cli_usage_error(command, "--ve-edges replaces detection: drop --tau-d and --thin");
    return 0;
}

const char *cli_ve_mode_name(int32_t mode)
{
    for (const cli_choice *c = CLI_VE_MODES; c->word; c++)
        if (c->number == mode)
            return c->word;
    return "closing-relative";
}

int cli_transfer_vedges(const char *command, vebs_context *ctx, const vebs_mesh *target,
                        const cli_transfer_options *o, vebs_vedges **out, cli_vedges_info *info)
{
    int32_t status;
    const char *what = "virtual edges";
    memset(info, 0, sizeof *info);
    *out = NULL;
    double t0 = cli_now();
    if (o->ve_edges) {
        what = o->ve_edges;
        if ((status = vebs_vedges_read(ctx, target, o->ve_edges, out)) < 0)
            return cli_fail(command, what, status);
        vebs_vedges_get_i64(*out, VEBS_VE_EDGE_COUNT, &info->detected);
        info->detect_seconds = cli_now() - t0;
        return 0;
    }
    const cli_detection_options *d = &o->detection;
    info->tau_d = d->tau_d;
    if (!d->have_tau_d && (status = vebs_vedges_estimate_tau_d_auto(target, &info->tau_d)) < 0)
        return cli_fail(command, "tau_d", status);
    if ((status = vebs_vedges_create(ctx, target, out)) < 0 ||
        (what = "--tau-d", status = vebs_vedges_set_f64(*out, VEBS_VE_TAU_D, info->tau_d)) < 0 ||
        (what = "--tau-f", status = vebs_vedges_set_f64(*out, VEBS_VE_TAU_F, d->tau_f)) < 0 ||
        (what = "--per-vertex", status = vebs_vedges_set_i32(*out, VEBS_VE_PER_VERTEX, d->per_vertex)) < 0 ||
        (what = "detection", status = vebs_vedges_detect(*out)) < 0)
        return cli_fail(command, what, status);
    vebs_vedges_get_i64(*out, VEBS_VE_EDGE_COUNT, &info->detected);
    double t1 = cli_now();
    info->detect_seconds = t1 - t0;
    double h = 0;
    vebs_mesh_get_f64(target, VEBS_MESH_MEAN_EDGE_LENGTH, &h);
    info->thin = d->have_thin ? d->thin : o->default_thin_edges * h;
    if (info->thin > 0 && (status = vebs_vedges_thin(*out, info->thin)) < 0)
        return cli_fail(command, "--thin", status);
    info->thin_seconds = cli_now() - t1;
    return 0;
}

static int read_pins(const char *command, vebs_context *ctx, vebs_solver *solver, const char *path, int64_t *pin_count)
{
    uint32_t count = 0;
    int32_t status = vebs_labels_read(ctx, path, NULL, 0, &count);
    int32_t *values = status == VEBS_OK ? malloc(((size_t)count + 1) * sizeof *values) : NULL;
    if (status == VEBS_OK && values == NULL)
        status = VEBS_ERROR_OUT_OF_MEMORY;
    if (status == VEBS_OK)
        status = vebs_labels_read(ctx, path, values, count, &count);
    for (uint32_t i = 0; status == VEBS_OK && i < count; i++)
        if (values[i] < 0) {
            free(values);
            return cli_usage_error(command, "%s: entry %u is %d, not a vertex index", path, i + 1, values[i]);
        }
    if (status == VEBS_OK)
        status = vebs_solver_set_pins(solver, (const uint32_t *)values, count);
    free(values);
    *pin_count = count;
    return status < 0 ? cli_fail(command, path, status) : 0;
}

int cli_transfer_configure(const char *command, vebs_context *ctx, vebs_solver *solver, const vebs_vedges *ve,
                           const cli_transfer_options *o, int64_t *pin_count)
{
    int32_t status;
    const char *what = "--alpha";
    *pin_count = 0;
    if ((what = "--align", status = vebs_solver_set_i32(solver, VEBS_SOLVER_ALIGN, o->align)) < 0 ||
        (what = "--alpha", status = vebs_solver_set_f64(solver, VEBS_SOLVER_ALPHA, o->alpha)) < 0 ||
        (what = "--eps", status = vebs_solver_set_f64(solver, VEBS_SOLVER_EPS, o->eps)) < 0 ||
        (what = "--ve-mode", status = vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, o->mode)) < 0 ||
        (what = "--ve-floor", status = o->have_floor ? vebs_solver_set_f64(solver, VEBS_SOLVER_VE_FLOOR, o->ve_floor)
                                                     : VEBS_OK) < 0 ||
        (what = "virtual edges", status = vebs_solver_set_vedges(solver, o->ve ? ve : NULL)) < 0)
        return cli_fail(command, what, status);
    return o->pins ? read_pins(command, ctx, solver, o->pins, pin_count) : 0;
}

int cli_transfer_context(const char *command, const cli_transfer_options *o, cli_progress_bar *bar,
                         vebs_context **ctx)
{
    int32_t status = vebs_context_create(ctx);
    if (status == VEBS_OK)
        status = vebs_context_set_i32(*ctx, VEBS_CONTEXT_THREADS, o->threads);
    bar->enabled = isatty(STDERR_FILENO);
    if (status == VEBS_OK)
        status = vebs_context_set_progress(*ctx, cli_progress_callback, bar);
    return status == VEBS_OK ? 0 : cli_fail(command, "context", status);
}

/* Unit ratios a target's scale is likely to come from: the target's unit, the template's. */
static const struct {
    double ratio;
    const char *target, *template;
} UNIT_RATIOS[] = {
    {10, "millimetres", "centimetres"}, {0.1, "centimetres", "millimetres"}, {100, "centimetres", "metres"},
    {0.01, "metres", "centimetres"},    {1000, "millimetres", "metres"},     {0.001, "metres", "millimetres"},
    {2.54, "centimetres", "inches"},    {1 / 2.54, "inches", "centimetres"}, {25.4, "millimetres", "inches"},
    {1 / 25.4, "inches", "millimetres"},
};

int cli_transfer_alignment(const char *command, const vebs_solver *solver, const cli_transfer_options *o,
                           cli_alignment *a)
{
    memset(a, 0, sizeof *a);
    double all[13];
    if (vebs_solver_copy_alignment(solver, all, 13) < 0 && o->align != VEBS_ALIGN_NONE) {
        fprintf(stderr, "vebs %s: %s; or give --align none to transfer onto the target as it is\n", command,
                vebs_last_error_message());
        return 1;
    }
    vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_SCALE, &a->scale);
    vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_ANGLE, &a->angle);
    vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_TX, &a->translation[0]);
    vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_TY, &a->translation[1]);
    vebs_solver_get_f64(solver, VEBS_SOLVER_ALIGN_TZ, &a->translation[2]);
    vebs_solver_get_i32(solver, VEBS_SOLVER_ALIGNED, &a->applied);
    if (o->align == VEBS_ALIGN_NONE || (a->scale >= 0.5 && a->scale <= 2))
        return 0;
    size_t best = 0;
    for (size_t i = 1; i < sizeof UNIT_RATIOS / sizeof UNIT_RATIOS[0]; i++)
        if (fabs(log(a->scale / UNIT_RATIOS[i].ratio)) < fabs(log(a->scale / UNIT_RATIOS[best].ratio)))
            best = i;
    double off = fabs(log(a->scale / UNIT_RATIOS[best].ratio));
    fprintf(stderr,
            "vebs %s: warning: the target is %.4g times the template's size: %s a unit mismatch (the target in "
            "%s, the template in %s?). The results are aligned to the target and in its units (--align %s); "
            "convert the target if its unit is not the one meant.\n",
            command, a->scale, off < 0.2 ? "likely" : "perhaps", UNIT_RATIOS[best].target,
            UNIT_RATIOS[best].template, cli_align_mode_name(o->align));
    return 0;
}

int cli_transfer_working_mesh(const char *command, const vebs_solver *solver, const vebs_mesh *target,
                              vebs_mesh **out)
{
    int64_t n = 0;
    vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &n);
    double *p = malloc(3 * (size_t)(n ? n : 1) * sizeof *p);
    int32_t status = p ? vebs_solver_copy_working_target(solver, p, (uint32_t)n, 24, VEBS_TYPE_FLOAT64)
                       : VEBS_ERROR_OUT_OF_MEMORY;
    if (status >= 0)
        status = vebs_mesh_with_positions(target, p, (uint32_t)n, 24, VEBS_TYPE_FLOAT64, out);
    free(p);
    return status < 0 ? cli_fail(command, "the target in the template's frame", status) : 0;
}
