/* Bounded least squares (lib/numeric/bounded_lsq.c): the active-set answer against brute-force enumeration of
 * every working set on small problems, against the KKT conditions on large ill-conditioned ones, from
 * any warm start, and its failure on singular systems. */
#include "common.h"

#include "numeric/bounded_lsq.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A random least-squares problem min ||A w - b||^2 + shift ||w||^2 in normal form: H = A^T A (n x n,
 * row-major), c = A^T b. A has n + 3 rows; `correlation` mixes one common column into all (the ICT
 * shapes overlap like this), and b = A w0 for a w0 in [-0.6, 1.6], so some weights end on each bound. */
static void random_problem(uint64_t *rng, uint32_t n, double correlation, double *h, double *c)
{
    uint32_t m = n + 3;
    double *a = malloc((size_t)m * n * sizeof *a), *common = malloc(m * sizeof *common);
    double *w0 = malloc(n * sizeof *w0), *b = malloc(m * sizeof *b);
    assert_non_null(a), assert_non_null(common), assert_non_null(w0), assert_non_null(b);
    for (uint32_t r = 0; r < m; r++)
        common[r] = test_rand_uniform(rng) - 0.5;
    for (uint32_t r = 0; r < m; r++)
        for (uint32_t j = 0; j < n; j++)
            a[(size_t)r * n + j] = test_rand_uniform(rng) - 0.5 + correlation * common[r];
    for (uint32_t j = 0; j < n; j++)
        w0[j] = -0.6 + 2.2 * test_rand_uniform(rng);
    for (uint32_t r = 0; r < m; r++) {
        b[r] = 0.01 * (test_rand_uniform(rng) - 0.5);
        for (uint32_t j = 0; j < n; j++)
            b[r] += a[(size_t)r * n + j] * w0[j];
    }
    for (uint32_t i = 0; i < n; i++) {
        c[i] = 0;
        for (uint32_t r = 0; r < m; r++)
            c[i] += a[(size_t)r * n + i] * b[r];
        for (uint32_t j = 0; j < n; j++) {
            double s = 0;
            for (uint32_t r = 0; r < m; r++)
                s += a[(size_t)r * n + i] * a[(size_t)r * n + j];
            h[(size_t)i * n + j] = s;
        }
    }
    free(a), free(common), free(w0), free(b);
}

static double objective(uint32_t n, const double *h, double shift, const double *c, const double *w)
{
    long double q = 0;
    for (uint32_t i = 0; i < n; i++) {
        long double hw = (long double)shift * w[i];
        for (uint32_t j = 0; j < n; j++)
            hw += (long double)h[(size_t)i * n + j] * w[j];
        q += 0.5L * w[i] * hw - (long double)c[i] * w[i];
    }
    return (double)q;
}

/* Gaussian elimination with partial pivoting on a k x k system (an independent reference for the
 * solver's Cholesky). Returns 0 when singular. */
static int gauss_solve(uint32_t k, double *m, double *x)
{
    for (uint32_t col = 0; col < k; col++) {
        uint32_t piv = col;
        for (uint32_t r = col + 1; r < k; r++)
            if (fabs(m[(size_t)r * k + col]) > fabs(m[(size_t)piv * k + col]))
                piv = r;
        if (fabs(m[(size_t)piv * k + col]) < 1e-300)
            return 0;
        for (uint32_t j = 0; j < k; j++) {
            double t = m[(size_t)col * k + j];
            m[(size_t)col * k + j] = m[(size_t)piv * k + j];
            m[(size_t)piv * k + j] = t;
        }
        double t = x[col];
        x[col] = x[piv], x[piv] = t;
        for (uint32_t r = col + 1; r < k; r++) {
            double f = m[(size_t)r * k + col] / m[(size_t)col * k + col];
            for (uint32_t j = col; j < k; j++)
                m[(size_t)r * k + j] -= f * m[(size_t)col * k + j];
            x[r] -= f * x[col];
        }
    }
    for (uint32_t r = k; r-- > 0;) {
        double s = x[r];
        for (uint32_t j = r + 1; j < k; j++)
            s -= m[(size_t)r * k + j] * x[j];
        x[r] = s / m[(size_t)r * k + r];
    }
    return 1;
}

/* Brute force: every assignment of each weight to 0, 1 or free (3^n working sets); the free weights
 * solve their equality-constrained subproblem; among the feasible candidates the lowest objective is
 * the minimiser (the minimiser itself is the candidate whose free set is its interior weights). */
static void brute_force(uint32_t n, const double *h, double shift, const double *c, double *best)
{
    uint32_t total = 1;
    for (uint32_t i = 0; i < n; i++)
        total *= 3;
    double best_q = INFINITY;
    double *w = malloc(n * sizeof *w), *m = malloc((size_t)n * n * sizeof *m), *x = malloc(n * sizeof *x);
    uint32_t *free_index = malloc(n * sizeof *free_index);
    assert_non_null(w), assert_non_null(m), assert_non_null(x), assert_non_null(free_index);
    for (uint32_t code = 0; code < total; code++) {
        uint32_t k = 0, digits = code;
        for (uint32_t i = 0; i < n; i++, digits /= 3) {
            w[i] = digits % 3 == 1 ? 1.0 : 0.0;
            if (digits % 3 == 2)
                free_index[k++] = i;
        }
        for (uint32_t a = 0; a < k; a++) {
            uint32_t i = free_index[a];
            x[a] = c[i];
            for (uint32_t j = 0; j < n; j++)
                x[a] -= h[(size_t)i * n + j] * w[j]; /* free weights are 0 in w here */
            for (uint32_t b = 0; b < k; b++)
                m[(size_t)a * k + b] = h[(size_t)i * n + free_index[b]] + (a == b ? shift : 0);
        }
        if (!gauss_solve(k, m, x))
            continue;
        int feasible = 1;
        for (uint32_t a = 0; a < k; a++) {
            if (x[a] < -1e-12 || x[a] > 1 + 1e-12)
                feasible = 0;
            w[free_index[a]] = x[a] < 0 ? 0 : x[a] > 1 ? 1 : x[a];
        }
        if (!feasible)
            continue;
        double q = objective(n, h, shift, c, w);
        if (q < best_q) {
            best_q = q;
            memcpy(best, w, n * sizeof *w);
        }
    }
    free(w), free(m), free(x), free(free_index);
}

/* Largest violation of the KKT conditions (bounded_lsq.h), each relative to the scale of its row:
 * infeasibility, |g_i| for interior weights, the wrong-signed part of g_i at a bound. */
static double kkt_violation(uint32_t n, const double *h, double shift, const double *c, const double *w)
{
    double worst = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (!(w[i] >= 0 && w[i] <= 1))
            return INFINITY;
        long double g = (long double)shift * w[i] - c[i];
        double scale = fabs(c[i]) + shift;
        for (uint32_t j = 0; j < n; j++) {
            g += (long double)h[(size_t)i * n + j] * w[j];
            scale += fabs(h[(size_t)i * n + j]);
        }
        double v = w[i] == 0 ? fmax(0.0, (double)-g) : w[i] == 1 ? fmax(0.0, (double)g) : fabs((double)g);
        worst = fmax(worst, v / scale);
    }
    return worst;
}

static int32_t solve(uint32_t n, const double *h, double shift, const double *c, double *w, uint32_t *steps)
{
    size_t size = vebs__bounded_lsq_work_size(n);
    void *work = malloc(size ? size : 1);
    assert_non_null(work);
    int32_t status = vebs__bounded_lsq_solve(n, h, shift, c, w, work, steps);
    free(work);
    return status;
}

static void test_against_brute_force(void **state)
{
    (void)state;
    uint64_t rng = 12345;
    double h[49], c[7], w[7], best[7];
    int at_bound = 0, interior = 0;
    for (int trial = 0; trial < 400; trial++) {
        uint32_t n = 1 + (uint32_t)(trial % 7);
        double shift = trial % 3 == 0 ? 0.0 : 1e-3 * (trial % 5);
        random_problem(&rng, n, (trial % 4) * 0.5, h, c);
        brute_force(n, h, shift, c, best);
        /* Warm starts: cold (zeros), all ones, random values outside and inside the box. */
        for (int start = 0; start < 3; start++) {
            for (uint32_t i = 0; i < n; i++)
                w[i] = start == 0 ? 0.0 : start == 1 ? 1.0 : -1 + 3 * test_rand_uniform(&rng);
            uint32_t steps = 0;
            CHECK_OK(solve(n, h, shift, c, w, &steps));
            for (uint32_t i = 0; i < n; i++)
                if (fabs(w[i] - best[i]) > 1e-9)
                    fail_msg("trial %d (n %u, start %d): w[%u] = %.15g, brute force %.15g", trial, n, start, i, w[i],
                             best[i]);
            assert_true(objective(n, h, shift, c, w) <= objective(n, h, shift, c, best) + 1e-12);
        }
        for (uint32_t i = 0; i < n; i++) {
            at_bound += best[i] == 0 || best[i] == 1;
            interior += best[i] > 0 && best[i] < 1;
        }
    }
    /* The problems exercise both kinds of weights. */
    assert_true(at_bound > 200);
    assert_true(interior > 200);
}

static void test_kkt_large_ill_conditioned(void **state)
{
    (void)state;
    uint64_t rng = 99;
    const uint32_t n = 57;
    double *h = malloc(n * n * sizeof *h), *c = malloc(n * sizeof *c), *w = malloc(n * sizeof *w);
    double *first = malloc(n * sizeof *first);
    assert_non_null(h), assert_non_null(c), assert_non_null(w), assert_non_null(first);
    for (int trial = 0; trial < 40; trial++) {
        /* correlation up to 20: columns nearly parallel, condition numbers around 1e6 */
        random_problem(&rng, n, 5.0 * (trial % 5), h, c);
        double shift = trial % 2 ? 0.0 : 1e-6;
        for (int start = 0; start < 4; start++) {
            for (uint32_t i = 0; i < n; i++)
                w[i] = start == 0 ? 0.0 : start == 1 ? 1.0 : start == 2 ? 0.5 : test_rand_uniform(&rng);
            uint32_t steps = 0;
            CHECK_OK(solve(n, h, shift, c, w, &steps));
            double v = kkt_violation(n, h, shift, c, w);
            if (v > 1e-10)
                fail_msg("trial %d start %d: KKT violation %.3g after %u steps", trial, start, v, steps);
            if (start == 0)
                memcpy(first, w, n * sizeof *w);
            else
                for (uint32_t i = 0; i < n; i++)
                    assert_true(fabs(w[i] - first[i]) < 1e-6); /* the minimiser is unique */
        }
        /* Warm start at the answer: one subspace solve confirms it and changes nothing beyond rounding. */
        memcpy(w, first, n * sizeof *w);
        uint32_t steps = 0;
        CHECK_OK(solve(n, h, shift, c, w, &steps));
        assert_int_equal(steps, 1);
        for (uint32_t i = 0; i < n; i++)
            assert_true(fabs(w[i] - first[i]) < 1e-9);
    }
    free(h), free(c), free(w), free(first);
}

static void test_interior_and_bounds(void **state)
{
    (void)state;
    /* H = diag(2, 4, 1) + coupling, c chosen from a target inside the box: w = H^-1 c exactly. */
    const double h[9] = {2, 0.5, 0, 0.5, 4, 0.25, 0, 0.25, 1};
    const double target[3] = {0.25, 0.5, 0.75};
    double c[3], w[3] = {0, 0, 0}, m[9], x[3];
    for (int i = 0; i < 3; i++) {
        c[i] = 0;
        for (int j = 0; j < 3; j++)
            c[i] += h[3 * i + j] * target[j];
    }
    CHECK_OK(solve(3, h, 0.0, c, w, NULL));
    memcpy(m, h, sizeof m), memcpy(x, c, sizeof x);
    assert_true(gauss_solve(3, m, x));
    for (int i = 0; i < 3; i++) {
        assert_true(fabs(w[i] - target[i]) < 1e-14);
        assert_true(fabs(w[i] - x[i]) < 1e-14);
    }
    /* A target beyond both bounds on a diagonal system: the answer is the clipped target, bounds exact. */
    const double d[9] = {3, 0, 0, 0, 2, 0, 0, 0, 5};
    const double far[3] = {-2, 7, 0.5};
    for (int i = 0; i < 3; i++)
        c[i] = d[4 * i] * far[i];
    w[0] = w[1] = w[2] = 0.5;
    CHECK_OK(solve(3, d, 0.0, c, w, NULL));
    assert_true(w[0] == 0.0);
    assert_true(w[1] == 1.0);
    assert_true(fabs(w[2] - 0.5) < 1e-15);
    /* The shift is a ridge: (d + s I) w = c. */
    double shifted[3] = {0, 0, 0};
    const double cc[3] = {1, 1, 1};
    CHECK_OK(solve(3, d, 1.0, cc, shifted, NULL));
    assert_true(fabs(shifted[0] - 0.25) < 1e-15);
    assert_true(fabs(shifted[1] - 1.0 / 3.0) < 1e-15);
    assert_true(fabs(shifted[2] - 1.0 / 6.0) < 1e-15);
}

static void test_degenerate_multiplier(void **state)
{
    (void)state;
    /* The unconstrained minimiser (0, 0.5) sits exactly on weight 0's bound, so at the answer that
     * bound's multiplier is exactly 0: no cycling, the exact answer from every start. */
    const double h[4] = {2, 1, 1, 2};
    const double c[2] = {0.5, 1}; /* H (0, 0.5) */
    double starts[4][2] = {{0, 0}, {1, 1}, {0.5, 0.5}, {0, 1}};
    for (int s = 0; s < 4; s++) {
        double w[2] = {starts[s][0], starts[s][1]};
        CHECK_OK(solve(2, h, 0.0, c, w, NULL));
        /* w0 exactly on its bound; w1 to the rounding of the Cholesky solve (1/sqrt(2)/sqrt(2)) */
        if (!(w[0] == 0.0 && fabs(w[1] - 0.5) <= 1e-15))
            fail_msg("start %d: w = (%.17g, %.17g)", s, w[0], w[1]);
        assert_true(kkt_violation(2, h, 0.0, c, w) <= 1e-15);
    }
}

static void test_singular(void **state)
{
    (void)state;
    /* Two equal columns: H = [[1, 1], [1, 1]] is singular. From a start with both free the free block
     * cannot be factorised: the solver says so and names the weight; a ridge makes it definite. */
    const double h[4] = {1, 1, 1, 1};
    const double c[2] = {0.5, 0.5};
    double w[2] = {0.3, 0.3};
    assert_int_equal(solve(2, h, 0.0, c, w, NULL), VEBS_ERROR_NOT_POSITIVE_DEFINITE);
    assert_non_null(strstr(vebs_last_error_message(), "weight 1"));
    assert_true(w[0] >= 0 && w[0] <= 1 && w[1] >= 0 && w[1] <= 1);
    w[0] = w[1] = 0.3;
    CHECK_OK(solve(2, h, 1e-9, c, w, NULL));
    /* The ridge picks the minimum-norm split of w0 + w1 = 0.5. */
    assert_true(fabs(w[0] - 0.25) < 1e-6 && fabs(w[1] - 0.25) < 1e-6);
    /* A zero column with no ridge. */
    const double z[4] = {0, 0, 0, 1};
    double v[2] = {0.5, 0.5};
    assert_int_equal(solve(2, z, 0.0, c, v, NULL), VEBS_ERROR_NOT_POSITIVE_DEFINITE);
    assert_non_null(strstr(vebs_last_error_message(), "weight 0"));
}

static void test_empty(void **state)
{
    (void)state;
    uint32_t steps = 7;
    CHECK_OK(solve(0, NULL, 0.0, NULL, NULL, &steps));
    assert_int_equal(steps, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_against_brute_force),  cmocka_unit_test(test_kkt_large_ill_conditioned),
        cmocka_unit_test(test_interior_and_bounds),  cmocka_unit_test(test_degenerate_multiplier),
        cmocka_unit_test(test_singular),             cmocka_unit_test(test_empty),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
