/* Bounded least squares: the primal active-set method described in bounded_lsq.h. */
#include "numeric/bounded_lsq.h"

#include <math.h>
#include <string.h>

#define STATE_FREE 0
#define STATE_LOWER 1 /* fixed at 0 */
#define STATE_UPPER 2 /* fixed at 1 */

/* A multiplier counts as negative below -MULTIPLIER_TOLERANCE * (|c_i| + sum_j |H_ij|): the rounding
 * error of g_i = sum_j H_ij w_j - c_i with w in [0, 1] is a small multiple of n * 2^-52 times that
 * scale, so a smaller multiplier is noise, and releasing its weight could only cycle. */
#define MULTIPLIER_TOLERANCE 1e-12
/* A Cholesky pivot below this fraction of its diagonal entry means the free block is singular to
 * working precision (a weight whose column is zero or a combination of others). */
#define PIVOT_TOLERANCE 1e-13

size_t vebs__bounded_lsq_work_size(uint32_t n)
{
    size_t m = n;
    return (m * m + 2 * m) * sizeof(double) + m * sizeof(uint32_t) + m;
}

/* In-place Cholesky factorisation H_FF = L L^T of a k x k row-major block (lower triangle read and
 * written): L_jj = sqrt(H_jj - sum_{p<j} L_jp^2), L_ij = (H_ij - sum_{p<j} L_ip L_jp) / L_jj.
 * Returns the index of the first pivot that is not safely positive, or -1 on success. */
static int64_t cholesky(double *a, uint32_t k)
{
    for (uint32_t j = 0; j < k; j++) {
        double *rj = a + (size_t)j * k;
        double d = rj[j];
        for (uint32_t p = 0; p < j; p++)
            d -= rj[p] * rj[p];
        if (!(d > PIVOT_TOLERANCE * rj[j]) || !(d > 0))
            return j;
        d = sqrt(d);
        rj[j] = d;
        for (uint32_t i = j + 1; i < k; i++) {
            double *ri = a + (size_t)i * k;
            double s = ri[j];
            for (uint32_t p = 0; p < j; p++)
                s -= ri[p] * rj[p];
            ri[j] = s / d;
        }
    }
    return -1;
}

/* Solves L L^T x = b in place (forward then backward substitution). */
static void cholesky_solve(const double *l, uint32_t k, double *x)
{
    for (uint32_t i = 0; i < k; i++) {
        const double *ri = l + (size_t)i * k;
        double s = x[i];
        for (uint32_t p = 0; p < i; p++)
            s -= ri[p] * x[p];
        x[i] = s / ri[i];
    }
    for (uint32_t i = k; i-- > 0;) {
        double s = x[i];
        for (uint32_t p = i + 1; p < k; p++)
            s -= l[(size_t)p * k + i] * x[p];
        x[i] = s / l[(size_t)i * k + i];
    }
}

static double clip01(double v) { return v < 0 ? 0 : v > 1 ? 1 : v; }

int32_t vebs__bounded_lsq_solve(uint32_t n, const double *gram, double shift, const double *linear,
                                double *w, void *work, uint32_t *iterations)
{
    size_t m = n;
    double *block = work;
    double *x = block + m * m;
    double *scale = x + m;
    uint32_t *free_index = (uint32_t *)(scale + m);
    uint8_t *state = (uint8_t *)(free_index + m);

    /* Warm start: clip into the box; weights on a bound start fixed there. */
    for (uint32_t i = 0; i < n; i++) {
        w[i] = clip01(w[i]);
        state[i] = w[i] == 0 ? STATE_LOWER : w[i] == 1 ? STATE_UPPER : STATE_FREE;
        double s = fabs(linear[i]) + shift;
        for (uint32_t j = 0; j < n; j++)
            s += fabs(gram[i * m + j]);
        scale[i] = MULTIPLIER_TOLERANCE * s;
    }

    /* Each step removes or adds one weight of the working set; exact arithmetic ends long before
     * this guard (a cold start needs about one step per weight that leaves 0). */
    uint32_t guard = 10 * (n + 1), step = 0;
    int32_t status = VEBS_OK;
    for (;;) {
        if (step == guard) {
            status = vebs__fail(VEBS_WARNING_NOT_CONVERGED,
                                "bounded least squares: the active-set method took %u steps on %u weights "
                                "without settling (rounding in a nearly singular system?)",
                                step, n);
            break;
        }
        step++;

        /* The minimiser over the free weights F with the fixed ones held:
         * H_FF x_F = c_F - H_FU 1 (weights fixed at 0 contribute nothing). */
        uint32_t k = 0;
        for (uint32_t i = 0; i < n; i++)
            if (state[i] == STATE_FREE)
                free_index[k++] = i;
        if (k > 0) {
            for (uint32_t a = 0; a < k; a++) {
                const double *row = gram + (size_t)free_index[a] * m;
                for (uint32_t b = 0; b <= a; b++)
                    block[(size_t)a * k + b] = row[free_index[b]];
                block[(size_t)a * k + a] += shift;
                double r = linear[free_index[a]];
                for (uint32_t j = 0; j < n; j++)
                    if (state[j] == STATE_UPPER)
                        r -= row[j];
                x[a] = r;
            }
            int64_t bad = cholesky(block, k);
            if (bad >= 0) {
                status = vebs__fail(VEBS_ERROR_NOT_POSITIVE_DEFINITE,
                                    "bounded least squares: the normal matrix is not positive definite at "
                                    "weight %u (its column is zero or a combination of other weights' "
                                    "columns); a positive regularisation weight makes it definite",
                                    free_index[bad]);
                break;
            }
            cholesky_solve(block, k, x);

            /* Ratio test: the longest step alpha in [0, 1) from w_F toward x_F that stays in the box;
             * the first weight to reach its bound blocks the step and becomes fixed. Any x_i outside the
             * box blocks, even when its alpha rounds to 1. */
            double alpha = 1;
            int64_t blocking = -1;
            for (uint32_t a = 0; a < k; a++) {
                double wi = w[free_index[a]], t;
                if (x[a] < 0)
                    t = wi / (wi - x[a]);
                else if (x[a] > 1)
                    t = (1 - wi) / (x[a] - wi);
                else
                    continue;
                if (blocking < 0 || t < alpha)
                    alpha = t, blocking = a;
            }
            if (blocking >= 0) {
                for (uint32_t a = 0; a < k; a++) {
                    uint32_t i = free_index[a];
                    w[i] = clip01(w[i] + alpha * (x[a] - w[i]));
                }
                uint32_t i = free_index[blocking];
                w[i] = x[blocking] < 0 ? 0 : 1;
                state[i] = x[blocking] < 0 ? STATE_LOWER : STATE_UPPER;
                continue;
            }
            for (uint32_t a = 0; a < k; a++)
                w[free_index[a]] = x[a];
        }

        /* Multipliers of the fixed weights: g_i = (H w - c)_i for a weight at 0, -g_i at 1. All >= 0
         * (to rounding) is the KKT condition: done. Otherwise release the most negative. */
        double worst = 0;
        int64_t release = -1;
        for (uint32_t i = 0; i < n; i++) {
            if (state[i] == STATE_FREE)
                continue;
            const double *row = gram + (size_t)i * m;
            double g = shift * w[i] - linear[i];
            for (uint32_t j = 0; j < n; j++)
                g += row[j] * w[j];
            double multiplier = state[i] == STATE_LOWER ? g : -g;
            if (multiplier < -scale[i] && multiplier < worst)
                worst = multiplier, release = i;
        }
        if (release < 0)
            break;
        state[release] = STATE_FREE;
    }
    if (iterations)
        *iterations = step;
    return status;
}
