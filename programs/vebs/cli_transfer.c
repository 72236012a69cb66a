#include "cli_transfer.h"
#include "cli_messages.h"
#include "cli_options.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const char *const CLI_TRANSFER_USAGE =
    "  --ve on|off           virtual edges (default on)\n"
    "  --ve-mode M           target of the virtual edges: gradient, source-relative or\n"
    "                        closing-relative (default)\n"
    "  --alpha A             virtual-edge weight (default 1)\n"
    "  --eps E               anchor weight (default 1e-3)\n"
    "  --tau-d X             detection's Euclidean threshold, mesh units (default: automatic)\n"
    "  --tau-f R             detection's geodesic / Euclidean ratio (default 2)\n"
    "  --per-vertex K        candidates kept per vertex (default 3)\n"
    "  --thin R              thinning spacing, mesh units; 0 keeps every detected edge (default:\n"
    "                        vebs transfer 0.4 x the target's mean edge length, vebs rig 0)\n"
    "  --ve-edges FILE       use these edges (vebs detect's format) instead of detecting\n"
    "  --pins FILE           target vertices to pin, one index per line ('#' comments); each\n"
    "                        follows its source vertex's displacement\n"
    "  --threads N           worker threads (default 0: all cores); results do not depend on it\n";

void cli_transfer_defaults(cli_transfer_options *o)
{
    memset(o, 0, sizeof *o);
    o->ve = 1, o->mode = VEBS_VE_MODE_CLOSING_RELATIVE, o->alpha = 1, o->eps = 1e-3, o->tau_f = 2, o->per_vertex = 3;
    o->default_thin_edges = CLI_DEFAULT_THIN_EDGES;
}

static int number(const char *command, const char *option, const char *value, double *out)
{
    if (cli_parse_f64(value, out) != 0)
        return cli_usage_error(command, "%s needs a number, not '%s'", option, value);
    return 0;
}

int cli_transfer_parse(int argc, char **argv, int *i, const char *command, cli_transfer_options *o)
{
    static const char *const names[] = {"--ve",     "--ve-mode",    "--alpha",   "--eps",      "--tau-d", "--tau-f",
                                        "--thin",   "--per-vertex", "--threads", "--ve-edges", "--pins"};
    int which;
    const char *v;
    int taken = cli_option_take(argc, argv, i, command, names, (int)(sizeof names / sizeof names[0]), &which, &v);
    if (taken != 1)
        return taken;
    int bad = 0;
    switch (which) {
    case 0:
        if (strcmp(v, "on") != 0 && strcmp(v, "off") != 0)
            return cli_usage_error(command, "--ve is on or off, not '%s'", v);
        o->ve = strcmp(v, "on") == 0;
        break;
    case 1:
        if (strcmp(v, "gradient") == 0)
            o->mode = VEBS_VE_MODE_GRADIENT;
        else if (strcmp(v, "source-relative") == 0)
            o->mode = VEBS_VE_MODE_SOURCE_RELATIVE;
        else if (strcmp(v, "closing-relative") == 0)
            o->mode = VEBS_VE_MODE_CLOSING_RELATIVE;
        else
            return cli_usage_error(command, "--ve-mode is gradient, source-relative or closing-relative, not '%s'", v);
        break;
    case 2: bad = number(command, names[which], v, &o->alpha); break;
    case 3: bad = number(command, names[which], v, &o->eps); break;
    case 4: bad = number(command, names[which], v, &o->tau_d), o->have_tau_d = 1; break;
    case 5: bad = number(command, names[which], v, &o->tau_f); break;
    case 6: bad = number(command, names[which], v, &o->thin), o->have_thin = 1; break;
    case 7: bad = cli_parse_i32(v, &o->per_vertex) != 0 ? cli_usage_error(command, "--per-vertex needs a count") : 0; break;
    case 8:
        bad = cli_parse_i32(v, &o->threads) != 0 || o->threads < 0
                  ? cli_usage_error(command, "--threads needs a count >= 0, not '%s'", v)
                  : 0;
        break;
    case 9: o->ve_edges = v; break;
    default: o->pins = v; break;
    }
    return bad ? bad : 1;
}

int cli_transfer_check(const char *command, const cli_transfer_options *o)
{
    if (o->ve_edges && (o->have_tau_d || o->have_thin))
        return cli_usage_error(command, "--ve-edges replaces detection: drop --tau-d and --thin");
    return 0;
}

const char *cli_ve_mode_name(int32_t mode)
{
    return mode == VEBS_VE_MODE_GRADIENT ? "gradient" : mode == VEBS_VE_MODE_SOURCE_RELATIVE ? "source-relative"
                                                                                             : "closing-relative";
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
    info->tau_d = o->tau_d;
    if (!o->have_tau_d && (status = vebs_vedges_estimate_tau_d_auto(target, &info->tau_d)) < 0)
        return cli_fail(command, "tau_d", status);
    if ((status = vebs_vedges_create(ctx, target, out)) < 0 ||
        (what = "--tau-d", status = vebs_vedges_set_f64(*out, VEBS_VE_TAU_D, info->tau_d)) < 0 ||
        (what = "--tau-f", status = vebs_vedges_set_f64(*out, VEBS_VE_TAU_F, o->tau_f)) < 0 ||
        (what = "--per-vertex", status = vebs_vedges_set_i32(*out, VEBS_VE_PER_VERTEX, o->per_vertex)) < 0 ||
        (what = "detection", status = vebs_vedges_detect(*out)) < 0)
        return cli_fail(command, what, status);
    vebs_vedges_get_i64(*out, VEBS_VE_EDGE_COUNT, &info->detected);
    double t1 = cli_now();
    info->detect_seconds = t1 - t0;
    double h = 0;
    vebs_mesh_get_f64(target, VEBS_MESH_MEAN_EDGE_LENGTH, &h);
    info->thin = o->have_thin ? o->thin : o->default_thin_edges * h;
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
    if ((status = vebs_solver_set_f64(solver, VEBS_SOLVER_ALPHA, o->alpha)) < 0 ||
        (what = "--eps", status = vebs_solver_set_f64(solver, VEBS_SOLVER_EPS, o->eps)) < 0 ||
        (what = "--ve-mode", status = vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, o->mode)) < 0 ||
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
