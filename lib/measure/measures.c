/* Fidelity measures on poses: the gap of a thin region (the paper's Tables 2 and 3), the separation
 * of chosen vertex pairs, and the deviation of one pose from another. */
#include "base/parallel.h"

#include <math.h>
#include <string.h>

static double distance2(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return dx * dx + dy * dy + dz * dz;
}

static int32_t check_indices(const uint32_t *indices, size_t count, uint32_t vertex_count, const char *name)
{
    for (size_t i = 0; i < count; i++)
        if (indices[i] >= vertex_count)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s[%zu] = %u, but there are %u vertices", name, i,
                              indices[i], vertex_count);
    return VEBS_OK;
}

/* ------------------------------------------------------------------------------------------------ */
/* Gap                                                                                               */
/* ------------------------------------------------------------------------------------------------ */

/* The other side sorted by x, for nearest-vertex queries by a sweep: a candidate whose x differs from
 * the query's by more than the best distance so far cannot be nearer, so the scan outward from the
 * query's x stops there on each side. */
typedef struct {
    const double *positions;
    uint32_t *vertex; /* other-side vertices, sorted by x, then index */
    double *x;        /* their x */
    uint32_t count;
} sweep;

/* Sorts vertices by (x, index) with a bottom-up merge sort: a total order, so the result does not
 * depend on the sort's implementation. */
static void sort_by_x(const double *p, uint32_t *v, uint32_t *tmp, uint32_t n)
{
    for (uint32_t width = 1; width < n; width *= 2) {
        for (uint32_t lo = 0; lo < n; lo += 2 * width) {
            uint32_t mid = lo + width < n ? lo + width : n, hi = lo + 2 * width < n ? lo + 2 * width : n;
            uint32_t i = lo, j = mid, k = lo;
            while (i < mid && j < hi) {
                double xi = p[3 * (size_t)v[i]], xj = p[3 * (size_t)v[j]];
                tmp[k++] = xj < xi || (xj == xi && v[j] < v[i]) ? v[j++] : v[i++];
            }
            while (i < mid)
                tmp[k++] = v[i++];
            while (j < hi)
                tmp[k++] = v[j++];
        }
        memcpy(v, tmp, (size_t)n * sizeof *v);
    }
}

static int32_t sweep_build(vebs_context *ctx, const double *positions, const uint32_t *other, uint32_t count,
                           sweep *s)
{
    s->positions = positions;
    s->count = count;
    s->vertex = vebs__malloc_array(ctx, count, sizeof *s->vertex);
    s->x = vebs__malloc_array(ctx, count, sizeof *s->x);
    uint32_t *tmp = vebs__malloc_array(ctx, count, sizeof *tmp);
    if (!s->vertex || !s->x || !tmp) {
        vebs__free(ctx, s->vertex);
        vebs__free(ctx, s->x);
        vebs__free(ctx, tmp);
        return vebs__out_of_memory("the gap's nearest-vertex search");
    }
    memcpy(s->vertex, other, (size_t)count * sizeof *other);
    sort_by_x(positions, s->vertex, tmp, count);
    vebs__free(ctx, tmp);
    for (uint32_t i = 0; i < count; i++)
        s->x[i] = positions[3 * (size_t)s->vertex[i]];
    return VEBS_OK;
}

static void sweep_free(vebs_context *ctx, sweep *s)
{
    vebs__free(ctx, s->vertex);
    vebs__free(ctx, s->x);
}

/* The vertex of the other side nearest to vertex r (never r), ties to the lowest index; UINT32_MAX
 * when there is none. *d2 receives the squared distance. */
static uint32_t sweep_nearest(const sweep *s, uint32_t r, double *d2)
{
    const double *q = s->positions + 3 * (size_t)r;
    uint32_t lo = 0, hi = s->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (s->x[mid] < q[0])
            lo = mid + 1;
        else
            hi = mid;
    }
    uint32_t best = UINT32_MAX;
    double best_d2 = INFINITY;
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t i = dir == 0 ? lo : lo - 1; i < s->count; i = dir == 0 ? i + 1 : i - 1) {
            double dx = s->x[i] - q[0];
            if (dx * dx > best_d2)
                break;
            uint32_t v = s->vertex[i];
            if (v == r)
                continue;
            double d = distance2(q, s->positions + 3 * (size_t)v);
            if (d < best_d2 || (d == best_d2 && v < best))
                best = v, best_d2 = d;
        }
    *d2 = best_d2;
    return best;
}

typedef struct {
    const uint32_t *region;
    const sweep *rest_side, *pose_side; /* pose_side NULL: follow the rest partner */
    const double *pose;
    double *rest_gap, *pose_gap; /* per region vertex */
    uint32_t *missing;           /* set to 1 when some region vertex has no other-side vertex */
} gap_job;

static void gap_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const gap_job *job = arg;
    for (uint32_t i = begin; i < end; i++) {
        uint32_t r = job->region[i];
        double d2;
        uint32_t partner = sweep_nearest(job->rest_side, r, &d2);
        if (partner == UINT32_MAX) {
            __atomic_store_n(job->missing, 1u, __ATOMIC_RELAXED);
            job->rest_gap[i] = job->pose_gap[i] = 0;
            continue;
        }
        job->rest_gap[i] = sqrt(d2);
        if (job->pose_side)
            sweep_nearest(job->pose_side, r, &d2);
        else
            d2 = distance2(job->pose + 3 * (size_t)r, job->pose + 3 * (size_t)partner);
        job->pose_gap[i] = sqrt(d2);
    }
}

/* Reads a host pose into packed doubles (allocated from ctx). */
static int32_t load_positions(vebs_context *ctx, const void *positions, uint32_t count, uint32_t stride,
                              int32_t type, const char *name, double **out)
{
    *out = NULL;
    int32_t status = vebs__check_positions(positions, count, stride, type, name);
    if (status != VEBS_OK)
        return status;
    double *p = vebs__malloc_array(ctx, 3 * (size_t)count, sizeof *p);
    if (p == NULL)
        return vebs__out_of_memory(name);
    if ((status = vebs__import_positions(positions, count, stride, type, p, name)) != VEBS_OK) {
        vebs__free(ctx, p);
        return status;
    }
    *out = p;
    return VEBS_OK;
}

/* Gap of vertex r: g(r) = |x_r - x_b(r)| for its other-side vertex b(r) (nearest in each pose, or
 * nearest at rest and kept). Reported: mean_r g_rest(r), mean_r g_pose(r), the pose mean on the
 * scale where the rest mean is 10, i.e. 10 * mean g_pose / mean g_rest, and min_r g_pose(r). Sums run
 * in region order on one thread, so the result does not depend on the thread count. */
VEBS_API int32_t vebs_measure_gap(vebs_context *ctx, const void *rest, const void *pose, uint32_t vertex_count,
                                  uint32_t stride, int32_t type, const uint32_t *region, uint32_t region_count,
                                  const uint32_t *other, uint32_t other_count, int32_t mode, double *result)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(rest);
    VEBS__CHECK_NULL(pose);
    VEBS__CHECK_NULL(region);
    VEBS__CHECK_NULL(other);
    VEBS__CHECK_NULL(result);
    ctx = vebs__context_or_default(ctx);
    if (mode != VEBS_GAP_NEAREST && mode != VEBS_GAP_REST_PARTNER)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "gap mode %d is not VEBS_GAP_NEAREST (1) or VEBS_GAP_REST_PARTNER (2)", mode);
    if (vertex_count == 0 || region_count == 0 || other_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "the gap needs vertices, a region and an other side (counts %u, %u, %u)",
                          vertex_count, region_count, other_count);
    int32_t status;
    if ((status = check_indices(region, region_count, vertex_count, "region")) != VEBS_OK ||
        (status = check_indices(other, other_count, vertex_count, "other")) != VEBS_OK)
        return status;
    double *rest_p = NULL, *pose_p = NULL, *gaps = NULL;
    sweep rest_side = {0}, pose_side = {0};
    uint32_t missing = 0;
    if ((status = load_positions(ctx, rest, vertex_count, stride, type, "rest positions", &rest_p)) != VEBS_OK ||
        (status = load_positions(ctx, pose, vertex_count, stride, type, "pose positions", &pose_p)) != VEBS_OK)
        goto done;
    if ((gaps = vebs__malloc_array(ctx, 2 * (size_t)region_count, sizeof *gaps)) == NULL) {
        status = vebs__out_of_memory("gaps");
        goto done;
    }
    if ((status = sweep_build(ctx, rest_p, other, other_count, &rest_side)) != VEBS_OK ||
        (mode == VEBS_GAP_NEAREST &&
         (status = sweep_build(ctx, pose_p, other, other_count, &pose_side)) != VEBS_OK))
        goto done;
    gap_job job = {region, &rest_side, mode == VEBS_GAP_NEAREST ? &pose_side : NULL, pose_p, gaps,
                   gaps + region_count, &missing};
    vebs__parallel_for(ctx, region_count, 256, gap_range, &job);
    if (missing) {
        status = vebs__fail(VEBS_ERROR_EMPTY, "a region vertex has no vertex on the other side but itself");
        goto done;
    }
    double rest_sum = 0, pose_sum = 0, pose_min = INFINITY;
    for (uint32_t i = 0; i < region_count; i++) {
        rest_sum += gaps[i];
        pose_sum += gaps[region_count + i];
        pose_min = gaps[region_count + i] < pose_min ? gaps[region_count + i] : pose_min;
    }
    if (rest_sum == 0) {
        status = vebs__fail(VEBS_ERROR_NUMERICAL,
                            "the mean rest gap is 0 (every region vertex coincides with the other side), so "
                            "the scaled gap is undefined");
        goto done;
    }
    result[VEBS_GAP_REST_MEAN] = rest_sum / region_count;
    result[VEBS_GAP_POSE_MEAN] = pose_sum / region_count;
    result[VEBS_GAP_SCALED] = 10.0 * pose_sum / rest_sum;
    result[VEBS_GAP_POSE_MIN] = pose_min;
done:
    sweep_free(ctx, &rest_side);
    sweep_free(ctx, &pose_side);
    vebs__free(ctx, gaps);
    vebs__free(ctx, rest_p);
    vebs__free(ctx, pose_p);
    return status;
}

/* ------------------------------------------------------------------------------------------------ */
/* Separation and deviation                                                                          */
/* ------------------------------------------------------------------------------------------------ */

/* Reads vertex v, failing on a non-finite coordinate. */
static int32_t read_finite(const void *positions, uint32_t stride, int32_t type, uint32_t v, double *xyz,
                           const char *name)
{
    vebs__read_position(positions, stride, type, v, xyz);
    for (int c = 0; c < 3; c++)
        if (!isfinite(xyz[c]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "%s: vertex %u has a non-finite coordinate %c", name, v,
                              "xyz"[c]);
    return VEBS_OK;
}

VEBS_API int32_t vebs_measure_separation(const void *positions, uint32_t vertex_count, uint32_t stride,
                                         int32_t type, const uint32_t *pairs, uint32_t pair_count, double *out)
{
    vebs__clear_error();
    int32_t status = vebs__check_positions(positions, vertex_count, stride, type, "positions");
    if (status != VEBS_OK)
        return status;
    if (pair_count > 0 && (pairs == NULL || out == NULL))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "pairs or out is NULL but pair_count is %u", pair_count);
    if ((status = check_indices(pairs, 2 * (size_t)pair_count, vertex_count, "pairs")) != VEBS_OK)
        return status;
    for (uint32_t i = 0; i < pair_count; i++) {
        double a[3], b[3];
        if ((status = read_finite(positions, stride, type, pairs[2 * i], a, "positions")) != VEBS_OK ||
            (status = read_finite(positions, stride, type, pairs[2 * i + 1], b, "positions")) != VEBS_OK)
            return status;
        out[i] = sqrt(distance2(a, b));
    }
    return VEBS_OK;
}

/* Per group: max_v d_v, mean_v d_v and sqrt(mean_v d_v^2) with d_v = |a_v - b_v|, summed in vertex
 * order. */
VEBS_API int32_t vebs_measure_deviation(vebs_context *ctx, const void *a, const void *b, uint32_t vertex_count,
                                        uint32_t stride, int32_t type, const int32_t *labels,
                                        uint32_t label_count, double *out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    ctx = vebs__context_or_default(ctx);
    int32_t status;
    if ((status = vebs__check_positions(a, vertex_count, stride, type, "a")) != VEBS_OK ||
        (status = vebs__check_positions(b, vertex_count, stride, type, "b")) != VEBS_OK)
        return status;
    if (vertex_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "the deviation needs at least one vertex");
    if (labels == NULL)
        label_count = 0;
    size_t groups = 1 + (size_t)label_count;
    uint32_t *counts = vebs__calloc(ctx, groups, sizeof *counts);
    double *sums = vebs__calloc(ctx, 3 * groups, sizeof *sums); /* max, sum, sum of squares */
    if (!counts || !sums) {
        vebs__free(ctx, counts);
        vebs__free(ctx, sums);
        return vebs__out_of_memory("deviation sums");
    }
    for (uint32_t v = 0; v < vertex_count && status == VEBS_OK; v++) {
        double pa[3], pb[3];
        if ((status = read_finite(a, stride, type, v, pa, "a")) != VEBS_OK ||
            (status = read_finite(b, stride, type, v, pb, "b")) != VEBS_OK)
            break;
        double d2 = distance2(pa, pb), d = sqrt(d2);
        size_t group[2] = {0, 0};
        int n = 1;
        if (labels && labels[v] >= 0 && (uint32_t)labels[v] < label_count)
            group[n++] = 1 + (size_t)labels[v];
        for (int k = 0; k < n; k++) {
            double *s = sums + 3 * group[k];
            s[0] = d > s[0] ? d : s[0];
            s[1] += d;
            s[2] += d2;
            counts[group[k]]++;
        }
    }
    if (status == VEBS_OK)
        for (size_t g = 0; g < groups; g++) {
            double *o = out + VEBS_DEVIATION_GROUP_SIZE * g, *s = sums + 3 * g;
            o[VEBS_DEVIATION_MAX] = s[0];
            o[VEBS_DEVIATION_MEAN] = counts[g] ? s[1] / counts[g] : 0;
            o[VEBS_DEVIATION_RMS] = counts[g] ? sqrt(s[2] / counts[g]) : 0;
        }
    vebs__free(ctx, counts);
    vebs__free(ctx, sums);
    return status;
}
