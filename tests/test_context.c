/* Contexts: the host's allocator sees every allocation and every free, parameters are checked,
 * status names are distinct, and the error message is per thread. */
#include "common.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct {
    int64_t live, total;
} counter;

static void *count_malloc(void *user, uint64_t size)
{
    counter *c = user;
    c->live++, c->total++;
    return malloc((size_t)size);
}

static void *count_realloc(void *user, void *p, uint64_t size)
{
    (void)user;
    return realloc(p, (size_t)size);
}

static void count_free(void *user, void *p)
{
    counter *c = user;
    c->live--;
    free(p);
}

static void test_allocator_hooks(void **state)
{
    (void)state;
    counter c = {0, 0};
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_allocator(ctx, count_malloc, count_realloc, count_free, &c));
    const char *text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n";
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_obj_read_memory(ctx, text, strlen(text), &mesh));
    assert_true(c.total > 5);
    assert_true(c.live > 0);
    /* The context cannot change allocators while handles use it. */
    assert_int_equal(vebs_context_set_allocator(ctx, NULL, NULL, NULL, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_context_destroy(ctx); /* the mesh keeps the context alive */
    int64_t v;
    CHECK_OK(vebs_mesh_get_i64(mesh, VEBS_MESH_TRIANGLE_COUNT, &v));
    assert_int_equal(v, 2);
    vebs_mesh_destroy(mesh);
    assert_int_equal(c.live, 0);
}

static void test_parameters(void **state)
{
    (void)state;
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    int32_t v = -1;
    CHECK_OK(vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS, &v));
    assert_int_equal(v, 1);
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 4));
    CHECK_OK(vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS, &v));
    assert_int_equal(v, 4);
    CHECK_OK(vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS_IN_USE, &v));
    assert_int_equal(v, 4);
    /* 0 = all cores: the query says how many, the parameter still reads 0. */
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0));
    CHECK_OK(vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS_IN_USE, &v));
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    assert_int_equal(v, cores < 1 ? 1 : cores > 256 ? 256 : cores);
    CHECK_OK(vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS, &v));
    assert_int_equal(v, 0);
    /* A query is not a parameter. */
    assert_int_equal(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS_IN_USE, 2), VEBS_ERROR_UNKNOWN_KEY);
    double lo, hi;
    assert_int_equal(vebs_context_bounds_f64(VEBS_CONTEXT_THREADS_IN_USE, &lo, &hi), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_context_set_i32(ctx, 999, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_context_get_i32(ctx, 999, &v), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_context_set_allocator(ctx, count_malloc, NULL, count_free, NULL),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_context_create(NULL), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_context_destroy(ctx);
    vebs_context_destroy(NULL);
    assert_int_equal(vebs_version_number(), VEBS_VERSION_NUMBER);
}

static void test_status_strings(void **state)
{
    (void)state;
    for (int32_t a = -17; a <= 2; a++) {
        const char *name = vebs_status_string(a);
        assert_non_null(name);
        assert_string_not_equal(name, "VEBS_UNKNOWN_STATUS");
        for (int32_t b = -17; b < a; b++)
            assert_string_not_equal(name, vebs_status_string(b));
    }
    assert_string_equal(vebs_status_string(-9999), "VEBS_UNKNOWN_STATUS");
    assert_string_equal(vebs_status_string(VEBS_ERROR_PARSE), "VEBS_ERROR_PARSE");
}

static void *fail_on_thread(void *arg)
{
    (void)arg;
    vebs_mesh *mesh;
    vebs_obj_read(NULL, "/nonexistent/other-thread.obj", &mesh);
    return NULL;
}

static void test_thread_local_message(void **state)
{
    (void)state;
    vebs_mesh *mesh;
    assert_int_equal(vebs_obj_read(NULL, "/nonexistent/this-thread.obj", &mesh), VEBS_ERROR_IO);
    pthread_t t;
    pthread_create(&t, NULL, fail_on_thread, NULL);
    pthread_join(t, NULL);
    assert_non_null(strstr(vebs_last_error_message(), "this-thread"));
    /* A later successful call clears it; the message is never NULL. */
    int32_t v;
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS, &v));
    assert_string_equal(vebs_last_error_message(), "");
    vebs_context_destroy(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_allocator_hooks),
        cmocka_unit_test(test_parameters),
        cmocka_unit_test(test_status_strings),
        cmocka_unit_test(test_thread_local_message),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
