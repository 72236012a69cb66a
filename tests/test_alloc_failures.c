/* Allocation failure injection through a whole pipeline (SQLite's method): the context's allocator
 * fails its k-th call, for every k from 0 to the last allocation of a full run on a small mesh (OBJ
 * from memory and from a file, virtual-edge detection and thinning, the edges and markers files,
 * identity correspondence, solver with virtual edges and pins, assembly, batch and single solves,
 * intersector, glTF export to memory). Each call must return VEBS_OK or VEBS_ERROR_OUT_OF_MEMORY,
 * and an OUT_OF_MEMORY must come from the injected failure. The failed call is then repeated (the
 * allocator fails only once), the run goes on, and its results must equal a run without failures bit
 * for bit: the handles were left usable. After destroying everything no block may be live.
 *
 * A second test checks that CHOLMOD's allocations go through the context (SuiteSparse_config's hooks,
 * lib/numeric/cholmod_factor.c): the program interposes malloc/calloc/realloc/free and the aligned
 * allocators, and counts every allocation made during assembly and solves that does not come from
 * the context's allocator, by the library that made it. */
#define _GNU_SOURCE /* dladdr, M_PI */
#include "common.h"

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- The mesh: a sheet folded into a U (a thin double layer, so detection finds edges) --------- */

#define NX 40
#define NY 8
#define GAP 0.3
#define ARM 3.0
#define WIDTH 1.5
#define SHAPES 3

/* Point at arc length s along the fold's profile: out along z = +GAP/2, around a half circle, back
 * along z = -GAP/2. */
static void profile(double s, double *x, double *z)
{
    double r = GAP / 2, bend = M_PI * r;
    if (s < ARM) {
        *x = s, *z = r;
    } else if (s < ARM + bend) {
        double a = (s - ARM) / r;
        *x = ARM + r * sin(a), *z = r * cos(a);
    } else {
        *x = ARM - (s - ARM - bend), *z = -r;
    }
}

static char *sheet_obj(size_t *size)
{
    size_t capacity = 1 << 16, n = 0;
    char *text = malloc(capacity);
    assert_non_null(text);
    double length = 2 * ARM + M_PI * GAP / 2;
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) {
            double x, z;
            profile(length * i / (NX - 1), &x, &z);
            n += (size_t)snprintf(text + n, capacity - n, "v %.17g %.17g %.17g\n", x, WIDTH * j / (NY - 1), z);
        }
    for (int j = 0; j + 1 < NY; j++)
        for (int i = 0; i + 1 < NX; i++) {
            int a = j * NX + i + 1, b = a + 1, c = a + NX, d = c + 1; /* OBJ indices are 1-based */
            n += (size_t)snprintf(text + n, capacity - n, "f %d %d %d\nf %d %d %d\n", a, b, d, a, d, c);
        }
    assert_true(n < capacity);
    *size = n;
    return text;
}

/* ---- The pipeline ---------------------------------------------------------------------------- */

typedef struct {
    const char *obj_text;
    size_t obj_size;
    const char *padded_path, *edges_path, *markers_path;
} inputs;

typedef struct {
    vebs_context *ctx;
    vebs_mesh *target, *target_file, *source;
    vebs_vedges *ve, *ve_read;
    vebs_corr *corr;
    vebs_solver *solver;
    vebs_intersector *isect;
    vebs_gltf *gltf;
    uint32_t n, markers[8], marker_count;
    double *source_rest, *poses, *out, *single;
    uint32_t *pairs, pair_count;
    uint64_t pair_total, glb_size;
    uint8_t *glb;
} pipeline;

/* Source poses: the template (target widened, its gap doubled) closing its gap, bending, and jittered. */
static void make_poses(pipeline *p)
{
    uint32_t n = p->n;
    uint64_t seed = 12345;
    for (uint32_t v = 0; v < n; v++) {
        const double *r = p->source_rest + 3 * (size_t)v;
        double *a = p->poses + 3 * (size_t)v, *b = a + 3 * (size_t)n, *c = b + 3 * (size_t)n;
        a[0] = r[0], a[1] = r[1], a[2] = r[2] * (r[0] < ARM ? 0.3 : 1.0);
        b[0] = r[0], b[1] = r[1], b[2] = r[2] + 0.05 * r[0] * r[1];
        for (int k = 0; k < 3; k++)
            c[k] = r[k] + 0.01 * (test_rand_uniform(&seed) - 0.5);
    }
}

#define STEP_COUNT 27

static const char *step_name(int step)
{
    static const char *names[STEP_COUNT] = {
        "obj_read_memory", "obj_read (a file over 64 KiB)", "mesh_with_positions", "vedges_create",
        "vedges_set_f64", "vedges_detect", "vedges_thin", "vedges_write", "vedges_read", "markers_read",
        "corr_identity", "solver_create", "solver_set_vedges", "solver_set_pins", "solver_assemble",
        "solver_solve_batch", "solver_solve", "intersector_create", "intersector_update",
        "gltf_create", "gltf_add_morph 0", "gltf_add_morph 1", "gltf_add_morph 2", "gltf_set_lines",
        "gltf_write_memory", "vedges_copy_pairs", "intersector_count"};
    return names[step];
}

static int32_t run_step(pipeline *p, const inputs *in, int step)
{
    vebs_context *ctx = p->ctx;
    uint32_t n = p->n;
    switch (step) {
    case 0: {
        int32_t status = vebs_obj_read_memory(ctx, in->obj_text, in->obj_size, &p->target);
        if (status == VEBS_OK) {
            int64_t count = 0;
            CHECK_OK(vebs_mesh_get_i64(p->target, VEBS_MESH_VERTEX_COUNT, &count));
            assert_int_equal(count, NX * NY);
        }
        return status;
    }
    case 1: return vebs_obj_read(ctx, in->padded_path, &p->target_file);
    case 2: return vebs_mesh_with_positions(p->target, p->source_rest, n, 24, VEBS_TYPE_FLOAT64, &p->source);
    case 3: return vebs_vedges_create(ctx, p->target_file, &p->ve);
    case 4: return vebs_vedges_set_f64(p->ve, VEBS_VE_TAU_D, 0.45);
    case 5: return vebs_vedges_detect(p->ve);
    case 6: return vebs_vedges_thin(p->ve, 0.2);
    case 7: return vebs_vedges_write(p->ve, in->edges_path);
    case 8: return vebs_vedges_read(ctx, p->target, in->edges_path, &p->ve_read);
    case 9: return vebs_markers_read(ctx, in->markers_path, p->markers, 4, &p->marker_count);
    case 10: return vebs_corr_identity(ctx, p->source, p->target, &p->corr);
    case 11: return vebs_solver_create(ctx, p->source, p->target, p->corr, &p->solver);
    case 12: return vebs_solver_set_vedges(p->solver, p->ve_read);
    case 13: return vebs_solver_set_pins(p->solver, p->markers + 1, 1);
    case 14: return vebs_solver_assemble(p->solver);
    case 15:
        return vebs_solver_solve_batch(p->solver, SHAPES, p->poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL,
                                       p->out, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64);
    case 16:
        return vebs_solver_solve(p->solver, p->poses + 3 * (size_t)n, n, 24, VEBS_TYPE_FLOAT64, NULL, p->single, n,
                                 24, VEBS_TYPE_FLOAT64);
    case 17: return vebs_intersector_create(ctx, p->target, &p->isect);
    case 18: return vebs_intersector_update(p->isect, p->out, n, 24, VEBS_TYPE_FLOAT64);
    case 19: return vebs_gltf_create(ctx, p->target, "sheet", &p->gltf);
    case 20:
    case 21:
    case 22: {
        char name[16];
        snprintf(name, sizeof name, "shape%d", step - 20);
        return vebs_gltf_add_morph(p->gltf, name, p->out + 3 * (size_t)n * (size_t)(step - 20), n, 24,
                                   VEBS_TYPE_FLOAT64);
    }
    case 23: return vebs_gltf_set_lines(p->gltf, "virtual edges", p->pairs, p->pair_count);
    case 24: {
        int32_t status = vebs_gltf_write_memory(p->gltf, NULL, 0, &p->glb_size);
        if (status != VEBS_OK)
            return status;
        free(p->glb);
        p->glb = malloc(p->glb_size);
        assert_non_null(p->glb);
        return vebs_gltf_write_memory(p->gltf, p->glb, p->glb_size, &p->glb_size);
    }
    case 25: {
        int64_t count = 0;
        CHECK_OK(vebs_vedges_get_i64(p->ve, VEBS_VE_EDGE_COUNT, &count));
        assert_true(count > 0);
        free(p->pairs);
        p->pair_count = (uint32_t)count;
        p->pairs = malloc(2 * (size_t)count * sizeof *p->pairs);
        assert_non_null(p->pairs);
        return vebs_vedges_copy_pairs(p->ve, p->pairs, p->pair_count);
    }
    default: return vebs_intersector_count(p->isect, -1, -1, 0, &p->pair_total);
    }
}

/* The order steps run in: the edge pairs are copied before the glTF lines use them. */
static const int g_order[STEP_COUNT] = {0, 1, 2, 3, 4, 5, 6, 25, 7, 8, 9, 10, 11, 12, 13, 14,
                                        15, 16, 17, 18, 26, 19, 20, 21, 22, 23, 24};

static void pipeline_init(pipeline *p, vebs_context *ctx, const double *source_rest)
{
    memset(p, 0, sizeof *p);
    p->ctx = ctx;
    p->n = NX * NY;
    size_t n3 = 3 * (size_t)p->n;
    p->source_rest = malloc(n3 * sizeof(double));
    p->poses = malloc(SHAPES * n3 * sizeof(double));
    p->out = malloc(SHAPES * n3 * sizeof(double));
    p->single = malloc(n3 * sizeof(double));
    assert_true(p->source_rest && p->poses && p->out && p->single);
    memcpy(p->source_rest, source_rest, n3 * sizeof(double));
    make_poses(p);
}

/* Destroys parents before children: a child keeps what it needs alive. */
static void pipeline_free(pipeline *p)
{
    vebs_context_destroy(p->ctx);
    vebs_mesh_destroy(p->target);
    vebs_mesh_destroy(p->target_file);
    vebs_mesh_destroy(p->source);
    vebs_corr_destroy(p->corr);
    vebs_vedges_destroy(p->ve);
    vebs_vedges_destroy(p->ve_read);
    vebs_solver_destroy(p->solver);
    vebs_intersector_destroy(p->isect);
    vebs_gltf_destroy(p->gltf);
    free(p->source_rest), free(p->poses), free(p->out), free(p->single), free(p->pairs), free(p->glb);
}

typedef struct {
    long runs, oom, absorbed;
    long oom_by_step[STEP_COUNT];
} sweep_stats;

/* One run with allocation `fail_at` failing. Returns the allocator's total call count. */
static long run_with_failure(const inputs *in, const double *source_rest, int32_t threads, long fail_at,
                             const pipeline *reference, sweep_stats *stats)
{
    test_allocator a;
    test_allocator_init(&a, fail_at);
    pipeline p;
    pipeline_init(&p, test_allocator_context(&a, threads), source_rest);
    int failed_step = -1;
    for (int i = 0; i < STEP_COUNT; i++) {
        int step = g_order[i];
        long before = a.calls;
        int32_t status = run_step(&p, in, step);
        if (status == VEBS_ERROR_OUT_OF_MEMORY) {
            if (!(fail_at >= before && fail_at < a.calls && a.failed == 1))
                fail_msg("allocation %ld failing (threads %d): %s returned VEBS_ERROR_OUT_OF_MEMORY though the failure "
                         "was not in it: %s", fail_at, threads, step_name(step), vebs_last_error_message());
            if (vebs_last_error_message()[0] == '\0')
                fail_msg("allocation %ld failing: %s returned VEBS_ERROR_OUT_OF_MEMORY without a message", fail_at,
                         step_name(step));
            failed_step = step;
            stats->oom_by_step[step]++;
            status = run_step(&p, in, step); /* the allocator fails only once: the handles must still work */
        }
        if (status != VEBS_OK)
            fail_msg("allocation %ld failing (threads %d): %s returned %s: %s", fail_at, threads, step_name(step),
                     vebs_status_string(status), vebs_last_error_message());
    }
    stats->runs++;
    if (failed_step >= 0)
        stats->oom++;
    else if (a.failed)
        stats->absorbed++;
    /* The results equal those of the run without failures, bit for bit. */
    if (reference) {
        size_t n3 = 3 * (size_t)p.n;
        if (memcmp(p.out, reference->out, SHAPES * n3 * sizeof(double)) != 0 ||
            memcmp(p.single, reference->single, n3 * sizeof(double)) != 0)
            fail_msg("allocation %ld failing (%s): the solves differ from the run without failures", fail_at,
                     failed_step >= 0 ? step_name(failed_step) : "absorbed");
        if (p.pair_count != reference->pair_count ||
            memcmp(p.pairs, reference->pairs, 2 * (size_t)p.pair_count * sizeof *p.pairs) != 0)
            fail_msg("allocation %ld failing: the virtual edges differ from the run without failures", fail_at);
        if (p.pair_total != reference->pair_total)
            fail_msg("allocation %ld failing: %llu intersecting pairs, %llu without failures", fail_at,
                     (unsigned long long)p.pair_total, (unsigned long long)reference->pair_total);
        if (p.glb_size != reference->glb_size || memcmp(p.glb, reference->glb, p.glb_size) != 0)
            fail_msg("allocation %ld failing: the GLB differs from the run without failures", fail_at);
        if (p.marker_count != reference->marker_count)
            fail_msg("allocation %ld failing: %u markers read, %u without failures", fail_at, p.marker_count,
                     reference->marker_count);
    }
    pipeline_free(&p);
    if (a.live != 0)
        fail_msg("allocation %ld failing (threads %d, %s): %ld blocks live after destroying everything", fail_at,
                 threads, failed_step >= 0 ? step_name(failed_step) : "no step failed", a.live);
    return a.calls;
}

static void write_file(const char *path, const char *text, size_t size)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, size, f), size);
    assert_int_equal(fclose(f), 0);
}

static void sweep(int32_t threads)
{
    inputs in;
    char *text = sheet_obj(&in.obj_size);
    in.obj_text = text;
    char *padded_path = test_tmp_path("alloc_padded.obj"), *edges_path = test_tmp_path("alloc_edges.txt"),
         *markers_path = test_tmp_path("alloc_markers.txt");
    in.padded_path = padded_path, in.edges_path = edges_path, in.markers_path = markers_path;
    /* The file version: 70 000 bytes of comments first, so that reading it must grow its buffer past
     * 64 KiB before the first vertex. */
    size_t pad = 70000;
    char *padded = malloc(pad + in.obj_size);
    assert_non_null(padded);
    for (size_t i = 0; i < pad; i += 70)
        memcpy(padded + i, "# padding: the geometry follows after more than 64 KiB of comments ..\n", 70);
    memcpy(padded + pad, text, in.obj_size);
    write_file(padded_path, padded, pad + in.obj_size);
    const char *markers = "# source target\n5 5\n17 17 # a comment\n\n300 300\n";
    write_file(markers_path, markers, strlen(markers));

    /* The template rest: the target widened along x, its gap doubled. */
    vebs_mesh *plain = NULL;
    CHECK_OK(vebs_obj_read_memory(NULL, text, in.obj_size, &plain));
    uint32_t n = 0;
    double *source_rest = test_positions(plain, &n);
    vebs_mesh_destroy(plain);
    for (uint32_t v = 0; v < n; v++)
        source_rest[3 * (size_t)v] *= 1.1, source_rest[3 * (size_t)v + 2] *= 2.0;

    /* The run without failures, kept as the reference. */
    test_allocator a;
    test_allocator_init(&a, -1);
    pipeline ref;
    pipeline_init(&ref, test_allocator_context(&a, threads), source_rest);
    for (int i = 0; i < STEP_COUNT; i++)
        CHECK_OK(run_step(&ref, &in, g_order[i]));
    assert_int_equal(ref.marker_count, 3);
    assert_true(ref.pair_count > 20);
    long total = a.calls;
    /* The solves are not the rest: the pipeline computed something. */
    assert_true(fabs(ref.out[2] - ref.source_rest[2]) > 0 || fabs(ref.out[0] - ref.source_rest[0]) > 0);

    sweep_stats stats;
    memset(&stats, 0, sizeof stats);
    long k = 0, calls = 0;
    for (;; k++) {
        calls = run_with_failure(&in, source_rest, threads, k, &ref, &stats);
        if (calls <= k) /* allocation k was never reached: every allocation has had its turn */
            break;
    }
    print_message("  threads %d: allocations 0..%ld each failed in turn (%ld runs; %ld allocations in a run without "
                  "failures): %ld runs returned VEBS_ERROR_OUT_OF_MEMORY from one call, %ld absorbed the failure "
                  "(VEBS_OK with equal results)\n",
                  threads, k - 1, stats.runs, total, stats.oom, stats.absorbed);
    for (int s = 0; s < STEP_COUNT; s++)
        if (stats.oom_by_step[s])
            print_message("    %-30s %5ld\n", step_name(s), stats.oom_by_step[s]);
    assert_int_equal(stats.oom + stats.absorbed, k);
    assert_true(stats.oom > total / 2);
    pipeline_free(&ref);
    assert_int_equal(a.live, 0);
    free(source_rest), free(text), free(padded);
    free(padded_path), free(edges_path), free(markers_path);
}

static void test_every_allocation_fails_once(void **state)
{
    (void)state;
    sweep(1);
}

static void test_every_allocation_fails_once_two_threads(void **state)
{
    (void)state;
    sweep(2);
}

/* ---- Who allocates outside the context ------------------------------------------------------- */

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define INTERPOSE 0 /* the sanitizers own malloc */
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define INTERPOSE 0
#endif
#endif
#ifndef INTERPOSE
#define INTERPOSE 1
#endif

#if INTERPOSE
#include <errno.h>

/* glibc's own entry points, under the names it exports for allocators that wrap it. */
extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t count, size_t size);
extern void *__libc_realloc(void *pointer, size_t size);
extern void __libc_free(void *pointer);
extern void *__libc_memalign(size_t alignment, size_t size);

#define MAX_RECORDS 65536
static int g_armed;                  /* atomic: counting is on */
static long g_bypass;                /* atomic: allocations outside the context's hook while armed */
static void *g_callers[MAX_RECORDS]; /* who made them */
static _Thread_local int t_in_hook;  /* the context's hook is calling malloc on this thread */

static void record(void *caller)
{
    if (!__atomic_load_n(&g_armed, __ATOMIC_RELAXED) || t_in_hook)
        return;
    long i = __atomic_fetch_add(&g_bypass, 1, __ATOMIC_RELAXED);
    if (i < MAX_RECORDS)
        g_callers[i] = caller;
}

void *malloc(size_t size)
{
    record(__builtin_return_address(0));
    return __libc_malloc(size);
}

void *calloc(size_t count, size_t size)
{
    record(__builtin_return_address(0));
    return __libc_calloc(count, size);
}

void *realloc(void *pointer, size_t size)
{
    record(__builtin_return_address(0));
    return __libc_realloc(pointer, size);
}

void free(void *pointer) { __libc_free(pointer); }

void *memalign(size_t alignment, size_t size)
{
    record(__builtin_return_address(0));
    return __libc_memalign(alignment, size);
}

void *aligned_alloc(size_t alignment, size_t size)
{
    record(__builtin_return_address(0));
    return __libc_memalign(alignment, size);
}

int posix_memalign(void **out, size_t alignment, size_t size)
{
    record(__builtin_return_address(0));
    void *p = __libc_memalign(alignment, size);
    if (p == NULL)
        return ENOMEM;
    *out = p;
    return 0;
}

typedef struct {
    long calls, live;
} hook_counter;

static void *hook_malloc(void *user, uint64_t size)
{
    hook_counter *c = user;
    t_in_hook = 1;
    void *p = malloc(size);
    t_in_hook = 0;
    __atomic_fetch_add(&c->calls, 1, __ATOMIC_RELAXED);
    __atomic_fetch_add(&c->live, p != NULL, __ATOMIC_RELAXED);
    return p;
}

static void *hook_realloc(void *user, void *pointer, uint64_t size)
{
    hook_counter *c = user;
    t_in_hook = 1;
    void *p = realloc(pointer, size);
    t_in_hook = 0;
    __atomic_fetch_add(&c->calls, 1, __ATOMIC_RELAXED);
    return p;
}

static void hook_free(void *user, void *pointer)
{
    hook_counter *c = user;
    __atomic_fetch_sub(&c->live, 1, __ATOMIC_RELAXED);
    free(pointer);
}

/* "library (function)" of a code address. */
static void library_of(void *address, char *name, size_t capacity)
{
    Dl_info info;
    if (dladdr(address, &info) == 0 || info.dli_fname == NULL) {
        snprintf(name, capacity, "(unknown)");
        return;
    }
    const char *slash = strrchr(info.dli_fname, '/');
    snprintf(name, capacity, "%s (%s)", slash ? slash + 1 : info.dli_fname, info.dli_sname ? info.dli_sname : "?");
}

/* Prints the bypassing allocations by library and returns how many came from CHOLMOD, SuiteSparse
 * or libvebs itself (the test program, which links libvebs statically). */
static long report_bypass(const char *what, long hook_calls)
{
    long count = g_bypass < MAX_RECORDS ? g_bypass : MAX_RECORDS, ours = 0;
    char names[16][128];
    long counts[16];
    int distinct = 0;
    for (long i = 0; i < count; i++) {
        char name[128];
        library_of(g_callers[i], name, sizeof name);
        int d = 0;
        while (d < distinct && strcmp(names[d], name) != 0)
            d++;
        if (d == distinct && distinct < 16) {
            snprintf(names[d], sizeof names[d], "%s", name);
            counts[distinct++] = 0;
        }
        if (d < distinct)
            counts[d]++;
        if (strstr(name, "cholmod") || strstr(name, "suitesparse") || strstr(name, "amd") ||
            strstr(name, "metis") || strstr(name, "test_alloc_failures"))
            ours++;
    }
    print_message("  %s: %ld allocations through the context's hook, %ld outside it%s\n", what, hook_calls, g_bypass,
                  g_bypass ? ":" : "");
    for (int d = 0; d < distinct; d++)
        print_message("    %-44s %ld\n", names[d], counts[d]);
    return ours;
}

static long proc_status(const char *key)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long value = -1;
    size_t n = strlen(key);
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, key, n) == 0 && line[n] == ':')
            value = strtol(line + n + 1, NULL, 10);
    if (f)
        fclose(f);
    return value;
}

#define ARMED(what, call)                                                                         \
    do {                                                                                          \
        long calls_ = c.calls;                                                                    \
        g_bypass = 0;                                                                             \
        __atomic_store_n(&g_armed, 1, __ATOMIC_SEQ_CST);                                          \
        int32_t status_ = (call);                                                                 \
        __atomic_store_n(&g_armed, 0, __ATOMIC_SEQ_CST);                                          \
        if (status_ < 0)                                                                          \
            fail_msg("%s: %s: %s", what, vebs_status_string(status_), vebs_last_error_message()); \
        long ours_ = report_bypass(what, c.calls - calls_);                                       \
        if (ours_ != 0)                                                                           \
            fail_msg("%s: %ld allocations of CHOLMOD, SuiteSparse or libvebs bypassed the context", what, ours_); \
    } while (0)

/* Every allocation CHOLMOD (through SuiteSparse_config) and libvebs make during assembly, solves and
 * the marker correspondence goes through the context's hook; what OpenBLAS or glibc take on their own
 * is printed (docs/hardening.md). */
static void test_cholmod_allocates_through_the_context(void **state)
{
    (void)state;
    hook_counter c = {0, 0};
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_allocator(ctx, hook_malloc, hook_realloc, hook_free, &c));
    size_t size;
    char *text = sheet_obj(&size);
    vebs_mesh *target = NULL, *source = NULL;
    CHECK_OK(vebs_obj_read_memory(ctx, text, size, &target));
    uint32_t n = 0;
    double *p = test_positions(target, &n);
    for (uint32_t v = 0; v < n; v++)
        p[3 * (size_t)v + 2] *= 2.0;
    CHECK_OK(vebs_mesh_with_positions(target, p, n, 24, VEBS_TYPE_FLOAT64, &source));
    vebs_vedges *ve = NULL;
    vebs_corr *corr = NULL, *fit = NULL;
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_vedges_create(ctx, target, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0.45));
    ARMED("vebs_vedges_detect", vebs_vedges_detect(ve));
    CHECK_OK(vebs_corr_identity(ctx, source, target, &corr));
    CHECK_OK(vebs_solver_create(ctx, source, target, corr, &solver));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    long vm_before = proc_status("VmSize"), threads_before = proc_status("Threads");
    ARMED("vebs_solver_assemble", vebs_solver_assemble(solver));
    long vm_after = proc_status("VmSize"), threads_after = proc_status("Threads");
    int64_t nonzeros = 0;
    CHECK_OK(vebs_solver_get_i64(solver, VEBS_SOLVER_NONZERO_COUNT, &nonzeros));
    assert_true(nonzeros > (int64_t)n);
    double *poses = malloc(2 * 3 * (size_t)n * sizeof *poses), *out = malloc(2 * 3 * (size_t)n * sizeof *out);
    assert_true(poses && out);
    for (size_t i = 0; i < 3 * (size_t)n; i++)
        poses[i] = p[i], poses[3 * (size_t)n + i] = p[i] * (i % 3 == 2 ? 0.5 : 1.0);
    ARMED("vebs_solver_solve_batch (2 shapes)", vebs_solver_solve_batch(solver, 2, poses, n, 24 * (uint64_t)n, 24,
                                                                         VEBS_TYPE_FLOAT64, NULL, out, n,
                                                                         24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64));
    const uint32_t markers[] = {0, 0, NX - 1, NX - 1, NX * NY - 1, NX * NY - 1, NX * (NY - 1), NX * (NY - 1)};
    ARMED("vebs_corr_from_markers", vebs_corr_from_markers(ctx, source, target, markers, 4, NULL, &fit));
    print_message("  the process across the first assembly: VmSize %ld -> %ld kB, threads %ld -> %ld\n", vm_before,
                  vm_after, threads_before, threads_after);
    vebs_corr_destroy(fit);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(source);
    vebs_mesh_destroy(target);
    vebs_context_destroy(ctx);
    assert_int_equal(c.live, 0);
    free(p), free(poses), free(out), free(text);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
#if INTERPOSE
        cmocka_unit_test(test_cholmod_allocates_through_the_context),
#endif
        cmocka_unit_test(test_every_allocation_fails_once),
        cmocka_unit_test(test_every_allocation_fails_once_two_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
