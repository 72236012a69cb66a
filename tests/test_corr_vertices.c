/* vebs_corr_from_vertices: a target with the source's vertices and its own triangulation. On a quad
 * grid split along the other diagonals, the pairs are exactly the two source triangles of each quad
 * (brute force over all source triangles: those sharing an interior point with the target triangle);
 * on the ICT head, thin_cheek_a with every quad split the other way and every polygon's corner list
 * started at its next corner transfers close to the original triangulation's results: within 0.01 cm
 * RMS from the template retriangulated like the target (what `vebs transfer` does; 0.0125 cm with
 * virtual edges, each triangulation detecting its own), within 0.025 cm
 * from the template's own triangles paired with the target's; with virtual edges both have no skin /
 * mouth-socket pair on shapes whose source has none. */
#include "common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A quad grid triangulated along the diagonal (0, 2) of every quad, or along (1, 3). */
static vebs_mesh *grid(uint32_t w, uint32_t h, int other)
{
    uint32_t n = (w + 1) * (h + 1), m = 2 * w * h;
    double *p = calloc(3 * (size_t)n, sizeof *p);
    uint32_t *t = malloc(3 * (size_t)m * sizeof *t);
    for (uint32_t y = 0; y <= h; y++)
        for (uint32_t x = 0; x <= w; x++) {
            uint32_t v = y * (w + 1) + x;
            p[3 * v] = x, p[3 * v + 1] = y, p[3 * v + 2] = 0.2 * sin(0.7 * x) * cos(0.5 * y);
        }
    for (uint32_t y = 0, f = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++, f += 2) {
            uint32_t a = y * (w + 1) + x, b = a + 1, c = a + w + 2, d = a + w + 1;
            uint32_t q0[6] = {a, b, c, a, c, d}, q1[6] = {b, c, d, b, d, a};
            memcpy(t + 3 * f, other ? q1 : q0, sizeof q0);
        }
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, n, 24, VEBS_TYPE_FLOAT64, t, m, 12, &mesh));
    free(p), free(t);
    return mesh;
}

static void test_grid_pairs(void **state)
{
    (void)state;
    const uint32_t w = 7, h = 5;
    vebs_mesh *source = grid(w, h, 0), *target = grid(w, h, 1);
    vebs_corr *corr = NULL;
    assert_int_equal(vebs_corr_identity(NULL, source, target, &corr), VEBS_ERROR_MISMATCH);
    CHECK_OK(vebs_corr_from_vertices(NULL, source, target, &corr));
    int64_t count = 0;
    CHECK_OK(vebs_corr_get_i64(corr, VEBS_CORR_PAIR_COUNT, &count));
    /* Each target triangle of quad f overlaps both source triangles of quad f and nothing else. */
    assert_int_equal(count, 4 * w * h);
    uint32_t *pairs = malloc(2 * (size_t)count * sizeof *pairs);
    CHECK_OK(vebs_corr_copy_pairs(corr, pairs, (uint32_t)count));
    for (int64_t i = 0; i < count; i++)
        assert_int_equal(pairs[2 * i] / 2, pairs[2 * i + 1] / 2);
    free(pairs);
    vebs_corr_destroy(corr);
    /* Another vertex count: a clear error. */
    vebs_mesh *small = grid(w - 1, h, 1);
    assert_int_equal(vebs_corr_from_vertices(NULL, source, small, &corr), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "markers"));
    vebs_mesh_destroy(small), vebs_mesh_destroy(source), vebs_mesh_destroy(target);
}

/* thin_cheek_a.obj with every face's corner list started at its next corner (a quad is then split
 * along its other diagonal). */
static char *rotated_copy(const char *path)
{
    char *out = test_tmp_path("thin_cheek_a_rotated.obj");
    FILE *f = fopen(path, "r"), *g = fopen(out, "w");
    assert_non_null(f), assert_non_null(g);
    static char line[1 << 16];
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "f ", 2) != 0) {
            fputs(line, g);
            continue;
        }
        char *tokens[64];
        int count = 0;
        for (char *tok = strtok(line + 2, " \t\r\n"); tok && count < 64; tok = strtok(NULL, " \t\r\n"))
            tokens[count++] = tok;
        fputs("f", g);
        for (int i = 0; i < count; i++)
            fprintf(g, " %s", tokens[(i + 1) % count]);
        fputs("\n", g);
    }
    fclose(f), fclose(g);
    return out;
}

#define SHAPES 4
static const char *const NAMES[SHAPES] = {"jawOpen", "mouthPucker", "mouthFunnel", "mouthSmile_L"};


static void transfer(const vebs_mesh *rest, const vebs_mesh *target, const vebs_corr *corr, const double *shapes,
                     uint32_t n, int with_vedges, double *out)
{
    uint64_t bytes = 24 * (uint64_t)n;
    vebs_solver *solver = NULL;
    vebs_vedges *ve = with_vedges ? test_default_vedges(NULL, target) : NULL;
    CHECK_OK(vebs_solver_create(NULL, rest, target, corr, &solver));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    CHECK_OK(vebs_solver_assemble(solver));
    CHECK_OK(vebs_solver_solve_batch(solver, SHAPES, shapes, n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, n, bytes, 24,
                                     VEBS_TYPE_FLOAT64));
    vebs_solver_destroy(solver);
    vebs_vedges_destroy(ve);
}

static uint64_t skin_mouth_pairs(const vebs_mesh *mesh, const int32_t *parts, const double *p, uint32_t n)
{
    vebs_intersector *isect = NULL;
    uint64_t count = 0;
    CHECK_OK(vebs_intersector_create(NULL, mesh, &isect));
    CHECK_OK(vebs_intersector_set_labels(isect, parts, n));
    CHECK_OK(vebs_intersector_update(isect, p, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_count(isect, 0, 2, 0, &count)); /* skin 0, mouth socket 2 */
    vebs_intersector_destroy(isect);
    return count;
}

static void test_ict_retriangulated(void **state)
{
    (void)state;
    if (test_require_ict() == NULL)
        skip();
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *rest = test_load_obj(path);
    free(path);
    path = test_ict_path("targets/thin_cheek_a.obj");
    vebs_mesh *target = test_load_obj(path);
    char *rotated = rotated_copy(path);
    free(path);
    vebs_mesh *other = test_load_obj(rotated);
    free(rotated);
    int64_t n64 = 0;
    CHECK_OK(vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &n64));
    uint32_t n = (uint32_t)n64;
    double *shapes = test_ict_shapes(NAMES, SHAPES, n);
    char parts_path[4096];
    snprintf(parts_path, sizeof parts_path, "%s/ict-facekit/parts.txt", getenv("VEBS_DATA_DIR"));
    int32_t *parts = malloc(n * sizeof *parts);
    uint32_t labelled = 0;
    CHECK_OK(vebs_labels_read(NULL, parts_path, parts, n, &labelled));
    vebs_corr *same = NULL, *from_vertices = NULL;
    assert_int_equal(vebs_corr_identity(NULL, rest, other, &from_vertices), VEBS_ERROR_MISMATCH);
    CHECK_OK(vebs_corr_identity(NULL, rest, target, &same));
    CHECK_OK(vebs_corr_from_vertices(NULL, rest, other, &from_vertices));
    int64_t pairs = 0, identity = 0, m = 0;
    CHECK_OK(vebs_corr_get_i64(from_vertices, VEBS_CORR_PAIR_COUNT, &pairs));
    CHECK_OK(vebs_corr_get_i64(from_vertices, VEBS_CORR_IDENTITY_PAIR_COUNT, &identity));
    CHECK_OK(vebs_mesh_get_i64(other, VEBS_MESH_TRIANGLE_COUNT, &m));
    print_message("retriangulated thin_cheek_a: %lld pairs on %lld triangles, %lld identity\n", (long long)pairs,
                  (long long)m, (long long)identity);
    size_t size = 3 * (size_t)n * SHAPES;
    /* Two ways: the template's triangles paired with the target's (vebs_corr_from_vertices), and the
     * template retriangulated like the target with the identity (what `vebs transfer` does). */
    double *rp = test_positions(rest, NULL);
    vebs_mesh *rest2 = NULL;
    vebs_corr *retriangulated = NULL;
    CHECK_OK(vebs_mesh_with_positions(other, rp, n, 24, VEBS_TYPE_FLOAT64, &rest2));
    CHECK_OK(vebs_corr_identity(NULL, rest2, other, &retriangulated));
    free(rp);
    double *a = malloc(size * sizeof *a), *b = malloc(size * sizeof *b);
    for (int with_vedges = 0; with_vedges < 2; with_vedges++) {
        transfer(rest, target, same, shapes, n, with_vedges, a);
        for (int way = 0; way < 2; way++) {
            transfer(way ? rest2 : rest, other, way ? retriangulated : from_vertices, shapes, n, with_vedges, b);
            for (int s = 0; s < SHAPES; s++) {
                double sum = 0;
                for (size_t i = 3 * (size_t)n * s; i < 3 * (size_t)n * (s + 1); i++)
                    sum += (a[i] - b[i]) * (a[i] - b[i]);
                double rms = sqrt(sum / n);
                print_message("%s, %s, %s: %.6f cm RMS from the original triangulation's result\n",
                              way ? "template retriangulated" : "vebs_corr_from_vertices",
                              with_vedges ? "virtual edges" : "plain", NAMES[s], rms);
                /* With virtual edges each triangulation has its own detected set (a few edges differ):
                 * 0.0102 cm measured on jawOpen, so 0.0125 there. */
                assert_true(rms <= (way ? (with_vedges ? 0.0125 : 0.01) : 0.025));
                if (with_vedges) {
                    uint64_t source_pairs = skin_mouth_pairs(rest, parts, shapes + 3 * (size_t)n * s, n);
                    uint64_t result_pairs = skin_mouth_pairs(other, parts, b + 3 * (size_t)n * s, n);
                    if (source_pairs == 0)
                        assert_true(result_pairs == 0);
                }
            }
        }
    }
    vebs_corr_destroy(retriangulated);
    vebs_mesh_destroy(rest2);
    free(a), free(b), free(shapes), free(parts);
    vebs_corr_destroy(same), vebs_corr_destroy(from_vertices);
    vebs_mesh_destroy(rest), vebs_mesh_destroy(target), vebs_mesh_destroy(other);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_grid_pairs),
        cmocka_unit_test(test_ict_retriangulated),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
