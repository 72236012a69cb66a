/* Correspondence for a target with the source's vertices but its own triangles (the same polygons
 * triangulated along other diagonals, corner lists started elsewhere, or another triangulation of the
 * same surface): vertex v corresponds to source vertex v, and every target triangle is paired with the
 * source triangles that cover part of it.
 *
 * "Cover" is measured on the source rest, where both triangulations describe one surface: target
 * triangle (a, b, c) is placed at the source positions of a, b, c, and a source triangle at one of
 * those vertices is a partner when the two, projected into the target triangle's plane, overlap by
 * more than 1e-3 of the smaller one's area and face the same way. The overlap is the area of the
 * second triangle clipped by the first (Sutherland-Hodgman against its three edges). A target
 * triangle that nothing covers gets the identity deformation. A target triangle covering several
 * source triangles weighs their deformation gradients equally in the transfer term, as any pair list
 * does (docs/correspondence.md). */
#include "corr/corr.h"

#include "geometry/incidence.h"

#include <math.h>
#include <string.h>

#define OVERLAP_FRACTION 1e-3

static double area2d(const double *p, int count)
{
    double a = 0;
    for (int i = 0; i < count; i++) {
        const double *u = p + 2 * i, *v = p + 2 * ((i + 1) % count);
        a += u[0] * v[1] - u[1] * v[0];
    }
    return 0.5 * a;
}

/* The area of triangle `b` inside the counter-clockwise triangle `a` (2D). */
static double overlap(const double *a, const double *b)
{
    double poly[2 * 12], next[2 * 12];
    int count = 3;
    memcpy(poly, b, 6 * sizeof *poly);
    for (int e = 0; e < 3 && count > 0; e++) {
        const double *p = a + 2 * e, *q = a + 2 * ((e + 1) % 3);
        double nx = -(q[1] - p[1]), ny = q[0] - p[0]; /* inward normal of a ccw edge */
        int out = 0;
        for (int i = 0; i < count; i++) {
            const double *u = poly + 2 * i, *v = poly + 2 * ((i + 1) % count);
            double du = (u[0] - p[0]) * nx + (u[1] - p[1]) * ny, dv = (v[0] - p[0]) * nx + (v[1] - p[1]) * ny;
            if (du >= 0 && out < 12)
                next[2 * out] = u[0], next[2 * out + 1] = u[1], out++;
            if ((du >= 0) != (dv >= 0) && out < 12) {
                double t = du / (du - dv);
                next[2 * out] = u[0] + t * (v[0] - u[0]), next[2 * out + 1] = u[1] + t * (v[1] - u[1]), out++;
            }
        }
        memcpy(poly, next, 2 * (size_t)out * sizeof *poly);
        count = out;
    }
    return count >= 3 ? fabs(area2d(poly, count)) : 0;
}

static void sub(const double *a, const double *b, double *out)
{
    for (int c = 0; c < 3; c++)
        out[c] = a[c] - b[c];
}

static double dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross(const double *a, const double *b, double *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Appends the pair (s, t), growing the list by doubling. */
static int32_t push(vebs_context *ctx, uint32_t **pairs, size_t *capacity, size_t *count, uint32_t s, uint32_t t)
{
    if (*count == *capacity) {
        uint32_t *grown = vebs__realloc(ctx, *pairs, 4 * *capacity * sizeof **pairs);
        if (grown == NULL)
            return vebs__out_of_memory("the correspondence from the vertices");
        *pairs = grown, *capacity *= 2;
    }
    (*pairs)[2 * *count] = s, (*pairs)[2 * *count + 1] = t;
    (*count)++;
    return VEBS_OK;
}

VEBS_API int32_t vebs_corr_from_vertices(vebs_context *ctx, const vebs_mesh *source_rest,
                                         const vebs_mesh *target_rest, vebs_corr **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(source_rest);
    VEBS__CHECK_NULL(target_rest);
    ctx = vebs__context_or_default(ctx);
    const vebs__topology *st = source_rest->topo, *tt = target_rest->topo;
    if (st->vertex_count != tt->vertex_count)
        return vebs__fail(VEBS_ERROR_MISMATCH,
                          "vebs_corr_from_vertices: the source has %u vertices and the target %u; a target with "
                          "other vertices needs markers (vebs_corr_from_markers)",
                          st->vertex_count, tt->vertex_count);
    uint32_t n = tt->vertex_count, m = tt->triangle_count;
    const double *p = source_rest->positions;
    uint32_t *start = NULL, *corners = NULL, *pairs = NULL, *vertices = NULL;
    double *weights = NULL;
    size_t capacity = 2 * (size_t)m + 16, count = 0;
    int32_t status = vebs__vertex_corners(ctx, st->triangles, st->triangle_count, n, &start, &corners);
    if (status == VEBS_OK) {
        pairs = vebs__malloc_array(ctx, 2 * capacity, sizeof *pairs);
        vertices = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *vertices);
        weights = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *weights);
        if (!pairs || !vertices || !weights)
            status = vebs__out_of_memory("the correspondence from the vertices");
    }
    for (uint32_t t = 0; status == VEBS_OK && t < m; t++) {
        const uint32_t *tri = tt->triangles + 3 * (size_t)t;
        const double *a = p + 3 * (size_t)tri[0], *b = p + 3 * (size_t)tri[1], *c = p + 3 * (size_t)tri[2];
        double e1[3], e2[3], normal[3], u[3], w[3];
        sub(b, a, e1), sub(c, a, e2), cross(e1, e2, normal);
        double area = 0.5 * sqrt(dot(normal, normal)), len = sqrt(dot(e1, e1));
        size_t first = count;
        if (area > 0 && len > 0) {
            /* An orthonormal basis (u, w) of the plane, u along the first edge: the triangle is ccw. */
            for (int k = 0; k < 3; k++)
                u[k] = e1[k] / len;
            cross(normal, u, w);
            double wl = sqrt(dot(w, w));
            for (int k = 0; k < 3; k++)
                w[k] /= wl;
            double flat[6] = {0, 0, len, 0, dot(e2, u), dot(e2, w)};
            for (int corner = 0; corner < 3; corner++) {
                uint32_t v = tri[corner];
                for (uint32_t i = start[v]; i < start[v + 1]; i++) {
                    uint32_t s = corners[i] / 3;
                    int seen = 0;
                    for (size_t k = first; k < count && !seen; k++)
                        seen = pairs[2 * k] == s;
                    if (seen)
                        continue;
                    const uint32_t *st3 = st->triangles + 3 * (size_t)s;
                    double sn[3], f1[3], f2[3], other[6];
                    sub(p + 3 * (size_t)st3[1], p + 3 * (size_t)st3[0], f1);
                    sub(p + 3 * (size_t)st3[2], p + 3 * (size_t)st3[0], f2);
                    cross(f1, f2, sn);
                    double source_area = 0.5 * sqrt(dot(sn, sn));
                    if (!(source_area > 0) || dot(sn, normal) <= 0)
                        continue;
                    for (int k = 0; k < 3; k++) {
                        double d[3];
                        sub(p + 3 * (size_t)st3[k], a, d);
                        other[2 * k] = dot(d, u), other[2 * k + 1] = dot(d, w);
                    }
                    double shared = overlap(flat, other);
                    if (shared <= OVERLAP_FRACTION * fmin(area, source_area))
                        continue;
                    if ((status = push(ctx, &pairs, &capacity, &count, s, t)) != VEBS_OK)
                        break;
                }
            }
        }
        if (status == VEBS_OK && count == first) /* nothing covers it: the identity deformation */
            status = push(ctx, &pairs, &capacity, &count, VEBS__CORR_IDENTITY_SOURCE, t);
    }
    if (status == VEBS_OK && count > UINT32_MAX)
        status = vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_corr_from_vertices: more than 2^32 pairs");
    if (status == VEBS_OK) {
        vebs__corr_identity_points(n, vertices, weights);
        status = vebs__corr_build(ctx, source_rest, target_rest, pairs, (uint32_t)count, vertices, weights, out);
    }
    vebs__free(ctx, start);
    vebs__free(ctx, corners);
    vebs__free(ctx, pairs);
    vebs__free(ctx, vertices);
    vebs__free(ctx, weights);
    return status;
}
