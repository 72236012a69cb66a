#include "common.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

const char *test_ict_dir(void)
{
    const char *data = getenv("VEBS_DATA_DIR");
    const char *ict = getenv("VEBS_ICT_DIR");
    if (data == NULL || data[0] == '\0' || ict == NULL || ict[0] == '\0')
        return NULL;
    return ict;
}

const char *test_require_ict(void)
{
    const char *dir = test_ict_dir();
    if (dir == NULL) {
        print_message("VEBS_DATA_DIR was not configured: skipping a test on the ICT-FaceKit data "
                      "(configure with -DVEBS_DATA_DIR=DIR, DIR holding ict-facekit/)\n");
        skip();
    }
    return dir;
}

int test_ict_program_skipped(void)
{
    if (test_ict_dir() != NULL)
        return 0;
    print_message("SKIPPED: every test of this program runs on the ICT-FaceKit data, and VEBS_DATA_DIR was not "
                  "configured (configure with -DVEBS_DATA_DIR=DIR, DIR holding ict-facekit/)\n");
    return 1;
}

char *test_ict_path(const char *relative)
{
    const char *dir = test_require_ict();
    size_t n = strlen(dir) + strlen(relative) + 2;
    char *path = malloc(n);
    assert_non_null(path);
    snprintf(path, n, "%s/%s", dir, relative);
    return path;
}

vebs_mesh *test_load_obj(const char *path)
{
    vebs_mesh *mesh = NULL;
    int32_t status = vebs_obj_read(NULL, path, &mesh);
    if (status != VEBS_OK)
        fail_msg("reading %s: %s: %s", path, vebs_status_string(status), vebs_last_error_message());
    return mesh;
}

vebs_mesh *test_load_ict_obj(const char *relative)
{
    char *path = test_ict_path(relative);
    vebs_mesh *mesh = test_load_obj(path);
    free(path);
    return mesh;
}

char *test_tmp_path(const char *name)
{
    const char *dir = getenv("VEBS_TEST_TMP");
    if (dir == NULL || dir[0] == '\0')
        dir = "/tmp";
    mkdir(dir, 0755);
    size_t n = strlen(dir) + strlen(name) + 2;
    char *path = malloc(n);
    assert_non_null(path);
    snprintf(path, n, "%s/%s", dir, name);
    return path;
}

double *test_positions(const vebs_mesh *mesh, uint32_t *count)
{
    int64_t n = 0;
    CHECK_OK(vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n));
    double *p = malloc((size_t)n * 3 * sizeof *p);
    assert_non_null(p);
    CHECK_OK(vebs_mesh_copy_positions(mesh, p, (uint32_t)n, 24, VEBS_TYPE_FLOAT64));
    if (count)
        *count = (uint32_t)n;
    return p;
}

vebs_mesh *test_quad_grid(uint32_t w, uint32_t h, int isolated)
{
    uint32_t n = (w + 1) * (h + 1) + (isolated ? 1 : 0);
    double *p = calloc(3 * (size_t)n, sizeof *p);
    uint32_t *sizes = malloc(w * h * sizeof *sizes), *idx = malloc(4 * w * h * sizeof *idx);
    for (uint32_t y = 0; y <= h; y++)
        for (uint32_t x = 0; x <= w; x++) {
            uint32_t v = y * (w + 1) + x;
            p[3 * v] = x, p[3 * v + 1] = y;
        }
    if (isolated)
        p[3 * (n - 1)] = p[3 * (n - 1) + 1] = p[3 * (n - 1) + 2] = 10;
    for (uint32_t y = 0, f = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++, f++) {
            uint32_t v = y * (w + 1) + x;
            sizes[f] = 4;
            idx[4 * f] = v, idx[4 * f + 1] = v + 1, idx[4 * f + 2] = v + w + 2, idx[4 * f + 3] = v + w + 1;
        }
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create_polygons(NULL, p, n, 24, VEBS_TYPE_FLOAT64, sizes, w * h, idx, 4 * w * h, &mesh));
    free(p), free(sizes), free(idx);
    return mesh;
}

uint64_t test_fnv(uint64_t h, const void *data, size_t size)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < size; i++)
        h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}

static void *test_allocator_malloc(void *user, uint64_t size)
{
    test_allocator *a = user;
    if (__atomic_fetch_add(&a->calls, 1, __ATOMIC_RELAXED) == a->fail_at) {
        __atomic_fetch_add(&a->failed, 1, __ATOMIC_RELAXED);
        return NULL;
    }
    void *p = malloc(size);
    if (p)
        __atomic_fetch_add(&a->live, 1, __ATOMIC_RELAXED);
    return p;
}

static void *test_allocator_realloc(void *user, void *pointer, uint64_t size)
{
    test_allocator *a = user;
    if (__atomic_fetch_add(&a->calls, 1, __ATOMIC_RELAXED) == a->fail_at) {
        __atomic_fetch_add(&a->failed, 1, __ATOMIC_RELAXED);
        return NULL;
    }
    return realloc(pointer, size);
}

static void test_allocator_free(void *user, void *pointer)
{
    test_allocator *a = user;
    __atomic_fetch_sub(&a->live, 1, __ATOMIC_RELAXED);
    free(pointer);
}

void test_allocator_init(test_allocator *a, long fail_at)
{
    a->calls = a->live = a->failed = 0;
    a->fail_at = fail_at;
}

vebs_context *test_allocator_context(test_allocator *a, int32_t threads)
{
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_allocator(ctx, test_allocator_malloc, test_allocator_realloc, test_allocator_free, a));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads));
    return ctx;
}

static void put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24);
}

uint8_t *test_make_glb(const char *json, const uint8_t *bin, uint32_t bin_size, uint64_t *size)
{
    uint32_t j = ((uint32_t)strlen(json) + 3) / 4 * 4, b = (bin_size + 3) / 4 * 4;
    uint8_t *out = calloc(1, 28 + (size_t)j + b);
    assert_non_null(out);
    *size = 20 + j + (bin_size ? 8 + b : 0);
    put_le32(out, 0x46546C67u), put_le32(out + 4, 2), put_le32(out + 8, (uint32_t)*size);
    put_le32(out + 12, j), put_le32(out + 16, 0x4E4F534Au); /* "glTF", version 2; the JSON chunk */
    memset(out + 20, ' ', j);
    memcpy(out + 20, json, strlen(json));
    if (bin_size) {
        put_le32(out + 20 + j, b), put_le32(out + 24 + j, 0x004E4942u); /* "BIN\0" */
        memcpy(out + 28 + j, bin, bin_size);
    }
    return out;
}

vebs_vedges *test_default_vedges(vebs_context *ctx, const vebs_mesh *mesh)
{
    double tau_d, h;
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(mesh, &tau_d));
    CHECK_OK(vebs_mesh_get_f64(mesh, VEBS_MESH_MEAN_EDGE_LENGTH, &h));
    CHECK_OK(vebs_vedges_create(ctx, mesh, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_thin(ve, 0.4 * h));
    return ve;
}

double *test_ict_shapes(const char *const *names, int count, uint32_t n)
{
    double *shapes = malloc(3 * (size_t)n * (size_t)count * sizeof *shapes);
    assert_non_null(shapes);
    for (int s = 0; s < count; s++) {
        char relative[256];
        snprintf(relative, sizeof relative, "FaceXModel/%s.obj", names[s]);
        char *path = test_ict_path(relative);
        vebs_mesh *m = test_load_obj(path);
        free(path);
        CHECK_OK(vebs_mesh_copy_positions(m, shapes + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64));
        vebs_mesh_destroy(m);
    }
    return shapes;
}
