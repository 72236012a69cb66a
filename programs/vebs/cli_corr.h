/* Command-line support for targets of another topology, shared by `vebs correspond` and
 * `vebs transfer`: the marker-correspondence options, cutting the source to vertex ranges, and markers
 * read in the source file's own numbering and mapped into the cut. */
#ifndef VEBS_CLI_CORR_H
#define VEBS_CLI_CORR_H

#include <math.h>
#include <stdint.h>

#include "cli_options.h"
#include "vebs/vebs.h"

typedef struct {
    const char *markers_path;   /* --markers MARKERS.txt (NULL: not given) */
    const char *source_ranges;  /* --source-vertices RANGES (NULL: the whole source) */
    const char *schedule;       /* --schedule W1,W2,... (NULL: the library's default) */
    double w_smooth, w_identity, cutoff, threshold; /* negative: the library's default */
    double align; /* VEBS_CORR_OPTION_ALIGN (negative: the library's default, off) */
} cli_corr_options;

void cli_corr_defaults(cli_corr_options *o);

/* The rows of the options above, for a command's table, into the cli_corr_options `field` of `type`:
 * the inputs (--markers, with `markers_flags` for the synopsis, and --source-vertices), then the fit's
 * weights and thresholds. */
#define CLI_CORR_INPUT_OPTIONS(type, field, markers_flags)                                               \
    {.kind = CLI_TEXT, .name = "--markers", .value = "FILE", .flags = (markers_flags),                   \
     .help = "marker pairs 'source_vertex target_vertex' (0-based, in the source file's numbering, '#' " \
             "comments): marker correspondence for a target of another topology "                        \
             "(docs/correspondence.md)",                                                                 \
     .offset = offsetof(type, field.markers_path)},                                                      \
    {.kind = CLI_TEXT, .name = "--source-vertices", .value = "RANGES",                                   \
     .help = "cut the source (rest and shapes) to these vertices, e.g. 0-14061",                         \
     .offset = offsetof(type, field.source_ranges)}
#define CLI_CORR_FIT_OPTION(type, member, option, letter, text)                                          \
    {.kind = CLI_F64, .name = option, .value = letter, .help = text, .offset = offsetof(type, member),   \
     .min = 0, .max = INFINITY, .invalid = option " needs a number >= 0, not '%s'"}
#define CLI_CORR_FIT_OPTIONS(type, field)                                                                \
    {.kind = CLI_TEXT, .name = "--schedule", .value = "W1,W2,...",                                       \
     .help = "closeness weights w_C after the first solve (default 1,50,500,5000)",                      \
     .offset = offsetof(type, field.schedule)},                                                          \
    CLI_CORR_FIT_OPTION(type, field.w_smooth, "--w-smooth", "X", "smoothness weight w_S (default 1)"),   \
    CLI_CORR_FIT_OPTION(type, field.w_identity, "--w-identity", "X", "identity weight w_I (default 0.001)"), \
    CLI_CORR_FIT_OPTION(type, field.cutoff, "--cutoff", "D",                                             \
                        "reject closest points farther than D (mesh units; default: none)"),             \
    CLI_CORR_FIT_OPTION(type, field.threshold, "--centroid-threshold", "D",                              \
                        "triangle pairs need centroids closer than D (default: 2 x the larger mean edge " \
                        "length)")

/* The source to use: `source` cut to o->source_ranges (or `source` itself, not owned), with old_index[i]
 * the source file's index of vertex i of the cut (NULL when not cut). */
typedef struct {
    const vebs_mesh *mesh;
    vebs_mesh *cut;     /* owned: the cut, or NULL */
    uint32_t *old_index;
    uint32_t vertex_count, full_count;
} cli_source;

/* Returns 0, or prints the error and returns a process exit code. */
int cli_corr_cut(const char *command, const vebs_mesh *source, const cli_corr_options *o, cli_source *out);
void cli_source_free(cli_source *s);
/* Copies the cut's vertices out of a full pose (full_count vertices, packed double) into `out`. */
void cli_source_cut_positions(const cli_source *s, const double *full, double *out);

/* Reads o->markers_path, maps each marker's source vertex into the cut, and builds the marker
 * correspondence onto `target` with the options. Returns 0, or prints the error and returns an exit code. */
int cli_corr_build(const char *command, vebs_context *ctx, const cli_source *source, const vebs_mesh *target,
                   const cli_corr_options *o, vebs_corr **out);

#endif
