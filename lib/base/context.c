/* The context: the host's allocator, log and progress hooks and thread count, shared by every handle
 * made from it and kept alive by reference counts. */
#include "base/core.h"
#include "base/params.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void *default_malloc(void *user, uint64_t size)
{
    (void)user;
    return malloc((size_t)size);
}

static void *default_realloc(void *user, void *pointer, uint64_t size)
{
    (void)user;
    return realloc(pointer, (size_t)size);
}

static void default_free(void *user, void *pointer)
{
    (void)user;
    free(pointer);
}

/* A context's initial settings with `refs` references. The default context is never freed: its
 * count starts high and handles only add and drop refs, atomically, from any thread; so a new
 * context starts from these settings, never from a copy of the default context's struct (its
 * count would be read while another thread changes it). */
#define CONTEXT_DEFAULTS(refs)                                                                        \
    {(refs), default_malloc, default_realloc, default_free, NULL, NULL, NULL, VEBS_LOG_WARNING, NULL, NULL, 1}
static vebs_context g_default_context = CONTEXT_DEFAULTS(1 << 30);

vebs_context *vebs__default_context(void) { return &g_default_context; }

vebs_context *vebs__context_or_default(vebs_context *ctx) { return ctx ? ctx : &g_default_context; }

static void ref_inc(int32_t *refs) { __atomic_add_fetch(refs, 1, __ATOMIC_RELAXED); }

/* Nonzero when the count dropped to zero. */
static int ref_dec(int32_t *refs) { return __atomic_sub_fetch(refs, 1, __ATOMIC_ACQ_REL) == 0; }

void vebs__context_retain(vebs_context *ctx) { ref_inc(&ctx->refs); }

void vebs__context_release(vebs_context *ctx)
{
    if (ctx != &g_default_context && ref_dec(&ctx->refs))
        free(ctx);
}

void vebs__object_init(vebs__object *object, vebs_context *ctx)
{
    object->refs = 1;
    object->ctx = ctx;
    vebs__context_retain(ctx);
}

/* Handles live on the heap and are never const objects, so the count of a const handle is the one
 * thing written through the cast. */
void vebs__object_retain(const vebs__object *object) { ref_inc(&((vebs__object *)object)->refs); }

int vebs__object_release(const vebs__object *object) { return ref_dec(&((vebs__object *)object)->refs); }

int32_t vebs__context_threads(const vebs_context *ctx)
{
    if (ctx->threads > 0)
        return ctx->threads;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    return cores > 0 ? (int32_t)(cores < 256 ? cores : 256) : 1;
}

void *vebs__malloc(vebs_context *ctx, size_t size)
{
    return ctx->malloc_fn(ctx->alloc_user, size ? (uint64_t)size : 1u);
}

void *vebs__malloc_array(vebs_context *ctx, size_t count, size_t size)
{
    if (size != 0 && count > SIZE_MAX / size)
        return NULL;
    return vebs__malloc(ctx, count * size);
}

void *vebs__calloc(vebs_context *ctx, size_t count, size_t size)
{
    void *p = vebs__malloc_array(ctx, count, size);
    if (p)
        memset(p, 0, count * size);
    return p;
}

void *vebs__realloc(vebs_context *ctx, void *pointer, size_t size)
{
    if (pointer == NULL)
        return vebs__malloc(ctx, size);
    return ctx->realloc_fn(ctx->alloc_user, pointer, size ? (uint64_t)size : 1u);
}

void vebs__free(vebs_context *ctx, void *pointer)
{
    if (pointer)
        ctx->free_fn(ctx->alloc_user, pointer);
}

void vebs__log(const vebs_context *ctx, int32_t level, const char *format, ...)
{
    if (ctx->log_fn == NULL || level > ctx->log_level)
        return;
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    ctx->log_fn(ctx->log_user, level, message);
}

int32_t vebs__progress(const vebs_context *ctx, int32_t stage, double fraction)
{
    if (ctx->progress_fn && ctx->progress_fn(ctx->progress_user, stage, fraction) != 0)
        return vebs__fail(VEBS_ERROR_CANCELLED, "cancelled by the progress callback (stage %d, %.0f%% done)",
                          stage, 100.0 * fraction);
    return VEBS_OK;
}

VEBS_API int32_t vebs_version_number(void) { return VEBS_VERSION_NUMBER; }

VEBS_API int32_t vebs_context_create(vebs_context **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    vebs_context *ctx = malloc(sizeof *ctx);
    if (ctx == NULL)
        return vebs__out_of_memory("a context");
    static const vebs_context fresh = CONTEXT_DEFAULTS(1);
    *ctx = fresh;
    *out = ctx;
    return VEBS_OK;
}

/* A context made by vebs_context_create was allocated with malloc; moving it under a host allocator
 * would free it with the wrong hook, so the struct itself always stays on malloc. */
VEBS_API int32_t vebs_context_set_allocator(vebs_context *ctx, vebs_malloc_fn malloc_fn,
                                            vebs_realloc_fn realloc_fn, vebs_free_fn free_fn, void *user)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ctx);
    if ((malloc_fn == NULL) != (free_fn == NULL) || (malloc_fn == NULL) != (realloc_fn == NULL))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_context_set_allocator: give all three hooks, or none for the default");
    if (__atomic_load_n(&ctx->refs, __ATOMIC_ACQUIRE) != 1)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_context_set_allocator: handles already use this context's allocator; "
                          "set it before creating any");
    ctx->malloc_fn = malloc_fn ? malloc_fn : default_malloc;
    ctx->realloc_fn = realloc_fn ? realloc_fn : default_realloc;
    ctx->free_fn = free_fn ? free_fn : default_free;
    ctx->alloc_user = user;
    return VEBS_OK;
}

VEBS_API int32_t vebs_context_set_log(vebs_context *ctx, vebs_log_fn log_fn, void *user)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ctx);
    ctx->log_fn = log_fn;
    ctx->log_user = user;
    return VEBS_OK;
}

VEBS_API int32_t vebs_context_set_progress(vebs_context *ctx, vebs_progress_fn progress_fn, void *user)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ctx);
    ctx->progress_fn = progress_fn;
    ctx->progress_user = user;
    return VEBS_OK;
}

static const vebs__param PARAMS[] = {
    {VEBS_CONTEXT_THREADS, VEBS__PARAM_I32, "VEBS_CONTEXT_THREADS", 0, 256, offsetof(vebs_context, threads), 0,
     "must be 0 (all cores) to 256"},
    {VEBS_CONTEXT_LOG_LEVEL, VEBS__PARAM_I32, "VEBS_CONTEXT_LOG_LEVEL", 0, VEBS_LOG_DEBUG,
     offsetof(vebs_context, log_level), 0, "must be 0 to 4"},
};
static const vebs__param_table TABLE = VEBS__PARAM_TABLE("vebs_context", "ctx", PARAMS, VEBS__PARAM_I32);

VEBS_API int32_t vebs_context_bounds_f64(int32_t key, double *min_value, double *max_value)
{
    return vebs__param_bounds(&TABLE, key, min_value, max_value);
}

VEBS_API int32_t vebs_context_set_i32(vebs_context *ctx, int32_t key, int32_t value)
{
    return vebs__param_set_i32(&TABLE, ctx, key, value, NULL);
}

static int context_query_i32(const void *object, int32_t key, int32_t *value)
{
    if (key != VEBS_CONTEXT_THREADS_IN_USE)
        return 0;
    *value = vebs__context_threads(object);
    return 1;
}

VEBS_API int32_t vebs_context_get_i32(const vebs_context *ctx, int32_t key, int32_t *value)
{
    return vebs__param_get_i32(&TABLE, ctx, key, value, context_query_i32);
}

VEBS_API void vebs_context_destroy(vebs_context *ctx)
{
    if (ctx)
        vebs__context_release(ctx);
}
