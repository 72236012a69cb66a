/* The bad-input matrix (docs/hardening.md has it as a table): one test per row of issue 10's list,
 * each asserting the exact status every call gets, that a failing call sets a message naming what
 * was wrong, leaves its out-handle NULL and changes nothing, and that the handles involved still give
 * the results of a run that never saw the bad input. Plus the limits: counts whose products overflow
 * are refused with VEBS_ERROR_TOO_LARGE before anything is allocated. */
#include "common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "numeric/cholmod_factor.h"

/* Asserts the status of a call, and for an error that the message is set and contains `needle`
 * (NULL: any message). */
#define EXPECT(call, status, needle) expect_status((call), (status), (needle), #call, __LINE__)

static void expect_status(int32_t got, int32_t want, const char *needle, const char *call, int line)
{
    const char *message = vebs_last_error_message();
    if (got != want)
        fail_msg("line %d: %s returned %s (%s), expected %s", line, call, vebs_status_string(got), message,
                 vebs_status_string(want));
    if (want != VEBS_OK && message[0] == '\0')
        fail_msg("line %d: %s returned %s without a message", line, call, vebs_status_string(got));
    if (want != VEBS_OK && needle && strstr(message, needle) == NULL)
        fail_msg("line %d: %s: the message \"%s\" does not name \"%s\"", line, call, message, needle);
}

/* ---- Small meshes ------------------------------------------------------------------------------ */

#define G 5 /* grid side: G x G vertices */
#define GN (G * G)
#define GT (2 * (G - 1) * (G - 1))

typedef struct {
    double p[3 * GN];
    uint32_t t[3 * GT];
} grid;

/* A G x G grid in the plane z = bump (x, y), two triangles per square. */
static void grid_make(grid *g, double bump)
{
    for (int j = 0; j < G; j++)
        for (int i = 0; i < G; i++) {
            double *v = g->p + 3 * (j * G + i);
            v[0] = i, v[1] = j, v[2] = bump * (i - 2) * (j - 2);
        }
    int f = 0;
    for (int j = 0; j + 1 < G; j++)
        for (int i = 0; i + 1 < G; i++) {
            uint32_t a = (uint32_t)(j * G + i), b = a + 1, c = a + G, d = c + 1;
            uint32_t *t = g->t + 6 * f++;
            t[0] = a, t[1] = b, t[2] = d, t[3] = a, t[4] = d, t[5] = c;
        }
}

static vebs_mesh *grid_mesh(vebs_context *ctx, double bump)
{
    grid g;
    grid_make(&g, bump);
    vebs_mesh *m = NULL;
    CHECK_OK(vebs_mesh_create(ctx, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m));
    return m;
}

/* A solver from a flat template grid to a bumped target grid (identity correspondence). */
typedef struct {
    vebs_mesh *source, *target;
    vebs_corr *corr;
    vebs_solver *solver;
} transfer;

static void transfer_make(transfer *x, vebs_context *ctx)
{
    x->source = grid_mesh(ctx, 0);
    x->target = grid_mesh(ctx, 0.1);
    CHECK_OK(vebs_corr_identity(ctx, x->source, x->target, &x->corr));
    CHECK_OK(vebs_solver_create(ctx, x->source, x->target, x->corr, &x->solver));
}

static void transfer_free(transfer *x)
{
    vebs_solver_destroy(x->solver);
    vebs_corr_destroy(x->corr);
    vebs_mesh_destroy(x->source);
    vebs_mesh_destroy(x->target);
}

/* A source pose: the template grid lifted into a dome. */
static void dome(double *p)
{
    grid g;
    grid_make(&g, 0);
    memcpy(p, g.p, sizeof g.p);
    for (int v = 0; v < GN; v++)
        p[3 * v + 2] = 0.3 - 0.05 * ((p[3 * v] - 2) * (p[3 * v] - 2) + (p[3 * v + 1] - 2) * (p[3 * v + 1] - 2));
}

/* The transfer of the dome by a freshly assembled solver with default settings: the reference that
 * handles which saw bad input must still reproduce. */
static void reference_solve(double *out)
{
    transfer x;
    transfer_make(&x, NULL);
    CHECK_OK(vebs_solver_assemble(x.solver));
    double pose[3 * GN];
    dome(pose);
    CHECK_OK(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64));
    transfer_free(&x);
}

static void assert_solves_like_reference(const vebs_solver *solver)
{
    double pose[3 * GN], out[3 * GN], want[3 * GN];
    dome(pose);
    reference_solve(want);
    CHECK_OK(vebs_solver_solve(solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64));
    assert_memory_equal(out, want, sizeof out);
}

/* ---- Rows -------------------------------------------------------------------------------------- */

static void test_null_pointers(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = (vebs_mesh *)0x1;
    EXPECT(vebs_mesh_create(NULL, NULL, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "NULL");
    assert_null(m);
    m = (vebs_mesh *)0x1;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, NULL, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "triangles");
    assert_null(m);
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, NULL), VEBS_ERROR_INVALID_ARGUMENT,
           "out");
    EXPECT(vebs_obj_read_memory(NULL, NULL, 10, &m), VEBS_ERROR_INVALID_ARGUMENT, "NULL");
    EXPECT(vebs_obj_read(NULL, NULL, &m), VEBS_ERROR_INVALID_ARGUMENT, "path");
    EXPECT(vebs_obj_read(NULL, "x.obj", NULL), VEBS_ERROR_INVALID_ARGUMENT, "out");
    uint32_t count;
    EXPECT(vebs_markers_read(NULL, NULL, NULL, 0, &count), VEBS_ERROR_INVALID_ARGUMENT, "path");
    EXPECT(vebs_labels_read(NULL, NULL, NULL, 0, &count), VEBS_ERROR_INVALID_ARGUMENT, "path");
    EXPECT(vebs_context_create(NULL), VEBS_ERROR_INVALID_ARGUMENT, "out");

    transfer x;
    transfer_make(&x, NULL);
    vebs_vedges *ve = (vebs_vedges *)0x1;
    EXPECT(vebs_vedges_create(NULL, NULL, &ve), VEBS_ERROR_INVALID_ARGUMENT, "mesh");
    assert_null(ve);
    EXPECT(vebs_vedges_detect(NULL), VEBS_ERROR_INVALID_ARGUMENT, "ve");
    EXPECT(vebs_vedges_thin(NULL, 0), VEBS_ERROR_INVALID_ARGUMENT, "ve");
    EXPECT(vebs_vedges_from_pairs(NULL, x.target, NULL, 3, &ve), VEBS_ERROR_INVALID_ARGUMENT, "NULL");
    vebs_corr *c = (vebs_corr *)0x1;
    EXPECT(vebs_corr_identity(NULL, NULL, x.target, &c), VEBS_ERROR_INVALID_ARGUMENT, "source_rest");
    assert_null(c);
    c = (vebs_corr *)0x1;
    EXPECT(vebs_corr_from_markers(NULL, x.source, x.target, NULL, 4, NULL, &c), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    assert_null(c);
    vebs_solver *s = (vebs_solver *)0x1;
    EXPECT(vebs_solver_create(NULL, x.source, x.target, NULL, &s), VEBS_ERROR_INVALID_ARGUMENT, "corr");
    assert_null(s);
    EXPECT(vebs_solver_assemble(NULL), VEBS_ERROR_INVALID_ARGUMENT, "solver");
    CHECK_OK(vebs_solver_assemble(x.solver));
    double out[3 * GN], pose[3 * GN];
    dome(pose);
    EXPECT(vebs_solver_solve(NULL, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "solver");
    EXPECT(vebs_solver_solve(x.solver, NULL, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "NULL");
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, NULL, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "NULL");
    EXPECT(vebs_solver_solve_gradients(x.solver, 1, NULL, GT, pose, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 0,
                                       24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "gradients");
    EXPECT(vebs_solver_set_pins(x.solver, NULL, 2), VEBS_ERROR_INVALID_ARGUMENT, "NULL");
    int64_t i64;
    double f64;
    int32_t i32;
    EXPECT(vebs_mesh_get_i64(NULL, VEBS_MESH_VERTEX_COUNT, &i64), VEBS_ERROR_INVALID_ARGUMENT, "mesh");
    EXPECT(vebs_mesh_get_i64(x.target, VEBS_MESH_VERTEX_COUNT, NULL), VEBS_ERROR_INVALID_ARGUMENT, "value");
    EXPECT(vebs_mesh_get_f64(x.target, VEBS_MESH_MEAN_EDGE_LENGTH, NULL), VEBS_ERROR_INVALID_ARGUMENT, "value");
    EXPECT(vebs_solver_get_f64(x.solver, VEBS_SOLVER_ALPHA, NULL), VEBS_ERROR_INVALID_ARGUMENT, "value");
    EXPECT(vebs_solver_get_i32(NULL, VEBS_SOLVER_VE_MODE, &i32), VEBS_ERROR_INVALID_ARGUMENT, "solver");
    EXPECT(vebs_mesh_copy_positions(x.target, NULL, GN, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_mesh_bounds(x.target, NULL, &f64), VEBS_ERROR_INVALID_ARGUMENT, "min_xyz");
    vebs_gltf *gl = (vebs_gltf *)0x1;
    EXPECT(vebs_gltf_create(NULL, NULL, "x", &gl), VEBS_ERROR_INVALID_ARGUMENT, "base");
    assert_null(gl);
    vebs_intersector *is = (vebs_intersector *)0x1;
    EXPECT(vebs_intersector_create(NULL, NULL, &is), VEBS_ERROR_INVALID_ARGUMENT, "mesh");
    assert_null(is);
    EXPECT(vebs_measure_separation(NULL, GN, 24, VEBS_TYPE_FLOAT64, NULL, 1, out), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    /* Destroying NULL does nothing. */
    vebs_mesh_destroy(NULL), vebs_vedges_destroy(NULL), vebs_corr_destroy(NULL), vebs_solver_destroy(NULL);
    vebs_gltf_destroy(NULL), vebs_intersector_destroy(NULL), vebs_context_destroy(NULL);
    vebs_corr_options_destroy(NULL), vebs_retarget_destroy(NULL);
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* Zero counts are refused where something must exist and no-ops where nothing need be done; counts
 * read from uint32 that a host computed as negative arrive as ~4e9 and are refused as too large. */
static void test_zero_and_negative_counts(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = (vebs_mesh *)0x1;
    EXPECT(vebs_mesh_create(NULL, g.p, 0, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_EMPTY, "no vertices");
    assert_null(m);
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, 0, 12, &m), VEBS_ERROR_EMPTY, "no faces");
    EXPECT(vebs_mesh_create(NULL, g.p, (uint32_t)-1, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_TOO_LARGE,
           "limit");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, (uint32_t)-1, 12, &m), VEBS_ERROR_TOO_LARGE,
           "limit");
    const uint32_t sizes[] = {3, 2}, square[] = {0, 1, 6, 5, 0};
    EXPECT(vebs_mesh_create_polygons(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, sizes, 2, square, 5, &m),
           VEBS_ERROR_INVALID_ARGUMENT, "face 1 has 2 vertices");
    EXPECT(vebs_mesh_create_polygons(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, sizes, 0, square, 0, &m), VEBS_ERROR_EMPTY,
           NULL);
    EXPECT(vebs_obj_read_memory(NULL, "", 0, &m), VEBS_ERROR_PARSE, "no 'v' lines");
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    EXPECT(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, -1), VEBS_ERROR_INVALID_ARGUMENT, "-1");
    EXPECT(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 257), VEBS_ERROR_INVALID_ARGUMENT, "257");
    vebs_context_destroy(ctx);

    transfer x;
    transfer_make(&x, NULL);
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_create(NULL, x.target, &ve));
    EXPECT(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, 0), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, -3), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, 65), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    int32_t k = 0;
    CHECK_OK(vebs_vedges_get_i32(ve, VEBS_VE_PER_VERTEX, &k));
    assert_int_equal(k, 3); /* the old value stays */
    vebs_vedges *empty = NULL;
    CHECK_OK(vebs_vedges_from_pairs(NULL, x.target, NULL, 0, &empty)); /* an empty set is a valid set */
    int64_t edges = -1;
    CHECK_OK(vebs_vedges_get_i64(empty, VEBS_VE_EDGE_COUNT, &edges));
    assert_int_equal(edges, 0);
    CHECK_OK(vebs_vedges_thin(empty, 0.5));
    EXPECT(vebs_vedges_set_ranges(ve, (const uint32_t[]){0, 3}, 0), VEBS_ERROR_EMPTY, "no vertex ranges");
    uint32_t ranges[2] = {0, GN - 1};
    vebs_mesh *sub = NULL;
    EXPECT(vebs_mesh_subset(x.target, ranges, 0, NULL, 0, &sub), VEBS_ERROR_EMPTY, "no vertex ranges");
    vebs_corr *c = NULL;
    EXPECT(vebs_corr_from_markers(NULL, x.source, x.target, ranges, 0, NULL, &c), VEBS_ERROR_EMPTY, NULL);
    EXPECT(vebs_corr_from_pairs(NULL, x.source, x.target, ranges, 0, &c), VEBS_ERROR_EMPTY, NULL);
    CHECK_OK(vebs_solver_assemble(x.solver));
    double out[3 * GN], pose[3 * GN];
    dome(pose);
    CHECK_OK(vebs_solver_solve_batch(x.solver, 0, pose, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 0, 24,
                                     VEBS_TYPE_FLOAT64)); /* no shapes: nothing to do */
    CHECK_OK(vebs_solver_set_pins(x.solver, NULL, 0));
    EXPECT(vebs_solver_set_pins(x.solver, (const uint32_t[]){1, 2}, (uint32_t)-1), VEBS_ERROR_INVALID_ARGUMENT,
           "pins");
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(NULL, x.target, "grid", &gl));
    EXPECT(vebs_gltf_add_morph(gl, "", pose, GN, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    CHECK_OK(vebs_gltf_set_lines(gl, "none", NULL, 0));
    CHECK_OK(vebs_gltf_set_animation(gl, "none", NULL, 0, NULL, 0));
    /* The glTF export's other inputs: parameters out of range, texture coordinates that are not the
     * base's, an OBJ that cannot give them. */
    EXPECT(vebs_gltf_set_f64(gl, VEBS_GLTF_UNIT_SCALE, 0), VEBS_ERROR_INVALID_ARGUMENT, "VEBS_GLTF_UNIT_SCALE");
    EXPECT(vebs_gltf_set_f64(gl, VEBS_GLTF_SPARSE_TOLERANCE, -1), VEBS_ERROR_INVALID_ARGUMENT, "TOLERANCE");
    EXPECT(vebs_gltf_set_i32(gl, VEBS_GLTF_QUANTIZE, 2), VEBS_ERROR_INVALID_ARGUMENT, "VEBS_GLTF_QUANTIZE");
    EXPECT(vebs_gltf_set_f64(gl, VEBS_GLTF_NORMALS, 1), VEBS_ERROR_UNKNOWN_KEY, NULL);
    const double uv[2] = {0.5, NAN};
    const uint32_t corners[1] = {0};
    EXPECT(vebs_gltf_set_texcoords(gl, uv, 1, corners, 1), VEBS_ERROR_MISMATCH, "corners");
    EXPECT(vebs_gltf_set_texcoords(gl, uv, 1, NULL, 1), VEBS_ERROR_INVALID_ARGUMENT, "corner_uvs");
    EXPECT(vebs_gltf_set_texcoords_obj(gl, "/nonexistent/face.obj"), VEBS_ERROR_IO, "face.obj");
    uint32_t map[1];
    EXPECT(vebs_gltf_copy_vertex_map(gl, map, 1), VEBS_ERROR_BUFFER_TOO_SMALL, "vertex indices");
    uint64_t size = 0;
    CHECK_OK(vebs_gltf_write_memory(gl, NULL, 0, &size));
    assert_true(size > 0);
    vebs_gltf_destroy(gl);
    int32_t shapes = 0;
    CHECK_OK(vebs_demo_shape_count(&shapes));
    char name[32];
    EXPECT(vebs_demo_shape_name(-1, name, sizeof name), VEBS_ERROR_OUT_OF_RANGE, NULL);
    EXPECT(vebs_demo_shape_name(shapes, name, sizeof name), VEBS_ERROR_OUT_OF_RANGE, NULL);
    EXPECT(vebs_demo_shape_name(0, name, 0), VEBS_ERROR_BUFFER_TOO_SMALL, NULL);
    vebs_mesh *demo = NULL;
    EXPECT(vebs_demo_template(NULL, -2, &demo), VEBS_ERROR_OUT_OF_RANGE, NULL);
    assert_null(demo);
    vebs_vedges_destroy(empty);
    vebs_vedges_destroy(ve);
    CHECK_OK(vebs_solver_assemble(x.solver)); /* set_pins, even to no pins, asks for a new assembly */
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* Position arrays need a stride of at least one vertex (12 bytes of float, 24 of double), triangle
 * arrays at least 12 bytes in multiples of 4; batch results may not overlap. */
static void test_strides(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = NULL;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 16, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "stride 16");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 11, VEBS_TYPE_FLOAT32, g.t, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "stride 11");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 0, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "stride 0");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 8, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "triangle_stride 8");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 13, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "triangle_stride 13");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_UINT32, g.t, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT,
           "element type 3");
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, 0, g.t, GT, 12, &m), VEBS_ERROR_INVALID_ARGUMENT, "element type 0");
    assert_null(m);
    /* A float buffer interleaved with normals and uv (8 floats a vertex) is fine. */
    float interleaved[8 * GN];
    for (int v = 0; v < GN; v++)
        for (int c = 0; c < 8; c++)
            interleaved[8 * v + c] = c < 3 ? (float)g.p[3 * v + c] : -7.0f;
    CHECK_OK(vebs_mesh_create(NULL, interleaved, GN, 32, VEBS_TYPE_FLOAT32, g.t, GT, 12, &m));
    double back[3 * GN];
    CHECK_OK(vebs_mesh_copy_positions(m, back, GN, 24, VEBS_TYPE_FLOAT64));
    assert_memory_equal(back, g.p, sizeof back);
    EXPECT(vebs_mesh_copy_positions(m, back, GN, 20, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT, "stride 20");
    vebs_mesh_destroy(m);

    transfer x;
    transfer_make(&x, NULL);
    CHECK_OK(vebs_solver_assemble(x.solver));
    double pose[2 * 3 * GN], out[2 * 3 * GN];
    dome(pose);
    dome(pose + 3 * GN);
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 8, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "source positions: stride 8");
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 12, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "output positions: stride 12");
    EXPECT(vebs_solver_solve_batch(x.solver, 2, pose, GN, 24 * GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24 * GN - 8,
                                   24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_INVALID_ARGUMENT, "shape stride");
    /* Results of one shape packed right after the other (float32, 12-byte vertices) are fine. */
    CHECK_OK(vebs_solver_solve_batch(x.solver, 2, pose, GN, 24 * GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 12 * GN,
                                     12, VEBS_TYPE_FLOAT32));
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(NULL, x.target, NULL, &gl));
    EXPECT(vebs_gltf_add_morph(gl, "a", pose, GN, 23, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT, "stride 23");
    vebs_gltf_destroy(gl);
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(NULL, x.target, &is));
    EXPECT(vebs_intersector_update(is, pose, GN, 4, VEBS_TYPE_FLOAT32), VEBS_ERROR_INVALID_ARGUMENT, "stride 4");
    vebs_intersector_destroy(is);
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* Arrays that must describe the same mesh: the vertex counts of source and target, of poses and of
 * the meshes they belong to, and topologies. */
static void test_vertex_counts_that_differ(void **state)
{
    (void)state;
    transfer x;
    transfer_make(&x, NULL);
    /* A target with one vertex more (an isolated one): another topology. */
    grid g;
    grid_make(&g, 0.1);
    double p[3 * (GN + 1)];
    memcpy(p, g.p, sizeof g.p);
    p[3 * GN] = 10, p[3 * GN + 1] = 10, p[3 * GN + 2] = 0;
    vebs_mesh *bigger = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, GN + 1, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &bigger));
    vebs_corr *c = (vebs_corr *)0x1;
    EXPECT(vebs_corr_identity(NULL, x.source, bigger, &c), VEBS_ERROR_MISMATCH, "26 vertices");
    assert_null(c);
    vebs_solver *s = (vebs_solver *)0x1;
    EXPECT(vebs_solver_create(NULL, x.source, bigger, x.corr, &s), VEBS_ERROR_MISMATCH, "other meshes");
    assert_null(s);
    vebs_mesh *shape = NULL;
    EXPECT(vebs_mesh_with_positions(x.source, p, GN + 1, 24, VEBS_TYPE_FLOAT64, &shape), VEBS_ERROR_MISMATCH, NULL);
    assert_null(shape);
    CHECK_OK(vebs_solver_assemble(x.solver));
    double out[3 * (GN + 1)];
    EXPECT(vebs_solver_solve(x.solver, p, GN + 1, 24, VEBS_TYPE_FLOAT64, NULL, out, GN + 1, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_MISMATCH, "26 source positions");
    EXPECT(vebs_solver_solve(x.solver, p, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN - 1, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_BUFFER_TOO_SMALL, "holds 24 vertices");
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_create(NULL, bigger, &ve));
    EXPECT(vebs_solver_set_vedges(x.solver, ve), VEBS_ERROR_MISMATCH, "topology");
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(NULL, x.target, "grid", &gl));
    EXPECT(vebs_gltf_add_morph(gl, "a", p, GN + 1, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH, NULL);
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(NULL, x.target, &is));
    EXPECT(vebs_intersector_update(is, p, GN + 1, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH, NULL);
    double gradients[9 * GT] = {0};
    EXPECT(vebs_solver_solve_gradients(x.solver, 1, gradients, GT - 1, p, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN,
                                       0, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_MISMATCH, "31 triangles");
    vebs_intersector_destroy(is);
    vebs_gltf_destroy(gl);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(bigger);
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* NaN and infinity: in host arrays, in OBJ text, in poses, pins, gradients and parameters. */
static void test_non_finite(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = NULL;
    g.p[3 * 7 + 1] = NAN;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_NON_FINITE, "vertex 7");
    g.p[3 * 7 + 1] = -INFINITY;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_NON_FINITE, "vertex 7");
    float f[3 * GN];
    grid_make(&g, 0);
    for (int i = 0; i < 3 * GN; i++)
        f[i] = (float)g.p[i];
    f[3 * 24 + 2] = INFINITY;
    EXPECT(vebs_mesh_create(NULL, f, GN, 12, VEBS_TYPE_FLOAT32, g.t, GT, 12, &m), VEBS_ERROR_NON_FINITE, "vertex 24");
    assert_null(m);
    const char *nan_obj = "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", *inf_obj = "v 0 0 0\nv 1 0 0\nv 0 1 1e309\nf 1 2 3\n";
    EXPECT(vebs_obj_read_memory(NULL, nan_obj, strlen(nan_obj), &m), VEBS_ERROR_PARSE, "line 2");
    EXPECT(vebs_obj_read_memory(NULL, inf_obj, strlen(inf_obj), &m), VEBS_ERROR_PARSE, "line 3");
    const char *big_obj = "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n"; /* finite: read, whatever it means */
    CHECK_OK(vebs_obj_read_memory(NULL, big_obj, strlen(big_obj), &m));
    vebs_mesh_destroy(m);

    transfer x;
    transfer_make(&x, NULL);
    vebs_mesh *shape = NULL;
    g.p[0] = NAN;
    EXPECT(vebs_mesh_with_positions(x.source, g.p, GN, 24, VEBS_TYPE_FLOAT64, &shape), VEBS_ERROR_NON_FINITE, NULL);
    assert_null(shape);
    CHECK_OK(vebs_solver_set_pins(x.solver, (const uint32_t[]){3}, 1));
    CHECK_OK(vebs_solver_assemble(x.solver));
    double pose[3 * GN], out[3 * GN], pin[3] = {0, NAN, 0};
    dome(pose);
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, pin, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NON_FINITE, "pin 0 (vertex 3)");
    pose[3 * 11 + 2] = INFINITY;
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NON_FINITE, "vertex 11");
    dome(pose);
    double gradients[9 * GT];
    for (int i = 0; i < 9 * GT; i++)
        gradients[i] = i % 4 == 0;
    gradients[9 * 5 + 4] = NAN;
    EXPECT(vebs_solver_solve_gradients(x.solver, 1, gradients, GT, pose, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN,
                                       0, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NON_FINITE, "triangle 5");
    /* Poses finite but so extreme that the result overflows: VEBS_ERROR_NUMERICAL, never inf as success. */
    for (int i = 0; i < 3 * GN; i++)
        pose[i] = (i % 3 == 2 ? 1e308 : -1e308) * (i % 2 ? 1 : -1);
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NUMERICAL, "not finite");
    EXPECT(vebs_solver_set_f64(x.solver, VEBS_SOLVER_ALPHA, NAN), VEBS_ERROR_NON_FINITE, "ALPHA");
    EXPECT(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, INFINITY), VEBS_ERROR_NON_FINITE, "EPS");
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_create(NULL, x.target, &ve));
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, NAN), VEBS_ERROR_NON_FINITE, NULL);
    EXPECT(vebs_vedges_thin(ve, NAN), VEBS_ERROR_NON_FINITE, NULL);
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(NULL, x.target, "grid", &gl));
    g.p[0] = NAN;
    EXPECT(vebs_gltf_add_morph(gl, "a", g.p, GN, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_NON_FINITE, NULL);
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(NULL, x.target, &is));
    EXPECT(vebs_intersector_update(is, g.p, GN, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_NON_FINITE, NULL);
    double result[VEBS_DEVIATION_GROUP_SIZE];
    grid_make(&g, 0);
    dome(pose);
    pose[5] = NAN;
    EXPECT(vebs_measure_deviation(NULL, g.p, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, 0, result), VEBS_ERROR_NON_FINITE,
           NULL);
    vebs_intersector_destroy(is);
    vebs_gltf_destroy(gl);
    vebs_vedges_destroy(ve);
    CHECK_OK(vebs_solver_set_pins(x.solver, NULL, 0));
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* Indices past the end, and indices given twice where a set is meant. */
static void test_out_of_range_and_duplicate_indices(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = NULL;
    g.t[3 * 9 + 1] = GN;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_OUT_OF_RANGE,
           "triangle 9");
    g.t[3 * 9 + 1] = UINT32_MAX;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_OUT_OF_RANGE,
           "triangle 9");
    assert_null(m);
    /* A triangle naming one vertex twice is legal (degenerate) and reported by the queries. */
    grid_make(&g, 0);
    g.t[3 * 4 + 2] = g.t[3 * 4];
    CHECK_OK(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m));
    int64_t degenerate = 0;
    CHECK_OK(vebs_mesh_get_i64(m, VEBS_MESH_DEGENERATE_TRIANGLE_COUNT, &degenerate));
    assert_int_equal(degenerate, 1);
    vebs_mesh_destroy(m);
    const char *obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", *neg = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -9\n";
    EXPECT(vebs_obj_read_memory(NULL, obj, strlen(obj), &m), VEBS_ERROR_PARSE, "line 4");
    EXPECT(vebs_obj_read_memory(NULL, neg, strlen(neg), &m), VEBS_ERROR_PARSE, "line 4");

    transfer x;
    transfer_make(&x, NULL);
    EXPECT(vebs_solver_set_pins(x.solver, (const uint32_t[]){3, GN}, 2), VEBS_ERROR_OUT_OF_RANGE, "pin 1 is vertex 25");
    EXPECT(vebs_solver_set_pins(x.solver, (const uint32_t[]){3, 8, 3}, 3), VEBS_ERROR_INVALID_ARGUMENT,
           "vertex 3 is pinned twice");
    vebs_vedges *ve = (vebs_vedges *)0x1;
    EXPECT(vebs_vedges_from_pairs(NULL, x.target, (const uint32_t[]){0, 6, 1, GN}, 2, &ve), VEBS_ERROR_OUT_OF_RANGE,
           "pair 1");
    assert_null(ve);
    EXPECT(vebs_vedges_from_pairs(NULL, x.target, (const uint32_t[]){0, 6, 6, 0}, 2, &ve), VEBS_ERROR_INVALID_ARGUMENT,
           "given twice");
    EXPECT(vebs_vedges_from_pairs(NULL, x.target, (const uint32_t[]){4, 4}, 1, &ve), VEBS_ERROR_INVALID_ARGUMENT,
           "itself");
    vebs_mesh *sub = NULL;
    EXPECT(vebs_mesh_subset(x.target, (const uint32_t[]){0, GN}, 1, NULL, 0, &sub), VEBS_ERROR_OUT_OF_RANGE, NULL);
    EXPECT(vebs_mesh_subset(x.target, (const uint32_t[]){5, 2}, 1, NULL, 0, &sub), VEBS_ERROR_OUT_OF_RANGE,
           "range 0 is [5, 2]");
    vebs_corr *c = NULL;
    EXPECT(vebs_corr_from_pairs(NULL, x.source, x.target, (const uint32_t[]){0, GT}, 1, &c), VEBS_ERROR_OUT_OF_RANGE,
           NULL);
    double sep;
    EXPECT(vebs_measure_separation(g.p, GN, 24, VEBS_TYPE_FLOAT64, (const uint32_t[]){0, GN}, 1, &sep),
           VEBS_ERROR_OUT_OF_RANGE, NULL);
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(NULL, x.target, "grid", &gl));
    EXPECT(vebs_gltf_set_lines(gl, "l", (const uint32_t[]){0, GN}, 1), VEBS_ERROR_OUT_OF_RANGE, NULL);
    EXPECT(vebs_gltf_set_lines(gl, "l", (const uint32_t[]){3, 3}, 1), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    double pose[3 * GN];
    dome(pose);
    CHECK_OK(vebs_gltf_add_morph(gl, "a", pose, GN, 24, VEBS_TYPE_FLOAT64));
    EXPECT(vebs_gltf_add_morph(gl, "a", pose, GN, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT, "already");
    int32_t morphs = 0;
    CHECK_OK(vebs_gltf_get_i32(gl, VEBS_GLTF_MORPH_COUNT, &morphs));
    assert_int_equal(morphs, 1);
    vebs_gltf_destroy(gl);
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(NULL, x.target, &is));
    int32_t labels[GN] = {0};
    labels[3] = -2;
    EXPECT(vebs_intersector_set_labels(is, labels, GN), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    uint64_t count = 0;
    EXPECT(vebs_intersector_count(is, 0, 1, 0, &count), VEBS_ERROR_INVALID_ARGUMENT, "labels");
    vebs_intersector_destroy(is);
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* Every triangle degenerate (collinear, or all vertices at one point). */
static void test_all_degenerate_meshes(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    for (int v = 0; v < GN; v++)
        g.p[3 * v + 1] = 0, g.p[3 * v + 2] = 0; /* every vertex on the x axis */
    vebs_mesh *line = NULL;
    CHECK_OK(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &line)); /* legal */
    int64_t degenerate = 0;
    CHECK_OK(vebs_mesh_get_i64(line, VEBS_MESH_DEGENERATE_TRIANGLE_COUNT, &degenerate));
    assert_int_equal(degenerate, GT);
    vebs_corr *c = NULL;
    vebs_solver *s = NULL;
    CHECK_OK(vebs_corr_identity(NULL, line, line, &c));
    CHECK_OK(vebs_solver_create(NULL, line, line, c, &s));
    int64_t excluded = 0;
    CHECK_OK(vebs_solver_get_i64(s, VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT, &excluded));
    assert_int_equal(excluded, GT);
    /* Nothing is left to transfer: an error, not a warning with the rest pose as the "result". */
    EXPECT(vebs_solver_assemble(s), VEBS_ERROR_EMPTY, "all 32 target triangles");
    int32_t assembled = 1;
    CHECK_OK(vebs_solver_get_i32(s, VEBS_SOLVER_ASSEMBLED, &assembled));
    assert_int_equal(assembled, 0);
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_create(NULL, line, &ve));
    CHECK_OK(vebs_vedges_detect(ve)); /* a segment has no thin double layer */
    int64_t edges = -1;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edges));
    assert_int_equal(edges, 0);
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(NULL, line, &is));
    vebs_intersector_destroy(is);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(s);
    vebs_corr_destroy(c);

    /* All vertices at one point: no length scale at all. */
    for (int i = 0; i < 3 * GN; i++)
        g.p[i] = 1.5;
    vebs_mesh *point = NULL;
    CHECK_OK(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &point));
    CHECK_OK(vebs_corr_identity(NULL, point, point, &c));
    s = (vebs_solver *)0x1;
    EXPECT(vebs_solver_create(NULL, point, point, c, &s), VEBS_ERROR_INVALID_ARGUMENT, "zero mean edge length");
    assert_null(s);
    double tau_d = 0;
    EXPECT(vebs_vedges_estimate_tau_d_auto(point, &tau_d), VEBS_ERROR_EMPTY, "no extent");
    EXPECT(vebs_vedges_estimate_tau_d(point, 0, 1, &tau_d), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    vebs_corr *fit = NULL;
    EXPECT(vebs_corr_from_markers(NULL, point, line, (const uint32_t[]){0, 0}, 1, NULL, &fit),
           VEBS_ERROR_INVALID_ARGUMENT, "no edge of positive length");
    vebs_corr_destroy(c);
    vebs_mesh_destroy(point);
    vebs_mesh_destroy(line);
}

/* A mesh needs triangles: none given, an OBJ with none, or a subset that keeps none. */
static void test_target_without_triangles(void **state)
{
    (void)state;
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = (vebs_mesh *)0x1;
    EXPECT(vebs_mesh_create(NULL, g.p, GN, 24, VEBS_TYPE_FLOAT64, NULL, 0, 12, &m), VEBS_ERROR_EMPTY, "no faces");
    assert_null(m);
    const char *points = "v 0 0 0\nv 1 0 0\nv 0 1 0\np 1 2 3\n";
    EXPECT(vebs_obj_read_memory(NULL, points, strlen(points), &m), VEBS_ERROR_PARSE, "no 'f' lines");
    vebs_mesh *full = grid_mesh(NULL, 0);
    vebs_mesh *sub = (vebs_mesh *)0x1;
    /* Vertices 0..3 and 10..11: no triangle has all three corners among them. */
    EXPECT(vebs_mesh_subset(full, (const uint32_t[]){0, 3, 10, 11}, 2, NULL, 0, &sub), VEBS_ERROR_EMPTY, NULL);
    assert_null(sub);
    vebs_mesh_destroy(full);
}

/* Markers (vertex pairs of a marker correspondence) past either mesh's end, or a source vertex tied to
 * two targets; and marker files that are not markers. */
static void test_markers(void **state)
{
    (void)state;
    transfer x;
    transfer_make(&x, NULL);
    vebs_corr *c = (vebs_corr *)0x1;
    EXPECT(vebs_corr_from_markers(NULL, x.source, x.target, (const uint32_t[]){0, 0, GN, 3}, 2, NULL, &c),
           VEBS_ERROR_OUT_OF_RANGE, "marker 1 names source vertex 25");
    assert_null(c);
    EXPECT(vebs_corr_from_markers(NULL, x.source, x.target, (const uint32_t[]){0, 0, 3, GN}, 2, NULL, &c),
           VEBS_ERROR_OUT_OF_RANGE, "marker 1 names target vertex 25");
    EXPECT(vebs_corr_from_markers(NULL, x.source, x.target, (const uint32_t[]){0, 0, 7, 7, 0, 24}, 3, NULL, &c),
           VEBS_ERROR_INVALID_ARGUMENT, "marker 2 ties source vertex 0 to target vertex 24");
    /* The same pair twice is one marker; two sources on one target are allowed. */
    CHECK_OK(vebs_corr_from_markers(NULL, x.source, x.target, (const uint32_t[]){0, 0, 24, 24, 0, 0, 12, 24}, 4, NULL,
                                    &c));
    vebs_corr_destroy(c);
    char *path = test_tmp_path("bad_markers.txt");
    const char *bad[] = {"0 0\n-1 3\n", "0 0\n3\n", "0 0\n3 4 5\n", "0 0\n2147483647 1\n", "0 0\n1e3 1\n"};
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        FILE *f = fopen(path, "wb");
        assert_non_null(f);
        fputs(bad[i], f);
        fclose(f);
        uint32_t count = 99, out[8];
        EXPECT(vebs_markers_read(NULL, path, out, 4, &count), VEBS_ERROR_PARSE, "line 2");
        assert_int_equal(count, 0);
    }
    uint32_t count = 0;
    EXPECT(vebs_markers_read(NULL, "/nonexistent/markers.txt", NULL, 0, &count), VEBS_ERROR_IO, "nonexistent");
    free(path);
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* tau_f is a ratio of geodesic to Euclidean distance, so it must exceed 1; tau_d a length > 0. A
 * refused value keeps the old one. */
static void test_thresholds(void **state)
{
    (void)state;
    vebs_mesh *m = grid_mesh(NULL, 0.1);
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_create(NULL, m, &ve));
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, 1.0), VEBS_ERROR_INVALID_ARGUMENT, "TAU_F");
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, 0.5), VEBS_ERROR_INVALID_ARGUMENT, "TAU_F");
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, -2), VEBS_ERROR_INVALID_ARGUMENT, "TAU_F");
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, nextafter(1.0, 2.0))); /* the smallest valid value */
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, 2.5));
    double v = 0, lo = 0, hi = 0;
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, 1.0), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    CHECK_OK(vebs_vedges_get_f64(ve, VEBS_VE_TAU_F, &v));
    assert_true(v == 2.5);
    CHECK_OK(vebs_vedges_bounds_f64(VEBS_VE_TAU_F, &lo, &hi));
    assert_true(lo > 1 && lo == nextafter(1.0, 2.0));
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0), VEBS_ERROR_INVALID_ARGUMENT, "TAU_D");
    EXPECT(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, -1), VEBS_ERROR_INVALID_ARGUMENT, "TAU_D");
    EXPECT(vebs_vedges_thin(ve, -0.5), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_vedges_set_f64(ve, 999, 1), VEBS_ERROR_UNKNOWN_KEY, "999");
    /* A get call names the call that has the key, or the key it lacks; a NULL argument by name. */
    int32_t i32 = 0;
    EXPECT(vebs_vedges_get_i32(ve, VEBS_VE_TAU_D, &i32), VEBS_ERROR_UNKNOWN_KEY, "use vebs_vedges_get_f64");
    EXPECT(vebs_vedges_get_f64(ve, 999, &v), VEBS_ERROR_UNKNOWN_KEY,
           "vebs_vedges_get_f64: no real parameter or query");
    EXPECT(vebs_vedges_get_f64(ve, VEBS_VE_TAU_D, NULL), VEBS_ERROR_INVALID_ARGUMENT, "'value'");
    EXPECT(vebs_vedges_get_f64(NULL, VEBS_VE_TAU_D, &v), VEBS_ERROR_INVALID_ARGUMENT, "'ve'");
    EXPECT(vebs_vedges_estimate_tau_d(m, 0, GN, &v), VEBS_ERROR_OUT_OF_RANGE, NULL);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(m);
}

/* alpha and eps are weights: >= 0 and at most 1e9. A refused value keeps the old one and the assembly. */
static void test_negative_weights(void **state)
{
    (void)state;
    transfer x;
    transfer_make(&x, NULL);
    CHECK_OK(vebs_solver_assemble(x.solver));
    EXPECT(vebs_solver_set_f64(x.solver, VEBS_SOLVER_ALPHA, -1), VEBS_ERROR_INVALID_ARGUMENT, "VEBS_SOLVER_ALPHA");
    EXPECT(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, -1e-3), VEBS_ERROR_INVALID_ARGUMENT, "VEBS_SOLVER_EPS");
    EXPECT(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, -0.0 - 1e-300), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_solver_set_f64(x.solver, VEBS_SOLVER_ALPHA, 2e9), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_solver_set_i32(x.solver, VEBS_SOLVER_VE_MODE, 0), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_solver_set_i32(x.solver, VEBS_SOLVER_VE_MODE, -1), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_solver_set_f64(x.solver, 77, 1), VEBS_ERROR_UNKNOWN_KEY, "77");
    double alpha = 0, eps = 0;
    CHECK_OK(vebs_solver_get_f64(x.solver, VEBS_SOLVER_ALPHA, &alpha));
    CHECK_OK(vebs_solver_get_f64(x.solver, VEBS_SOLVER_EPS, &eps));
    assert_true(alpha == 1 && eps == 1e-3);
    int32_t assembled = 0;
    CHECK_OK(vebs_solver_get_i32(x.solver, VEBS_SOLVER_ASSEMBLED, &assembled));
    assert_int_equal(assembled, 1); /* refused settings leave the assembly fresh */
    assert_solves_like_reference(x.solver);
    vebs_corr_options *o = NULL;
    CHECK_OK(vebs_corr_options_create(NULL, &o));
    EXPECT(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_W_SMOOTH, -1), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    EXPECT(vebs_corr_options_set_schedule(o, (const double[]){1, -5}, 2), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    vebs_corr_options_destroy(o);
    transfer_free(&x);
}

/* Solving before the first assembly, and after a failed one. */
static void test_solve_before_assembly(void **state)
{
    (void)state;
    transfer x;
    transfer_make(&x, NULL);
    double pose[3 * GN], out[3 * GN], gradients[9 * GT] = {0};
    dome(pose);
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NOT_ASSEMBLED, "vebs_solver_assemble");
    EXPECT(vebs_solver_solve_batch(x.solver, 1, pose, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 0, 24,
                                   VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NOT_ASSEMBLED, NULL);
    EXPECT(vebs_solver_solve_gradients(x.solver, 1, gradients, GT, pose, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 0,
                                       24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NOT_ASSEMBLED, NULL);
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, 0));
    EXPECT(vebs_solver_assemble(x.solver), VEBS_ERROR_NOT_POSITIVE_DEFINITE, NULL);
    EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
           VEBS_ERROR_NOT_ASSEMBLED, NULL);
    vebs_rig *rig = NULL;
    vebs_mesh *shape = NULL;
    CHECK_OK(vebs_mesh_with_positions(x.source, pose, GN, 24, VEBS_TYPE_FLOAT64, &shape));
    const vebs_mesh *shapes[1] = {shape}, *examples[1] = {x.target};
    const double weights[1] = {0.5};
    CHECK_OK(vebs_rig_create(NULL, x.solver, shapes, 1, examples, 1, weights, 1, &rig));
    EXPECT(vebs_rig_run(rig), VEBS_ERROR_NOT_ASSEMBLED, "vebs_solver_assemble");
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, 1e-3));
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    vebs_rig_destroy(rig);
    vebs_mesh_destroy(shape);
    transfer_free(&x);
}

/* A [matrix] setting changed after assembly makes the solver stale until it is assembled again;
 * setting the same value, or the mode, does not. */
static void test_stale_solver(void **state)
{
    (void)state;
    transfer x;
    transfer_make(&x, NULL);
    CHECK_OK(vebs_solver_assemble(x.solver));
    double pose[3 * GN], out[3 * GN];
    dome(pose);
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_ALPHA, 1)); /* same value */
    CHECK_OK(vebs_solver_set_i32(x.solver, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_GRADIENT));
    CHECK_OK(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_solver_set_i32(x.solver, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_CLOSING_RELATIVE));
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_from_pairs(NULL, x.target, (const uint32_t[]){0, 24}, 1, &ve));
    vebs_mesh *shape = NULL;
    CHECK_OK(vebs_mesh_with_positions(x.source, pose, GN, 24, VEBS_TYPE_FLOAT64, &shape));
    const vebs_mesh *shapes[1] = {shape}, *examples[1] = {x.target};
    vebs_rig *rig = NULL;
    CHECK_OK(vebs_rig_create(NULL, x.solver, shapes, 1, examples, 1, (const double[]){0.5}, 1, &rig));
    for (int change = 0; change < 4; change++) {
        switch (change) {
        case 0: CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_ALPHA, 2)); break;
        case 1: CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, 0.5)); break;
        case 2: CHECK_OK(vebs_solver_set_vedges(x.solver, ve)); break;
        default: CHECK_OK(vebs_solver_set_pins(x.solver, (const uint32_t[]){12}, 1)); break;
        }
        int32_t assembled = 1;
        CHECK_OK(vebs_solver_get_i32(x.solver, VEBS_SOLVER_ASSEMBLED, &assembled));
        assert_int_equal(assembled, 0);
        EXPECT(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64),
               VEBS_ERROR_STALE, "assemble again");
        EXPECT(vebs_solver_solve_batch(x.solver, 2, pose, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 0, 24,
                                       VEBS_TYPE_FLOAT64),
               VEBS_ERROR_STALE, NULL);
        EXPECT(vebs_rig_run(rig), VEBS_ERROR_STALE, "assemble it again");
        CHECK_OK(vebs_solver_assemble(x.solver));
        CHECK_OK(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64));
    }
    /* Back to the defaults: the reference again. */
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_ALPHA, 1));
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, 1e-3));
    CHECK_OK(vebs_solver_set_vedges(x.solver, NULL));
    CHECK_OK(vebs_solver_set_pins(x.solver, NULL, 0));
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    vebs_rig_destroy(rig);
    vebs_mesh_destroy(shape);
    vebs_vedges_destroy(ve);
    transfer_free(&x);
}

/* Children keep their parents alive: destroy the context and every parent first, then use the
 * children; the results equal those made with everything alive, and nothing leaks. */
static void test_destroyed_parents(void **state)
{
    (void)state;
    test_allocator a;
    test_allocator_init(&a, -1);
    vebs_context *ctx = test_allocator_context(&a, 2);
    transfer x;
    transfer_make(&x, ctx);
    vebs_vedges *ve = NULL;
    CHECK_OK(vebs_vedges_from_pairs(ctx, x.target, (const uint32_t[]){0, 24, 4, 20}, 2, &ve));
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(ctx, x.target, "grid", &gl));
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(ctx, x.target, &is));
    vebs_retarget *rt = NULL;
    const vebs_mesh *shapes[1] = {x.target};
    CHECK_OK(vebs_retarget_create(ctx, x.source, shapes, 1, &rt));
    CHECK_OK(vebs_solver_set_vedges(x.solver, ve));
    /* Parents first, in the order a garbage collector might pick. */
    vebs_context_destroy(ctx);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(x.source);
    vebs_mesh_destroy(x.target);
    vebs_corr_destroy(x.corr);
    x.source = x.target = NULL, x.corr = NULL;
    assert_true(a.live > 0);
    CHECK_OK(vebs_solver_set_vedges(x.solver, NULL));
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    double pose[3 * GN];
    dome(pose);
    CHECK_OK(vebs_gltf_add_morph(gl, "dome", pose, GN, 24, VEBS_TYPE_FLOAT64));
    uint64_t size = 0;
    CHECK_OK(vebs_gltf_write_memory(gl, NULL, 0, &size));
    assert_true(size > 0);
    CHECK_OK(vebs_intersector_update(is, pose, GN, 24, VEBS_TYPE_FLOAT64));
    uint64_t pairs = 1;
    CHECK_OK(vebs_intersector_count(is, -1, -1, 0, &pairs));
    assert_int_equal(pairs, 0); /* a dome over a grid does not touch itself */
    grid g;
    grid_make(&g, 0.1);
    double w = -1;
    CHECK_OK(vebs_retarget_fit(rt, 1, g.p, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, &w, 1));
    assert_true(fabs(w - 1) < 1e-6); /* the frame is the one shape */
    vebs_solver_destroy(x.solver);
    vebs_gltf_destroy(gl);
    vebs_intersector_destroy(is);
    vebs_retarget_destroy(rt);
    assert_int_equal(a.live, 0);
}

/* The system matrix is singular when eps is 0 and a part of the target has no pin; the solver says so
 * before CHOLMOD is asked. CHOLMOD's own report of a matrix that is not positive definite maps to the
 * same status, with the column where the factorization broke down. */
static void test_not_positive_definite(void **state)
{
    (void)state;
    transfer x;
    transfer_make(&x, NULL);
    CHECK_OK(vebs_solver_assemble(x.solver));
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, 0));
    EXPECT(vebs_solver_assemble(x.solver), VEBS_ERROR_NOT_POSITIVE_DEFINITE, "no pinned vertex");
    CHECK_OK(vebs_solver_set_pins(x.solver, (const uint32_t[]){12}, 1)); /* one pin determines the grid */
    CHECK_OK(vebs_solver_assemble(x.solver));
    double pose[3 * GN], out[3 * GN];
    dome(pose);
    CHECK_OK(vebs_solver_solve(x.solver, pose, GN, 24, VEBS_TYPE_FLOAT64, NULL, out, GN, 24, VEBS_TYPE_FLOAT64));
    for (int i = 0; i < 3 * GN; i++)
        assert_true(isfinite(out[i]));
    /* CHOLMOD on [[1, 2], [2, 1]] (eigenvalues 3 and -1), upper triangle by columns. */
    const int32_t column_start[] = {0, 1, 3}, row[] = {0, 0, 1};
    const double value[] = {1, 2, 1};
    vebs__cholmod *factor = (vebs__cholmod *)0x1;
    uint32_t failed = 99;
    EXPECT(vebs__cholmod_factorize(vebs__default_context(), 2, column_start, row, value, &factor, &failed),
           VEBS_ERROR_NOT_POSITIVE_DEFINITE, "not positive definite");
    assert_null(factor);
    assert_true(failed < 2);
    const double singular[] = {1, 1, 1}; /* [[1, 1], [1, 1]]: singular */
    EXPECT(vebs__cholmod_factorize(vebs__default_context(), 2, column_start, row, singular, &factor, &failed),
           VEBS_ERROR_NOT_POSITIVE_DEFINITE, NULL);
    CHECK_OK(vebs_solver_set_f64(x.solver, VEBS_SOLVER_EPS, 1e-3));
    CHECK_OK(vebs_solver_set_pins(x.solver, NULL, 0));
    CHECK_OK(vebs_solver_assemble(x.solver));
    assert_solves_like_reference(x.solver);
    transfer_free(&x);
}

/* ---- Limits ------------------------------------------------------------------------------------ */

/* A hook that records the largest request and refuses anything over 64 MiB (a request derived from an
 * overflowing count would be huge or wrapped). */
typedef struct {
    long calls;
    uint64_t largest;
} request_log;

static void *log_malloc(void *user, uint64_t size)
{
    request_log *l = user;
    l->calls++;
    if (size > l->largest)
        l->largest = size;
    return size > (64u << 20) ? NULL : malloc(size);
}

static void *log_realloc(void *user, void *pointer, uint64_t size)
{
    request_log *l = user;
    l->calls++;
    if (size > l->largest)
        l->largest = size;
    return size > (64u << 20) ? NULL : realloc(pointer, size);
}

static void log_free(void *user, void *pointer)
{
    (void)user;
    free(pointer);
}

/* Counts beyond VEBS_MAX_ELEMENTS (vertices, triangles, polygon indices, host pairs) and counts whose
 * products pass the limits are refused with VEBS_ERROR_TOO_LARGE (or, for bounded parameters,
 * VEBS_ERROR_INVALID_ARGUMENT) before anything sized by them is allocated or read. */
static void test_limits(void **state)
{
    (void)state;
    request_log l = {0, 0};
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_allocator(ctx, log_malloc, log_realloc, log_free, &l));
    grid g;
    grid_make(&g, 0);
    vebs_mesh *m = NULL;
    /* The buffers hold only GN vertices and GT triangles: a call that read them past that would be
     * caught by the sanitizers. */
    EXPECT(vebs_mesh_create(ctx, g.p, 0x80000000u, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_TOO_LARGE,
           "2147483648 vertices");
    EXPECT(vebs_mesh_create(ctx, g.p, UINT32_MAX, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m), VEBS_ERROR_TOO_LARGE, NULL);
    EXPECT(vebs_mesh_create(ctx, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, VEBS_MAX_ELEMENTS / 3 + 1, 12, &m),
           VEBS_ERROR_TOO_LARGE, "715827883 triangles");
    assert_int_equal(l.calls, 0);
    const uint32_t sizes[] = {3};
    EXPECT(vebs_mesh_create_polygons(ctx, g.p, GN, 24, VEBS_TYPE_FLOAT64, sizes, 1, g.t, (uint64_t)1 << 40, &m),
           VEBS_ERROR_TOO_LARGE, NULL);
    EXPECT(vebs_mesh_create_polygons(ctx, g.p, GN, 24, VEBS_TYPE_FLOAT64, sizes, 0x80000000u, g.t, 3, &m),
           VEBS_ERROR_TOO_LARGE, NULL);
    assert_true(l.largest <= 3 * GN * sizeof(double)); /* only the positions were copied */
    assert_null(m);
    CHECK_OK(vebs_mesh_create(ctx, g.p, GN, 24, VEBS_TYPE_FLOAT64, g.t, GT, 12, &m));
    l.calls = 0, l.largest = 0;
    vebs_vedges *ve = NULL;
    EXPECT(vebs_vedges_from_pairs(ctx, m, g.t, VEBS_MAX_ELEMENTS / 2 + 1, &ve), VEBS_ERROR_TOO_LARGE, "pairs");
    assert_int_equal(l.calls, 0);
    CHECK_OK(vebs_vedges_create(ctx, m, &ve));
    uint64_t counts[4];
    EXPECT(vebs_vedges_count_by_label(ve, NULL, GN, 65537, counts), VEBS_ERROR_INVALID_ARGUMENT, "65537");
    EXPECT(vebs_vedges_count_by_label(ve, NULL, GN, UINT32_MAX, counts), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    vebs_intersector *is = NULL;
    CHECK_OK(vebs_intersector_create(ctx, m, &is));
    CHECK_OK(vebs_intersector_set_labels(is, (const int32_t[GN]){0}, GN));
    EXPECT(vebs_intersector_count_by_part(is, 0, 65537, counts), VEBS_ERROR_INVALID_ARGUMENT, "65537");
    vebs_gltf *gl = NULL;
    CHECK_OK(vebs_gltf_create(ctx, m, "grid", &gl));
    CHECK_OK(vebs_gltf_add_morph(gl, "a", g.p, GN, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_gltf_add_morph(gl, "b", g.p, GN, 24, VEBS_TYPE_FLOAT64));
    l.calls = 0, l.largest = 0;
    const double times[2] = {0, 1}, weights[4] = {0, 0, 1, 1};
    EXPECT(vebs_gltf_set_animation(gl, "x", times, 0x40000000u, weights, 2), VEBS_ERROR_TOO_LARGE, "frames");
    assert_int_equal(l.calls, 0);
    vebs_retarget *rt = NULL;
    const vebs_mesh *shapes[1] = {m};
    EXPECT(vebs_retarget_create(ctx, m, shapes, 65536, &rt), VEBS_ERROR_TOO_LARGE, "65536 shapes");
    CHECK_OK(vebs_retarget_create(ctx, m, shapes, 1, &rt));
    double w[2];
    l.calls = 0;
    EXPECT(vebs_retarget_fit(rt, UINT32_MAX, g.p, GN, 0, 24, VEBS_TYPE_FLOAT64, NULL, w, 2),
           VEBS_ERROR_BUFFER_TOO_SMALL, "4294967295 frames");
    assert_int_equal(l.calls, 0);
    vebs_corr_options *o = NULL;
    CHECK_OK(vebs_corr_options_create(ctx, &o));
    double schedule[65];
    for (int i = 0; i < 65; i++)
        schedule[i] = 1;
    EXPECT(vebs_corr_options_set_schedule(o, schedule, 65), VEBS_ERROR_INVALID_ARGUMENT, NULL);
    vebs_corr_options_destroy(o);
    vebs_retarget_destroy(rt);
    vebs_gltf_destroy(gl);
    vebs_intersector_destroy(is);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(m);
    vebs_context_destroy(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_null_pointers),
        cmocka_unit_test(test_zero_and_negative_counts),
        cmocka_unit_test(test_strides),
        cmocka_unit_test(test_vertex_counts_that_differ),
        cmocka_unit_test(test_non_finite),
        cmocka_unit_test(test_out_of_range_and_duplicate_indices),
        cmocka_unit_test(test_all_degenerate_meshes),
        cmocka_unit_test(test_target_without_triangles),
        cmocka_unit_test(test_markers),
        cmocka_unit_test(test_thresholds),
        cmocka_unit_test(test_negative_weights),
        cmocka_unit_test(test_solve_before_assembly),
        cmocka_unit_test(test_stale_solver),
        cmocka_unit_test(test_destroyed_parents),
        cmocka_unit_test(test_not_positive_definite),
        cmocka_unit_test(test_limits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
