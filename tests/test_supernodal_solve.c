/* The few-column supernodal substitutions (numeric/supernodal_solve.h) on factors built by hand, against
 * the known solution: L is a random lower triangle on a given tree of supernodes (every supernode's rows
 * are its own columns and all its ancestors'), Y = L L^T X is formed from L directly in long double,
 * and the solve must give X back. Checked:
 * - the tree's split: the root above, both parts used, every part a union of whole subtrees below the top;
 * - X to 1e-13 relative, with the split and with every supernode in the top (no split);
 * - the same bits with one, two and three threads, and in every lane whatever the other lanes hold;
 * - a chain (no two subtrees to run at once) is left unsplit.
 * Then through the CHOLMOD wrapper: a grid Laplacian's three-column solve (this path) against
 * CHOLMOD's own five-column solve of the same right-hand sides, and its residual. */
#include "common.h"

#include "numeric/cholmod_factor.h"
#include "numeric/supernodal_solve.h"
#include "test_rand.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LANES VEBS__FEW_COLUMNS

typedef struct {
    vebs__supernodal L;
    int *first_column, *row_start, *value_start, *rows;
    double *values;
    uint32_t *parent;
    vebs_context *ctx;
    vebs__supernodal_split split; /* the library's split of this tree */
} hand_factor;

/* Supernodes 0 .. count - 1 with `columns[k]` columns each, numbered so that parent[k] > k
 * (UINT32_MAX for the root); values random, diagonals dominant; and the library's split of it. */
static void hand_make(hand_factor *h, uint32_t count, const int *columns, const uint32_t *parent, uint64_t *seed)
{
    memset(h, 0, sizeof *h);
    h->first_column = calloc(count + 1, sizeof(int));
    h->row_start = calloc(count + 1, sizeof(int));
    h->value_start = calloc(count + 1, sizeof(int));
    h->parent = malloc(count * sizeof *h->parent);
    memcpy(h->parent, parent, count * sizeof *parent);
    for (uint32_t k = 0; k < count; k++)
        h->first_column[k + 1] = h->first_column[k] + columns[k];
    uint32_t n = (uint32_t)h->first_column[count];
    h->rows = malloc((size_t)n * count * sizeof(int));
    for (uint32_t k = 0; k < count; k++) {
        int nrows = 0;
        for (uint32_t a = k; a != UINT32_MAX; a = parent[a])
            for (int c = h->first_column[a]; c < h->first_column[a + 1]; c++)
                h->rows[h->row_start[k] + nrows++] = c;
        h->row_start[k + 1] = h->row_start[k] + nrows;
        h->value_start[k + 1] = h->value_start[k] + nrows * columns[k];
    }
    h->values = malloc((size_t)h->value_start[count] * sizeof(double));
    for (uint32_t k = 0; k < count; k++) {
        int nsrow = h->row_start[k + 1] - h->row_start[k];
        for (int c = 0; c < columns[k]; c++)
            for (int e = 0; e < nsrow; e++)
                h->values[h->value_start[k] + c * nsrow + e] =
                    e < c ? 0 : e == c ? 2 + test_rand_uniform(seed) : test_rand_uniform(seed) - 0.5;
    }
    vebs__supernodal L = {n, count, h->first_column, h->row_start, h->value_start, h->rows, h->values};
    h->L = L;
    CHECK_OK(vebs_context_create(&h->ctx));
    CHECK_OK(vebs__supernodal_split_make(h->ctx, &h->L, &h->split));
}

static void hand_free(hand_factor *h)
{
    free(h->first_column), free(h->row_start), free(h->value_start), free(h->rows), free(h->values);
    free(h->parent);
    vebs__supernodal_split_free(h->ctx, &h->split);
    vebs_context_destroy(h->ctx);
}

/* out += L in (`transpose` 0) or L^T in, every entry L_rj of the supernodal storage once. */
static void multiply_once(const hand_factor *h, const long double *in, long double *out, int transpose)
{
    for (uint32_t k = 0; k < h->L.supernode_count; k++) {
        int k1 = h->first_column[k], nsrow = h->row_start[k + 1] - h->row_start[k];
        for (int c = 0; c < h->first_column[k + 1] - k1; c++)
            for (int e = c; e < nsrow; e++) {
                long double l = h->values[h->value_start[k] + c * nsrow + e];
                size_t r = (size_t)h->rows[h->row_start[k] + e] * LANES, j = (size_t)(k1 + c) * LANES;
                for (int i = 0; i < LANES; i++) {
                    if (transpose)
                        out[j + i] += l * in[r + i];
                    else
                        out[r + i] += l * in[j + i];
                }
            }
    }
}

/* y = L (L^T x) from the supernodal storage, in long double, row-interleaved. */
static void multiply(const hand_factor *h, const double *x, double *y)
{
    size_t size = (size_t)h->L.n * LANES;
    long double *in = calloc(size, sizeof *in), *t = calloc(size, sizeof *t), *u = calloc(size, sizeof *u);
    for (size_t i = 0; i < size; i++)
        in[i] = x[i];
    multiply_once(h, in, t, 1);
    multiply_once(h, t, u, 0);
    for (size_t i = 0; i < size; i++)
        y[i] = (double)u[i];
    free(in), free(t), free(u);
}

/* Solves Y = L L^T X for a random X with `threads` threads; returns the largest error relative to
 * max |X|, the solution in `out`. */
static double solve_known(const hand_factor *h, const vebs__supernodal_split *split, int32_t threads, uint64_t seed,
                          double *out)
{
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads));
    size_t size = (size_t)h->L.n * LANES;
    double *x = calloc(size, sizeof *x), *second = malloc(size * sizeof *second);
    double scale = 0, worst = 0;
    for (size_t i = 0; i < size; i++) {
        x[i] = test_rand_uniform(&seed) * 4 - 2;
        scale = fmax(scale, fabs(x[i]));
    }
    multiply(h, x, out);
    vebs__supernodal_solve(ctx, &h->L, split, out, second);
    for (size_t i = 0; i < size; i++)
        worst = fmax(worst, fabs(out[i] - x[i]));
    free(x), free(second);
    vebs_context_destroy(ctx);
    return worst / scale;
}

/* Part labels below the top are constant over each subtree hanging from it. */
static void check_parts(const hand_factor *h, const vebs__supernodal_split *split)
{
    for (uint32_t k = 0; k < h->L.supernode_count; k++) {
        uint32_t p = h->parent[k];
        if (p != UINT32_MAX && split->part[p] != 0)
            assert_int_equal(split->part[k], split->part[p]);
    }
    uint32_t top = 0;
    for (uint32_t k = 0; k < h->L.supernode_count; k++)
        if (split->part[k] == 0)
            assert_int_equal(split->top[top++], k);
    assert_int_equal(top, split->top_count);
}

static void test_tree(void **state)
{
    (void)state;
    /* A(1) B(5) -> E(3); C(2) D(4) -> F(1); E F -> G(6); H(7) -> G: widths 1 to 7 exercise the blocks of
     * four and every remainder. */
    static const int columns[] = {1, 5, 3, 2, 4, 1, 7, 6};
    static const uint32_t parent[] = {2, 2, 7, 5, 5, 7, 7, UINT32_MAX};
    uint64_t seed = 17;
    hand_factor h;
    hand_make(&h, 8, columns, parent, &seed);
    vebs_context *ctx = h.ctx;
    const vebs__supernodal_split split = h.split;
    assert_int_equal(split.part[7], 0);
    int used[3] = {0, 0, 0};
    for (uint32_t k = 0; k < 8; k++)
        used[split.part[k]]++;
    assert_true(used[1] > 0 && used[2] > 0);
    check_parts(&h, &split);
    size_t size = (size_t)h.L.n * LANES;
    double *one = malloc(size * sizeof *one), *two = malloc(size * sizeof *two), *three = malloc(size * sizeof *three);
    assert_true(solve_known(&h, &split, 1, 5, one) < 1e-13);
    assert_true(solve_known(&h, &split, 2, 5, two) < 1e-13);
    assert_true(solve_known(&h, &split, 3, 5, three) < 1e-13);
    assert_memory_equal(one, two, size * sizeof *one);
    assert_memory_equal(one, three, size * sizeof *one);
    /* No split: every supernode in the top. */
    vebs__supernodal_split whole = {calloc(8, 1), malloc(8 * sizeof(uint32_t)), 8};
    for (uint32_t k = 0; k < 8; k++)
        whole.top[k] = k;
    assert_true(solve_known(&h, &whole, 2, 5, two) < 1e-13);
    /* A lane's bits do not depend on the others: lane 0 with the other lanes zero, then with them
     * random (L L^T acts on each lane alone, so lane 0 of Y is the same in both). */
    double *x = calloc(size, sizeof *x), *y = malloc(size * sizeof *y), *full = malloc(size * sizeof *full);
    double *second = malloc(size * sizeof *second);
    uint64_t s = 23;
    for (size_t i = 0; i < size; i++)
        x[i] = i % LANES == 0 ? test_rand_uniform(&s) : 0;
    multiply(&h, x, y);
    for (size_t i = 0; i < size; i++)
        if (i % LANES)
            x[i] = test_rand_uniform(&s);
    multiply(&h, x, full);
    vebs__supernodal_solve(ctx, &h.L, &split, y, second);
    vebs__supernodal_solve(ctx, &h.L, &split, full, second);
    for (size_t i = 0; i < h.L.n; i++)
        assert_memory_equal(&full[i * LANES], &y[i * LANES], sizeof(double));
    free(x), free(y), free(second), free(full), free(one), free(two), free(three);
    free(whole.part), free(whole.top);
    hand_free(&h);
}

static void test_chain(void **state)
{
    (void)state;
    static const int columns[] = {3, 1, 4, 2};
    static const uint32_t parent[] = {1, 2, 3, UINT32_MAX};
    uint64_t seed = 3;
    hand_factor h;
    hand_make(&h, 4, columns, parent, &seed);
    assert_int_equal(h.split.top_count, 4);
    double *out = malloc((size_t)h.L.n * LANES * sizeof *out);
    assert_true(solve_known(&h, &h.split, 2, 9, out) < 1e-13);
    free(out);
    hand_free(&h);
}

/* A side x side grid Laplacian plus 0.01 I, upper triangle in compressed columns. */
static void grid_matrix(uint32_t side, int32_t **start, int32_t **row, double **value)
{
    uint32_t n = side * side;
    *start = malloc((n + 1) * sizeof **start);
    *row = malloc(3 * (size_t)n * sizeof **row);
    *value = malloc(3 * (size_t)n * sizeof **value);
    int32_t nz = 0;
    for (uint32_t j = 0; j < n; j++) {
        (*start)[j] = nz;
        uint32_t x = j % side, y = j / side;
        if (y > 0)
            (*row)[nz] = (int32_t)(j - side), (*value)[nz++] = -1;
        if (x > 0)
            (*row)[nz] = (int32_t)(j - 1), (*value)[nz++] = -1;
        (*row)[nz] = (int32_t)j, (*value)[nz++] = 4.01;
    }
    (*start)[n] = nz;
}

static void test_cholmod_path(void **state)
{
    (void)state;
    uint32_t side = 60, n = side * side;
    int32_t *start, *row;
    double *value;
    grid_matrix(side, &start, &row, &value);
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 2));
    vebs__cholmod *f;
    CHECK_OK(vebs__cholmod_factorize(ctx, n, start, row, value, &f, NULL));
    vebs__cholmod_work *w;
    CHECK_OK(vebs__cholmod_work_create(f, &w));
    double *b = malloc(5 * (size_t)n * sizeof *b), *three = malloc(3 * (size_t)n * sizeof *three);
    uint64_t seed = 11;
    for (size_t i = 0; i < 5 * (size_t)n; i++)
        b[i] = test_rand_uniform(&seed) - 0.5;
    memcpy(b + 3 * (size_t)n, b, 2 * (size_t)n * sizeof *b);
    const double *x;
    CHECK_OK(vebs__cholmod_solve(w, b, 3, &x));
    memcpy(three, x, 3 * (size_t)n * sizeof *three);
    CHECK_OK(vebs__cholmod_solve(w, b, 5, &x)); /* CHOLMOD's supernodal kernels */
    double worst = 0, scale = 0, residual = 0;
    for (size_t i = 0; i < 3 * (size_t)n; i++) {
        worst = fmax(worst, fabs(three[i] - x[i]));
        scale = fmax(scale, fabs(x[i]));
    }
    assert_true(worst <= 1e-13 * scale);
    for (uint32_t c = 0; c < 3; c++)
        for (uint32_t j = 0; j < n; j++) { /* (A x)_j from the upper triangle, both halves */
            double sum = 0;
            for (int32_t p = start[j]; p < start[j + 1]; p++) /* the upper half's column j */
                sum += value[p] * three[c * n + row[p]];
            for (uint32_t k = j + 1; k < n && k <= j + side; k++) /* its transpose: row j of later columns */
                for (int32_t p = start[k]; p < start[k + 1]; p++)
                    if ((uint32_t)row[p] == j)
                        sum += value[p] * three[c * n + k];
            residual = fmax(residual, fabs(sum - b[c * n + j]));
        }
    assert_true(residual < 1e-12);
    free(b), free(three);
    vebs__cholmod_work_destroy(w);
    vebs__cholmod_destroy(f);
    vebs_context_destroy(ctx);
    free(start), free(row), free(value);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tree),
        cmocka_unit_test(test_chain),
        cmocka_unit_test(test_cholmod_path),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
