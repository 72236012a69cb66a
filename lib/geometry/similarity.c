/* Weighted similarity estimate in closed form.
 *
 * With weighted means mx, my, centred points a_i = from_i - mx, b_i = to_i - my and the
 * cross-covariance M = sum_i w_i a_i b_i^T, the best rotation maximises tr(R M) ... (Horn 1987):
 * it is the unit quaternion of the largest eigenvalue of the symmetric 4x4 matrix N built from M.
 * The scale is then s = sum_i w_i b_i . R a_i / sum_i w_i |a_i|^2 (Umeyama 1991) and
 * t = my - s R mx. The quaternion route gives a proper rotation by construction; a mirror is found
 * from the signs of M's singular values: det(M) < 0 with the smallest singular value not negligible
 * means that an improper map fits better than any rotation, which is refused rather than
 * approximated. The eigenproblems (4x4 and M^T M) are solved by cyclic Jacobi sweeps. */
#include "geometry/similarity.h"

#include <math.h>
#include <string.h>

void vebs__similarity_identity(vebs__similarity *out)
{
    memset(out, 0, sizeof *out);
    out->scale = 1;
    out->rotation[0] = out->rotation[4] = out->rotation[8] = 1;
}

/* Eigen-decomposition of a symmetric n x n matrix a (n <= 4, destroyed): eigenvalues into d,
 * eigenvectors as the columns of v. */
static void jacobi(double *a, int n, double *d, double *v)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            v[n * i + j] = i == j;
    for (int sweep = 0; sweep < 64; sweep++) {
        double off = 0, diag = 0;
        for (int i = 0; i < n; i++) {
            diag += a[n * i + i] * a[n * i + i];
            for (int j = i + 1; j < n; j++)
                off += a[n * i + j] * a[n * i + j];
        }
        if (off <= 1e-30 * diag || off == 0)
            break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = a[n * p + q];
                if (apq == 0)
                    continue;
                double theta = (a[n * q + q] - a[n * p + p]) / (2 * apq);
                double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < n; k++) {
                    double akp = a[n * k + p], akq = a[n * k + q];
                    a[n * k + p] = c * akp - s * akq;
                    a[n * k + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {
                    double apk = a[n * p + k], aqk = a[n * q + k];
                    a[n * p + k] = c * apk - s * aqk;
                    a[n * q + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; k++) {
                    double vkp = v[n * k + p], vkq = v[n * k + q];
                    v[n * k + p] = c * vkp - s * vkq;
                    v[n * k + q] = s * vkp + c * vkq;
                }
            }
    }
    for (int i = 0; i < n; i++)
        d[i] = a[n * i + i];
}

/* The singular values of the 3x3 matrix m, largest first, as square roots of M^T M's eigenvalues. */
static void singular_values(const double *m, double *sv)
{
    double mtm[9], d[3], v[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            mtm[3 * i + j] = m[i] * m[j] + m[3 + i] * m[3 + j] + m[6 + i] * m[6 + j];
    jacobi(mtm, 3, d, v);
    for (int i = 0; i < 3; i++)
        d[i] = d[i] > 0 ? sqrt(d[i]) : 0;
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (d[j] > d[i]) {
                double x = d[i];
                d[i] = d[j], d[j] = x;
            }
    memcpy(sv, d, sizeof d);
}

static double det3(const double *m)
{
    return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
}

/* The largest and second singular values of a point set's weighted scatter: "on one line" when the
 * second is negligible against the first. */
static int collinear(const double *points, const double *weights, uint32_t count, const double *mean)
{
    double c[9] = {0}, sv[3];
    for (uint32_t i = 0; i < count; i++) {
        double w = weights ? weights[i] : 1;
        if (!(w > 0))
            continue;
        double d[3] = {points[3 * (size_t)i] - mean[0], points[3 * (size_t)i + 1] - mean[1],
                       points[3 * (size_t)i + 2] - mean[2]};
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                c[3 * r + k] += w * d[r] * d[k];
    }
    singular_values(c, sv);
    return !(sv[1] > 1e-12 * sv[0]);
}

/* The proper rotation R maximising tr(R M) (M_rk = sum w a_r b_k): the unit quaternion of the largest
 * eigenvalue of Horn's symmetric 4x4 matrix N. */
static void horn(const double *m, double *R)
{
    /* Horn's N from S = M (S_rk = sum w a_r b_k). */
    double sxx = m[0], sxy = m[1], sxz = m[2], syx = m[3], syy = m[4], syz = m[5], szx = m[6], szy = m[7], szz = m[8];
    double n[16] = {sxx + syy + szz, syz - szy,        szx - sxz,        sxy - syx,
                    syz - szy,       sxx - syy - szz,  sxy + syx,        szx + sxz,
                    szx - sxz,       sxy + syx,        -sxx + syy - szz, syz + szy,
                    sxy - syx,       szx + sxz,        syz + szy,        -sxx - syy + szz};
    double d[4], v[16];
    jacobi(n, 4, d, v);
    int top = 0;
    for (int i = 1; i < 4; i++)
        if (d[i] > d[top])
            top = i;
    double q0 = v[top], qx = v[4 + top], qy = v[8 + top], qz = v[12 + top];
    double len = sqrt(q0 * q0 + qx * qx + qy * qy + qz * qz);
    q0 /= len, qx /= len, qy /= len, qz /= len;
    R[0] = q0 * q0 + qx * qx - qy * qy - qz * qz;
    R[1] = 2 * (qx * qy - q0 * qz);
    R[2] = 2 * (qx * qz + q0 * qy);
    R[3] = 2 * (qy * qx + q0 * qz);
    R[4] = q0 * q0 - qx * qx + qy * qy - qz * qz;
    R[5] = 2 * (qy * qz - q0 * qx);
    R[6] = 2 * (qz * qx - q0 * qy);
    R[7] = 2 * (qz * qy + q0 * qx);
    R[8] = q0 * q0 - qx * qx - qy * qy + qz * qz;
}

int32_t vebs__similarity_estimate(const double *from, const double *to, const double *weights, uint32_t count,
                                  const char *what, vebs__similarity *out)
{
    vebs__similarity_identity(out);
    double W = 0, mx[3] = {0}, my[3] = {0};
    uint32_t used = 0;
    for (uint32_t i = 0; i < count; i++) {
        double w = weights ? weights[i] : 1;
        if (!isfinite(w) || w < 0)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: weight %u is %g (weights must be finite and >= 0)",
                              what, i, w);
        if (w == 0)
            continue;
        for (int c = 0; c < 3; c++) {
            double a = from[3 * (size_t)i + c], b = to[3 * (size_t)i + c];
            if (!isfinite(a) || !isfinite(b))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "%s: point %u is not finite", what, i);
            mx[c] += w * a;
            my[c] += w * b;
        }
        W += w;
        used++;
    }
    if (used < 3)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: %u corresponding points of positive weight; a similarity needs at least 3 not on one line",
                          what, used);
    for (int c = 0; c < 3; c++)
        mx[c] /= W, my[c] /= W;
    double m[9] = {0}, var_from = 0, var_to = 0;
    for (uint32_t i = 0; i < count; i++) {
        double w = weights ? weights[i] : 1;
        if (w == 0)
            continue;
        double a[3], b[3];
        for (int c = 0; c < 3; c++) {
            a[c] = from[3 * (size_t)i + c] - mx[c];
            b[c] = to[3 * (size_t)i + c] - my[c];
        }
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                m[3 * r + k] += w * a[r] * b[k];
        var_from += w * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        var_to += w * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    }
    if (!(var_from > 0) || !(var_to > 0) || collinear(from, weights, count, mx) || collinear(to, weights, count, my))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: the corresponding points all coincide or lie on one line, so no rotation "
                          "follows from them (give points that span a plane)",
                          what);
    double sv[3];
    singular_values(m, sv);
    if (det3(m) < 0 && sv[2] > 1e-3 * sv[0]) {
        /* Improper: name the axis of `to` whose flip leaves the smallest rotation to fit (ties: the
         * first). */
        static const char *const AXES[3] = {"x", "y", "z"};
        int best = 0;
        double best_score = -1e300;
        for (int axis = 0; axis < 3; axis++) {
            double flipped[9], R[9];
            memcpy(flipped, m, sizeof flipped);
            for (int r = 0; r < 3; r++)
                flipped[3 * r + axis] = -flipped[3 * r + axis];
            horn(flipped, R);
            double score = R[0] + R[4] + R[8]; /* 1 + 2 cos(angle) */
            if (score > best_score + 1e-9)
                best_score = score, best = axis;
        }
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: the points are mirrored (the best map is a reflection, not a rotation); flip the "
                          "%s axis of the target (negate its %s coordinates) and try again",
                          what, AXES[best], AXES[best]);
    }
    double *R = out->rotation;
    horn(m, R);
    /* s = sum w b . R a / sum w |a|^2 = tr(R M) / var_from (M_rk = sum w a_r b_k). */
    double trace = 0;
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            trace += R[3 * k + r] * m[3 * r + k];
    out->scale = trace / var_from;
    if (!(out->scale > 0) || !isfinite(out->scale))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: the estimated scale %g is not positive", what,
                          out->scale);
    for (int r = 0; r < 3; r++)
        out->translation[r] = my[r] - out->scale * (R[3 * r] * mx[0] + R[3 * r + 1] * mx[1] + R[3 * r + 2] * mx[2]);
    return VEBS_OK;
}

void vebs__similarity_apply(const vebs__similarity *T, const double *x, double *y)
{
    const double *R = T->rotation;
    double r[3];
    for (int i = 0; i < 3; i++)
        r[i] = T->scale * (R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2]) + T->translation[i];
    memcpy(y, r, sizeof r);
}

void vebs__similarity_unapply(const vebs__similarity *T, const double *y, double *x)
{
    const double *R = T->rotation;
    double d[3] = {y[0] - T->translation[0], y[1] - T->translation[1], y[2] - T->translation[2]}, r[3];
    for (int i = 0; i < 3; i++)
        r[i] = (R[i] * d[0] + R[3 + i] * d[1] + R[6 + i] * d[2]) / T->scale;
    memcpy(x, r, sizeof r);
}

double vebs__similarity_angle(const vebs__similarity *T)
{
    double c = (T->rotation[0] + T->rotation[4] + T->rotation[8] - 1) / 2;
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    return acos(c) * 180 / 3.14159265358979323846;
}

VEBS_API int32_t vebs_similarity_estimate(const double *from, const double *to, const double *weights, uint32_t count,
                                          double *out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(from);
    VEBS__CHECK_NULL(to);
    VEBS__CHECK_NULL(out);
    vebs__similarity T;
    int32_t status = vebs__similarity_estimate(from, to, weights, count, "vebs_similarity_estimate", &T);
    if (status != VEBS_OK)
        return status;
    out[0] = T.scale;
    memcpy(out + 1, T.rotation, sizeof T.rotation);
    memcpy(out + 10, T.translation, sizeof T.translation);
    return VEBS_OK;
}
