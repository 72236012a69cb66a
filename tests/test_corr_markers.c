/* Marker correspondence (Sumner and Popovic 2004, section 5) and its parts, against independent
 * references: closest points against sampling and brute force; the fit against a dense least-squares
 * solve of the energy written out from its definition; pairs and per-vertex points against brute-force
 * searches; the known answer of a mesh re-indexed and re-split (fit = rest, points = the permutation,
 * transfer = identity transfer); the marker reader, options, errors, threads, cancellation and
 * allocation failures; and the ICT face onto its remeshed target. */
#include "common.h"

#include "geometry/bvh.h"
#include "geometry/closest_point.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

/* ---- Small meshes ------------------------------------------------------------------------------- */

typedef struct {
    uint32_t n, m;
    double *p;
    uint32_t *t;
} soup;

static void soup_free(soup *s)
{
    free(s->p);
    free(s->t);
    s->p = NULL;
    s->t = NULL;
}

static vebs_mesh *soup_mesh(const soup *s)
{
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, s->p, s->n, 24, VEBS_TYPE_FLOAT64, s->t, s->m, 12, &mesh));
    return mesh;
}

/* The surface of a box on the lattice xs[0..k] x ys[0..k] x zs[0..k], made of planar quads (outward
 * normals); every quad is split along its diagonal 0-2 (split 0) or 1-3 (split 1). quad_of (NULL or
 * 2 * 6k^2 entries) receives the quad of every triangle. */
static soup box(uint32_t k, const double *coordinates, int split, uint32_t *quad_of)
{
    soup s = {0, 0, NULL, NULL};
    uint32_t side = k + 1;
    uint32_t *id = malloc((size_t)side * side * side * sizeof *id);
    s.p = malloc(3 * (size_t)side * side * side * sizeof *s.p);
    s.t = malloc(6 * 6 * (size_t)k * k * sizeof *s.t);
    for (uint32_t i = 0; i < side; i++)
        for (uint32_t j = 0; j < side; j++)
            for (uint32_t l = 0; l < side; l++) {
                uint32_t at = (i * side + j) * side + l;
                id[at] = UINT32_MAX;
                if (i == 0 || j == 0 || l == 0 || i == k || j == k || l == k) {
                    id[at] = s.n;
                    s.p[3 * s.n] = coordinates[i];
                    s.p[3 * s.n + 1] = coordinates[side + j];
                    s.p[3 * s.n + 2] = coordinates[2 * side + l];
                    s.n++;
                }
            }
    uint32_t quads = 0;
    for (int a = 0; a < 3; a++)
        for (int far = 0; far < 2; far++)
            for (uint32_t u = 0; u < k; u++)
                for (uint32_t w = 0; w < k; w++) {
                    /* Corners in the (b, c) plane of axes b = a + 1, c = a + 2: (u, w), (u+1, w), (u+1, w+1),
                     * (u, w+1), whose normal e_b x e_c = e_a points out of the far face. */
                    uint32_t corner[4], uv[4][2] = {{u, w}, {u + 1, w}, {u + 1, w + 1}, {u, w + 1}};
                    for (int c = 0; c < 4; c++) {
                        uint32_t lattice[3];
                        lattice[a] = far ? k : 0;
                        lattice[(a + 1) % 3] = uv[c][0];
                        lattice[(a + 2) % 3] = uv[c][1];
                        corner[c] = id[(lattice[0] * side + lattice[1]) * side + lattice[2]];
                    }
                    if (!far) {
                        uint32_t swap = corner[1];
                        corner[1] = corner[3], corner[3] = swap;
                    }
                    uint32_t *t = s.t + 3 * (size_t)s.m;
                    if (split == 0) {
                        t[0] = corner[0], t[1] = corner[1], t[2] = corner[2];
                        t[3] = corner[0], t[4] = corner[2], t[5] = corner[3];
                    } else {
                        t[0] = corner[0], t[1] = corner[1], t[2] = corner[3];
                        t[3] = corner[1], t[4] = corner[2], t[5] = corner[3];
                    }
                    if (quad_of)
                        quad_of[s.m] = quad_of[s.m + 1] = quads;
                    s.m += 2;
                    quads++;
                }
    free(id);
    return s;
}

/* The lattice of the box tests: uneven spacing, so no two quads are congruent. */
static const double BOX_LATTICE[15] = {0.0, 1.0, 2.1, 3.3, 4.6, 0.0, 1.1, 2.3, 3.4, 4.4, 0.0, 0.9, 2.0, 3.2, 4.2};
#define BOX_K 4

/* A random permutation (Fisher-Yates). */
static uint32_t *permutation(uint32_t n, uint64_t *rng)
{
    uint32_t *p = malloc(n * sizeof *p);
    for (uint32_t i = 0; i < n; i++)
        p[i] = i;
    for (uint32_t i = n; i > 1; i--) {
        uint32_t j = (uint32_t)(test_rand_u64(rng) % i), t = p[i - 1];
        p[i - 1] = p[j], p[j] = t;
    }
    return p;
}

/* The same surface re-indexed: vertex v becomes vertex perm[v], triangle t becomes triangle tperm[t],
 * and each triangle's corners are rotated by a random amount (the same triangle, listed differently). */
static soup reindex(const soup *s, const uint32_t *perm, const uint32_t *tperm, uint64_t *rng)
{
    soup r = {s->n, s->m, malloc(3 * (size_t)s->n * sizeof(double)), malloc(3 * (size_t)s->m * sizeof(uint32_t))};
    for (uint32_t v = 0; v < s->n; v++)
        memcpy(r.p + 3 * (size_t)perm[v], s->p + 3 * (size_t)v, 3 * sizeof(double));
    for (uint32_t t = 0; t < s->m; t++) {
        uint32_t rot = (uint32_t)(test_rand_u64(rng) % 3);
        for (int k = 0; k < 3; k++)
            r.t[3 * (size_t)tperm[t] + k] = perm[s->t[3 * (size_t)t + (k + rot) % 3]];
    }
    return r;
}

/* A w x h grid of quads on [x0, x1] x [y0, y1] lifted by z(x, y), split along 0-2. */
static soup height_grid(uint32_t w, uint32_t h, double x0, double x1, double y0, double y1,
                        double (*z)(double, double))
{
    soup s = {(w + 1) * (h + 1), 2 * w * h, NULL, NULL};
    s.p = malloc(3 * (size_t)s.n * sizeof *s.p);
    s.t = malloc(3 * (size_t)s.m * sizeof *s.t);
    for (uint32_t j = 0; j <= h; j++)
        for (uint32_t i = 0; i <= w; i++) {
            double x = x0 + (x1 - x0) * i / w, y = y0 + (y1 - y0) * j / h;
            uint32_t v = j * (w + 1) + i;
            s.p[3 * v] = x, s.p[3 * v + 1] = y, s.p[3 * v + 2] = z(x, y);
        }
    for (uint32_t j = 0, f = 0; j < h; j++)
        for (uint32_t i = 0; i < w; i++, f += 2) {
            uint32_t a = j * (w + 1) + i, b = a + 1, c = a + w + 2, d = a + w + 1;
            uint32_t *t = s.t + 3 * (size_t)f;
            t[0] = a, t[1] = b, t[2] = c, t[3] = a, t[4] = c, t[5] = d;
        }
    return s;
}

static double bent(double x, double y) { return 0.3 * x * x + 0.05 * x * y; }
static double bent_target(double x, double y) { return 0.05 + 0.25 * x * x + 0.1 * y - 0.03 * y * y; }

/* ---- Small vector helpers ------------------------------------------------------------------------ */

static double dist3(const double *a, const double *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

static void cross_normal(const double *p, const uint32_t *t, double *n)
{
    const double *a = p + 3 * (size_t)t[0], *b = p + 3 * (size_t)t[1], *c = p + 3 * (size_t)t[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    n[0] = u[1] * w[2] - u[2] * w[1], n[1] = u[2] * w[0] - u[0] * w[2], n[2] = u[0] * w[1] - u[1] * w[0];
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* Area-weighted vertex normals: sums of the incident triangles' cross products. */
static double *vertex_normals(const double *p, uint32_t n, const uint32_t *t, uint32_t m)
{
    double *normals = calloc(3 * (size_t)n, sizeof *normals);
    for (uint32_t f = 0; f < m; f++) {
        double c[3];
        cross_normal(p, t + 3 * (size_t)f, c);
        for (int k = 0; k < 3; k++)
            for (int x = 0; x < 3; x++)
                normals[3 * (size_t)t[3 * (size_t)f + k] + x] += c[x];
    }
    return normals;
}

/* The closest point of q on triangles [0, m) among those with n_t . direction > 0 (NULL: all), by brute
 * force over vebs__closest_on_triangle (verified against sampling below); ties: lowest triangle. */
static int brute_closest(const double *p, const uint32_t *t, uint32_t m, const double *q, const double *direction,
                         double max_distance, vebs__surface_point *out)
{
    double best = max_distance * max_distance;
    int found = 0;
    for (uint32_t f = 0; f < m; f++) {
        const uint32_t *tri = t + 3 * (size_t)f;
        if (direction) {
            double n[3];
            cross_normal(p, tri, n);
            if (!(dot3(n, direction) > 0))
                continue;
        }
        double w[3], x[3];
        double d2 = vebs__closest_on_triangle(p + 3 * (size_t)tri[0], p + 3 * (size_t)tri[1], p + 3 * (size_t)tri[2],
                                              q, w, x);
        if (d2 < best || (!found && d2 <= best)) {
            best = d2, found = 1;
            out->triangle = f;
            memcpy(out->weights, w, sizeof w);
            memcpy(out->point, x, sizeof x);
        }
    }
    if (found)
        out->distance = sqrt(best);
    return found;
}

/* ---- Closest points -------------------------------------------------------------------------------- */

/* vebs__closest_on_triangle against a dense barycentric sampling: the answer lies on the triangle
 * (weights >= 0 summing to 1, point = their combination), no sample is closer, and the nearest sample
 * is within the sampling step of it. Random, sliver and degenerate triangles. */
static void test_point_triangle_against_sampling(void **state)
{
    (void)state;
    uint64_t rng = 11;
    const int steps = 120;
    for (int trial = 0; trial < 300; trial++) {
        double v[9], q[3];
        for (int i = 0; i < 9; i++)
            v[i] = 2 * test_rand_uniform(&rng) - 1;
        if (trial % 10 == 1) /* a sliver */
            for (int c = 0; c < 3; c++)
                v[6 + c] = 0.5 * (v[c] + v[3 + c]) + 1e-9 * v[6 + c];
        if (trial % 10 == 2) /* a segment: c on the line ab */
            for (int c = 0; c < 3; c++)
                v[6 + c] = v[c] + 2.0 * (v[3 + c] - v[c]);
        if (trial % 10 == 3) /* a point */
            for (int c = 0; c < 3; c++)
                v[3 + c] = v[6 + c] = v[c];
        for (int c = 0; c < 3; c++)
            q[c] = 3 * test_rand_uniform(&rng) - 1.5;
        double w[3], x[3];
        double d2 = vebs__closest_on_triangle(v, v + 3, v + 6, q, w, x);
        assert_true(w[0] >= 0 && w[1] >= 0 && w[2] >= 0);
        assert_true(fabs(w[0] + w[1] + w[2] - 1) < 1e-12);
        for (int c = 0; c < 3; c++)
            assert_true(fabs(x[c] - (w[0] * v[c] + w[1] * v[3 + c] + w[2] * v[6 + c])) < 1e-12);
        assert_true(fabs(d2 - (dist3(q, x) * dist3(q, x))) < 1e-12);
        double nearest = INFINITY, edge = 0;
        for (int c = 0; c < 3; c++)
            edge = fmax(edge, dist3(v + 3 * c, v + 3 * ((c + 1) % 3)));
        for (int i = 0; i <= steps; i++)
            for (int j = 0; i + j <= steps; j++) {
                double a = (double)i / steps, b = (double)j / steps, s[3];
                for (int c = 0; c < 3; c++)
                    s[c] = (1 - a - b) * v[c] + a * v[3 + c] + b * v[6 + c];
                double d = dist3(q, s);
                assert_true(d >= sqrt(d2) - 1e-12);
                nearest = fmin(nearest, d);
            }
        assert_true(nearest - sqrt(d2) <= edge / steps + 1e-12);
    }
}

/* The tree query against brute force over all triangles: with and without a direction, with and without
 * a distance limit, on a random soup with some degenerate triangles. Distances agree exactly (the same
 * arithmetic on the same triangle) and so do triangles (ties: lowest index). */
static void test_closest_point_against_brute_force(void **state)
{
    (void)state;
    vebs_context *ctx;
    CHECK_OK(vebs_context_create(&ctx));
    uint64_t rng = 5;
    soup s = {600, 500, malloc(600 * 3 * sizeof(double)), malloc(500 * 3 * sizeof(uint32_t))};
    for (uint32_t i = 0; i < 3 * s.n; i++)
        s.p[i] = test_rand_uniform(&rng);
    for (uint32_t f = 0; f < s.m; f++) {
        /* Small triangles near a random centre, plus repeated corners now and then. */
        for (int k = 0; k < 3; k++)
            s.t[3 * f + k] = (uint32_t)(test_rand_u64(&rng) % s.n);
        if (f % 50 == 7)
            s.t[3 * f + 2] = s.t[3 * f];
    }
    vebs__bvh tree;
    CHECK_OK(vebs__bvh_build(ctx, s.t, s.m, s.p, &tree));
    for (int trial = 0; trial < 2000; trial++) {
        double q[3], dir[3];
        for (int c = 0; c < 3; c++)
            q[c] = 1.6 * test_rand_uniform(&rng) - 0.3, dir[c] = 2 * test_rand_uniform(&rng) - 1;
        const double *direction = trial % 2 ? dir : NULL;
        double limit = trial % 3 == 0 ? 0.05 + 0.1 * test_rand_uniform(&rng) : INFINITY;
        vebs__surface_point a, b;
        int fa = vebs__closest_point(&tree, s.p, q, direction, limit, &a);
        int fb = brute_closest(s.p, s.t, s.m, q, direction, limit, &b);
        assert_int_equal(fa, fb);
        if (!fa)
            continue;
        assert_true(a.distance == b.distance);
        assert_int_equal(a.triangle, b.triangle);
        for (int c = 0; c < 3; c++)
            assert_true(a.weights[c] == b.weights[c] && a.point[c] == b.point[c]);
    }
    vebs__bvh_free(ctx, &tree);
    soup_free(&s);
    vebs_context_destroy(ctx);
}

/* ---- Marker files and options ---------------------------------------------------------------------- */

static char *write_text(const char *name, const char *text)
{
    char *path = test_tmp_path(name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static void expect_parse_error(const char *text, const char *line)
{
    char *path = write_text("bad_markers.txt", text);
    uint32_t pairs[8], count = 99;
    assert_int_equal(vebs_markers_read(NULL, path, pairs, 4, &count), VEBS_ERROR_PARSE);
    assert_int_equal(count, 0);
    assert_non_null(strstr(vebs_last_error_message(), line));
    free(path);
}

static void test_markers_read(void **state)
{
    (void)state;
    char *path = write_text("markers.txt", "# template_vertex target_vertex\r\n"
                                           "1225 773\r\n"
                                           "\n"
                                           "   7\t9   # trailing comment\n"
                                           "0 0#tight comment\n"
                                           "2147483646 5");
    uint32_t count = 0, pairs[8] = {0};
    CHECK_OK(vebs_markers_read(NULL, path, NULL, 0, &count));
    assert_int_equal(count, 4);
    CHECK_OK(vebs_markers_read(NULL, path, pairs, 4, &count));
    const uint32_t expected[8] = {1225, 773, 7, 9, 0, 0, 2147483646u, 5};
    assert_memory_equal(pairs, expected, sizeof expected);
    assert_int_equal(vebs_markers_read(NULL, path, pairs, 3, &count), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_non_null(strstr(vebs_last_error_message(), "line 6"));
    assert_int_equal(vebs_markers_read(NULL, path, pairs, 4, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    free(path);
    expect_parse_error("1 2\n3\n", "line 2");
    expect_parse_error("1 2 3\n", "line 1");
    expect_parse_error("# x\n-1 2\n", "line 2");
    expect_parse_error("1 2\n\n1 2x\n", "line 3");
    expect_parse_error("a b\n", "line 1");
    expect_parse_error("2147483648 1\n", "line 1");
    char *missing = test_tmp_path("no_such_markers.txt");
    assert_int_equal(vebs_markers_read(NULL, missing, pairs, 4, &count), VEBS_ERROR_IO);
    free(missing);
}

static void test_options(void **state)
{
    (void)state;
    vebs_corr_options *o = NULL;
    CHECK_OK(vebs_corr_options_create(NULL, &o));
    double v;
    CHECK_OK(vebs_corr_options_get_f64(o, VEBS_CORR_OPTION_W_SMOOTH, &v));
    assert_true(v == 1.0);
    CHECK_OK(vebs_corr_options_get_f64(o, VEBS_CORR_OPTION_W_IDENTITY, &v));
    assert_true(v == 0.001);
    CHECK_OK(vebs_corr_options_get_f64(o, VEBS_CORR_OPTION_CUTOFF, &v));
    assert_true(v == 0);
    CHECK_OK(vebs_corr_options_get_f64(o, VEBS_CORR_OPTION_CENTROID_THRESHOLD, &v));
    assert_true(v == 0);
    double schedule[64];
    uint32_t count = 0;
    CHECK_OK(vebs_corr_options_copy_schedule(o, NULL, 0, &count));
    assert_int_equal(count, 4);
    CHECK_OK(vebs_corr_options_copy_schedule(o, schedule, 64, &count));
    assert_true(schedule[0] == 1 && schedule[1] == 50 && schedule[2] == 500 && schedule[3] == 5000);
    assert_int_equal(vebs_corr_options_copy_schedule(o, schedule, 3, &count), VEBS_ERROR_BUFFER_TOO_SMALL);
    const double mine[3] = {2, 20, 200};
    CHECK_OK(vebs_corr_options_set_schedule(o, mine, 3));
    CHECK_OK(vebs_corr_options_copy_schedule(o, schedule, 64, &count));
    assert_int_equal(count, 3);
    assert_memory_equal(schedule, mine, sizeof mine);
    CHECK_OK(vebs_corr_options_set_schedule(o, NULL, 0));
    CHECK_OK(vebs_corr_options_copy_schedule(o, NULL, 0, &count));
    assert_int_equal(count, 0);
    const double bad[2] = {1, 0}, nan_weight[1] = {NAN};
    assert_int_equal(vebs_corr_options_set_schedule(o, bad, 2), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "weight 1"));
    assert_int_equal(vebs_corr_options_set_schedule(o, nan_weight, 1), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_corr_options_set_schedule(o, schedule, 65), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_corr_options_copy_schedule(o, NULL, 0, &count));
    assert_int_equal(count, 0); /* failed calls changed nothing */
    CHECK_OK(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_CUTOFF, 0.5));
    CHECK_OK(vebs_corr_options_get_f64(o, VEBS_CORR_OPTION_CUTOFF, &v));
    assert_true(v == 0.5);
    assert_int_equal(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_W_SMOOTH, 0), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_CUTOFF, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_W_IDENTITY, INFINITY), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_corr_options_set_f64(o, 99, 1), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_corr_options_get_f64(o, 99, &v), VEBS_ERROR_UNKNOWN_KEY);
    double lo, hi;
    CHECK_OK(vebs_corr_options_bounds_f64(VEBS_CORR_OPTION_W_SMOOTH, &lo, &hi));
    assert_true(lo > 0 && hi >= 1e12);
    CHECK_OK(vebs_corr_options_bounds_f64(VEBS_CORR_OPTION_CENTROID_THRESHOLD, &lo, &hi));
    assert_true(lo == 0);
    assert_int_equal(vebs_corr_options_bounds_f64(0, &lo, &hi), VEBS_ERROR_UNKNOWN_KEY);
    vebs_corr_options_destroy(o);
    vebs_corr_options_destroy(NULL);
}

/* ---- A dense reference of the fit --------------------------------------------------------------- */

/* The fit's energy written out from its definition and solved densely: the residuals of E_S, E_I and
 * E_C for one coordinate are evaluated from positions (T_t = [u2-u1, u3-u1, u4-u1] V_t^-1 with the rest
 * frame's fourth vertex v4 = v1 + c / sqrt(|c|)), the Jacobian is read off by evaluating them at unit
 * vectors (they are affine in the unknowns), and the normal equations are solved by Cholesky. */
typedef struct {
    const soup *source, *target;
    const uint32_t *markers;
    uint32_t marker_count;
    double w_s, w_i, w_c, h;
    int32_t *unknown;      /* per vertex: unknown index or -1 (marker) */
    double *fixed;         /* per vertex: marker target position */
    double *q;             /* V^-1 per triangle, row-major */
    uint32_t pair_count;
    uint32_t *adjacent;    /* triangle pairs sharing an edge */
    double *closest;       /* per vertex: c_v, or NAN when not valid */
    uint32_t unknowns, rows;
} reference;

static void invert3(const double *m, double *inv)
{
    double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                 m[2] * (m[3] * m[7] - m[4] * m[6]);
    inv[0] = (m[4] * m[8] - m[5] * m[7]) / det, inv[1] = (m[2] * m[7] - m[1] * m[8]) / det;
    inv[2] = (m[1] * m[5] - m[2] * m[4]) / det, inv[3] = (m[5] * m[6] - m[3] * m[8]) / det;
    inv[4] = (m[0] * m[8] - m[2] * m[6]) / det, inv[5] = (m[2] * m[3] - m[0] * m[5]) / det;
    inv[6] = (m[3] * m[7] - m[4] * m[6]) / det, inv[7] = (m[1] * m[6] - m[0] * m[7]) / det;
    inv[8] = (m[0] * m[4] - m[1] * m[3]) / det;
}

static void reference_setup(reference *r)
{
    const soup *s = r->source;
    r->unknown = malloc(s->n * sizeof *r->unknown);
    r->fixed = calloc(3 * (size_t)s->n, sizeof *r->fixed);
    for (uint32_t v = 0; v < s->n; v++)
        r->unknown[v] = 0;
    for (uint32_t i = 0; i < r->marker_count; i++) {
        r->unknown[r->markers[2 * i]] = -1;
        memcpy(r->fixed + 3 * (size_t)r->markers[2 * i], r->target->p + 3 * (size_t)r->markers[2 * i + 1],
               3 * sizeof(double));
    }
    r->unknowns = 0;
    for (uint32_t v = 0; v < s->n; v++)
        if (r->unknown[v] == 0)
            r->unknown[v] = (int32_t)r->unknowns++;
    r->unknowns += s->m; /* the fourth vertices follow */
    r->q = malloc(9 * (size_t)s->m * sizeof *r->q);
    for (uint32_t t = 0; t < s->m; t++) {
        const double *a = s->p + 3 * (size_t)s->t[3 * t], *b = s->p + 3 * (size_t)s->t[3 * t + 1],
                     *c = s->p + 3 * (size_t)s->t[3 * t + 2];
        double n[3], frame[9];
        cross_normal(s->p, s->t + 3 * (size_t)t, n);
        double scale = 1 / sqrt(sqrt(dot3(n, n)));
        for (int x = 0; x < 3; x++)
            frame[3 * x] = b[x] - a[x], frame[3 * x + 1] = c[x] - a[x], frame[3 * x + 2] = n[x] * scale;
        invert3(frame, r->q + 9 * (size_t)t);
    }
    r->adjacent = malloc(2 * 3 * (size_t)s->m * sizeof *r->adjacent);
    r->pair_count = 0;
    for (uint32_t a = 0; a < s->m; a++)
        for (uint32_t b = a + 1; b < s->m; b++) {
            int shared = 0;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    shared += s->t[3 * a + i] == s->t[3 * b + j];
            if (shared == 2)
                r->adjacent[2 * r->pair_count] = a, r->adjacent[2 * r->pair_count + 1] = b, r->pair_count++;
        }
    /* h: the mean length of the distinct edges. */
    double sum = 0;
    uint32_t edges = 0;
    for (uint32_t t = 0; t < s->m; t++)
        for (int k = 0; k < 3; k++) {
            uint32_t u = s->t[3 * t + k], w = s->t[3 * t + (k + 1) % 3];
            int first = 1;
            for (uint32_t e = 0; e < s->m && first; e++)
                for (int j = 0; j < 3 && first; j++) {
                    uint32_t x = s->t[3 * e + j], y = s->t[3 * e + (j + 1) % 3];
                    if (((x == u && y == w) || (x == w && y == u)) && (e < t || (e == t && j < k)))
                        first = 0;
                }
            if (first)
                sum += dist3(s->p + 3 * (size_t)u, s->p + 3 * (size_t)w), edges++;
        }
    r->h = sum / edges;
    r->closest = malloc(3 * (size_t)s->n * sizeof *r->closest);
    for (uint32_t i = 0; i < 3 * s->n; i++)
        r->closest[i] = NAN;
}

/* Row x of T_t from per-vertex coordinates u and fourth-vertex coordinates f. */
static void t_row(const reference *r, uint32_t t, const double *u, const double *f, double *row)
{
    const uint32_t *tri = r->source->t + 3 * (size_t)t;
    double d[3] = {u[tri[1]] - u[tri[0]], u[tri[2]] - u[tri[0]], f[t] - u[tri[0]]};
    const double *q = r->q + 9 * (size_t)t;
    for (int c = 0; c < 3; c++)
        row[c] = d[0] * q[c] + d[1] * q[3 + c] + d[2] * q[6 + c];
}

/* All residuals of coordinate x at unknowns z; returns their count. */
static uint32_t residuals(const reference *r, int x, const double *z, double *out)
{
    const soup *s = r->source;
    double *u = malloc(s->n * sizeof *u), *f = malloc(s->m * sizeof *f);
    for (uint32_t v = 0; v < s->n; v++)
        u[v] = r->unknown[v] < 0 ? r->fixed[3 * (size_t)v + x] : z[r->unknown[v]];
    uint32_t vertex_unknowns = r->unknowns - s->m, k = 0;
    for (uint32_t t = 0; t < s->m; t++)
        f[t] = z[vertex_unknowns + t];
    for (uint32_t t = 0; t < s->m; t++) {
        double row[3];
        t_row(r, t, u, f, row);
        for (int c = 0; c < 3; c++)
            out[k++] = sqrt(r->w_i) * (row[c] - (c == x ? 1 : 0));
    }
    for (uint32_t i = 0; i < r->pair_count; i++) {
        double ra[3], rb[3];
        t_row(r, r->adjacent[2 * i], u, f, ra);
        t_row(r, r->adjacent[2 * i + 1], u, f, rb);
        for (int c = 0; c < 3; c++)
            out[k++] = sqrt(r->w_s) * (ra[c] - rb[c]);
    }
    for (uint32_t v = 0; v < s->n; v++)
        if (r->w_c > 0 && r->unknown[v] >= 0 && !isnan(r->closest[3 * (size_t)v]))
            out[k++] = sqrt(r->w_c) / r->h * (u[v] - r->closest[3 * (size_t)v + x]);
    free(u), free(f);
    return k;
}

/* min ||J z + r0||^2 by the normal equations and a dense Cholesky factorization. */
static void reference_solve(const reference *r, int x, double *z)
{
    uint32_t n = r->unknowns, rows_max = 3 * r->source->m + 3 * r->pair_count + r->source->n;
    double *zero = calloc(n, sizeof *zero), *r0 = malloc(rows_max * sizeof *r0), *col = malloc(rows_max * sizeof *col);
    double *jac = malloc((size_t)rows_max * n * sizeof *jac);
    uint32_t rows = residuals(r, x, zero, r0);
    for (uint32_t j = 0; j < n; j++) {
        zero[j] = 1;
        residuals(r, x, zero, col);
        zero[j] = 0;
        for (uint32_t i = 0; i < rows; i++)
            jac[(size_t)i * n + j] = col[i] - r0[i];
    }
    double *a = calloc((size_t)n * n, sizeof *a), *b = calloc(n, sizeof *b);
    for (uint32_t i = 0; i < rows; i++)
        for (uint32_t p = 0; p < n; p++) {
            double jp = jac[(size_t)i * n + p];
            if (jp == 0)
                continue;
            b[p] -= jp * r0[i];
            for (uint32_t q = 0; q < n; q++)
                a[(size_t)p * n + q] += jp * jac[(size_t)i * n + q];
        }
    for (uint32_t j = 0; j < n; j++) { /* A = L L^T in place (lower) */
        for (uint32_t k = 0; k < j; k++)
            a[(size_t)j * n + j] -= a[(size_t)j * n + k] * a[(size_t)j * n + k];
        assert_true(a[(size_t)j * n + j] > 0);
        a[(size_t)j * n + j] = sqrt(a[(size_t)j * n + j]);
        for (uint32_t i = j + 1; i < n; i++) {
            for (uint32_t k = 0; k < j; k++)
                a[(size_t)i * n + j] -= a[(size_t)i * n + k] * a[(size_t)j * n + k];
            a[(size_t)i * n + j] /= a[(size_t)j * n + j];
        }
    }
    for (uint32_t i = 0; i < n; i++) { /* L y = b, L^T z = y */
        for (uint32_t k = 0; k < i; k++)
            b[i] -= a[(size_t)i * n + k] * b[k];
        b[i] /= a[(size_t)i * n + i];
    }
    for (uint32_t i = n; i-- > 0;) {
        for (uint32_t k = i + 1; k < n; k++)
            b[i] -= a[(size_t)k * n + i] * b[k];
        b[i] /= a[(size_t)i * n + i];
    }
    memcpy(z, b, n * sizeof *z);
    free(zero), free(r0), free(col), free(jac), free(a), free(b);
}

/* The whole fit: a solve without E_C, then one per weight, closest valid points (brute force, vertex
 * normals of the current positions) taken before each. Returns the fitted positions (malloc'd). */
static double *reference_fit(reference *r, const double *schedule, uint32_t steps)
{
    const soup *s = r->source;
    double *x = malloc(3 * (size_t)s->n * sizeof *x), *z = malloc(r->unknowns * sizeof *z);
    memcpy(x, s->p, 3 * (size_t)s->n * sizeof *x);
    for (uint32_t k = 0; k <= steps; k++) {
        r->w_c = k == 0 ? 0 : schedule[k - 1];
        if (k > 0) {
            double *normals = vertex_normals(x, s->n, s->t, s->m);
            for (uint32_t v = 0; v < s->n; v++) {
                vebs__surface_point hit;
                if (brute_closest(r->target->p, r->target->t, r->target->m, x + 3 * (size_t)v, normals + 3 * (size_t)v,
                                  INFINITY, &hit))
                    memcpy(r->closest + 3 * (size_t)v, hit.point, sizeof hit.point);
                else
                    r->closest[3 * (size_t)v] = NAN;
            }
            free(normals);
        }
        for (int c = 0; c < 3; c++) {
            reference_solve(r, c, z);
            for (uint32_t v = 0; v < s->n; v++)
                x[3 * (size_t)v + c] = r->unknown[v] < 0 ? r->fixed[3 * (size_t)v + c] : z[r->unknown[v]];
        }
    }
    free(z);
    return x;
}

static void reference_free(reference *r)
{
    free(r->unknown), free(r->fixed), free(r->q), free(r->adjacent), free(r->closest);
}

static double *fitted_positions(const vebs_corr *corr)
{
    vebs_mesh *fitted = NULL;
    CHECK_OK(vebs_corr_fitted_source(corr, &fitted));
    uint32_t n;
    double *p = test_positions(fitted, &n);
    vebs_mesh_destroy(fitted);
    return p;
}

static double get_f64(const vebs_corr *corr, int32_t key)
{
    double v = NAN;
    CHECK_OK(vebs_corr_get_f64(corr, key, &v));
    return v;
}

static int64_t get_i64(const vebs_corr *corr, int32_t key)
{
    int64_t v = -1;
    CHECK_OK(vebs_corr_get_i64(corr, key, &v));
    return v;
}

/* A bent 4 x 3 grid fitted onto a differently bent, differently meshed 6 x 5 grid with its corners as
 * markers: the library's fit equals the dense reference, with the default weights and schedule and
 * with other ones. */
static void test_fit_against_dense_reference(void **state)
{
    (void)state;
    soup source = height_grid(4, 3, -1, 1, -0.8, 0.8, bent);
    soup target = height_grid(6, 5, -1.1, 1.05, -0.85, 0.9, bent_target);
    const uint32_t markers[8] = {0, 0, 4, 6, 15, 35, 19, 41};
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    struct {
        double w_s, w_i;
        uint32_t steps;
        double schedule[4];
    } cases[3] = {{1, 0.001, 4, {1, 50, 500, 5000}}, {2.5, 0.1, 2, {0.3, 30}}, {1, 0.001, 0, {0}}};
    for (int c = 0; c < 3; c++) {
        vebs_corr_options *o = NULL;
        CHECK_OK(vebs_corr_options_create(NULL, &o));
        CHECK_OK(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_W_SMOOTH, cases[c].w_s));
        CHECK_OK(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_W_IDENTITY, cases[c].w_i));
        CHECK_OK(vebs_corr_options_set_schedule(o, cases[c].schedule, cases[c].steps));
        vebs_corr *corr = NULL;
        CHECK_OK(vebs_corr_from_markers(NULL, ms, mt, markers, 4, c == 0 ? NULL : o, &corr));
        reference r;
        memset(&r, 0, sizeof r);
        r.source = &source, r.target = &target, r.markers = markers, r.marker_count = 4;
        r.w_s = cases[c].w_s, r.w_i = cases[c].w_i;
        reference_setup(&r);
        double *expected = reference_fit(&r, cases[c].schedule, cases[c].steps);
        double *got = fitted_positions(corr);
        double worst = 0;
        for (uint32_t i = 0; i < 3 * source.n; i++)
            worst = fmax(worst, fabs(got[i] - expected[i]));
        print_message("  case %d: fit vs dense reference, largest difference %.3g\n", c, worst);
        assert_true(worst < 1e-7);
        /* The fit moved: the rest source is far from the target surface, the fitted one near it. */
        assert_int_equal(get_i64(corr, VEBS_CORR_STEP_COUNT), 1 + cases[c].steps);
        if (cases[c].steps == 4)
            assert_true(get_f64(corr, VEBS_CORR_FIT_MEAN_DISTANCE) < 1e-3 * r.h);
        free(expected), free(got);
        reference_free(&r);
        vebs_corr_destroy(corr);
        vebs_corr_options_destroy(o);
    }
    vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&source), soup_free(&target);
}

/* ---- Pairs, points and statistics against brute force ---------------------------------------------- */

/* Test normals with the fold-over rule: n_t, or the sum s_t of the normals of the triangles sharing an
 * edge with t when n_t . s_t < 0 or n_t = 0. Brute force over triangle pairs. */
static double *test_normals(const double *p, const uint32_t *t, uint32_t m)
{
    double *own = malloc(3 * (size_t)m * sizeof *own), *out = calloc(3 * (size_t)m, sizeof *out);
    for (uint32_t f = 0; f < m; f++)
        cross_normal(p, t + 3 * (size_t)f, own + 3 * (size_t)f);
    for (uint32_t a = 0; a < m; a++) {
        for (uint32_t b = 0; b < m; b++) {
            int shared = 0;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    shared += t[3 * a + i] == t[3 * b + j];
            if (a != b && shared == 2)
                for (int c = 0; c < 3; c++)
                    out[3 * (size_t)a + c] += own[3 * (size_t)b + c];
        }
        double *n = own + 3 * (size_t)a;
        if (!((n[0] == 0 && n[1] == 0 && n[2] == 0) || dot3(n, out + 3 * (size_t)a) < 0))
            memcpy(out + 3 * (size_t)a, n, 3 * sizeof *n);
    }
    free(own);
    return out;
}

static void centroid(const double *p, const uint32_t *t, uint32_t f, double *c)
{
    for (int x = 0; x < 3; x++)
        c[x] = (p[3 * (size_t)t[3 * f] + x] + p[3 * (size_t)t[3 * f + 1] + x] + p[3 * (size_t)t[3 * f + 2] + x]) / 3;
}

/* The closest compatible triangle of the other side, or UINT32_MAX. */
static uint32_t brute_match(const double *from_p, const uint32_t *from_t, const double *from_n, uint32_t f,
                            const double *to_p, const uint32_t *to_t, const double *to_n, uint32_t to_m,
                            double threshold)
{
    double c[3], best = INFINITY;
    uint32_t match = UINT32_MAX;
    centroid(from_p, from_t, f, c);
    for (uint32_t g = 0; g < to_m; g++) {
        double d[3];
        centroid(to_p, to_t, g, d);
        double r = dist3(c, d);
        if (r < threshold && dot3(from_n + 3 * (size_t)f, to_n + 3 * (size_t)g) > 0 && r < best)
            best = r, match = g;
    }
    return match;
}

static int compare_pairs(const void *a, const void *b)
{
    const uint32_t *x = a, *y = b;
    if (x[1] != y[1])
        return x[1] < y[1] ? -1 : 1;
    return (x[0] > y[0]) - (x[0] < y[0]);
}

/* Checks every query of a marker correspondence made from `source` onto `target`: the pairs against the
 * brute-force two-way search on the fitted source, the identity pairs, the per-vertex points against
 * brute-force closest compatible points, the statistics against brute-force distances. */
static void check_against_brute_force(const vebs_corr *corr, const soup *source, const soup *target,
                                      double expected_threshold)
{
    double *fit = fitted_positions(corr);
    vebs_mesh *fitted = NULL;
    CHECK_OK(vebs_corr_fitted_source(corr, &fitted));
    double hf, ht, threshold = get_f64(corr, VEBS_CORR_CENTROID_THRESHOLD);
    vebs_mesh *mt = soup_mesh(target);
    CHECK_OK(vebs_mesh_get_f64(fitted, VEBS_MESH_MEAN_EDGE_LENGTH, &hf));
    CHECK_OK(vebs_mesh_get_f64(mt, VEBS_MESH_MEAN_EDGE_LENGTH, &ht));
    assert_true(threshold == (expected_threshold > 0 ? expected_threshold : 2 * fmax(hf, ht)));
    /* Pairs. */
    double *sn = test_normals(fit, source->t, source->m), *tn = test_normals(target->p, target->t, target->m);
    uint32_t *expected = malloc(2 * ((size_t)source->m + 2 * target->m) * sizeof *expected), n = 0;
    for (uint32_t s = 0; s < source->m; s++) {
        uint32_t t = brute_match(fit, source->t, sn, s, target->p, target->t, tn, target->m, threshold);
        if (t != UINT32_MAX)
            expected[2 * n] = s, expected[2 * n + 1] = t, n++;
    }
    for (uint32_t t = 0; t < target->m; t++) {
        uint32_t s = brute_match(target->p, target->t, tn, t, fit, source->t, sn, source->m, threshold);
        if (s != UINT32_MAX)
            expected[2 * n] = s, expected[2 * n + 1] = t, n++;
    }
    qsort(expected, n, 2 * sizeof *expected, compare_pairs);
    uint32_t kept = 0;
    for (uint32_t i = 0; i < n; i++)
        if (i == 0 || compare_pairs(expected + 2 * i, expected + 2 * (kept - 1)) != 0)
            expected[2 * kept] = expected[2 * i], expected[2 * kept + 1] = expected[2 * i + 1], kept++;
    uint32_t identity = 0;
    for (uint32_t t = 0; t < target->m; t++) {
        int covered = 0;
        for (uint32_t i = 0; i < kept && !covered; i++)
            covered = expected[2 * i + 1] == t;
        if (!covered)
            expected[2 * (kept + identity)] = 0xffffffffu, expected[2 * (kept + identity) + 1] = t, identity++;
    }
    qsort(expected, kept + identity, 2 * sizeof *expected, compare_pairs);
    assert_int_equal(get_i64(corr, VEBS_CORR_PAIR_COUNT), kept + identity);
    assert_int_equal(get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT), identity);
    uint32_t *got = malloc(2 * (size_t)(kept + identity) * sizeof *got);
    CHECK_OK(vebs_corr_copy_pairs(corr, got, kept + identity));
    assert_memory_equal(got, expected, 2 * (size_t)(kept + identity) * sizeof *got);
    /* Per-vertex points: on a source triangle, as close as the closest compatible point. */
    uint32_t *pv = malloc(3 * (size_t)target->n * sizeof *pv);
    double *pw = malloc(3 * (size_t)target->n * sizeof *pw);
    assert_int_equal(vebs_corr_copy_vertex_points(corr, pv, pw, target->n - 1), VEBS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(vebs_corr_copy_vertex_points(corr, pv, pw, target->n));
    double *normals = vertex_normals(target->p, target->n, target->t, target->m), sum = 0, max = 0;
    for (uint32_t v = 0; v < target->n; v++) {
        vebs__surface_point hit;
        const double *q = target->p + 3 * (size_t)v;
        if (!brute_closest(fit, source->t, source->m, q, normals + 3 * (size_t)v, INFINITY, &hit))
            brute_closest(fit, source->t, source->m, q, NULL, INFINITY, &hit);
        int on_triangle = 0;
        for (uint32_t f = 0; f < source->m && !on_triangle; f++)
            on_triangle = pv[3 * v] == source->t[3 * f] && pv[3 * v + 1] == source->t[3 * f + 1] &&
                          pv[3 * v + 2] == source->t[3 * f + 2];
        assert_true(on_triangle);
        double point[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++) {
            assert_true(pw[3 * v + k] >= 0);
            for (int x = 0; x < 3; x++)
                point[x] += pw[3 * v + k] * fit[3 * (size_t)pv[3 * v + k] + x];
        }
        assert_true(fabs(dist3(point, q) - hit.distance) < 1e-12);
        sum += hit.distance, max = fmax(max, hit.distance);
    }
    assert_true(fabs(get_f64(corr, VEBS_CORR_TARGET_MEAN_DISTANCE) - sum / target->n) < 1e-12);
    /* The library finds each closest point through its tree, this test by brute force: the same
     * point, its distance computed by another sequence of operations. On this unit-sized mesh a few
     * thousand ulps of 1 (1e-12) bound the difference, as for the mean above. */
    assert_true(fabs(get_f64(corr, VEBS_CORR_TARGET_MAX_DISTANCE) - max) < 1e-12);
    /* Residuals: fitted source vertices to the target surface, no restriction. */
    double s1 = 0, s2 = 0, smax = 0;
    for (uint32_t v = 0; v < source->n; v++) {
        vebs__surface_point hit;
        brute_closest(target->p, target->t, target->m, fit + 3 * (size_t)v, NULL, INFINITY, &hit);
        s1 += hit.distance, s2 += hit.distance * hit.distance, smax = fmax(smax, hit.distance);
    }
    assert_true(fabs(get_f64(corr, VEBS_CORR_FIT_MEAN_DISTANCE) - s1 / source->n) < 1e-12);
    assert_true(fabs(get_f64(corr, VEBS_CORR_FIT_RMS_DISTANCE) - sqrt(s2 / source->n)) < 1e-12);
    assert_true(fabs(get_f64(corr, VEBS_CORR_FIT_MAX_DISTANCE) - smax) < 1e-12);
    free(fit), free(sn), free(tn), free(expected), free(got), free(pv), free(pw), free(normals);
    vebs_mesh_destroy(fitted), vebs_mesh_destroy(mt);
}

static void test_queries_against_brute_force(void **state)
{
    (void)state;
    soup source = height_grid(8, 6, -1, 1, -0.8, 0.8, bent);
    soup target = height_grid(11, 9, -1.1, 1.05, -0.85, 0.9, bent_target);
    /* A fold-over in the target: one triangle listed the other way round. */
    uint32_t *flip = target.t + 3 * 37, swap = flip[1];
    flip[1] = flip[2], flip[2] = swap;
    const uint32_t markers[10] = {0, 0, 8, 11, 54, 108, 62, 119, 31, 65};
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    vebs_corr *corr = NULL;
    CHECK_OK(vebs_corr_from_markers(NULL, ms, mt, markers, 5, NULL, &corr));
    check_against_brute_force(corr, &source, &target, 0);
    /* The fold-over is matched like its neighbours, not left to the identity term. */
    assert_int_equal(get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT), 0);
    assert_int_equal(get_i64(corr, VEBS_CORR_MATCHED_VERTEX_COUNT), source.n - 5);
    vebs_corr_destroy(corr);
    /* A small threshold leaves target triangles to the identity term; still all as brute force says. */
    vebs_corr_options *o = NULL;
    CHECK_OK(vebs_corr_options_create(NULL, &o));
    CHECK_OK(vebs_corr_options_set_f64(o, VEBS_CORR_OPTION_CENTROID_THRESHOLD, 0.04));
    CHECK_OK(vebs_corr_from_markers(NULL, ms, mt, markers, 5, o, &corr));
    check_against_brute_force(corr, &source, &target, 0.04);
    assert_true(get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT) > 0);
    vebs_corr_destroy(corr);
    vebs_corr_options_destroy(o);
    vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&source), soup_free(&target);
}

/* E_C is divided by h^2, so the fit does not depend on the unit: the same meshes ten times larger fit
 * to ten times the positions, with the same pairs and the same weights. */
static void test_units(void **state)
{
    (void)state;
    soup source = height_grid(8, 6, -1, 1, -0.8, 0.8, bent), target = height_grid(11, 9, -1.1, 1.05, -0.85, 0.9, bent_target);
    /* Jittered, so that no two centroid distances tie (a tie may go either way once rounded). */
    uint64_t rng = 99;
    for (uint32_t i = 0; i < 3 * source.n; i++)
        source.p[i] += 0.02 * (test_rand_uniform(&rng) - 0.5);
    for (uint32_t i = 0; i < 3 * target.n; i++)
        target.p[i] += 0.02 * (test_rand_uniform(&rng) - 0.5);
    const uint32_t markers[10] = {0, 0, 8, 11, 54, 108, 62, 119, 31, 65};
    vebs_corr *corr[2];
    for (int k = 0; k < 2; k++) {
        if (k == 1) {
            for (uint32_t i = 0; i < 3 * source.n; i++)
                source.p[i] *= 10;
            for (uint32_t i = 0; i < 3 * target.n; i++)
                target.p[i] *= 10;
        }
        vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
        CHECK_OK(vebs_corr_from_markers(NULL, ms, mt, markers, 5, NULL, &corr[k]));
        vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    }
    double *a = fitted_positions(corr[0]), *b = fitted_positions(corr[1]);
    for (uint32_t i = 0; i < 3 * source.n; i++)
        assert_true(fabs(10 * a[i] - b[i]) < 1e-9 * 20);
    int64_t np = get_i64(corr[0], VEBS_CORR_PAIR_COUNT);
    assert_int_equal(np, get_i64(corr[1], VEBS_CORR_PAIR_COUNT));
    uint32_t *pa = malloc(8 * (size_t)np), *pb = malloc(8 * (size_t)np);
    CHECK_OK(vebs_corr_copy_pairs(corr[0], pa, (uint32_t)np));
    CHECK_OK(vebs_corr_copy_pairs(corr[1], pb, (uint32_t)np));
    assert_memory_equal(pa, pb, 8 * (size_t)np);
    /* The points, not their triangles: a point on an edge or corner shared by triangles may be named
     * by either once rounded. */
    uint32_t *va = malloc(12 * (size_t)target.n), *vb = malloc(12 * (size_t)target.n);
    double *wa = malloc(24 * (size_t)target.n), *wb = malloc(24 * (size_t)target.n);
    CHECK_OK(vebs_corr_copy_vertex_points(corr[0], va, wa, target.n));
    CHECK_OK(vebs_corr_copy_vertex_points(corr[1], vb, wb, target.n));
    for (uint32_t v = 0; v < target.n; v++)
        for (int x = 0; x < 3; x++) {
            double pa_x = 0, pb_x = 0;
            for (int k = 0; k < 3; k++) {
                pa_x += wa[3 * v + k] * a[3 * (size_t)va[3 * v + k] + x];
                pb_x += wb[3 * v + k] * b[3 * (size_t)vb[3 * v + k] + x];
            }
            assert_true(fabs(10 * pa_x - pb_x) < 1e-9 * 20);
        }
    assert_true(fabs(10 * get_f64(corr[0], VEBS_CORR_CENTROID_THRESHOLD) - get_f64(corr[1], VEBS_CORR_CENTROID_THRESHOLD)) <
                1e-12 * get_f64(corr[1], VEBS_CORR_CENTROID_THRESHOLD));
    free(a), free(b), free(pa), free(pb), free(va), free(vb), free(wa), free(wb);
    vebs_corr_destroy(corr[0]), vebs_corr_destroy(corr[1]);
    soup_free(&source), soup_free(&target);
}

/* ---- The known answer: the same surface re-indexed and re-split ----------------------------------- */

/* A map that is affine on every cell of the box lattice: per axis a piecewise-linear function with
 * kinks at lattice coordinates, then a rotation. Every quad of the box lies in one cell, so each quad
 * deforms affinely and both of its splits see the same deformation gradients. */
static void lattice_map(const double *p, double *out)
{
    double x = p[0] + 0.4 * fmax(0, p[0] - BOX_LATTICE[2]);
    double y = 1.1 * p[1] - 0.3 * fmax(0, BOX_LATTICE[5 + 1] - p[1]) + 0.2 * fmax(0, p[1] - BOX_LATTICE[5 + 3]);
    double z = 0.9 * p[2] + 0.5 * fmax(0, p[2] - BOX_LATTICE[10 + 2]);
    double c = cos(0.3), s = sin(0.3);
    out[0] = c * x - s * y + 0.7, out[1] = s * x + c * y - 0.2, out[2] = z + 0.1;
}

static double *transfer(const vebs_mesh *source, const vebs_mesh *target, const vebs_corr *corr,
                        const double *deformed, uint32_t source_n, uint32_t target_n)
{
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_solver_create(NULL, source, target, corr, &solver));
    assert_true(vebs_solver_assemble(solver) >= 0);
    double *out = malloc(3 * (size_t)target_n * sizeof *out);
    CHECK_OK(vebs_solver_solve(solver, deformed, source_n, 24, VEBS_TYPE_FLOAT64, NULL, out, target_n, 24,
                               VEBS_TYPE_FLOAT64));
    vebs_solver_destroy(solver);
    return out;
}

static void test_reindexed_surface_known_answer(void **state)
{
    (void)state;
    uint64_t rng = 2024;
    uint32_t quad_source[6 * 2 * BOX_K * BOX_K], quad_split[6 * 2 * BOX_K * BOX_K];
    soup source = box(BOX_K, BOX_LATTICE, 0, quad_source);
    soup split = box(BOX_K, BOX_LATTICE, 1, quad_split);
    uint32_t *perm = permutation(source.n, &rng), *tperm = permutation(split.m, &rng);
    soup target = reindex(&split, perm, tperm, &rng);
    uint32_t *quad_target = malloc(target.m * sizeof *quad_target);
    for (uint32_t t = 0; t < split.m; t++)
        quad_target[tperm[t]] = quad_split[t];
    /* Markers: the eight corners of the box, (v, perm[v]). */
    uint32_t markers[16], mc = 0;
    for (uint32_t v = 0; v < source.n; v++) {
        int at_bound = 0;
        for (int c = 0; c < 3; c++) {
            double x = source.p[3 * v + c];
            at_bound += x == BOX_LATTICE[5 * c] || x == BOX_LATTICE[5 * c + BOX_K];
        }
        if (at_bound == 3)
            markers[2 * mc] = v, markers[2 * mc + 1] = perm[v], mc++;
    }
    assert_int_equal(mc, 8);
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    vebs_corr *corr = NULL;
    CHECK_OK(vebs_corr_from_markers(NULL, ms, mt, markers, mc, NULL, &corr));
    double diagonal;
    CHECK_OK(vebs_mesh_get_f64(ms, VEBS_MESH_BOUNDING_DIAGONAL, &diagonal));
    /* The source already lies on the target with zero energy: the fit is the rest mesh. */
    double *fit = fitted_positions(corr);
    for (uint32_t i = 0; i < 3 * source.n; i++)
        assert_true(fabs(fit[i] - source.p[i]) < 1e-9 * diagonal);
    assert_true(get_f64(corr, VEBS_CORR_FIT_MAX_DISTANCE) < 1e-9 * diagonal);
    /* Every target vertex corresponds to its own vertex; every pair stays within one quad. */
    uint32_t *pv = malloc(3 * (size_t)target.n * sizeof *pv);
    double *pw = malloc(3 * (size_t)target.n * sizeof *pw);
    CHECK_OK(vebs_corr_copy_vertex_points(corr, pv, pw, target.n));
    for (uint32_t v = 0; v < source.n; v++) {
        uint32_t tv = perm[v];
        int k = pw[3 * tv] >= pw[3 * tv + 1] && pw[3 * tv] >= pw[3 * tv + 2] ? 0 : pw[3 * tv + 1] >= pw[3 * tv + 2] ? 1 : 2;
        assert_int_equal(pv[3 * tv + k], v);
        assert_true(pw[3 * tv + k] > 1 - 1e-9);
    }
    int64_t pair_count = get_i64(corr, VEBS_CORR_PAIR_COUNT);
    assert_int_equal(get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT), 0);
    uint32_t *pairs = malloc(2 * (size_t)pair_count * sizeof *pairs);
    CHECK_OK(vebs_corr_copy_pairs(corr, pairs, (uint32_t)pair_count));
    for (int64_t i = 0; i < pair_count; i++)
        assert_int_equal(quad_source[pairs[2 * i]], quad_target[pairs[2 * i + 1]]);
    check_against_brute_force(corr, &source, &target, 0);
    /* Transfer: through the marker correspondence onto the re-indexed, re-split copy, the result is the
     * identity transfer (source onto itself) re-indexed, and both are the deformed source. */
    double *deformed = malloc(3 * (size_t)source.n * sizeof *deformed);
    for (uint32_t v = 0; v < source.n; v++)
        lattice_map(source.p + 3 * (size_t)v, deformed + 3 * (size_t)v);
    vebs_corr *identity = NULL;
    CHECK_OK(vebs_corr_identity(NULL, ms, ms, &identity));
    double *same = transfer(ms, ms, identity, deformed, source.n, source.n);
    double *other = transfer(ms, mt, corr, deformed, source.n, target.n);
    double worst_same = 0, worst_other = 0;
    for (uint32_t v = 0; v < source.n; v++)
        for (int c = 0; c < 3; c++) {
            worst_same = fmax(worst_same, fabs(same[3 * v + c] - deformed[3 * v + c]));
            worst_other = fmax(worst_other, fabs(other[3 * (size_t)perm[v] + c] - same[3 * v + c]));
        }
    print_message("  identity transfer vs deformed %.3g, re-indexed transfer vs identity transfer %.3g "
                  "(box diagonal %.3g)\n",
                  worst_same, worst_other, diagonal);
    assert_true(worst_same < 1e-6 * diagonal);
    assert_true(worst_other < 1e-6 * diagonal);
    free(fit), free(pv), free(pw), free(pairs), free(deformed), free(same), free(other);
    free(perm), free(tperm), free(quad_target);
    vebs_corr_destroy(identity), vebs_corr_destroy(corr);
    vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&source), soup_free(&split), soup_free(&target);
}

/* ---- Errors, threads, cancellation, allocation failures -------------------------------------------- */

static void test_errors(void **state)
{
    (void)state;
    soup source = height_grid(4, 3, -1, 1, -0.8, 0.8, bent), target = height_grid(6, 5, -1.1, 1.05, -0.85, 0.9, bent_target);
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    const uint32_t markers[8] = {0, 0, 4, 6, 15, 35, 19, 41};
    vebs_corr *corr = (vebs_corr *)0x1;
    assert_int_equal(vebs_corr_from_markers(NULL, ms, mt, markers, 4, NULL, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_corr_from_markers(NULL, NULL, mt, markers, 4, NULL, &corr), VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(corr);
    assert_int_equal(vebs_corr_from_markers(NULL, ms, mt, NULL, 4, NULL, &corr), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_corr_from_markers(NULL, ms, mt, markers, 0, NULL, &corr), VEBS_ERROR_EMPTY);
    const uint32_t out_of_range[4] = {0, 0, 20, 6};
    assert_int_equal(vebs_corr_from_markers(NULL, ms, mt, out_of_range, 2, NULL, &corr), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "marker 1 names source vertex 20"));
    const uint32_t target_range[4] = {0, 0, 4, 42};
    assert_int_equal(vebs_corr_from_markers(NULL, ms, mt, target_range, 2, NULL, &corr), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "target vertex 42"));
    const uint32_t conflict[6] = {0, 0, 4, 6, 0, 7};
    assert_int_equal(vebs_corr_from_markers(NULL, ms, mt, conflict, 3, NULL, &corr), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "marker 2"));
    const uint32_t repeated[6] = {0, 0, 4, 6, 0, 0}; /* the same pair twice is harmless */
    CHECK_OK(vebs_corr_from_markers(NULL, ms, mt, repeated, 3, NULL, &corr));
    vebs_corr_destroy(corr);
    /* Two copies of the source, markers on one: the other part has nothing to place it. */
    soup two = {2 * source.n, 2 * source.m, malloc(6 * (size_t)source.n * sizeof(double)),
                malloc(6 * (size_t)source.m * sizeof(uint32_t))};
    memcpy(two.p, source.p, 3 * (size_t)source.n * sizeof(double));
    for (uint32_t i = 0; i < 3 * source.n; i++)
        two.p[3 * source.n + i] = source.p[i] + (i % 3 == 2 ? 3.0 : 0.0);
    for (uint32_t i = 0; i < 3 * source.m; i++)
        two.t[i] = source.t[i], two.t[3 * source.m + i] = source.t[i] + source.n;
    vebs_mesh *mtwo = soup_mesh(&two);
    assert_int_equal(vebs_corr_from_markers(NULL, mtwo, mt, markers, 4, NULL, &corr), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "holding vertex 20"));
    assert_null(corr);
    /* Fit queries need a fit. */
    vebs_corr *identity = NULL;
    CHECK_OK(vebs_corr_identity(NULL, ms, ms, &identity));
    double v;
    int64_t i64;
    vebs_mesh *fitted = (vebs_mesh *)0x1;
    assert_int_equal(vebs_corr_get_f64(identity, VEBS_CORR_FIT_MEAN_DISTANCE, &v), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_corr_get_i64(identity, VEBS_CORR_STEP_COUNT, &i64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_corr_fitted_source(identity, &fitted), VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(fitted);
    CHECK_OK(vebs_corr_get_i64(identity, VEBS_CORR_IDENTITY_PAIR_COUNT, &i64));
    assert_int_equal(i64, 0);
    assert_int_equal(vebs_corr_get_f64(identity, 99, &v), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_corr_get_i64(identity, 99, &i64), VEBS_ERROR_UNKNOWN_KEY);
    vebs_corr_destroy(identity);
    vebs_mesh_destroy(mtwo), vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&two), soup_free(&source), soup_free(&target);
}

/* The correspondence is the same bit for bit on one thread and on several. */
static void test_threads_agree(void **state)
{
    (void)state;
    soup source = height_grid(30, 24, -1, 1, -0.8, 0.8, bent), target = height_grid(37, 31, -1.1, 1.05, -0.85, 0.9, bent_target);
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    const uint32_t markers[8] = {0, 0, 30, 37, 744, 1178, 774, 1215};
    vebs_corr *corr[2];
    for (int i = 0; i < 2; i++) {
        vebs_context *ctx;
        CHECK_OK(vebs_context_create(&ctx));
        CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, i == 0 ? 1 : 4));
        CHECK_OK(vebs_corr_from_markers(ctx, ms, mt, markers, 4, NULL, &corr[i]));
        vebs_context_destroy(ctx); /* the correspondence keeps it alive */
    }
    double *a = fitted_positions(corr[0]), *b = fitted_positions(corr[1]);
    assert_memory_equal(a, b, 3 * (size_t)source.n * sizeof *a);
    int64_t np = get_i64(corr[0], VEBS_CORR_PAIR_COUNT);
    assert_int_equal(np, get_i64(corr[1], VEBS_CORR_PAIR_COUNT));
    uint32_t *pa = malloc(8 * (size_t)np), *pb = malloc(8 * (size_t)np);
    CHECK_OK(vebs_corr_copy_pairs(corr[0], pa, (uint32_t)np));
    CHECK_OK(vebs_corr_copy_pairs(corr[1], pb, (uint32_t)np));
    assert_memory_equal(pa, pb, 8 * (size_t)np);
    uint32_t *va = malloc(12 * (size_t)target.n), *vb = malloc(12 * (size_t)target.n);
    double *wa = malloc(24 * (size_t)target.n), *wb = malloc(24 * (size_t)target.n);
    CHECK_OK(vebs_corr_copy_vertex_points(corr[0], va, wa, target.n));
    CHECK_OK(vebs_corr_copy_vertex_points(corr[1], vb, wb, target.n));
    assert_memory_equal(va, vb, 12 * (size_t)target.n);
    assert_memory_equal(wa, wb, 24 * (size_t)target.n);
    assert_true(get_f64(corr[0], VEBS_CORR_FIT_RMS_DISTANCE) == get_f64(corr[1], VEBS_CORR_FIT_RMS_DISTANCE));
    free(a), free(b), free(pa), free(pb), free(va), free(vb), free(wa), free(wb);
    vebs_corr_destroy(corr[0]), vebs_corr_destroy(corr[1]);
    vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&source), soup_free(&target);
}

static int32_t cancel_at_third(void *user, int32_t stage, double fraction)
{
    (void)fraction;
    int *calls = user;
    assert_int_equal(stage, VEBS_STAGE_CORRESPOND);
    return ++*calls >= 3;
}

static void test_cancel(void **state)
{
    (void)state;
    soup source = height_grid(4, 3, -1, 1, -0.8, 0.8, bent), target = height_grid(6, 5, -1.1, 1.05, -0.85, 0.9, bent_target);
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    const uint32_t markers[8] = {0, 0, 4, 6, 15, 35, 19, 41};
    vebs_context *ctx;
    CHECK_OK(vebs_context_create(&ctx));
    int calls = 0;
    CHECK_OK(vebs_context_set_progress(ctx, cancel_at_third, &calls));
    vebs_corr *corr = (vebs_corr *)0x1;
    assert_int_equal(vebs_corr_from_markers(ctx, ms, mt, markers, 4, NULL, &corr), VEBS_ERROR_CANCELLED);
    assert_null(corr);
    assert_int_equal(calls, 3);
    vebs_context_destroy(ctx);
    vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&source), soup_free(&target);
}

/* An allocator that fails the n-th allocation and counts what is live. */
typedef struct {
    long countdown, live, total;
} failing;

static void *failing_malloc(void *user, uint64_t size)
{
    failing *f = user;
    if (f->countdown-- == 0)
        return NULL;
    void *p = malloc(size);
    f->live += p != NULL, f->total++;
    return p;
}

static void *failing_realloc(void *user, void *pointer, uint64_t size)
{
    failing *f = user;
    if (f->countdown-- == 0)
        return NULL;
    void *p = realloc(pointer, size);
    if (pointer == NULL && p)
        f->live++, f->total++;
    return p;
}

static void failing_free(void *user, void *pointer)
{
    failing *f = user;
    if (pointer)
        f->live--;
    free(pointer);
}

/* Every allocation of vebs_corr_from_markers failing in turn: each run returns OUT_OF_MEMORY (or succeeds
 * when the failure hits nothing), produces no correspondence, and frees everything it took. */
static void test_allocation_failures(void **state)
{
    (void)state;
    soup source = height_grid(4, 3, -1, 1, -0.8, 0.8, bent), target = height_grid(6, 5, -1.1, 1.05, -0.85, 0.9, bent_target);
    const uint32_t markers[8] = {0, 0, 4, 6, 15, 35, 19, 41};
    failing f = {-1, 0, 0};
    long needed = -1;
    for (long n = 0; n != needed; n++) {
        vebs_context *ctx;
        CHECK_OK(vebs_context_create(&ctx));
        CHECK_OK(vebs_context_set_allocator(ctx, failing_malloc, failing_realloc, failing_free, &f));
        f.countdown = -1, f.live = 0, f.total = 0;
        vebs_mesh *ms = NULL, *mt = NULL;
        CHECK_OK(vebs_mesh_create(ctx, source.p, source.n, 24, VEBS_TYPE_FLOAT64, source.t, source.m, 12, &ms));
        CHECK_OK(vebs_mesh_create(ctx, target.p, target.n, 24, VEBS_TYPE_FLOAT64, target.t, target.m, 12, &mt));
        long before = f.live, base = f.total;
        f.countdown = n;
        vebs_corr *corr = NULL;
        int32_t status = vebs_corr_from_markers(ctx, ms, mt, markers, 4, NULL, &corr);
        if (f.countdown >= 0) { /* the failure point lies past the last allocation: done */
            CHECK_OK(status);
            needed = n + 1;
        } else {
            assert_int_equal(status, VEBS_ERROR_OUT_OF_MEMORY);
            assert_null(corr);
            assert_int_equal(f.live, before);
        }
        (void)base;
        f.countdown = -1;
        vebs_corr_destroy(corr);
        vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
        vebs_context_destroy(ctx);
        assert_int_equal(f.live, 0);
    }
    print_message("  %ld allocation points checked\n", needed);
    soup_free(&source), soup_free(&target);
}

/* ---- Host pairs ---------------------------------------------------------------------------------- */

static void test_from_pairs(void **state)
{
    (void)state;
    soup source = height_grid(4, 3, -1, 1, -0.8, 0.8, bent), target = height_grid(6, 5, -1.1, 1.05, -0.85, 0.9, bent_target);
    vebs_mesh *ms = soup_mesh(&source), *mt = soup_mesh(&target);
    /* Target triangle t paired with the source triangle of nearest centroid (rest positions), every
     * third target triangle left out, one pair repeated. */
    uint32_t *pairs = malloc(2 * (size_t)(target.m + 1) * sizeof *pairs), n = 0;
    for (uint32_t t = 0; t < target.m; t++) {
        if (t % 3 == 2)
            continue;
        double c[3], best = INFINITY;
        centroid(target.p, target.t, t, c);
        uint32_t match = 0;
        for (uint32_t s = 0; s < source.m; s++) {
            double d[3];
            centroid(source.p, source.t, s, d);
            if (dist3(c, d) < best)
                best = dist3(c, d), match = s;
        }
        pairs[2 * n] = match, pairs[2 * n + 1] = t, n++;
    }
    pairs[2 * n] = pairs[0], pairs[2 * n + 1] = pairs[1], n++;
    vebs_corr *corr = NULL;
    CHECK_OK(vebs_corr_from_pairs(NULL, ms, mt, pairs, n, &corr));
    uint32_t identity = target.m / 3;
    assert_int_equal(get_i64(corr, VEBS_CORR_PAIR_COUNT), n - 1 + identity);
    assert_int_equal(get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT), identity);
    uint32_t *got = malloc(2 * (size_t)(n - 1 + identity) * sizeof *got);
    CHECK_OK(vebs_corr_copy_pairs(corr, got, n - 1 + identity));
    for (uint32_t i = 0; i < n - 1 + identity; i++) {
        uint32_t t = got[2 * i + 1];
        if (t % 3 == 2)
            assert_int_equal(got[2 * i], 0xffffffffu);
        else
            assert_int_equal(got[2 * i], pairs[2 * (t - t / 3)]);
    }
    /* Points: on the source triangles paired with the triangles at the vertex, the closest such point;
     * vertices whose triangles are all unpaired take the closest compatible point on the whole source. */
    uint32_t *pv = malloc(12 * (size_t)target.n);
    double *pw = malloc(24 * (size_t)target.n);
    CHECK_OK(vebs_corr_copy_vertex_points(corr, pv, pw, target.n));
    double *normals = vertex_normals(target.p, target.n, target.t, target.m);
    for (uint32_t v = 0; v < target.n; v++) {
        const double *q = target.p + 3 * (size_t)v;
        double best = INFINITY;
        for (uint32_t t = 0; t < target.m; t++) {
            if (t % 3 == 2 || (target.t[3 * t] != v && target.t[3 * t + 1] != v && target.t[3 * t + 2] != v))
                continue;
            uint32_t s = pairs[2 * (t - t / 3)];
            double w[3], x[3];
            const uint32_t *tri = source.t + 3 * (size_t)s;
            best = fmin(best, sqrt(vebs__closest_on_triangle(source.p + 3 * (size_t)tri[0], source.p + 3 * (size_t)tri[1],
                                                             source.p + 3 * (size_t)tri[2], q, w, x)));
        }
        if (best == INFINITY) {
            vebs__surface_point hit;
            if (!brute_closest(source.p, source.t, source.m, q, normals + 3 * (size_t)v, INFINITY, &hit))
                brute_closest(source.p, source.t, source.m, q, NULL, INFINITY, &hit);
            best = hit.distance;
        }
        double point[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
            for (int x = 0; x < 3; x++)
                point[x] += pw[3 * v + k] * source.p[3 * (size_t)pv[3 * v + k] + x];
        assert_true(fabs(dist3(point, q) - best) < 1e-12);
    }
    vebs_corr_destroy(corr);
    const uint32_t bad[2] = {(uint32_t)source.m, 0};
    assert_int_equal(vebs_corr_from_pairs(NULL, ms, mt, bad, 1, &corr), VEBS_ERROR_OUT_OF_RANGE);
    assert_null(corr);
    assert_int_equal(vebs_corr_from_pairs(NULL, ms, mt, pairs, 0, &corr), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_corr_from_pairs(NULL, ms, mt, NULL, 1, &corr), VEBS_ERROR_INVALID_ARGUMENT);
    free(pairs), free(got), free(pv), free(pw), free(normals);
    vebs_mesh_destroy(ms), vebs_mesh_destroy(mt);
    soup_free(&source), soup_free(&target);
}

/* ---- The ICT face onto its remeshed target -------------------------------------------------------- */

#define ICT_FACE_LAST 14061

typedef struct {
    vebs_mesh *source, *target, *same;
    uint32_t *markers, marker_count;
    vebs_corr *corr;
} ict_case;

static ict_case ict_load(void)
{
    ict_case c;
    memset(&c, 0, sizeof c);
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *neutral = test_load_obj(path);
    free(path);
    const uint32_t face[2] = {0, ICT_FACE_LAST};
    CHECK_OK(vebs_mesh_subset(neutral, face, 1, NULL, 0, &c.source));
    vebs_mesh_destroy(neutral);
    path = test_ict_path("targets/remeshed_c.obj");
    c.target = test_load_obj(path);
    free(path);
    path = test_ict_path("targets/identity_c.obj");
    vebs_mesh *identity = test_load_obj(path);
    free(path);
    CHECK_OK(vebs_mesh_subset(identity, face, 1, NULL, 0, &c.same));
    vebs_mesh_destroy(identity);
    path = test_ict_path("targets/remeshed_c.markers.txt");
    CHECK_OK(vebs_markers_read(NULL, path, NULL, 0, &c.marker_count));
    c.markers = malloc(2 * (size_t)c.marker_count * sizeof *c.markers);
    CHECK_OK(vebs_markers_read(NULL, path, c.markers, c.marker_count, &c.marker_count));
    free(path);
    return c;
}

static void ict_free(ict_case *c)
{
    vebs_corr_destroy(c->corr);
    vebs_mesh_destroy(c->source), vebs_mesh_destroy(c->target), vebs_mesh_destroy(c->same);
    free(c->markers);
}

static vebs_corr *ict_fit(ict_case *c)
{
    vebs_context *ctx;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0));
    vebs_corr *corr = NULL;
    CHECK_OK(vebs_corr_from_markers(ctx, c->source, c->target, c->markers, c->marker_count, NULL, &corr));
    vebs_context_destroy(ctx);
    return corr;
}

/* The goals of the fit: mean distance of the fitted source to the target surface under 0.02 cm after
 * the last step, and every target triangle matched by a source triangle (no identity term). */
static void test_ict_fit(void **state)
{
    (void)state;
    test_require_ict();
    ict_case c = ict_load();
    assert_int_equal(c.marker_count, 68);
    c.corr = ict_fit(&c);
    int64_t n, m;
    CHECK_OK(vebs_mesh_get_i64(c.source, VEBS_MESH_VERTEX_COUNT, &n));
    CHECK_OK(vebs_mesh_get_i64(c.target, VEBS_MESH_TRIANGLE_COUNT, &m));
    double mean = get_f64(c.corr, VEBS_CORR_FIT_MEAN_DISTANCE);
    print_message("  fit: mean %.5f cm, rms %.5f, max %.5f; %lld of %lld vertices matched; %lld pairs, %lld "
                  "identity\n",
                  mean, get_f64(c.corr, VEBS_CORR_FIT_RMS_DISTANCE), get_f64(c.corr, VEBS_CORR_FIT_MAX_DISTANCE),
                  (long long)get_i64(c.corr, VEBS_CORR_MATCHED_VERTEX_COUNT), (long long)n,
                  (long long)get_i64(c.corr, VEBS_CORR_PAIR_COUNT),
                  (long long)get_i64(c.corr, VEBS_CORR_IDENTITY_PAIR_COUNT));
    assert_true(mean < 0.02);
    assert_int_equal(get_i64(c.corr, VEBS_CORR_IDENTITY_PAIR_COUNT), 0);
    assert_true(get_i64(c.corr, VEBS_CORR_MATCHED_VERTEX_COUNT) >= 0.99 * (double)n);
    /* Every target triangle appears in some pair. */
    int64_t np = get_i64(c.corr, VEBS_CORR_PAIR_COUNT);
    uint32_t *pairs = malloc(8 * (size_t)np);
    uint8_t *covered = calloc((size_t)m, 1);
    CHECK_OK(vebs_corr_copy_pairs(c.corr, pairs, (uint32_t)np));
    for (int64_t i = 0; i < np; i++)
        if (pairs[2 * i] != 0xffffffffu)
            covered[pairs[2 * i + 1]] = 1;
    for (int64_t t = 0; t < m; t++)
        assert_true(covered[t]);
    free(pairs), free(covered);
    ict_free(&c);
}

/* RMS distance from the vertices `a` to the surface `positions` (tree of that mesh's triangles). */
static double rms_to_surface(vebs_context *ctx, const double *a, uint32_t na, const vebs_mesh *mesh,
                             const double *positions)
{
    int64_t m;
    CHECK_OK(vebs_mesh_get_i64(mesh, VEBS_MESH_TRIANGLE_COUNT, &m));
    uint32_t *t = malloc(12 * (size_t)m);
    CHECK_OK(vebs_mesh_copy_triangles(mesh, t, (uint32_t)m));
    vebs__bvh tree;
    CHECK_OK(vebs__bvh_build(ctx, t, (uint32_t)m, positions, &tree));
    double sum = 0;
    for (uint32_t v = 0; v < na; v++) {
        vebs__surface_point hit;
        assert_true(vebs__closest_point(&tree, positions, a + 3 * (size_t)v, NULL, INFINITY, &hit));
        sum += hit.distance * hit.distance;
    }
    vebs__bvh_free(ctx, &tree);
    free(t);
    return sqrt(sum / na);
}

static int32_t *read_parts(const char *path, uint32_t *count)
{
    CHECK_OK(vebs_labels_read(NULL, path, NULL, 0, count));
    int32_t *labels = malloc(*count * sizeof *labels);
    CHECK_OK(vebs_labels_read(NULL, path, labels, *count, count));
    return labels;
}

/* Transfers with virtual edges (automatic tau_d) onto `target` through `corr`: one result per shape. */
static double *ict_transfer(const vebs_mesh *source, const vebs_mesh *target, const vebs_corr *corr,
                            const double *shapes, uint32_t shape_count, uint32_t source_n, uint32_t target_n)
{
    vebs_vedges *ve = NULL;
    vebs_solver *solver = NULL;
    double tau_d;
    CHECK_OK(vebs_vedges_create(NULL, target, &ve));
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(target, &tau_d));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_solver_create(NULL, source, target, corr, &solver));
    CHECK_OK(vebs_solver_set_vedges(solver, ve));
    assert_true(vebs_solver_assemble(solver) >= 0);
    double *out = malloc((size_t)shape_count * target_n * 24);
    CHECK_OK(vebs_solver_solve_batch(solver, shape_count, shapes, source_n, (uint64_t)source_n * 24, 24,
                                     VEBS_TYPE_FLOAT64, NULL, out, target_n, (uint64_t)target_n * 24, 24,
                                     VEBS_TYPE_FLOAT64));
    vebs_solver_destroy(solver);
    vebs_vedges_destroy(ve);
    return out;
}

static uint64_t new_skin_socket_pairs(vebs_intersector *isect, const double *positions, uint32_t n)
{
    uint64_t count = 0;
    CHECK_OK(vebs_intersector_update(isect, positions, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_count(isect, 0, 2, 1, &count));
    return count;
}

/* The transfer goal on the shapes that move the most around the mouth and eyes: onto remeshed_c through
 * the marker correspondence against onto identity_c's face (same topology), with virtual edges on,
 * within 0.05 cm RMS surface to surface in each direction, and no new skin-vs-mouth-socket penetration
 * where the same-topology result has none. bench_corr runs all 57 shapes. */
static void test_ict_transfer(void **state)
{
    (void)state;
    test_require_ict();
    static const char *names[] = {"jawOpen", "mouthFunnel", "mouthPucker", "eyeBlink_L", "mouthRollUpper",
                                  "cheekPuff_L"};
    const uint32_t count = sizeof names / sizeof names[0];
    ict_case c = ict_load();
    c.corr = ict_fit(&c);
    uint32_t ns, nt, nq;
    double *rest_t = test_positions(c.target, &nt), *rest_q = test_positions(c.same, &nq);
    free(test_positions(c.source, &ns));
    double *shapes = malloc((size_t)count * ns * 24);
    for (uint32_t s = 0; s < count; s++) {
        char relative[128];
        snprintf(relative, sizeof relative, "FaceXModel/%s.obj", names[s]);
        char *path = test_ict_path(relative);
        vebs_mesh *shape = test_load_obj(path);
        uint32_t full;
        double *p = test_positions(shape, &full);
        memcpy(shapes + (size_t)s * ns * 3, p, (size_t)ns * 24); /* vertices 0-14061 come first */
        free(p), free(path);
        vebs_mesh_destroy(shape);
    }
    vebs_corr *same_corr = NULL;
    CHECK_OK(vebs_corr_identity(NULL, c.source, c.same, &same_corr));
    double *r = ict_transfer(c.source, c.target, c.corr, shapes, count, ns, nt);
    double *q = ict_transfer(c.source, c.same, same_corr, shapes, count, ns, nq);
    char *parts_path = test_ict_path("targets/remeshed_c.parts.txt");
    char template_parts[1024];
    snprintf(template_parts, sizeof template_parts, "%s/ict-facekit/parts.txt", getenv("VEBS_DATA_DIR"));
    uint32_t lr, lq;
    int32_t *parts_r = read_parts(parts_path, &lr), *parts_q = read_parts(template_parts, &lq);
    assert_int_equal(lr, nt);
    vebs_intersector *ir, *iq;
    CHECK_OK(vebs_intersector_create(NULL, c.target, &ir));
    CHECK_OK(vebs_intersector_create(NULL, c.same, &iq));
    CHECK_OK(vebs_intersector_set_labels(ir, parts_r, nt));
    CHECK_OK(vebs_intersector_set_labels(iq, parts_q, nq)); /* the face's labels come first */
    vebs_context *ctx;
    CHECK_OK(vebs_context_create(&ctx));
    for (uint32_t s = 0; s < count; s++) {
        const double *rs = r + (size_t)s * nt * 3, *qs = q + (size_t)s * nq * 3;
        double rq = rms_to_surface(ctx, rs, nt, c.same, qs), qr = rms_to_surface(ctx, qs, nq, c.target, rs);
        uint64_t pen_r = new_skin_socket_pairs(ir, rs, nt), pen_q = new_skin_socket_pairs(iq, qs, nq);
        print_message("  %-16s R->S %.5f cm, S->R %.5f cm, new skin-socket pairs %llu (same topology %llu)\n",
                      names[s], rq, qr, (unsigned long long)pen_r, (unsigned long long)pen_q);
        assert_true(rq < 0.05 && qr < 0.05);
        if (pen_q == 0)
            assert_int_equal(pen_r, 0);
    }
    vebs_context_destroy(ctx);
    vebs_intersector_destroy(ir), vebs_intersector_destroy(iq);
    free(parts_r), free(parts_q), free(parts_path);
    free(rest_t), free(rest_q), free(shapes), free(r), free(q);
    vebs_corr_destroy(same_corr);
    ict_free(&c);
}

/* The command line: vebs correspond writes the library's fit, pairs and points; vebs transfer
 * --markers --source-vertices gives the library's transfer through the same correspondence; a marker on a
 * vertex that --source-vertices cuts away is a usage error. */
static void test_ict_cli(void **state)
{
    (void)state;
    test_require_ict();
    const char *cli = getenv("VEBS_CLI");
    if (cli == NULL || cli[0] == '\0')
        skip();
    ict_case c = ict_load();
    c.corr = ict_fit(&c);
    char *rest = test_ict_path("FaceXModel/generic_neutral_mesh.obj"), *jaw = test_ict_path("FaceXModel/jawOpen.obj");
    char *target = test_ict_path("targets/remeshed_c.obj"), *markers = test_ict_path("targets/remeshed_c.markers.txt");
    char *fit = test_tmp_path("cli_fit.obj"), *pairs = test_tmp_path("cli_pairs.txt"), *points = test_tmp_path("cli_points.txt");
    char *report = test_tmp_path("cli_correspond.json"), *out = test_tmp_path("cli_transfer");
    char command[16384];
    snprintf(command, sizeof command,
             "'%s' correspond --source '%s' --target '%s' --markers '%s' --source-vertices 0-%d --fit '%s' --pairs '%s' "
             "--points '%s' --report '%s' > /dev/null",
             cli, rest, target, markers, ICT_FACE_LAST, fit, pairs, points, report);
    assert_int_equal(system(command), 0);
    /* The fit, written with the shortest round-trip digits: exactly the library's. */
    vebs_mesh *written = test_load_obj(fit);
    uint32_t n, nt;
    double *p = test_positions(written, &n), *expected = fitted_positions(c.corr);
    free(test_positions(c.target, &nt));
    assert_int_equal(n, ICT_FACE_LAST + 1);
    assert_memory_equal(p, expected, 3 * (size_t)n * sizeof *p);
    /* Pairs and points, line by line. */
    int64_t np = get_i64(c.corr, VEBS_CORR_PAIR_COUNT);
    uint32_t *lib_pairs = malloc(8 * (size_t)np), *pv = malloc(12 * (size_t)nt);
    double *pw = malloc(24 * (size_t)nt);
    CHECK_OK(vebs_corr_copy_pairs(c.corr, lib_pairs, (uint32_t)np));
    CHECK_OK(vebs_corr_copy_vertex_points(c.corr, pv, pw, nt));
    FILE *f = fopen(pairs, "r");
    assert_non_null(f);
    char line[512];
    assert_non_null(fgets(line, sizeof line, f)); /* header */
    for (int64_t i = 0; i < np; i++) {
        long s;
        unsigned t;
        assert_int_equal(fscanf(f, "%ld %u", &s, &t), 2);
        assert_true(s == (lib_pairs[2 * i] == 0xffffffffu ? -1 : (long)lib_pairs[2 * i]) && t == lib_pairs[2 * i + 1]);
    }
    assert_int_equal(fscanf(f, "%ld", &(long){0}), EOF);
    fclose(f);
    f = fopen(points, "r");
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    for (uint32_t v = 0; v < nt; v++) {
        unsigned tv, s[3];
        double w[3];
        assert_int_equal(fscanf(f, "%u %u %u %u %lf %lf %lf", &tv, &s[0], &s[1], &s[2], &w[0], &w[1], &w[2]), 7);
        assert_int_equal(tv, v);
        for (int k = 0; k < 3; k++)
            assert_true(s[k] == pv[3 * v + k] && w[k] == pw[3 * v + k]); /* the cut keeps the numbering */
    }
    fclose(f);
    /* vebs transfer through the same correspondence (virtual edges off: the correspondence alone). */
    snprintf(command, sizeof command,
             "'%s' transfer --source-rest '%s' --source '%s' --target '%s' --markers '%s' --source-vertices 0-%d "
             "--ve off --out '%s' > /dev/null",
             cli, rest, jaw, target, markers, ICT_FACE_LAST, out);
    assert_int_equal(system(command), 0);
    /* vebs transfer starts the fit from the template moved by the markers' similarity. */
    vebs_corr_options *aligned_options = NULL;
    vebs_corr *aligned = NULL;
    CHECK_OK(vebs_corr_options_create(NULL, &aligned_options));
    CHECK_OK(vebs_corr_options_set_f64(aligned_options, VEBS_CORR_OPTION_ALIGN, 1));
    CHECK_OK(vebs_corr_from_markers(NULL, c.source, c.target, c.markers, c.marker_count, aligned_options, &aligned));
    vebs_corr_options_destroy(aligned_options);
    vebs_solver *solver = NULL;
    CHECK_OK(vebs_solver_create(NULL, c.source, c.target, aligned, &solver));
    vebs_corr_destroy(aligned);
    assert_true(vebs_solver_assemble(solver) >= 0);
    vebs_mesh *shape = test_load_obj(jaw);
    uint32_t full;
    double *source_pose = test_positions(shape, &full), *mine = malloc(24 * (size_t)nt);
    CHECK_OK(vebs_solver_solve(solver, source_pose, n, 24, VEBS_TYPE_FLOAT64, NULL, mine, nt, 24, VEBS_TYPE_FLOAT64));
    char *result_path = test_tmp_path("cli_transfer/jawOpen.obj");
    vebs_mesh *result = test_load_obj(result_path);
    uint32_t nr;
    double *theirs = test_positions(result, &nr), worst = 0;
    assert_int_equal(nr, nt);
    for (uint32_t i = 0; i < 3 * nt; i++)
        worst = fmax(worst, fabs(theirs[i] - mine[i]));
    assert_true(worst < 1e-6); /* written with 9 significant digits, coordinates below 20 cm */
    /* A marker on a vertex the cut removes. */
    snprintf(command, sizeof command,
             "'%s' correspond --source '%s' --target '%s' --markers '%s' --source-vertices 0-1000 > /dev/null 2>&1", cli,
             rest, target, markers);
    int code = system(command);
    assert_true(WIFEXITED(code) && WEXITSTATUS(code) == 2);
    free(rest), free(jaw), free(target), free(markers), free(fit), free(pairs), free(points), free(report), free(out);
    free(result_path), free(p), free(expected), free(lib_pairs), free(pv), free(pw), free(source_pose), free(mine);
    free(theirs);
    vebs_mesh_destroy(written), vebs_mesh_destroy(shape), vebs_mesh_destroy(result);
    vebs_solver_destroy(solver);
    ict_free(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_point_triangle_against_sampling),
        cmocka_unit_test(test_closest_point_against_brute_force),
        cmocka_unit_test(test_markers_read),
        cmocka_unit_test(test_options),
        cmocka_unit_test(test_fit_against_dense_reference),
        cmocka_unit_test(test_queries_against_brute_force),
        cmocka_unit_test(test_units),
        cmocka_unit_test(test_reindexed_surface_known_answer),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_threads_agree),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_from_pairs),
        cmocka_unit_test(test_ict_fit),
        cmocka_unit_test(test_ict_transfer),
        cmocka_unit_test(test_ict_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
