/* Marker correspondence on real data: the ICT template's face (vertices 0-14061 of the neutral) onto
 * targets/remeshed_c.obj (8,448 vertices, another topology) with its 68 markers. Prints the time of
 * vebs_corr_from_markers on one and on all threads, the fit's residuals and the pairs, for the default
 * schedule and a gentler one; then transfers
 * the 57 ICT shapes with virtual edges on (library defaults) onto remeshed_c and onto identity_c cut the
 * same way (same topology as the template), and compares them: surface-to-surface RMS distance both
 * ways per shape, and skin-vs-mouth-socket intersecting pairs that the rest pose does not have.
 * Usage: bench_corr [ICT_DIR]  (or VEBS_ICT_DIR). */
#include "geometry/bvh.h"
#include "geometry/closest_point.h"
#include "corr/corr_pairs.h"
#include "ict_expressions.h"
#include "geometry/mesh.h"
#include "bench_common.h"
#include "vebs/vebs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static int64_t get_i64(const vebs_corr *corr, int32_t key)
{
    int64_t v = 0;
    check(vebs_corr_get_i64(corr, key, &v), "vebs_corr_get_i64");
    return v;
}

static double get_f64(const vebs_corr *corr, int32_t key)
{
    double v = 0;
    check(vebs_corr_get_f64(corr, key, &v), "vebs_corr_get_f64");
    return v;
}

#define FACE_LAST 14061
#define SKIN 0
#define MOUTH_SOCKET 2

/* The template's expressions (ict_expressions.h): FaceXModel's OBJs but the neutral and the identity
 * components, sorted. */
static char **shape_names(const char *dir, uint32_t *count)
{
    char *folder = join(dir, "FaceXModel");
    char **names = ict_expressions_list(folder, count);
    if (names == NULL) {
        fprintf(stderr, "bench_corr: cannot open %s\n", folder);
        exit(1);
    }
    free(folder);
    return names;
}

static uint32_t *copy_triangles(const vebs_mesh *mesh, uint32_t *count)
{
    int64_t m = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_TRIANGLE_COUNT, &m);
    uint32_t *t = malloc(3 * (size_t)m * sizeof *t);
    if (t == NULL)
        exit(1);
    check(vebs_mesh_copy_triangles(mesh, t, (uint32_t)m), "vebs_mesh_copy_triangles");
    *count = (uint32_t)m;
    return t;
}

/* A target and everything measured on it. */
typedef struct {
    const char *name;
    vebs_mesh *rest;
    uint32_t n, m;
    uint32_t *triangles;
    double *results;         /* shape_count x n x 3 */
    vebs__bvh tree;
    vebs_intersector *isect; /* labelled with the parts, reference = rest */
    int64_t vedges;
} side;

/* Virtual edges detected with the automatic tau_d and the detection's defaults, thinned to `thin` times
 * the target's mean edge length (0: not thinned), the solver, and every shape at once. */
static void transfer(vebs_context *ctx, side *t, const vebs_mesh *source, const vebs_corr *corr,
                     const double *shapes, uint32_t shape_count, uint32_t source_n, double thin)
{
    double tau_d;
    vebs_vedges *ve = NULL;
    vebs_solver *solver = NULL;
    check(vebs_vedges_create(ctx, t->rest, &ve), "vebs_vedges_create");
    check(vebs_vedges_estimate_tau_d_auto(t->rest, &tau_d), "vebs_vedges_estimate_tau_d_auto");
    check(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d), "tau_d");
    check(vebs_vedges_detect(ve), "vebs_vedges_detect");
    if (thin > 0) {
        double h = 0;
        check(vebs_mesh_get_f64(t->rest, VEBS_MESH_MEAN_EDGE_LENGTH, &h), "mean edge length");
        check(vebs_vedges_thin(ve, thin * h), "vebs_vedges_thin");
    }
    check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &t->vedges), "edge count");
    check(vebs_solver_create(ctx, source, t->rest, corr, &solver), "vebs_solver_create");
    check(vebs_solver_set_vedges(solver, ve), "vebs_solver_set_vedges");
    check(vebs_solver_assemble(solver), "vebs_solver_assemble");
    t->results = malloc((size_t)shape_count * t->n * 3 * sizeof *t->results);
    if (t->results == NULL)
        exit(1);
    check(vebs_solver_solve_batch(solver, shape_count, shapes, source_n, (uint64_t)source_n * 24, 24,
                                  VEBS_TYPE_FLOAT64, NULL, t->results, t->n, (uint64_t)t->n * 24, 24,
                                  VEBS_TYPE_FLOAT64),
          "vebs_solver_solve_batch");
    vebs_solver_destroy(solver);
    vebs_vedges_destroy(ve);
}

static void side_setup(vebs_context *ctx, side *t, const char *name, vebs_mesh *rest, const int32_t *labels)
{
    t->name = name;
    t->rest = rest;
    double *p = copy_positions(rest, &t->n);
    t->triangles = copy_triangles(rest, &t->m);
    check(vebs__bvh_build(ctx, t->triangles, t->m, p, &t->tree), "vebs__bvh_build");
    check(vebs_intersector_create(ctx, rest, &t->isect), "vebs_intersector_create");
    check(vebs_intersector_set_labels(t->isect, labels, t->n), "vebs_intersector_set_labels");
    free(p);
}

/* Root mean square distance from the vertices of `a` to the surface of `b` (b's tree refitted). */
static double rms_to_surface(const double *a, uint32_t na, side *b, const double *b_positions)
{
    vebs__bvh_refit(&b->tree, b_positions);
    double sum = 0;
    for (uint32_t v = 0; v < na; v++) {
        vebs__surface_point hit;
        vebs__closest_point(&b->tree, b_positions, a + 3 * (size_t)v, NULL, INFINITY, &hit);
        sum += hit.distance * hit.distance;
    }
    return sqrt(sum / na);
}

static uint64_t new_penetration(side *t, const double *positions)
{
    uint64_t count = 0;
    check(vebs_intersector_update(t->isect, positions, t->n, 24, VEBS_TYPE_FLOAT64), "vebs_intersector_update");
    check(vebs_intersector_count(t->isect, SKIN, MOUTH_SOCKET, 1, &count), "vebs_intersector_count");
    return count;
}

static int32_t *read_labels(const char *path, uint32_t *count)
{
    check(vebs_labels_read(NULL, path, NULL, 0, count), path);
    int32_t *labels = malloc(*count * sizeof *labels);
    if (labels == NULL)
        exit(1);
    check(vebs_labels_read(NULL, path, labels, *count, count), path);
    return labels;
}

/* The fit with `schedule` (NULL: the defaults), best of `repeats` runs on `threads` workers: wall
 * seconds and the process CPU seconds of that run. */
static vebs_corr *fit(vebs_context *ctx, const vebs_mesh *source, const vebs_mesh *target, const uint32_t *markers,
                      uint32_t marker_count, const double *schedule, uint32_t steps, int32_t threads, int repeats,
                      double *seconds, double *cpu_seconds)
{
    vebs_corr_options *options = NULL;
    check(vebs_corr_options_create(ctx, &options), "vebs_corr_options_create");
    if (schedule)
        check(vebs_corr_options_set_schedule(options, schedule, steps), "vebs_corr_options_set_schedule");
    check(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads), "threads");
    vebs_corr *corr = NULL;
    for (int r = 0; r < repeats; r++) {
        vebs_corr_destroy(corr);
        corr = NULL;
        double t0 = now(), c0 = cpu_now();
        check(vebs_corr_from_markers(ctx, source, target, markers, marker_count, options, &corr),
              "vebs_corr_from_markers");
        double t = now() - t0, c = cpu_now() - c0;
        if (r == 0 || t < *seconds)
            *seconds = t, *cpu_seconds = c;
    }
    vebs_corr_options_destroy(options);
    return corr;
}

static void print_fit(const vebs_corr *corr, int64_t source_vertices, int64_t target_triangles)
{
    printf("  fit: mean distance to the target surface %.5f cm (goal < 0.02), rms %.5f, max %.5f; %lld of %lld "
           "vertices matched in the last step; %lld solves, %lld factorizations\n",
           get_f64(corr, VEBS_CORR_FIT_MEAN_DISTANCE), get_f64(corr, VEBS_CORR_FIT_RMS_DISTANCE),
           get_f64(corr, VEBS_CORR_FIT_MAX_DISTANCE), (long long)get_i64(corr, VEBS_CORR_MATCHED_VERTEX_COUNT),
           (long long)source_vertices, (long long)get_i64(corr, VEBS_CORR_STEP_COUNT),
           (long long)get_i64(corr, VEBS_CORR_FACTORIZATION_COUNT));
    printf("  target vertices to their points on the fitted source: mean %.5f cm, max %.5f\n",
           get_f64(corr, VEBS_CORR_TARGET_MEAN_DISTANCE), get_f64(corr, VEBS_CORR_TARGET_MAX_DISTANCE));
    printf("  pairs: %lld (centroid threshold %.4f cm); target triangles without a match (identity term): %lld of "
           "%lld (goal 0)\n",
           (long long)get_i64(corr, VEBS_CORR_PAIR_COUNT), get_f64(corr, VEBS_CORR_CENTROID_THRESHOLD),
           (long long)get_i64(corr, VEBS_CORR_IDENTITY_PAIR_COUNT), (long long)target_triangles);
}

/* How far each target vertex's corresponding point lands from the true one, on the template: identity_c
 * is the same person as remeshed_c in the template's topology, so the true corresponding point of a
 * remeshed_c vertex is its closest point on identity_c's face, read at the same triangle and
 * barycentric weights on the template neutral. Mean and maximum by part, in cm on the template. */
static void truth_error(const vebs_corr *corr, const vebs_mesh *source, side *same, const double *same_rest,
                        const vebs_mesh *target, const int32_t *target_labels)
{
    uint32_t ns = 0, nt = 0;
    double *template_positions = copy_positions(source, &ns), *target_positions = copy_positions(target, &nt);
    uint32_t *vertices = malloc(3 * (size_t)nt * sizeof *vertices);
    double *weights = malloc(3 * (size_t)nt * sizeof *weights);
    if (vertices == NULL || weights == NULL)
        exit(1);
    check(vebs_corr_copy_vertex_points(corr, vertices, weights, nt), "vebs_corr_copy_vertex_points");
    vebs__bvh_refit(&same->tree, same_rest);
    double sum[4] = {0}, max[4] = {0}, all = 0;
    uint32_t count[4] = {0};
    for (uint32_t v = 0; v < nt; v++) {
        vebs__surface_point hit;
        vebs__closest_point(&same->tree, same_rest, target_positions + 3 * (size_t)v, NULL, INFINITY, &hit);
        double truth[3] = {0, 0, 0}, mine[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++) {
                truth[c] += hit.weights[k] * template_positions[3 * (size_t)same->triangles[3 * (size_t)hit.triangle + k] + c];
                mine[c] += weights[3 * (size_t)v + k] * template_positions[3 * (size_t)vertices[3 * (size_t)v + k] + c];
            }
        double d = sqrt((truth[0] - mine[0]) * (truth[0] - mine[0]) + (truth[1] - mine[1]) * (truth[1] - mine[1]) +
                        (truth[2] - mine[2]) * (truth[2] - mine[2]));
        int part = target_labels[v] >= 0 && target_labels[v] < 4 ? target_labels[v] : 0;
        sum[part] += d, count[part]++, all += d;
        max[part] = d > max[part] ? d : max[part];
    }
    static const char *names[4] = {"skin", "head and neck", "mouth socket", "eye sockets"};
    printf("  corresponding points against the truth (identity_c), on the template: mean %.4f cm;", all / nt);
    for (int k = 0; k < 4; k++)
        if (count[k])
            printf(" %s %.4f (max %.4f)%s", names[k], sum[k] / count[k], max[k], k < 3 ? "," : "");
    printf("\n");
    free(template_positions), free(target_positions), free(vertices), free(weights);
}

/* The correspondence a perfect fit would give: the pairs and points read off identity_c's face itself
 * (the template topology at the true positions) in place of the fitted source, with the default
 * threshold rule. Separates what the fit's sliding costs from what the remeshing costs. */
static vebs_corr *perfect_corr(vebs_context *ctx, const vebs_mesh *source, const vebs_mesh *same_rest,
                               const vebs_mesh *target)
{
    uint32_t nt = target->topo->vertex_count, pair_count = 0, *pairs = NULL;
    uint32_t *vertices = malloc(3 * (size_t)nt * sizeof *vertices);
    double *weights = malloc(3 * (size_t)nt * sizeof *weights);
    double h = same_rest->mean_edge_length > target->mean_edge_length ? same_rest->mean_edge_length
                                                                       : target->mean_edge_length;
    vebs_corr *corr = NULL;
    check(vebs__corr_match_triangles(ctx, source->topo, same_rest->positions, target, 2 * h, &pairs, &pair_count),
          "vebs__corr_match_triangles");
    check(vebs__corr_closest_points(ctx, same_rest->positions, source->topo->triangles, source->topo->triangle_count,
                                    target, vertices, weights, NULL),
          "vebs__corr_closest_points");
    check(vebs__corr_build(ctx, source, target, pairs, pair_count, vertices, weights, &corr), "vebs__corr_build");
    vebs__free(ctx, pairs);
    free(vertices), free(weights);
    return corr;
}

/* The markers against the truth: identity_c's position of each marker's template vertex against the
 * target vertex the marker file ties it to. */
static void marker_error(const uint32_t *markers, uint32_t count, const double *same_rest, const vebs_mesh *target)
{
    double sum = 0, max = 0;
    for (uint32_t i = 0; i < count; i++) {
        const double *a = same_rest + 3 * (size_t)markers[2 * i], *b = target->positions + 3 * (size_t)markers[2 * i + 1];
        double d = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
        sum += d, max = d > max ? d : max;
    }
    printf("markers against the truth (identity_c's landmark vertex to the marked target vertex): mean %.4f cm, "
           "max %.4f cm\n",
           sum / count, max);
}

/* Transfers every shape onto `other` through `corr` and compares with the same-topology results in
 * `same`: per shape (when `table`) and in summary. */
static void compare(vebs_context *ctx, side *same, side *other, const vebs_mesh *source, const vebs_corr *corr,
                    const double *shapes, uint32_t shape_count, uint32_t source_n, char **names, int table,
                    double thin)
{
    free(other->results);
    transfer(ctx, other, source, corr, shapes, shape_count, source_n, thin);
    uint32_t n_same = same->n, n_other = other->n;
    if (table)
        printf("  %-20s %12s %12s %14s %10s %10s\n", "shape", "rms R->S cm", "rms S->R cm", "symmetric cm",
               "new pen R", "new pen S");
    double worst = 0, worst_symmetric = 0, mean = 0;
    uint32_t over = 0, over_symmetric = 0, penetrating = 0;
    const char *worst_name = "";
    for (uint32_t s = 0; s < shape_count; s++) {
        const double *r = other->results + (size_t)s * n_other * 3, *q = same->results + (size_t)s * n_same * 3;
        double ab = rms_to_surface(r, n_other, same, q), ba = rms_to_surface(q, n_same, other, r);
        /* Both ways at once: the RMS over the distances of both vertex sets. */
        double symmetric = sqrt((n_other * ab * ab + n_same * ba * ba) / (n_other + n_same));
        uint64_t pen_r = new_penetration(other, r), pen_q = new_penetration(same, q);
        if (table)
            printf("  %-20s %12.5f %12.5f %14.5f %10llu %10llu\n", names[s], ab, ba, symmetric,
                   (unsigned long long)pen_r, (unsigned long long)pen_q);
        double w = ab > ba ? ab : ba;
        mean += w / shape_count;
        if (w > worst)
            worst = w, worst_name = names[s];
        worst_symmetric = symmetric > worst_symmetric ? symmetric : worst_symmetric;
        over += w >= 0.05;
        over_symmetric += symmetric >= 0.05;
        penetrating += pen_r > 0 && pen_q == 0;
    }
    printf("  worst RMS of one direction %.5f cm (%s), shapes at or over 0.05 cm: %u of %u; mean over shapes "
           "%.5f cm\n",
           worst, worst_name, over, shape_count, mean);
    printf("  worst symmetric RMS %.5f cm, shapes at or over 0.05 cm: %u of %u (goal: under 0.05 cm)\n",
           worst_symmetric, over_symmetric, shape_count);
    printf("  shapes with new skin-vs-mouth-socket pairs on remeshed_c but none on the same topology: %u of %u "
           "(goal 0)\n",
           penetrating, shape_count);
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    if (dir == NULL) {
        fprintf(stderr, "usage: bench_corr ICT_DIR (or set VEBS_ICT_DIR)\n");
        return 2;
    }
    vebs_context *ctx = NULL;
    check(vebs_context_create(&ctx), "vebs_context_create");
    vebs_mesh *neutral = load_obj(ctx, dir, "FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *target = load_obj(ctx, dir, "targets/remeshed_c.obj");
    const uint32_t face[2] = {0, FACE_LAST};
    vebs_mesh *source = NULL;
    check(vebs_mesh_subset(neutral, face, 1, NULL, 0, &source), "vebs_mesh_subset");
    char *marker_path = join(dir, "targets/remeshed_c.markers.txt");
    uint32_t marker_count = 0;
    check(vebs_markers_read(ctx, marker_path, NULL, 0, &marker_count), marker_path);
    uint32_t *markers = malloc(2 * (size_t)marker_count * sizeof *markers);
    check(vebs_markers_read(ctx, marker_path, markers, marker_count, &marker_count), marker_path);
    int64_t ns = 0, nt = 0, ms = 0, mt = 0;
    vebs_mesh_get_i64(source, VEBS_MESH_VERTEX_COUNT, &ns);
    vebs_mesh_get_i64(source, VEBS_MESH_TRIANGLE_COUNT, &ms);
    vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &nt);
    vebs_mesh_get_i64(target, VEBS_MESH_TRIANGLE_COUNT, &mt);
    printf("source: ICT face (vertices 0-%d), %lld vertices, %lld triangles; target: remeshed_c, %lld vertices, "
           "%lld triangles; %u markers\n",
           FACE_LAST, (long long)ns, (long long)ms, (long long)nt, (long long)mt, marker_count);

    /* ---- The fit, defaults and a gentler schedule ---- */
    double one = 0, all = 0, gentle_time = 0, one_cpu = 0, all_cpu = 0, gentle_cpu = 0;
    vebs_corr *corr = fit(ctx, source, target, markers, marker_count, NULL, 0, 1, 3, &one, &one_cpu);
    vebs_corr_destroy(corr);
    corr = fit(ctx, source, target, markers, marker_count, NULL, 0, 0, 3, &all, &all_cpu);
    printf("\nvebs_corr_from_markers, defaults (w_S 1, w_I 0.001, w_C 0 then 1, 50, 500, 5000), best of 3: "
           "%.3f s on 1 thread, %.3f s on all threads, ratio %.2f (goal < 3 s; the Python peer: 28.6 s); process "
           "CPU time of those runs %.3f s and %.3f s\n",
           one, all, one / all, one_cpu, all_cpu);
    print_fit(corr, ns, mt);
    static const double gentle[] = {1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-2, 0.1, 1, 10, 100, 5000};
    uint32_t gentle_steps = sizeof gentle / sizeof gentle[0];
    vebs_corr *gentle_corr =
        fit(ctx, source, target, markers, marker_count, gentle, gentle_steps, 0, 3, &gentle_time, &gentle_cpu);
    printf("\ngentler schedule (w_C 0 then 1e-4 x3, 1e-3 x2, 1e-2, 0.1, 1, 10, 100, 5000), best of 3: %.3f s on all "
           "threads (process CPU %.3f s)\n",
           gentle_time, gentle_cpu);
    print_fit(gentle_corr, ns, mt);

    /* ---- Transfer: the other topology against the same topology; the points against the truth ---- */
    check(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0), "threads");
    uint32_t shape_count = 0, source_n = (uint32_t)ns;
    char **names = shape_names(dir, &shape_count);
    double *shapes = malloc((size_t)shape_count * source_n * 3 * sizeof *shapes);
    if (shapes == NULL)
        return 1;
    for (uint32_t s = 0; s < shape_count; s++) {
        char file[512];
        snprintf(file, sizeof file, "FaceXModel/%s.obj", names[s]);
        vebs_mesh *shape = load_obj(ctx, dir, file);
        /* The face cut keeps vertices 0-14061 in order: the first source_n positions. */
        int64_t full = 0;
        vebs_mesh_get_i64(shape, VEBS_MESH_VERTEX_COUNT, &full);
        double *p = malloc(3 * (size_t)full * sizeof *p);
        check(vebs_mesh_copy_positions(shape, p, (uint32_t)full, 24, VEBS_TYPE_FLOAT64), file);
        memcpy(shapes + (size_t)s * source_n * 3, p, (size_t)source_n * 3 * sizeof *p);
        free(p);
        vebs_mesh_destroy(shape);
    }
    vebs_mesh *identity_full = load_obj(ctx, dir, "targets/identity_c.obj");
    vebs_mesh *identity_face = NULL;
    check(vebs_mesh_subset(identity_full, face, 1, NULL, 0, &identity_face), "vebs_mesh_subset");
    char *parts_path = join(dir, "targets/remeshed_c.parts.txt");
    uint32_t remeshed_label_count = 0, template_label_count = 0;
    int32_t *remeshed_labels = read_labels(parts_path, &remeshed_label_count);
    const char *data = getenv("VEBS_DATA_DIR");
    char *template_parts = data ? join(data, "ict-facekit/parts.txt") : join(dir, "../parts.txt");
    int32_t *template_labels = read_labels(template_parts, &template_label_count);
    if (remeshed_label_count != (uint32_t)nt || template_label_count <= FACE_LAST) {
        fprintf(stderr, "bench_corr: the part files do not match the meshes\n");
        return 1;
    }
    side same, other;
    memset(&same, 0, sizeof same);
    memset(&other, 0, sizeof other);
    side_setup(ctx, &same, "identity_c face", identity_face, template_labels);
    side_setup(ctx, &other, "remeshed_c", target, remeshed_labels);
    vebs_corr *same_corr = NULL;
    check(vebs_corr_identity(ctx, source, identity_face, &same_corr), "vebs_corr_identity");
    transfer(ctx, &same, source, same_corr, shapes, shape_count, source_n, 0);
    uint32_t n_same = 0, n_other = 0;
    double *rest_same = copy_positions(same.rest, &n_same), *rest_other = copy_positions(other.rest, &n_other);
    printf("\ntransfer of %u shapes with virtual edges (automatic tau_d, library defaults) onto %s (%lld edges) "
           "and %s; R = remeshed_c result, S = same-topology result\n",
           shape_count, same.name, (long long)same.vedges, other.name);
    printf("rest poses, surface to surface RMS: R->S %.5f cm, S->R %.5f cm (the remeshing itself)\n",
           rms_to_surface(rest_other, n_other, &same, rest_same), rms_to_surface(rest_same, n_same, &other, rest_other));
    marker_error(markers, marker_count, rest_same, target);
    printf("default correspondence:\n");
    truth_error(corr, source, &same, rest_same, target, remeshed_labels);
    compare(ctx, &same, &other, source, corr, shapes, shape_count, source_n, names, 1, 0);
    printf("gentler schedule:\n");
    truth_error(gentle_corr, source, &same, rest_same, target, remeshed_labels);
    compare(ctx, &same, &other, source, gentle_corr, shapes, shape_count, source_n, names, 0, 0);
    printf("perfect fit (pairs and points read off identity_c itself: what the fit's sliding costs):\n");
    vebs_corr *perfect = perfect_corr(ctx, source, identity_face, target);
    compare(ctx, &same, &other, source, perfect, shapes, shape_count, source_n, names, 0, 0);
    vebs_corr_destroy(perfect);
    /* As vebs transfer runs by default: both targets' edges thinned to 0.4 mean edge lengths. */
    printf("default correspondence, virtual edges thinned as vebs transfer does (0.4 x each target's mean edge):\n");
    free(same.results);
    transfer(ctx, &same, source, same_corr, shapes, shape_count, source_n, 0.4);
    compare(ctx, &same, &other, source, corr, shapes, shape_count, source_n, names, 0, 0.4);

    free(rest_same), free(rest_other);
    for (side *t = &same; t; t = t == &same ? &other : NULL) {
        free(t->results), free(t->triangles);
        vebs__bvh_free(ctx, &t->tree);
        vebs_intersector_destroy(t->isect);
    }
    vebs_corr_destroy(same_corr);
    vebs_corr_destroy(gentle_corr);
    vebs_corr_destroy(corr);
    vebs_mesh_destroy(identity_face);
    vebs_mesh_destroy(identity_full);
    free(remeshed_labels), free(template_labels), free(parts_path), free(template_parts);
    ict_expressions_free(names, shape_count);
    free(shapes);
    free(markers);
    free(marker_path);
    vebs_mesh_destroy(source);
    vebs_mesh_destroy(target);
    vebs_mesh_destroy(neutral);
    vebs_context_destroy(ctx);
    return 0;
}
