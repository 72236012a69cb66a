/* Forward and backward substitution with a supernodal Cholesky factor L for a few right-hand sides
 * at once (a shape's three coordinates), split over two threads along the elimination tree.
 *
 * CHOLMOD's own supernodal solve makes one dtrsm and one dgemm per supernode over the block's columns;
 * for three columns those calls cost more than their arithmetic (on the ICT head 3,070 supernodes of
 * 8.7 columns on average, 1.88 M stored values). These loops do the same substitutions with the
 * right-hand sides interleaved by row, a row's columns in one vector. */
#ifndef VEBS_SUPERNODAL_SOLVE_H
#define VEBS_SUPERNODAL_SOLVE_H

#include "base/core.h"

/* Right-hand sides solved together (the vector's lanes; unused ones are zero). */
#define VEBS__FEW_COLUMNS 4

/* A supernodal factor in CHOLMOD's layout: supernode k holds columns first_column[k] ..
 * first_column[k+1] - 1, dense column after column (leading dimension nsrow = row_start[k+1] -
 * row_start[k]) from values + value_start[k], over the rows rows[row_start[k] ..], the first of which
 * are the supernode's own columns. */
typedef struct {
    uint32_t n, supernode_count;
    const int *first_column, *row_start, *value_start, *rows;
    const double *values;
} vebs__supernodal;

/* The split of the elimination tree: part[k] is 1 or 2 for a supernode inside a subtree solved on
 * thread 1 or 2, 0 for the ones above them (solved alone). Made once per factor structure. */
typedef struct {
    uint8_t *part;
    uint32_t *top; /* the part-0 supernodes, ascending */
    uint32_t top_count;
} vebs__supernodal_split;

int32_t vebs__supernodal_split_make(vebs_context *ctx, const vebs__supernodal *L, vebs__supernodal_split *out);
void vebs__supernodal_split_free(vebs_context *ctx, vebs__supernodal_split *split);

/* Solves L L^T Z' = Z in place for the n rows of VEBS__FEW_COLUMNS doubles each in `z`; `second` is
 * scratch of the same size. The bits depend neither on the context's thread count nor on the CPU's
 * vector width. */
void vebs__supernodal_solve(const vebs_context *ctx, const vebs__supernodal *L, const vebs__supernodal_split *split,
                            double *z, double *second);

#endif
