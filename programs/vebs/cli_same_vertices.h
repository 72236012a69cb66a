/* Command-line support for targets with the template's vertices (same count, same numbering) and
 * their own triangles: exporters split quads along either diagonal and start corner lists anywhere.
 * Without markers, `vebs transfer` then retriangulates the template like the target (its positions,
 * the target's triangles) and transfers through the identity; with --triangle-pairs it uses the
 * pairs `vebs correspond --pairs` wrote (vebs_corr_from_pairs). */
#ifndef VEBS_CLI_SAME_VERTICES_H
#define VEBS_CLI_SAME_VERTICES_H

#include "cli_corr.h"

/* The correspondence of a target without markers onto `source` (possibly replaced by the template
 * retriangulated like the target: source->mesh then points to it, and source->cut owns it):
 * the pairs of `triangle_pairs` when given, the identity when the triangles agree, the retriangulated
 * template when only the vertex count does (*retriangulated set to 1), else an error naming
 * --markers. Returns 0, or prints the error and returns an exit code. */
int cli_corr_same_vertices(const char *command, vebs_context *ctx, cli_source *source, const vebs_mesh *target,
                           const char *triangle_pairs, vebs_corr **out, int *retriangulated);

#endif
