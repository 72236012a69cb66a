/* One-sided virtual edges (VEBS_VE_MODE_ONE_SIDED, transfer/onesided.c) on a procedural, non-face
 * double layer: a strip folded into a U (lower layer, half-cylinder fold, upper layer). Targets of the
 * template's topology whose double layer is unlike the template's: turned by 90 degrees and 1.5 times
 * thicker, or 0.4 times as thick; source poses that slide the upper layer along the lower one (a
 * shear), press a bump into it, or both.
 *
 * - KKT: the active-set solution is the minimiser of its energy, 1/2 (x - x_p)^T H_all (x - x_p)
 *   - sum_e w_e t_e e0 . (x_a - x_b) with t >= 0, against a dense Cholesky solve of H_all built here
 *   from the energy's formula (docs/energy.md); the floors are recomputed here from their definition;
 *   no edge outside the active set (t_e = 0) is below its floor, nor any active one beyond the
 *   tolerance; the plain solution is returned unchanged where it meets every floor.
 * - No worse than plain: for every target and pose, the intersecting triangle pairs (all, and lower
 *   layer against upper) of the one-sided result exceed plain transfer's by at most max(2, 5%) (a pair
 *   count may move by a few with any tiny change of geometry). The case has teeth: closing-relative
 *   is worse than plain on the turned target, and plain puts the thin target's layers through each
 *   other, which the one-sided mode reduces.
 * - The threshold below which an edge has no floor (VEBS__ONESIDED_MIN_GAP h): a strip whose gap is
 *   just below it gets plain transfer bit for bit, one just above it is corrected.
 * - Switching modes and the stale state, the floor's bounds; the same bits on 1 and 4 threads. */
#include "common.h"

#include "base/core.h"
#include "transfer/onesided.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LAYER 20  /* columns of each layer */
#define FOLD 7    /* columns inside the fold */
#define WIDTH 10  /* vertices across the strip */
#define COLUMNS (2 * LAYER + FOLD)
#define VERTICES (COLUMNS * WIDTH)
#define TRIANGLES (2 * (COLUMNS - 1) * (WIDTH - 1))
#define EDGES (LAYER * WIDTH)
#define LENGTH 4.0
#define SPAN 2.0
#define FLOOR 0.5
#define PI 3.14159265358979323846

static uint32_t vertex(uint32_t column, uint32_t k) { return column * WIDTH + k; }

/* The folded strip with the given gap; turned: (x, y, z) -> (z, y, -x). Labels 0 lower, 1 fold,
 * 2 upper. */
static void strip_positions(double gap, int turned, double *p, int32_t *labels)
{
    double dx = LENGTH / (LAYER - 1), dy = SPAN / (WIDTH - 1), r = gap / 2, end = LENGTH;
    for (uint32_t i = 0; i < COLUMNS; i++) {
        double x, z;
        int32_t label;
        if (i < LAYER) {
            x = i * dx, z = 0, label = 0;
        } else if (i < LAYER + FOLD) {
            double theta = PI * (i - LAYER + 1) / (FOLD + 1);
            x = end + r * sin(theta), z = r * (1 - cos(theta)), label = 1;
        } else {
            x = end - (i - LAYER - FOLD) * dx, z = gap, label = 2;
        }
        for (uint32_t k = 0; k < WIDTH; k++) {
            double *q = p + 3 * vertex(i, k);
            q[0] = turned ? z : x, q[1] = k * dy, q[2] = turned ? -x : z;
            if (labels)
                labels[vertex(i, k)] = label;
        }
    }
}

static void strip_triangles(uint32_t *t)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i + 1 < COLUMNS; i++)
        for (uint32_t k = 0; k + 1 < WIDTH; k++) {
            uint32_t a = vertex(i, k), b = vertex(i + 1, k), c = vertex(i + 1, k + 1), d = vertex(i, k + 1);
            uint32_t q[6] = {a, b, c, a, c, d};
            memcpy(t + 3 * n, q, sizeof q);
            n += 2;
        }
}

/* Upper column LAYER + FOLD + j lies over lower column LAYER - 1 - j: one edge per upper vertex. */
static void strip_edges(uint32_t *pairs)
{
    for (uint32_t j = 0; j < LAYER; j++)
        for (uint32_t k = 0; k < WIDTH; k++) {
            uint32_t e = j * WIDTH + k;
            pairs[2 * e] = vertex(LAYER + FOLD + j, k);
            pairs[2 * e + 1] = vertex(LAYER - 1 - j, k);
        }
}

/* Source poses of the template (gap 1): 1 slide (x -= 2.5 z), 2 bump (the upper layer pressed down
 * by 0.7 at its centre), 3 both. */
static void pose(const double *rest, const int32_t *labels, int which, double *out)
{
    for (uint32_t v = 0; v < VERTICES; v++) {
        const double *p = rest + 3 * v;
        double *q = out + 3 * v;
        memcpy(q, p, 3 * sizeof *q);
        if (which & 2 && labels[v] == 2) {
            double dx = p[0] - LENGTH / 2, dy = p[1] - SPAN / 2;
            q[2] -= 0.7 * exp(-(dx * dx + dy * dy) / 0.64);
        }
        if (which & 1)
            q[0] -= 2.5 * p[2];
    }
}

typedef struct {
    double source_rest[3 * VERTICES], target_rest[3 * VERTICES];
    int32_t labels[VERTICES];
    uint32_t triangles[3 * TRIANGLES], pairs[2 * EDGES];
    vebs_mesh *source, *target;
    vebs_corr *corr;
    vebs_vedges *ve;
} strip_case;

static void case_make(strip_case *c, double gap, int turned)
{
    strip_positions(1.0, 0, c->source_rest, c->labels);
    strip_positions(gap, turned, c->target_rest, NULL);
    strip_triangles(c->triangles);
    strip_edges(c->pairs);
    CHECK_OK(vebs_mesh_create(NULL, c->source_rest, VERTICES, 24, VEBS_TYPE_FLOAT64, c->triangles, TRIANGLES, 12,
                              &c->source));
    CHECK_OK(vebs_mesh_create(NULL, c->target_rest, VERTICES, 24, VEBS_TYPE_FLOAT64, c->triangles, TRIANGLES, 12,
                              &c->target));
    CHECK_OK(vebs_corr_identity(NULL, c->source, c->target, &c->corr));
    CHECK_OK(vebs_vedges_from_pairs(NULL, c->target, c->pairs, EDGES, &c->ve));
}

static void case_free(strip_case *c)
{
    vebs_vedges_destroy(c->ve);
    vebs_corr_destroy(c->corr);
    vebs_mesh_destroy(c->source);
    vebs_mesh_destroy(c->target);
}

/* A solver of the case: mode 0 plain (no virtual edges), else the virtual-edge mode; assembled. The
 * alignment is off: it would map the whole turned target back into the template's frame, while the
 * case stands for a double layer turned where the rest of a target is not. */
static vebs_solver *case_solver(const strip_case *c, int32_t mode)
{
    vebs_solver *s = NULL;
    CHECK_OK(vebs_solver_create(NULL, c->source, c->target, c->corr, &s));
    CHECK_OK(vebs_solver_set_i32(s, VEBS_SOLVER_ALIGN, VEBS_ALIGN_NONE));
    if (mode) {
        CHECK_OK(vebs_solver_set_vedges(s, c->ve));
        CHECK_OK(vebs_solver_set_i32(s, VEBS_SOLVER_VE_MODE, mode));
        CHECK_OK(vebs_solver_set_f64(s, VEBS_SOLVER_VE_FLOOR, FLOOR));
    }
    CHECK_OK(vebs_solver_assemble(s));
    return s;
}

static void case_solve(const vebs_solver *s, const double *source, double *out)
{
    CHECK_OK(vebs_solver_solve(s, source, VERTICES, 24, VEBS_TYPE_FLOAT64, NULL, out, VERTICES, 24, VEBS_TYPE_FLOAT64));
}

/* ---- The dense reference ------------------------------------------------------------------------ */

static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1], c[1] = a[2] * b[0] - a[0] * b[2], c[2] = a[0] * b[1] - a[1] * b[0];
}

/* H_all (n x n, one coordinate) from the energy: per triangle q_i . q_j (q1 = -(r1 + r2), q2 = r1,
 * q3 = r2, r the rows of V^-1, V = [v2 - v1, v3 - v1, c / sqrt|c|]), per edge w = alpha / |e0|^2 with
 * alpha 1, the anchor eps / h^2 with eps 1e-3 and h the mean edge length. */
static void dense_matrix(const strip_case *c, double h, double *H)
{
    const double *x = c->target_rest;
    memset(H, 0, sizeof(double) * VERTICES * VERTICES);
    for (uint32_t t = 0; t < TRIANGLES; t++) {
        const uint32_t *tri = c->triangles + 3 * t;
        double e1[3], e2[3], n[3], m[3], r1[3], r2[3], q[9];
        for (int k = 0; k < 3; k++)
            e1[k] = x[3 * tri[1] + k] - x[3 * tri[0] + k], e2[k] = x[3 * tri[2] + k] - x[3 * tri[0] + k];
        cross(e1, e2, n);
        double scale = 1 / sqrt(sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]));
        for (int k = 0; k < 3; k++)
            m[k] = n[k] * scale;
        /* Rows of V^-1 for the columns e1, e2, m: (e2 x m) / det and (m x e1) / det, det = e1 . (e2 x m). */
        cross(e2, m, r1);
        cross(m, e1, r2);
        double det = e1[0] * r1[0] + e1[1] * r1[1] + e1[2] * r1[2];
        for (int k = 0; k < 3; k++)
            q[k] = -(r1[k] + r2[k]) / det, q[3 + k] = r1[k] / det, q[6 + k] = r2[k] / det;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                H[tri[i] * VERTICES + tri[j]] +=
                    q[3 * i] * q[3 * j] + q[3 * i + 1] * q[3 * j + 1] + q[3 * i + 2] * q[3 * j + 2];
    }
    for (uint32_t e = 0; e < EDGES; e++) {
        uint32_t a = c->pairs[2 * e], b = c->pairs[2 * e + 1];
        double d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += (x[3 * a + k] - x[3 * b + k]) * (x[3 * a + k] - x[3 * b + k]);
        H[a * VERTICES + a] += 1 / d2, H[b * VERTICES + b] += 1 / d2;
        H[a * VERTICES + b] -= 1 / d2, H[b * VERTICES + a] -= 1 / d2;
    }
    for (uint32_t v = 0; v < VERTICES; v++)
        H[v * VERTICES + v] += 1e-3 / (h * h);
}

/* Solves H y = b in place (dense Cholesky; H is overwritten by its factor). */
static void dense_solve(double *H, double *b)
{
    const uint32_t n = VERTICES;
    for (uint32_t j = 0; j < n; j++) {
        double d = H[j * n + j];
        for (uint32_t k = 0; k < j; k++)
            d -= H[j * n + k] * H[j * n + k];
        assert_true(d > 0);
        H[j * n + j] = sqrt(d);
        for (uint32_t i = j + 1; i < n; i++) {
            double s = H[i * n + j];
            for (uint32_t k = 0; k < j; k++)
                s -= H[i * n + k] * H[j * n + k];
            H[i * n + j] = s / H[j * n + j];
        }
    }
    for (uint32_t i = 0; i < n; i++) {
        for (uint32_t k = 0; k < i; k++)
            b[i] -= H[i * n + k] * b[k];
        b[i] /= H[i * n + i];
    }
    for (uint32_t i = n; i-- > 0;) {
        for (uint32_t k = i + 1; k < n; k++)
            b[i] -= H[k * n + i] * b[k];
        b[i] /= H[i * n + i];
    }
}

/* The relative gap of edge e in positions x: (x_a - x_b) . e0 / |e0|^2. */
static double relative_gap(const strip_case *c, const double *x, uint32_t e)
{
    uint32_t a = c->pairs[2 * e], b = c->pairs[2 * e + 1];
    double dot = 0, ee = 0;
    for (int k = 0; k < 3; k++) {
        double e0 = c->target_rest[3 * a + k] - c->target_rest[3 * b + k];
        dot += (x[3 * a + k] - x[3 * b + k]) * e0, ee += e0 * e0;
    }
    return dot / ee;
}

/* The floor of edge e from its definition: min(r, FLOOR r), r = min(1, relative gap of the source
 * pair); none (-inf) for an edge shorter than VEBS__ONESIDED_MIN_GAP h. */
static double floor_of(const strip_case *c, const double *source, double h, uint32_t e)
{
    uint32_t a = c->pairs[2 * e], b = c->pairs[2 * e + 1];
    double dot = 0, uu = 0, ee = 0;
    for (int k = 0; k < 3; k++) {
        double u0 = c->source_rest[3 * a + k] - c->source_rest[3 * b + k];
        double e0 = c->target_rest[3 * a + k] - c->target_rest[3 * b + k];
        dot += (source[3 * a + k] - source[3 * b + k]) * u0, uu += u0 * u0, ee += e0 * e0;
    }
    if (sqrt(ee) < VEBS__ONESIDED_MIN_GAP * h)
        return -HUGE_VAL;
    double r = fmin(1, dot / uu);
    return fmin(r, FLOOR * r);
}

static void test_kkt(void **state)
{
    (void)state;
    strip_case *c = calloc(1, sizeof *c);
    case_make(c, 0.4, 0);
    double *source = malloc(sizeof(double) * 3 * VERTICES), *plain = malloc(sizeof(double) * 3 * VERTICES);
    double *result = malloc(sizeof(double) * 3 * VERTICES), *u = malloc(sizeof(double) * 3 * VERTICES);
    double *H = malloc(sizeof(double) * VERTICES * VERTICES), *rhs = malloc(sizeof(double) * VERTICES);
    double floors[EDGES], t[EDGES], displacement[3 * VERTICES];
    uint32_t position[VERTICES];
    pose(c->source_rest, c->labels, 2, source);
    vebs_solver *p = case_solver(c, 0), *s = case_solver(c, VEBS_VE_MODE_ONE_SIDED);
    case_solve(p, source, plain);
    case_solve(s, source, result);
    /* The floors against their definition. */
    for (uint32_t i = 0; i < 3 * VERTICES; i++)
        displacement[i] = source[i] - c->source_rest[i];
    assert_int_equal(s->system->edge_count, EDGES);
    vebs__onesided_floors(s, s->system, displacement, FLOOR, floors);
    double h = 0;
    CHECK_OK(vebs_mesh_get_f64(c->target, VEBS_MESH_MEAN_EDGE_LENGTH, &h));
    for (uint32_t e = 0; e < EDGES; e++)
        assert_true(fabs(floors[e] - floor_of(c, source, h, e)) < 1e-12);
    /* The correction of the plain solution gives the solver's result, and its targets t. */
    for (uint32_t v = 0; v < VERTICES; v++) {
        position[v] = v;
        for (int k = 0; k < 3; k++)
            u[k * VERTICES + v] = plain[3 * v + k] - c->target_rest[3 * v + k];
    }
    vebs__onesided_stats stats;
    memset(&stats, 0, sizeof stats);
    CHECK_OK(vebs__onesided_correct(s->base.ctx, s->system, c->target_rest, position, VERTICES, 1, floors, u, t,
                                    &stats));
    assert_int_equal(stats.corrected, 1);
    assert_true(stats.solves >= 1 && stats.unmet == 0);
    uint32_t active = 0;
    double worst_plain = INFINITY, worst = INFINITY;
    for (uint32_t e = 0; e < EDGES; e++) {
        double r = relative_gap(c, result, e);
        assert_true(t[e] >= 0);
        active += t[e] > 0;
        /* No edge below its floor beyond the tolerance; the active set holds every edge that was. */
        assert_true(r >= floors[e] - VEBS__ONESIDED_TOLERANCE - 1e-9);
        if (relative_gap(c, plain, e) < floors[e] - VEBS__ONESIDED_TOLERANCE)
            assert_true(t[e] > 0);
        worst_plain = fmin(worst_plain, relative_gap(c, plain, e) - floors[e]);
        worst = fmin(worst, r - floors[e]);
    }
    print_message("KKT case: %u of %u edges active after %llu solves; worst gap - floor: plain %.3f, one-sided %.3f\n",
                  active, EDGES, (unsigned long long)stats.solves, worst_plain, worst);
    assert_true(active > 0 && worst_plain < -0.5);
    for (uint32_t v = 0; v < VERTICES; v++)
        for (int k = 0; k < 3; k++)
            assert_true(fabs(c->target_rest[3 * v + k] + u[k * VERTICES + v] - result[3 * v + k]) < 1e-12);
    /* The minimiser of the energy with these t: H_all (x - x_p) = sum_e w_e t_e e0 (+a, -b), solved
     * densely per coordinate. */
    double largest = 0;
    for (int k = 0; k < 3; k++) {
        memset(rhs, 0, sizeof(double) * VERTICES);
        for (uint32_t e = 0; e < EDGES; e++) {
            uint32_t a = c->pairs[2 * e], b = c->pairs[2 * e + 1];
            double d2 = 0;
            for (int j = 0; j < 3; j++)
                d2 += (c->target_rest[3 * a + j] - c->target_rest[3 * b + j]) *
                      (c->target_rest[3 * a + j] - c->target_rest[3 * b + j]);
            double f = t[e] / d2 * (c->target_rest[3 * a + k] - c->target_rest[3 * b + k]);
            rhs[a] += f, rhs[b] -= f;
        }
        dense_matrix(c, h, H);
        dense_solve(H, rhs);
        for (uint32_t v = 0; v < VERTICES; v++)
            largest = fmax(largest, fabs(plain[3 * v + k] + rhs[v] - result[3 * v + k]));
    }
    print_message("KKT case: largest deviation from the dense reference %.3g\n", largest);
    assert_true(largest < 1e-8);
    /* A pose whose plain solution meets every floor (the slide) comes back unchanged. */
    pose(c->source_rest, c->labels, 1, source);
    case_solve(p, source, plain);
    case_solve(s, source, result);
    for (uint32_t i = 0; i < 3 * VERTICES; i++)
        assert_true(plain[i] == result[i]);
    vebs_solver_destroy(p);
    vebs_solver_destroy(s);
    case_free(c);
    free(c), free(source), free(plain), free(result), free(u), free(H), free(rhs);
}

/* ---- No worse than plain ------------------------------------------------------------------------ */

static int worse(uint64_t value, uint64_t plain) { return (double)value > (double)plain + fmax(2, 0.05 * plain); }

static void count_pairs(vebs_intersector *isect, const double *x, uint64_t *all, uint64_t *layers)
{
    CHECK_OK(vebs_intersector_update(isect, x, VERTICES, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_intersector_count(isect, -1, -1, 0, all));
    CHECK_OK(vebs_intersector_count(isect, 0, 2, 0, layers));
}

static void test_no_worse_than_plain(void **state)
{
    (void)state;
    const struct {
        const char *name;
        double gap;
        int turned;
    } targets[2] = {{"turned, 1.5 x thicker", 1.5, 1}, {"0.4 x as thick", 0.4, 0}};
    const char *poses[4] = {"", "slide", "bump", "slide + bump"};
    const int32_t modes[3] = {0, VEBS_VE_MODE_CLOSING_RELATIVE, VEBS_VE_MODE_ONE_SIDED};
    double *source = malloc(sizeof(double) * 3 * VERTICES), *x = malloc(sizeof(double) * 3 * VERTICES);
    for (int i = 0; i < 2; i++) {
        strip_case *c = calloc(1, sizeof *c);
        case_make(c, targets[i].gap, targets[i].turned);
        vebs_intersector *isect = NULL;
        CHECK_OK(vebs_intersector_create(NULL, c->target, &isect));
        CHECK_OK(vebs_intersector_set_labels(isect, c->labels, VERTICES));
        vebs_solver *solvers[3];
        for (int m = 0; m < 3; m++)
            solvers[m] = case_solver(c, modes[m]);
        for (int which = 1; which <= 3; which++) {
            uint64_t all[3], layers[3];
            pose(c->source_rest, c->labels, which, source);
            for (int m = 0; m < 3; m++) {
                case_solve(solvers[m], source, x);
                count_pairs(isect, x, &all[m], &layers[m]);
            }
            print_message("%s, %s: pairs (all / lower-upper) plain %llu / %llu, closing-relative %llu / %llu, "
                          "one-sided %llu / %llu\n",
                          targets[i].name, poses[which], (unsigned long long)all[0], (unsigned long long)layers[0],
                          (unsigned long long)all[1], (unsigned long long)layers[1], (unsigned long long)all[2],
                          (unsigned long long)layers[2]);
            assert_false(worse(all[2], all[0]));
            assert_false(worse(layers[2], layers[0]));
            if (targets[i].turned && which == 1)
                assert_true(worse(all[1], all[0]));
            if (!targets[i].turned && which == 2)
                assert_true(layers[0] > 0 && layers[2] < layers[0]);
        }
        for (int m = 0; m < 3; m++)
            vebs_solver_destroy(solvers[m]);
        vebs_intersector_destroy(isect);
        case_free(c);
        free(c);
    }
    free(source), free(x);
}

/* Edges shorter than VEBS__ONESIDED_MIN_GAP h have no floor: on a target whose gap is 0.9 times that
 * length the bump pose (which drives plain transfer's layers through each other) comes back as plain
 * transfer bit for bit, and on one whose gap is 1.1 times it the same pose is corrected: the result
 * differs from plain and its worst edge is closer to its floor (the bump is deeper than MAX_TARGET
 * rest gaps can raise, so not every floor is met). h is the target's own mean edge length, which the
 * fold's radius changes: the gap is found by a fixed-point iteration on it. The floors below the
 * threshold are taken from their definition without it (floor_of with a smaller h). */
static void test_min_gap(void **state)
{
    (void)state;
    double *source = malloc(sizeof(double) * 3 * VERTICES), *plain = malloc(sizeof(double) * 3 * VERTICES);
    double *result = malloc(sizeof(double) * 3 * VERTICES);
    const double factors[2] = {0.9, 1.1};
    for (int i = 0; i < 2; i++) {
        double gap = 0.2, h = 0;
        strip_case *c = NULL;
        for (int k = 0; k < 4; k++) {
            if (c)
                case_free(c), free(c);
            c = calloc(1, sizeof *c);
            case_make(c, gap, 0);
            CHECK_OK(vebs_mesh_get_f64(c->target, VEBS_MESH_MEAN_EDGE_LENGTH, &h));
            gap = factors[i] * VEBS__ONESIDED_MIN_GAP * h;
        }
        double length = c->target_rest[3 * c->pairs[0] + 2] - c->target_rest[3 * c->pairs[1] + 2];
        assert_true(i == 0 ? length < VEBS__ONESIDED_MIN_GAP * h : length > VEBS__ONESIDED_MIN_GAP * h);
        pose(c->source_rest, c->labels, 2, source);
        vebs_solver *p = case_solver(c, 0), *s = case_solver(c, VEBS_VE_MODE_ONE_SIDED);
        case_solve(p, source, plain);
        case_solve(s, source, result);
        double worst_plain = INFINITY, worst = INFINITY, floors[EDGES];
        double displacement[3 * VERTICES];
        for (uint32_t v = 0; v < 3 * VERTICES; v++)
            displacement[v] = source[v] - c->source_rest[v];
        vebs__onesided_floors(s, s->system, displacement, FLOOR, floors);
        int differs = 0;
        for (uint32_t v = 0; v < 3 * VERTICES; v++)
            differs |= plain[v] != result[v];
        for (uint32_t e = 0; e < EDGES; e++) {
            double floor = floor_of(c, source, h, e);
            assert_true(floors[e] == floor || fabs(floors[e] - floor) < 1e-12);
            double unthresholded = floor_of(c, source, 0.6 * h, e);
            worst_plain = fmin(worst_plain, relative_gap(c, plain, e) - unthresholded);
            worst = fmin(worst, relative_gap(c, result, e) - unthresholded);
        }
        print_message("gap %.4f (%.2f h): worst edge below its floor by %.3f in plain transfer, one-sided %s (%.3f)\n",
                      length, length / h, -worst_plain, differs ? "corrected" : "plain bit for bit", -worst);
        assert_true(worst_plain < -0.5);
        if (i == 0) {
            assert_false(differs);
        } else {
            assert_true(differs);
            assert_true(worst > worst_plain + 0.5);
        }
        vebs_solver_destroy(p);
        vebs_solver_destroy(s);
        case_free(c);
        free(c);
    }
    free(source), free(plain), free(result);
}

/* Switching an assembled solver to ONE_SIDED needs the plain factor: stale until assembled again. */
static void test_stale_and_bounds(void **state)
{
    (void)state;
    strip_case *c = calloc(1, sizeof *c);
    case_make(c, 0.4, 0);
    vebs_solver *s = case_solver(c, VEBS_VE_MODE_CLOSING_RELATIVE);
    int32_t assembled = 0;
    CHECK_OK(vebs_solver_set_i32(s, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_ONE_SIDED));
    CHECK_OK(vebs_solver_get_i32(s, VEBS_SOLVER_ASSEMBLED, &assembled));
    assert_int_equal(assembled, 0);
    double *x = malloc(sizeof(double) * 3 * VERTICES);
    assert_int_equal(vebs_solver_solve(s, c->source_rest, VERTICES, 24, VEBS_TYPE_FLOAT64, NULL, x, VERTICES, 24,
                                       VEBS_TYPE_FLOAT64),
                     VEBS_ERROR_STALE);
    CHECK_OK(vebs_solver_assemble(s));
    CHECK_OK(vebs_solver_set_i32(s, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_GRADIENT));
    CHECK_OK(vebs_solver_set_i32(s, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_ONE_SIDED));
    CHECK_OK(vebs_solver_get_i32(s, VEBS_SOLVER_ASSEMBLED, &assembled));
    assert_int_equal(assembled, 1);
    /* The rest pose gives the target rest back. */
    case_solve(s, c->source_rest, x);
    for (uint32_t i = 0; i < 3 * VERTICES; i++)
        assert_true(x[i] == c->target_rest[i]);
    double lo = 0, hi = 0, value = 0;
    CHECK_OK(vebs_solver_bounds_f64(VEBS_SOLVER_VE_FLOOR, &lo, &hi));
    assert_true(lo == 0 && hi == 1);
    assert_int_equal(vebs_solver_set_f64(s, VEBS_SOLVER_VE_FLOOR, 1.5), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_solver_set_i32(s, VEBS_SOLVER_VE_MODE, 5), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_solver_get_f64(s, VEBS_SOLVER_VE_FLOOR, &value));
    assert_true(value == FLOOR);
    vebs_solver_destroy(s);
    case_free(c);
    free(c), free(x);
}

/* The result does not depend on the thread count: a batch of three poses on 1 and on 4 threads gives
 * the same bits. */
static void test_threads(void **state)
{
    (void)state;
    strip_case *c = calloc(1, sizeof *c);
    case_make(c, 0.4, 0);
    double *sources = malloc(sizeof(double) * 9 * VERTICES), *out[2];
    for (int which = 1; which <= 3; which++)
        pose(c->source_rest, c->labels, which, sources + 3 * VERTICES * (which - 1));
    for (int k = 0; k < 2; k++) {
        vebs_context *ctx = NULL;
        vebs_solver *s = NULL;
        CHECK_OK(vebs_context_create(&ctx));
        CHECK_OK(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, k ? 4 : 1));
        CHECK_OK(vebs_solver_create(ctx, c->source, c->target, c->corr, &s));
        CHECK_OK(vebs_solver_set_vedges(s, c->ve));
        CHECK_OK(vebs_solver_set_i32(s, VEBS_SOLVER_VE_MODE, VEBS_VE_MODE_ONE_SIDED));
        CHECK_OK(vebs_solver_assemble(s));
        out[k] = malloc(sizeof(double) * 9 * VERTICES);
        CHECK_OK(vebs_solver_solve_batch(s, 3, sources, VERTICES, 24 * VERTICES, 24, VEBS_TYPE_FLOAT64, NULL, out[k],
                                         VERTICES, 24 * VERTICES, 24, VEBS_TYPE_FLOAT64));
        vebs_solver_destroy(s);
        vebs_context_destroy(ctx);
    }
    assert_memory_equal(out[0], out[1], sizeof(double) * 9 * VERTICES);
    case_free(c);
    free(c), free(sources), free(out[0]), free(out[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kkt),
        cmocka_unit_test(test_no_worse_than_plain),
        cmocka_unit_test(test_min_gap),
        cmocka_unit_test(test_stale_and_bounds),
        cmocka_unit_test(test_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
