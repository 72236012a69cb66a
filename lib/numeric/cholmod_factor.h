/* A thin wrapper over CHOLMOD for one symmetric positive definite matrix: analyse once (AMD),
 * supernodal factorize, and solve with any number of right-hand sides from any number of threads.
 *
 * Every CHOLMOD call runs inside an allocation scope of the owning context: while the scope is active
 * on a thread, SuiteSparse's allocation hooks (SuiteSparse_config) route to the context's allocator;
 * outside any scope they pass through to whatever hooks were installed before ours (malloc by
 * default), so a host's own use of SuiteSparse is unaffected. CHOLMOD statuses map to vebs statuses. */
#ifndef VEBS_CHOLMOD_FACTOR_H
#define VEBS_CHOLMOD_FACTOR_H

#include "base/core.h"

typedef struct vebs__cholmod vebs__cholmod;

/* Factorizes the n x n symmetric matrix given by its upper triangle in compressed columns:
 * column j holds rows row[column_start[j] .. column_start[j+1]) (ascending, all <= j) with values
 * `value`. The arrays are only read during the call. On VEBS_ERROR_NOT_POSITIVE_DEFINITE,
 * `*failed_column` (if not NULL) receives the column where the factorization broke down. */
int32_t vebs__cholmod_factorize(vebs_context *ctx, uint32_t n, const int32_t *column_start, const int32_t *row,
                                const double *value, vebs__cholmod **out, uint32_t *failed_column);

/* Per-call solve state: a CHOLMOD Common of its own (CHOLMOD keeps workspace and status there, so a
 * shared one would race between threads) and the solution and workspace blocks, reused by the
 * solves made with it. Any number of threads may each solve with their own work on one factor. */
typedef struct vebs__cholmod_work vebs__cholmod_work;
int32_t vebs__cholmod_work_create(const vebs__cholmod *factor, vebs__cholmod_work **out);
void vebs__cholmod_work_destroy(vebs__cholmod_work *work);

/* Refactorizes with new values on the pattern it was made with (same column_start and row): the
 * analysis (ordering, supernodes) is kept and only the numeric factorization runs again. Failures as
 * vebs__cholmod_factorize; on failure the factor must not be used to solve. */
int32_t vebs__cholmod_refactorize(vebs__cholmod *factor, const int32_t *column_start, const int32_t *row,
                                  const double *value, uint32_t *failed_column);

/* Solves A X = B for `rhs_count` right-hand sides stored column after column (n doubles each) in `b`;
 * `*x` points at X (same layout) inside `work`, valid until its next solve. Many columns at once use
 * CHOLMOD's supernodal BLAS-3 kernels; up to VEBS__FEW_COLUMNS (a shape's three coordinates) the
 * library's own substitutions on two threads (numeric/supernodal_solve.h), whose bits differ from
 * CHOLMOD's by rounding. */
int32_t vebs__cholmod_solve(vebs__cholmod_work *work, const double *b, uint32_t rhs_count, const double **x);

/* The fill-reducing permutation P (n entries): row i of the factorized system P A P^T is row perm[i]
 * of A. Valid while the factor lives. */
const int32_t *vebs__cholmod_permutation(const vebs__cholmod *factor);

/* Solves P A P^T Y' = Y in place for `rhs_count` columns of n doubles each in `y`, already permuted
 * (y[i] = b[perm[i]]); afterwards x[perm[i]] = y[i]. The caller owns the block, so gathering the
 * right-hand sides and scattering the solution fuse with the permutation, and nothing is copied. */
int32_t vebs__cholmod_solve_permuted(vebs__cholmod_work *work, double *y, uint32_t rhs_count);

/* Nonzeros of the factor L. */
int64_t vebs__cholmod_nonzeros(const vebs__cholmod *factor);

void vebs__cholmod_destroy(vebs__cholmod *factor);

#endif
