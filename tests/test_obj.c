/* OBJ reading and writing: every accepted form, every malformed form with its line, byte-exact
 * rewriting of the ICT neutral, and writes that read back to the same doubles. */
#include "common.h"

#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static vebs_mesh *read_text(const char *text)
{
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_obj_read_memory(NULL, text, strlen(text), &mesh));
    return mesh;
}

static int64_t get(const vebs_mesh *mesh, int32_t key)
{
    int64_t v = -1;
    CHECK_OK(vebs_mesh_get_i64(mesh, key, &v));
    return v;
}

static void expect_parse_error(const char *text, const char *fragment)
{
    vebs_mesh *mesh = (vebs_mesh *)0x1;
    int32_t status = vebs_obj_read_memory(NULL, text, strlen(text), &mesh);
    assert_int_equal(status, VEBS_ERROR_PARSE);
    assert_null(mesh);
    if (strstr(vebs_last_error_message(), fragment) == NULL)
        fail_msg("message '%s' does not contain '%s'", vebs_last_error_message(), fragment);
}

static void test_corner_forms(void **state)
{
    (void)state;
    /* v, v/vt, v//vn, v/vt/vn and negative indices give the same quad; CRLF, tabs, trailing blanks. */
    const char *text = "# comment\r\nmtllib a.mtl\no thing\r\ng group\ns 1\nusemtl m\n"
                       "v 0 0 0\nv\t1 0 0  \r\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\n"
                       "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                       "f 1 2/2 3//1 4/4/1\n"
                       "f -4/-4/-1 -2 -1\t\n";
    vebs_mesh *mesh = read_text(text);
    assert_int_equal(get(mesh, VEBS_MESH_VERTEX_COUNT), 4);
    assert_int_equal(get(mesh, VEBS_MESH_POLYGON_COUNT), 2);
    assert_int_equal(get(mesh, VEBS_MESH_TRIANGLE_COUNT), 3);
    uint32_t tri[9], sizes[2], idx[7];
    CHECK_OK(vebs_mesh_copy_triangles(mesh, tri, 3));
    const uint32_t expect[9] = {0, 1, 2, 0, 2, 3, 0, 2, 3}; /* fan of the quad, then -4 -2 -1 */
    assert_memory_equal(tri, expect, sizeof expect);
    CHECK_OK(vebs_mesh_copy_polygons(mesh, sizes, 2, idx, 7));
    assert_int_equal(sizes[0], 4);
    assert_int_equal(sizes[1], 3);
    double p[12];
    CHECK_OK(vebs_mesh_copy_positions(mesh, p, 4, 24, VEBS_TYPE_FLOAT64));
    assert_true(p[3] == 1.0 && p[7] == 1.0 && p[10] == 1.0);
    vebs_mesh_destroy(mesh);
}

static void test_parse_errors(void **state)
{
    (void)state;
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n", "line 3");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "at least 3");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "index 0");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", "relative");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2 3\n", "texture coordinate");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3x\n", "line 4");
    expect_parse_error("v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite");
    expect_parse_error("v 0 0 1e999\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite");
    expect_parse_error("v 0 0 0,5\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1");
    expect_parse_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n", "line 4");
    expect_parse_error("\x7f" "ELF\x02\x01\x01\n", "unknown statement");
    expect_parse_error("", "no 'v' lines");
    expect_parse_error("v 1 2 3\n", "no 'f' lines");
    /* A forward reference to a vertex defined later is allowed; one never defined is not. */
    vebs_mesh *mesh = read_text("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    vebs_mesh_destroy(mesh);
    expect_parse_error("f 1 2 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", "line 1");
}

static void test_null_and_io(void **state)
{
    (void)state;
    vebs_mesh *mesh = NULL;
    assert_int_equal(vebs_obj_read(NULL, NULL, &mesh), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_obj_read(NULL, "/nonexistent/x.obj", &mesh), VEBS_ERROR_IO);
    assert_non_null(strstr(vebs_last_error_message(), "/nonexistent/x.obj"));
    assert_int_equal(vebs_obj_read_memory(NULL, NULL, 5, &mesh), VEBS_ERROR_INVALID_ARGUMENT);
    mesh = read_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_int_equal(vebs_obj_write(mesh, "/nonexistent/dir/out.obj", 0), VEBS_ERROR_IO);
    assert_int_equal(vebs_obj_write(mesh, "/tmp/x.obj", 18), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_mesh_destroy(mesh);
}

/* Writing with shortest round-trip digits reads back to the very same doubles, whatever the locale. */
static void test_write_round_trip(void **state)
{
    (void)state;
    uint64_t rng = 7;
    double p[3 * 50];
    for (int i = 0; i < 150; i++)
        p[i] = (test_rand_uniform(&rng) - 0.5) * pow(10.0, (double)(i % 13) - 6.0);
    p[0] = -0.0;
    p[1] = 1e-300;
    p[2] = 1.7976931348623157e308;
    uint32_t tri[3 * 48];
    for (uint32_t f = 0; f < 48; f++)
        tri[3 * f] = f, tri[3 * f + 1] = f + 1, tri[3 * f + 2] = f + 2;
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, 50, 24, VEBS_TYPE_FLOAT64, tri, 48, 12, &mesh));
    char *path = test_tmp_path("round_trip.obj");
    setlocale(LC_NUMERIC, "de_DE.UTF-8"); /* may not exist; the library must not care either way */
    CHECK_OK(vebs_obj_write(mesh, path, 0));
    vebs_mesh *back = test_load_obj(path);
    setlocale(LC_NUMERIC, "C");
    double q[150];
    CHECK_OK(vebs_mesh_copy_positions(back, q, 50, 24, VEBS_TYPE_FLOAT64));
    assert_memory_equal(p, q, sizeof p);
    uint32_t tri2[3 * 48];
    CHECK_OK(vebs_mesh_copy_triangles(back, tri2, 48));
    assert_memory_equal(tri, tri2, sizeof tri);
    vebs_mesh_destroy(back);
    vebs_mesh_destroy(mesh);
    free(path);
}

static char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *data = malloc((size_t)n + 1);
    assert_non_null(data);
    assert_int_equal(fread(data, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *size = (size_t)n;
    return data;
}

/* The ICT neutral read and re-written like itself is the same file byte for byte; with moved
 * vertices, only v lines change and they carry the new positions exactly. */
static void test_write_like_ict(void **state)
{
    (void)state;
    char *neutral = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *mesh = test_load_obj(neutral);
    assert_int_equal(get(mesh, VEBS_MESH_VERTEX_COUNT), 26719);
    assert_int_equal(get(mesh, VEBS_MESH_POLYGON_COUNT), 26384);
    assert_int_equal(get(mesh, VEBS_MESH_TRIANGLE_COUNT), 52220);
    assert_int_equal(get(mesh, VEBS_MESH_COMPONENT_COUNT), 56);
    char *out = test_tmp_path("neutral_copy.obj");
    CHECK_OK(vebs_obj_write_like(mesh, neutral, out, 0));
    size_t a_size, b_size;
    char *a = slurp(neutral, &a_size), *b = slurp(out, &b_size);
    assert_int_equal(a_size, b_size);
    assert_memory_equal(a, b, a_size);
    free(b);

    uint32_t n;
    double *p = test_positions(mesh, &n);
    for (uint32_t i = 0; i < 3 * n; i += 7)
        p[i] += 0.1 * (double)(i % 5);
    vebs_mesh *moved = NULL;
    CHECK_OK(vebs_mesh_with_positions(mesh, p, n, 24, VEBS_TYPE_FLOAT64, &moved));
    CHECK_OK(vebs_obj_write_like(moved, neutral, out, 0));
    vebs_mesh *back = test_load_obj(out);
    double *q = test_positions(back, NULL);
    assert_memory_equal(p, q, 3 * (size_t)n * sizeof *p);
    /* Everything but v lines is unchanged: compare the files with v lines dropped. */
    b = slurp(out, &b_size);
    size_t ia = 0, ib = 0, lines = 0;
    while (ia < a_size && ib < b_size) {
        const char *ea = memchr(a + ia, '\n', a_size - ia), *eb = memchr(b + ib, '\n', b_size - ib);
        size_t la = (size_t)(ea - (a + ia)) + 1, lb = (size_t)(eb - (b + ib)) + 1;
        int va = a[ia] == 'v' && a[ia + 1] == ' ', vb = b[ib] == 'v' && b[ib + 1] == ' ';
        assert_int_equal(va, vb);
        if (!va) {
            assert_int_equal(la, lb);
            assert_memory_equal(a + ia, b + ib, la);
        }
        ia += la, ib += lb, lines++;
    }
    assert_int_equal(ia, a_size);
    assert_int_equal(ib, b_size);
    /* Writing the same moved mesh with a vertex count mismatch is refused. */
    vebs_mesh *small = read_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert_int_equal(vebs_obj_write_like(small, neutral, out, 0), VEBS_ERROR_MISMATCH);
    vebs_mesh_destroy(small);
    free(a), free(b), free(p), free(q), free(out), free(neutral);
    vebs_mesh_destroy(back);
    vebs_mesh_destroy(moved);
    vebs_mesh_destroy(mesh);
}

/* Many files at once on 3 threads: vebs_obj_write_like_many writes what vebs_obj_write_like writes,
 * byte for byte, and vebs_obj_read_positions reads back what vebs_obj_read reads; the first failing
 * file is named by index and message. */
static void test_many_files(void **state)
{
    (void)state;
    enum { FILES = 5 };
    char *neutral = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 3));
    vebs_mesh *mesh = test_load_obj(neutral);
    uint32_t n;
    double *rest = test_positions(mesh, &n);
    size_t n3 = 3 * (size_t)n;
    double *shapes = malloc(FILES * n3 * sizeof *shapes), *back = malloc(FILES * n3 * sizeof *back);
    assert_true(shapes && back);
    char *paths[FILES], *single = test_tmp_path("many_single.obj");
    for (int f = 0; f < FILES; f++) {
        char name[64];
        snprintf(name, sizeof name, "many_%d.obj", f);
        paths[f] = test_tmp_path(name);
        for (size_t i = 0; i < n3; i++)
            shapes[f * n3 + i] = rest[i] + (i % (size_t)(f + 2) == 0 ? 0.01 * (double)(f + 1) * (double)(i % 7) : 0);
    }
    uint32_t failed = 0;
    CHECK_OK(vebs_obj_write_like_many(ctx, neutral, (const char *const *)paths, FILES, shapes, n, 24 * (uint64_t)n, 24,
                                      VEBS_TYPE_FLOAT64, 9, &failed));
    assert_int_equal(failed, UINT32_MAX);
    for (int f = 0; f < FILES; f++) {
        vebs_mesh *moved = NULL;
        CHECK_OK(vebs_mesh_with_positions(mesh, shapes + f * n3, n, 24, VEBS_TYPE_FLOAT64, &moved));
        CHECK_OK(vebs_obj_write_like(moved, neutral, single, 9));
        size_t a_size, b_size;
        char *a = slurp(single, &a_size), *b = slurp(paths[f], &b_size);
        assert_int_equal(a_size, b_size);
        assert_memory_equal(a, b, a_size);
        free(a), free(b);
        vebs_mesh *read = test_load_obj(paths[f]);
        double *q = test_positions(read, NULL);
        CHECK_OK(vebs_obj_read_positions(ctx, (const char *const *)paths, FILES, n, back, 24 * (uint64_t)n, 24,
                                         VEBS_TYPE_FLOAT64, &failed));
        assert_int_equal(failed, UINT32_MAX);
        assert_memory_equal(q, back + f * n3, n3 * sizeof *q);
        free(q);
        vebs_mesh_destroy(read);
        vebs_mesh_destroy(moved);
    }
    /* A file of another vertex count, third of five: index 2 and its name in the message. */
    FILE *small = fopen(paths[2], "wb");
    assert_non_null(small);
    fputs("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", small);
    fclose(small);
    assert_int_equal(vebs_obj_read_positions(ctx, (const char *const *)paths, FILES, n, back, 24 * (uint64_t)n, 24,
                                             VEBS_TYPE_FLOAT64, &failed),
                     VEBS_ERROR_MISMATCH);
    assert_int_equal(failed, 2);
    assert_non_null(strstr(vebs_last_error_message(), "many_2.obj"));
    /* A non-finite position: that file fails, by index. */
    shapes[3 * n3 + 5] = NAN;
    assert_int_equal(vebs_obj_write_like_many(ctx, neutral, (const char *const *)paths, FILES, shapes, n,
                                              24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, 9, &failed),
                     VEBS_ERROR_NON_FINITE);
    assert_int_equal(failed, 3);
    for (int f = 0; f < FILES; f++)
        remove(paths[f]), free(paths[f]);
    remove(single);
    free(single), free(shapes), free(back), free(rest), free(neutral);
    vebs_mesh_destroy(mesh);
    vebs_context_destroy(ctx);
}

static void test_labels(void **state)
{
    (void)state;
    char *path = test_tmp_path("labels.txt");
    FILE *f = fopen(path, "w");
    fputs("# parts\n0\n2\r\n\n  5 \n-1\n", f);
    fclose(f);
    uint32_t count = 0;
    CHECK_OK(vebs_labels_read(NULL, path, NULL, 0, &count));
    assert_int_equal(count, 4);
    int32_t labels[4];
    CHECK_OK(vebs_labels_read(NULL, path, labels, 4, &count));
    assert_int_equal(labels[0], 0);
    assert_int_equal(labels[1], 2);
    assert_int_equal(labels[2], 5);
    assert_int_equal(labels[3], -1);
    assert_int_equal(vebs_labels_read(NULL, path, labels, 3, &count), VEBS_ERROR_BUFFER_TOO_SMALL);
    f = fopen(path, "w");
    fputs("0\n1\nx\n", f);
    fclose(f);
    assert_int_equal(vebs_labels_read(NULL, path, labels, 4, &count), VEBS_ERROR_PARSE);
    assert_non_null(strstr(vebs_last_error_message(), "line 3"));
    free(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_corner_forms),   cmocka_unit_test(test_parse_errors),
        cmocka_unit_test(test_null_and_io),    cmocka_unit_test(test_write_round_trip),
        cmocka_unit_test(test_write_like_ict), cmocka_unit_test(test_labels), cmocka_unit_test(test_many_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
