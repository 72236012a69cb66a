/* Deformation transfer with virtual edges on the ICT head (26,719 vertices, 52,220 triangles, 57
 * blendshapes) onto targets/thin_cheek_a.obj and targets/identity_b.obj, with the product defaults of
 * `vebs transfer` (tau_d from vebs_vedges_estimate_tau_d_auto, the detection's other defaults, thinning
 * at 0.4 x the target's mean edge length, CLOSING_RELATIVE, alpha 1, eps 1e-3, all cores).
 *
 * Part A, speed and memory: assemble + factorize, one shape, all 57 by solve_batch, the whole pipeline
 * after loading (detection included), the ratio of solve_batch to refactorising per shape, VmHWM.
 * Part B, results: per shape, new skin (0-9408) against mouth-socket (11248-13293) intersecting
 * triangle pairs (absent from the source shape) for plain transfer and each mode; the lip opening of
 * jawOpen and mouthFunnel (inner lip midpoints, vertices 5533 and 5517, the Multi-PIE landmarks 62
 * and 66 of vertex_indices.json, both on x = 0); the mean vertex deviation from plain transfer outside
 * the sensitive regions; the paper's Table 3 gap change for eyes, nose and mouth-cheek.
 * Usage: bench_transfer [ICT_DIR [PARTS.txt]]  (or VEBS_ICT_DIR, VEBS_DATA_DIR/ict-facekit/parts.txt). */
#include "bench_common.h"
#include "transfer/solver.h"
#include "vebs/vebs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#define UPPER_LIP 5533u
#define LOWER_LIP 5517u
#define SKIN_LAST 9408u
#define SOCKET_FIRST 11248u
#define SOCKET_LAST 13293u
#define VARIANTS 4 /* plain, gradient, source-relative, closing-relative */

static const char *VARIANT_NAMES[VARIANTS] = {"plain", "gradient", "src-rel", "close-rel"};
static vebs_context *g_ctx; /* all cores */

/* The per-phase time of the solves made on this thread between two snapshots (transfer/solver.h), per shape.
 * A batch's chunks but the last are solved beside the next chunk's right-hand sides ("overlapped", of
 * which the solve's own wall time in brackets); the first chunk's right-hand sides and the last
 * chunk's solve run alone. */
static void print_phases(const char *what, const vebs__solve_phases *before, const vebs__solve_phases *now_)
{
    double shapes = (double)(now_->shapes - before->shapes);
    if (shapes <= 0)
        return;
    double alloc = now_->alloc - before->alloc, rhs = now_->rhs - before->rhs;
    double solve = now_->solve - before->solve, store = now_->store - before->store;
    double overlap = now_->overlap - before->overlap, overlap_solve = now_->overlap_solve - before->overlap_solve;
    double total = alloc + rhs + solve + overlap + store;
    printf("  %-17s ms a shape (wall, %.0f shapes in %llu chunks): buffers %.3f, load + right-hand sides %.3f, "
           "solve with the factor %.3f, solve beside the next right-hand sides %.3f [solve %.3f], store %.3f = %.3f\n",
           what, shapes, (unsigned long long)(now_->chunks - before->chunks), 1e3 * alloc / shapes,
           1e3 * rhs / shapes, 1e3 * solve / shapes, 1e3 * overlap / shapes, 1e3 * overlap_solve / shapes,
           1e3 * store / shapes, 1e3 * total / shapes);
}

/* ---- Part A ---------------------------------------------------------------------------------- */

static void speed(const template_set *t, const char *target_name, const vebs_mesh *target, double *out)
{
    uint32_t n = t->n, k = t->count;
    uint64_t shape_bytes = 24 * (uint64_t)n;
    int jaw = shape_index(t, "jawOpen");
    printf("\n== %s: speed (all cores; wall seconds, CPU seconds of all threads in brackets; load %.1f)\n",
           target_name, load_average());
    /* The whole pipeline after loading, once. */
    double w0 = now(), c0 = cpu_now();
    double tau_d, thin;
    int64_t detected, used, nonzeros;
    vebs_vedges *ve = detect_vedges(g_ctx, target, -1, NULL, NULL, &tau_d, &thin, &detected);
    double w_detect = now() - w0;
    vebs_corr *corr;
    vebs_solver *solver;
    check(vebs_corr_identity(g_ctx, t->rest, target, &corr), "corr");
    check(vebs_solver_create(g_ctx, t->rest, target, corr, &solver), "solver");
    check(vebs_solver_set_vedges(solver, ve), "set vedges");
    double w1 = now();
    check(vebs_solver_assemble(solver), "assemble");
    double w2 = now();
    check(vebs_solver_solve_batch(solver, k, t->shapes, n, shape_bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                  shape_bytes, 24, VEBS_TYPE_FLOAT64),
          "batch");
    double w3 = now(), c3 = cpu_now();
    check(vebs_solver_get_i64(solver, VEBS_SOLVER_VEDGE_COUNT, &used), "count");
    check(vebs_solver_get_i64(solver, VEBS_SOLVER_NONZERO_COUNT, &nonzeros), "nnz");
    printf("virtual edges       tau_d %.4f cm (auto), %lld detected, thinned at %.4f cm (0.4 h) to %lld\n", tau_d,
           (long long)detected, thin, (long long)used);
    printf("factor              %lld nonzeros\n", (long long)nonzeros);
    printf("pipeline after load %.3f s [%.3f]: detect+thin %.3f, create %.3f, assemble %.3f, 57 shapes %.3f"
           "   goal < 1 s: %s\n",
           w3 - w0, c3 - c0, w_detect, w1 - w0 - w_detect, w2 - w1, w3 - w2, w3 - w0 < 1 ? "met" : "MISSED");
    /* Repeated timings: minimum (the least disturbed run) and median. */
    double aw[5], ac[5], sw[30], sc[30], bw[3], bc[3];
    for (int r = 0; r < 5; r++) {
        check(vebs_solver_set_vedges(solver, ve), "set vedges");
        double a = now(), b = cpu_now();
        check(vebs_solver_assemble(solver), "assemble");
        aw[r] = now() - a, ac[r] = cpu_now() - b;
    }
    vebs__solve_phases single_phases = *vebs__solve_phases_this_thread();
    for (int r = 0; r < 30; r++) {
        double a = now(), b = cpu_now();
        check(vebs_solver_solve(solver, t->shapes + 3 * (size_t)n * jaw, n, 24, VEBS_TYPE_FLOAT64, NULL, out, n, 24,
                                VEBS_TYPE_FLOAT64),
              "solve");
        sw[r] = now() - a, sc[r] = cpu_now() - b;
    }
    vebs__solve_phases batch_phases = *vebs__solve_phases_this_thread();
    for (int r = 0; r < 3; r++) {
        double a = now(), b = cpu_now();
        check(vebs_solver_solve_batch(solver, k, t->shapes, n, shape_bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, n,
                                      shape_bytes, 24, VEBS_TYPE_FLOAT64),
              "batch");
        bw[r] = now() - a, bc[r] = cpu_now() - b;
    }
    double a_min = aw[0], s_min = sw[0], b_min = bw[0];
    for (int r = 0; r < 5; r++)
        a_min = fmin(a_min, aw[r]);
    for (int r = 0; r < 30; r++)
        s_min = fmin(s_min, sw[r]);
    for (int r = 0; r < 3; r++)
        b_min = fmin(b_min, bw[r]);
    double a_med = bench_median(aw, 5), s_med = bench_median(sw, 30), b_med = bench_median(bw, 3);
    printf("assemble+factorize  min %.3f s, median %.3f s [median %.3f]   goal < 0.3 s: %s\n", a_min, a_med,
           bench_median(ac, 5), a_min < 0.3 ? "met" : "MISSED");
    printf("one shape (jawOpen) min %.2f ms, median %.2f ms [median %.2f]   goal < 10 ms: %s\n", 1e3 * s_min,
           1e3 * s_med, 1e3 * bench_median(sc, 30), s_min < 0.01 ? "met" : "MISSED");
    printf("57 shapes (batch)   min %.3f s, median %.3f s [median %.3f], %.2f ms a shape   goal < 1 s: %s\n", b_min,
           b_med, bench_median(bc, 3), 1e3 * b_min / k, b_min < 1 ? "met" : "MISSED");
    double refactor = a_min + s_min;
    printf("batch vs refactorising per shape: %.2f ms vs %.2f ms a shape: ratio %.3f (%.0fx faster)\n",
           1e3 * b_min / k, 1e3 * refactor, b_min / k / refactor, refactor / (b_min / k));
    printf("single solve vs batch per shape: ratio %.2f\n", s_min / (b_min / k));
    printf("where the solves' time goes (sums over the repeats above):\n");
    vebs__solve_phases end_phases = *vebs__solve_phases_this_thread();
    print_phases("one shape", &single_phases, &batch_phases);
    print_phases("batch", &batch_phases, &end_phases);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
}

/* ---- Part B ---------------------------------------------------------------------------------- */

/* 10 x mean pose separation / mean rest separation over a region's pairs: the gap when the rest gap
 * is 10, as the paper's Table 3 reports it. */
static double scaled_gap(const region *g, const double *rest, const double *pose, uint32_t n)
{
    double *d0 = xmalloc(g->count * sizeof *d0), *d1 = xmalloc(g->count * sizeof *d1);
    check(vebs_measure_separation(rest, n, 24, VEBS_TYPE_FLOAT64, g->pairs, g->count, d0), "separation");
    check(vebs_measure_separation(pose, n, 24, VEBS_TYPE_FLOAT64, g->pairs, g->count, d1), "separation");
    double s0 = 0, s1 = 0;
    for (uint32_t i = 0; i < g->count; i++)
        s0 += d0[i], s1 += d1[i];
    free(d0), free(d1);
    return 10 * s1 / s0;
}

/* Vertices within tau_d of an endpoint of any (unthinned) virtual edge: where the constraint acts. */
static int32_t *sensitive_labels(const double *x0, uint32_t n, const uint32_t *pairs, uint32_t count, double tau_d)
{
    int32_t *label = xmalloc(n * sizeof *label);
    uint8_t *endpoint = calloc(n, 1);
    for (uint32_t i = 0; i < 2 * count; i++)
        endpoint[pairs[i]] = 1;
    uint32_t *ends = xmalloc(n * sizeof *ends), m = 0;
    for (uint32_t v = 0; v < n; v++)
        if (endpoint[v])
            ends[m++] = v;
    for (uint32_t v = 0; v < n; v++) {
        label[v] = 0;
        for (uint32_t i = 0; i < m && !label[v]; i++) {
            const double *p = x0 + 3 * (size_t)v, *q = x0 + 3 * (size_t)ends[i];
            double d = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
            label[v] = d <= tau_d * tau_d;
        }
    }
    free(endpoint), free(ends);
    return label;
}

static void results(const template_set *t, const char *target_name, const vebs_mesh *target, double **out)
{
    uint32_t n = t->n, k = t->count;
    uint64_t shape_bytes = 24 * (uint64_t)n;
    double *x0 = xmalloc(3 * (size_t)n * sizeof *x0), *s0 = xmalloc(3 * (size_t)n * sizeof *s0);
    check(vebs_mesh_copy_positions(target, x0, n, 24, VEBS_TYPE_FLOAT64), "target");
    check(vebs_mesh_copy_positions(t->rest, s0, n, 24, VEBS_TYPE_FLOAT64), "template");
    double tau_d, thin;
    int64_t detected;
    uint32_t *all_pairs, all_count;
    vebs_vedges *ve = detect_vedges(g_ctx, target, -1, &all_pairs, &all_count, &tau_d, &thin, &detected);
    vebs_corr *corr;
    vebs_solver *solver;
    check(vebs_corr_identity(g_ctx, t->rest, target, &corr), "corr");
    check(vebs_solver_create(g_ctx, t->rest, target, corr, &solver), "solver");
    check(vebs_solver_assemble(solver), "assemble plain");
    check(vebs_solver_solve_batch(solver, k, t->shapes, n, shape_bytes, 24, VEBS_TYPE_FLOAT64, NULL, out[0], n,
                                  shape_bytes, 24, VEBS_TYPE_FLOAT64),
          "plain");
    /* The mode does not enter the matrix: one assembly serves the three modes. */
    check(vebs_solver_set_vedges(solver, ve), "set vedges");
    check(vebs_solver_assemble(solver), "assemble");
    for (int v = 1; v < VARIANTS; v++) {
        check(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, v), "mode");
        check(vebs_solver_solve_batch(solver, k, t->shapes, n, shape_bytes, 24, VEBS_TYPE_FLOAT64, NULL, out[v], n,
                                      shape_bytes, 24, VEBS_TYPE_FLOAT64),
              "modes");
    }
    printf("\n== %s: new skin / mouth-socket intersecting pairs (absent from the source shape); shapes with any\n",
           target_name);
    printf("%-18s %7s", "shape", "source");
    for (int v = 0; v < VARIANTS; v++)
        printf(" %9s", VARIANT_NAMES[v]);
    printf("   (source >0: all pairs, result / source)\n");
    vebs_intersector *isect;
    check(vebs_intersector_create(g_ctx, target, &isect), "intersector");
    check(vebs_intersector_set_labels(isect, t->parts, n), "labels");
    uint64_t total[VARIANTS] = {0};
    int failing[VARIANTS] = {0};
    for (uint32_t s = 0; s < k; s++) {
        const double *src = t->shapes + 3 * (size_t)n * s;
        uint64_t source_pairs, fresh[VARIANTS], all[VARIANTS];
        check(vebs_intersector_update(isect, src, n, 24, VEBS_TYPE_FLOAT64), "source");
        check(vebs_intersector_count(isect, 0, 2, 0, &source_pairs), "count");
        check(vebs_intersector_set_reference(isect, src, n, 24, VEBS_TYPE_FLOAT64), "reference");
        int any = source_pairs > 0;
        for (int v = 0; v < VARIANTS; v++) {
            check(vebs_intersector_update(isect, out[v] + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64), "result");
            check(vebs_intersector_count(isect, 0, 2, 1, &fresh[v]), "count");
            check(vebs_intersector_count(isect, 0, 2, 0, &all[v]), "count");
            total[v] += fresh[v];
            any |= fresh[v] > 0;
            /* The goal: none where the source has none; no more than the source where it has some. */
            failing[v] += source_pairs == 0 ? fresh[v] > 0 : all[v] > source_pairs;
        }
        if (!any)
            continue;
        printf("%-18s %7llu", t->names[s], (unsigned long long)source_pairs);
        for (int v = 0; v < VARIANTS; v++)
            printf(" %9llu", (unsigned long long)fresh[v]);
        if (source_pairs > 0) {
            printf("   all:");
            for (int v = 0; v < VARIANTS; v++)
                printf(" %llu", (unsigned long long)all[v]);
        }
        printf("\n");
    }
    printf("%-18s %7s", "total new", "");
    for (int v = 0; v < VARIANTS; v++)
        printf(" %9llu", (unsigned long long)total[v]);
    printf("\n%-18s %7s", "shapes failing", "");
    for (int v = 0; v < VARIANTS; v++)
        printf(" %9d", failing[v]);
    printf("   (goal for the default, close-rel: 0)\n");
    vebs_intersector_destroy(isect);
    /* Lip opening. */
    printf("\n== %s: lip opening |x_%u - x_%u| (cm), and kept / plain\n", target_name, UPPER_LIP, LOWER_LIP);
    const char *lips[2] = {"jawOpen", "mouthFunnel"};
    for (int i = 0; i < 2; i++) {
        int s = shape_index(t, lips[i]);
        const uint32_t pair[2] = {UPPER_LIP, LOWER_LIP};
        double source_gap, gap[VARIANTS];
        check(vebs_measure_separation(t->shapes + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64, pair, 1, &source_gap),
              "separation");
        printf("%-18s source %.3f", lips[i], source_gap);
        for (int v = 0; v < VARIANTS; v++) {
            check(vebs_measure_separation(out[v] + 3 * (size_t)n * s, n, 24, VEBS_TYPE_FLOAT64, pair, 1, &gap[v]),
                  "separation");
            if (v == 0)
                printf("  plain %.3f", gap[0]);
            else
                printf("  %s %.3f (%.1f%%)", VARIANT_NAMES[v], gap[v], 100 * gap[v] / gap[0]);
        }
        printf("   goal: close-rel within 5%%: %s\n",
               fabs(gap[VARIANTS - 1] / gap[0] - 1) <= 0.05 ? "met" : "MISSED");
    }
    /* Deviation from plain outside the sensitive regions. */
    int32_t *labels = sensitive_labels(x0, n, all_pairs, all_count, tau_d);
    uint32_t outside = 0;
    for (uint32_t v = 0; v < n; v++)
        outside += labels[v] == 0;
    printf("\n== %s: vertex deviation from plain transfer outside the sensitive regions (%u of %u vertices\n"
           "   farther than tau_d from every detected virtual-edge endpoint), over the 57 shapes, cm\n",
           target_name, outside, n);
    for (int v = 1; v < VARIANTS; v++) {
        double mean = 0, worst_mean = 0, worst = 0, inside = 0;
        for (uint32_t s = 0; s < k; s++) {
            double d[3 * VEBS_DEVIATION_GROUP_SIZE];
            check(vebs_measure_deviation(g_ctx, out[v] + 3 * (size_t)n * s, out[0] + 3 * (size_t)n * s, n, 24,
                                         VEBS_TYPE_FLOAT64, labels, 2, d),
                  "deviation");
            const double *o = d + VEBS_DEVIATION_GROUP_SIZE, *in = d + 2 * VEBS_DEVIATION_GROUP_SIZE;
            mean += o[VEBS_DEVIATION_MEAN] / k;
            inside += in[VEBS_DEVIATION_MEAN] / k;
            worst_mean = fmax(worst_mean, o[VEBS_DEVIATION_MEAN]);
            worst = fmax(worst, o[VEBS_DEVIATION_MAX]);
        }
        printf("%-10s outside: mean %.5f (worst shape's mean %.5f, largest %.4f); inside: mean %.5f\n",
               VARIANT_NAMES[v], mean, worst_mean, worst, inside);
    }
    /* Table 3. */
    region regions[3];
    make_regions(t, x0, all_pairs, all_count, regions);
    printf("\n== %s: the paper's Table 3, gap (mean separation across the region's virtual edges) when the\n"
           "   rest gap is 10: source (template) and results\n",
           target_name);
    struct {
        int region;
        const char *shape;
    } rows[] = {{0, "eyeBlink_L"}, {0, "eyeBlink_R"}, {0, "eyeSquint_L"}, {1, "noseSneer_L"}, {1, "noseSneer_R"},
                {2, "jawOpen"},    {2, "mouthPucker"}, {2, "mouthFunnel"}, {2, "cheekPuff_L"}, {2, "mouthLeft"}};
    printf("%-12s %-14s %6s %8s", "region", "shape", "edges", "source");
    for (int v = 0; v < VARIANTS; v++)
        printf(" %9s", VARIANT_NAMES[v]);
    printf("\n");
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        const region *g = &regions[rows[i].region];
        int s = shape_index(t, rows[i].shape);
        if (g->count == 0)
            continue;
        printf("%-12s %-14s %6u %8.2f", g->name, rows[i].shape, g->count,
               scaled_gap(g, s0, t->shapes + 3 * (size_t)n * s, n));
        for (int v = 0; v < VARIANTS; v++)
            printf(" %9.2f", scaled_gap(g, x0, out[v] + 3 * (size_t)n * s, n));
        printf("\n");
    }
    for (int r = 0; r < 3; r++)
        free(regions[r].pairs);
    free(labels), free(all_pairs), free(x0), free(s0);
    vebs_solver_destroy(solver);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
}

int main(int argc, char **argv)
{
    const char *ict;
    char parts[4096];
    if (!ict_arguments(argc, argv, &ict, parts, sizeof parts))
        return 2;
    check(vebs_context_create(&g_ctx), "context");
    check(vebs_context_set_i32(g_ctx, VEBS_CONTEXT_THREADS, 0), "threads");
    template_set t;
    double l0 = now(), lc = cpu_now();
    load_template(g_ctx, ict, parts, &t);
    double load_wall = now() - l0, load_cpu = cpu_now() - lc, bytes = 0;
    for (uint32_t s = 0; s <= t.count; s++) {
        char path[4096];
        struct stat st;
        snprintf(path, sizeof path, "%s/FaceXModel/%s.obj", ict, s < t.count ? t.names[s] : "generic_neutral_mesh");
        if (stat(path, &st) == 0)
            bytes += (double)st.st_size;
    }
    printf("loaded the ICT template: %u vertices, %u triangles, %u shapes in %.2f s [%.2f]: %.0f MB of OBJ at "
           "%.0f MB/s of CPU time\n",
           t.n, t.m, t.count, load_wall, load_cpu, bytes / 1e6, bytes / 1e6 / load_cpu);
    const char *targets[2] = {"thin_cheek_a", "identity_b"};
    vebs_mesh *meshes[2];
    for (int i = 0; i < 2; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/targets/%s.obj", ict, targets[i]);
        check(vebs_obj_read(g_ctx, path, &meshes[i]), path);
    }
    double *out[VARIANTS];
    for (int v = 0; v < VARIANTS; v++)
        out[v] = xmalloc(3 * (size_t)t.n * t.count * sizeof(double));
    for (int i = 0; i < 2; i++)
        speed(&t, targets[i], meshes[i], out[0]);
    long hwm = vm_hwm_kb();
    printf("\nmemory peak (VmHWM) after part A: %.1f MB, of which the 57 template shapes and one result set "
           "take %.1f MB   goal < 300 MB: %s\n",
           hwm / 1024.0, 2 * 3.0 * t.n * t.count * 8 / 1048576.0, hwm < 300 * 1024 ? "met" : "MISSED");
    for (int i = 0; i < 2; i++)
        results(&t, targets[i], meshes[i], out);
    for (int v = 0; v < VARIANTS; v++)
        free(out[v]);
    for (int i = 0; i < 2; i++)
        vebs_mesh_destroy(meshes[i]);
    free_template(&t);
    vebs_context_destroy(g_ctx);
    return 0;
}
