/* The intersector: its pair sets against brute force (every pair of triangles through the exact test)
 * on random and adversarial meshes, against a sweep-and-prune reference on the ICT head, its counts
 * and filters against the same computed from the pair list, thread-count invariance, reference
 * poses, bad input, cancellation, and the `vebs check` command against the library. */
#include "common.h"

#include "geometry/tri_tri.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

/* ------------------------------------------------------------------------------------------------ */
/* Helpers                                                                                           */
/* ------------------------------------------------------------------------------------------------ */

typedef struct {
    double *p;
    uint32_t *t;
    uint32_t vertices, triangles, vcap, tcap;
} soup;

static uint32_t add_vertex(soup *s, double x, double y, double z)
{
    if (s->vertices == s->vcap) {
        s->vcap = s->vcap ? 2 * s->vcap : 256;
        s->p = realloc(s->p, 3 * (size_t)s->vcap * sizeof *s->p);
        assert_non_null(s->p);
    }
    s->p[3 * (size_t)s->vertices] = x, s->p[3 * (size_t)s->vertices + 1] = y, s->p[3 * (size_t)s->vertices + 2] = z;
    return s->vertices++;
}

static void add_triangle(soup *s, uint32_t a, uint32_t b, uint32_t c)
{
    if (s->triangles == s->tcap) {
        s->tcap = s->tcap ? 2 * s->tcap : 256;
        s->t = realloc(s->t, 3 * (size_t)s->tcap * sizeof *s->t);
        assert_non_null(s->t);
    }
    s->t[3 * (size_t)s->triangles] = a, s->t[3 * (size_t)s->triangles + 1] = b, s->t[3 * (size_t)s->triangles + 2] = c;
    s->triangles++;
}

/* A grid of n x n cells, two triangles each, with its own vertices: corner (i, j) at
 * origin + i * du + j * dv. */
static void add_grid(soup *s, int n, const double *origin, const double *du, const double *dv)
{
    uint32_t first = s->vertices;
    for (int j = 0; j <= n; j++)
        for (int i = 0; i <= n; i++)
            add_vertex(s, origin[0] + i * du[0] + j * dv[0], origin[1] + i * du[1] + j * dv[1],
                       origin[2] + i * du[2] + j * dv[2]);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            uint32_t a = first + (uint32_t)(j * (n + 1) + i), b = a + 1, c = a + (uint32_t)(n + 1), d = c + 1;
            add_triangle(s, a, b, d);
            add_triangle(s, a, d, c);
        }
}

static vebs_mesh *soup_mesh(const soup *s)
{
    vebs_mesh *m = NULL;
    CHECK_OK(vebs_mesh_create(NULL, s->p, s->vertices, 24, VEBS_TYPE_FLOAT64, s->t, s->triangles, 12, &m));
    return m;
}

static void soup_free(soup *s)
{
    free(s->p);
    free(s->t);
    memset(s, 0, sizeof *s);
}

static int shares_vertex(const uint32_t *u, const uint32_t *v)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (u[i] == v[j])
                return 1;
    return 0;
}

static int pair_meets(const double *p, const uint32_t *u, const uint32_t *v)
{
    return vebs__tri_tri(p + 3 * (size_t)u[0], p + 3 * (size_t)u[1], p + 3 * (size_t)u[2], p + 3 * (size_t)v[0],
                         p + 3 * (size_t)v[1], p + 3 * (size_t)v[2]);
}

/* Brute force: every pair s < t without a common vertex index, through the exact test; pairs packed
 * as (s, t) in order. Returns the count; *out malloc'd. */
static uint64_t brute_force(const double *p, const uint32_t *t, uint32_t n, uint32_t **out)
{
    uint64_t count = 0, cap = 1024;
    uint32_t *pairs = malloc(2 * cap * sizeof *pairs);
    assert_non_null(pairs);
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = i + 1; j < n; j++) {
            if (shares_vertex(t + 3 * (size_t)i, t + 3 * (size_t)j) || !pair_meets(p, t + 3 * (size_t)i, t + 3 * (size_t)j))
                continue;
            if (count == cap) {
                cap *= 2;
                pairs = realloc(pairs, 2 * cap * sizeof *pairs);
                assert_non_null(pairs);
            }
            pairs[2 * count] = i, pairs[2 * count + 1] = j;
            count++;
        }
    *out = pairs;
    return count;
}

/* The intersector's pairs (filtered), malloc'd. */
static uint64_t library_pairs(const vebs_intersector *isect, int32_t p, int32_t q, int32_t only_new, uint32_t **out)
{
    uint64_t n = 0, written = 0;
    CHECK_OK(vebs_intersector_count(isect, p, q, only_new, &n));
    *out = malloc((2 * n + 2) * sizeof **out);
    assert_non_null(*out);
    CHECK_OK(vebs_intersector_copy_pairs(isect, p, q, only_new, *out, n, &written));
    assert_int_equal(written, n);
    return n;
}

static void assert_same_pairs(const uint32_t *a, uint64_t na, const uint32_t *b, uint64_t nb, const char *what)
{
    if (na != nb)
        fail_msg("%s: %llu pairs, the reference has %llu", what, (unsigned long long)na, (unsigned long long)nb);
    for (uint64_t i = 0; i < na; i++)
        if (a[2 * i] != b[2 * i] || a[2 * i + 1] != b[2 * i + 1])
            fail_msg("%s: pair %llu is (%u, %u), the reference has (%u, %u)", what, (unsigned long long)i, a[2 * i],
                     a[2 * i + 1], b[2 * i], b[2 * i + 1]);
}

static int compare_pair(const void *a, const void *b)
{
    const uint32_t *x = a, *y = b;
    return x[0] != y[0] ? (x[0] > y[0]) - (x[0] < y[0]) : (x[1] > y[1]) - (x[1] < y[1]);
}

/* Progress hook: cancels the intersection stage from half way. */
static int32_t cancel_at_half(void *user, int32_t stage, double fraction)
{
    int *calls = user;
    (*calls)++;
    return stage == VEBS_STAGE_INTERSECT && fraction >= 0.5;
}

/* Progress hook: records the calls of the intersection stage, the first and last fractions, and
 * whether every call came from the thread that installed it. */
typedef struct {
    int calls, other_thread;
    double first, last;
    pthread_t caller;
} progress_log;

static int32_t log_progress(void *user, int32_t stage, double fraction)
{
    progress_log *log = user;
    if (stage != VEBS_STAGE_INTERSECT)
        return 0;
    if (log->calls++ == 0)
        log->first = fraction;
    log->last = fraction;
    log->other_thread |= !pthread_equal(pthread_self(), log->caller);
    return 0;
}

/* Checks the intersector built on `s` (and searched again at its own positions with `threads`
 * workers) against brute force. Returns the pair count. */
static uint64_t check_against_brute_force(const soup *s, int32_t threads, const char *what)
{
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads));
    vebs_mesh *m = soup_mesh(s);
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(ctx, m, &isect));
    uint32_t *ref = NULL, *got = NULL;
    uint64_t nref = brute_force(s->p, s->t, s->triangles, &ref);
    uint64_t ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, ref, nref, what);
    free(got);
    CHECK_OK(vebs_intersector_update(isect, s->p, s->vertices, 24, VEBS_TYPE_FLOAT64));
    ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, ref, nref, what);
    uint64_t fresh = 1;
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 1, &fresh));
    assert_int_equal(fresh, 0); /* the reference is the mesh's own pose */
    free(got);
    free(ref);
    vebs_intersector_destroy(isect);
    vebs_mesh_destroy(m);
    vebs_context_destroy(ctx);
    return nref;
}

/* ------------------------------------------------------------------------------------------------ */
/* Brute force on small meshes                                                                       */
/* ------------------------------------------------------------------------------------------------ */

/* Sheets that meet in every awkward way: a grid, its exact duplicate (own vertices), a coplanar copy
 * shifted by half a cell, upright grids through its edges and through its faces, a copy perturbed
 * off the plane by 1e-9 either way, spikes with their tips on face centres and on grid corners, and
 * a grid far away. */
static void build_sheets(soup *s, uint64_t *seed)
{
    const int n = 14;
    double o[3] = {0, 0, 0}, du[3] = {1, 0, 0}, dv[3] = {0, 1, 0};
    add_grid(s, n, o, du, dv);
    add_grid(s, n, o, du, dv);
    double o2[3] = {0.5, 0.5, 0};
    add_grid(s, n - 1, o2, du, dv);
    double o3[3] = {-0.5, 4, -3}, dz[3] = {0, 0, 0.5}, dx[3] = {1, 0, 0};
    add_grid(s, 12, o3, dx, dz); /* the plane y = 4: along grid lines of the first sheet */
    double o4[3] = {7.25, -0.5, -3}, dy[3] = {0, 1, 0};
    add_grid(s, 12, o4, dy, dz); /* the plane x = 7.25: through faces */
    uint32_t first = s->vertices;
    add_grid(s, n, o, du, dv);
    for (uint32_t v = first; v < s->vertices; v++)
        s->p[3 * (size_t)v + 2] = (test_rand_uniform(seed) - 0.5) * 2e-9;
    for (int k = 0; k < 60; k++) {
        double x = (double)(test_rand_u64(seed) % (uint64_t)n), y = (double)(test_rand_u64(seed) % (uint64_t)n);
        if (k % 2)
            x += 0.5, y += 0.25; /* a face interior point of the diagonal split */
        uint32_t tip = add_vertex(s, x, y, 0);
        uint32_t a = add_vertex(s, x - 0.2, y - 0.2, 1), b = add_vertex(s, x + 0.3, y - 0.1, 1.5),
                 c = add_vertex(s, x, y + 0.3, 2);
        add_triangle(s, tip, a, b);
        add_triangle(s, tip, b, c);
        add_triangle(s, tip, c, a);
    }
    double far[3] = {100, 100, 100};
    add_grid(s, 3, far, du, dv);
}

static void test_sheets_brute_force(void **state)
{
    (void)state;
    soup s = {0};
    uint64_t seed = 21;
    build_sheets(&s, &seed);
    uint64_t n = check_against_brute_force(&s, 1, "sheets");
    print_message("sheets: %u triangles, %llu intersecting pairs\n", s.triangles, (unsigned long long)n);
    assert_true(n > 1000);
    check_against_brute_force(&s, 3, "sheets, 3 threads");
    soup_free(&s);
}

/* A triangle soup on a coarse lattice: random corners from a shared pool of vertices (so some pairs
 * share indices, some triangles are degenerate or duplicated, and coincident distinct vertices are
 * common), plus random small triangles at general positions. */
static void test_lattice_soup_brute_force(void **state)
{
    (void)state;
    soup s = {0};
    uint64_t seed = 8;
    for (int i = 0; i < 600; i++)
        add_vertex(&s, (double)(test_rand_u64(&seed) % 9) * 0.5, (double)(test_rand_u64(&seed) % 9) * 0.5,
                   (double)(test_rand_u64(&seed) % 9) * 0.5);
    for (int k = 0; k < 1500; k++) {
        uint32_t a = (uint32_t)(test_rand_u64(&seed) % 600);
        /* corners near each other: pick from lattice neighbours by searching the pool */
        uint32_t b = a, c = a;
        for (int tries = 0; tries < 600 && (b == a || c == a || b == c); tries++) {
            uint32_t x = (uint32_t)(test_rand_u64(&seed) % 600);
            double d2 = 0;
            for (int q = 0; q < 3; q++)
                d2 += (s.p[3 * x + q] - s.p[3 * a + q]) * (s.p[3 * x + q] - s.p[3 * a + q]);
            if (d2 > 2.0 || x == a)
                continue;
            if (b == a)
                b = x;
            else
                c = x;
        }
        add_triangle(&s, a, b, c);
    }
    for (int k = 0; k < 1500; k++) {
        double cx = test_rand_uniform(&seed) * 4, cy = test_rand_uniform(&seed) * 4, cz = test_rand_uniform(&seed) * 4;
        uint32_t v[3];
        for (int q = 0; q < 3; q++)
            v[q] = add_vertex(&s, cx + test_rand_uniform(&seed) - 0.5, cy + test_rand_uniform(&seed) - 0.5,
                              cz + test_rand_uniform(&seed) - 0.5);
        add_triangle(&s, v[0], v[1], v[2]);
    }
    uint64_t n = check_against_brute_force(&s, 1, "lattice soup");
    print_message("lattice soup: %u triangles, %llu intersecting pairs\n", s.triangles, (unsigned long long)n);
    assert_true(n > 1000);
    check_against_brute_force(&s, 2, "lattice soup, 2 threads");
    soup_free(&s);
}

/* float32 poses: searched on the exactly converted values. */
static void test_float_pose(void **state)
{
    (void)state;
    soup s = {0};
    uint64_t seed = 4;
    build_sheets(&s, &seed);
    vebs_mesh *m = soup_mesh(&s);
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(NULL, m, &isect));
    float *f = malloc(4 * (size_t)s.vertices * sizeof *f);
    assert_non_null(f);
    for (uint32_t v = 0; v < s.vertices; v++) {
        for (int c = 0; c < 3; c++) {
            f[4 * (size_t)v + c] = (float)(s.p[3 * (size_t)v + c] + 0.01 * sin(3.0 * v + c));
            s.p[3 * (size_t)v + c] = f[4 * (size_t)v + c];
        }
        f[4 * (size_t)v + 3] = -1.0f;
    }
    CHECK_OK(vebs_intersector_update(isect, f, s.vertices, 16, VEBS_TYPE_FLOAT32));
    uint32_t *ref = NULL, *got = NULL;
    uint64_t nref = brute_force(s.p, s.t, s.triangles, &ref), ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, ref, nref, "float32 pose");
    free(ref);
    free(got);
    free(f);
    vebs_intersector_destroy(isect);
    vebs_mesh_destroy(m);
    soup_free(&s);
}

/* ------------------------------------------------------------------------------------------------ */
/* Reference poses, parts and filters                                                                */
/* ------------------------------------------------------------------------------------------------ */

static int contains_pair(const uint32_t *pairs, uint64_t n, uint32_t a, uint32_t b)
{
    for (uint64_t i = 0; i < n; i++)
        if (pairs[2 * i] == a && pairs[2 * i + 1] == b)
            return 1;
    return 0;
}

/* Per-triangle part from per-vertex labels, computed here independently. */
static int32_t triangle_part(const int32_t *labels, const uint32_t *t)
{
    return labels[t[0]] == labels[t[1]] && labels[t[1]] == labels[t[2]] ? labels[t[0]] : -1;
}

static int selected(int32_t s, int32_t t, int32_t p, int32_t q)
{
    return ((p == -1 || s == p) && (q == -1 || t == q)) || ((p == -1 || t == p) && (q == -1 || s == q));
}

/* Checks count, copy_pairs and count_by_part for every filter against the unfiltered pair list of the
 * current pose and of the reference (`ref`, given by the test), with labels `labels`. */
static void check_filters(const vebs_intersector *isect, const uint32_t *tri, const int32_t *labels,
                          int32_t label_count, const uint32_t *ref, uint64_t nref)
{
    uint32_t *all = NULL;
    uint64_t nall = library_pairs(isect, -1, -1, 0, &all);
    for (int32_t only_new = 0; only_new <= 1; only_new++) {
        uint64_t *table = calloc((size_t)label_count * label_count, sizeof *table);
        uint64_t *got_table = malloc((size_t)label_count * label_count * sizeof *got_table);
        assert_non_null(table);
        assert_non_null(got_table);
        for (uint64_t i = 0; i < nall; i++) {
            if (only_new && contains_pair(ref, nref, all[2 * i], all[2 * i + 1]))
                continue;
            int32_t s = triangle_part(labels, tri + 3 * (size_t)all[2 * i]),
                    t = triangle_part(labels, tri + 3 * (size_t)all[2 * i + 1]);
            if (s >= 0 && t >= 0)
                table[(s < t ? s : t) * label_count + (s < t ? t : s)]++;
        }
        CHECK_OK(vebs_intersector_count_by_part(isect, only_new, (uint32_t)label_count, got_table));
        assert_memory_equal(got_table, table, (size_t)label_count * label_count * sizeof *table);
        for (int32_t p = -1; p < label_count; p++)
            for (int32_t q = -1; q < label_count; q++) {
                uint32_t *want = malloc((2 * nall + 2) * sizeof *want), *got = NULL;
                assert_non_null(want);
                uint64_t nwant = 0;
                for (uint64_t i = 0; i < nall; i++) {
                    int32_t s = triangle_part(labels, tri + 3 * (size_t)all[2 * i]),
                            t = triangle_part(labels, tri + 3 * (size_t)all[2 * i + 1]);
                    if (!selected(s, t, p, q) || (only_new && contains_pair(ref, nref, all[2 * i], all[2 * i + 1])))
                        continue;
                    want[2 * nwant] = all[2 * i], want[2 * nwant + 1] = all[2 * i + 1];
                    nwant++;
                }
                uint64_t ngot = library_pairs(isect, p, q, only_new, &got);
                assert_same_pairs(got, ngot, want, nwant, "filtered pairs");
                free(want);
                free(got);
            }
        free(table);
        free(got_table);
    }
    free(all);
}

/* Three sheets labelled 0, 1, 2 (one vertex of sheet 2 labelled -1, so its triangles there are in no
 * part): sheet 1 slants through sheet 0, sheet 2 lies on it. The pose slides sheet 1 (some pairs stay,
 * some are new) and lifts sheet 2 off (its pairs go). */
static void test_reference_and_parts(void **state)
{
    (void)state;
    soup s = {0};
    double o0[3] = {0, 0, 0}, o1[3] = {0.3, 0.2, -1.5}, o2[3] = {0.1, 0.1, 0}, du[3] = {1, 0, 0},
           dv[3] = {0, 1, 0}, dw[3] = {0, 0.7, 0.7};
    add_grid(&s, 6, o0, du, dv);
    uint32_t first1 = s.vertices;
    add_grid(&s, 6, o1, du, dw); /* slanted: crosses sheet 0 */
    uint32_t first2 = s.vertices;
    add_grid(&s, 4, o2, du, dv); /* coplanar with sheet 0, overlapping */
    uint32_t end2 = s.vertices;
    int32_t *labels = malloc(s.vertices * sizeof *labels);
    assert_non_null(labels);
    for (uint32_t v = 0; v < s.vertices; v++)
        labels[v] = v < first1 ? 0 : v < first2 ? 1 : 2;
    labels[first2 + 7] = -1;
    vebs_mesh *m = soup_mesh(&s);
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(NULL, m, &isect));
    vebs_mesh_destroy(m); /* the intersector keeps it alive */
    CHECK_OK(vebs_intersector_set_labels(isect, labels, s.vertices));
    int64_t parts = 0;
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_PART_COUNT, &parts));
    assert_int_equal(parts, 3);

    uint32_t *ref = NULL;
    uint64_t nref = brute_force(s.p, s.t, s.triangles, &ref);
    assert_true(nref > 10);
    check_filters(isect, s.t, labels, 3, ref, nref);

    double *pose = malloc(3 * (size_t)s.vertices * sizeof *pose);
    assert_non_null(pose);
    memcpy(pose, s.p, 3 * (size_t)s.vertices * sizeof *pose);
    for (uint32_t v = first1; v < first2; v++)
        pose[3 * (size_t)v] += 0.05, pose[3 * (size_t)v + 2] -= 0.15;
    for (uint32_t v = first2; v < end2; v++)
        pose[3 * (size_t)v + 2] += 0.1 + 0.01 * v; /* lifted off sheet 0, tilted */
    CHECK_OK(vebs_intersector_update(isect, pose, s.vertices, 24, VEBS_TYPE_FLOAT64));
    uint32_t *now = NULL, *got = NULL;
    uint64_t nnow = brute_force(pose, s.t, s.triangles, &now), ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, now, nnow, "pose");
    free(got);
    uint64_t fresh = 0, kept = 0;
    for (uint64_t i = 0; i < nnow; i++)
        contains_pair(ref, nref, now[2 * i], now[2 * i + 1]) ? kept++ : fresh++;
    print_message("reference %llu pairs, pose %llu: %llu new, %llu kept\n", (unsigned long long)nref,
                  (unsigned long long)nnow, (unsigned long long)fresh, (unsigned long long)kept);
    assert_true(fresh > 0 && kept > 0);
    int64_t value = 0;
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_NEW_PAIR_COUNT, &value));
    assert_int_equal(value, fresh);
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_REFERENCE_PAIR_COUNT, &value));
    assert_int_equal(value, nref);
    check_filters(isect, s.t, labels, 3, ref, nref);
    /* the label table may be narrower than the labels: parts >= label_count are left out */
    uint64_t narrow[4];
    CHECK_OK(vebs_intersector_count_by_part(isect, 0, 2, narrow));
    uint64_t want01 = 0;
    for (uint64_t i = 0; i < nnow; i++)
        want01 += triangle_part(labels, s.t + 3 * (size_t)now[2 * i]) == 0 &&
                  triangle_part(labels, s.t + 3 * (size_t)now[2 * i + 1]) == 1;
    assert_int_equal(narrow[1], want01);
    assert_int_equal(narrow[2], 0);

    /* the pose as reference: nothing is new; the mesh's own positions again: as before */
    CHECK_OK(vebs_intersector_set_reference(isect, pose, s.vertices, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_NEW_PAIR_COUNT, &value));
    assert_int_equal(value, 0);
    /* that reference (the current pose's, copied rather than searched again) is the pose's brute-force
     * pairs: back at rest, the rest pairs absent from it are the new ones */
    CHECK_OK(vebs_intersector_update(isect, s.p, s.vertices, 24, VEBS_TYPE_FLOAT64));
    uint64_t absent = 0;
    for (uint64_t i = 0; i < nref; i++)
        absent += !contains_pair(now, nnow, ref[2 * i], ref[2 * i + 1]);
    assert_true(absent > 0);
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_NEW_PAIR_COUNT, &value));
    assert_int_equal(value, absent);
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_REFERENCE_PAIR_COUNT, &value));
    assert_int_equal(value, nnow);
    CHECK_OK(vebs_intersector_update(isect, pose, s.vertices, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_set_reference(isect, NULL, 0, 0, 0));
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_NEW_PAIR_COUNT, &value));
    assert_int_equal(value, fresh);

    /* labels removed: part filters are refused, the unfiltered counts stay */
    CHECK_OK(vebs_intersector_set_labels(isect, NULL, 0));
    uint64_t count = 0;
    assert_int_equal(vebs_intersector_count(isect, 0, 1, 0, &count), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 0, &count));
    assert_int_equal(count, nnow);
    free(now);
    free(ref);
    free(pose);
    free(labels);
    vebs_intersector_destroy(isect);
    soup_free(&s);
}

/* ------------------------------------------------------------------------------------------------ */
/* Incremental searches against full ones                                                            */
/* ------------------------------------------------------------------------------------------------ */

/* A full search of `pose`: an intersector created on the mesh at that pose (creation searches every
 * pair, with no reference). Sorted pairs, malloc'd. */
static uint64_t full_search(const vebs_mesh *m, const double *pose, uint32_t n, uint32_t **out)
{
    vebs_mesh *at = NULL;
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_mesh_with_positions(m, pose, n, 24, VEBS_TYPE_FLOAT64, &at));
    CHECK_OK(vebs_intersector_create(NULL, at, &isect));
    uint64_t count = library_pairs(isect, -1, -1, 0, out);
    vebs_intersector_destroy(isect);
    vebs_mesh_destroy(at);
    return count;
}

/* |a \ b| for sorted pair lists. */
static uint64_t pairs_absent(const uint32_t *a, uint64_t na, const uint32_t *b, uint64_t nb)
{
    uint64_t absent = 0, j = 0;
    for (uint64_t i = 0; i < na; i++) {
        while (j < nb && compare_pair(b + 2 * j, a + 2 * i) < 0)
            j++;
        absent += !(j < nb && compare_pair(b + 2 * j, a + 2 * i) == 0);
    }
    return absent;
}

/* A local deformation of `base` into `pose`: the vertices within `radius` of a random vertex move by
 * a random vector fading to 0 at the radius (the others keep their bits), and on odd seeds those
 * inside half the radius are snapped onto the plane z = 0, where the sheets' grids lie, so the
 * moved region has exactly coplanar and coincident contacts. Returns the number of vertices moved. */
static uint32_t deform_locally(const double *base, uint32_t n, double radius, uint64_t *seed, double *pose)
{
    memcpy(pose, base, 3 * (size_t)n * sizeof *pose);
    const double *c = base + 3 * (test_rand_u64(seed) % n);
    double dir[3] = {test_rand_uniform(seed) - 0.5, test_rand_uniform(seed) - 0.5, test_rand_uniform(seed) - 0.5};
    int snap = (int)(*seed & 1);
    uint32_t moved = 0;
    for (uint32_t v = 0; v < n; v++) {
        double *x = pose + 3 * (size_t)v, d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += (x[k] - c[k]) * (x[k] - c[k]);
        if (d2 >= radius * radius)
            continue;
        double w = 1 - sqrt(d2) / radius;
        for (int k = 0; k < 3; k++)
            x[k] += 1.5 * w * w * dir[k];
        if (snap && w > 0.5)
            x[2] = 0;
        moved += memcmp(x, base + 3 * (size_t)v, 3 * sizeof *x) != 0;
    }
    return moved;
}

/* The incremental search (against the reference pose: only pairs with a moved triangle are tested)
 * gives the full search's pairs and "new" counts, pose after pose: local deformations of the
 * reference, a pose where every vertex moved, one where none did, and references that change (to a
 * searched pose, to a deformation of the old reference, back to the mesh's positions), with 2
 * workers. Every pose against a full search; the first poses also against brute force. */
static void test_incremental_against_full(void **state)
{
    (void)state;
    soup s = {0};
    uint64_t seed = 77;
    build_sheets(&s, &seed);
    uint32_t n = s.vertices;
    vebs_mesh *m = soup_mesh(&s);
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 2));
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(ctx, m, &isect));
    size_t bytes = 3 * (size_t)n * sizeof(double);
    double *reference = malloc(bytes), *pose = malloc(bytes);
    assert_non_null(reference);
    assert_non_null(pose);
    memcpy(reference, s.p, bytes);
    uint32_t *ref_pairs = NULL;
    uint64_t ref_count = full_search(m, reference, n, &ref_pairs);
    uint64_t changed_pairs = 0;
    enum { LOCAL, ALL, NONE, REFERENCE_TO_POSE, REFERENCE_DEFORMED, REFERENCE_REST };
    static const int plan[] = {LOCAL, LOCAL, NONE, ALL, LOCAL, REFERENCE_TO_POSE, LOCAL, LOCAL, NONE,
                               REFERENCE_DEFORMED, LOCAL, ALL, LOCAL, REFERENCE_TO_POSE, LOCAL, REFERENCE_REST,
                               LOCAL, LOCAL, REFERENCE_DEFORMED, LOCAL, LOCAL, LOCAL, NONE, LOCAL};
    const int steps = (int)(sizeof plan / sizeof *plan);
    for (int k = 0; k < steps; k++) {
        char what[64];
        snprintf(what, sizeof what, "step %d (kind %d)", k, plan[k]);
        uint32_t moved = n;
        if (plan[k] == REFERENCE_TO_POSE || plan[k] == REFERENCE_DEFORMED || plan[k] == REFERENCE_REST) {
            if (plan[k] == REFERENCE_DEFORMED)
                deform_locally(reference, n, 2.5, &seed, pose);
            else if (plan[k] == REFERENCE_REST)
                memcpy(pose, s.p, bytes);
            /* REFERENCE_TO_POSE: the pose of the last step, the current pairs' */
            CHECK_OK(vebs_intersector_set_reference(isect, plan[k] == REFERENCE_REST ? NULL : pose, n, 24,
                                                    VEBS_TYPE_FLOAT64));
            memcpy(reference, pose, bytes);
            free(ref_pairs);
            ref_count = full_search(m, reference, n, &ref_pairs);
            int64_t value = -1;
            CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_REFERENCE_PAIR_COUNT, &value));
            assert_int_equal(value, ref_count);
            /* then a pose near the new reference */
            moved = deform_locally(reference, n, 2.0, &seed, pose);
        } else if (plan[k] == LOCAL) {
            moved = deform_locally(reference, n, 1.0 + 2.0 * test_rand_uniform(&seed), &seed, pose);
        } else if (plan[k] == ALL) {
            for (size_t i = 0; i < 3 * (size_t)n; i++)
                pose[i] = reference[i] + 0.05 * sin(1.7 * (double)i + k);
        } else {
            memcpy(pose, reference, bytes), moved = 0;
        }
        /* every search reports 0 first and 1 last on the calling thread, also with nothing moved */
        progress_log log = {0, 0, -1, -1, pthread_self()};
        CHECK_OK(vebs_context_set_progress(ctx, log_progress, &log));
        CHECK_OK(vebs_intersector_update(isect, pose, n, 24, VEBS_TYPE_FLOAT64));
        CHECK_OK(vebs_context_set_progress(ctx, NULL, NULL));
        if (log.calls < 2 || log.first != 0.0 || log.last != 1.0 || log.other_thread)
            fail_msg("%s: %d progress calls, %g first, %g last, %s", what, log.calls, log.first, log.last,
                     log.other_thread ? "some from a worker" : "all from the caller");
        uint32_t *want = NULL, *got = NULL;
        uint64_t nwant = full_search(m, pose, n, &want), ngot = library_pairs(isect, -1, -1, 0, &got);
        assert_same_pairs(got, ngot, want, nwant, what);
        if (k < 4) {
            uint32_t *brute = NULL;
            uint64_t nbrute = brute_force(pose, s.t, s.triangles, &brute);
            assert_same_pairs(got, ngot, brute, nbrute, what);
            free(brute);
        }
        uint64_t fresh = 0, want_fresh = pairs_absent(want, nwant, ref_pairs, ref_count);
        CHECK_OK(vebs_intersector_count(isect, -1, -1, 1, &fresh));
        assert_int_equal(fresh, want_fresh);
        changed_pairs += want_fresh + pairs_absent(ref_pairs, ref_count, want, nwant);
        print_message("%s: %u of %u vertices moved, %llu pairs, %llu new\n", what, moved, n,
                      (unsigned long long)ngot, (unsigned long long)fresh);
        if (plan[k] == NONE)
            assert_int_equal(fresh, 0);
        free(want);
        free(got);
    }
    /* the deformations changed pairs both ways, so the merge of kept and found pairs was exercised */
    assert_true(changed_pairs > 100);

    /* a cancelled reference change leaves the old reference, pose and pairs: the next incremental
     * search is still exact */
    int calls = 0;
    deform_locally(reference, n, 3.0, &seed, pose);
    CHECK_OK(vebs_context_set_progress(ctx, cancel_at_half, &calls));
    assert_int_equal(vebs_intersector_set_reference(isect, pose, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_CANCELLED);
    CHECK_OK(vebs_context_set_progress(ctx, NULL, NULL));
    deform_locally(reference, n, 2.0, &seed, pose);
    CHECK_OK(vebs_intersector_update(isect, pose, n, 24, VEBS_TYPE_FLOAT64));
    uint32_t *want = NULL, *got = NULL;
    uint64_t nwant = full_search(m, pose, n, &want), ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, want, nwant, "after a cancelled reference change");
    uint64_t fresh = 0;
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 1, &fresh));
    assert_int_equal(fresh, pairs_absent(want, nwant, ref_pairs, ref_count));
    free(want);
    free(got);

    free(ref_pairs);
    free(reference);
    free(pose);
    vebs_intersector_destroy(isect);
    vebs_context_destroy(ctx);
    vebs_mesh_destroy(m);
    soup_free(&s);
}

/* ------------------------------------------------------------------------------------------------ */
/* Bad input, cancellation                                                                           */
/* ------------------------------------------------------------------------------------------------ */

static void test_bad_input(void **state)
{
    (void)state;
    soup s = {0};
    uint64_t seed = 2;
    build_sheets(&s, &seed);
    vebs_mesh *m = soup_mesh(&s);
    vebs_intersector *isect = NULL;
    assert_int_equal(vebs_intersector_create(NULL, NULL, &isect), VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(isect);
    assert_int_equal(vebs_intersector_create(NULL, m, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_intersector_create(NULL, m, &isect));
    int64_t before = 0, after = 0;
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_PAIR_COUNT, &before));
    uint32_t n = s.vertices;
    double *p = malloc(3 * (size_t)n * sizeof *p);
    assert_non_null(p);
    memcpy(p, s.p, 3 * (size_t)n * sizeof *p);
    p[3 * 5 + 2] += 3.0; /* a pose that differs */

    assert_int_equal(vebs_intersector_update(NULL, p, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_update(isect, NULL, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_update(isect, p, n - 1, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "vertices"));
    assert_int_equal(vebs_intersector_update(isect, p, n, 16, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_update(isect, p, n, 24, VEBS_TYPE_UINT32), VEBS_ERROR_INVALID_ARGUMENT);
    p[3 * 17 + 1] = NAN;
    assert_int_equal(vebs_intersector_update(isect, p, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 17"));
    p[3 * 17 + 1] = 1e200;
    assert_int_equal(vebs_intersector_update(isect, p, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 17"));
    assert_int_equal(vebs_intersector_set_reference(isect, p, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    p[3 * 17 + 1] = s.p[3 * 17 + 1];
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_PAIR_COUNT, &after));
    assert_int_equal(after, before); /* failed calls changed nothing */

    int32_t *labels = calloc(n, sizeof *labels);
    assert_non_null(labels);
    assert_int_equal(vebs_intersector_set_labels(isect, labels, n + 1), VEBS_ERROR_MISMATCH);
    assert_int_equal(vebs_intersector_set_labels(isect, NULL, 3), VEBS_ERROR_INVALID_ARGUMENT);
    labels[9] = -2;
    assert_int_equal(vebs_intersector_set_labels(isect, labels, n), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 9"));
    labels[9] = 0;

    uint64_t count = 0, written = 0, table[4];
    assert_int_equal(vebs_intersector_count(isect, 0, 0, 0, &count), VEBS_ERROR_INVALID_ARGUMENT); /* no labels */
    assert_int_equal(vebs_intersector_count_by_part(isect, 0, 2, table), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_intersector_set_labels(isect, labels, n));
    assert_int_equal(vebs_intersector_count(isect, -2, 0, 0, &count), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_count(isect, 0, 0, 2, &count), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_count(isect, 0, 0, 0, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_count_by_part(isect, 0, 0, table), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_count_by_part(isect, 0, 70000, table), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_count_by_part(isect, 0, 2, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    uint32_t small[4] = {7, 7, 7, 7};
    assert_int_equal(vebs_intersector_copy_pairs(isect, -1, -1, 0, small, 2, &written), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(written, (uint64_t)before);
    assert_int_equal(small[0], 7); /* untouched */
    assert_int_equal(vebs_intersector_copy_pairs(isect, -1, -1, 0, NULL, 2, &written), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_intersector_copy_pairs(isect, -1, -1, 0, small, 2, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    int64_t value = 0;
    assert_int_equal(vebs_intersector_get_i64(isect, 99, &value), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_TRIANGLE_COUNT, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_TRIANGLE_COUNT, &value));
    assert_int_equal(value, s.triangles);
    vebs_intersector_destroy(isect);
    vebs_intersector_destroy(NULL);

    /* cancellation from the progress hook: the update fails and the pairs stay those of the mesh */
    vebs_context *ctx = NULL;
    int calls = 0;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_intersector_create(ctx, m, &isect));
    CHECK_OK(vebs_context_set_progress(ctx, cancel_at_half, &calls));
    assert_int_equal(vebs_intersector_update(isect, p, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_CANCELLED);
    assert_true(calls > 1);
    CHECK_OK(vebs_intersector_get_i64(isect, VEBS_INTERSECTOR_PAIR_COUNT, &after));
    assert_int_equal(after, before);
    CHECK_OK(vebs_context_set_progress(ctx, NULL, NULL));
    CHECK_OK(vebs_intersector_update(isect, p, n, 24, VEBS_TYPE_FLOAT64));
    vebs_intersector_destroy(isect);
    vebs_context_destroy(ctx);

    /* a mesh whose coordinates leave the predicates' range */
    p[0] = 0x1p301;
    vebs_mesh *huge = NULL;
    CHECK_OK(vebs_mesh_with_positions(m, p, n, 24, VEBS_TYPE_FLOAT64, &huge));
    assert_int_equal(vebs_intersector_create(NULL, huge, &isect), VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(isect);
    vebs_mesh_destroy(huge);

    free(labels);
    free(p);
    vebs_mesh_destroy(m);
    soup_free(&s);
}

/* ------------------------------------------------------------------------------------------------ */
/* ICT head                                                                                          */
/* ------------------------------------------------------------------------------------------------ */

typedef struct {
    double lo[3], hi[3];
    uint32_t t;
} tbox;

static int compare_lo_x(const void *a, const void *b)
{
    const tbox *x = a, *y = b;
    return x->lo[0] < y->lo[0] ? -1 : x->lo[0] > y->lo[0] ? 1 : (x->t > y->t) - (x->t < y->t);
}

/* Sweep and prune along x with exact double boxes: an independent way to find every pair whose boxes
 * overlap, then the exact test. Sorted pairs, malloc'd. */
static uint64_t sweep_reference(const double *p, const uint32_t *tri, uint32_t n, uint32_t **out)
{
    tbox *b = malloc(n * sizeof *b);
    assert_non_null(b);
    for (uint32_t t = 0; t < n; t++) {
        b[t].t = t;
        for (int c = 0; c < 3; c++) {
            double x0 = p[3 * (size_t)tri[3 * t] + c], x1 = p[3 * (size_t)tri[3 * t + 1] + c], x2 = p[3 * (size_t)tri[3 * t + 2] + c];
            b[t].lo[c] = fmin(x0, fmin(x1, x2));
            b[t].hi[c] = fmax(x0, fmax(x1, x2));
        }
    }
    qsort(b, n, sizeof *b, compare_lo_x);
    uint64_t count = 0, cap = 4096;
    uint32_t *pairs = malloc(2 * cap * sizeof *pairs);
    assert_non_null(pairs);
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = i + 1; j < n && b[j].lo[0] <= b[i].hi[0]; j++) {
            if (b[j].lo[1] > b[i].hi[1] || b[i].lo[1] > b[j].hi[1] || b[j].lo[2] > b[i].hi[2] || b[i].lo[2] > b[j].hi[2])
                continue;
            const uint32_t *u = tri + 3 * (size_t)b[i].t, *v = tri + 3 * (size_t)b[j].t;
            if (shares_vertex(u, v) || !pair_meets(p, u, v))
                continue;
            if (count == cap) {
                cap *= 2;
                pairs = realloc(pairs, 2 * cap * sizeof *pairs);
                assert_non_null(pairs);
            }
            uint32_t s = b[i].t < b[j].t ? b[i].t : b[j].t, t = b[i].t < b[j].t ? b[j].t : b[i].t;
            pairs[2 * count] = s, pairs[2 * count + 1] = t;
            count++;
        }
    qsort(pairs, count, 2 * sizeof *pairs, compare_pair);
    free(b);
    *out = pairs;
    return count;
}

static int32_t *ict_labels(uint32_t vertices)
{
    const char *data = getenv("VEBS_DATA_DIR");
    char path[1024];
    snprintf(path, sizeof path, "%s/ict-facekit/parts.txt", data);
    int32_t *labels = malloc(vertices * sizeof *labels);
    assert_non_null(labels);
    uint32_t count = 0;
    CHECK_OK(vebs_labels_read(NULL, path, labels, vertices, &count));
    assert_int_equal(count, vertices);
    return labels;
}

static const char *PART_NAMES[9] = {"skin", "head", "mouth socket", "eye sockets", "gums+tongue",
                                    "teeth", "eyeballs", "lacrimal etc", "eyelashes"};

static void print_table(const vebs_intersector *isect, const char *title)
{
    uint64_t table[81];
    CHECK_OK(vebs_intersector_count_by_part(isect, 0, 9, table));
    print_message("%s, intersecting pairs by part pair:\n", title);
    for (int a = 0; a < 9; a++)
        for (int b = a; b < 9; b++)
            if (table[a * 9 + b])
                print_message("  %-13s x %-13s %6llu\n", PART_NAMES[a], PART_NAMES[b],
                              (unsigned long long)table[a * 9 + b]);
}

static void test_ict(void **state)
{
    (void)state;
    char *neutral_path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    char *jaw_path = test_ict_path("FaceXModel/jawOpen.obj");
    vebs_mesh *neutral = test_load_obj(neutral_path), *jaw = test_load_obj(jaw_path);
    uint32_t nv = 0;
    double *rest = test_positions(neutral, &nv), *open = test_positions(jaw, NULL);
    int64_t nt = 0;
    CHECK_OK(vebs_mesh_get_i64(neutral, VEBS_MESH_TRIANGLE_COUNT, &nt));
    uint32_t *tri = malloc(3 * (size_t)nt * sizeof *tri);
    assert_non_null(tri);
    CHECK_OK(vebs_mesh_copy_triangles(neutral, tri, (uint32_t)nt));
    int32_t *labels = ict_labels(nv);

    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 2));
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(ctx, neutral, &isect));
    CHECK_OK(vebs_intersector_set_labels(isect, labels, nv));

    /* the neutral: the pair set equals the sweep's; many pairs overall, none skin x mouth socket */
    uint32_t *ref = NULL, *got = NULL;
    uint64_t nref = sweep_reference(rest, tri, (uint32_t)nt, &ref), ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, ref, nref, "ICT neutral");
    print_message("ICT neutral: %llu intersecting pairs (eyelashes, lacrimal and occlusion meshes, teeth)\n",
                  (unsigned long long)ngot);
    assert_true(ngot > 1000);
    uint64_t skin_mouth = 1;
    CHECK_OK(vebs_intersector_count(isect, 0, 2, 0, &skin_mouth));
    assert_int_equal(skin_mouth, 0);
    print_table(isect, "ICT neutral");
    uint32_t *neutral_pairs = ref;
    uint64_t neutral_count = nref;
    free(got);

    /* jawOpen, against the neutral as reference */
    CHECK_OK(vebs_intersector_update(isect, open, nv, 24, VEBS_TYPE_FLOAT64));
    nref = sweep_reference(open, tri, (uint32_t)nt, &ref);
    ngot = library_pairs(isect, -1, -1, 0, &got);
    assert_same_pairs(got, ngot, ref, nref, "ICT jawOpen");
    CHECK_OK(vebs_intersector_count(isect, 0, 2, 0, &skin_mouth));
    assert_int_equal(skin_mouth, 0);
    /* new pairs: the set difference, by a merge of the two sorted lists */
    uint64_t fresh = 0, r = 0;
    for (uint64_t i = 0; i < nref; i++) {
        while (r < neutral_count && compare_pair(neutral_pairs + 2 * r, ref + 2 * i) < 0)
            r++;
        fresh += !(r < neutral_count && compare_pair(neutral_pairs + 2 * r, ref + 2 * i) == 0);
    }
    uint64_t lib_fresh = 0;
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 1, &lib_fresh));
    assert_int_equal(lib_fresh, fresh);
    print_message("ICT jawOpen: %llu intersecting pairs, %llu of them not in the neutral\n",
                  (unsigned long long)ngot, (unsigned long long)fresh);
    print_table(isect, "ICT jawOpen");

    /* one thread gives the same pairs */
    vebs_intersector *single = NULL;
    CHECK_OK(vebs_intersector_create(NULL, neutral, &single));
    CHECK_OK(vebs_intersector_update(single, open, nv, 24, VEBS_TYPE_FLOAT64));
    uint32_t *got1 = NULL;
    uint64_t ngot1 = library_pairs(single, -1, -1, 0, &got1);
    assert_same_pairs(got1, ngot1, got, ngot, "ICT jawOpen, one thread");
    free(got1);
    vebs_intersector_destroy(single);

    free(got);
    free(ref);
    free(neutral_pairs);
    vebs_intersector_destroy(isect);
    vebs_context_destroy(ctx);
    free(labels);
    free(tri);
    free(rest);
    free(open);
    vebs_mesh_destroy(neutral);
    vebs_mesh_destroy(jaw);
    free(neutral_path);
    free(jaw_path);
}

/* ------------------------------------------------------------------------------------------------ */
/* vebs check                                                                                        */
/* ------------------------------------------------------------------------------------------------ */

/* Runs a shell command line; returns its exit status. */
static int run(const char *command)
{
    int status = system(command);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* The integer after "key": in a JSON text, or -1. */
static long long json_integer(const char *text, const char *key)
{
    char pattern[64];
    snprintf(pattern, sizeof pattern, "\"%s\": ", key);
    const char *at = strstr(text, pattern);
    return at ? strtoll(at + strlen(pattern), NULL, 10) : -1;
}

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        fail_msg("cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    assert_non_null(s);
    assert_int_equal(fread(s, 1, (size_t)n, f), (size_t)n);
    s[n] = '\0';
    fclose(f);
    return s;
}

static void test_cli(void **state)
{
    (void)state;
    const char *cli = getenv("VEBS_CLI");
    if (cli == NULL || cli[0] == '\0')
        skip();
    char *neutral_path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    char *pose_path = test_ict_path("FaceXModel/mouthFunnel.obj");
    char parts[1024], command[4096];
    snprintf(parts, sizeof parts, "%s/ict-facekit/parts.txt", getenv("VEBS_DATA_DIR"));
    char *report = test_tmp_path("check_report.json"), *bad = test_tmp_path("bad_parts.txt");
    remove(report);
    snprintf(command, sizeof command, "'%s' check '%s' --reference '%s' --parts '%s' --between 0 5 --report '%s' >/dev/null",
             cli, pose_path, neutral_path, parts, report);
    assert_int_equal(run(command), 0);

    /* the library's counts for the same files */
    vebs_mesh *neutral = test_load_obj(neutral_path), *pose = test_load_obj(pose_path);
    uint32_t nv = 0;
    double *pp = test_positions(pose, &nv), *rp = test_positions(neutral, NULL);
    int32_t *labels = ict_labels(nv);
    vebs_intersector *isect = NULL;
    CHECK_OK(vebs_intersector_create(NULL, pose, &isect));
    CHECK_OK(vebs_intersector_set_reference(isect, rp, nv, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_set_labels(isect, labels, nv));
    uint64_t total, fresh, between, between_new;
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 0, &total));
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 1, &fresh));
    CHECK_OK(vebs_intersector_count(isect, 0, 5, 0, &between));
    CHECK_OK(vebs_intersector_count(isect, 0, 5, 1, &between_new));
    char *json = read_text(report);
    assert_int_equal(json_integer(json, "intersecting_pairs"), (long long)total); /* "counts" comes first */
    assert_int_equal(json_integer(json, "new_intersecting_pairs"), (long long)fresh);
    const char *between_object = strstr(json, "\"between\": {");
    assert_non_null(between_object);
    assert_int_equal(json_integer(between_object, "part_a"), 0);
    assert_int_equal(json_integer(between_object, "part_b"), 5);
    assert_int_equal(json_integer(between_object, "intersecting_pairs"), (long long)between);
    assert_int_equal(json_integer(between_object, "new_intersecting_pairs"), (long long)between_new);
    print_message("vebs check mouthFunnel vs neutral: total %llu, new %llu, skin x teeth %llu (new %llu)\n",
                  (unsigned long long)total, (unsigned long long)fresh, (unsigned long long)between,
                  (unsigned long long)between_new);
    free(json);

    /* without a reference: total only, and the same total as a fresh intersector on the file */
    snprintf(command, sizeof command, "'%s' check '%s' --report '%s' >/dev/null", cli, pose_path, report);
    assert_int_equal(run(command), 0);
    json = read_text(report);
    assert_int_equal(json_integer(json, "intersecting_pairs"), (long long)total);
    assert_int_equal(json_integer(json, "new_intersecting_pairs"), -1);
    free(json);

    /* malformed input: clear message (on stderr), non-zero exit */
    FILE *f = fopen(bad, "w");
    assert_non_null(f);
    fputs("0\n1\nnot-a-label\n", f);
    fclose(f);
    const char *bad_commands[] = {
        "'%s' check /nonexistent/mesh.obj",
        "'%s' check '%s' --parts '%s'",              /* bad label file */
        "'%s' check '%s' --between 0 2",             /* --between needs --parts */
        "'%s' check '%s' --reference /nonexistent/ref.obj",
        "'%s' check '%s' --frobnicate",
        "'%s' check",
    };
    for (size_t i = 0; i < sizeof bad_commands / sizeof bad_commands[0]; i++) {
        char line[4096];
        snprintf(line, sizeof line, bad_commands[i], cli, pose_path, bad);
        strncat(line, " >/dev/null 2>&1", sizeof line - strlen(line) - 1);
        if (run(line) == 0)
            fail_msg("'%s' exited with 0", line);
    }
    /* a reference of another topology */
    char *other = test_ict_path("targets/remeshed_c.obj");
    snprintf(command, sizeof command, "'%s' check '%s' --reference '%s' >/dev/null 2>&1", cli, pose_path, other);
    assert_int_not_equal(run(command), 0);
    free(other);

    vebs_intersector_destroy(isect);
    vebs_mesh_destroy(neutral);
    vebs_mesh_destroy(pose);
    free(labels);
    free(pp);
    free(rp);
    free(report);
    free(bad);
    free(neutral_path);
    free(pose_path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sheets_brute_force),
        cmocka_unit_test(test_lattice_soup_brute_force),
        cmocka_unit_test(test_float_pose),
        cmocka_unit_test(test_reference_and_parts),
        cmocka_unit_test(test_incremental_against_full),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_ict),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
