/* The options more than one command takes, each defined once as rows for a command's option table
 * (cli_options.h), given the command's options type and the field that holds the value: --threads,
 * and the virtual-edge detection options of vebs detect, vebs transfer and vebs rig. */
#ifndef VEBS_CLI_SHARED_OPTIONS_H
#define VEBS_CLI_SHARED_OPTIONS_H

#include <math.h>
#include <stdint.h>

#include "cli_options.h"

/* --threads N: the context's worker threads (VEBS_CONTEXT_THREADS), an int32_t >= 0. */
#define CLI_THREADS_OPTION(type, field)                                                                  \
    {.kind = CLI_I32, .name = "--threads", .value = "N",                                                 \
     .help = "worker threads (default 0: all cores); results do not depend on it",                       \
     .offset = offsetof(type, field), .min = 0, .max = INT32_MAX,                                          \
     .invalid = "--threads needs a count >= 0, not '%s'"}

/* Virtual-edge detection (docs/virtual-edges.md): pairs of vertices closer than tau_d in space but
 * farther than tau_f times that apart along the surface, the per_vertex nearest of each vertex, thinned
 * to a spacing. */
typedef struct {
    double tau_d, tau_f, thin;
    int32_t per_vertex;
    int have_tau_d, have_thin; /* given on the command line */
} cli_detection_options;

/* The library's detection defaults: tau_f 2, 3 candidates per vertex; tau_d automatic and the
 * thinning the command's own (neither given). */
void cli_detection_defaults(cli_detection_options *o);

/* --tau-d X, --tau-f R, --per-vertex K, --thin R into the cli_detection_options `field` of `type`. */
#define CLI_DETECTION_OPTIONS(type, field)                                                               \
    {.kind = CLI_F64, .name = "--tau-d", .value = "X",                                                   \
     .help = "detection's Euclidean threshold, mesh units (default: automatic, max(bounding diagonal / " \
             "32, 4 x mean edge length))",                                                               \
     .offset = offsetof(type, field.tau_d), .given = CLI_GIVEN(type, field.have_tau_d), .min = -INFINITY, \
     .max = INFINITY, .invalid = "--tau-d needs a number, not '%s'"},                                     \
    {.kind = CLI_F64, .name = "--tau-f", .value = "R",                                                   \
     .help = "detection's geodesic / Euclidean ratio threshold, > 1 (default 2)",                        \
     .offset = offsetof(type, field.tau_f), .min = -INFINITY, .max = INFINITY,                           \
     .invalid = "--tau-f needs a number, not '%s'"},                                                     \
    {.kind = CLI_I32, .name = "--per-vertex", .value = "K", .help = "candidates kept per vertex (default 3)", \
     .offset = offsetof(type, field.per_vertex), .min = INT32_MIN, .max = INT32_MAX,                     \
     .invalid = "--per-vertex needs a count"},                                                           \
    {.kind = CLI_F64, .name = "--thin", .value = "R",                                                    \
     .help = "thinning spacing, mesh units; 0 keeps every detected edge (default: vebs transfer 0.4 x "  \
             "the target's mean edge length, vebs rig and vebs detect 0)",                               \
     .offset = offsetof(type, field.thin), .given = CLI_GIVEN(type, field.have_thin), .min = -INFINITY,  \
     .max = INFINITY, .invalid = "--thin needs a number, not '%s'"}

#endif
