/* Command-line support for targets of another topology, shared by `vebs correspond` and
 * `vebs transfer`: the marker-correspondence options, cutting the source to vertex ranges, and markers
 * read in the source file's own numbering and mapped into the cut. */
#ifndef VEBS_CLI_CORR_H
#define VEBS_CLI_CORR_H

#include <stdint.h>

#include "vebs/vebs.h"

typedef struct {
    const char *markers_path;   /* --markers MARKERS.txt (NULL: not given) */
    const char *source_ranges;  /* --source-vertices RANGES (NULL: the whole source) */
    const char *schedule;       /* --schedule W1,W2,... (NULL: the library's default) */
    double w_smooth, w_identity, cutoff, threshold; /* negative: the library's default */
} cli_corr_options;

/* Help lines for the options above, for a command's usage text. */
extern const char *const CLI_CORR_USAGE;

void cli_corr_defaults(cli_corr_options *o);
/* If argv[*i] is one of the options above, takes its value (advancing *i) and returns 1; returns 0 for
 * any other argument and 2 (after printing a usage error) for a bad value. */
int cli_corr_parse(int argc, char **argv, int *i, const char *command, cli_corr_options *o);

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
