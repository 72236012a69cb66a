/* Example-based facial rigging on the ICT head against the known answer (a person's true blendshapes
 * are B0 + (A_i - A0); 20 examples of 3 to 6 true offsets, noisy initial weights: tests/rig_examples.h),
 * on identity_b, on person_d (a third person of the ICT identity model, rig_examples_person with seed
 * 19) and on thin_cheek_a:
 * - identity_b and person_d: RMS vertex error of plain transfer, virtual-edge transfer and the rig,
 *   over the shapes some example uses and the others, and the fitted weights' errors. The rig without
 *   virtual edges: the true weights held (with the default beta schedule and with beta ending at the
 *   issue's 0.1), the defaults (10 and 20 rounds), the vertex norm in the weight step, beta ending at
 *   0.1; with virtual edges, the defaults (the template's edge targets), 10 and 20 rounds, and the
 *   examples' edge targets;
 * - the time of 20 rounds for 57 shapes and 20 examples with virtual edges, per round too (the machine
 *   is shared, so per-round times show the spread), also as a ratio to one batch transfer of the 57
 *   shapes; once as configured and once with OpenBLAS's own threads off;
 * - thin_cheek_a: skin against mouth-socket pairs the template shape lacks, for the true offset poses,
 *   both transfers and the rig with virtual edges.
 * BENCH_RIG_QUICK=1: only the directions of issue 19 (the virtual edges' targets and the weight fit,
 * DIRECTIONS, and the anchored fit without virtual edges) on the three targets, with the penetration
 * counts on thin_cheek_a; BENCH_RIG_QUICK=2: only the time of 20 rounds with the template's and the
 * examples' targets on identity_b, alternately, medians of 3.
 * Virtual edges are vebs rig's defaults: the automatic tau_d, every detected edge.
 * Usage: bench_rig [ICT_DIR]  (or VEBS_ICT_DIR). Environment: BENCH_RIG_THREADS (default 0 = all);
 * BENCH_RIG_TARGETS, a subset of "bdt" (identity_b, person_d, thin_cheek_a; default all);
 * BENCH_RIG_ROWS, with BENCH_RIG_QUICK=1 the digits of the DIRECTIONS to run (default all);
 * BENCH_RIG_ROUNDS, _BETA_START, _BETA_END, _ETA_START, _ETA_END: that rig setting for every row (the
 * schedules' directions of issue 19); BENCH_RIG_DIAG: after each row, every weight more than 0.05 off
 * the truth with its shape's scale sigma against the truth (B_i - B0 ~ sigma (A_i - A0), least squares
 * over the vertices), w sigma (the weight a shape of the truth's scale would have: near the truth, a
 * scale/weight trade; far from it, a confusion between shapes), how many examples use the shape, and
 * the scale of its plain and its virtual-edge transfer. */
#include "ict_expressions.h"
#include "ict_skin_socket.h"
#include "rig_examples.h"
#include "bench_common.h"
#include "vebs/vebs.h"

#include <cblas.h> /* openblas_set_num_threads: the second timing without OpenBLAS's own threads */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define EXAMPLES 20
#define SEED 20100725u
#define MAX_ROUNDS 64
#define IDENTITIES 20
#define PERSON_SEED 19u

/* Per-round times from the progress hook: VEBS_STAGE_RIG reports after the transfer and each round. */
typedef struct {
    double marks[MAX_ROUNDS + 2];
    int count;
} timeline;

static int32_t on_progress(void *user, int32_t stage, double fraction)
{
    timeline *t = user;
    (void)fraction;
    if (stage == VEBS_STAGE_RIG && t->count < MAX_ROUNDS + 2)
        t->marks[t->count++] = now();
    return 0;
}

/* Skin / mouth-socket pairs of full-head poses, relative to a reference pose (the template shape). */
static const double *gather(ict_skin_socket *s, const double *p)
{
    for (uint32_t k = 0; k < s->count; k++)
        memcpy(s->gathered + 3 * (size_t)k, p + 3 * (size_t)s->old_index[k], 3 * sizeof(double));
    return s->gathered;
}

static void skin_socket_reference(ict_skin_socket *s, const double *p)
{
    check(vebs_intersector_set_reference(s->isect, gather(s, p), s->count, 24, VEBS_TYPE_FLOAT64), "reference");
}

/* All skin-socket pairs of a pose. */
static uint64_t skin_socket_all(ict_skin_socket *s, const double *p)
{
    uint64_t c = 0;
    check(vebs_intersector_update(s->isect, gather(s, p), s->count, 24, VEBS_TYPE_FLOAT64), "intersector update");
    check(vebs_intersector_count(s->isect, 0, 2, 0, &c), "count");
    return c;
}

/* The skin-socket pairs of a pose that the reference lacks. */
static uint64_t skin_socket_new(ict_skin_socket *s, const double *p)
{
    uint64_t c = 0;
    check(ict_new_skin_socket_pairs(s, p, &c), "intersector update");
    return c;
}

static double rms_distance(const double *a, const double *b, uint32_t nv)
{
    double sum = 0;
    for (size_t k = 0; k < 3 * (size_t)nv; k++)
        sum += (a[k] - b[k]) * (a[k] - b[k]);
    return sqrt(sum / nv);
}

typedef struct {
    double used, unused, unused_worst_ratio; /* mean per-shape RMS error over used / unused shapes */
} shape_errors;

/* Mean over the used and unused shapes of the per-shape RMS vertex error against B0 + (A_i - A0). */
static shape_errors errors_against_truth(double *const *result, const double *b0, const double *a0, double **a,
                                         uint32_t n, uint32_t nv, const uint8_t *used, const double *reference_rms,
                                         double *rms_out)
{
    shape_errors e = {0, 0, 0};
    uint32_t nu = 0;
    double *truth = xmalloc(3 * (size_t)nv * sizeof *truth);
    for (uint32_t i = 0; i < n; i++) {
        for (size_t k = 0; k < 3 * (size_t)nv; k++)
            truth[k] = b0[k] + a[i][k] - a0[k];
        double r = rms_distance(result[i], truth, nv);
        if (rms_out)
            rms_out[i] = r;
        if (used[i])
            e.used += r, nu++;
        else {
            e.unused += r;
            if (reference_rms && r / reference_rms[i] > e.unused_worst_ratio)
                e.unused_worst_ratio = r / reference_rms[i];
        }
    }
    free(truth);
    e.used /= nu ? nu : 1;
    e.unused /= n - nu ? n - nu : 1;
    return e;
}

/* The transfer of all shapes in one batch; returns its seconds. */
static double transfer_all(vebs_solver *solver, double *a_packed, uint32_t n, uint32_t nv, double **out, double *packed)
{
    double t0 = now();
    check(vebs_solver_solve_batch(solver, n, a_packed, nv, 24 * (uint64_t)nv, 24, VEBS_TYPE_FLOAT64, NULL, packed, nv,
                                  24 * (uint64_t)nv, 24, VEBS_TYPE_FLOAT64),
          "transfer");
    double seconds = now() - t0;
    for (uint32_t i = 0; i < n; i++)
        memcpy(out[i], packed + 3 * (size_t)nv * i, 3 * (size_t)nv * sizeof(double));
    return seconds;
}

typedef struct {
    vebs_context *ctx;
    timeline *tl;
    vebs_mesh **am, **examples;
    double *b0, *a0, **a, *truth_w, *initial_w;
    uint8_t *used;
    uint32_t n, nv;
    double *plain_rms, *ve_rms; /* per shape: the transfers' errors (for the unused shapes' ratio) */
    double plain_used;
    int quiet; /* no per-round times; the largest weight error named */
    char **names;
    double **plain_out, **ve_out; /* the transfers (the diagnostics' scales) */
} context;

static void weight_errors(const context *c, const double *w, double *max_error, double *mean_error)
{
    *max_error = *mean_error = 0;
    for (size_t k = 0; k < (size_t)EXAMPLES * c->n; k++) {
        double d = fabs(w[k] - c->truth_w[k]);
        *max_error = d > *max_error ? d : *max_error;
        *mean_error += d / ((double)EXAMPLES * c->n);
    }
}

/* A rig run's settings: 0 keeps the library's default. `held` starts from the true weights and holds
 * them (eta at its bound). */
typedef struct {
    int32_t rounds, held, norm;
    double beta_end;
    int32_t ve_targets, ve_mode; /* VEBS_RIG_VE_TARGETS; the solver's VEBS_SOLVER_VE_MODE during the run */
    int32_t weight_fit;          /* VEBS_RIG_WEIGHT_FIT */
    int32_t plain;               /* the solver without virtual edges (a direction's row for comparison) */
    double ve_floor, eta_end;
} rig_settings;

/* One rig run: its row of the accuracy table, and its times. Leaves the refined shapes in `out`. */
static double rig_row(context *c, const char *label, vebs_solver *solver, const double *transfer_rms,
                    rig_settings settings, double batch_seconds, double **out)
{
    int32_t rounds = settings.rounds, held = settings.held;
    vebs_rig *rig = NULL;
    check(vebs_rig_create(c->ctx, solver, (const vebs_mesh *const *)c->am, c->n, (const vebs_mesh *const *)c->examples,
                          EXAMPLES, held ? c->truth_w : c->initial_w, (uint64_t)EXAMPLES * c->n, &rig),
          "rig");
    check(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, rounds), "rounds");
    if (held) {
        check(vebs_rig_set_f64(rig, VEBS_RIG_ETA_START, 1e12), "held weights");
        check(vebs_rig_set_f64(rig, VEBS_RIG_ETA_END, 1e12), "held weights");
    }
    if (settings.beta_end > 0)
        check(vebs_rig_set_f64(rig, VEBS_RIG_BETA_END, settings.beta_end), "beta_end");
    if (settings.norm)
        check(vebs_rig_set_i32(rig, VEBS_RIG_WEIGHT_NORM, settings.norm), "weight norm");
    if (settings.ve_targets)
        check(vebs_rig_set_i32(rig, VEBS_RIG_VE_TARGETS, settings.ve_targets), "VE targets");
    if (settings.weight_fit)
        check(vebs_rig_set_i32(rig, VEBS_RIG_WEIGHT_FIT, settings.weight_fit), "weight fit");
    if (settings.ve_floor > 0)
        check(vebs_rig_set_f64(rig, VEBS_RIG_VE_FLOOR, settings.ve_floor), "VE floor");
    if (settings.eta_end > 0)
        check(vebs_rig_set_f64(rig, VEBS_RIG_ETA_END, settings.eta_end), "eta_end");
    if (getenv("BENCH_RIG_ETA_END"))
        check(vebs_rig_set_f64(rig, VEBS_RIG_ETA_END, atof(getenv("BENCH_RIG_ETA_END"))), "eta_end");
    if (getenv("BENCH_RIG_ETA_START"))
        check(vebs_rig_set_f64(rig, VEBS_RIG_ETA_START, atof(getenv("BENCH_RIG_ETA_START"))), "eta_start");
    if (getenv("BENCH_RIG_BETA_START"))
        check(vebs_rig_set_f64(rig, VEBS_RIG_BETA_START, atof(getenv("BENCH_RIG_BETA_START"))), "beta_start");
    if (getenv("BENCH_RIG_ROUNDS"))
        check(vebs_rig_set_i32(rig, VEBS_RIG_ROUNDS, rounds = atoi(getenv("BENCH_RIG_ROUNDS"))), "rounds");
    if (getenv("BENCH_RIG_BETA_END"))
        check(vebs_rig_set_f64(rig, VEBS_RIG_BETA_END, atof(getenv("BENCH_RIG_BETA_END"))), "beta_end");
    int32_t mode = 0;
    check(vebs_solver_get_i32(solver, VEBS_SOLVER_VE_MODE, &mode), "mode");
    if (settings.ve_mode)
        check(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, settings.ve_mode), "mode");
    c->tl->count = 0;
    double t0 = now();
    check(vebs_rig_run(rig), "rig run");
    double seconds = now() - t0;
    check(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, mode), "mode");
    double *w = xmalloc((size_t)EXAMPLES * c->n * sizeof *w), residual = 0, wmax, wmean;
    for (uint32_t i = 0; i < c->n; i++)
        check(vebs_rig_copy_shape(rig, i, out[i], c->nv, 24, VEBS_TYPE_FLOAT64), "copy shape");
    check(vebs_rig_copy_weights(rig, w, (uint64_t)EXAMPLES * c->n), "copy weights");
    vebs_rig_get_f64(rig, VEBS_RIG_RESIDUAL_RMS, &residual);
    shape_errors e = errors_against_truth(out, c->b0, c->a0, c->a, c->n, c->nv, c->used, transfer_rms, NULL);
    weight_errors(c, w, &wmax, &wmean);
    printf("%-30s %9.5f %9.5f %9.3f %9.3f %9.4f %9.4f %9.5f\n", label, e.used, e.unused, e.used / c->plain_used,
           e.unused_worst_ratio, wmax, wmean, residual);
    if (getenv("BENCH_RIG_DIAG")) {
        /* Each shape's scale sigma_i against the truth (B_i - B0 ~ sigma_i (A_i - A0)) and the weights
         * off by more than 0.05, with w sigma_i (the weight a shape of the truth's scale would have). */
        double *sigma = xmalloc(3 * c->n * sizeof *sigma);
        for (uint32_t i = 0; i < c->n; i++)
            for (int q = 0; q < 3; q++) {
                const double *x = q == 0 ? out[i] : q == 1 ? c->plain_out[i] : c->ve_out[i];
                double along = 0, length = 0;
                for (size_t k = 0; k < 3 * (size_t)c->nv; k++) {
                    double t = c->a[i][k] - c->a0[k], o = x[k] - c->b0[k];
                    along += o * t, length += t * t;
                }
                sigma[q * c->n + i] = length > 0 ? along / length : 1;
            }
        for (size_t k = 0; k < (size_t)EXAMPLES * c->n; k++)
            if (fabs(w[k] - c->truth_w[k]) > 0.05) {
                uint32_t i = (uint32_t)(k % c->n), used_by = 0;
                for (uint32_t j = 0; j < EXAMPLES; j++)
                    used_by += c->truth_w[(size_t)j * c->n + i] != 0;
                printf("  off: example %2zu %-18s true %.3f guess %.3f fitted %.3f sigma %.3f w*sigma %.3f (used by %u; "
                       "transfers' sigma plain %.3f VE %.3f)\n",
                       k / c->n, c->names[i], c->truth_w[k], c->initial_w[k], w[k], sigma[i], w[k] * sigma[i], used_by,
                       sigma[c->n + i], sigma[2 * c->n + i]);
            }
        free(sigma);
    }
    if (c->quiet) {
        size_t worst = 0;
        for (size_t k = 0; k < (size_t)EXAMPLES * c->n; k++)
            if (fabs(w[k] - c->truth_w[k]) > fabs(w[worst] - c->truth_w[worst]))
                worst = k;
        printf("  largest weight error: example %zu, shape %s: true %.3f, guess %.3f, fitted %.3f; %d rounds %.2f s "
               "(load average %.2f)\n", worst / c->n, c->names[worst % c->n], c->truth_w[worst], c->initial_w[worst],
               w[worst], rounds, seconds, load_average());
    }
    if (!held && rounds >= 10 && !c->quiet) {
        double transfer = c->tl->count > 1 ? c->tl->marks[1] - c->tl->marks[0] : 0;
        printf("  %d rounds, %u shapes, %d examples: %.2f s in all (start transfer %.2f s); per round (s):", rounds,
               c->n, EXAMPLES, seconds, transfer);
        double fastest = 1e300;
        for (int k = 2; k < c->tl->count; k++) {
            double r = c->tl->marks[k] - c->tl->marks[k - 1];
            fastest = r < fastest ? r : fastest;
            printf(" %.2f", r);
        }
        printf("\n  mean round %.2f s, fastest %.2f s = %.1f batch transfers of the %u shapes (%.3f s each)\n",
               (seconds - transfer) / rounds, fastest, fastest / batch_seconds, c->n, batch_seconds);
    }
    free(w);
    vebs_rig_destroy(rig);
    return seconds;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Time of 20 rounds with virtual edges, the template's targets (the method before issue 19) and the
 * examples' (the default), alternately, REPEATS times each: medians and their ratio. */
#define REPEATS 3
static void timing_rows(context *c, vebs_solver *constrained, double ve_seconds, double **rig_out)
{
    double seconds[2][REPEATS];
    static const int32_t targets[2] = {VEBS_RIG_VE_TEMPLATE, VEBS_RIG_VE_EXAMPLES};
    static const char *const labels[2] = {"VE, template, 20 rounds", "VE, examples, 20 rounds"};
    for (int k = 0; k < REPEATS; k++)
        for (int t = 0; t < 2; t++)
        {
            seconds[t][k] = rig_row(c, labels[t], constrained, c->ve_rms,
                                    (rig_settings){.rounds = 20, .ve_targets = targets[t]}, ve_seconds, rig_out);
            printf("  %.2f s (load average %.2f)\n", seconds[t][k], load_average());
        }
    for (int t = 0; t < 2; t++) {
        printf("%s: %.2f", labels[t], seconds[t][0]);
        for (int k = 1; k < REPEATS; k++)
            printf(", %.2f", seconds[t][k]);
        qsort(seconds[t], REPEATS, sizeof(double), compare_doubles);
        printf(" s; median %.2f s\n", seconds[t][REPEATS / 2]);
    }
    printf("examples' targets / template's: %.3f (medians, same run; load average %.2f)\n",
           seconds[1][REPEATS / 2] / seconds[0][REPEATS / 2], load_average());
}

/* Skin / mouth-socket pairs of the refined shapes: in all over the shapes whose template shape has
 * none, the pairs they lack (*fresh), and every pair of mouthClose (*mouth_close, whose template has
 * 251). */
static void penetration_summary(ict_skin_socket *ss, const context *c, char **names, double *const *rig_out,
                                uint64_t *fresh, uint64_t *mouth_close)
{
    *fresh = *mouth_close = 0;
    for (uint32_t i = 0; i < c->n; i++) {
        uint64_t template_pairs = skin_socket_all(ss, c->a[i]);
        skin_socket_reference(ss, c->a[i]);
        uint64_t k = skin_socket_new(ss, rig_out[i]);
        if (template_pairs == 0)
            *fresh += k;
        if (strcmp(names[i], "mouthClose") == 0)
            *mouth_close = skin_socket_all(ss, rig_out[i]);
    }
}

/* The directions of issue 19 (BENCH_RIG_QUICK=1): with virtual edges on, their targets from the
 * template (the method before) or from the examples (the default), each with the free and the
 * anchored weight fit (the default); and the anchored fit without virtual edges. */
typedef struct {
    const char *label;
    rig_settings settings;
} direction;

static const direction DIRECTIONS[] = {
    {"VE, template, free fit (old)", {.rounds = 10, .ve_targets = VEBS_RIG_VE_TEMPLATE, .weight_fit = VEBS_RIG_FIT_FREE}},
    {"VE, template, anchored", {.rounds = 10, .ve_targets = VEBS_RIG_VE_TEMPLATE, .weight_fit = VEBS_RIG_FIT_ANCHORED}},
    {"VE, examples, free fit", {.rounds = 10, .ve_targets = VEBS_RIG_VE_EXAMPLES, .weight_fit = VEBS_RIG_FIT_FREE}},
    {"VE, examples, anchored", {.rounds = 10, .ve_targets = VEBS_RIG_VE_EXAMPLES, .weight_fit = VEBS_RIG_FIT_ANCHORED}},
    {"no VE, anchored", {.rounds = 10, .weight_fit = VEBS_RIG_FIT_ANCHORED, .plain = 1}},
};

static void run_target(vebs_context *ctx, timeline *tl, vebs_mesh *b0m, const char *target_file, vebs_mesh *a0m,
                       vebs_mesh **am, char **names, uint32_t n, uint32_t nv, int penetration, int quick)
{
    context c = {ctx, tl, am, NULL, copy_positions(b0m, NULL), copy_positions(a0m, NULL), xmalloc(n * sizeof(double *)), NULL, NULL,
                 calloc(n, 1), n, nv, xmalloc(n * sizeof(double)), xmalloc(n * sizeof(double)), 0, quick, names, NULL, NULL};
    double *a_packed = xmalloc(3 * (size_t)nv * n * sizeof *a_packed), *packed = xmalloc(3 * (size_t)nv * n * sizeof *packed);
    for (uint32_t i = 0; i < n; i++) {
        c.a[i] = copy_positions(am[i], NULL);
        memcpy(a_packed + 3 * (size_t)nv * i, c.a[i], 3 * (size_t)nv * sizeof(double));
    }
    printf("\n== %s: %u template shapes, %d examples ==\n", target_file, n, EXAMPLES);

    /* Examples with a known answer. */
    c.truth_w = xmalloc((size_t)EXAMPLES * n * sizeof *c.truth_w);
    c.initial_w = xmalloc((size_t)EXAMPLES * n * sizeof *c.initial_w);
    rig_examples_weights(SEED, EXAMPLES, n, c.truth_w, c.initial_w);
    c.examples = xmalloc(EXAMPLES * sizeof *c.examples);
    double *pose = xmalloc(3 * (size_t)nv * sizeof *pose);
    for (uint32_t j = 0; j < EXAMPLES; j++) {
        for (uint32_t i = 0; i < n; i++)
            c.used[i] |= c.truth_w[(size_t)j * n + i] != 0;
        rig_examples_pose(c.b0, c.a0, (const double *const *)c.a, n, c.truth_w + (size_t)j * n, nv, pose);
        check(vebs_mesh_with_positions(b0m, pose, nv, 24, VEBS_TYPE_FLOAT64, &c.examples[j]), "example mesh");
    }
    uint32_t used_count = 0;
    for (uint32_t i = 0; i < n; i++)
        used_count += c.used[i];
    printf("shapes used by some example: %u of %u\n", used_count, n);

    /* Solvers: plain and with virtual edges. */
    vebs_corr *corr = NULL;
    vebs_vedges *ve = NULL;
    vebs_solver *plain = NULL, *constrained = NULL;
    double tau_d = 0, t0 = now();
    int64_t edges = 0;
    check(vebs_corr_identity(ctx, a0m, b0m, &corr), "correspondence");
    check(vebs_vedges_create(ctx, b0m, &ve), "vedges");
    check(vebs_vedges_estimate_tau_d_auto(b0m, &tau_d), "tau_d");
    check(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d), "tau_d");
    check(vebs_vedges_detect(ve), "detect");
    vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edges);
    double t1 = now();
    check(vebs_solver_create(ctx, a0m, b0m, corr, &plain), "solver");
    check(vebs_solver_create(ctx, a0m, b0m, corr, &constrained), "solver");
    check(vebs_solver_set_vedges(constrained, ve), "set vedges");
    check(vebs_solver_assemble(plain), "assemble");
    double t2 = now();
    check(vebs_solver_assemble(constrained), "assemble");
    double t3 = now();
    printf("virtual edges: %lld (tau_d %.4g, detection %.2f s); assembly %.2f s plain, %.2f s with edges\n",
           (long long)edges, tau_d, t1 - t0, t2 - t1, t3 - t2);

    double **plain_out = xmalloc(n * sizeof *plain_out), **ve_out = xmalloc(n * sizeof *ve_out);
    double **rig_out = xmalloc(n * sizeof *rig_out);
    for (uint32_t i = 0; i < n; i++) {
        plain_out[i] = xmalloc(3 * (size_t)nv * sizeof(double));
        ve_out[i] = xmalloc(3 * (size_t)nv * sizeof(double));
        rig_out[i] = xmalloc(3 * (size_t)nv * sizeof(double));
    }
    double plain_seconds = transfer_all(plain, a_packed, n, nv, plain_out, packed);
    double ve_seconds = transfer_all(constrained, a_packed, n, nv, ve_out, packed);
    printf("batch transfer of %u shapes: %.3f s plain, %.3f s with edges\n", n, plain_seconds, ve_seconds);
    shape_errors e_plain = errors_against_truth(plain_out, c.b0, c.a0, c.a, n, nv, c.used, NULL, c.plain_rms);
    shape_errors e_ve = errors_against_truth(ve_out, c.b0, c.a0, c.a, n, nv, c.used, NULL, c.ve_rms);
    c.plain_used = e_plain.used;
    c.plain_out = plain_out, c.ve_out = ve_out;

    double wmax, wmean;
    weight_errors(&c, c.initial_w, &wmax, &wmean);
    printf("\nRMS vertex error (cm) against B0 + (A_i - A0), mean over shapes; weights against the truth\n");
    printf("%-30s %9s %9s %9s %9s %9s %9s %9s\n", "method", "used", "unused", "used/pl.", "worst un.", "max|dw|",
           "mean|dw|", "residual");
    printf("%-30s %9.5f %9.5f %9.3f %9s %9.4f %9.4f\n", "plain transfer (init. weights)", e_plain.used, e_plain.unused,
           1.0, "", wmax, wmean);
    printf("%-30s %9.5f %9.5f %9.3f %9.3f\n", "VE transfer", e_ve.used, e_ve.unused, e_ve.used / e_plain.used, 1.0);
    if (quick == 2) {
        if (!penetration)
            timing_rows(&c, constrained, ve_seconds, rig_out);
    } else if (quick) {
        ict_skin_socket ss;
        if (penetration)
            check(ict_skin_socket_init(&ss, ctx, b0m, nv), "skin and mouth socket");
        const char *rows = getenv("BENCH_RIG_ROWS");
        for (size_t d = 0; d < sizeof DIRECTIONS / sizeof DIRECTIONS[0]; d++) {
            if (rows && !strchr(rows, (int)('0' + d)))
                continue;
            int p = DIRECTIONS[d].settings.plain;
            rig_row(&c, DIRECTIONS[d].label, p ? plain : constrained, p ? c.plain_rms : c.ve_rms, DIRECTIONS[d].settings,
                    ve_seconds, rig_out);
            if (penetration) {
                uint64_t fresh = 0, mouth_close = 0;
                penetration_summary(&ss, &c, names, rig_out, &fresh, &mouth_close);
                printf("  skin/socket pairs the template lacks (shapes whose template has none): %llu; mouthClose: %llu\n",
                       (unsigned long long)fresh, (unsigned long long)mouth_close);
            }
        }
        if (penetration)
            ict_skin_socket_free(&ss);
    } else if (!penetration) {
        /* The true weights held: what the blendshape step alone reaches with the default schedule, and
         * with beta ending at the 0.1. */
        rig_row(&c, "no VE, true w held", plain, c.plain_rms, (rig_settings){.rounds = 10, .held = 1}, plain_seconds, rig_out);
        rig_row(&c, "no VE, true w held, b->0.1", plain, c.plain_rms, (rig_settings){.rounds = 10, .held = 1, .beta_end = 0.1}, plain_seconds,
                rig_out);
        rig_row(&c, "no VE, defaults", plain, c.plain_rms, (rig_settings){.rounds = 10}, plain_seconds, rig_out);
        rig_row(&c, "no VE, 20 rounds", plain, c.plain_rms, (rig_settings){.rounds = 20}, plain_seconds, rig_out);
        rig_row(&c, "no VE, vertex norm", plain, c.plain_rms, (rig_settings){.rounds = 10, .norm = VEBS_RIG_NORM_VERTICES},
                plain_seconds, rig_out);
        rig_row(&c, "no VE, vertex norm, b->0.1", plain, c.plain_rms,
                (rig_settings){.rounds = 10, .norm = VEBS_RIG_NORM_VERTICES, .beta_end = 0.1}, plain_seconds, rig_out);
        rig_row(&c, "no VE, b->0.1", plain, c.plain_rms, (rig_settings){.rounds = 10, .beta_end = 0.1}, plain_seconds, rig_out);
        rig_row(&c, "VE, example targets", constrained, c.ve_rms,
                (rig_settings){.rounds = 10, .ve_targets = VEBS_RIG_VE_EXAMPLES}, ve_seconds, rig_out);
        rig_row(&c, "VE, defaults", constrained, c.ve_rms, (rig_settings){.rounds = 10}, ve_seconds, rig_out);
        rig_row(&c, "VE, 20 rounds", constrained, c.ve_rms, (rig_settings){.rounds = 20}, ve_seconds, rig_out);
        /* OpenBLAS's worker threads spin between its multithreaded calls (the solver's), taking a core
         * from the rig's own workers on this 2-core machine: the same run with them off. */
        int blas_threads = openblas_get_num_threads();
        openblas_set_num_threads(1);
        rig_row(&c, "same, OpenBLAS 1 thread", constrained, c.ve_rms, (rig_settings){.rounds = 20}, ve_seconds,
                rig_out);
        openblas_set_num_threads(blas_threads);
        printf("(worst unus.: the largest ratio of an unused shape's error to its transfer's with the same\n"
               " solver, plain or VE; residual: the examples' RMS distance from their fitted blends)\n");
    } else {
        rig_row(&c, "VE, defaults", constrained, c.ve_rms, (rig_settings){.rounds = 10}, ve_seconds, rig_out);
        /* Per shape: the template shape's own skin-socket pairs, and the pairs of the true offset pose,
         * of both transfers and of the rig that the template shape lacks (same topology, so pairs compare
         * by triangle indices); for the rig also all its pairs (a shape whose template has pairs may have
         * as many). */
        ict_skin_socket ss;
        check(ict_skin_socket_init(&ss, ctx, b0m, nv), "skin and mouth socket");
        uint64_t total[5] = {0};
        uint32_t shapes_with[5] = {0};
        printf("\nskin vs mouth-socket pairs the template shape lacks (shapes with any):\n");
        printf("  %-18s %9s %9s %9s %9s %9s %9s\n", "shape", "template", "truth", "plain", "VE", "rig", "rig all");
        for (uint32_t i = 0; i < n; i++) {
            uint64_t k5[5], template_pairs = skin_socket_all(&ss, c.a[i]);
            skin_socket_reference(&ss, c.a[i]);
            for (size_t k = 0; k < 3 * (size_t)nv; k++)
                pose[k] = c.b0[k] + c.a[i][k] - c.a0[k];
            k5[0] = skin_socket_new(&ss, pose);
            k5[1] = skin_socket_new(&ss, plain_out[i]);
            k5[2] = skin_socket_new(&ss, ve_out[i]);
            k5[3] = skin_socket_new(&ss, rig_out[i]);
            k5[4] = skin_socket_all(&ss, rig_out[i]);
            for (int k = 0; k < 5; k++)
                total[k] += k5[k], shapes_with[k] += k5[k] > 0;
            if (template_pairs || k5[0] || k5[1] || k5[2] || k5[3])
                printf("  %-18s %9llu %9llu %9llu %9llu %9llu %9llu\n", names[i], (unsigned long long)template_pairs,
                       (unsigned long long)k5[0], (unsigned long long)k5[1], (unsigned long long)k5[2],
                       (unsigned long long)k5[3], (unsigned long long)k5[4]);
        }
        printf("  %-18s %9s %9llu %9llu %9llu %9llu %9llu   (pairs in all)\n", "total", "", (unsigned long long)total[0],
               (unsigned long long)total[1], (unsigned long long)total[2], (unsigned long long)total[3],
               (unsigned long long)total[4]);
        printf("  %-18s %9s %9u %9u %9u %9u %9u   (shapes with any)\n", "shapes", "", shapes_with[0], shapes_with[1],
               shapes_with[2], shapes_with[3], shapes_with[4]);
        ict_skin_socket_free(&ss);
    }

    for (uint32_t i = 0; i < n; i++)
        free(c.a[i]), free(plain_out[i]), free(ve_out[i]), free(rig_out[i]);
    for (uint32_t j = 0; j < EXAMPLES; j++)
        vebs_mesh_destroy(c.examples[j]);
    free(c.a), free(plain_out), free(ve_out), free(rig_out), free(c.examples), free(pose), free(c.b0), free(c.a0);
    free(c.truth_w), free(c.initial_w), free(c.used), free(c.plain_rms), free(c.ve_rms), free(a_packed), free(packed);
    vebs_solver_destroy(plain);
    vebs_solver_destroy(constrained);
    vebs_vedges_destroy(ve);
    vebs_corr_destroy(corr);
}

int main(int argc, char **argv)
{
    const char *ict = argc > 1 ? argv[1] : getenv("VEBS_ICT_DIR");
    if (ict == NULL || ict[0] == '\0') {
        fprintf(stderr, "usage: bench_rig ICT_DIR (or set VEBS_ICT_DIR)\n");
        return 2;
    }
    const char *threads_text = getenv("BENCH_RIG_THREADS");
    int32_t threads = threads_text ? atoi(threads_text) : 0;
    vebs_context *ctx = NULL;
    timeline tl = {{0}, 0};
    check(vebs_context_create(&ctx), "context");
    check(vebs_context_set_i32(ctx, VEBS_CONTEXT_THREADS, threads), "threads");
    check(vebs_context_set_progress(ctx, on_progress, &tl), "progress");
    int32_t resolved = 0;
    vebs_context_get_i32(ctx, VEBS_CONTEXT_THREADS, &resolved);
    char model[1024];
    snprintf(model, sizeof model, "%s/FaceXModel", ict);
    uint32_t n = 0;
    char **names = ict_expressions_list(model, &n);
    if (names == NULL) {
        fprintf(stderr, "bench_rig: cannot open %s\n", model);
        exit(1);
    }
    vebs_mesh *a0m = load_obj(ctx, model, "generic_neutral_mesh.obj");
    int64_t nv64 = 0;
    vebs_mesh_get_i64(a0m, VEBS_MESH_VERTEX_COUNT, &nv64);
    uint32_t nv = (uint32_t)nv64;
    vebs_mesh **am = xmalloc(n * sizeof *am);
    for (uint32_t i = 0; i < n; i++) {
        char file[512];
        snprintf(file, sizeof file, "%s.obj", names[i]);
        am[i] = load_obj(ctx, model, file);
    }
    printf("bench_rig: ICT head, %u vertices, %u template shapes, threads setting %d\n", nv, n, threads);
    const char *quick_text = getenv("BENCH_RIG_QUICK");
    int quick = quick_text ? atoi(quick_text) : 0;
    char targets[1024];
    snprintf(targets, sizeof targets, "%s/targets", ict);
    vebs_mesh *b0m = load_obj(ctx, targets, "identity_b.obj");
    const char *only = getenv("BENCH_RIG_TARGETS"); /* a subset of "bdt" */
    if (!only || strchr(only, 'b'))
        run_target(ctx, &tl, b0m, "identity_b.obj", a0m, am, names, n, nv, 0, quick);
    vebs_mesh_destroy(b0m);
    if (quick != 2) {
        /* A third person of the identity model (rig_examples.h), the 20 components with a fixed seed. */
        double *a0 = copy_positions(a0m, NULL), *person = xmalloc(3 * (size_t)nv * sizeof *person);
        double *identities[IDENTITIES];
        for (int k = 0; k < IDENTITIES; k++) {
            char file[64];
            snprintf(file, sizeof file, "identity%03d.obj", k);
            vebs_mesh *mesh = load_obj(ctx, model, file);
            identities[k] = copy_positions(mesh, NULL);
            vebs_mesh_destroy(mesh);
        }
        rig_examples_person(PERSON_SEED, a0, (const double *const *)identities, IDENTITIES, nv, person);
        check(vebs_mesh_with_positions(a0m, person, nv, 24, VEBS_TYPE_FLOAT64, &b0m), "person");
        if (!only || strchr(only, 'd'))
            run_target(ctx, &tl, b0m, "person_d (identity model, seed 19)", a0m, am, names, n, nv, 0, quick);
        vebs_mesh_destroy(b0m);
        for (int k = 0; k < IDENTITIES; k++)
            free(identities[k]);
        free(a0), free(person);
        b0m = load_obj(ctx, targets, "thin_cheek_a.obj");
        if (!only || strchr(only, 't'))
            run_target(ctx, &tl, b0m, "thin_cheek_a.obj", a0m, am, names, n, nv, 1, quick);
        vebs_mesh_destroy(b0m);
    }
    for (uint32_t i = 0; i < n; i++)
        vebs_mesh_destroy(am[i]);
    free(am);
    ict_expressions_free(names, n);
    vebs_mesh_destroy(a0m);
    vebs_context_destroy(ctx);
    return 0;
}
