/* Deformation gradients of triangles, Sumner and Popovic 2004, section 3.
 *
 * A triangle (v1, v2, v3) gets a fourth vertex off its plane, v4 = v1 + c / sqrt(|c|) with
 * c = (v2 - v1) x (v3 - v1), so that the frame V = [v2 - v1, v3 - v1, v4 - v1] is invertible and
 * its third column scales like the edges (|v4 - v1| = sqrt(2 * area)). The deformation of a triangle
 * from rest (V) to deformed (V') is the 3x3 matrix S = V' V^-1, which maps the rest edges onto the
 * deformed edges and the rest normal direction onto the deformed one. */
#include "geometry/gradients.h"

#include "geometry/mesh.h"

#include <math.h>
#include <string.h>

/* M^-1 = adj(M) / det(M), with adj(M) the transposed cofactor matrix. */
int vebs__invert3(const double *m, double *inverse)
{
    double cof[9] = {m[4] * m[8] - m[5] * m[7], m[5] * m[6] - m[3] * m[8], m[3] * m[7] - m[4] * m[6],
                     m[2] * m[7] - m[1] * m[8], m[0] * m[8] - m[2] * m[6], m[1] * m[6] - m[0] * m[7],
                     m[1] * m[5] - m[2] * m[4], m[2] * m[3] - m[0] * m[5], m[0] * m[4] - m[1] * m[3]};
    double det = m[0] * cof[0] + m[1] * cof[1] + m[2] * cof[2];
    if (det == 0 || !isfinite(det))
        return 0;
    double result[9];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            result[3 * r + c] = cof[3 * c + r] / det;
            if (!isfinite(result[3 * r + c]))
                return 0;
        }
    memcpy(inverse, result, sizeof result);
    return 1;
}

/* Degenerate: twice the area <= 1e-12 times the mean of twice the areas, summed in triangle order
 * like the mesh's own count, so the two agree. */
uint32_t vebs__rest_inverse_frames(const double *positions, const uint32_t *triangles, uint32_t triangle_count,
                                   double *inverse, uint8_t *degenerate)
{
    double area_sum = 0;
    for (uint32_t t = 0; t < triangle_count; t++)
        area_sum += vebs__triangle_area2(positions, triangles + 3 * (size_t)t, NULL);
    double limit = 1e-12 * area_sum / triangle_count;
    uint32_t count = 0;
    for (uint32_t t = 0; t < triangle_count; t++) {
        const uint32_t *tri = triangles + 3 * (size_t)t;
        double frame[9], *inv = inverse + 9 * (size_t)t;
        int ok = vebs__triangle_area2(positions, tri, NULL) > limit;
        if (ok) {
            vebs__frame(positions, tri, frame);
            ok = vebs__invert3(frame, inv);
        }
        if (!ok) {
            memset(inv, 0, 9 * sizeof *inv);
            count++;
        }
        degenerate[t] = (uint8_t)!ok;
    }
    return count;
}

/* With r_i the rows of V^-1 (the dual basis of the frame's columns: r_i . col_j = delta_ij), T's row
 * for one coordinate is (x2 - x1) r1 + (x3 - x1) r2 + (x4 - x1) r3 = x1 q1 + x2 q2 + x3 q3 + (x4 - x1) r3,
 * q1 = -(r1 + r2), q2 = r1, q3 = r2. r1 and r2 lie in the triangle's plane, r3 along its normal. */
void vebs__gradient_operator(const double *rest_inverse, double *op)
{
    for (int c = 0; c < 3; c++) {
        op[3 + c] = rest_inverse[c];
        op[6 + c] = rest_inverse[3 + c];
        op[c] = -(rest_inverse[c] + rest_inverse[3 + c]);
    }
}

/* (1 / |T_v|) sum_{t in T_v} G_t / w_t over the triangles T_v at v with w_t != 0; 0 for none. */
void vebs__vertex_mean_gradient(const uint32_t *start, const uint32_t *corners, const double *gradients,
                                const double *weight, uint32_t v, double *mean)
{
    double sum[9] = {0};
    uint32_t count = 0;
    for (uint32_t i = start[v]; i < start[v + 1]; i++) {
        uint32_t t = corners[i] / 3;
        if (weight[t] == 0)
            continue;
        for (int k = 0; k < 9; k++)
            sum[k] += gradients[9 * (size_t)t + k] / weight[t];
        count++;
    }
    for (int k = 0; k < 9; k++)
        mean[k] = count ? sum[k] / count : 0;
}
