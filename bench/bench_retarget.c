/* Expression retargeting on the ICT head: accuracy of the weight fit on a synthetic performance
 * (noise-free and with vertex noise, with a sweep of lambda and mu that shows the defaults), fitting
 * speed with a breakdown, and the replay onto thin_cheek_a with penetration counted per frame.
 * Usage: bench_retarget [ICT_DIR [speed]]  (or VEBS_ICT_DIR); "speed" runs the accuracy and speed
 * parts only (no sweep, no replay). */
#include "bench_common.h"
#include "ict_expressions.h"
#include "ict_skin_socket.h"
#include "retarget/retarget.h"
#include "synthetic_performance.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define FRAMES 300
#define NOISE_CM 0.02

/* Renders the frames of a weight sequence on a rest mesh and its shapes (packed doubles). */
static void render(const vebs_mesh *rest, vebs_mesh **shapes, uint32_t n, const double *w, uint32_t frames,
                   uint32_t nv, double *out)
{
    for (uint32_t f = 0; f < frames; f++)
        check(vebs_blend_shapes(rest, (const vebs_mesh *const *)shapes, n, w + (size_t)f * n, n,
                                out + (size_t)f * 3 * nv, nv, 24, VEBS_TYPE_FLOAT64),
              "vebs_blend_shapes");
}

static void errors(const double *fit, const double *truth, size_t count, double *max_abs, double *mean_abs)
{
    double mx = 0, sum = 0;
    for (size_t k = 0; k < count; k++) {
        double e = fabs(fit[k] - truth[k]);
        mx = e > mx ? e : mx;
        sum += e;
    }
    *max_abs = mx;
    *mean_abs = sum / (double)count;
}

static double fit_all(const vebs_retarget *rt, const double *frames, uint32_t count, uint32_t nv, double *w, uint32_t n)
{
    double t0 = now();
    check(vebs_retarget_fit(rt, count, frames, nv, (uint64_t)nv * 24, 24, VEBS_TYPE_FLOAT64, NULL, w,
                            (uint64_t)count * n),
          "vebs_retarget_fit");
    return now() - t0;
}

/* The sweep that chose the defaults: noise-free max error and noisy mean error per (lambda, mu). */
static void sweep(vebs_retarget *rt, const double *frames, const double *noisy, const double *truth, double *w,
                  uint32_t n, uint32_t nv)
{
    static const double lambdas[] = {0, 1e-7, 1e-6, 1e-5, 1e-4, 1e-2, 1};
    static const double mus[] = {0, 1e-6, 1e-5, 1e-4, 1e-2, 1};
    double mx, mean;
    printf("\nsweep: noise-free max error / noisy mean error\n  lambda \\ mu");
    for (size_t j = 0; j < sizeof mus / sizeof mus[0]; j++)
        printf(" %19g", mus[j]);
    printf("\n");
    for (size_t i = 0; i < sizeof lambdas / sizeof lambdas[0]; i++) {
        printf("  %-11g", lambdas[i]);
        for (size_t j = 0; j < sizeof mus / sizeof mus[0]; j++) {
            check(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, lambdas[i]), "lambda");
            check(vebs_retarget_set_f64(rt, VEBS_RETARGET_MU, mus[j]), "mu");
            fit_all(rt, frames, FRAMES, nv, w, n);
            errors(w, truth, (size_t)FRAMES * n, &mx, &mean);
            double clean = mx;
            fit_all(rt, noisy, FRAMES, nv, w, n);
            errors(w, truth, (size_t)FRAMES * n, &mx, &mean);
            printf("  %8.1e / %8.5f", clean, mean);
        }
        printf("\n");
    }
}

/* New skin / mouth-socket pairs of a pose (tests/ict_skin_socket.h), failing the benchmark on error. */
static uint64_t new_skin_socket_pairs(ict_skin_socket *s, const double *positions)
{
    uint64_t count = 0;
    check(ict_new_skin_socket_pairs(s, positions, &count), "intersection count");
    return count;
}

/* Per-frame penetration of one replay: frames whose target has new skin / mouth-socket pairs while
 * the source frame has none, frames whose target has more than the source frame, and the extra pairs
 * summed over frames. */
typedef struct {
    uint32_t frames_source_clean, frames_more;
    uint64_t extra_pairs;
    uint32_t worst_frame;
    uint64_t worst_extra;
} replay_count;

static void count_replay(replay_count *r, uint32_t f, uint64_t source, uint64_t target)
{
    r->frames_source_clean += source == 0 && target > 0;
    if (target > source) {
        r->frames_more++;
        r->extra_pairs += target - source;
        if (target - source > r->worst_extra)
            r->worst_extra = target - source, r->worst_frame = f;
    }
}

/* The replay onto thin_cheek_a: the target's blendshapes by plain transfer and with virtual edges
 * (the library's defaults: tau_d estimated, CLOSING_RELATIVE, alpha 1), each template shape checked
 * alone, then every frame of the fitted performances synthesised on both and checked. */
static void thin_cheek(vebs_context *ctx, const char *ict, const vebs_mesh *a0, vebs_mesh **a, char **names,
                       uint32_t n, uint32_t nv, const double *perf_w[2], const double *perf_frames[2],
                       const char *perf_names[2], uint32_t frames)
{
    char *path = join(ict, "targets/thin_cheek_a.obj");
    vebs_mesh *b0 = NULL;
    check(vebs_obj_read(ctx, path, &b0), path);
    free(path);
    double t0 = now();
    vebs_vedges *ve = NULL;
    double tau_d = 0;
    check(vebs_vedges_create(ctx, b0, &ve), "vedges");
    check(vebs_vedges_estimate_tau_d_auto(b0, &tau_d), "tau_d");
    check(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d), "tau_d");
    check(vebs_vedges_detect(ve), "detect");
    int64_t edges = 0;
    vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edges);
    vebs_corr *corr = NULL;
    vebs_solver *solver[2] = {NULL, NULL}; /* plain, with virtual edges */
    check(vebs_corr_identity(ctx, a0, b0, &corr), "correspondence");
    for (int k = 0; k < 2; k++) {
        check(vebs_solver_create(ctx, a0, b0, corr, &solver[k]), "solver");
        if (k == 1)
            check(vebs_solver_set_vedges(solver[k], ve), "set vedges");
        check(vebs_solver_assemble(solver[k]), "assemble");
    }
    size_t shape_doubles = 3 * (size_t)nv;
    double *source = malloc(n * shape_doubles * sizeof *source);
    double *target[2] = {malloc(n * shape_doubles * sizeof(double)), malloc(n * shape_doubles * sizeof(double))};
    for (uint32_t i = 0; i < n; i++)
        check(vebs_mesh_copy_positions(a[i], source + i * shape_doubles, nv, 24, VEBS_TYPE_FLOAT64), "copy");
    for (int k = 0; k < 2; k++)
        check(vebs_solver_solve_batch(solver[k], n, source, nv, shape_doubles * 8, 24, VEBS_TYPE_FLOAT64, NULL,
                                      target[k], nv, shape_doubles * 8, 24, VEBS_TYPE_FLOAT64),
              "solve_batch");
    printf("\nreplay onto thin_cheek_a: %lld virtual edges (tau_d %.3g cm), plain and VE blendshapes of %u shapes "
           "in %.1f s\n", (long long)edges, tau_d, n, now() - t0);

    ict_skin_socket src, tgt;
    check(ict_skin_socket_init(&src, ctx, a0, nv), "skin / mouth-socket intersector");
    check(ict_skin_socket_init(&tgt, ctx, b0, nv), "skin / mouth-socket intersector");
    /* Single shapes: how many shapes have more new pairs than their template shape. */
    uint32_t unsafe[2] = {0, 0};
    for (uint32_t i = 0; i < n; i++) {
        uint64_t s0 = new_skin_socket_pairs(&src, source + i * shape_doubles);
        for (int k = 0; k < 2; k++) {
            uint64_t c = new_skin_socket_pairs(&tgt, target[k] + i * shape_doubles);
            if (c > s0) {
                unsafe[k]++;
                if (k == 1)
                    printf("  VE shape %s: %llu new pairs, template %llu\n", names[i], (unsigned long long)c,
                           (unsigned long long)s0);
            }
        }
    }
    printf("  single shapes with more new skin / mouth-socket pairs than the template's: plain %u, VE %u (of %u)\n",
           unsafe[0], unsafe[1], n);

    vebs_mesh **shapes[2] = {malloc(n * sizeof(vebs_mesh *)), malloc(n * sizeof(vebs_mesh *))};
    for (int k = 0; k < 2; k++)
        for (uint32_t i = 0; i < n; i++)
            check(vebs_mesh_with_positions(b0, target[k] + i * shape_doubles, nv, 24, VEBS_TYPE_FLOAT64, &shapes[k][i]),
                  "shape mesh");
    double *frame = malloc(shape_doubles * sizeof *frame);
    printf("  frames of the fitted performances (%u each) replayed with each set of blendshapes:\n", frames);
    printf("  %-31s %-6s %18s %18s %16s\n", "performance", "", "new pairs where", "more new pairs", "extra pairs");
    printf("  %-31s %-6s %18s %18s %16s\n", "", "", "the source has 0", "than the source", "(sum, frames)");
    for (int p = 0; p < 2; p++) {
        replay_count rc[2];
        memset(rc, 0, sizeof rc);
        uint32_t source_frames = 0;
        t0 = now();
        for (uint32_t f = 0; f < frames; f++) {
            uint64_t s0 = new_skin_socket_pairs(&src, perf_frames[p] + f * shape_doubles);
            source_frames += s0 > 0;
            for (int k = 0; k < 2; k++) {
                check(vebs_blend_shapes(b0, (const vebs_mesh *const *)shapes[k], n, perf_w[p] + (size_t)f * n, n, frame,
                                        nv, 24, VEBS_TYPE_FLOAT64),
                      "blend");
                uint64_t c = new_skin_socket_pairs(&tgt, frame);
                count_replay(&rc[k], f, s0, c);
                if (k == 1 && s0 == 0 && c > 0) {
                    /* a combination that penetrates although the source frame does not: name it */
                    printf("    VE frame %u of '%s': %llu new pairs, source 0; weights", f, perf_names[p],
                           (unsigned long long)c);
                    for (uint32_t i = 0; i < n; i++)
                        if (perf_w[p][(size_t)f * n + i] > 0.05)
                            printf(" %s %.2f", names[i], perf_w[p][(size_t)f * n + i]);
                    printf("\n");
                }
            }
        }
        for (int k = 0; k < 2; k++)
            printf("  %-31s %-6s %18u %18u %16llu\n", k ? "" : perf_names[p], k ? "VE" : "plain",
                   rc[k].frames_source_clean, rc[k].frames_more, (unsigned long long)rc[k].extra_pairs);
        printf("  %-31s (%u source frames have new pairs of their own; worst VE frame %u: %llu extra; %.1f s)\n", "",
               source_frames, rc[1].worst_frame, (unsigned long long)rc[1].worst_extra, now() - t0);
    }
    for (int k = 0; k < 2; k++) {
        for (uint32_t i = 0; i < n; i++)
            vebs_mesh_destroy(shapes[k][i]);
        free(shapes[k]);
        free(target[k]);
        vebs_solver_destroy(solver[k]);
    }
    free(frame);
    free(source);
    ict_skin_socket_free(&src);
    ict_skin_socket_free(&tgt);
    vebs_corr_destroy(corr);
    vebs_vedges_destroy(ve);
    vebs_mesh_destroy(b0);
}

/* The two performances replayed onto thin_cheek_a: the random one (its frames in `frames`, refitted
 * into `w`) and a mouth-heavy one made here. */
static void replay(vebs_context *ctx, const char *ict, const vebs_mesh *a0, vebs_mesh **a, char **names, uint32_t n,
                   uint32_t nv, const vebs_retarget *rt, const double *frames, double *w)
{
    /* A second, mouth-heavy performance: the 50 bumps fall on jaw, mouth and cheek shapes only, so
     * combinations of the shapes that move the lips and cheeks against the mouth socket are common. */
    double *mouth_truth = malloc((size_t)FRAMES * n * sizeof *mouth_truth);
    double *mouth_w = malloc((size_t)FRAMES * n * sizeof *mouth_w);
    double *mouth_frames = malloc((size_t)FRAMES * 3 * nv * sizeof *mouth_frames);
    uint32_t mouth_count = 0, mouth_index[64];
    for (uint32_t i = 0; i < n && mouth_count < 64; i++)
        if (strncmp(names[i], "jaw", 3) == 0 || strncmp(names[i], "mouth", 5) == 0 || strncmp(names[i], "cheek", 5) == 0)
            mouth_index[mouth_count++] = i;
    double *sub = malloc((size_t)FRAMES * mouth_count * sizeof *sub);
    perf_weights(99, FRAMES, mouth_count, 50, sub);
    memset(mouth_truth, 0, (size_t)FRAMES * n * sizeof *mouth_truth);
    for (uint32_t f = 0; f < FRAMES; f++)
        for (uint32_t k = 0; k < mouth_count; k++)
            mouth_truth[(size_t)f * n + mouth_index[k]] = sub[(size_t)f * mouth_count + k];
    free(sub);
    render(a0, a, n, mouth_truth, FRAMES, nv, mouth_frames);
    fit_all(rt, mouth_frames, FRAMES, nv, mouth_w, n);
    fit_all(rt, frames, FRAMES, nv, w, n); /* the first performance again, with the defaults */
    const double *perf_w[2] = {w, mouth_w};
    const double *perf_frames[2] = {frames, mouth_frames};
    const char *perf_names[2] = {"random (57 shapes, ~4 active)", "mouth-heavy (jaw/mouth/cheek)"};
    thin_cheek(ctx, ict, a0, a, names, n, nv, perf_w, perf_frames, perf_names, FRAMES);
    free(mouth_truth), free(mouth_w), free(mouth_frames);
}

int main(int argc, char **argv)
{
    const char *ict = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    if (ict == NULL || ict[0] == '\0') {
        fprintf(stderr, "usage: bench_retarget ICT_DIR [speed] (or set VEBS_ICT_DIR)\n");
        return 2;
    }
    vebs_context *ctx = NULL;
    check(vebs_context_create(&ctx), "context");
    check(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, 0), "threads");

    char *model = join(ict, "FaceXModel");
    uint32_t n = 0;
    char **names = ict_expressions_list(model, &n);
    if (names == NULL) {
        fprintf(stderr, "bench_retarget: cannot open %s\n", model);
        exit(1);
    }
    vebs_mesh *a0 = load_obj(ctx, model, "generic_neutral_mesh.obj");
    vebs_mesh **a = malloc(n * sizeof *a);
    for (uint32_t i = 0; i < n; i++) {
        char file[260];
        snprintf(file, sizeof file, "%s.obj", names[i]);
        a[i] = load_obj(ctx, model, file);
    }
    int64_t nv64 = 0;
    vebs_mesh_get_i64(a0, VEBS_MESH_VERTEX_COUNT, &nv64);
    uint32_t nv = (uint32_t)nv64;
    printf("template: %u vertices, %u shapes; context threads: all cores\n", nv, n);

    double t0 = now();
    vebs_retarget *rt = NULL;
    check(vebs_retarget_create(ctx, a0, (const vebs_mesh *const *)a, n, &rt), "vebs_retarget_create");
    double t_create = now() - t0;
    printf("build (offsets + Gram matrix, dsyrk): %.1f ms\n", 1e3 * t_create);
    {
        double lo = INFINITY, hi = 0;
        for (uint32_t i = 0; i < n; i++) {
            double g = rt->gram[(size_t)i * n + i];
            lo = g < lo ? g : lo, hi = g > hi ? g : hi;
        }
        printf("Gram diagonal |A_i - A0|^2: %.4g .. %.4g cm^2\n", lo, hi);
    }

    /* The synthetic performance. */
    double *truth = malloc((size_t)FRAMES * n * sizeof *truth);
    double *w = malloc((size_t)FRAMES * n * sizeof *w);
    double *frames = malloc((size_t)FRAMES * 3 * nv * sizeof *frames);
    double *noisy = malloc((size_t)FRAMES * 3 * nv * sizeof *noisy);
    if (!truth || !w || !frames || !noisy)
        return 1;
    perf_weights(2024, FRAMES, n, FRAMES / 12, truth);
    size_t active = 0;
    for (size_t k = 0; k < (size_t)FRAMES * n; k++)
        active += truth[k] > 0;
    t0 = now();
    render(a0, a, n, truth, FRAMES, nv, frames);
    printf("performance: %d frames, %.1f shapes active per frame on average; rendered in %.0f ms\n", FRAMES,
           (double)active / FRAMES, 1e3 * (now() - t0));
    memcpy(noisy, frames, (size_t)FRAMES * 3 * nv * sizeof *noisy);
    perf_add_noise(77, NOISE_CM, noisy, (size_t)FRAMES * 3 * nv);

    double lambda = 0, mu = 0, mx, mean;
    vebs_retarget_get_f64(rt, VEBS_RETARGET_LAMBDA, &lambda);
    vebs_retarget_get_f64(rt, VEBS_RETARGET_MU, &mu);
    fit_all(rt, frames, FRAMES, nv, w, n);
    errors(w, truth, (size_t)FRAMES * n, &mx, &mean);
    printf("\naccuracy with the defaults (lambda %g, mu %g):\n", lambda, mu);
    printf("  noise-free:             max |w - w_true| %.3g, mean %.3g   (goal: max <= 1e-6)\n", mx, mean);
    fit_all(rt, noisy, FRAMES, nv, w, n);
    double noisy_max;
    errors(w, truth, (size_t)FRAMES * n, &noisy_max, &mean);
    printf("  noise %.2f cm per coord: mean |w - w_true| %.4f, max %.3f   (goal: mean <= 0.02)\n", NOISE_CM, mean,
           noisy_max);

    int speed_only = argc > 2 && strcmp(argv[2], "speed") == 0;
    if (!speed_only)
        sweep(rt, frames, noisy, truth, w, n, nv);
    check(vebs_retarget_set_f64(rt, VEBS_RETARGET_LAMBDA, lambda), "lambda");
    check(vebs_retarget_set_f64(rt, VEBS_RETARGET_MU, mu), "mu");

    /* Speed: the whole fit, then its parts timed through the internal calls it is made of. */
    const int repeats = 5;
    double best = INFINITY, best_cpu = INFINITY, load[3] = {0, 0, 0};
    getloadavg(load, 3);
    for (int r = 0; r < repeats; r++) {
        double c0 = cpu_now();
        double t = fit_all(rt, noisy, FRAMES, nv, w, n);
        double c = cpu_now() - c0;
        best = t < best ? t : best;
        best_cpu = c < best_cpu ? c : best_cpu;
    }
    uint32_t block = vebs__retarget_block_frames(rt);
    size_t rows = 3 * (size_t)nv;
    double *residuals = malloc(rows * block * sizeof *residuals);
    double *products = malloc((size_t)n * FRAMES * sizeof *products);
    void *work = malloc(vebs__retarget_work_size(rt));
    double t_products = INFINITY, t_solve = INFINITY;
    uint64_t steps = 0;
    for (int r = 0; r < repeats; r++) {
        double tp = 0;
        for (uint32_t first = 0; first < FRAMES; first += block) {
            uint32_t count = FRAMES - first < block ? FRAMES - first : block;
            t0 = now();
            check(vebs__retarget_products(rt, count, noisy + first * rows, rows * 8, 24, VEBS_TYPE_FLOAT64, first,
                                          residuals, products + (size_t)first * n),
                  "products");
            tp += now() - t0;
        }
        t_products = tp < t_products ? tp : t_products;
        steps = 0;
        t0 = now();
        check(vebs__retarget_solve(rt, FRAMES, products, NULL, w, work, 0, &steps), "solve");
        double ts = now() - t0;
        t_solve = ts < t_solve ? ts : t_solve;
    }
    /* The same frames as float32: converted to residuals F - A0 block by block before the dgemm. */
    float *noisy_f = malloc(rows * FRAMES * sizeof *noisy_f);
    for (size_t k = 0; k < rows * FRAMES; k++)
        noisy_f[k] = (float)noisy[k];
    double t_float = INFINITY;
    for (int r = 0; r < repeats; r++) {
        t0 = now();
        check(vebs_retarget_fit(rt, FRAMES, noisy_f, nv, rows * 4, 12, VEBS_TYPE_FLOAT32, NULL, w,
                                (uint64_t)FRAMES * n),
              "float fit");
        double t = now() - t0;
        t_float = t < t_float ? t : t_float;
    }
    free(noisy_f);
    /* One frame per call: D^T r by dgemv, D streamed once per frame. */
    double t_single = INFINITY;
    for (int r = 0; r < 2; r++) {
        t0 = now();
        for (uint32_t f = 0; f < FRAMES; f++)
            check(vebs_retarget_fit(rt, 1, noisy + f * rows, nv, 0, 24, VEBS_TYPE_FLOAT64,
                                    f ? w + (size_t)(f - 1) * n : NULL, w + (size_t)f * n, n),
                  "single-frame fit");
        double t = now() - t0;
        t_single = t < t_single ? t : t_single;
    }
    printf("\nspeed, %d frames of %u vertices x %u shapes, noisy performance (best of %d; load average %.2f on "
           "%ld cores):\n", FRAMES, nv, n, repeats, load[0], sysconf(_SC_NPROCESSORS_ONLN));
    printf("  vebs_retarget_fit, whole sequence, packed doubles: %7.1f ms = %5.0f frames/s  (goal: >= 1000)\n",
           1e3 * best, FRAMES / best);
    printf("    CPU time of all threads: %.1f ms = %.0f frames per CPU second\n", 1e3 * best_cpu,
           FRAMES / best_cpu);
    printf("    D^T F - D^T A0 (dgemm on the host's frames, %u-frame blocks): %6.1f ms %6.1f us/frame (%.1f GFLOP/s)\n",
           block, 1e3 * t_products, 1e6 * t_products / FRAMES, 2.0 * n * rows * FRAMES / t_products * 1e-9);
    printf("    bounded solves (%.1f active-set steps per frame):        %6.1f ms %6.1f us/frame\n",
           (double)steps / FRAMES, 1e3 * t_solve, 1e6 * t_solve / FRAMES);
    printf("  whole sequence, float32 frames (converted to F - A0 per block): %7.1f ms = %5.0f frames/s\n",
           1e3 * t_float, FRAMES / t_float);
    printf("  one frame per call (dgemv, D read once per frame):             %7.1f ms = %5.0f frames/s\n",
           1e3 * t_single, FRAMES / t_single);
    printf("  ratios: one frame per call / whole sequence %.1f; solves / products %.2f; float32 / doubles %.2f\n",
           t_single / best, t_solve / t_products, t_float / best);

    if (!speed_only)
        replay(ctx, ict, a0, a, names, n, nv, rt, frames, w);

    free(residuals);
    free(products);
    free(work);
    free(truth);
    free(w);
    free(frames);
    free(noisy);
    vebs_retarget_destroy(rt);
    for (uint32_t i = 0; i < n; i++)
        vebs_mesh_destroy(a[i]);
    free(a);
    ict_expressions_free(names, n);
    vebs_mesh_destroy(a0);
    free(model);
    vebs_context_destroy(ctx);
    return 0;
}
