/* Meshes: validation statuses, queries against brute-force references, host strides and types,
 * polygon triangulation, subsets, and destruction in any order. */
#include "common.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int64_t get(const vebs_mesh *mesh, int32_t key)
{
    int64_t v = -1;
    CHECK_OK(vebs_mesh_get_i64(mesh, key, &v));
    return v;
}

static void test_validation(void **state)
{
    (void)state;
    const double p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t t[3] = {0, 1, 2}, bad[3] = {0, 1, 3};
    vebs_mesh *mesh = (vebs_mesh *)0x1;
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, t, 1, 12, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_mesh_create(NULL, NULL, 3, 24, VEBS_TYPE_FLOAT64, t, 1, 12, &mesh), VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(mesh);
    assert_int_equal(vebs_mesh_create(NULL, p, 0, 24, VEBS_TYPE_FLOAT64, t, 1, 12, &mesh), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, t, 0, 12, &mesh), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 16, VEBS_TYPE_FLOAT64, t, 1, 12, &mesh), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 24, 7, t, 1, 12, &mesh), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, t, 1, 8, &mesh), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, bad, 1, 12, &mesh), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "triangle 0 references vertex 3, but the mesh has 3 vertices"));
    assert_int_equal(vebs_mesh_create(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, t, 0x7fffffffu, 12, &mesh), VEBS_ERROR_TOO_LARGE);
    double nan_p[9] = {0, 0, 0, 1, NAN, 0, 0, 1, 0};
    assert_int_equal(vebs_mesh_create(NULL, nan_p, 3, 24, VEBS_TYPE_FLOAT64, t, 1, 12, &mesh), VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 1"));
    nan_p[4] = INFINITY;
    assert_int_equal(vebs_mesh_create(NULL, nan_p, 3, 24, VEBS_TYPE_FLOAT64, t, 1, 12, &mesh), VEBS_ERROR_NON_FINITE);
    const uint32_t sizes[2] = {3, 2}, idx[5] = {0, 1, 2, 0, 1};
    assert_int_equal(vebs_mesh_create_polygons(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, sizes, 2, idx, 5, &mesh),
                     VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_mesh_create_polygons(NULL, p, 3, 24, VEBS_TYPE_FLOAT64, sizes, 1, idx, 5, &mesh),
                     VEBS_ERROR_MISMATCH);
    assert_null(mesh);
    assert_int_equal(vebs_mesh_get_i64(NULL, VEBS_MESH_VERTEX_COUNT, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_mesh_destroy(NULL);
}

/* Legal oddities are counted, not rejected: degenerate, duplicate, non-manifold, isolated, components. */
static void test_oddities(void **state)
{
    (void)state;
    const double p[3 * 8] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 0, 0, 1, 5, 5, 5, 6, 5, 5, 9, 9, 9};
    /* t0, t1 duplicate of t0 (reordered), t2 and t3 on edge 0-1 too (non-manifold), t4 degenerate
     * (collinear 0,1,3), t5 a separate triangle with a repeated vertex (5,5,6). Vertex 7 isolated. */
    const uint32_t t[18] = {0, 1, 2, 2, 1, 0, 0, 1, 4, 1, 0, 3, 0, 1, 3, 5, 5, 6};
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, 8, 24, VEBS_TYPE_FLOAT64, t, 6, 12, &mesh));
    assert_int_equal(get(mesh, VEBS_MESH_DUPLICATE_TRIANGLE_COUNT), 2); /* t1 = t0, t4 = t3 */
    assert_int_equal(get(mesh, VEBS_MESH_NONMANIFOLD_EDGE_COUNT), 1);
    assert_int_equal(get(mesh, VEBS_MESH_ISOLATED_VERTEX_COUNT), 1);
    assert_int_equal(get(mesh, VEBS_MESH_DEGENERATE_TRIANGLE_COUNT), 3); /* t3, t4, t5 */
    assert_int_equal(get(mesh, VEBS_MESH_COMPONENT_COUNT), 3);
    uint32_t comp[8];
    CHECK_OK(vebs_mesh_copy_components(mesh, comp, 8));
    const uint32_t expect[8] = {0, 0, 0, 0, 0, 1, 1, 2};
    assert_memory_equal(comp, expect, sizeof expect);
    assert_int_equal(vebs_mesh_copy_components(mesh, comp, 7), VEBS_ERROR_BUFFER_TOO_SMALL);
    vebs_mesh_destroy(mesh);
}

/* Edges and components of a polygon grid against brute force over all vertex pairs. */
static void test_edges_against_brute_force(void **state)
{
    (void)state;
    vebs_mesh *mesh = test_quad_grid(7, 5, 0);
    uint32_t n = 48;
    assert_int_equal(get(mesh, VEBS_MESH_VERTEX_COUNT), n);
    assert_int_equal(get(mesh, VEBS_MESH_POLYGON_COUNT), 35);
    assert_int_equal(get(mesh, VEBS_MESH_TRIANGLE_COUNT), 70);
    uint32_t tri[210];
    CHECK_OK(vebs_mesh_copy_triangles(mesh, tri, 70));
    unsigned char adjacent[48][48] = {{0}};
    for (int f = 0; f < 70; f++)
        for (int s = 0; s < 3; s++) {
            uint32_t a = tri[3 * f + s], b = tri[3 * f + (s + 1) % 3];
            adjacent[a][b] = adjacent[b][a] = 1;
        }
    int64_t edge_count = get(mesh, VEBS_MESH_EDGE_COUNT);
    uint32_t *edges = malloc(2 * (size_t)edge_count * sizeof *edges);
    CHECK_OK(vebs_mesh_copy_edges(mesh, edges, (uint32_t)edge_count));
    int64_t brute = 0, at = 0;
    for (uint32_t a = 0; a < n; a++)
        for (uint32_t b = a + 1; b < n; b++)
            if (adjacent[a][b]) {
                assert_true(at < edge_count);
                assert_int_equal(edges[2 * at], a);
                assert_int_equal(edges[2 * at + 1], b);
                at++, brute++;
            }
    assert_int_equal(brute, edge_count);
    assert_int_equal(get(mesh, VEBS_MESH_BOUNDARY_EDGE_COUNT), 2 * (7 + 5));
    double mean;
    CHECK_OK(vebs_mesh_get_f64(mesh, VEBS_MESH_MEAN_EDGE_LENGTH, &mean));
    double expect = (7.0 * 6 + 5.0 * 8 + 35 * sqrt(2.0)) / (double)edge_count;
    assert_true(fabs(mean - expect) < 1e-12);
    double lo[3], hi[3], diag;
    CHECK_OK(vebs_mesh_bounds(mesh, lo, hi));
    assert_true(lo[0] == 0 && hi[0] == 7 && hi[1] == 5 && hi[2] == 0);
    CHECK_OK(vebs_mesh_get_f64(mesh, VEBS_MESH_BOUNDING_DIAGONAL, &diag));
    assert_true(fabs(diag - sqrt(74.0)) < 1e-12);
    free(edges);
    vebs_mesh_destroy(mesh);
}

/* An engine's interleaved float buffer (position + normal + uv, 32 bytes a vertex) and a padded
 * index buffer give the same mesh as packed doubles. */
static void test_strides_and_types(void **state)
{
    (void)state;
    float interleaved[4][8] = {{0, 0, 0, 9, 9, 9, 9, 9}, {1, 0, 0, 9, 9, 9, 9, 9},
                               {1, 1, 0, 9, 9, 9, 9, 9}, {0, 1, 0.5f, 9, 9, 9, 9, 9}};
    uint32_t padded[2][4] = {{0, 1, 2, 77}, {0, 2, 3, 77}};
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, interleaved, 4, 32, VEBS_TYPE_FLOAT32, &padded[0][0], 2, 16, &mesh));
    double p[12];
    CHECK_OK(vebs_mesh_copy_positions(mesh, p, 4, 24, VEBS_TYPE_FLOAT64));
    for (int v = 0; v < 4; v++)
        for (int c = 0; c < 3; c++)
            assert_true(p[3 * v + c] == (double)interleaved[v][c]);
    float out[4][5];
    memset(out, 0, sizeof out);
    CHECK_OK(vebs_mesh_copy_positions(mesh, out, 4, 20, VEBS_TYPE_FLOAT32));
    assert_true(out[3][2] == 0.5f && out[3][3] == 0.0f);
    assert_int_equal(vebs_mesh_copy_positions(mesh, out, 3, 20, VEBS_TYPE_FLOAT32), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_mesh_copy_positions(mesh, out, 4, 8, VEBS_TYPE_FLOAT32), VEBS_ERROR_INVALID_ARGUMENT);
    uint32_t tri[6];
    CHECK_OK(vebs_mesh_copy_triangles(mesh, tri, 2));
    assert_int_equal(tri[3], 0);
    assert_int_equal(tri[5], 3);
    vebs_mesh_destroy(mesh);
}

/* A subset keeps the faces inside the ranges, renumbers in order, and reports old indices. */
static void test_subset(void **state)
{
    (void)state;
    vebs_mesh *mesh = test_quad_grid(4, 4, 0); /* 25 vertices, rows of 5 */
    const uint32_t ranges[4] = {0, 9, 12, 14};
    uint32_t old[32];
    vebs_mesh *sub = NULL;
    CHECK_OK(vebs_mesh_subset(mesh, ranges, 2, old, 32, &sub));
    assert_int_equal(get(sub, VEBS_MESH_VERTEX_COUNT), 13);
    /* all 4 quads of row 0, and of row 1 the two whose top corners are 12-13 and 13-14 */
    assert_int_equal(get(sub, VEBS_MESH_POLYGON_COUNT), 4 + 2);
    assert_int_equal(old[10], 12);
    vebs_mesh_destroy(sub);
    const uint32_t wrong[2] = {3, 99};
    assert_int_equal(vebs_mesh_subset(mesh, wrong, 1, NULL, 0, &sub), VEBS_ERROR_OUT_OF_RANGE);
    assert_null(sub);
    CHECK_OK(vebs_mesh_subset(mesh, ranges, 2, NULL, 0, &sub));
    vebs_mesh_destroy(sub);
    vebs_mesh_destroy(mesh);
}

/* A mesh made with new positions shares topology and outlives its base; counts must agree. */
static void test_with_positions(void **state)
{
    (void)state;
    vebs_mesh *mesh = test_quad_grid(3, 3, 0);
    uint32_t n;
    double *p = test_positions(mesh, &n);
    for (uint32_t i = 0; i < 3 * n; i += 3)
        p[i + 2] = p[i] * p[i + 1];
    vebs_mesh *shape = NULL;
    assert_int_equal(vebs_mesh_with_positions(mesh, p, n - 1, 24, VEBS_TYPE_FLOAT64, &shape), VEBS_ERROR_MISMATCH);
    CHECK_OK(vebs_mesh_with_positions(mesh, p, n, 24, VEBS_TYPE_FLOAT64, &shape));
    vebs_mesh_destroy(mesh); /* the base goes first: the shape keeps the topology */
    assert_int_equal(get(shape, VEBS_MESH_TRIANGLE_COUNT), 18);
    double *q = test_positions(shape, NULL);
    assert_memory_equal(p, q, 3 * n * sizeof *p);
    free(p), free(q);
    vebs_mesh_destroy(shape);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_validation),        cmocka_unit_test(test_oddities),
        cmocka_unit_test(test_edges_against_brute_force), cmocka_unit_test(test_strides_and_types),
        cmocka_unit_test(test_subset),            cmocka_unit_test(test_with_positions),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
