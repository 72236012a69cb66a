/* Virtual edges that never make things worse (issue 22): the 57 ICT shapes transferred onto
 * thin_cheek_a, identity_b (identity correspondence) and remeshed_c (markers, the face component
 * 0-14061 of the template as source), plainly and in every virtual-edge mode, with the product
 * defaults of `vebs transfer` otherwise (tau_d auto, thinning at 0.4 h, alpha 1, eps 1e-3).
 *
 * Intersecting triangle pairs (all pairs of the result, vebs_intersector) are counted by part-pair
 * class: skin-skin (0-0), skin / mouth socket (0-2), skin / eye sockets (0-3), socket-socket (2-2,
 * 2-3, 3-3), with the part labels of parts.txt (targets/remeshed_c.parts.txt for remeshed_c). A cell
 * (shape, class) is worse than plain when its count exceeds plain's by more than max(2, 5% of plain).
 * Also: new skin / mouth-socket pairs (absent from the source shape on the template's topology, from
 * the target rest on remeshed_c) on shapes whose source has no skin / mouth-socket pair, mouthClose's
 * skin / socket pairs against its source's, the lip opening of jawOpen and mouthFunnel against plain,
 * the skin's RMS deviation from plain (on the template's topology), the solve time of the 57 shapes
 * per variant (median of 3), the one-sided active set's figures, and closing-relative against
 * one-sided timed alternately (median of 7, wall and CPU).
 * Usage: bench_onesided [ICT_DIR [PARTS.txt]] [--floor PHI] [--quick]  (or VEBS_ICT_DIR, VEBS_DATA_DIR);
 * --quick solves only plain, closing-relative and one-sided (the other columns then repeat plain). */
#include "bench_common.h"
#include "transfer/solver.h"
#include "vebs/vebs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define UPPER_LIP 5533u
#define LOWER_LIP 5517u
#define SKIN_LAST 9408u
#define FACE_LAST 14061u
#define PARTS 9
#define CLASSES 4
#define VARIANTS 5 /* plain, then the modes 1..4 */
#define REPEATS 3

static const char *CLASS_NAMES[CLASSES] = {"skin-skin", "skin/mouth", "skin/eye", "socket-socket"};
static const char *VARIANT_NAMES[VARIANTS] = {"plain", "gradient", "src-rel", "close-rel", "one-sided"};
static int g_quick; /* --quick: plain, closing-relative and one-sided only (the others print as plain) */

static void classes_of(const uint64_t *t, uint64_t *c)
{
    c[0] = t[0 * PARTS + 0];
    c[1] = t[0 * PARTS + 2];
    c[2] = t[0 * PARTS + 3];
    c[3] = t[2 * PARTS + 2] + t[2 * PARTS + 3] + t[3 * PARTS + 3];
}

static int worse(uint64_t value, uint64_t plain)
{
    double margin = fmax(2, 0.05 * (double)plain);
    return (double)value > (double)plain + margin;
}

typedef struct {
    const char *name;
    vebs_mesh *target;
    vebs_corr *corr;
    const vebs_mesh *source;  /* the template, or its face component */
    uint32_t source_count;    /* its vertices */
    int32_t *labels;          /* per target vertex */
    int same_topology;
} target_case;

/* The 57 shapes in one variant (0 plain, else the mode), solve time median of REPEATS. */
static double *transfer(vebs_context *ctx, const template_set *t, const target_case *c, const vebs_vedges *ve,
                        int variant, double floor_fraction, double *seconds, vebs__onesided_stats *stats)
{
    int64_t nt = 0;
    vebs_mesh_get_i64(c->target, VEBS_MESH_VERTEX_COUNT, &nt);
    double *out = xmalloc(3 * (size_t)nt * t->count * sizeof *out);
    vebs_solver *solver;
    check(vebs_solver_create(ctx, c->source, c->target, c->corr, &solver), "solver");
    if (variant > 0) {
        check(vebs_solver_set_vedges(solver, ve), "vedges");
        check(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, variant), "mode");
        check(vebs_solver_set_f64(solver, VEBS_SOLVER_VE_FLOOR, floor_fraction), "floor");
    }
    check(vebs_solver_assemble(solver), "assemble");
    uint64_t shape_bytes = 24 * (uint64_t)t->n, out_bytes = 24 * (uint64_t)nt;
    double times[REPEATS];
    vebs__onesided_stats before = vebs__solve_phases_this_thread()->onesided;
    for (int r = 0; r < REPEATS; r++) {
        double a = now();
        check(vebs_solver_solve_batch(solver, t->count, t->shapes, c->source_count, shape_bytes, 24,
                                      VEBS_TYPE_FLOAT64, NULL, out, (uint32_t)nt, out_bytes, 24, VEBS_TYPE_FLOAT64),
              "batch");
        times[r] = now() - a;
        if (r == 0) {
            vebs__onesided_stats after = vebs__solve_phases_this_thread()->onesided;
            stats->shapes = after.shapes - before.shapes;
            stats->corrected = after.corrected - before.corrected;
            stats->solves = after.solves - before.solves;
            stats->active = after.active - before.active;
            stats->unmet = after.unmet - before.unmet;
            stats->max_solves = after.max_solves;
        }
    }
    *seconds = bench_median(times, REPEATS);
    vebs_solver_destroy(solver);
    return out;
}

/* Closing-relative (the default) against one-sided on the same target, solves alternating so that the
 * machine's other load falls on both alike: assembly once each, then ROUNDS batch solves of the 57
 * shapes each, medians of wall and CPU seconds. */
#define ROUNDS 7
static void speed(vebs_context *ctx, const template_set *t, const target_case *c, const vebs_vedges *ve,
                  double floor_fraction)
{
    int64_t nt = 0;
    vebs_mesh_get_i64(c->target, VEBS_MESH_VERTEX_COUNT, &nt);
    double *out = xmalloc(3 * (size_t)nt * t->count * sizeof *out);
    uint64_t shape_bytes = 24 * (uint64_t)t->n, out_bytes = 24 * (uint64_t)nt;
    vebs_solver *solver[2];
    double assemble[2], wall[2][ROUNDS], cpu[2][ROUNDS];
    const int32_t modes[2] = {VEBS_VE_MODE_CLOSING_RELATIVE, VEBS_VE_MODE_ONE_SIDED};
    for (int m = 0; m < 2; m++) {
        check(vebs_solver_create(ctx, c->source, c->target, c->corr, &solver[m]), "solver");
        check(vebs_solver_set_vedges(solver[m], ve), "vedges");
        check(vebs_solver_set_i32(solver[m], VEBS_SOLVER_VE_MODE, modes[m]), "mode");
        check(vebs_solver_set_f64(solver[m], VEBS_SOLVER_VE_FLOOR, floor_fraction), "floor");
        double a = now();
        check(vebs_solver_assemble(solver[m]), "assemble");
        assemble[m] = now() - a;
    }
    for (int r = 0; r < ROUNDS; r++)
        for (int m = 0; m < 2; m++) {
            double a = now(), b = cpu_now();
            check(vebs_solver_solve_batch(solver[m], t->count, t->shapes, c->source_count, shape_bytes, 24,
                                          VEBS_TYPE_FLOAT64, NULL, out, (uint32_t)nt, out_bytes, 24, VEBS_TYPE_FLOAT64),
                  "batch");
            wall[m][r] = now() - a, cpu[m][r] = cpu_now() - b;
        }
    double w[2], u[2];
    for (int m = 0; m < 2; m++) {
        w[m] = bench_median(wall[m], ROUNDS), u[m] = bench_median(cpu[m], ROUNDS);
        vebs_solver_destroy(solver[m]);
    }
    printf("speed (alternating, %d rounds, load %.1f): assemble close-rel %.3f s, one-sided %.3f s (with the plain "
           "factor); 57 shapes close-rel %.3f s [CPU %.3f], one-sided %.3f s [CPU %.3f]: ratio %.2f [CPU %.2f]"
           "   goal <= 2: %s\n",
           ROUNDS, load_average(), assemble[0], assemble[1], w[0], u[0], w[1], u[1], w[1] / w[0], u[1] / u[0],
           w[1] / w[0] <= 2 ? "met" : "MISSED");
    free(out);
}

static void run_target(vebs_context *ctx, const template_set *t, const target_case *c, const uint64_t *source_classes,
                       double floor_fraction)
{
    int64_t nt = 0;
    vebs_mesh_get_i64(c->target, VEBS_MESH_VERTEX_COUNT, &nt);
    double tau_d, thin;
    int64_t detected, kept;
    vebs_vedges *ve = detect_vedges(ctx, c->target, -1, NULL, NULL, &tau_d, &thin, &detected);
    check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &kept), "edges");
    printf("\n== %s: %lld vertices; virtual edges: tau_d %.4f, %lld detected, thinned at %.4f to %lld; floor %.2f\n",
           c->name, (long long)nt, tau_d, (long long)detected, thin, (long long)kept, floor_fraction);
    double *result[VARIANTS], seconds[VARIANTS];
    vebs__onesided_stats stats[VARIANTS];
    memset(stats, 0, sizeof stats);
    for (int v = 0; v < VARIANTS; v++)
        if (!g_quick || v == 0 || v >= VEBS_VE_MODE_CLOSING_RELATIVE)
            result[v] = transfer(ctx, t, c, ve, v, floor_fraction, &seconds[v], &stats[v]);
        else
            result[v] = NULL, seconds[v] = 0;
    for (int v = 1; v < VARIANTS; v++)
        if (!result[v]) {
            int64_t bytes = 3 * (int64_t)nt * t->count * (int64_t)sizeof(double);
            result[v] = xmalloc((size_t)bytes);
            memcpy(result[v], result[0], (size_t)bytes);
        }
    /* Counts per shape, variant and class; new skin / mouth-socket pairs. */
    uint32_t k = t->count;
    uint64_t *classes = xmalloc((size_t)k * VARIANTS * CLASSES * sizeof *classes);
    uint64_t *fresh = xmalloc((size_t)k * VARIANTS * sizeof *fresh);
    vebs_intersector *isect;
    check(vebs_intersector_create(ctx, c->target, &isect), "intersector");
    check(vebs_intersector_set_labels(isect, c->labels, (uint32_t)nt), "labels");
    for (uint32_t s = 0; s < k; s++) {
        if (c->same_topology)
            check(vebs_intersector_set_reference(isect, t->shapes + 3 * (size_t)t->n * s, (uint32_t)nt, 24,
                                                 VEBS_TYPE_FLOAT64),
                  "reference");
        for (int v = 0; v < VARIANTS; v++) {
            uint64_t table[PARTS * PARTS];
            check(vebs_intersector_update(isect, result[v] + 3 * (size_t)nt * s, (uint32_t)nt, 24, VEBS_TYPE_FLOAT64),
                  "update");
            check(vebs_intersector_count_by_part(isect, 0, PARTS, table), "by part");
            classes_of(table, classes + ((size_t)s * VARIANTS + v) * CLASSES);
            check(vebs_intersector_count(isect, 0, 2, 1, fresh + (size_t)s * VARIANTS + v), "new");
        }
    }
    vebs_intersector_destroy(isect);
    /* The table: per class, the pairs summed over the shapes, and the cells worse than plain. */
    printf("class           ");
    for (int v = 0; v < VARIANTS; v++)
        printf(" %20s", VARIANT_NAMES[v]);
    printf("   (pairs over 57 shapes / cells worse than plain)\n");
    int any_worse[VARIANTS] = {0};
    for (int q = 0; q < CLASSES; q++) {
        printf("%-16s", CLASS_NAMES[q]);
        for (int v = 0; v < VARIANTS; v++) {
            uint64_t total = 0;
            int cells = 0;
            for (uint32_t s = 0; s < k; s++) {
                uint64_t value = classes[((size_t)s * VARIANTS + v) * CLASSES + q];
                total += value;
                cells += worse(value, classes[((size_t)s * VARIANTS) * CLASSES + q]);
            }
            any_worse[v] += cells;
            char cell[64];
            snprintf(cell, sizeof cell, "%llu / %d", (unsigned long long)total, cells);
            printf(" %20s", cell);
        }
        printf("\n");
    }
    printf("worse cells, one-sided:");
    int listed = 0;
    for (uint32_t s = 0; s < k; s++)
        for (int q = 0; q < CLASSES; q++) {
            uint64_t p = classes[((size_t)s * VARIANTS) * CLASSES + q];
            uint64_t o = classes[((size_t)s * VARIANTS + 4) * CLASSES + q];
            if (worse(o, p))
                printf(" %s %s %llu -> %llu;", t->names[s], CLASS_NAMES[q], (unsigned long long)p,
                       (unsigned long long)o), listed++;
        }
    printf("%s\n", listed ? "" : " none");
    /* Skin / mouth socket. */
    int mouth_close = shape_index(t, "mouthClose");
    printf("new skin/mouth-socket pairs on shapes whose source has none (shapes with any):");
    for (int v = 0; v < VARIANTS; v++) {
        uint64_t total = 0;
        int shapes = 0;
        for (uint32_t s = 0; s < k; s++)
            if (source_classes[(size_t)s * CLASSES + 1] == 0) {
                uint64_t f = fresh[(size_t)s * VARIANTS + v];
                total += f, shapes += f > 0;
            }
        printf("  %s %llu (%d)", VARIANT_NAMES[v], (unsigned long long)total, shapes);
    }
    printf("\nmouthClose skin/mouth-socket pairs (source %llu):",
           (unsigned long long)source_classes[(size_t)mouth_close * CLASSES + 1]);
    for (int v = 0; v < VARIANTS; v++)
        printf("  %s %llu", VARIANT_NAMES[v],
               (unsigned long long)classes[((size_t)mouth_close * VARIANTS + v) * CLASSES + 1]);
    printf("\n");
    if (c->same_topology) {
        const char *open_shapes[2] = {"jawOpen", "mouthFunnel"};
        for (int i = 0; i < 2; i++) {
            int s = shape_index(t, open_shapes[i]);
            double open[VARIANTS];
            for (int v = 0; v < VARIANTS; v++) {
                const double *x = result[v] + 3 * (size_t)nt * s;
                double d2 = 0;
                for (int a = 0; a < 3; a++)
                    d2 += (x[3 * UPPER_LIP + a] - x[3 * LOWER_LIP + a]) * (x[3 * UPPER_LIP + a] - x[3 * LOWER_LIP + a]);
                open[v] = sqrt(d2);
            }
            printf("lip opening %-12s plain %.3f cm:", open_shapes[i], open[0]);
            for (int v = 1; v < VARIANTS; v++)
                printf("  %s %.1f%%", VARIANT_NAMES[v], 100 * open[v] / open[0]);
            printf("\n");
        }
        /* Skin RMS from plain, over shapes where plain has no new skin / mouth-socket pair. */
        printf("skin RMS from plain (cm), worst of the %s shapes where plain has no new skin/mouth-socket pair:",
               c->name);
        for (int v = 1; v < VARIANTS; v++) {
            double worst = 0;
            const char *where = "-";
            for (uint32_t s = 0; s < k; s++) {
                if (fresh[(size_t)s * VARIANTS] > 0)
                    continue;
                const double *x = result[v] + 3 * (size_t)nt * s, *p = result[0] + 3 * (size_t)nt * s;
                double sum = 0;
                for (size_t i = 0; i < 3 * (size_t)(SKIN_LAST + 1); i++)
                    sum += (x[i] - p[i]) * (x[i] - p[i]);
                double rms = sqrt(sum / (SKIN_LAST + 1));
                if (rms > worst)
                    worst = rms, where = t->names[s];
            }
            printf("  %s %.4f (%s)", VARIANT_NAMES[v], worst, where);
        }
        printf("\n");
    }
    printf("57 shapes, solve_batch (median of %d, s):", REPEATS);
    for (int v = 0; v < VARIANTS; v++)
        printf("  %s %.3f", VARIANT_NAMES[v], seconds[v]);
    printf("   one-sided / close-rel %.2f\n", seconds[4] / seconds[3]);
    const vebs__onesided_stats *o = &stats[4];
    printf("one-sided active set: %llu of %llu shapes corrected, %llu correction solves (most %u for one shape), "
           "%.1f active edges a corrected shape, %llu shapes with a floor unmet at the cap\n",
           (unsigned long long)o->corrected, (unsigned long long)o->shapes, (unsigned long long)o->solves,
           o->max_solves, o->corrected ? (double)o->active / (double)o->corrected : 0.0,
           (unsigned long long)o->unmet);
    speed(ctx, t, c, ve, floor_fraction);
    for (int v = 0; v < VARIANTS; v++)
        free(result[v]);
    free(classes);
    free(fresh);
    vebs_vedges_destroy(ve);
}

static int32_t *read_labels(const char *path, uint32_t count)
{
    int32_t *labels = xmalloc(count * sizeof *labels);
    uint32_t read = 0;
    check(vebs_labels_read(NULL, path, labels, count, &read), path);
    if (read != count) {
        fprintf(stderr, "bench_onesided: %s has %u labels for %u vertices\n", path, read, count);
        exit(1);
    }
    return labels;
}

int main(int argc, char **argv)
{
    double floor_fraction = 0.8;
    int args = argc;
    setvbuf(stdout, NULL, _IOLBF, 0);
    if (args > 1 && strcmp(argv[args - 1], "--quick") == 0)
        g_quick = 1, args--;
    if (args > 2 && strcmp(argv[args - 2], "--floor") == 0)
        floor_fraction = atof(argv[args - 1]), args -= 2;
    const char *ict;
    char parts[4096];
    if (!ict_arguments(args, argv, &ict, parts, sizeof parts))
        return 2;
    vebs_context *ctx = NULL;
    check(vebs_context_create(&ctx), "context");
    template_set t;
    load_template(ctx, ict, parts, &t);
    /* The source shapes' classes. */
    uint64_t *source_classes = xmalloc((size_t)t.count * CLASSES * sizeof *source_classes);
    vebs_intersector *isect;
    check(vebs_intersector_create(ctx, t.rest, &isect), "intersector");
    check(vebs_intersector_set_labels(isect, t.parts, t.n), "labels");
    for (uint32_t s = 0; s < t.count; s++) {
        uint64_t table[PARTS * PARTS];
        check(vebs_intersector_update(isect, t.shapes + 3 * (size_t)t.n * s, t.n, 24, VEBS_TYPE_FLOAT64), "update");
        check(vebs_intersector_count_by_part(isect, 0, PARTS, table), "by part");
        classes_of(table, source_classes + (size_t)s * CLASSES);
    }
    vebs_intersector_destroy(isect);
    const char *same[2] = {"thin_cheek_a", "identity_b"};
    for (int i = 0; i < 2; i++) {
        char file[64];
        snprintf(file, sizeof file, "targets/%s.obj", same[i]);
        target_case c = {same[i], load_obj(ctx, ict, file), NULL, t.rest, t.n, t.parts, 1};
        check(vebs_corr_identity(ctx, t.rest, c.target, &c.corr), "corr");
        run_target(ctx, &t, &c, source_classes, floor_fraction);
        vebs_corr_destroy(c.corr);
        vebs_mesh_destroy(c.target);
    }
    /* remeshed_c: markers, the template's face component as source. */
    const uint32_t face[2] = {0, FACE_LAST};
    vebs_mesh *source;
    check(vebs_mesh_subset(t.rest, face, 1, NULL, 0, &source), "subset");
    target_case c = {"remeshed_c", load_obj(ctx, ict, "targets/remeshed_c.obj"), NULL, source, FACE_LAST + 1, NULL, 0};
    char *marker_path = join(ict, "targets/remeshed_c.markers.txt");
    uint32_t marker_count = 0;
    check(vebs_markers_read(ctx, marker_path, NULL, 0, &marker_count), marker_path);
    uint32_t *markers = xmalloc(2 * (size_t)marker_count * sizeof *markers);
    check(vebs_markers_read(ctx, marker_path, markers, marker_count, &marker_count), marker_path);
    check(vebs_corr_from_markers(ctx, source, c.target, markers, marker_count, NULL, &c.corr), "markers");
    int64_t nt = 0;
    vebs_mesh_get_i64(c.target, VEBS_MESH_VERTEX_COUNT, &nt);
    char *label_path = join(ict, "targets/remeshed_c.parts.txt");
    c.labels = read_labels(label_path, (uint32_t)nt);
    run_target(ctx, &t, &c, source_classes, floor_fraction);
    free(label_path), free(marker_path), free(markers), free(c.labels);
    vebs_corr_destroy(c.corr);
    vebs_mesh_destroy(c.target);
    vebs_mesh_destroy(source);
    free(source_classes);
    free_template(&t);
    vebs_context_destroy(ctx);
    return 0;
}
