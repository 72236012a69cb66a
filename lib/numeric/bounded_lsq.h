/* Bounded least squares on a small dense system: the exact solver shared by expression retargeting
 * (retarget/retarget.c, one solve per frame) and example-based rigging's weight step.
 *
 * Problem: a least-squares energy ||A w - b||^2 + (regularisers) over n weights in the box [0, 1],
 * given through its normal equations: the n x n symmetric positive definite Gram matrix G = A^T A,
 * a diagonal shift s >= 0 (the ridge and temporal weights: lambda + mu) and the linear term c
 * (A^T b plus mu times the previous weights). Expanding the energy and dropping constants,
 *
 *     minimise  q(w) = 1/2 w^T H w - c^T w,   H = G + s I,   subject to 0 <= w_i <= 1.
 *
 * Optimality (KKT): with the gradient g = H w - c, w is the unique minimiser exactly when it is
 * feasible and, for every i,
 *     0 < w_i < 1  =>  g_i = 0,      w_i = 0  =>  g_i >= 0,      w_i = 1  =>  g_i <= 0.
 * (g_i at a bound is the bound's Lagrange multiplier, sign-adjusted; H positive definite makes q
 * strictly convex, so the KKT point is unique.)
 *
 * The method is a primal active-set method (Nocedal and Wright, Numerical Optimization, 16.5): each
 * working set fixes some weights at 0 or 1 and leaves the rest free; the minimiser of q over the free
 * weights is found exactly (a Cholesky solve of the free block); if it leaves the box, the step stops
 * at the first bound hit and that weight joins the working set; if it stays inside, the most negative
 * multiplier of the fixed weights (if any) releases that weight. Every full step lowers q, so no working
 * set repeats and the method ends after finitely many steps at the exact KKT point (to rounding), not
 * at a tolerance of an iterative optimiser. Warm start: the working set is read off the starting point
 * (weights at 0 or 1 start fixed), so a start at the previous frame's answer usually ends in one or two
 * solves.
 */
#ifndef VEBS_BOUNDED_LSQ_H
#define VEBS_BOUNDED_LSQ_H

#include "base/core.h"

#include <stddef.h>

/* Bytes of workspace vebs__bounded_lsq_solve needs for n weights (callers allocate it once and reuse
 * it for every solve of that size; one workspace per thread). */
size_t vebs__bounded_lsq_work_size(uint32_t n);

/* Solves the problem above.
 * `gram`: n x n, row i at gram + i * n; symmetric (both triangles are read), positive definite after
 * the shift. `shift` >= 0 is added to its diagonal. `linear`: c, n values.
 * `w`: on entry the warm start (any finite values; they are clipped to [0, 1]), on return the
 * minimiser. `work`: vebs__bounded_lsq_work_size(n) bytes, suitably aligned for double.
 * `iterations` (may be NULL) receives the number of subspace solves.
 * Returns VEBS_OK; VEBS_ERROR_NOT_POSITIVE_DEFINITE when a free block of H has a pivot <= 0 (w then
 * holds a feasible point, not the minimiser); VEBS_WARNING_NOT_CONVERGED if the iteration guard (which
 * exact arithmetic never reaches) stops it, w feasible. Thread-safe for distinct workspaces. */
int32_t vebs__bounded_lsq_solve(uint32_t n, const double *gram, double shift, const double *linear,
                                double *w, void *work, uint32_t *iterations);

#endif
