/* Virtual edges on the real ICT head: where they must appear (mouth socket against cheeks and lips,
 * both eye sockets, nostrils, ears) and where they must not (the flat forehead, cheeks and chin away
 * from the mouth and eyes), before and after thinning, at the issue's thresholds and at the automatic
 * tau_d, whose rule is checked here too. Regions come from the part labels (parts.txt) and positions
 * (centimetres, y up, z forward, x across the symmetry plane x = 0). */
#include "common.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { SKIN = 0, HEAD = 1, MOUTH_SOCKET = 2, EYE_SOCKETS = 3, EYEBALLS = 6, EYE_FILM = 7, EYELASHES = 8 };
#define LEFT_SOCKET_FIRST 13294u
#define LEFT_SOCKET_LAST 13677u
#define RIGHT_SOCKET_FIRST 13678u
#define RIGHT_SOCKET_LAST 14061u

typedef struct {
    vebs_mesh *mesh;
    uint32_t n;
    double *p;
    int32_t *part;
    uint8_t *quiet; /* skin vertices that must never be endpoints */
    uint32_t quiet_count, forehead_count;
} head;

static int in_nostrils(const double *q) { return fabs(q[0]) < 2 && q[1] > 0 && q[1] < 2.5 && q[2] > 9.5; }

static int in_forehead(const double *q) { return q[1] > 6 && q[2] > 4 && fabs(q[0]) < 5; }

static double squared(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return dx * dx + dy * dy + dz * dz;
}

/* The quiet region: front skin (z > 3, |x| < 6: not the ears) outside the nose, farther than 3 cm from
 * every vertex of the mouth socket and of the eyes (sockets, eyeballs, eye film, lashes); plus the
 * forehead. */
static head load_head(void)
{
    head h;
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    h.mesh = test_load_obj(path);
    free(path);
    h.p = test_positions(h.mesh, &h.n);
    const char *data = getenv("VEBS_DATA_DIR");
    char parts[4096];
    snprintf(parts, sizeof parts, "%s/ict-facekit/parts.txt", data);
    h.part = malloc(h.n * sizeof *h.part);
    h.quiet = calloc(h.n, 1);
    assert_true(h.part && h.quiet);
    uint32_t count;
    CHECK_OK(vebs_labels_read(NULL, parts, h.part, h.n, &count));
    assert_int_equal(count, h.n);
    h.quiet_count = h.forehead_count = 0;
    for (uint32_t v = 0; v < h.n; v++) {
        const double *q = h.p + 3 * (size_t)v;
        if (h.part[v] != SKIN)
            continue;
        if (in_forehead(q)) {
            h.quiet[v] = 1, h.forehead_count++;
            continue;
        }
        if (q[2] <= 3 || fabs(q[0]) >= 6 || in_nostrils(q))
            continue;
        int far = 1;
        for (uint32_t w = 0; w < h.n && far; w++) {
            int32_t pw = h.part[w];
            if (pw == MOUTH_SOCKET || pw == EYE_SOCKETS || pw == EYEBALLS || pw == EYE_FILM || pw == EYELASHES)
                far = squared(q, h.p + 3 * (size_t)w) > 9.0;
        }
        if (far)
            h.quiet[v] = 1, h.quiet_count++;
    }
    /* The regions are large enough for "none there" to mean something. */
    assert_true(h.forehead_count > 300);
    assert_true(h.quiet_count > 300);
    return h;
}

static void head_free(head *h)
{
    vebs_mesh_destroy(h->mesh);
    free(h->p), free(h->part), free(h->quiet);
}

static int in_range(uint32_t v, uint32_t first, uint32_t last) { return v >= first && v <= last; }

/* Every protected region has at least `least` edges; no quiet vertex is an endpoint. */
static void check_regions(const head *h, const vebs_vedges *ve, uint32_t least)
{
    int64_t m;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    uint32_t *pairs = malloc(2 * (size_t)m * sizeof *pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    uint32_t cheeks = 0, lips = 0, left_eye = 0, right_eye = 0, nostrils = 0, left_ear = 0, right_ear = 0;
    for (int64_t e = 0; e < m; e++) {
        uint32_t a = pairs[2 * e], b = pairs[2 * e + 1];
        const double *pa = h->p + 3 * (size_t)a, *pb = h->p + 3 * (size_t)b;
        if (h->quiet[a] || h->quiet[b])
            fail_msg("edge %lld (%u, %u) touches the quiet %s at (%.2f %.2f %.2f)", (long long)e, a, b,
                     in_forehead(h->quiet[a] ? pa : pb) ? "forehead" : "cheek/chin skin",
                     (h->quiet[a] ? pa : pb)[0], (h->quiet[a] ? pa : pb)[1], (h->quiet[a] ? pa : pb)[2]);
        int32_t la = h->part[a], lb = h->part[b];
        if ((la == SKIN && lb == MOUTH_SOCKET) || (lb == SKIN && la == MOUTH_SOCKET)) {
            const double *skin = h->part[a] == SKIN ? pa : pb;
            cheeks += fabs(skin[0]) > 2.5;
            lips += fabs(skin[0]) < 1.5;
        }
        left_eye += in_range(a, LEFT_SOCKET_FIRST, LEFT_SOCKET_LAST) ||
                    in_range(b, LEFT_SOCKET_FIRST, LEFT_SOCKET_LAST);
        right_eye += in_range(a, RIGHT_SOCKET_FIRST, RIGHT_SOCKET_LAST) ||
                     in_range(b, RIGHT_SOCKET_FIRST, RIGHT_SOCKET_LAST);
        nostrils += la == SKIN && lb == SKIN && in_nostrils(pa) && in_nostrils(pb);
        left_ear += pa[0] > 6 || pb[0] > 6;
        right_ear += pa[0] < -6 || pb[0] < -6;
    }
    print_message("  %lld edges: mouth socket-cheeks %u, mouth socket-lips %u, eye sockets %u/%u, nostrils %u, "
                  "ears %u/%u\n", (long long)m, cheeks, lips, left_eye, right_eye, nostrils, left_ear, right_ear);
    assert_true(cheeks >= least);
    assert_true(lips >= least);
    assert_true(left_eye >= least);
    assert_true(right_eye >= least);
    assert_true(nostrils >= least);
    assert_true(left_ear >= least);
    assert_true(right_ear >= least);
    free(pairs);
}

static void check_spacing(const head *h, const vebs_vedges *ve, double r)
{
    int64_t m;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    uint32_t *pairs = malloc(2 * (size_t)m * sizeof *pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    for (int64_t e = 0; e < m; e++)
        for (int64_t f = e + 1; f < m; f++)
            if (pairs[2 * e] != pairs[2 * f])
                for (int x = 0; x < 2; x++)
                    for (int y = 0; y < 2; y++)
                        assert_true(squared(h->p + 3 * (size_t)pairs[2 * e + x], h->p + 3 * (size_t)pairs[2 * f + y]) >=
                                    r * r * (1 - 1e-12));
    free(pairs);
}

static void test_regions_at_issue_thresholds(void **state)
{
    (void)state;
    head h = load_head();
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_create(NULL, h.mesh, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 1.5));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, 2.0));
    CHECK_OK(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, 3));
    CHECK_OK(vebs_vedges_detect(ve));
    check_regions(&h, ve, 20);
    /* Thinned to 0.5 cm: far fewer edges, and the spacing holds. */
    int64_t all, thinned;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &all));
    CHECK_OK(vebs_vedges_thin(ve, 0.5));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &thinned));
    assert_true(thinned * 10 < all);
    check_spacing(&h, ve, 0.5);
    /* On the whole head the contact pairs (teeth against gums, gums against the socket wall) have the
     * shortest distances, are anchored first and exclude the socket wall, so thinning leaves no cheek
     * edges; restricted to skin, head, sockets and eyeballs it keeps every region. */
    const uint32_t ranges[] = {0, RIGHT_SOCKET_LAST, 21451, 24590};
    CHECK_OK(vebs_vedges_set_ranges(ve, ranges, 2));
    CHECK_OK(vebs_vedges_detect(ve));
    check_regions(&h, ve, 20);
    CHECK_OK(vebs_vedges_thin(ve, 0.5));
    check_regions(&h, ve, 1);
    check_spacing(&h, ve, 0.5);
    int64_t m;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    uint32_t *pairs = malloc(2 * (size_t)m * sizeof *pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    for (int64_t e = 0; e < 2 * m; e++)
        assert_true(pairs[e] <= RIGHT_SOCKET_LAST || in_range(pairs[e], 21451, 24590));
    free(pairs);
    vebs_vedges_destroy(ve);
    head_free(&h);
}

/* The automatic rule, tau_d = max(D / 32, 4 h), from the mesh's own queries; on the ICT head it lands
 * near the 1.5 cm the paper's workflow gives, scales with the units, and protects the same regions. */
static void test_auto_tau_d(void **state)
{
    (void)state;
    head h = load_head();
    double tau_d, diagonal, mean_edge;
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(h.mesh, &tau_d));
    CHECK_OK(vebs_mesh_get_f64(h.mesh, VEBS_MESH_BOUNDING_DIAGONAL, &diagonal));
    CHECK_OK(vebs_mesh_get_f64(h.mesh, VEBS_MESH_MEAN_EDGE_LENGTH, &mean_edge));
    assert_true(tau_d == fmax(diagonal / 32, 4 * mean_edge));
    print_message("  auto tau_d %.4f cm (diagonal %.3f cm / 32, mean edge %.4f cm x 4)\n", tau_d, diagonal, mean_edge);
    assert_true(fabs(tau_d - 1.5) < 0.1);
    /* The same head in millimetres: ten times the estimate. */
    double *mm = malloc(3 * (size_t)h.n * sizeof *mm);
    for (size_t i = 0; i < 3 * (size_t)h.n; i++)
        mm[i] = 10 * h.p[i];
    vebs_mesh *scaled;
    CHECK_OK(vebs_mesh_with_positions(h.mesh, mm, h.n, 24, VEBS_TYPE_FLOAT64, &scaled));
    double tau_d_mm;
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(scaled, &tau_d_mm));
    assert_true(fabs(tau_d_mm - 10 * tau_d) <= 1e-12 * tau_d_mm);
    vebs_mesh_destroy(scaled);
    free(mm);
    /* Detection at the estimate protects the regions. */
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_create(NULL, h.mesh, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    check_regions(&h, ve, 20);
    vebs_vedges_destroy(ve);
    /* The picked-pair estimate: a cheek vertex and the nearest mouth-socket vertex. */
    uint32_t cheek = UINT32_MAX, socket = UINT32_MAX;
    double best = INFINITY;
    for (uint32_t v = 0; v < h.n && cheek == UINT32_MAX; v++)
        if (h.part[v] == SKIN && fabs(h.p[3 * (size_t)v] - 3.5) < 0.3 && fabs(h.p[3 * (size_t)v + 1] + 3) < 0.5 &&
            h.p[3 * (size_t)v + 2] > 6)
            cheek = v;
    assert_true(cheek != UINT32_MAX);
    for (uint32_t w = 0; w < h.n; w++)
        if (h.part[w] == MOUTH_SOCKET && squared(h.p + 3 * (size_t)cheek, h.p + 3 * (size_t)w) < best)
            best = squared(h.p + 3 * (size_t)cheek, h.p + 3 * (size_t)w), socket = w;
    double picked;
    CHECK_OK(vebs_vedges_estimate_tau_d(h.mesh, cheek, socket, &picked));
    assert_true(fabs(picked - 1.25 * sqrt(best)) <= 1e-12 * picked);
    head_free(&h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_regions_at_issue_thresholds),
        cmocka_unit_test(test_auto_tau_d),
    };
    if (test_ict_program_skipped())
        return TEST_SKIPPED;
    return cmocka_run_group_tests(tests, NULL, NULL);
}
