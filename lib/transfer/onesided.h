/* One-sided virtual edges (VEBS_VE_MODE_ONE_SIDED, docs/energy.md): plain transfer, corrected by an
 * active set over the virtual edges only where a gap closes beyond its floor. The correction solves
 * against the factor of a system with every virtual edge in its matrix (the one the other modes
 * use), which it only reads, so batch and threaded solves share it. Usable by any caller that has
 * such a system and a solution to correct (the solver; the rig may reuse it). */
#ifndef VEBS_ONESIDED_H
#define VEBS_ONESIDED_H

#include "transfer/solver.h"

/* Most correction solves per shape; the figures of the last one are returned when the floors are
 * not all met by then. */
#define VEBS__ONESIDED_MAX_ITERATIONS 8
/* An edge meets its floor when its relative gap is at most this far below it. */
#define VEBS__ONESIDED_TOLERANCE 0.02
/* Edges whose rest length is below this many mean edge lengths h join layers in contact at the mesh's
 * resolution (eyelashes on the lids, lips at rest, the mouth socket on the teeth, gums and tongue):
 * their relative gap measures no closing, and they never join the active set. On the ICT targets
 * the edges between 0.5 h and 0.75 h join those inner parts (1354 of identity_b's 1380), and pushing
 * them moved the lips (docs/energy.md). */
#define VEBS__ONESIDED_MIN_GAP 0.75

/* The floors of one shape, one per edge of `sys` (relative gaps, 1 = the rest gap):
 * f_e = min(r, fraction r), r = min(1, r_s), with r_s = 1 + (d . u0) / |u0|^2 the relative gap of
 * the edge's corresponding source pair (u0 = p_a - p_b at rest, d the difference of the points'
 * displacements `displacement`; r_s = 1 when |u0| = 0); -HUGE_VAL (never active) for an edge shorter
 * than VEBS__ONESIDED_MIN_GAP h on the target rest. */
void vebs__onesided_floors(const vebs_solver *solver, const vebs__system *sys, const double *displacement,
                           double fraction, double *floors);

/* Corrects `count` solutions in place. Shape j's displacement from the target rest `rest` (3 per
 * target vertex) is u, row r (unknown r of `sys`) of coordinate c at
 * u[3 * stride * j + stride * c + position[r]]; pinned vertices have no row and do not move. The
 * floors are `floors + edge_count * j` (vebs__onesided_floors). `sys` must hold a factor with every
 * virtual edge (H_all). The result minimises
 *     1/2 (x - x_p)^T H_all (x - x_p) - sum over edges of w_e t_e e0 . (x_a - x_b)
 * (x_p the given solution), with t_e >= 0 raised by the active set until every edge's relative gap
 * r_e(x) = 1 + (u_a - u_b) . e0 / |e0|^2 is at least its floor minus the tolerance (or the iteration
 * cap is reached); t_e = 0 off the active set, so a shape whose plain solution meets every floor is
 * returned unchanged. `targets` (NULL, or edge_count per shape) receives the final t. */
int32_t vebs__onesided_correct(vebs_context *ctx, const vebs__system *sys, const double *rest,
                               const uint32_t *position, size_t stride, uint32_t count, const double *floors,
                               double *u, double *targets, vebs__onesided_stats *stats);

/* The system without virtual edges (H_0, the plain transfer's) for the solver's current settings. */
int32_t vebs__onesided_plain_system(vebs_solver *solver, vebs__system **out);

#endif
