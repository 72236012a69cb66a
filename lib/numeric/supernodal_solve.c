/* The few-column supernodal substitutions (numeric/supernodal_solve.h).
 *
 * Column j = k1 + c of supernode k has the rows rows[row_start[k] + c ..] with the values
 * values[value_start[k] + c nsrow + c ..], its diagonal first. With the right-hand sides interleaved
 * by row (z_i a vector of VEBS__FEW_COLUMNS lanes):
 *
 *   L Z = Y, columns ascending:    z_j <- z_j / L_jj, then z_r <- z_r - L_rj z_j for the rows r > j;
 *   L^T Z = Y, columns descending: z_j <- (z_j - sum_{r > j} L_rj z_r) / L_jj.
 *
 * Four columns of a supernode are taken at a time: their own triangle first, then each row below
 * them updated (forward) or gathered (backward) once for the four, which reads a row of z once
 * instead of four times. Every lane gets the same operations in the same order, so a column's bits do
 * not depend on the others; the order differs from CHOLMOD's blocked kernels by a few units in the
 * last place.
 *
 * Two threads: a supernode's rows below its own columns are columns of its ancestors in the
 * elimination tree (the parent of k is the supernode holding its first row below the diagonal
 * block). So two disjoint sets of subtrees can be substituted forward at once if the updates they
 * make to the supernodes above them (the "top") do not meet: part 1 works in z itself, part 2 in a
 * second block that holds its own rows and starts at 0 on the top's, whose sums are added into z
 * afterwards. Then the top alone, forward and backward, and the two parts backward at once (each
 * writes only its own rows and reads the top's final values). The split is made from the tree alone,
 * and the same operations run whether the parts run on two threads or one after the other. */
#include "numeric/supernodal_solve.h"

#include "base/parallel.h"

#include <stdlib.h>
#include <string.h>

/* Aligned as a double: the context's allocator promises no more. */
typedef double row_block __attribute__((vector_size(VEBS__FEW_COLUMNS * sizeof(double)), aligned(sizeof(double))));

/* At most this many supernodes are moved into the top while looking for the best split. */
#define SPLIT_STEPS 64

/* ---- The split ------------------------------------------------------------------------------- */

static int larger_subtree_first(const uint32_t *a, const uint32_t *b, const double *subtree)
{
    return subtree[*a] > subtree[*b] || (subtree[*a] == subtree[*b] && *a < *b);
}

/* The frontier's subtrees sorted by work (largest first, ties by index), each given to the part with
 * less work so far: the larger part's work. `bin` receives each one's part (1 or 2). */
static double balance(uint32_t *frontier, uint32_t count, const double *subtree, uint8_t *bin)
{
    for (uint32_t i = 1; i < count; i++)
        for (uint32_t j = i; j > 0 && larger_subtree_first(&frontier[j], &frontier[j - 1], subtree); j--) {
            uint32_t t = frontier[j];
            frontier[j] = frontier[j - 1], frontier[j - 1] = t;
        }
    double load[2] = {0, 0};
    for (uint32_t i = 0; i < count; i++) {
        int p = load[1] < load[0];
        load[p] += subtree[frontier[i]];
        bin[i] = (uint8_t)(p + 1);
    }
    return load[0] > load[1] ? load[0] : load[1];
}

/* The top grows from the roots down, always by the root of the largest subtree left, and the split
 * kept is the one with the least top + larger part. Without a split (the tree's parents not above
 * their children, which CHOLMOD's postordered trees always are) every supernode is in the top. */
int32_t vebs__supernodal_split_make(vebs_context *ctx, const vebs__supernodal *L, vebs__supernodal_split *out)
{
    uint32_t ns = L->supernode_count;
    memset(out, 0, sizeof *out);
    out->part = vebs__calloc(ctx, ns ? ns : 1, 1);
    out->top = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *out->top);
    uint32_t *column_super = vebs__malloc_array(ctx, L->n ? L->n : 1, sizeof *column_super);
    uint32_t *parent = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *parent);
    uint32_t *child_start = vebs__calloc(ctx, (size_t)ns + 2, sizeof *child_start);
    uint32_t *children = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *children);
    uint32_t *frontier = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *frontier);
    uint32_t *best = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *best);
    uint8_t *bin = vebs__malloc_array(ctx, ns ? ns : 1, 1), *best_bin = vebs__malloc_array(ctx, ns ? ns : 1, 1);
    double *work = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *work);
    double *subtree = vebs__malloc_array(ctx, ns ? ns : 1, sizeof *subtree);
    int32_t status = VEBS_OK;
    if (!out->part || !out->top || !column_super || !parent || !child_start || !children || !frontier || !best ||
        !bin || !best_bin || !work || !subtree) {
        status = vebs__out_of_memory("the factor's split");
        goto done;
    }
    int ordered = 1;
    for (uint32_t k = 0; k < ns; k++)
        for (int j = L->first_column[k]; j < L->first_column[k + 1]; j++)
            column_super[j] = k;
    for (uint32_t k = 0; k < ns; k++) {
        int nscol = L->first_column[k + 1] - L->first_column[k], nsrow = L->row_start[k + 1] - L->row_start[k];
        parent[k] = nsrow > nscol ? column_super[L->rows[L->row_start[k] + nscol]] : UINT32_MAX;
        ordered &= parent[k] == UINT32_MAX || parent[k] > k;
        work[k] = (double)nscol * nsrow;
    }
    uint32_t count = 0, best_count = 0;
    if (ordered) {
        for (uint32_t k = 0; k < ns; k++) {
            subtree[k] = work[k];
            child_start[(parent[k] == UINT32_MAX ? ns : parent[k]) + 1]++;
        }
        for (uint32_t k = 0; k < ns; k++)
            if (parent[k] != UINT32_MAX)
                subtree[parent[k]] += subtree[k];
        for (uint32_t k = 0; k <= ns; k++)
            child_start[k + 1] += child_start[k];
        /* children[child_start[p] ..] for p < ns; the roots at child_start[ns] .. */
        uint32_t *fill = vebs__malloc_array(ctx, (size_t)ns + 1, sizeof *fill);
        if (fill == NULL) {
            status = vebs__out_of_memory("the factor's split");
            goto done;
        }
        memcpy(fill, child_start, ((size_t)ns + 1) * sizeof *fill);
        for (uint32_t k = 0; k < ns; k++)
            children[fill[parent[k] == UINT32_MAX ? ns : parent[k]]++] = k;
        vebs__free(ctx, fill);
        double total = 0, top = 0, best_cost;
        for (uint32_t i = child_start[ns]; i < child_start[ns + 1]; i++)
            total += subtree[frontier[count++] = children[i]];
        best_cost = total;
        for (uint32_t step = 0; step <= SPLIT_STEPS && count > 0; step++) {
            double cost = top + balance(frontier, count, subtree, bin);
            if (cost < best_cost) {
                best_cost = cost, best_count = count;
                memcpy(best, frontier, count * sizeof *best);
                memcpy(best_bin, bin, count);
            }
            uint32_t k = frontier[0]; /* the largest, after balance's sort */
            top += work[k];
            frontier[0] = frontier[--count];
            for (uint32_t i = child_start[k]; i < child_start[k + 1]; i++)
                frontier[count++] = children[i];
        }
    }
    /* Parents above children: from the roots down, a supernode is in its frontier ancestor's part. */
    for (uint32_t i = 0; i < best_count; i++)
        out->part[best[i]] = best_bin[i];
    for (uint32_t k = ns; k-- > 0;)
        if (out->part[k] == 0 && parent[k] != UINT32_MAX && best_count > 0)
            out->part[k] = out->part[parent[k]];
    for (uint32_t k = 0; k < ns; k++)
        if (out->part[k] == 0)
            out->top[out->top_count++] = k;
done:
    vebs__free(ctx, column_super), vebs__free(ctx, parent), vebs__free(ctx, child_start);
    vebs__free(ctx, children), vebs__free(ctx, frontier), vebs__free(ctx, best);
    vebs__free(ctx, bin), vebs__free(ctx, best_bin), vebs__free(ctx, work), vebs__free(ctx, subtree);
    if (status != VEBS_OK)
        vebs__supernodal_split_free(ctx, out);
    return status;
}

void vebs__supernodal_split_free(vebs_context *ctx, vebs__supernodal_split *split)
{
    vebs__free(ctx, split->part);
    vebs__free(ctx, split->top);
    memset(split, 0, sizeof *split);
}

/* ---- The substitutions ----------------------------------------------------------------------- */

/* Columns c0 .. c0 + width - 1 of one supernode (nsrow rows, values `l` column after column, rows
 * `r`, first column k1), forward. */
static VEBS__ALWAYS_INLINE void forward_block(const double *l, const int *r, int nsrow, int k1, int c0, int width,
                                              row_block *z)
{
    row_block zc[VEBS__FEW_COLUMNS];
    const double *col[VEBS__FEW_COLUMNS];
    for (int b = 0; b < width; b++)
        col[b] = l + (size_t)(c0 + b) * nsrow;
    for (int b = 0; b < width; b++) {
        zc[b] = z[k1 + c0 + b];
        for (int a = 0; a < b; a++)
            zc[b] -= col[a][c0 + b] * zc[a];
        zc[b] /= col[b][c0 + b];
        z[k1 + c0 + b] = zc[b];
    }
    for (int e = c0 + width; e < nsrow; e++) {
        row_block sum = col[0][e] * zc[0];
        for (int b = 1; b < width; b++)
            sum += col[b][e] * zc[b];
        z[r[e]] -= sum;
    }
}

/* The same columns backward: the rows below gathered into one sum per column, then their own
 * triangle, last column first. */
static VEBS__ALWAYS_INLINE void backward_block(const double *l, const int *r, int nsrow, int k1, int c0, int width,
                                               row_block *z)
{
    row_block sum[VEBS__FEW_COLUMNS];
    const double *col[VEBS__FEW_COLUMNS];
    for (int b = 0; b < width; b++) {
        col[b] = l + (size_t)(c0 + b) * nsrow;
        sum[b] = (row_block){0};
    }
    for (int e = c0 + width; e < nsrow; e++) {
        row_block zr = z[r[e]];
        for (int b = 0; b < width; b++)
            sum[b] += col[b][e] * zr;
    }
    for (int b = width - 1; b >= 0; b--) {
        row_block zc = z[k1 + c0 + b] - sum[b];
        for (int a = b + 1; a < width; a++)
            zc -= col[b][c0 + a] * z[k1 + c0 + a];
        z[k1 + c0 + b] = zc / col[b][c0 + b];
    }
}

/* Supernode k forward (`forward`) or backward, four columns at a time, the rest (1 to 3) last going
 * forward and first going backward. */
static VEBS__ALWAYS_INLINE void substitute(const vebs__supernodal *L, uint32_t k, int forward, row_block *z)
{
    int k1 = L->first_column[k], nscol = L->first_column[k + 1] - k1, nsrow = L->row_start[k + 1] - L->row_start[k];
    const double *l = L->values + L->value_start[k];
    const int *r = L->rows + L->row_start[k];
    int whole = nscol - nscol % VEBS__FEW_COLUMNS;
    if (forward)
        for (int c0 = 0; c0 < whole; c0 += VEBS__FEW_COLUMNS)
            forward_block(l, r, nsrow, k1, c0, VEBS__FEW_COLUMNS, z);
    switch (nscol - whole) {
    case 3: forward ? forward_block(l, r, nsrow, k1, whole, 3, z) : backward_block(l, r, nsrow, k1, whole, 3, z); break;
    case 2: forward ? forward_block(l, r, nsrow, k1, whole, 2, z) : backward_block(l, r, nsrow, k1, whole, 2, z); break;
    case 1: forward ? forward_block(l, r, nsrow, k1, whole, 1, z) : backward_block(l, r, nsrow, k1, whole, 1, z); break;
    default: break;
    }
    if (!forward)
        for (int c0 = whole - VEBS__FEW_COLUMNS; c0 >= 0; c0 -= VEBS__FEW_COLUMNS)
            backward_block(l, r, nsrow, k1, c0, VEBS__FEW_COLUMNS, z);
}

/* Every supernode of part `p` (ascending forward, descending backward). */
VEBS__WIDE_VECTORS static void substitute_part(const vebs__supernodal *L, const uint8_t *part, uint8_t p, int forward,
                                               row_block *z)
{
    uint32_t ns = L->supernode_count;
    if (forward) {
        for (uint32_t k = 0; k < ns; k++)
            if (part[k] == p)
                substitute(L, k, 1, z);
    } else {
        for (uint32_t k = ns; k-- > 0;)
            if (part[k] == p)
                substitute(L, k, 0, z);
    }
}

VEBS__WIDE_VECTORS static void substitute_top(const vebs__supernodal *L, const vebs__supernodal_split *split,
                                              row_block *z)
{
    for (uint32_t i = 0; i < split->top_count; i++)
        substitute(L, split->top[i], 1, z);
    for (uint32_t i = split->top_count; i-- > 0;)
        substitute(L, split->top[i], 0, z);
}

typedef struct {
    const vebs__supernodal *L;
    const uint8_t *part;
    int forward;
    row_block *z[2]; /* part 1's block, part 2's */
} parts_job;

static void parts_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const parts_job *j = arg;
    (void)worker;
    for (uint32_t p = begin; p < end; p++)
        substitute_part(j->L, j->part, (uint8_t)(p + 1), j->forward, j->z[p]);
}

/* The columns of the supernodes of part `p`: copied from `from` into `to`, or (top, p = 0) added. */
static void move_part_rows(const vebs__supernodal *L, const uint8_t *part, uint8_t p, const row_block *from,
                           row_block *to, int add)
{
    for (uint32_t k = 0; k < L->supernode_count; k++)
        if (part[k] == p)
            for (int c = L->first_column[k]; c < L->first_column[k + 1]; c++)
                to[c] = add ? to[c] + from[c] : from[c];
}

void vebs__supernodal_solve(const vebs_context *ctx, const vebs__supernodal *L, const vebs__supernodal_split *split,
                            double *values, double *second_values)
{
    row_block *z = (row_block *)values, *second = (row_block *)second_values;
    if (split->top_count < L->supernode_count) {
        /* Part 2's block: its own rows, zero on the top's (it never touches part 1's). */
        move_part_rows(L, split->part, 2, z, second, 0);
        for (uint32_t i = 0; i < split->top_count; i++)
            for (int c = L->first_column[split->top[i]]; c < L->first_column[split->top[i] + 1]; c++)
                second[c] = (row_block){0};
        parts_job job = {L, split->part, 1, {z, second}};
        vebs__parallel_for(ctx, 2, 1, parts_range, &job);
        move_part_rows(L, split->part, 0, second, z, 1);
        move_part_rows(L, split->part, 2, second, z, 0);
        substitute_top(L, split, z);
        job.forward = 0, job.z[1] = z;
        vebs__parallel_for(ctx, 2, 1, parts_range, &job);
    } else {
        substitute_top(L, split, z);
    }
}
