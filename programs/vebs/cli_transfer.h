/* Command-line support shared by the commands that run the transfer solver (`vebs transfer`,
 * `vebs rig`): the transfer options (virtual edges, their detection and thinning, alpha, eps, mode,
 * pins, threads), building the virtual edges, configuring a solver from them, and the context with
 * its progress bar. The defaults are the product (docs/energy.md). */
#ifndef VEBS_CLI_TRANSFER_H
#define VEBS_CLI_TRANSFER_H

#include <stdint.h>

#include "cli_progress.h"
#include "cli_shared_options.h"
#include "vebs/vebs.h"

/* vebs transfer's default thinning spacing, in mean target edge lengths: the widest spacing at which
 * the ICT head's shapes keep every skin / mouth-socket pair out with alpha 1 (docs/energy.md,
 * "Defaults"). */
#define CLI_DEFAULT_THIN_EDGES 0.4

typedef struct {
    int32_t ve;                  /* --ve on|off (default on) */
    int32_t mode, threads;
    int32_t align;               /* --align auto|none (VEBS_ALIGN_*, default auto) */
    double alpha, eps, ve_floor;
    int have_floor;              /* --ve-floor given (else the library's default) */
    cli_detection_options detection;
    double default_thin_edges;   /* the spacing without --thin, in mean target edge lengths (a command
                                    may change it after cli_transfer_defaults) */
    const char *ve_edges, *pins; /* NULL when not given */
} cli_transfer_options;

void cli_transfer_defaults(cli_transfer_options *o);

/* --ve on|off, --ve-mode, --align. */
extern const cli_choice CLI_VE_SWITCH[], CLI_VE_MODES[], CLI_ALIGN_MODES[];
/* "auto", "none" or "always" for a VEBS_ALIGN_*. */
const char *cli_align_mode_name(int32_t align);

/* The rows of the options above, for a command's table, into the cli_transfer_options `field` of
 * `type`. */
#define CLI_TRANSFER_OPTIONS(type, field)                                                                \
    {.kind = CLI_CHOICE, .name = "--ve", .value = "on|off", .help = "virtual edges (default on)",        \
     .offset = offsetof(type, field.ve), .choices = CLI_VE_SWITCH, .invalid = "--ve is on or off, not '%s'"}, \
    {.kind = CLI_CHOICE, .name = "--ve-mode", .value = "M",                                              \
     .help = "target of the virtual edges: gradient, source-relative, closing-relative (default) or "   \
             "one-sided",                                                                                \
     .offset = offsetof(type, field.mode), .choices = CLI_VE_MODES,                                      \
     .invalid = "--ve-mode is gradient, source-relative, closing-relative or one-sided, not '%s'"},      \
    {.kind = CLI_F64, .name = "--alpha", .value = "A", .help = "virtual-edge weight (default 1)",        \
     .offset = offsetof(type, field.alpha), .min = -INFINITY, .max = INFINITY,                           \
     .invalid = "--alpha needs a number, not '%s'"},                                                     \
    {.kind = CLI_F64, .name = "--eps", .value = "E", .help = "anchor weight (default 1e-3)",             \
     .offset = offsetof(type, field.eps), .min = -INFINITY, .max = INFINITY,                             \
     .invalid = "--eps needs a number, not '%s'"},                                                       \
    {.kind = CLI_F64, .name = "--ve-floor", .value = "F",                                                \
     .help = "one-sided mode: fraction of the source's relative gap a gap keeps (default 0.8)",          \
     .offset = offsetof(type, field.ve_floor), .given = CLI_GIVEN(type, field.have_floor),               \
     .min = -INFINITY, .max = INFINITY, .invalid = "--ve-floor needs a number, not '%s'"},              \
    {.kind = CLI_CHOICE, .name = "--align", .value = "auto|none|always",                                 \
     .help = "solve in the template's frame: the target's scale, rotation and position estimated from "  \
             "the correspondence, results in the target's own; auto (the default) only when the "        \
             "estimate is clearly away from the identity (scale off 1 by 5%, 5 degrees, or moved by 5% " \
             "of the size)",                                                                             \
     .offset = offsetof(type, field.align), .choices = CLI_ALIGN_MODES,                                   \
     .invalid = "--align is auto, none or always, not '%s'"},                                            \
    CLI_DETECTION_OPTIONS(type, field.detection),                                                        \
    {.kind = CLI_TEXT, .name = "--ve-edges", .value = "FILE",                                            \
     .help = "use these edges (vebs detect's format) instead of detecting",                              \
     .offset = offsetof(type, field.ve_edges)},                                                          \
    {.kind = CLI_TEXT, .name = "--pins", .value = "FILE",                                                \
     .help = "target vertices to pin, one index per line ('#' comments); each follows its source "       \
             "vertex's displacement",                                                                    \
     .offset = offsetof(type, field.pins)},                                                              \
    CLI_THREADS_OPTION(type, field.threads)
/* Checks the combination once every option is read: returns 0, or 2 after a usage error. */
int cli_transfer_check(const char *command, const cli_transfer_options *o);
/* "gradient", "source-relative", "closing-relative" or "one-sided". */
const char *cli_ve_mode_name(int32_t mode);

/* What building the virtual edges did. */
typedef struct {
    int64_t detected;      /* edges detected (or read) */
    double tau_d, thin;    /* the detection threshold and the thinning spacing used (0: none) */
    double detect_seconds, thin_seconds;
} cli_vedges_info;

/* The virtual edges of the options on `target`: read from o->ve_edges, or detected (tau_d given or
 * vebs_vedges_estimate_tau_d_auto) and thinned (--thin, default o->default_thin_edges mean edge
 * lengths). Returns 0, or prints the error and returns an exit code. */
int cli_transfer_vedges(const char *command, vebs_context *ctx, const vebs_mesh *target,
                        const cli_transfer_options *o, vebs_vedges **out, cli_vedges_info *info);
/* Sets the options on `solver` (alpha, eps, mode, the virtual edges `ve` when o->ve, and the pins of
 * o->pins, whose count goes to *pin_count). Returns 0, or prints the error and returns an exit code. */
int cli_transfer_configure(const char *command, vebs_context *ctx, vebs_solver *solver, const vebs_vedges *ve,
                           const cli_transfer_options *o, int64_t *pin_count);

/* The alignment the solver estimated (docs/energy.md, "Units and pose"). */
typedef struct {
    double scale, angle, translation[3];
    int32_t applied; /* the solver works in the template's frame (VEBS_SOLVER_ALIGNED) */
} cli_alignment;

/* Reads the solver's estimate into *a and, with --align auto, warns on stderr when the scale is
 * outside [0.5, 2], naming the likely unit mismatch. Returns 0, or 1 after printing why no alignment
 * follows (a mirrored target, points on a line) under --align auto. */
int cli_transfer_alignment(const char *command, const vebs_solver *solver, const cli_transfer_options *o,
                           cli_alignment *a);
/* `target` with the positions the solver works on (in the template's frame with --align auto), for
 * detecting virtual edges that do not depend on the target's units and pose. Returns 0, or prints the
 * error and returns an exit code. */
int cli_transfer_working_mesh(const char *command, const vebs_solver *solver, const vebs_mesh *target,
                              vebs_mesh **out);

/* Creates the context of a transfer-like command: o->threads worker threads and `bar` as its progress
 * hook, drawn when stderr is a terminal. Returns 0, or prints the error and returns an exit code. */
int cli_transfer_context(const char *command, const cli_transfer_options *o, cli_progress_bar *bar,
                         vebs_context **ctx);

#endif
