/* Deformation gradients: frames with the fourth vertex, 3x3 inversion, S = I + (V' - V) V^-1 against
 * affine maps, collapsed deformed triangles and their limit, degenerate rest triangles, the gradient
 * operator against the projected gradient of a linear function, per-vertex means (zero where no
 * triangle counts), and the vertex-corner incidence against brute force. */
#include "common.h"

#include "base/core.h"
#include "geometry/gradients.h"
#include "geometry/incidence.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void random_point(uint64_t *rng, double *p)
{
    for (int c = 0; c < 3; c++)
        p[c] = 2 * test_rand_uniform(rng) - 1;
}

static void mat_vec(const double *m, const double *v, double *out)
{
    for (int r = 0; r < 3; r++)
        out[r] = m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
}

static void cross(const double *a, const double *b, double *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static double norm(const double *v) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

static void test_frame(void **state)
{
    (void)state;
    uint64_t rng = 7;
    for (int trial = 0; trial < 100; trial++) {
        double p[9], frame[9];
        const uint32_t tri[3] = {0, 1, 2};
        for (int i = 0; i < 3; i++)
            random_point(&rng, p + 3 * i);
        vebs__frame(p, tri, frame);
        double e1[3], e2[3], c[3], f[3];
        for (int k = 0; k < 3; k++)
            e1[k] = p[3 + k] - p[k], e2[k] = p[6 + k] - p[k], f[k] = frame[3 * k + 2];
        cross(e1, e2, c);
        for (int k = 0; k < 3; k++) {
            assert_true(frame[3 * k] == e1[k]);
            assert_true(frame[3 * k + 1] == e2[k]);
            /* v4 - v1 = c / sqrt(|c|): along the normal, length sqrt(|c|) = sqrt(2 area). */
            assert_true(fabs(f[k] - c[k] / sqrt(norm(c))) <= 1e-14);
        }
        assert_true(fabs(norm(f) - sqrt(norm(c))) <= 1e-13);
    }
    /* A collapsed triangle: the limit v4 = v1. */
    const double point[9] = {1, 2, 3, 1, 2, 3, 1, 2, 3};
    const uint32_t tri[3] = {0, 1, 2};
    double frame[9];
    vebs__frame(point, tri, frame);
    for (int k = 0; k < 9; k++)
        assert_true(frame[k] == 0);
}

static void test_invert(void **state)
{
    (void)state;
    uint64_t rng = 11;
    for (int trial = 0; trial < 200; trial++) {
        double m[9], inv[9];
        for (int k = 0; k < 9; k++)
            m[k] = 2 * test_rand_uniform(&rng) - 1;
        assert_int_equal(vebs__invert3(m, inv), 1);
        /* M M^-1 = I, relative to the condition of M. */
        double mnorm = 0, inorm = 0;
        for (int k = 0; k < 9; k++)
            mnorm += m[k] * m[k], inorm += inv[k] * inv[k];
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                double s = 0;
                for (int k = 0; k < 3; k++)
                    s += m[3 * r + k] * inv[3 * k + c];
                assert_true(fabs(s - (r == c)) <= 1e-13 * sqrt(mnorm * inorm));
            }
    }
    const double singular[9] = {1, 2, 3, 2, 4, 6, 0, 1, 1};
    double inv[9] = {42};
    assert_int_equal(vebs__invert3(singular, inv), 0);
    assert_true(inv[0] == 42);
}

/* S = I + (S - I), the offset formed from the frame change with rest positions `rest` (3 vertices). */
static void gradient_of(const double *rest, const double *q, const double *inverse, double *s)
{
    const uint32_t tri[3] = {0, 1, 2};
    double frame[9], fourth[3], d[9];
    vebs__frame(rest, tri, frame);
    for (int r = 0; r < 3; r++)
        fourth[r] = frame[3 * r + 2];
    for (int i = 0; i < 9; i++)
        d[i] = q[i] - rest[i];
    vebs__gradient_offset(q, d, tri, fourth, inverse, s);
    s[0] += 1, s[4] += 1, s[8] += 1;
}

/* A similarity map (rotation, uniform scale) carries the fourth vertex along, so S = A exactly; a
 * general linear map gives S with S e1 = A e1, S e2 = A e2, S f = f' (the deformed frame's fourth
 * vertex). */
static void test_deformation_gradient(void **state)
{
    (void)state;
    uint64_t rng = 13;
    const uint32_t tri[3] = {0, 1, 2};
    for (int trial = 0; trial < 100; trial++) {
        double p[9], q[9], frame[9], inverse[9], s[9];
        for (int i = 0; i < 3; i++)
            random_point(&rng, p + 3 * i);
        vebs__frame(p, tri, frame);
        assert_int_equal(vebs__invert3(frame, inverse), 1);
        /* Rotation about a random axis times a scale, plus a translation. */
        double axis[3], angle = 6.28 * test_rand_uniform(&rng), scale = 0.5 + test_rand_uniform(&rng), t[3];
        random_point(&rng, axis);
        random_point(&rng, t);
        double l = norm(axis);
        for (int k = 0; k < 3; k++)
            axis[k] /= l;
        double cs = cos(angle), sn = sin(angle), a[9];
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                double cross_term = 0;
                if (r != c) {
                    int k = 3 - r - c;
                    double sign = ((r + 1) % 3 == c) ? -1 : 1;
                    cross_term = sign * axis[k] * sn;
                }
                a[3 * r + c] = scale * ((r == c) * cs + (1 - cs) * axis[r] * axis[c] + cross_term);
            }
        for (int i = 0; i < 3; i++) {
            mat_vec(a, p + 3 * i, q + 3 * i);
            for (int k = 0; k < 3; k++)
                q[3 * i + k] += t[k];
        }
        gradient_of(p, q, inverse, s);
        for (int k = 0; k < 9; k++)
            assert_true(fabs(s[k] - a[k]) <= 1e-10);
        /* A general linear map. */
        for (int k = 0; k < 9; k++)
            a[k] = 2 * test_rand_uniform(&rng) - 1;
        for (int i = 0; i < 3; i++)
            mat_vec(a, p + 3 * i, q + 3 * i);
        gradient_of(p, q, inverse, s);
        double deformed[9];
        vebs__frame(q, tri, deformed);
        for (int col = 0; col < 3; col++) {
            double v[3] = {frame[col], frame[3 + col], frame[6 + col]}, sv[3];
            mat_vec(s, v, sv);
            for (int k = 0; k < 3; k++)
                assert_true(fabs(sv[k] - deformed[3 * k + col]) <= 1e-10 * (1 + norm(sv)));
        }
    }
}

/* A deformed triangle shrinking to a point or a segment: S stays finite and tends to its value at the
 * collapse (v4' = v1'). */
static void test_collapsed(void **state)
{
    (void)state;
    const uint32_t tri[3] = {0, 1, 2};
    const double rest[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    double frame[9], inverse[9];
    vebs__frame(rest, tri, frame);
    assert_int_equal(vebs__invert3(frame, inverse), 1);
    double at_zero[9], near_zero[9];
    for (int kind = 0; kind < 2; kind++) {
        for (int step = 0; step < 2; step++) {
            double lambda = step ? 1e-12 : 0;
            /* kind 0: shrink to the point (2, 2, 2); kind 1: flatten onto the x axis. */
            double q[9];
            for (int i = 0; i < 3; i++)
                for (int k = 0; k < 3; k++)
                    q[3 * i + k] = kind == 0 ? 2 + lambda * rest[3 * i + k] : (k == 1 ? lambda : 1) * rest[3 * i + k];
            gradient_of(rest, q, inverse, step ? near_zero : at_zero);
        }
        for (int k = 0; k < 9; k++) {
            assert_true(isfinite(at_zero[k]));
            assert_true(fabs(at_zero[k] - near_zero[k]) <= 1e-5);
            /* Collapsing to a point maps every frame column to zero. */
            if (kind == 0)
                assert_true(at_zero[k] == 0);
        }
    }
}

static void test_rest_frames_degenerate(void **state)
{
    (void)state;
    /* Four triangles: three regular, one with collinear vertices, one repeating a vertex. */
    const double p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 2, 0, 0, 0, 0, 1};
    const uint32_t t[] = {0, 1, 2, 1, 3, 2, 0, 1, 4, 2, 2, 5, 0, 2, 5};
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create(NULL, p, 6, 24, VEBS_TYPE_FLOAT64, t, 5, 12, &mesh));
    double inverse[45];
    uint8_t degenerate[5];
    uint32_t count = vebs__rest_inverse_frames(p, t, 5, inverse, degenerate);
    int64_t mesh_count = 0;
    CHECK_OK(vebs_mesh_get_i64(mesh, VEBS_MESH_DEGENERATE_TRIANGLE_COUNT, &mesh_count));
    assert_int_equal(count, 2);
    assert_int_equal(mesh_count, 2);
    const uint8_t expected[5] = {0, 0, 1, 1, 0};
    for (int i = 0; i < 5; i++) {
        assert_int_equal(degenerate[i], expected[i]);
        for (int k = 0; k < 9; k++)
            if (expected[i])
                assert_true(inverse[9 * i + k] == 0);
    }
    /* A regular triangle's inverse times its frame is the identity. */
    double frame[9];
    vebs__frame(p, t + 3, frame);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                s += inverse[9 + 3 * r + k] * frame[3 * k + c];
            assert_true(fabs(s - (r == c)) < 1e-14);
        }
    vebs_mesh_destroy(mesh);
}

/* sum_i f(v_i) q_i for a linear f(p) = g . p + b is g projected onto the triangle's plane. */
static void test_gradient_operator(void **state)
{
    (void)state;
    uint64_t rng = 17;
    const uint32_t tri[3] = {0, 1, 2};
    for (int trial = 0; trial < 100; trial++) {
        double p[9], frame[9], inverse[9], op[9], g[3], b = test_rand_uniform(&rng);
        for (int i = 0; i < 3; i++)
            random_point(&rng, p + 3 * i);
        random_point(&rng, g);
        vebs__frame(p, tri, frame);
        assert_int_equal(vebs__invert3(frame, inverse), 1);
        vebs__gradient_operator(inverse, op);
        double e1[3], e2[3], n[3];
        for (int k = 0; k < 3; k++)
            e1[k] = p[3 + k] - p[k], e2[k] = p[6 + k] - p[k];
        cross(e1, e2, n);
        double nn = norm(n), gn = (g[0] * n[0] + g[1] * n[1] + g[2] * n[2]) / (nn * nn);
        for (int k = 0; k < 3; k++) {
            double value = 0;
            for (int i = 0; i < 3; i++)
                value += (g[0] * p[3 * i] + g[1] * p[3 * i + 1] + g[2] * p[3 * i + 2] + b) * op[3 * i + k];
            assert_true(fabs(value - (g[k] - gn * n[k])) <= 1e-9 * (1 + norm(g)));
        }
        /* Each q_i lies in the plane and their sum is zero. */
        for (int i = 0; i < 3; i++)
            assert_true(fabs(op[3 * i] * n[0] + op[3 * i + 1] * n[1] + op[3 * i + 2] * n[2]) <= 1e-9 * nn * norm(op + 3 * i));
        for (int k = 0; k < 3; k++)
            assert_true(fabs(op[k] + op[3 + k] + op[6 + k]) <= 1e-12 * (1 + fabs(op[k])));
    }
}

static void test_incidence_and_means(void **state)
{
    (void)state;
    uint64_t rng = 19;
    const uint32_t n = 40, m = 90;
    uint32_t tris[3 * 90];
    for (uint32_t i = 0; i < 3 * m; i++)
        tris[i] = (uint32_t)(test_rand_u64(&rng) % n);
    uint32_t *start = NULL, *corners = NULL;
    vebs_context *ctx = vebs__default_context();
    CHECK_OK(vebs__vertex_corners(ctx, tris, m, n, &start, &corners));
    /* Brute force: every corner at v, in increasing corner order. */
    for (uint32_t v = 0; v < n; v++) {
        uint32_t k = start[v];
        for (uint32_t i = 0; i < 3 * m; i++)
            if (tris[i] == v)
                assert_int_equal(corners[k++], i);
        assert_int_equal(k, start[v + 1]);
    }
    assert_int_equal(start[n], 3 * m);
    /* Means: gradients G_t = (t + 1) I stored times w_t; triangles of weight 0 are skipped. */
    double *gradients = calloc(9 * m, sizeof *gradients), *weight = calloc(m, sizeof *weight);
    for (uint32_t t = 0; t < m; t++) {
        weight[t] = t % 4 == 0 ? 0 : (double)(t % 3 + 1);
        for (int k = 0; k < 9; k += 4)
            gradients[9 * t + k] = weight[t] * (t + 1);
    }
    for (uint32_t v = 0; v < n; v++) {
        double mean[9], sum = 0;
        int count = 0;
        for (uint32_t t = 0; t < m; t++)
            for (int c = 0; c < 3; c++)
                if (tris[3 * t + c] == v && weight[t] != 0)
                    sum += t + 1, count++;
        vebs__vertex_mean_gradient(start, corners, gradients, weight, v, mean);
        double expected = count ? sum / count : 0;
        for (int k = 0; k < 9; k++)
            assert_true(fabs(mean[k] - (k % 4 == 0 ? expected : 0)) <= 1e-12 * expected);
    }
    free(gradients);
    free(weight);
    vebs__free(ctx, start);
    vebs__free(ctx, corners);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_frame),
        cmocka_unit_test(test_invert),
        cmocka_unit_test(test_deformation_gradient),
        cmocka_unit_test(test_collapsed),
        cmocka_unit_test(test_rest_frames_degenerate),
        cmocka_unit_test(test_gradient_operator),
        cmocka_unit_test(test_incidence_and_means),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
