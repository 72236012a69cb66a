/* The pipeline on meshes made from fuzz bytes: mesh creation and queries, virtual-edge detection and
 * thinning, identity correspondence, solver settings, assembly, a batch solve and the intersector.
 * Every call must return a status from its documented set (anything else, a crash or a sanitizer
 * report is a bug), and what succeeds must hold what the API promises:
 *   - detected edges join two distinct vertices less than tau_d apart; thinning never adds edges;
 *   - a batch solve's results are finite, and the source rest pose comes back as the target rest
 *     exactly (the solver solves for the displacement from the rest, so zero stays zero; only the
 *     sign of a zero coordinate may change);
 *   - intersecting pairs are sorted, distinct, and share no vertex.
 *
 * Input: OBJ text (when it starts with "v " or '#', at most 400 vertices) with default settings, or
 * a binary record read byte by byte (missing bytes read as 0): a flags byte, counts (3..64 vertices,
 * 1..128 triangles), settings (tau_d, tau_f, per-vertex count, thinning radius, alpha, eps, mode, pins),
 * then int16 coordinates (a few codes stand for 1e308, NaN, 1e-300 and -1e200), one byte per
 * triangle corner, the template's scale and two pose displacements. Sizes are bounded so that an
 * input runs in milliseconds. */
#include "fuzz.h"

#include <math.h>
#include <string.h>

#include "vebs/vebs.h"

typedef struct {
    const uint8_t *data;
    size_t size, at;
} reader;

static uint8_t byte(reader *r) { return r->at < r->size ? r->data[r->at++] : 0; }

static double coordinate(reader *r)
{
    int16_t v = (int16_t)(byte(r) | byte(r) << 8);
    switch (v) {
    case 0x7fff: return 1e308;
    case 0x7ffe: return NAN;
    case 0x7ffd: return 1e-300;
    case 0x7ffc: return -1e200;
    default: return v / 256.0;
    }
}

/* A status in the allowed list (terminated by 1000). */
static int allowed(int32_t status, const int32_t *list)
{
    for (; *list != 1000; list++)
        if (status == *list)
            return 1;
    return 0;
}

#define REQUIRE_STATUS(call, ...)                                                                    \
    do {                                                                                             \
        static const int32_t list_[] = {__VA_ARGS__, 1000};                                          \
        int32_t status_ = (call);                                                                    \
        if (!allowed(status_, list_))                                                                \
            fprintf(stderr, "%s: %s (%s)\n", #call, vebs_status_string(status_), vebs_last_error_message()); \
        fuzz_require(allowed(status_, list_), "a status outside the call's documented set");          \
        fuzz_require(status_ == VEBS_OK || vebs_last_error_message()[0] != '\0', "a failure says why"); \
    } while (0)

typedef struct {
    double tau_d, tau_f, thin, alpha, eps;
    int32_t per_vertex, mode, cross, pin_count;
    uint32_t pins[3];
    double scale[3];
} settings;

static double distance(const double *a, const double *b)
{
    double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

static void check_vedges(vebs_vedges *ve, const double *p, uint32_t n, double tau_d, int64_t *count)
{
    fuzz_require(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, count) == VEBS_OK && *count >= 0, "edge count");
    uint32_t *pairs = malloc(2 * ((size_t)*count + 1) * sizeof *pairs);
    fuzz_require(pairs != NULL, "test buffer");
    fuzz_require(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)*count) == VEBS_OK, "copy pairs");
    for (int64_t e = 0; e < *count; e++) {
        uint32_t a = pairs[2 * e], b = pairs[2 * e + 1];
        fuzz_require(a < n && b < n && a != b, "an edge joins two distinct vertices of the mesh");
        fuzz_require(distance(p + 3 * (size_t)a, p + 3 * (size_t)b) <= tau_d * (1 + 1e-12), "edges are shorter than tau_d");
    }
    free(pairs);
}

/* Everything after the target mesh exists. */
static void pipeline(vebs_mesh *target, const settings *s, reader *r)
{
    int64_t n64 = 0, m64 = 0;
    fuzz_require(vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &n64) == VEBS_OK, "vertex count");
    fuzz_require(vebs_mesh_get_i64(target, VEBS_MESH_TRIANGLE_COUNT, &m64) == VEBS_OK, "triangle count");
    uint32_t n = (uint32_t)n64;
    for (int32_t key = VEBS_MESH_VERTEX_COUNT; key <= VEBS_MESH_BOUNDARY_EDGE_COUNT; key++) {
        int64_t v = -1;
        fuzz_require(vebs_mesh_get_i64(target, key, &v) == VEBS_OK && v >= 0, "mesh counts");
    }
    double h = 0, diagonal = 0;
    fuzz_require(vebs_mesh_get_f64(target, VEBS_MESH_MEAN_EDGE_LENGTH, &h) == VEBS_OK && h >= 0, "mean edge length");
    fuzz_require(vebs_mesh_get_f64(target, VEBS_MESH_BOUNDING_DIAGONAL, &diagonal) == VEBS_OK && diagonal >= 0,
                 "diagonal");
    size_t n3 = 3 * (size_t)n;
    double *p = malloc((n3 + 3) * sizeof *p), *poses = malloc(3 * (n3 + 3) * sizeof *poses),
           *out = malloc(3 * (n3 + 3) * sizeof *out);
    fuzz_require(p && poses && out, "test buffers");
    fuzz_require(vebs_mesh_copy_positions(target, p, n, 24, VEBS_TYPE_FLOAT64) == VEBS_OK, "positions");

    /* Virtual edges. */
    vebs_vedges *ve = NULL;
    fuzz_require(vebs_vedges_create(NULL, target, &ve) == VEBS_OK, "vedges_create");
    double tau_d = s->tau_d;
    if (tau_d == 0) {
        int32_t status = vebs_vedges_estimate_tau_d_auto(target, &tau_d);
        REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT, VEBS_ERROR_NUMERICAL, VEBS_ERROR_EMPTY);
        if (status != VEBS_OK)
            tau_d = 1;
    }
    int32_t status = vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT, VEBS_ERROR_NON_FINITE);
    double used = 0;
    fuzz_require(vebs_vedges_get_f64(ve, VEBS_VE_TAU_D, &used) == VEBS_OK && used > 0, "tau_d kept valid");
    fuzz_require(status != VEBS_OK || used == tau_d, "tau_d set");
    status = vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, s->tau_f);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
    fuzz_require((status == VEBS_OK) == (s->tau_f > 1), "tau_f must exceed 1");
    REQUIRE_STATUS(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, s->per_vertex), VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
    REQUIRE_STATUS(vebs_vedges_set_i32(ve, VEBS_VE_CROSS_COMPONENTS, s->cross), VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
    status = vebs_vedges_detect(ve);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
    int64_t detected = 0, thinned = 0;
    check_vedges(ve, p, n, used, &detected);
    status = vebs_vedges_thin(ve, s->thin);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT, VEBS_ERROR_NON_FINITE);
    check_vedges(ve, p, n, used, &thinned);
    fuzz_require(thinned <= detected, "thinning never adds edges");

    /* The template: the target scaled per axis. */
    for (size_t i = 0; i < n3; i++)
        poses[i] = p[i] * s->scale[i % 3];
    vebs_mesh *source = NULL;
    vebs_corr *corr = NULL;
    vebs_solver *solver = NULL;
    status = vebs_mesh_with_positions(target, poses, n, 24, VEBS_TYPE_FLOAT64, &source);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_NON_FINITE);
    if (status == VEBS_OK) {
        fuzz_require(vebs_corr_identity(NULL, source, target, &corr) == VEBS_OK, "identity correspondence");
        status = vebs_solver_create(NULL, source, target, corr, &solver);
        REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
    }
    if (solver) {
        REQUIRE_STATUS(vebs_solver_set_vedges(solver, ve), VEBS_OK);
        REQUIRE_STATUS(vebs_solver_set_f64(solver, VEBS_SOLVER_ALPHA, s->alpha), VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
        REQUIRE_STATUS(vebs_solver_set_f64(solver, VEBS_SOLVER_EPS, s->eps), VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
        REQUIRE_STATUS(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, s->mode), VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
        uint32_t pins[3];
        for (int32_t i = 0; i < s->pin_count; i++)
            pins[i] = s->pins[i] % (n + 1); /* n: out of range */
        REQUIRE_STATUS(vebs_solver_set_pins(solver, pins, (uint32_t)s->pin_count), VEBS_OK,
                       VEBS_ERROR_INVALID_ARGUMENT, VEBS_ERROR_OUT_OF_RANGE);
        status = vebs_solver_assemble(solver);
        REQUIRE_STATUS(status, VEBS_OK, VEBS_WARNING_DEGENERATE, VEBS_ERROR_EMPTY, VEBS_ERROR_NOT_POSITIVE_DEFINITE,
                       VEBS_ERROR_INVALID_ARGUMENT);
        double alignment[13];
        fuzz_require(status != VEBS_ERROR_INVALID_ARGUMENT || vebs_solver_copy_alignment(solver, alignment, 13) < 0,
                     "assembly refused only for an alignment that cannot be estimated");
        int32_t assembled = -1;
        fuzz_require(vebs_solver_get_i32(solver, VEBS_SOLVER_ASSEMBLED, &assembled) == VEBS_OK, "assembled query");
        fuzz_require(assembled == (status >= 0), "assembled exactly when assembly succeeded");
        /* Poses: the template rest, and two displacements of it. */
        for (int k = 1; k < 3; k++)
            for (size_t i = 0; i < n3; i++)
                poses[k * n3 + i] = poses[i] + (int8_t)byte(r) / 64.0;
        status = vebs_solver_solve_batch(solver, 3, poses, n, 24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                         24 * (uint64_t)n, 24, VEBS_TYPE_FLOAT64);
        if (assembled)
            REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_NUMERICAL);
        else
            fuzz_require(status == VEBS_ERROR_NOT_ASSEMBLED, "solve before a successful assembly");
        if (status == VEBS_OK) {
            for (size_t i = 0; i < 3 * n3; i++)
                fuzz_require(isfinite(out[i]), "solved positions are finite");
            for (size_t i = 0; i < n3; i++) /* as numbers: a rest coordinate -0 comes back as x0 + 0 = +0 */
                fuzz_require(out[i] == p[i], "the rest pose gives the target rest exactly");
        }
    }

    /* Self-intersections of the target and of a solved pose. */
    vebs_intersector *isect = NULL;
    status = vebs_intersector_create(NULL, target, &isect);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_INVALID_ARGUMENT);
    if (isect) {
        if (solver && vebs_solver_solve_batch(solver, 1, poses + n3, n, 0, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 0, 24,
                                              VEBS_TYPE_FLOAT64) == VEBS_OK)
            REQUIRE_STATUS(vebs_intersector_update(isect, out, n, 24, VEBS_TYPE_FLOAT64), VEBS_OK,
                           VEBS_ERROR_INVALID_ARGUMENT);
        uint64_t count = 0, written = 0;
        fuzz_require(vebs_intersector_count(isect, -1, -1, 0, &count) == VEBS_OK, "pair count");
        uint32_t *pairs = malloc(2 * (count + 1) * sizeof *pairs), *tri = malloc(3 * ((size_t)m64 + 1) * sizeof *tri);
        fuzz_require(pairs && tri, "test buffers");
        fuzz_require(vebs_intersector_copy_pairs(isect, -1, -1, 0, pairs, count, &written) == VEBS_OK && written == count,
                     "copy pairs");
        fuzz_require(vebs_mesh_copy_triangles(target, tri, (uint32_t)m64) == VEBS_OK, "triangles");
        for (uint64_t i = 0; i < count; i++) {
            uint32_t a = pairs[2 * i], b = pairs[2 * i + 1];
            fuzz_require(a < b && b < m64, "pairs are ordered triangle indices");
            fuzz_require(i == 0 || a > pairs[2 * i - 2] || (a == pairs[2 * i - 2] && b > pairs[2 * i - 1]),
                         "pairs sorted and distinct");
            for (int x = 0; x < 3; x++)
                for (int y = 0; y < 3; y++)
                    fuzz_require(tri[3 * a + x] != tri[3 * b + y], "intersecting triangles share no vertex");
        }
        free(pairs), free(tri);
        vebs_intersector_destroy(isect);
    }
    /* Handles go in any order. */
    vebs_mesh_destroy(source);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    vebs_solver_destroy(solver);
    free(p), free(poses), free(out);
}

static void from_text(const uint8_t *data, size_t size)
{
    vebs_mesh *mesh = NULL;
    if (vebs_obj_read_memory(NULL, data, size, &mesh) != VEBS_OK)
        return;
    int64_t n = 0;
    double h = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n);
    vebs_mesh_get_f64(mesh, VEBS_MESH_MEAN_EDGE_LENGTH, &h);
    if (n <= 400) {
        settings s = {0, 2, 0.4 * h, 1, 1e-3, 3, VEBS_VE_MODE_CLOSING_RELATIVE, 1, 1, {0, 0, 0}, {1.1, 0.9, 1.3}};
        reader r = {NULL, 0, 0};
        pipeline(mesh, &s, &r);
    }
    vebs_mesh_destroy(mesh);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size >= 2 && ((data[0] == 'v' && data[1] == ' ') || data[0] == '#')) {
        from_text(data, size);
        return 0;
    }
    reader r = {data, size, 0};
    uint8_t flags = byte(&r);
    uint32_t n = 3 + byte(&r) % 62, m = 1 + byte(&r) % 128;
    settings s;
    static const double lengths[8] = {0, 0.05, 0.5, 1, 3, 20, 1e-9, 1e300};
    s.tau_d = lengths[byte(&r) % 8];
    s.tau_f = 0.5 + byte(&r) / 32.0; /* 0.5 .. 8.5: values <= 1 are refused */
    s.per_vertex = byte(&r) % 66;    /* 1..64 are valid */
    s.thin = lengths[byte(&r) % 8] * ((flags & 2) ? -1 : 1);
    s.alpha = (int8_t)byte(&r) / 16.0;
    s.eps = (flags & 4) ? 0 : (int8_t)byte(&r) / 1024.0;
    s.mode = byte(&r) % 5;
    s.cross = byte(&r) % 3;
    s.pin_count = byte(&r) % 4;
    for (int i = 0; i < 3; i++)
        s.pins[i] = byte(&r);
    for (int i = 0; i < 3; i++)
        s.scale[i] = 0.5 + byte(&r) / 256.0;
    double *p = malloc(3 * (size_t)n * sizeof *p);
    uint32_t *tri = malloc(3 * (size_t)m * sizeof *tri);
    fuzz_require(p && tri, "test buffers");
    for (uint32_t i = 0; i < 3 * n; i++)
        p[i] = coordinate(&r);
    for (uint32_t i = 0; i < 3 * m; i++)
        tri[i] = byte(&r) % ((flags & 1) ? n + 1 : n); /* flag 1: index n is out of range */
    vebs_mesh *mesh = (vebs_mesh *)0x1;
    int32_t status = vebs_mesh_create(NULL, p, n, 24, VEBS_TYPE_FLOAT64, tri, m, 12, &mesh);
    REQUIRE_STATUS(status, VEBS_OK, VEBS_ERROR_NON_FINITE, VEBS_ERROR_OUT_OF_RANGE);
    fuzz_require((status == VEBS_OK) == (mesh != NULL), "a mesh exactly on success");
    if (mesh) {
        pipeline(mesh, &s, &r);
        vebs_mesh_destroy(mesh);
    }
    free(p), free(tri);
    return 0;
}
