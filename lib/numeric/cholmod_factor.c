/* CHOLMOD behind one small interface: allocation scopes routing SuiteSparse's memory through the
 * owning context, AMD analysis, supernodal LL' factorization, multi-right-hand-side solves with
 * per-call workspace, and CHOLMOD statuses mapped to vebs statuses with messages. */
#include "numeric/cholmod_factor.h"

#include "numeric/supernodal_solve.h"

#include <cholmod.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

struct vebs__cholmod {
    vebs_context *ctx;
    cholmod_factor *factor;
    uint32_t n;
    double nonzeros;
    vebs__supernodal view;         /* of a supernodal factor, for the few-column solve */
    vebs__supernodal_split split;
};

/* ---- Allocation scopes ---------------------------------------------------------------------- */

/* The hooks found in SuiteSparse_config when ours were installed: used outside any scope. */
static struct {
    void *(*malloc_fn)(size_t);
    void *(*calloc_fn)(size_t, size_t);
    void *(*realloc_fn)(void *, size_t);
    void (*free_fn)(void *);
} g_previous = {malloc, calloc, realloc, free};

static pthread_once_t g_install_once = PTHREAD_ONCE_INIT;
static _Thread_local vebs_context *t_scope;

static void *scoped_malloc(size_t size)
{
    vebs_context *ctx = t_scope;
    return ctx ? vebs__malloc(ctx, size) : g_previous.malloc_fn(size);
}

static void *scoped_calloc(size_t count, size_t size)
{
    vebs_context *ctx = t_scope;
    return ctx ? vebs__calloc(ctx, count, size) : g_previous.calloc_fn(count, size);
}

static void *scoped_realloc(void *pointer, size_t size)
{
    vebs_context *ctx = t_scope;
    return ctx ? vebs__realloc(ctx, pointer, size) : g_previous.realloc_fn(pointer, size);
}

static void scoped_free(void *pointer)
{
    vebs_context *ctx = t_scope;
    if (ctx)
        vebs__free(ctx, pointer);
    else
        g_previous.free_fn(pointer);
}

static void install_hooks(void)
{
    if (SuiteSparse_config.malloc_func && SuiteSparse_config.calloc_func && SuiteSparse_config.realloc_func &&
        SuiteSparse_config.free_func) {
        g_previous.malloc_fn = SuiteSparse_config.malloc_func;
        g_previous.calloc_fn = SuiteSparse_config.calloc_func;
        g_previous.realloc_fn = SuiteSparse_config.realloc_func;
        g_previous.free_fn = SuiteSparse_config.free_func;
    }
    SuiteSparse_config.malloc_func = scoped_malloc;
    SuiteSparse_config.calloc_func = scoped_calloc;
    SuiteSparse_config.realloc_func = scoped_realloc;
    SuiteSparse_config.free_func = scoped_free;
}

/* Makes `ctx` the allocator of SuiteSparse on this thread; returns the scope to restore. Memory that
 * CHOLMOD allocates in a scope of a context is freed in a scope of the same context. */
static vebs_context *scope_enter(vebs_context *ctx)
{
    pthread_once(&g_install_once, install_hooks);
    vebs_context *previous = t_scope;
    t_scope = ctx;
    return previous;
}

static void scope_leave(vebs_context *previous) { t_scope = previous; }

/* ---- Statuses -------------------------------------------------------------------------------- */

static int32_t map_status(const cholmod_common *cc, const char *what)
{
    switch (cc->status) {
    case CHOLMOD_OK:
    case CHOLMOD_DSMALL: return VEBS_OK;
    case CHOLMOD_OUT_OF_MEMORY: return vebs__out_of_memory(what);
    case CHOLMOD_TOO_LARGE:
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%s: the factor's size overflows CHOLMOD's 32-bit indices", what);
    case CHOLMOD_NOT_POSDEF:
        return vebs__fail(VEBS_ERROR_NOT_POSITIVE_DEFINITE, "%s: the matrix is not positive definite", what);
    default: return vebs__fail(VEBS_ERROR_INTERNAL, "%s: CHOLMOD reported status %d", what, cc->status);
    }
}

static void common_start(cholmod_common *cc)
{
    cholmod_start(cc);
    cc->print = 0; /* statuses are returned, never printed */
    cc->error_handler = NULL;
}

/* ---- Factor ---------------------------------------------------------------------------------- */

/* A CHOLMOD view of the caller's upper triangle in compressed columns (nothing copied). */
static void matrix_view(uint32_t n, const int32_t *column_start, const int32_t *row, const double *value,
                        cholmod_sparse *a)
{
    memset(a, 0, sizeof *a);
    a->nrow = a->ncol = n;
    a->nzmax = (size_t)column_start[n];
    a->p = (void *)column_start;
    a->i = (void *)row;
    a->x = (void *)value;
    a->stype = 1;
    a->itype = CHOLMOD_INT;
    a->xtype = CHOLMOD_REAL;
    a->dtype = CHOLMOD_DOUBLE;
    a->sorted = 1;
    a->packed = 1;
}

/* The numeric factorization of `a` into `factor` (analysed on a's pattern), with the breakdown column of
 * an indefinite matrix in the message and in *failed_column. */
static int32_t numeric(cholmod_sparse *a, cholmod_factor *factor, cholmod_common *cc, const char *what,
                       uint32_t *failed_column)
{
    cholmod_factorize(a, factor, cc);
    if (cc->status != CHOLMOD_NOT_POSDEF)
        return map_status(cc, what);
    uint32_t column = factor->minor < factor->n ? (uint32_t)((const int *)factor->Perm)[factor->minor] : 0;
    if (failed_column)
        *failed_column = column;
    return vebs__fail(VEBS_ERROR_NOT_POSITIVE_DEFINITE, "%s: not positive definite at unknown %u", what, column);
}

/* The few-column solve's view of a supernodal factor's arrays (valid until it is freed). */
static void set_view(vebs__cholmod *f)
{
    const cholmod_factor *L = f->factor;
    vebs__supernodal v = {f->n, (uint32_t)L->nsuper, L->super, L->pi, L->px, L->s, L->x};
    f->view = v;
}

/* Ordering: AMD alone (nmethods = 1). On meshes it finds a fill within a few percent of METIS's nested
 * dissection at a fraction of the analysis time, it is deterministic, and all its memory comes from
 * SuiteSparse's hooks (METIS allocates on its own). */
int32_t vebs__cholmod_factorize(vebs_context *ctx, uint32_t n, const int32_t *column_start, const int32_t *row,
                                const double *value, vebs__cholmod **out, uint32_t *failed_column)
{
    *out = NULL;
    if (failed_column)
        *failed_column = UINT32_MAX;
    if (n > INT32_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "a system of %u unknowns is beyond CHOLMOD's 32-bit indices", n);
    vebs__cholmod *f = vebs__calloc(ctx, 1, sizeof *f);
    if (f == NULL)
        return vebs__out_of_memory("the factor's handle");
    vebs_context *previous = scope_enter(ctx);
    cholmod_common cc;
    common_start(&cc);
    cc.supernodal = CHOLMOD_SUPERNODAL;
    cc.nmethods = 1;
    cc.method[0].ordering = CHOLMOD_AMD;
    cholmod_sparse a;
    matrix_view(n, column_start, row, value, &a);
    int32_t status = VEBS_OK;
    cholmod_factor *factor = cholmod_analyze(&a, &cc);
    if (factor == NULL)
        status = map_status(&cc, "analysing the system matrix");
    else {
        f->nonzeros = cc.lnz;
        status = numeric(&a, factor, &cc, "factorizing the system matrix", failed_column);
    }
    f->factor = factor;
    f->n = n;
    if (status == VEBS_OK && factor->is_super) {
        set_view(f);
        status = vebs__supernodal_split_make(ctx, &f->view, &f->split);
    }
    if (status != VEBS_OK)
        cholmod_free_factor(&f->factor, &cc);
    cholmod_finish(&cc);
    scope_leave(previous);
    if (status != VEBS_OK) {
        vebs__free(ctx, f);
        return status;
    }
    f->ctx = ctx;
    vebs__context_retain(ctx);
    *out = f;
    return VEBS_OK;
}

/* cholmod_factorize on an existing factor reuses its symbolic analysis (permutation, supernodes) and
 * recomputes the numbers: the cheap path when only values change on a fixed pattern. */
int32_t vebs__cholmod_refactorize(vebs__cholmod *f, const int32_t *column_start, const int32_t *row,
                                  const double *value, uint32_t *failed_column)
{
    if (failed_column)
        *failed_column = UINT32_MAX;
    vebs_context *previous = scope_enter(f->ctx);
    cholmod_common cc;
    common_start(&cc);
    cc.supernodal = CHOLMOD_SUPERNODAL;
    cholmod_sparse a;
    matrix_view(f->n, column_start, row, value, &a);
    int32_t status = numeric(&a, f->factor, &cc, "refactorizing the system matrix", failed_column);
    if (f->factor->is_super)
        set_view(f);
    cholmod_finish(&cc);
    scope_leave(previous);
    return status;
}

struct vebs__cholmod_work {
    const vebs__cholmod *factor;
    cholmod_common common;
    cholmod_dense *e;      /* the supernodal solve's workspace: columns x maxesize, grown on demand */
    double *x;             /* vebs__cholmod_solve's permuted block and solution, columns x n each, */
    double *y;             /* grown on demand */
    size_t x_capacity;     /* doubles in x and in y */
    double *rows, *second; /* the few-column solve's row-interleaved blocks, n x VEBS__FEW_COLUMNS */
};

int32_t vebs__cholmod_work_create(const vebs__cholmod *f, vebs__cholmod_work **out)
{
    *out = NULL;
    vebs__cholmod_work *w = vebs__calloc(f->ctx, 1, sizeof *w);
    if (w == NULL)
        return vebs__out_of_memory("a solve's CHOLMOD workspace");
    w->factor = f;
    vebs_context *previous = scope_enter(f->ctx);
    common_start(&w->common);
    scope_leave(previous);
    *out = w;
    return VEBS_OK;
}

void vebs__cholmod_work_destroy(vebs__cholmod_work *w)
{
    if (w == NULL)
        return;
    vebs_context *ctx = w->factor->ctx;
    vebs_context *previous = scope_enter(ctx);
    cholmod_free_dense(&w->e, &w->common);
    cholmod_finish(&w->common);
    scope_leave(previous);
    vebs__free(ctx, w->x);
    vebs__free(ctx, w->y);
    vebs__free(ctx, w->rows);
    vebs__free(ctx, w->second);
    vebs__free(ctx, w);
}

const int32_t *vebs__cholmod_permutation(const vebs__cholmod *f) { return (const int32_t *)f->factor->Perm; }

/* A CHOLMOD header over the caller's column block (nothing copied). */
static void dense_view(uint32_t n, uint32_t columns, double *values, cholmod_dense *d)
{
    memset(d, 0, sizeof *d);
    d->nrow = n;
    d->ncol = columns;
    d->nzmax = (size_t)n * (columns ? columns : 1);
    d->d = n;
    d->x = values;
    d->xtype = CHOLMOD_REAL;
    d->dtype = CHOLMOD_DOUBLE;
}

/* Up to VEBS__FEW_COLUMNS columns of n into the work's row-interleaved block, solved there
 * (numeric/supernodal_solve.h), and back. */
static int32_t solve_few(vebs__cholmod_work *w, double *y, uint32_t rhs_count)
{
    const vebs__cholmod *f = w->factor;
    size_t n = f->n, lanes = VEBS__FEW_COLUMNS;
    if (w->rows == NULL) {
        w->rows = vebs__malloc_array(f->ctx, n * lanes, sizeof *w->rows);
        w->second = vebs__malloc_array(f->ctx, n * lanes, sizeof *w->second);
        if (w->rows == NULL || w->second == NULL) {
            vebs__free(f->ctx, w->rows), vebs__free(f->ctx, w->second);
            w->rows = w->second = NULL;
            return vebs__out_of_memory("the solve's rows");
        }
    }
    for (size_t i = 0; i < n; i++)
        for (size_t c = 0; c < lanes; c++)
            w->rows[i * lanes + c] = c < rhs_count ? y[c * n + i] : 0;
    vebs__supernodal_solve(f->ctx, &f->view, &f->split, w->rows, w->second);
    for (size_t c = 0; c < rhs_count; c++)
        for (size_t i = 0; i < n; i++)
            y[c * n + i] = w->rows[i * lanes + c];
    return VEBS_OK;
}

/* Y <- L^-T L^-1 Y, all columns at once: for a supernodal factor cholmod_super_lsolve and
 * cholmod_super_ltsolve, one dtrsm and one dgemm per supernode over every column (BLAS-3), on the
 * caller's block itself, with E (columns x maxesize) reused between calls; for a simplicial one
 * cholmod_solve2 with CHOLMOD_LDLt (D = I for LL'), which applies no permutation either. These are
 * the kernels cholmod_solve2(CHOLMOD_A) runs between its permutation of B and its inverse. */
int32_t vebs__cholmod_solve_permuted(vebs__cholmod_work *w, double *y, uint32_t rhs_count)
{
    const vebs__cholmod *f = w->factor;
    cholmod_factor *L = f->factor;
    if (f->n == 0 || rhs_count == 0)
        return VEBS_OK;
    if (L->is_super && rhs_count <= VEBS__FEW_COLUMNS)
        return solve_few(w, y, rhs_count);
    vebs_context *previous = scope_enter(f->ctx);
    cholmod_dense block;
    dense_view(f->n, rhs_count, y, &block);
    int32_t status = VEBS_OK;
    if (L->is_super) {
        size_t need = (size_t)rhs_count * (L->maxesize ? L->maxesize : 1);
        if (w->e == NULL || w->e->nzmax < need) {
            cholmod_free_dense(&w->e, &w->common);
            w->e = cholmod_allocate_dense(need, 1, need, CHOLMOD_REAL, &w->common);
        }
        if (w->e == NULL)
            status = map_status(&w->common, "allocating the solve's workspace");
        else if (!cholmod_super_lsolve(L, &block, w->e, &w->common) ||
                 !cholmod_super_ltsolve(L, &block, w->e, &w->common))
            status = map_status(&w->common, "solving with the factor");
    } else {
        cholmod_dense *x = cholmod_solve(CHOLMOD_LDLt, L, &block, &w->common);
        if (x == NULL)
            status = map_status(&w->common, "solving with the factor");
        else
            memcpy(y, x->x, (size_t)f->n * rhs_count * sizeof *y);
        cholmod_free_dense(&x, &w->common);
    }
    scope_leave(previous);
    return status;
}

/* X = A^-1 B = P^T L^-T L^-1 P B: B permuted into the work's block, solved there, and permuted back
 * into the work's solution block. L is only read. */
int32_t vebs__cholmod_solve(vebs__cholmod_work *w, const double *b, uint32_t rhs_count, const double **x)
{
    const vebs__cholmod *f = w->factor;
    size_t n = f->n, need = n * rhs_count;
    *x = NULL;
    if (need > w->x_capacity) {
        vebs__free(f->ctx, w->x);
        vebs__free(f->ctx, w->y);
        w->x_capacity = 0;
        w->x = vebs__malloc_array(f->ctx, need, sizeof *w->x);
        w->y = vebs__malloc_array(f->ctx, need, sizeof *w->y);
        if (w->x == NULL || w->y == NULL)
            return vebs__out_of_memory("the solve's blocks");
        w->x_capacity = need;
    }
    const int32_t *perm = vebs__cholmod_permutation(f);
    for (size_t c = 0; c < rhs_count; c++)
        for (size_t i = 0; i < n; i++)
            w->y[c * n + i] = b[c * n + (size_t)perm[i]];
    int32_t status = vebs__cholmod_solve_permuted(w, w->y, rhs_count);
    if (status != VEBS_OK)
        return status;
    for (size_t c = 0; c < rhs_count; c++)
        for (size_t i = 0; i < n; i++)
            w->x[c * n + (size_t)perm[i]] = w->y[c * n + i];
    *x = w->x;
    return VEBS_OK;
}

int64_t vebs__cholmod_nonzeros(const vebs__cholmod *f) { return (int64_t)f->nonzeros; }

void vebs__cholmod_destroy(vebs__cholmod *f)
{
    if (f == NULL)
        return;
    vebs_context *ctx = f->ctx;
    vebs_context *previous = scope_enter(ctx);
    cholmod_common cc;
    common_start(&cc);
    cholmod_free_factor(&f->factor, &cc);
    cholmod_finish(&cc);
    scope_leave(previous);
    vebs__supernodal_split_free(ctx, &f->split);
    vebs__free(ctx, f);
    vebs__context_release(ctx);
}
