/*
 * Internal core: the context's struct, allocation through the host's hooks, status reporting with a
 * thread-local message, reference counting, progress and logging. Every lib/ file includes this.
 */
#ifndef VEBS_CORE_H
#define VEBS_CORE_H

#include "vebs/vebs.h"

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define VEBS_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define VEBS_PRINTF(a, b)
#endif

/* A static function inlined at every call even when large: for kernels called with a constant
 * argument (a lane count) that must be specialised for it at each call. */
#if defined(__GNUC__)
#define VEBS__ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define VEBS__ALWAYS_INLINE inline
#endif

/* A hot loop compiled twice, for AVX2 and for the build's baseline, the version picked once at load
 * time by the CPU (GCC's target_clones; x86-64 ELF only, elsewhere one version). AVX2 without FMA:
 * the same IEEE operations on vectors twice as wide, nothing fused, so both versions give the same
 * bits. Static functions only (a clone's dispatcher would be exported); not under the sanitizers,
 * whose runtimes are not ready when the dispatchers run at load time. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__ELF__) && \
    !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
#define VEBS__WIDE_VECTORS __attribute__((target_clones("avx2", "default")))
#else
#define VEBS__WIDE_VECTORS
#endif

struct vebs_context {
    int32_t refs; /* atomic: the host's reference plus one per live handle made from it */
    vebs_malloc_fn malloc_fn;
    vebs_realloc_fn realloc_fn;
    vebs_free_fn free_fn;
    void *alloc_user;
    vebs_log_fn log_fn;
    void *log_user;
    int32_t log_level;
    vebs_progress_fn progress_fn;
    void *progress_user;
    int32_t threads;
};

/* The context a NULL argument stands for (allocator malloc, one thread, no hooks). */
vebs_context *vebs__default_context(void);
/* ctx, or the default context when ctx is NULL. */
vebs_context *vebs__context_or_default(vebs_context *ctx);
void vebs__context_retain(vebs_context *ctx);
void vebs__context_release(vebs_context *ctx);
/* Resolved worker count (>= 1). */
int32_t vebs__context_threads(const vebs_context *ctx);

/* The head of every reference-counted handle (its first member, `base`): the atomic count, the
 * host's reference plus one per handle that keeps this one alive, and the context the handle was
 * made from, retained. */
typedef struct vebs__object {
    int32_t refs;
    vebs_context *ctx;
} vebs__object;

/* Starts an object with the caller's one reference, on `ctx` (retained). */
void vebs__object_init(vebs__object *object, vebs_context *ctx);
/* Takes a reference. The handle may be const: what it holds never changes, only how many keep it. */
void vebs__object_retain(const vebs__object *object);
/* Drops a reference; nonzero when it was the last, and the caller frees the handle (releasing the
 * context last, with vebs__context_release). */
int vebs__object_release(const vebs__object *object);

/* Allocation through the context's hooks. Sizes of zero allocate one byte. Overflowing products
 * return NULL. None of them set the error message: callers use VEBS__OOM. */
void *vebs__malloc(vebs_context *ctx, size_t size);
void *vebs__calloc(vebs_context *ctx, size_t count, size_t size);
void *vebs__realloc(vebs_context *ctx, void *pointer, size_t size);
void vebs__free(vebs_context *ctx, void *pointer);
/* Allocates count * size bytes, checking the product; NULL on overflow or failure. */
void *vebs__malloc_array(vebs_context *ctx, size_t count, size_t size);

/* Sets the thread's error message and returns `status` (so: return vebs__fail(...);). */
int32_t vebs__fail(int32_t status, const char *format, ...) VEBS_PRINTF(2, 3);
/* Puts the formatted context and ": " before the thread's current error message (which an inner
 * call set) and returns `status`: how a caller names the item an inner failure was about. */
int32_t vebs__fail_within(int32_t status, const char *format, ...) VEBS_PRINTF(2, 3);
int32_t vebs__out_of_memory(const char *what);
/* Clears the thread's error message (called at the start of public calls that can fail). */
void vebs__clear_error(void);

/* Logging: formats only when the level is enabled. */
void vebs__log(const vebs_context *ctx, int32_t level, const char *format, ...) VEBS_PRINTF(3, 4);
/* Reports progress; returns VEBS_ERROR_CANCELLED (with the message set) when the host cancels. */
int32_t vebs__progress(const vebs_context *ctx, int32_t stage, double fraction);

/* Host arrays: validates pointer/count/stride/type of a position array (3 coordinates). */
int32_t vebs__check_positions(const void *positions, uint32_t count, uint32_t stride, int32_t type,
                              const char *name);
/* Reads vertex i of a host position array into xyz (double). */
void vebs__read_position(const void *positions, uint32_t stride, int32_t type, uint32_t i, double *xyz);
/* Copies a host position array into packed doubles, failing with VEBS_ERROR_NON_FINITE on NaN/Inf. */
int32_t vebs__import_positions(const void *positions, uint32_t count, uint32_t stride, int32_t type,
                               double *out, const char *name);
/* VEBS_ERROR_BUFFER_TOO_SMALL ("the output holds <capacity> <what>, but <needed> are needed") when an
 * output buffer of `capacity` elements cannot hold `needed`; VEBS_OK otherwise. */
int32_t vebs__check_capacity(uint64_t capacity, uint64_t needed, const char *what);
/* Writes packed doubles into a host position array. */
void vebs__export_positions(const double *xyz, uint32_t count, void *out, uint32_t stride, int32_t type);
/* A copy call's output: checks the host array `out` (named "<call> output") and that its `capacity`
 * holds `count` vertices, then writes them. */
int32_t vebs__copy_positions_out(const double *xyz, uint32_t count, void *out, uint32_t capacity, uint32_t stride,
                                 int32_t type, const char *call);

#define VEBS__CHECK_NULL(p)                                                                         \
    do {                                                                                            \
        if ((p) == NULL)                                                                            \
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: argument '%s' is NULL", __func__, #p); \
    } while (0)

#endif
