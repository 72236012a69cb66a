/* Virtual-edge detection and thinning against independent references:
 *  - a brute-force detector written here (all pairs, a full Dijkstra from every vertex) on small meshes
 *    for several thresholds, k, masks and the cross-component option: exactly the same set;
 *  - three double-layer surfaces whose edge-path distances are known in closed form (a folded sheet, a
 *    tube with an inner wall, a sphere with a pocket): the facing pair of every vertex is an edge exactly
 *    when the analytic geodesic exceeds tau_f times the gap;
 *  - thinning against a direct transcription of the procedure, and its spacing property;
 *  - thread-count independence, cancellation, the bounded Dijkstra, queries, the edges file and bad input. */
#include "common.h"
#include "geometry/geodesic.h"
#include "test_vedges_reference.h"
#include "vedges/vedges.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* ---- meshes ------------------------------------------------------------------------------------- */

/* A surface swept from a profile polyline (a_s, z_s), s = 0..P-1:
 *  - revolved (closed) when `sweep_count` angles go round the z axis, a_s the radius (a_s = 0 makes
 *    the ring a single pole vertex);
 *  - or extruded along y at `sweep_count` values 0, dy, 2dy... (a_s is then x).
 * index[s * sweep_count + t] is the vertex of profile point s at sweep step t. Every edge joins
 * profile points s and s+1 or two points of one ring, and is at least as long as its profile chord
 * sqrt(da^2 + dz^2), so along a fixed sweep value the profile polyline is a shortest edge path: the
 * edge-path distance between (s, t) and (s', t) is exactly the profile length between s and s'. */
typedef struct {
    vebs_mesh *mesh;
    uint32_t profile_count, sweep_count;
    uint32_t *index;
    double *arclength; /* per profile point: profile length from point 0 */
} swept;

static swept sweep(const double *a, const double *z, uint32_t P, uint32_t sweep_count, int revolve, double dy)
{
    swept s = {NULL, P, sweep_count, malloc((size_t)P * sweep_count * sizeof(uint32_t)), malloc(P * sizeof(double))};
    double *p = malloc((size_t)P * sweep_count * 3 * sizeof *p);
    uint32_t *tri = malloc((size_t)P * sweep_count * 6 * sizeof *tri);
    assert_true(s.index && s.arclength && p && tri);
    uint32_t n = 0, tn = 0;
    for (uint32_t i = 0; i < P; i++) {
        s.arclength[i] = i ? s.arclength[i - 1] + hypot(a[i] - a[i - 1], z[i] - z[i - 1]) : 0;
        int pole = revolve && a[i] == 0;
        for (uint32_t t = 0; t < sweep_count; t++) {
            if (pole && t > 0) {
                s.index[i * sweep_count + t] = s.index[i * sweep_count];
                continue;
            }
            double angle = 2 * PI * t / sweep_count;
            double *q = p + 3 * (size_t)n;
            if (revolve)
                q[0] = a[i] * cos(angle), q[1] = a[i] * sin(angle), q[2] = z[i];
            else
                q[0] = a[i], q[1] = t * dy, q[2] = z[i];
            s.index[i * sweep_count + t] = n++;
        }
    }
    uint32_t steps = revolve ? sweep_count : sweep_count - 1;
    for (uint32_t i = 0; i + 1 < P; i++)
        for (uint32_t t = 0; t < steps; t++) {
            uint32_t t1 = (t + 1) % sweep_count;
            uint32_t v00 = s.index[i * sweep_count + t], v01 = s.index[i * sweep_count + t1];
            uint32_t v10 = s.index[(i + 1) * sweep_count + t], v11 = s.index[(i + 1) * sweep_count + t1];
            if (v00 != v01)
                tri[3 * tn] = v00, tri[3 * tn + 1] = v01, tri[3 * tn + 2] = v11, tn++;
            if (v10 != v11)
                tri[3 * tn] = v00, tri[3 * tn + 1] = v11, tri[3 * tn + 2] = v10, tn++;
        }
    CHECK_OK(vebs_mesh_create(NULL, p, n, 24, VEBS_TYPE_FLOAT64, tri, tn, 12, &s.mesh));
    free(p);
    free(tri);
    return s;
}

static void swept_free(swept *s)
{
    vebs_mesh_destroy(s->mesh);
    free(s->index);
    free(s->arclength);
}

/* Two sheets z = 0 and z = h, x in [0, length], joined at x = length by a half circle of diameter h. */
static swept folded_sheet(double length, double h, uint32_t steps, uint32_t fold_steps, uint32_t width, double dy)
{
    uint32_t P = 2 * steps + fold_steps + 1;
    double *x = malloc(P * sizeof *x), *z = malloc(P * sizeof *z);
    for (uint32_t i = 0; i <= steps; i++)
        x[i] = length * i / steps, z[i] = 0;
    for (uint32_t j = 1; j < fold_steps; j++) {
        double angle = PI * j / fold_steps;
        x[steps + j] = length + h / 2 * sin(angle), z[steps + j] = h / 2 * (1 - cos(angle));
    }
    for (uint32_t i = 0; i <= steps; i++)
        x[P - 1 - i] = x[i], z[P - 1 - i] = h;
    swept s = sweep(x, z, P, width, 0, dy);
    free(x), free(z);
    return s;
}

/* Coaxial cylinders of radii r1 < r2, height `height`, joined at z = 0 by a flat ring. */
static swept double_tube(double r1, double r2, double height, uint32_t steps, uint32_t ring_steps, uint32_t around)
{
    uint32_t P = 2 * steps + ring_steps + 1;
    double *r = malloc(P * sizeof *r), *z = malloc(P * sizeof *z);
    for (uint32_t i = 0; i <= steps; i++)
        r[i] = r1, z[i] = height * (steps - i) / steps;
    for (uint32_t j = 1; j < ring_steps; j++)
        r[steps + j] = r1 + (r2 - r1) * j / ring_steps, z[steps + j] = 0;
    for (uint32_t i = 0; i <= steps; i++)
        r[P - 1 - i] = r2, z[P - 1 - i] = z[i];
    swept s = sweep(r, z, P, around, 1, 0);
    free(r), free(z);
    return s;
}

/* A sphere of radius R with a pocket: the polar cap above polar angle `mouth` is pushed in to a
 * concentric sphere of radius R - h, the two layers joined by a radial lip at the cap's rim. */
static swept pocket_sphere(double R, double h, double mouth, uint32_t steps, uint32_t lip_steps, uint32_t around)
{
    uint32_t P = 2 * steps + lip_steps + 1;
    double *r = malloc(P * sizeof *r), *z = malloc(P * sizeof *z);
    for (uint32_t i = 0; i <= steps; i++) {
        double polar = PI - (PI - mouth) * i / steps; /* from the south pole up to the rim */
        r[i] = i == 0 ? 0 : R * sin(polar), z[i] = R * cos(polar);
        r[P - 1 - i] = i == 0 ? 0 : (R - h) * sin(polar), z[P - 1 - i] = (R - h) * cos(polar);
    }
    for (uint32_t j = 1; j < lip_steps; j++) {
        double radius = R - h * j / lip_steps;
        r[steps + j] = radius * sin(mouth), z[steps + j] = radius * cos(mouth);
    }
    swept s = sweep(r, z, P, around, 1, 0);
    free(r), free(z);
    return s;
}

/* ---- the brute-force reference detector (test_vedges_reference.h) ------------------------------ */

static ref_graph graph_of(const vebs_mesh *mesh)
{
    ref_graph g;
    CHECK_OK(ref_graph_build(mesh, &g));
    return g;
}

static uint64_t *reference_detect(const ref_graph *g, double tau_d, double tau_f, uint32_t k, int cross,
                                  const uint8_t *mask, uint32_t *count)
{
    uint64_t *keys = ref_detect(g, tau_d, tau_f, k, cross, mask, count);
    assert_non_null(keys);
    return keys;
}

/* The library's current set as sorted unordered keys; also checks each length is d of its pair and
 * that no pair repeats. */
static uint64_t *library_keys(const vebs_vedges *ve, const double *p, uint32_t *count)
{
    int64_t m;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    uint32_t *pairs = malloc((2 * (size_t)m + 2) * sizeof *pairs);
    double *lengths = malloc(((size_t)m + 1) * sizeof *lengths);
    uint64_t *keys = malloc(((size_t)m + 1) * sizeof *keys);
    assert_true(pairs && lengths && keys);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    CHECK_OK(vebs_vedges_copy_lengths(ve, lengths, (uint32_t)m));
    for (int64_t e = 0; e < m; e++) {
        assert_true(lengths[e] == ref_distance(p, pairs[2 * e], pairs[2 * e + 1]));
        keys[e] = ref_key(pairs[2 * e], pairs[2 * e + 1]);
    }
    qsort(keys, (size_t)m, sizeof *keys, ref_u64_compare);
    for (int64_t e = 1; e < m; e++)
        assert_true(keys[e] != keys[e - 1]);
    free(pairs), free(lengths);
    *count = (uint32_t)m;
    return keys;
}

typedef struct {
    double tau_d, tau_f;
    int32_t k, cross, masked;
} setting;

/* Detection equals the reference for every setting; returns the total edge count seen (so callers can
 * check the settings were not all trivially empty). */
static uint64_t compare_with_reference(const vebs_mesh *mesh, const setting *settings, size_t count)
{
    ref_graph g = graph_of(mesh);
    uint8_t *mask = malloc(g.n);
    for (uint32_t v = 0; v < g.n; v++)
        mask[v] = (v * 7919u) % 5 != 0; /* drops a fifth of the vertices, scattered */
    uint64_t total = 0;
    for (size_t c = 0; c < count; c++) {
        const setting *s = &settings[c];
        vebs_vedges *ve;
        CHECK_OK(vebs_vedges_create(NULL, mesh, &ve));
        CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, s->tau_d));
        CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, s->tau_f));
        CHECK_OK(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, s->k));
        CHECK_OK(vebs_vedges_set_i32(ve, VEBS_VE_CROSS_COMPONENTS, s->cross));
        if (s->masked)
            CHECK_OK(vebs_vedges_set_mask(ve, mask, g.n));
        CHECK_OK(vebs_vedges_detect(ve));
        uint32_t expected_count, got_count;
        uint64_t *expected = reference_detect(&g, s->tau_d, s->tau_f, (uint32_t)s->k, s->cross,
                                              s->masked ? mask : NULL, &expected_count);
        uint64_t *got = library_keys(ve, g.p, &got_count);
        if (got_count != expected_count)
            fail_msg("setting %zu (tau_d %g, tau_f %g, k %d, cross %d, mask %d): %u edges, reference %u", c,
                     s->tau_d, s->tau_f, s->k, s->cross, s->masked, got_count, expected_count);
        for (uint32_t e = 0; e < got_count; e++)
            if (got[e] != expected[e])
                fail_msg("setting %zu: edge %u is (%u, %u), reference (%u, %u)", c, e, (uint32_t)(got[e] >> 32),
                         (uint32_t)got[e], (uint32_t)(expected[e] >> 32), (uint32_t)expected[e]);
        int64_t candidates;
        CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_CANDIDATE_COUNT, &candidates));
        assert_int_equal(candidates, expected_count);
        total += got_count;
        free(expected), free(got);
        vebs_vedges_destroy(ve);
    }
    free(mask);
    ref_graph_free(&g);
    return total;
}

/* A bumpy sphere with irregular triangles plus a small separate sphere inside it near the wall: many
 * thresholds give nontrivial sets, within and across components. */
static vebs_mesh *bumpy_spheres(void)
{
    const uint32_t rings = 26, around = 34;
    uint32_t n = 0, tn = 0;
    double *p = malloc(2 * (rings * around + 2) * 3 * sizeof *p);
    uint32_t *tri = malloc(2 * (size_t)rings * around * 6 * sizeof *tri);
    uint64_t seed = 5;
    for (int body = 0; body < 2; body++) {
        double radius = body ? 0.6 : 2.0, cx = body ? 1.1 : 0;
        uint32_t base = n;
        p[3 * n] = cx, p[3 * n + 1] = 0, p[3 * n + 2] = -radius, n++;
        for (uint32_t r = 1; r < rings; r++)
            for (uint32_t a = 0; a < around; a++) {
                double polar = PI * (r + 0.3 * (test_rand_uniform(&seed) - 0.5)) / rings;
                double azimuth = 2 * PI * (a + 0.4 * (test_rand_uniform(&seed) - 0.5)) / around;
                double bump = radius * (1 + (body ? 0 : 0.15 * sin(3 * azimuth) * sin(2 * polar)));
                p[3 * n] = cx + bump * sin(polar) * cos(azimuth);
                p[3 * n + 1] = bump * sin(polar) * sin(azimuth);
                p[3 * n + 2] = -bump * cos(polar);
                n++;
            }
        uint32_t top = n;
        p[3 * n] = cx, p[3 * n + 1] = 0, p[3 * n + 2] = radius, n++;
        for (uint32_t a = 0; a < around; a++) {
            uint32_t a1 = (a + 1) % around;
            tri[3 * tn] = base, tri[3 * tn + 1] = base + 1 + a1, tri[3 * tn + 2] = base + 1 + a, tn++;
            uint32_t last = base + 1 + (rings - 2) * around;
            tri[3 * tn] = top, tri[3 * tn + 1] = last + a, tri[3 * tn + 2] = last + a1, tn++;
        }
        for (uint32_t r = 1; r + 1 < rings; r++)
            for (uint32_t a = 0; a < around; a++) {
                uint32_t a1 = (a + 1) % around;
                uint32_t v00 = base + 1 + (r - 1) * around + a, v01 = base + 1 + (r - 1) * around + a1;
                uint32_t v10 = base + 1 + r * around + a, v11 = base + 1 + r * around + a1;
                tri[3 * tn] = v00, tri[3 * tn + 1] = v01, tri[3 * tn + 2] = v11, tn++;
                tri[3 * tn] = v00, tri[3 * tn + 1] = v11, tri[3 * tn + 2] = v10, tn++;
            }
    }
    vebs_mesh *mesh;
    CHECK_OK(vebs_mesh_create(NULL, p, n, 24, VEBS_TYPE_FLOAT64, tri, tn, 12, &mesh));
    free(p), free(tri);
    return mesh;
}

static void test_reference_synthetic(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    const setting settings[] = {
        {0.5, 2.0, 3, 1, 0}, {0.5, 1.5, 1, 1, 0}, {0.9, 2.0, 5, 1, 0}, {0.9, 3.0, 3, 0, 0},
        {1.6, 2.0, 3, 1, 1}, {1.6, 1.2, 2, 0, 1}, {0.3, 1.05, 64, 1, 0},
    };
    uint64_t total = compare_with_reference(mesh, settings, sizeof settings / sizeof settings[0]);
    assert_true(total > 1000);
    vebs_mesh_destroy(mesh);
    swept tube = double_tube(1.0, 1.3, 2.0, 30, 3, 40);
    const setting tube_settings[] = {{0.4, 2.0, 3, 1, 0}, {0.7, 4.0, 2, 1, 1}, {0.25, 2.0, 3, 1, 0}};
    total = compare_with_reference(tube.mesh, tube_settings, 3);
    assert_true(total > 500);
    swept_free(&tube);
}

/* A slice of the real head: the mouth socket and the first teeth (several components, a real
 * triangulation with quads split into fans). */
static void test_reference_ict_slice(void **state)
{
    (void)state;
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *head = test_load_obj(path);
    const uint32_t ranges[] = {11248, 13293, 17039, 18100};
    vebs_mesh *mesh;
    CHECK_OK(vebs_mesh_subset(head, ranges, 2, NULL, 0, &mesh));
    const setting settings[] = {{1.5, 2.0, 3, 1, 0}, {0.8, 2.0, 1, 1, 0}, {1.0, 3.0, 5, 0, 0}, {1.5, 2.0, 3, 1, 1}};
    uint64_t total = compare_with_reference(mesh, settings, sizeof settings / sizeof settings[0]);
    assert_true(total > 1000);
    vebs_mesh_destroy(mesh);
    vebs_mesh_destroy(head);
    free(path);
}

/* ---- analytic double layers ---------------------------------------------------------------------- */

/* Every profile point s faces point P-1-s across the gap (same sweep step): their distance d is the
 * gap, no vertex of the other layer is nearer, and their edge-path distance is the profile length
 * between them. So the pair is an edge exactly when d < tau_d and that length exceeds tau_f * d, and
 * with tau_d below the gap there are no edges at all (same-layer pairs have g/d < 2 <= tau_f). */
static void check_bands(const swept *s, double gap, const double *tau_fs, size_t count, uint32_t first_layer_end)
{
    uint32_t n;
    double *p = test_positions(s->mesh, &n);
    uint32_t P = s->profile_count, T = s->sweep_count;
    uint32_t *layer_index = malloc(n * sizeof *layer_index); /* profile index of each vertex */
    for (uint32_t i = 0; i < P; i++)
        for (uint32_t t = 0; t < T; t++)
            layer_index[s->index[i * T + t]] = i;
    const double tau_ds[] = {1.4 * gap, 2.5 * gap, 0.9 * gap};
    for (size_t c = 0; c < count; c++)
        for (int dd = 0; dd < 3; dd++) {
            double tau_f = tau_fs[c], tau_d = tau_ds[dd];
            vebs_vedges *ve;
            CHECK_OK(vebs_vedges_create(NULL, s->mesh, &ve));
            CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
            CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, tau_f));
            CHECK_OK(vebs_vedges_detect(ve));
            uint32_t m;
            uint64_t *keys = library_keys(ve, p, &m);
            if (tau_d < gap)
                assert_int_equal(m, 0);
            uint32_t in_band = 0;
            for (uint32_t i = 0; i + 1 < P - 1 - i; i++)
                for (uint32_t t = 0; t < T; t++) {
                    uint32_t a = s->index[i * T + t], b = s->index[(P - 1 - i) * T + t];
                    if (t > 0 && a == s->index[i * T]) /* a pole: one vertex */
                        continue;
                    double d = ref_distance(p, a, b), g = s->arclength[P - 1 - i] - s->arclength[i];
                    if (fabs(g - tau_f * d) < 1e-9 * g)
                        continue; /* on the band's edge to rounding: either answer is right */
                    int expected = d < tau_d && g > tau_f * d;
                    uint64_t k = ref_key(a, b);
                    int found = bsearch(&k, keys, m, sizeof *keys, ref_u64_compare) != NULL;
                    if (found != expected)
                        fail_msg("profile point %u (sweep %u): facing pair (%u, %u) at d %.6g, g %.6g, tau_d %g "
                                 "tau_f %g: expected %s", i, t, a, b, d, g, tau_d, tau_f,
                                 expected ? "an edge" : "no edge");
                    in_band += expected;
                }
            /* No edge joins two vertices of one flat or round layer. */
            for (uint32_t e = 0; e < m; e++) {
                uint32_t ia = layer_index[keys[e] >> 32], ib = layer_index[(uint32_t)keys[e]];
                assert_false(ia <= first_layer_end && ib <= first_layer_end);
                assert_false(ia >= P - 1 - first_layer_end && ib >= P - 1 - first_layer_end);
            }
            if (tau_d > gap)
                assert_true(in_band > 0);
            free(keys);
            vebs_vedges_destroy(ve);
        }
    free(layer_index);
    free(p);
}

static void test_folded_sheet(void **state)
{
    (void)state;
    /* Gap 0.5, fold half circle of 0.25 radius: g = 2 (4 - x) + fold polygon; the band ends where
     * 2 (4 - x) + 0.78 = tau_f * 0.5. */
    swept s = folded_sheet(4.0, 0.5, 40, 12, 12, 0.1);
    const double tau_fs[] = {2.0, 5.0, 9.0, 17.0};
    check_bands(&s, 0.5, tau_fs, 4, 40);
    swept_free(&s);
}

static void test_double_tube(void **state)
{
    (void)state;
    /* Gap 0.3: g = 2 z + 0.3, so the facing pairs are edges above z = (tau_f - 1) 0.15. */
    swept s = double_tube(1.0, 1.3, 2.0, 30, 3, 40);
    const double tau_fs[] = {2.0, 6.0, 12.5};
    check_bands(&s, 0.3, tau_fs, 3, 30);
    swept_free(&s);
}

static void test_pocket_sphere(void **state)
{
    (void)state;
    /* Gap 0.25 between spheres of radius 2 and 1.75; the pocket opens above a polar angle of 0.6. */
    swept s = pocket_sphere(2.0, 0.25, 0.6, 24, 3, 36);
    const double tau_fs[] = {2.0, 8.0, 20.0};
    check_bands(&s, 0.25, tau_fs, 3, 24);
    swept_free(&s);
}

/* ---- thinning -------------------------------------------------------------------------------------- */

/* The procedure transcribed directly (quadratic scans, no grid). */
static uint32_t reference_thin(const vebs_vedges *ve, const double *p, uint32_t n, double r, uint32_t *out)
{
    const uint32_t *start = ve->list_start, *list = ve->list;
    ref_item *order = malloc((n + 1) * sizeof *order);
    uint8_t *excluded = calloc(n, 1), *anchored = calloc(n, 1);
    uint32_t active = 0, count = 0;
    for (uint32_t v = 0; v < n; v++)
        if (start[v + 1] > start[v])
            order[active++] = (ref_item){ve->list_distance[start[v]], v};
    qsort(order, active, sizeof *order, ref_item_compare);
    for (uint32_t a = 0; a < active; a++) {
        uint32_t v = order[a].v;
        if (excluded[v])
            continue;
        uint32_t first = count;
        for (uint32_t s = start[v]; s < start[v + 1]; s++) {
            uint32_t w = list[s];
            if (excluded[w])
                continue;
            int again = 0; /* only with r = 0: the pair was kept from w already */
            for (uint32_t e = 0; e < first; e++)
                again |= out[2 * e] == w && out[2 * e + 1] == v;
            if (!again)
                out[2 * count] = v, out[2 * count + 1] = w, count++;
        }
        anchored[v] = 1;
        for (uint32_t u = 0; u < n && r > 0; u++) {
            int near = ref_distance(p, u, v) < r;
            for (uint32_t e = first; e < count && !near; e++)
                near = ref_distance(p, u, out[2 * e + 1]) < r;
            if (near)
                excluded[u] = 1;
        }
    }
    free(order), free(excluded), free(anchored);
    return count;
}

static void check_spacing(const uint32_t *pairs, uint32_t m, const double *p, double r)
{
    for (uint32_t e = 0; e < m; e++)
        for (uint32_t f = e + 1; f < m; f++) {
            if (pairs[2 * e] == pairs[2 * f])
                continue; /* same anchor */
            for (int x = 0; x < 2; x++)
                for (int y = 0; y < 2; y++)
                    if (ref_distance(p, pairs[2 * e + x], pairs[2 * f + y]) < r)
                        fail_msg("edges %u and %u from anchors %u and %u have endpoints %u and %u closer than %g",
                                 e, f, pairs[2 * e], pairs[2 * f], pairs[2 * e + x], pairs[2 * f + y], r);
        }
}

static void test_thinning(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    uint32_t n;
    double *p = test_positions(mesh, &n);
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_create(NULL, mesh, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0.9));
    CHECK_OK(vebs_vedges_detect(ve));
    uint32_t all_count;
    uint64_t *all = library_keys(ve, p, &all_count);
    assert_true(all_count > 200);
    uint32_t *unthinned = malloc(2 * (size_t)all_count * sizeof *unthinned);
    CHECK_OK(vebs_vedges_copy_pairs(ve, unthinned, all_count));
    uint32_t *expected = malloc((2 * (size_t)all_count + 2) * sizeof *expected);
    uint32_t *got = malloc((2 * (size_t)all_count + 2) * sizeof *got);
    /* Radius 0 of the procedure is the detected set itself, in the same order. */
    assert_int_equal(reference_thin(ve, p, n, 0, expected), all_count);
    assert_memory_equal(expected, unthinned, 2 * (size_t)all_count * sizeof *expected);
    const double radii[] = {0.05, 0.3, 0.8, 2.5};
    uint32_t previous = all_count;
    for (size_t c = 0; c < sizeof radii / sizeof radii[0]; c++) {
        CHECK_OK(vebs_vedges_thin(ve, radii[c]));
        int64_t m, candidates;
        double radius;
        CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
        CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_CANDIDATE_COUNT, &candidates));
        CHECK_OK(vebs_vedges_get_f64(ve, VEBS_VE_THIN_RADIUS, &radius));
        assert_int_equal(candidates, all_count);
        assert_true(radius == radii[c]);
        assert_true(m > 0 && m <= previous);
        previous = (uint32_t)m;
        CHECK_OK(vebs_vedges_copy_pairs(ve, got, (uint32_t)m));
        assert_int_equal(reference_thin(ve, p, n, radii[c], expected), m);
        assert_memory_equal(expected, got, 2 * (size_t)m * sizeof *got);
        check_spacing(got, (uint32_t)m, p, radii[c]);
        for (int64_t e = 0; e < m; e++) { /* a subset of the detected set */
            uint64_t k = ref_key(got[2 * e], got[2 * e + 1]);
            assert_non_null(bsearch(&k, all, all_count, sizeof *all, ref_u64_compare));
        }
    }
    /* Thinning again from scratch does not depend on the earlier thinning; 0 restores. */
    CHECK_OK(vebs_vedges_thin(ve, 0));
    int64_t m;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    assert_int_equal(m, all_count);
    CHECK_OK(vebs_vedges_copy_pairs(ve, got, all_count));
    assert_memory_equal(got, unthinned, 2 * (size_t)all_count * sizeof *got);
    free(all), free(unthinned), free(expected), free(got), free(p);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(mesh);
}

/* Host pairs can be thinned too: every partner is a candidate. */
static void test_thin_host_pairs(void **state)
{
    (void)state;
    swept s = double_tube(1.0, 1.3, 2.0, 30, 3, 40);
    uint32_t n;
    double *p = test_positions(s.mesh, &n);
    uint32_t P = s.profile_count, T = s.sweep_count, m = 0;
    uint32_t *pairs = malloc(2 * (size_t)P * T * sizeof *pairs);
    for (uint32_t i = 0; i < 25; i++) /* the facing pairs of the upper tube, anchors on the outer wall */
        for (uint32_t t = 0; t < T; t++)
            pairs[2 * m] = s.index[(P - 1 - i) * T + t], pairs[2 * m + 1] = s.index[i * T + t], m++;
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_from_pairs(NULL, s.mesh, pairs, m, &ve));
    uint32_t *got = malloc(2 * (size_t)m * sizeof *got);
    CHECK_OK(vebs_vedges_copy_pairs(ve, got, m));
    assert_memory_equal(got, pairs, 2 * (size_t)m * sizeof *got); /* kept as given, anchor first */
    CHECK_OK(vebs_vedges_thin(ve, 0.5));
    int64_t thinned;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &thinned));
    assert_true(thinned > 0 && thinned < m);
    CHECK_OK(vebs_vedges_copy_pairs(ve, got, (uint32_t)thinned));
    uint32_t *expected = malloc(2 * (size_t)m * sizeof *expected);
    assert_int_equal(reference_thin(ve, p, n, 0.5, expected), thinned);
    assert_memory_equal(expected, got, 2 * (size_t)thinned * sizeof *got);
    check_spacing(got, (uint32_t)thinned, p, 0.5);
    CHECK_OK(vebs_vedges_thin(ve, 0));
    CHECK_OK(vebs_vedges_copy_pairs(ve, got, m));
    assert_memory_equal(got, pairs, 2 * (size_t)m * sizeof *got);
    free(pairs), free(got), free(expected), free(p);
    vebs_vedges_destroy(ve);
    swept_free(&s);
}

/* ---- threads, progress, cancellation --------------------------------------------------------------- */

static void detect_with_threads(const vebs_mesh *source, int32_t threads, uint32_t **pairs, double **lengths,
                                int64_t *count)
{
    vebs_context *ctx;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads));
    uint32_t n;
    double *p = test_positions(source, &n);
    int64_t faces;
    CHECK_OK(vebs_mesh_get_i64(source, VEBS_MESH_TRIANGLE_COUNT, &faces));
    uint32_t *tri = malloc(3 * (size_t)faces * sizeof *tri);
    CHECK_OK(vebs_mesh_copy_triangles(source, tri, (uint32_t)faces));
    vebs_mesh *mesh;
    CHECK_OK(vebs_mesh_create(ctx, p, n, 24, VEBS_TYPE_FLOAT64, tri, (uint32_t)faces, 12, &mesh));
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_create(ctx, mesh, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 1.2));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, count));
    *pairs = malloc((2 * (size_t)*count + 1) * sizeof **pairs);
    *lengths = malloc(((size_t)*count + 1) * sizeof **lengths);
    CHECK_OK(vebs_vedges_copy_pairs(ve, *pairs, (uint32_t)*count));
    CHECK_OK(vebs_vedges_copy_lengths(ve, *lengths, (uint32_t)*count));
    /* Handles may go in any order: the set keeps mesh and context alive. */
    vebs_context_destroy(ctx);
    vebs_mesh_destroy(mesh);
    vebs_vedges_destroy(ve);
    free(p), free(tri);
}

static void test_thread_count_independent(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    uint32_t *pairs1, *pairs;
    double *lengths1, *lengths;
    int64_t count1, count;
    detect_with_threads(mesh, 1, &pairs1, &lengths1, &count1);
    assert_true(count1 > 500);
    const int32_t threads[] = {2, 3, 8};
    for (int t = 0; t < 3; t++) {
        detect_with_threads(mesh, threads[t], &pairs, &lengths, &count);
        assert_int_equal(count, count1);
        assert_memory_equal(pairs, pairs1, 2 * (size_t)count * sizeof *pairs);
        assert_memory_equal(lengths, lengths1, (size_t)count * sizeof *lengths);
        free(pairs), free(lengths);
    }
    free(pairs1), free(lengths1);
    vebs_mesh_destroy(mesh);
}

typedef struct {
    pthread_t caller;
    int calls, wrong_thread, wrong_stage;
    double last;
    int decreasing;
    int cancel_after; /* cancel on this call (0 = never; -1 = on the final report of detection) */
} progress_log;

static int32_t on_progress(void *user, int32_t stage, double fraction)
{
    progress_log *log = user;
    log->calls++;
    log->wrong_thread += !pthread_equal(pthread_self(), log->caller);
    log->wrong_stage += stage != VEBS_STAGE_DETECT && stage != VEBS_STAGE_THIN;
    if (stage == VEBS_STAGE_DETECT) {
        log->decreasing += fraction < log->last;
        log->last = fraction;
    }
    if (log->cancel_after < 0)
        return stage == VEBS_STAGE_DETECT && fraction == 1.0;
    return log->cancel_after && log->calls >= log->cancel_after;
}

static void test_progress_and_cancel(void **state)
{
    (void)state;
    vebs_context *ctx;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 2));
    vebs_mesh *base = bumpy_spheres();
    uint32_t n;
    double *p = test_positions(base, &n);
    int64_t faces;
    CHECK_OK(vebs_mesh_get_i64(base, VEBS_MESH_TRIANGLE_COUNT, &faces));
    uint32_t *tri = malloc(3 * (size_t)faces * sizeof *tri);
    CHECK_OK(vebs_mesh_copy_triangles(base, tri, (uint32_t)faces));
    vebs_mesh *mesh;
    CHECK_OK(vebs_mesh_create(ctx, p, n, 24, VEBS_TYPE_FLOAT64, tri, (uint32_t)faces, 12, &mesh));
    progress_log log = {pthread_self(), 0, 0, 0, 0, 0, 0};
    CHECK_OK(vebs_context_set_progress(ctx, on_progress, &log));
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_create(ctx, mesh, &ve));
    CHECK_OK(vebs_vedges_detect(ve));
    assert_true(log.calls >= 3);
    assert_int_equal(log.wrong_thread, 0);
    assert_int_equal(log.wrong_stage, 0);
    assert_int_equal(log.decreasing, 0);
    assert_true(log.last == 1.0);
    int64_t before;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &before));
    assert_true(before > 0);
    /* Cancel at the first, a middle and the last report: the set stays as it was. */
    const int cancel_at[] = {1, 2, -1};
    for (int c = 0; c < 3; c++) {
        log = (progress_log){pthread_self(), 0, 0, 0, 0, 0, cancel_at[c]};
        CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0.3));
        assert_int_equal(vebs_vedges_detect(ve), VEBS_ERROR_CANCELLED);
        assert_true(strstr(vebs_last_error_message(), "cancel") != NULL);
        int64_t after;
        CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &after));
        assert_int_equal(after, before);
        log = (progress_log){pthread_self(), 0, 0, 0, 0, 0, 1};
        assert_int_equal(vebs_vedges_thin(ve, 0.5), VEBS_ERROR_CANCELLED);
        CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &after));
        assert_int_equal(after, before);
    }
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(mesh);
    vebs_mesh_destroy(base);
    vebs_context_destroy(ctx);
    free(p), free(tri);
}

/* ---- the bounded Dijkstra ------------------------------------------------------------------------ */

static void test_bounded_dijkstra(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    ref_graph g = graph_of(mesh);
    double *length, *reference = malloc(g.n * sizeof *reference);
    ref_item *heap = malloc(((size_t)g.start[g.n] + 1) * sizeof *heap);
    CHECK_OK(vebs__edge_lengths(vebs__default_context(), mesh, &length));
    vebs__geodesic geo;
    CHECK_OK(vebs__geodesic_init(vebs__default_context(), mesh, length, &geo));
    const double bounds[] = {0.3, 1.0, 4.0, INFINITY};
    for (uint32_t s = 0; s < g.n; s += 97)
        for (int b = 0; b < 4; b++) {
            ref_dijkstra(&g, s, reference, heap);
            vebs__geodesic_start(&geo, s, bounds[b]);
            double last = 0;
            uint32_t settled = 0;
            for (;;) {
                double front = vebs__geodesic_front(&geo);
                uint32_t v = vebs__geodesic_settle(&geo);
                if (v == UINT32_MAX) {
                    assert_true(front == INFINITY);
                    break;
                }
                assert_true(front == reference[v]); /* settles in order, at the true distance */
                assert_true(front >= last);
                assert_true(vebs__geodesic_settled(&geo, v) == reference[v]);
                last = front;
                settled++;
            }
            uint32_t within = 0;
            for (uint32_t v = 0; v < g.n; v++) {
                /* Everything within the bound is settled; nothing beyond it or in another component. */
                int reachable = reference[v] <= bounds[b] && reference[v] != INFINITY;
                within += reachable;
                assert_true((vebs__geodesic_settled(&geo, v) != INFINITY) == reachable);
            }
            assert_int_equal(settled, within);
        }
    vebs__geodesic_free(&geo);
    vebs__free(vebs__default_context(), length);
    free(reference), free(heap);
    ref_graph_free(&g);
    vebs_mesh_destroy(mesh);
}

/* ---- queries, file, bad input -------------------------------------------------------------------- */

static void test_queries(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    uint32_t n;
    double *p = test_positions(mesh, &n);
    uint32_t *components = malloc(n * sizeof *components);
    CHECK_OK(vebs_mesh_copy_components(mesh, components, n));
    vebs_vedges *ve;
    CHECK_OK(vebs_vedges_create(NULL, mesh, &ve));
    int64_t m;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    assert_int_equal(m, 0); /* empty until detection, and thinning an empty set keeps it empty */
    CHECK_OK(vebs_vedges_thin(ve, 0.5));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    assert_int_equal(m, 0);
    double tau_d, tau_f, lo, hi;
    int32_t k, cross;
    CHECK_OK(vebs_vedges_get_f64(ve, VEBS_VE_TAU_D, &tau_d));
    CHECK_OK(vebs_vedges_get_f64(ve, VEBS_VE_TAU_F, &tau_f));
    CHECK_OK(vebs_vedges_get_i32(ve, VEBS_VE_PER_VERTEX, &k));
    CHECK_OK(vebs_vedges_get_i32(ve, VEBS_VE_CROSS_COMPONENTS, &cross));
    assert_true(tau_d == 1.5 && tau_f == 2.0 && k == 3 && cross == 1);
    CHECK_OK(vebs_vedges_bounds_f64(VEBS_VE_TAU_F, &lo, &hi));
    assert_true(lo > 1 && lo < 1 + 1e-15 && hi > 1e300);
    CHECK_OK(vebs_vedges_bounds_f64(VEBS_VE_PER_VERTEX, &lo, &hi));
    assert_true(lo == 1 && hi == 64);
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0.9));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    uint32_t *pairs = malloc(2 * (size_t)m * sizeof *pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    /* Flags and the vertex count from the pairs. */
    uint8_t *flags = malloc(n), *expected = calloc(n, 1);
    CHECK_OK(vebs_vedges_copy_vertex_flags(ve, flags, n));
    uint32_t endpoints = 0;
    for (int64_t e = 0; e < 2 * m; e++)
        expected[pairs[e]] = 1;
    for (uint32_t v = 0; v < n; v++)
        endpoints += expected[v];
    assert_memory_equal(flags, expected, n);
    int64_t vertex_count;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_VERTEX_COUNT, &vertex_count));
    assert_int_equal(vertex_count, endpoints);
    /* Counts by component (NULL labels) and by custom labels. */
    uint64_t counts[4], manual[4] = {0};
    CHECK_OK(vebs_vedges_count_by_label(ve, NULL, n, 2, counts));
    for (int64_t e = 0; e < m; e++) {
        uint32_t a = components[pairs[2 * e]], b = components[pairs[2 * e + 1]];
        manual[(a < b ? a : b) * 2 + (a < b ? b : a)]++;
    }
    assert_memory_equal(counts, manual, sizeof counts);
    assert_true(counts[0 * 2 + 1] > 0 && counts[1 * 2 + 0] == 0);
    int32_t *labels = malloc(n * sizeof *labels);
    for (uint32_t v = 0; v < n; v++)
        labels[v] = p[3 * v + 2] > 0; /* upper and lower halves */
    memset(manual, 0, sizeof manual);
    CHECK_OK(vebs_vedges_count_by_label(ve, labels, n, 2, counts));
    for (int64_t e = 0; e < m; e++) {
        int32_t a = labels[pairs[2 * e]], b = labels[pairs[2 * e + 1]];
        manual[(a < b ? a : b) * 2 + (a < b ? b : a)]++;
    }
    assert_memory_equal(counts, manual, sizeof counts);
    labels[7] = 2;
    assert_int_equal(vebs_vedges_count_by_label(ve, labels, n, 2, counts), VEBS_ERROR_OUT_OF_RANGE);
    assert_true(strstr(vebs_last_error_message(), "vertex 7") != NULL);
    assert_int_equal(vebs_vedges_count_by_label(ve, labels, n - 1, 3, counts), VEBS_ERROR_MISMATCH);
    /* Buffers too small. */
    assert_int_equal(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m - 1), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(vebs_vedges_copy_vertex_flags(ve, flags, n - 1), VEBS_ERROR_BUFFER_TOO_SMALL);
    /* Ranges: the same as the mask they describe. */
    const uint32_t ranges[] = {0, 400, 900, n - 1};
    CHECK_OK(vebs_vedges_set_ranges(ve, ranges, 2));
    CHECK_OK(vebs_vedges_detect(ve));
    int64_t ranged;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &ranged));
    uint32_t *ranged_pairs = malloc(2 * (size_t)ranged * sizeof *ranged_pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, ranged_pairs, (uint32_t)ranged));
    for (int64_t e = 0; e < 2 * ranged; e++)
        assert_false(ranged_pairs[e] > 400 && ranged_pairs[e] < 900);
    uint8_t *mask = malloc(n);
    for (uint32_t v = 0; v < n; v++)
        mask[v] = v <= 400 || v >= 900 ? 3 : 0; /* any nonzero byte counts */
    CHECK_OK(vebs_vedges_set_mask(ve, mask, n));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    assert_int_equal(m, ranged);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)m));
    assert_memory_equal(pairs, ranged_pairs, 2 * (size_t)m * sizeof *pairs);
    CHECK_OK(vebs_vedges_set_mask(ve, NULL, 0)); /* cleared */
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    assert_true(m > ranged);
    free(pairs), free(flags), free(expected), free(labels), free(ranged_pairs), free(mask), free(p), free(components);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(mesh);
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void test_edges_file(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    vebs_vedges *ve, *back;
    CHECK_OK(vebs_vedges_create(NULL, mesh, &ve));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0.9));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_thin(ve, 0.2));
    char *path = test_tmp_path("edges.txt");
    CHECK_OK(vebs_vedges_write(ve, path));
    CHECK_OK(vebs_vedges_read(NULL, mesh, path, &back));
    int64_t m, m2;
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
    CHECK_OK(vebs_vedges_get_i64(back, VEBS_VE_EDGE_COUNT, &m2));
    assert_int_equal(m, m2);
    uint32_t *a = malloc(2 * (size_t)m * sizeof *a), *b = malloc(2 * (size_t)m * sizeof *b);
    double *la = malloc((size_t)m * sizeof *la), *lb = malloc((size_t)m * sizeof *lb);
    CHECK_OK(vebs_vedges_copy_pairs(ve, a, (uint32_t)m));
    CHECK_OK(vebs_vedges_copy_pairs(back, b, (uint32_t)m));
    CHECK_OK(vebs_vedges_copy_lengths(ve, la, (uint32_t)m));
    CHECK_OK(vebs_vedges_copy_lengths(back, lb, (uint32_t)m));
    assert_memory_equal(a, b, 2 * (size_t)m * sizeof *a);
    assert_memory_equal(la, lb, (size_t)m * sizeof *la);
    vebs_vedges_destroy(back);
    /* The header names the parameters. */
    FILE *f = fopen(path, "rb");
    char text[4096];
    size_t got = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[got] = '\0';
    assert_non_null(strstr(text, "# tau_d 0.9\n"));
    assert_non_null(strstr(text, "# tau_f 2\n"));
    assert_non_null(strstr(text, "# per_vertex 3\n"));
    assert_non_null(strstr(text, "# thin_radius 0.2\n"));
    /* Malformed files name their line. */
    char header[64];
    int64_t n;
    CHECK_OK(vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n));
    snprintf(header, sizeof header, "# vertices %lld\n0 1\n\n2 x\n", (long long)n);
    write_text(path, header);
    assert_int_equal(vebs_vedges_read(NULL, mesh, path, &back), VEBS_ERROR_PARSE);
    assert_non_null(strstr(vebs_last_error_message(), "line 4"));
    assert_null(back);
    write_text(path, "0 1 2\n");
    assert_int_equal(vebs_vedges_read(NULL, mesh, path, &back), VEBS_ERROR_PARSE);
    write_text(path, "0 1\n5 999999\n");
    assert_int_equal(vebs_vedges_read(NULL, mesh, path, &back), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "line 2"));
    write_text(path, "0 -1\n");
    assert_int_equal(vebs_vedges_read(NULL, mesh, path, &back), VEBS_ERROR_OUT_OF_RANGE);
    write_text(path, "# vertices 12\n0 1\n");
    assert_int_equal(vebs_vedges_read(NULL, mesh, path, &back), VEBS_ERROR_MISMATCH);
    write_text(path, "0 5\n5 0\n");
    assert_int_equal(vebs_vedges_read(NULL, mesh, path, &back), VEBS_ERROR_INVALID_ARGUMENT);
    write_text(path, "# nothing but comments\n\n");
    CHECK_OK(vebs_vedges_read(NULL, mesh, path, &back));
    CHECK_OK(vebs_vedges_get_i64(back, VEBS_VE_EDGE_COUNT, &m2));
    assert_int_equal(m2, 0);
    vebs_vedges_destroy(back);
    char *missing = test_tmp_path("no/such/edges.txt");
    assert_int_equal(vebs_vedges_read(NULL, mesh, missing, &back), VEBS_ERROR_IO);
    assert_int_equal(vebs_vedges_write(ve, missing), VEBS_ERROR_IO);
    free(missing), free(path), free(a), free(b), free(la), free(lb);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(mesh);
}

static void test_bad_input(void **state)
{
    (void)state;
    vebs_mesh *mesh = bumpy_spheres();
    uint32_t n;
    double *p = test_positions(mesh, &n);
    vebs_vedges *ve = NULL, *other = NULL;
    assert_int_equal(vebs_vedges_create(NULL, NULL, &ve), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_create(NULL, mesh, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_vedges_create(NULL, mesh, &ve));
    /* Thresholds. */
    const double bad_tau_f[] = {1.0, 0.5, -2, 0};
    for (int i = 0; i < 4; i++) {
        assert_int_equal(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, bad_tau_f[i]), VEBS_ERROR_INVALID_ARGUMENT);
        assert_non_null(strstr(vebs_last_error_message(), "TAU_F"));
    }
    assert_int_equal(vebs_vedges_set_f64(ve, VEBS_VE_TAU_F, NAN), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, INFINITY), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, 0), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_set_i32(ve, VEBS_VE_PER_VERTEX, 65), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_set_i32(ve, VEBS_VE_CROSS_COMPONENTS, 2), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_set_i32(ve, VEBS_VE_TAU_D, 2), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_vedges_set_f64(ve, VEBS_VE_PER_VERTEX, 2), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_vedges_set_f64(ve, 999, 2), VEBS_ERROR_UNKNOWN_KEY);
    double x;
    int32_t i32;
    int64_t i64;
    assert_int_equal(vebs_vedges_get_f64(ve, VEBS_VE_EDGE_COUNT, &x), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_vedges_get_i32(ve, 77, &i32), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_vedges_get_i64(ve, VEBS_VE_TAU_D, &i64), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_vedges_get_i64(NULL, VEBS_VE_EDGE_COUNT, &i64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_bounds_f64(123, &x, &x), VEBS_ERROR_UNKNOWN_KEY);
    /* Rejected settings leave the old values. */
    double tau_f;
    CHECK_OK(vebs_vedges_get_f64(ve, VEBS_VE_TAU_F, &tau_f));
    assert_true(tau_f == 2.0);
    /* Masks and ranges. */
    uint8_t *mask = calloc(n + 1, 1);
    assert_int_equal(vebs_vedges_set_mask(ve, mask, n - 1), VEBS_ERROR_MISMATCH);
    assert_int_equal(vebs_vedges_set_mask(ve, mask, n + 1), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "mask"));
    const uint32_t bad_ranges[] = {5, 3};
    const uint32_t past_end[] = {0, 10, 20, n};
    assert_int_equal(vebs_vedges_set_ranges(ve, bad_ranges, 1), VEBS_ERROR_OUT_OF_RANGE);
    assert_int_equal(vebs_vedges_set_ranges(ve, past_end, 2), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "range 1"));
    assert_int_equal(vebs_vedges_set_ranges(ve, past_end, 0), VEBS_ERROR_EMPTY);
    assert_int_equal(vebs_vedges_set_ranges(ve, NULL, 1), VEBS_ERROR_INVALID_ARGUMENT);
    /* An all-zero mask is legal and gives no edges. */
    CHECK_OK(vebs_vedges_set_mask(ve, mask, n));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &i64));
    assert_int_equal(i64, 0);
    assert_int_equal(vebs_vedges_thin(ve, -1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_thin(ve, NAN), VEBS_ERROR_NON_FINITE);
    assert_int_equal(vebs_vedges_detect(NULL), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_thin(NULL, 1), VEBS_ERROR_INVALID_ARGUMENT);
    /* Host pairs: out of range, self, repeated (either order), coincident, NULL. */
    const uint32_t out_of_range[] = {0, 1, 2, n};
    const uint32_t self[] = {0, 1, 4, 4};
    const uint32_t repeated[] = {0, 1, 3, 9, 1, 0};
    assert_int_equal(vebs_vedges_from_pairs(NULL, mesh, out_of_range, 2, &other), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "pair 1"));
    assert_null(other);
    assert_int_equal(vebs_vedges_from_pairs(NULL, mesh, self, 2, &other), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "itself"));
    assert_int_equal(vebs_vedges_from_pairs(NULL, mesh, repeated, 3, &other), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "twice"));
    assert_int_equal(vebs_vedges_from_pairs(NULL, mesh, NULL, 3, &other), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_from_pairs(NULL, NULL, self, 1, &other), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_from_pairs(NULL, mesh, self, 1, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_vedges_from_pairs(NULL, mesh, NULL, 0, &other)); /* an empty set is fine */
    vebs_vedges_destroy(other);
    /* A mesh with two vertices at one place (a seam): the pair has no direction. */
    const double seam[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -1, 0};
    const uint32_t seam_tri[] = {0, 1, 2, 3, 5, 4};
    vebs_mesh *seamed;
    CHECK_OK(vebs_mesh_create(NULL, seam, 6, 24, VEBS_TYPE_FLOAT64, seam_tri, 2, 12, &seamed));
    const uint32_t coincident[] = {0, 3};
    assert_int_equal(vebs_vedges_from_pairs(NULL, seamed, coincident, 1, &other), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "same position"));
    /* ...and detection never pairs them (d = 0), though g is infinite. */
    vebs_vedges *seam_ve;
    CHECK_OK(vebs_vedges_create(NULL, seamed, &seam_ve));
    CHECK_OK(vebs_vedges_detect(seam_ve));
    uint32_t seam_pairs[64];
    CHECK_OK(vebs_vedges_get_i64(seam_ve, VEBS_VE_EDGE_COUNT, &i64));
    CHECK_OK(vebs_vedges_copy_pairs(seam_ve, seam_pairs, 32));
    for (int64_t e = 0; e < i64; e++)
        assert_true(ref_key(seam_pairs[2 * e], seam_pairs[2 * e + 1]) != ref_key(0, 3) &&
                    ref_key(seam_pairs[2 * e], seam_pairs[2 * e + 1]) != ref_key(1, 4));
    assert_true(i64 > 0); /* the two triangles' other vertices are close and in different components */
    vebs_vedges_destroy(seam_ve);
    vebs_mesh_destroy(seamed);
    /* Estimates. */
    assert_int_equal(vebs_vedges_estimate_tau_d(mesh, 0, n, &x), VEBS_ERROR_OUT_OF_RANGE);
    assert_int_equal(vebs_vedges_estimate_tau_d(mesh, 3, 3, &x), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_vedges_estimate_tau_d(mesh, 3, 4, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_vedges_estimate_tau_d(mesh, 3, 400, &x));
    assert_true(x == 1.25 * ref_distance(p, 3, 400));
    assert_int_equal(vebs_vedges_estimate_tau_d_auto(NULL, &x), VEBS_ERROR_INVALID_ARGUMENT);
    vebs_vedges_destroy(NULL); /* no-op */
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(mesh);
    free(mask), free(p);
}

/* ---- allocation failures ------------------------------------------------------------------------ */

/* Every allocation of detection, thinning, host pairs and the edges file may fail: the call then
 * reports VEBS_ERROR_OUT_OF_MEMORY, leaves the set usable, and nothing leaks. */
static void test_allocation_failures(void **state)
{
    (void)state;
    swept tube = double_tube(1.0, 1.3, 2.0, 12, 2, 16);
    char *path = test_tmp_path("oom_edges.txt");
    const uint32_t pairs[] = {0, 50, 3, 60};
    long failures = 0;
    for (long fail_at = 0;; fail_at++) {
        test_allocator a;
        test_allocator_init(&a, fail_at);
        vebs_context *ctx = test_allocator_context(&a, 2);
        vebs_vedges *ve = NULL, *host = NULL, *read = NULL;
        int32_t status[6];
        status[0] = vebs_vedges_create(ctx, tube.mesh, &ve);
        status[1] = ve ? vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, 0.5) : VEBS_OK;
        status[2] = ve ? vebs_vedges_detect(ve) : VEBS_OK;
        status[3] = ve ? vebs_vedges_thin(ve, 0.3) : VEBS_OK;
        status[4] = vebs_vedges_from_pairs(ctx, tube.mesh, pairs, 2, &host);
        status[5] = host && vebs_vedges_write(host, path) == VEBS_OK ? vebs_vedges_read(ctx, tube.mesh, path, &read)
                                                                     : VEBS_OK;
        int failed = 0;
        for (int c = 0; c < 6; c++) {
            if (status[c] != VEBS_OK && status[c] != VEBS_ERROR_OUT_OF_MEMORY)
                fail_msg("allocation %ld failing: step %d returned %s: %s", fail_at, c, vebs_status_string(status[c]),
                         vebs_last_error_message());
            failed |= status[c] != VEBS_OK;
        }
        if (ve) { /* still answers queries */
            int64_t m;
            CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &m));
        }
        vebs_vedges_destroy(read);
        vebs_vedges_destroy(host);
        vebs_vedges_destroy(ve);
        vebs_context_destroy(ctx);
        if (a.live != 0)
            fail_msg("allocation %ld failing: %ld blocks live after destroying everything", fail_at, a.live);
        failures += failed;
        if (a.calls <= fail_at) /* every allocation has had its turn to fail */
            break;
    }
    assert_true(failures > 10);
    free(path);
    swept_free(&tube);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reference_synthetic),
        cmocka_unit_test(test_reference_ict_slice),
        cmocka_unit_test(test_folded_sheet),
        cmocka_unit_test(test_double_tube),
        cmocka_unit_test(test_pocket_sphere),
        cmocka_unit_test(test_thinning),
        cmocka_unit_test(test_thin_host_pairs),
        cmocka_unit_test(test_thread_count_independent),
        cmocka_unit_test(test_progress_and_cancel),
        cmocka_unit_test(test_bounded_dijkstra),
        cmocka_unit_test(test_queries),
        cmocka_unit_test(test_edges_file),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
