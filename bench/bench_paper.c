/* The paper's evaluation (Li, Shen, Liu 2023, Tables 2, 3 and 5) reproduced on the ICT head: the
 * template's 57 expressions onto targets/thin_cheek_a.obj and targets/identity_b.obj.
 *
 * Table 2 (density): on thin_cheek_a, virtual edges unthinned and thinned at two spacings (0.4 x the mean
 * edge length, the product default, and 0.3 cm) and at 0.5 cm (about the paper's second count): edge
 * count, time to generate the whole set (detect + thin + assemble + solve all 57), and the mouth-cheek
 * region's shape change.
 * Table 3 (deformation error by region): eyes, nose, mouth-cheek, for plain transfer and each
 * virtual-edge mode, on both targets, mean and worst shape; the same measure against the ICT known
 * answer (target neutral + template offsets); new skin / mouth-socket intersecting pairs.
 * Table 5 (volumetric baseline): the welded head surface closed, tetrahedralized by TetGen (the
 * `tetgen` program, run on files this program writes), the inside tets' edges fed to the solver as
 * host pairs; structure counts, time per blendshape against the virtual edges', Table 3's figures.
 * Skipped, and said so, when `tetgen` is not on the PATH. With BENCH_PAPER_KEEP set, TetGen's files
 * (closed.smesh, kept.smesh and what TetGen wrote) stay in the /tmp/bench_paper.* folder it names.
 *
 * Usage: bench_paper [ICT_DIR [PARTS.txt]]  (or VEBS_ICT_DIR, VEBS_DATA_DIR/ict-facekit/parts.txt).
 * Times: wall seconds and, in brackets, CPU seconds of all threads, with the load average, the fastest of
 * RUNS; the machine is shared, so compare ratios taken in the same run. */
#include "bench_common.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#define SKIN_LAST 9408u
#define SOCKET_FIRST 11248u
#define SOCKET_LAST 13293u
#define CLOSED_LAST 14061u /* skin, head and neck, mouth socket, eye sockets: one welded component */
#define REGIONS 3
#define VARIANTS 4 /* plain, then the modes VEBS_VE_MODE_GRADIENT (1) .. CLOSING_RELATIVE (3) */

static const char *VARIANT_NAMES[VARIANTS] = {"plain transfer", "gradient (paper)", "source-relative",
                                              "closing-rel. (default)"};
static vebs_context *g_ctx; /* all cores */

/* ---- Penetration: skin against mouth socket ----------------------------------------------------- */

/* Skin (0-9408) against mouth-socket (11248-13293) intersecting triangle pairs, counted on the sub-mesh
 * of those two ranges (a triangle is in a part only when its three vertices are, so the counts are the
 * whole head's). A result's pair is new when the template's source shape does not have it. */
typedef struct {
    vebs_intersector *isect;
    uint32_t count, *old_index, *pairs, **source; /* pairs: scratch; source[s]: the template shape's */
    uint64_t capacity, *source_count;
    double *gathered;
} penetration;

/* The current pose's skin / socket pairs into p->pairs (sorted); returns how many. */
static uint64_t skin_socket_pairs(penetration *p, const double *positions)
{
    for (uint32_t k = 0; k < p->count; k++)
        memcpy(p->gathered + 3 * (size_t)k, positions + 3 * (size_t)p->old_index[k], 3 * sizeof(double));
    check(vebs_intersector_update(p->isect, p->gathered, p->count, 24, VEBS_TYPE_FLOAT64), "intersect");
    uint64_t written = 0;
    int32_t status = vebs_intersector_copy_pairs(p->isect, 0, 2, 0, p->pairs, p->capacity, &written);
    if (status == VEBS_ERROR_BUFFER_TOO_SMALL) {
        free(p->pairs);
        p->capacity = 2 * written;
        p->pairs = xmalloc(2 * p->capacity * sizeof *p->pairs);
        status = vebs_intersector_copy_pairs(p->isect, 0, 2, 0, p->pairs, p->capacity, &written);
    }
    check(status, "pairs");
    return written;
}

static void penetration_init(penetration *p, const template_set *t)
{
    static const uint32_t ranges[4] = {0, SKIN_LAST, SOCKET_FIRST, SOCKET_LAST};
    vebs_mesh *sub;
    int64_t count;
    memset(p, 0, sizeof *p);
    p->old_index = xmalloc(t->n * sizeof *p->old_index);
    check(vebs_mesh_subset(t->rest, ranges, 2, p->old_index, t->n, &sub), "subset");
    check(vebs_mesh_get_i64(sub, VEBS_MESH_VERTEX_COUNT, &count), "count");
    p->count = (uint32_t)count;
    int32_t *labels = xmalloc(p->count * sizeof *labels);
    for (uint32_t k = 0; k < p->count; k++)
        labels[k] = p->old_index[k] <= SKIN_LAST ? 0 : 2;
    check(vebs_intersector_create(g_ctx, sub, &p->isect), "intersector");
    check(vebs_intersector_set_labels(p->isect, labels, p->count), "labels");
    free(labels);
    vebs_mesh_destroy(sub);
    p->gathered = xmalloc(3 * (size_t)p->count * sizeof *p->gathered);
    p->source = xmalloc(t->count * sizeof *p->source);
    p->source_count = xmalloc(t->count * sizeof *p->source_count);
    for (uint32_t s = 0; s < t->count; s++) {
        p->source_count[s] = skin_socket_pairs(p, t->shapes + 3 * (size_t)t->n * s);
        p->source[s] = xmalloc(2 * p->source_count[s] * sizeof **p->source);
        memcpy(p->source[s], p->pairs, 2 * p->source_count[s] * sizeof **p->source);
    }
}

static void penetration_free(penetration *p, uint32_t shapes)
{
    for (uint32_t s = 0; s < shapes; s++)
        free(p->source[s]);
    free(p->source), free(p->source_count), free(p->pairs), free(p->gathered), free(p->old_index);
    vebs_intersector_destroy(p->isect);
}

/* Over the shapes: new pairs in all (`*fresh`), and shapes failing the product's goal (`*failing`: a new
 * pair where the source has none, or more pairs than the source where it has some: mouthClose), their
 * names into `names` (`size` bytes). */
static void penetration_score(penetration *p, const template_set *t, const double *results, uint64_t *fresh,
                              int *failing, char *names, size_t size)
{
    *fresh = 0, *failing = 0;
    names[0] = '\0';
    for (uint32_t s = 0; s < t->count; s++) {
        uint64_t all = skin_socket_pairs(p, results + 3 * (size_t)t->n * s), fresh_here = 0, j = 0;
        const uint32_t *src = p->source[s];
        for (uint64_t i = 0; i < all; i++) { /* both lists sorted by (first, second) */
            const uint32_t *q = p->pairs + 2 * i;
            while (j < p->source_count[s] && (src[2 * j] < q[0] || (src[2 * j] == q[0] && src[2 * j + 1] < q[1])))
                j++;
            fresh_here += !(j < p->source_count[s] && src[2 * j] == q[0] && src[2 * j + 1] == q[1]);
        }
        *fresh += fresh_here;
        if (p->source_count[s] == 0 ? fresh_here > 0 : all > p->source_count[s]) {
            size_t used = strlen(names);
            snprintf(names + used, size - used, "%s%s", *failing ? " " : "", t->names[s]);
            ++*failing;
        }
    }
}

/* ---- The paper's gap measure ---------------------------------------------------------------------- */

/* A region's sensitive vertices and, for each, its "other side".
 *
 * Sensitive vertices: every end of the region's virtual edges (detected on the target rest, unthinned,
 * see make_regions). The other side C(r) of a sensitive vertex r: the region's ends in another part than
 * r's within 2 tau_d of r at rest (eyelid skin -> eyeball ends, cheek skin -> mouth-socket ends and back),
 * and r's own partners in its part (nostrils: both walls are skin, so there the layer facing r is what
 * its edges join it to).
 *
 * Gap of r in a pose x:   g_x(r) = min over q in C(r) of |x_r - x_q|   (the nearest vertex of the other
 * side, found again in each pose).
 * Shape change of a pose x against a reference y (the target rest, or the known answer):
 *     change(x, y) = s * mean over r of |g_x(r) - g_y(r)|,    s = 10 / (mean over r of g_rest(r)),
 * i.e. the mean change of each vertex's gap after scaling the mesh so that the region's rest gap is 10. */
typedef struct {
    const char *name;
    uint32_t count, *vertex, *first, *other; /* other[first[i] .. first[i+1]) = C(vertex[i]) */
    double *rest, scale;                      /* rest[i] = g_rest(vertex[i]) */
} gap_region;

static double gap_of(const gap_region *g, uint32_t i, const double *x)
{
    const double *p = x + 3 * (size_t)g->vertex[i];
    double best = INFINITY;
    for (uint32_t c = g->first[i]; c < g->first[i + 1]; c++) {
        const double *q = x + 3 * (size_t)g->other[c];
        double d = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
        best = fmin(best, d);
    }
    return sqrt(best);
}

static double gap_change(const gap_region *g, const double *pose, const double *reference)
{
    double sum = 0;
    for (uint32_t i = 0; i < g->count; i++)
        sum += fabs(gap_of(g, i, pose) - (reference ? gap_of(g, i, reference) : g->rest[i]));
    return g->scale * sum / g->count;
}

static void gap_region_build(const region *edges, const double *x0, const int32_t *parts, uint32_t n, double radius,
                             gap_region *g)
{
    /* The sensitive vertices in index order, and each one's partners through the region's edges (CSR). */
    int32_t *slot = xmalloc(n * sizeof *slot);
    for (uint32_t v = 0; v < n; v++)
        slot[v] = -1;
    for (uint32_t e = 0; e < 2 * edges->count; e++)
        slot[edges->pairs[e]] = 0;
    g->name = edges->name;
    g->count = 0;
    g->vertex = xmalloc(2 * (size_t)edges->count * sizeof *g->vertex + 1);
    for (uint32_t v = 0; v < n; v++)
        if (slot[v] == 0)
            slot[v] = (int32_t)g->count, g->vertex[g->count++] = v;
    uint32_t *degree = calloc(g->count + 1, sizeof *degree), *partner = xmalloc(2 * (size_t)edges->count * sizeof *partner + 1);
    for (uint32_t e = 0; e < 2 * edges->count; e++)
        degree[slot[edges->pairs[e]] + 1]++;
    for (uint32_t i = 0; i < g->count; i++)
        degree[i + 1] += degree[i];
    for (uint32_t e = 0; e < edges->count; e++)
        for (int k = 0; k < 2; k++) {
            uint32_t a = edges->pairs[2 * e + k], b = edges->pairs[2 * e + 1 - k];
            partner[degree[slot[a]]++] = b;
        }
    for (uint32_t i = g->count; i > 0; i--) /* the fill moved each start to the next one's */
        degree[i] = degree[i - 1];
    degree[0] = 0;
    /* C(r): the partners in r's part, then the ends of other parts within `radius` at rest. */
    size_t capacity = 64 * (size_t)g->count + 1, used = 0;
    g->first = xmalloc((g->count + 1) * sizeof *g->first);
    g->other = xmalloc(capacity * sizeof *g->other);
    for (uint32_t i = 0; i < g->count; i++) {
        uint32_t r = g->vertex[i];
        const double *p = x0 + 3 * (size_t)r;
        g->first[i] = (uint32_t)used;
        for (uint32_t j = 0; j < g->count; j++) {
            uint32_t q = g->vertex[j];
            const double *o = x0 + 3 * (size_t)q;
            int take = 0;
            if (parts[q] != parts[r])
                take = (p[0] - o[0]) * (p[0] - o[0]) + (p[1] - o[1]) * (p[1] - o[1]) + (p[2] - o[2]) * (p[2] - o[2]) <
                       radius * radius;
            else
                for (uint32_t c = degree[i]; c < degree[i + 1] && !take; c++)
                    take = partner[c] == q;
            if (!take)
                continue;
            if (used == capacity) {
                capacity *= 2;
                uint32_t *grown = realloc(g->other, capacity * sizeof *g->other);
                if (grown == NULL)
                    exit(1);
                g->other = grown;
            }
            g->other[used++] = q;
        }
    }
    g->first[g->count] = (uint32_t)used;
    g->rest = xmalloc(g->count * sizeof *g->rest + 1);
    double mean = 0;
    for (uint32_t i = 0; i < g->count; i++)
        mean += (g->rest[i] = gap_of(g, i, x0)) / g->count;
    g->scale = 10 / mean;
    free(slot), free(degree), free(partner);
}

/* ---- Targets, solves, scores ------------------------------------------------------------------------ */

typedef struct {
    const char *name;
    vebs_mesh *mesh;
    double *x0, *known, tau_d; /* known: 57 poses, target rest + (template shape - template rest) */
    gap_region regions[REGIONS];
} target;

static void target_load(target *tg, const template_set *t, const char *ict, const char *name)
{
    char file[256];
    snprintf(file, sizeof file, "targets/%s.obj", name);
    tg->name = name;
    tg->mesh = load_obj(g_ctx, ict, file);
    tg->x0 = copy_positions(tg->mesh, NULL);
    double *s0 = copy_positions(t->rest, NULL);
    size_t values = 3 * (size_t)t->n;
    tg->known = xmalloc(values * t->count * sizeof *tg->known);
    for (uint32_t s = 0; s < t->count; s++)
        for (size_t i = 0; i < values; i++)
            tg->known[values * s + i] = tg->x0[i] + t->shapes[values * s + i] - s0[i];
    free(s0);
    /* The regions: from the unthinned product detection on this target's rest. */
    uint32_t *pairs, count;
    double thin;
    int64_t detected;
    vebs_vedges_destroy(detect_vedges(g_ctx, tg->mesh, 0, &pairs, &count, &tg->tau_d, &thin, &detected));
    region edges[REGIONS];
    make_regions(t, tg->x0, pairs, count, edges);
    for (int r = 0; r < REGIONS; r++) {
        gap_region_build(&edges[r], tg->x0, t->parts, t->n, 2 * tg->tau_d, &tg->regions[r]);
        free(edges[r].pairs);
    }
    free(pairs);
}

static void target_free(target *tg)
{
    for (int r = 0; r < REGIONS; r++) {
        gap_region *g = &tg->regions[r];
        free(g->vertex), free(g->first), free(g->other), free(g->rest);
    }
    free(tg->x0), free(tg->known);
    vebs_mesh_destroy(tg->mesh);
}

/* A solver from the template onto `tg` through the identity correspondence, with the edges of `ve` (NULL:
 * plain transfer), assembled. */
static vebs_solver *make_solver(const template_set *t, const target *tg, const vebs_vedges *ve)
{
    vebs_corr *corr;
    vebs_solver *solver;
    check(vebs_corr_identity(g_ctx, t->rest, tg->mesh, &corr), "corr");
    check(vebs_solver_create(g_ctx, t->rest, tg->mesh, corr, &solver), "solver");
    vebs_corr_destroy(corr);
    if (ve)
        check(vebs_solver_set_vedges(solver, ve), "set vedges");
    check(vebs_solver_assemble(solver), "assemble");
    return solver;
}

/* All the template's shapes in mode `mode` (the mode enters only the right-hand sides) into `out`. */
static void solve_all(vebs_solver *solver, const template_set *t, int32_t mode, double *out)
{
    uint64_t bytes = 24 * (uint64_t)t->n;
    check(vebs_solver_set_i32(solver, VEBS_SOLVER_VE_MODE, mode), "mode");
    check(vebs_solver_solve_batch(solver, t->count, t->shapes, t->n, bytes, 24, VEBS_TYPE_FLOAT64, NULL, out, t->n,
                                  bytes, 24, VEBS_TYPE_FLOAT64),
          "solve");
}

typedef struct {
    double mean[REGIONS], worst[REGIONS], known[REGIONS]; /* change against the rest; mean against known */
    int worst_shape[REGIONS];
    uint64_t fresh; /* new skin / socket pairs over the shapes */
    int failing;
    char failing_names[256];
} score;

static void score_results(const template_set *t, const target *tg, penetration *pen, const double *results,
                          score *out)
{
    size_t values = 3 * (size_t)t->n;
    for (int r = 0; r < REGIONS; r++) {
        out->mean[r] = out->worst[r] = out->known[r] = 0;
        out->worst_shape[r] = 0;
        for (uint32_t s = 0; s < t->count; s++) {
            double c = gap_change(&tg->regions[r], results + values * s, NULL);
            out->mean[r] += c / t->count;
            out->known[r] += gap_change(&tg->regions[r], results + values * s, tg->known + values * s) / t->count;
            if (c > out->worst[r])
                out->worst[r] = c, out->worst_shape[r] = (int)s;
        }
    }
    penetration_score(pen, t, results, &out->fresh, &out->failing, out->failing_names, sizeof out->failing_names);
}

static void print_score_header(void)
{
    printf("%-24s %7s", "variant", "edges");
    for (int r = 0; r < REGIONS; r++)
        printf("  %-28s", "");
    printf("  %-20s  %s\n", "vs known answer", "skin/socket new pairs");
    printf("%-24s %7s", "", "");
    static const char *names[REGIONS] = {"eyes: mean (worst shape)", "nose: mean (worst shape)",
                                         "mouth-cheek: mean (worst)"};
    for (int r = 0; r < REGIONS; r++)
        printf("  %-28s", names[r]);
    printf("  %-20s  %s\n", "eyes  nose  m-cheek", "(shapes failing)");
}

static void print_score(const template_set *t, const char *label, int64_t edges, const score *sc)
{
    printf("%-24s %7lld", label, (long long)edges);
    for (int r = 0; r < REGIONS; r++) {
        char cell[64];
        snprintf(cell, sizeof cell, "%5.2f (%5.2f %s)", sc->mean[r], sc->worst[r], t->names[sc->worst_shape[r]]);
        printf("  %-28s", cell);
    }
    printf("  %5.2f %5.2f %5.2f    %6llu (%d%s%s)\n", sc->known[0], sc->known[1], sc->known[2],
           (unsigned long long)sc->fresh, sc->failing, sc->failing ? ": " : "", sc->failing_names);
}

/* ---- Whole sets, timed ------------------------------------------------------------------------------ */

#define RUNS 3 /* timings are the fastest of RUNS: on a shared machine the least disturbed run */

typedef struct {
    double wall, cpu; /* the whole set: from the target's rest to all its shapes */
} timing;

static void keep_fastest(timing *best, double wall, double cpu, int run)
{
    if (run == 0 || wall < best->wall)
        best->wall = wall, best->cpu = cpu;
}

/* The product's whole set for a target: detection, thinning at `spacing` (detect_vedges), assembly and
 * factorization, all shapes solved (closing-relative) into `out`. Returns the solver (its edges stay in
 * *ve, the spacing used in *thin); the run's time goes to keep_fastest. */
static vebs_solver *edges_whole_set(const template_set *t, const target *tg, double spacing, double *out,
                                    vebs_vedges **ve, double *thin, timing *best, int run)
{
    double w0 = now(), c0 = cpu_now(), tau_d;
    int64_t detected;
    *ve = detect_vedges(g_ctx, tg->mesh, spacing, NULL, NULL, &tau_d, thin, &detected);
    vebs_solver *solver = make_solver(t, tg, *ve);
    solve_all(solver, t, VEBS_VE_MODE_CLOSING_RELATIVE, out);
    keep_fastest(best, now() - w0, cpu_now() - c0, run);
    return solver;
}

/* ---- Table 2 ------------------------------------------------------------------------------------- */

static void table_density(const template_set *t, const target *tg, penetration *pen, double *out)
{
    /* none, 0.4 h (the product default), 0.3 cm; and 0.5 cm, whose count is the paper's second row's */
    const double spacings[4] = {0, -1, 0.3, 0.5};
    printf("\n== Table 2: density, on %s (57 shapes; whole-head detection, tau_d auto %.4f cm, tau_f 2, k 3;"
           " times: fastest of %d; load %.1f)\n",
           tg->name, tg->tau_d, RUNS, load_average());
    printf("mouth-cheek shape change = mean |gap change| of its %u sensitive vertices, rest gap scaled to 10\n",
           tg->regions[2].count);
    printf("%-18s %7s %12s %22s %12s %18s %18s %16s\n", "spacing", "edges", "skin-socket", "whole set s [CPU]",
           "s a shape", "change gradient", "change close-rel", "new pairs (fail)");
    for (int i = 0; i < 4; i++) {
        timing best = {0, 0};
        double thin;
        int64_t edges;
        vebs_vedges *ve = NULL;
        vebs_solver *solver = NULL;
        for (int run = 0; run < RUNS; run++) {
            vebs_solver_destroy(solver);
            vebs_vedges_destroy(ve);
            solver = edges_whole_set(t, tg, spacings[i], out, &ve, &thin, &best, run);
        }
        uint64_t by_part[81];
        check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edges), "count");
        check(vebs_vedges_count_by_label(ve, t->parts, t->n, 9, by_part), "by part");
        score closing, gradient;
        score_results(t, tg, pen, out, &closing);
        solve_all(solver, t, VEBS_VE_MODE_GRADIENT, out);
        score_results(t, tg, pen, out, &gradient);
        char label[64], gcell[32], ccell[32], pcell[32];
        if (thin == 0)
            snprintf(label, sizeof label, "none");
        else
            snprintf(label, sizeof label, "%.4f cm%s", thin, spacings[i] < 0 ? " (0.4 h)" : "");
        snprintf(gcell, sizeof gcell, "%.2f (worst %.2f)", gradient.mean[2], gradient.worst[2]);
        snprintf(ccell, sizeof ccell, "%.2f (worst %.2f)", closing.mean[2], closing.worst[2]);
        snprintf(pcell, sizeof pcell, "%llu (%d)", (unsigned long long)closing.fresh, closing.failing);
        printf("%-18s %7lld %12llu %13.3f [%6.3f] %12.4f %18s %18s %16s %s\n", label, (long long)edges,
               (unsigned long long)by_part[2], best.wall, best.cpu, best.wall / t->count, gcell, ccell, pcell,
               closing.failing_names);
        vebs_solver_destroy(solver);
        vebs_vedges_destroy(ve);
    }
    printf("paper (158 shapes, a ~20k-vertex face): none 20,460 edges, 1,632.81 s (10.33 s a shape), change 1.93;"
           " 1,008 edges, 1,240.33 s (7.85 s), 2.05; 456 edges, 1,198.01 s (7.58 s), 2.04\n");
}

/* ---- Table 3 ------------------------------------------------------------------------------------- */

static void table_regions(const template_set *t, const target *tg, penetration *pen, double *out)
{
    printf("\n== Table 3: %s, deformation error by region over the 57 shapes (mean |gap change| of the region's"
           " sensitive vertices, rest gap scaled to 10; load %.1f)\n",
           tg->name, load_average());
    printf("sensitive vertices: eyes %u, nose %u, mouth-cheek %u (ends of the unthinned virtual edges of each"
           " region); \"vs known answer\": the same measure against target rest + template offsets\n",
           tg->regions[0].count, tg->regions[1].count, tg->regions[2].count);
    print_score_header();
    score sc;
    score_results(t, tg, pen, tg->known, &sc);
    print_score(t, "known answer", 0, &sc);
    double tau_d, thin;
    int64_t detected, edges;
    vebs_vedges *ve = detect_vedges(g_ctx, tg->mesh, -1, NULL, NULL, &tau_d, &thin, &detected);
    check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edges), "count");
    vebs_solver *plain = make_solver(t, tg, NULL), *solver = make_solver(t, tg, ve);
    for (int v = 0; v < VARIANTS; v++) {
        solve_all(v == 0 ? plain : solver, t, v == 0 ? VEBS_VE_MODE_CLOSING_RELATIVE : v, out);
        score_results(t, tg, pen, out, &sc);
        print_score(t, VARIANT_NAMES[v], v == 0 ? 0 : edges, &sc);
    }
    printf("paper (its face, 158 shapes): transfer 6.01 / 5.22 / 9.57, SCAFBT 1.20 / 1.35 / 2.90 (quoted, not"
           " rebuilt), the paper 0.7 / 1.32 / 1.45 (eyes / nose / mouth-cheek)\n");
    vebs_solver_destroy(plain);
    vebs_solver_destroy(solver);
    vebs_vedges_destroy(ve);
}

/* ---- Table 5: the volumetric baseline ------------------------------------------------------------- */

/* The closed surface TetGen reads: the target's triangles on the welded component (vertices 0-14061),
 * and each boundary loop fan-triangulated onto its centroid, a new vertex appended after the mesh's
 * (oriented against the loop, so the cap continues the surface's orientation). */
typedef struct {
    uint32_t nv, nt, loops, loop_vertices; /* nv: mesh vertices 0..CLOSED_LAST plus one centroid a loop */
    double *p;
    uint32_t *t;
} surface;

static int compare_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* Returns 0 (and says why) when the boundary is not a set of simple loops. */
static int closed_surface(const vebs_mesh *mesh, const double *x0, surface *s)
{
    int64_t m;
    check(vebs_mesh_get_i64(mesh, VEBS_MESH_TRIANGLE_COUNT, &m), "triangles");
    uint32_t *all = xmalloc(3 * (size_t)m * sizeof *all), n = CLOSED_LAST + 1;
    check(vebs_mesh_copy_triangles(mesh, all, (uint32_t)m), "triangles");
    s->t = xmalloc(3 * (size_t)m * sizeof *s->t);
    s->nt = 0;
    for (int64_t i = 0; i < m; i++)
        if (all[3 * i] <= CLOSED_LAST && all[3 * i + 1] <= CLOSED_LAST && all[3 * i + 2] <= CLOSED_LAST)
            memcpy(s->t + 3 * (size_t)s->nt++, all + 3 * i, 12);
    free(all);
    /* Undirected edges as keys (min << 32 | max), sorted: an edge used by one triangle only is a boundary
     * edge, directed a -> b as in that triangle (next[a] = b). */
    uint64_t *keys = xmalloc(3 * (size_t)s->nt * sizeof *keys);
    for (uint32_t f = 0; f < s->nt; f++)
        for (int k = 0; k < 3; k++) {
            uint64_t a = s->t[3 * f + k], b = s->t[3 * f + (k + 1) % 3];
            keys[3 * (size_t)f + k] = a < b ? a << 32 | b : b << 32 | a;
        }
    uint64_t *sorted = xmalloc(3 * (size_t)s->nt * sizeof *sorted);
    memcpy(sorted, keys, 3 * (size_t)s->nt * sizeof *sorted);
    qsort(sorted, 3 * (size_t)s->nt, sizeof *sorted, compare_u64);
    uint32_t *next = xmalloc(n * sizeof *next);
    for (uint32_t v = 0; v < n; v++)
        next[v] = UINT32_MAX;
    int ok = 1;
    for (uint32_t f = 0; f < s->nt; f++)
        for (int k = 0; k < 3; k++) {
            uint64_t key = keys[3 * (size_t)f + k];
            uint64_t *hit = bsearch(&key, sorted, 3 * (size_t)s->nt, sizeof key, compare_u64);
            int single = !(hit > sorted && hit[-1] == key) && !(hit + 1 < sorted + 3 * (size_t)s->nt && hit[1] == key);
            if (!single)
                continue;
            uint32_t a = s->t[3 * f + k], b = s->t[3 * f + (k + 1) % 3];
            if (next[a] != UINT32_MAX) {
                printf("cannot close the surface: vertex %u starts two boundary edges\n", a);
                ok = 0;
            }
            next[a] = b;
        }
    free(keys), free(sorted);
    /* Trace the loops and cap each. */
    s->p = xmalloc(3 * (size_t)(n + n) * sizeof *s->p);
    memcpy(s->p, x0, 3 * (size_t)n * sizeof *s->p);
    uint32_t *grown = realloc(s->t, 3 * ((size_t)s->nt + n) * sizeof *s->t); /* room for the caps */
    if (grown == NULL)
        exit(1);
    s->t = grown;
    s->nv = n, s->loops = 0, s->loop_vertices = 0;
    for (uint32_t v0 = 0; ok && v0 < n; v0++) {
        if (next[v0] == UINT32_MAX)
            continue;
        double c[3] = {0, 0, 0};
        uint32_t len = 0, v = v0;
        do {
            for (int k = 0; k < 3; k++)
                c[k] += x0[3 * (size_t)v + k];
            len++, v = next[v];
        } while (v != v0 && v != UINT32_MAX && len <= n);
        if (v != v0) {
            printf("cannot close the surface: the boundary through vertex %u is not a loop\n", v0);
            ok = 0;
            break;
        }
        uint32_t centre = s->nv++;
        for (int k = 0; k < 3; k++)
            s->p[3 * (size_t)centre + k] = c[k] / len;
        do {
            uint32_t w = next[v];
            uint32_t *f = s->t + 3 * (size_t)s->nt++;
            f[0] = w, f[1] = v, f[2] = centre;
            next[v] = UINT32_MAX, v = w;
        } while (v != v0);
        s->loops++, s->loop_vertices += len;
    }
    free(next);
    return ok;
}

/* TetGen's .smesh (a piecewise linear complex of triangles, 0-based), faces flagged in `skip` left out. */
static void write_smesh(const char *path, const surface *s, const uint8_t *skip)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        perror(path);
        exit(1);
    }
    uint32_t kept = 0;
    for (uint32_t i = 0; i < s->nt; i++)
        kept += !skip[i];
    fprintf(f, "%u 3 0 0\n", s->nv);
    for (uint32_t v = 0; v < s->nv; v++)
        fprintf(f, "%u %.17g %.17g %.17g\n", v, s->p[3 * v], s->p[3 * v + 1], s->p[3 * v + 2]);
    fprintf(f, "%u 0\n", kept);
    for (uint32_t i = 0; i < s->nt; i++)
        if (!skip[i])
            fprintf(f, "3 %u %u %u\n", s->t[3 * i], s->t[3 * i + 1], s->t[3 * i + 2]);
    fprintf(f, "0\n0\n");
    fclose(f);
}

/* A triangle's three vertex indices (each < 2^21), sorted, as one key. */
static uint64_t face_key(uint32_t a, uint32_t b, uint32_t c)
{
    uint32_t t;
    if (a > b)
        t = a, a = b, b = t;
    if (b > c)
        t = b, b = c, c = t;
    if (a > b)
        t = a, a = b, b = t;
    return ((uint64_t)a << 42) | ((uint64_t)b << 21) | c;
}

/* Reads a TetGen table (.node, .ele, .face): the header's first number is the row count, each row is an
 * index then `columns` numbers. Returns the rows (newly allocated, `columns` doubles each). */
static double *read_table(const char *path, int columns, uint32_t *rows)
{
    FILE *f = fopen(path, "r");
    *rows = 0;
    if (f == NULL)
        return NULL;
    char line[512];
    double *out = NULL;
    uint32_t expected = 0, r = 0;
    while (fgets(line, sizeof line, f)) {
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '#' || *p == '\n' || *p == '\0')
            continue;
        if (out == NULL) {
            expected = (uint32_t)strtoul(p, NULL, 10);
            out = xmalloc((size_t)expected * columns * sizeof *out);
            continue;
        }
        if (r == expected)
            break;
        strtod(p, &p);
        for (int c = 0; c < columns; c++)
            out[(size_t)r * columns + c] = strtod(p, &p);
        r++;
    }
    fclose(f);
    *rows = r;
    return out;
}

/* Ray parity: a point is inside the closed surface when the ray from it along +x crosses the surface an
 * odd number of times. The ray crosses triangle (a, b, c) when the point's (y, z) lies strictly inside the
 * triangle's (y, z) projection (the three edge functions e_ab, e_bc, e_ca have one sign; they are the
 * barycentric weights of c, a, b times twice the projected area) at an x beyond the point's,
 * x_hit = (e_bc x_a + e_ca x_b + e_ab x_c) / (e_ab + e_bc + e_ca). Triangles are binned by their (y, z)
 * bounding boxes on a G x G grid, so a query reads one cell. Where the surface passes through itself
 * (lips in contact) the parity counts the layers, so an overlap counts as outside. */
#define GRID 128
typedef struct {
    double lo[2], cell[2];
    uint32_t *first, *tri;
} ray_grid;

static void cell_range(const ray_grid *g, double y0, double y1, double z0, double z1, int *r)
{
    double v[4] = {y0, y1, z0, z1};
    for (int k = 0; k < 4; k++) {
        int c = (int)((v[k] - g->lo[k / 2]) / g->cell[k / 2]);
        r[k] = c < 0 ? 0 : c >= GRID ? GRID - 1 : c;
    }
}

static void ray_grid_build(ray_grid *g, const surface *s)
{
    double hi[2] = {-INFINITY, -INFINITY};
    g->lo[0] = g->lo[1] = INFINITY;
    for (uint32_t v = 0; v < s->nv; v++)
        for (int k = 0; k < 2; k++)
            g->lo[k] = fmin(g->lo[k], s->p[3 * v + 1 + k]), hi[k] = fmax(hi[k], s->p[3 * v + 1 + k]);
    for (int k = 0; k < 2; k++)
        g->cell[k] = (hi[k] - g->lo[k]) / GRID * (1 + 1e-9) + 1e-300;
    g->first = calloc(GRID * GRID + 1, sizeof *g->first);
    g->tri = NULL;
    for (int pass = 0; pass < 2; pass++) {
        uint32_t *fill = pass ? calloc(GRID * GRID, sizeof *fill) : NULL;
        for (uint32_t f = 0; f < s->nt; f++) {
            const double *a = s->p + 3 * s->t[3 * f], *b = s->p + 3 * s->t[3 * f + 1], *c = s->p + 3 * s->t[3 * f + 2];
            int r[4];
            cell_range(g, fmin(a[1], fmin(b[1], c[1])), fmax(a[1], fmax(b[1], c[1])), fmin(a[2], fmin(b[2], c[2])),
                       fmax(a[2], fmax(b[2], c[2])), r);
            for (int i = r[0]; i <= r[1]; i++)
                for (int j = r[2]; j <= r[3]; j++) {
                    if (pass == 0)
                        g->first[i * GRID + j + 1]++;
                    else
                        g->tri[g->first[i * GRID + j] + fill[i * GRID + j]++] = f;
                }
        }
        if (pass == 0) {
            for (int c = 0; c < GRID * GRID; c++)
                g->first[c + 1] += g->first[c];
            g->tri = xmalloc(g->first[GRID * GRID] * sizeof *g->tri + 1);
        }
        free(fill);
    }
}

static int ray_inside(const ray_grid *g, const surface *s, const double *q)
{
    int r[4], crossings = 0;
    cell_range(g, q[1], q[1], q[2], q[2], r);
    uint32_t c = (uint32_t)(r[0] * GRID + r[2]);
    for (uint32_t i = g->first[c]; i < g->first[c + 1]; i++) {
        const uint32_t *f = s->t + 3 * g->tri[i];
        const double *a = s->p + 3 * f[0], *b = s->p + 3 * f[1], *cc = s->p + 3 * f[2];
        double e_ab = (b[1] - a[1]) * (q[2] - a[2]) - (b[2] - a[2]) * (q[1] - a[1]);
        double e_bc = (cc[1] - b[1]) * (q[2] - b[2]) - (cc[2] - b[2]) * (q[1] - b[1]);
        double e_ca = (a[1] - cc[1]) * (q[2] - cc[2]) - (a[2] - cc[2]) * (q[1] - cc[1]);
        if (!((e_ab > 0 && e_bc > 0 && e_ca > 0) || (e_ab < 0 && e_bc < 0 && e_ca < 0)))
            continue;
        double x = (e_bc * a[0] + e_ca * b[0] + e_ab * cc[0]) / (e_ab + e_bc + e_ca);
        crossings += x > q[0];
    }
    return crossings & 1;
}

typedef struct {
    uint32_t loops, loop_vertices, removed, nodes, steiner, hull_tets, tets, faces, edges, pairs;
    uint32_t to_cap, to_steiner, coincident; /* edges not fed to the solver */
    double tetgen_wall;
} tet_info;

/* CPU seconds of the child processes waited for so far: TetGen runs outside this process, so its time is
 * not in cpu_now(). */
static double children_cpu(void)
{
    struct rusage u;
    getrusage(RUSAGE_CHILDREN, &u);
    return (double)u.ru_utime.tv_sec + 1e-6 * (double)u.ru_utime.tv_usec + (double)u.ru_stime.tv_sec +
           1e-6 * (double)u.ru_stime.tv_usec;
}

static int run(const char *command)
{
    int status = system(command);
    return status == 0;
}

/* The volumetric structure of a target: closed surface -> `tetgen -dQ` lists the faces that intersect
 * (TetGen refuses a self-intersecting input) -> those faces left out -> `tetgen -pYcQ` (the remaining
 * faces kept as they are: no Steiner point on them (-Y); the convex hull kept (-c), because the faces
 * left out open the surface and TetGen's carving would flood through them) -> the tets whose centroid is
 * inside the full closed surface (ray parity) -> their edges. Edges with an end that is not a mesh
 * vertex (TetGen's interior Steiner points, the caps' centroids) are dropped: the library's host pairs
 * join mesh vertices. Returns the pairs (newly allocated), or NULL when a step fails. */
static uint32_t *tet_pairs(const target *tg, const char *dir, tet_info *info)
{
    surface s;
    memset(info, 0, sizeof *info);
    if (!closed_surface(tg->mesh, tg->x0, &s)) {
        free(s.p), free(s.t);
        return NULL;
    }
    info->loops = s.loops, info->loop_vertices = s.loop_vertices;
    char path[4096], command[8192];
    uint8_t *skip = calloc(s.nt, 1);
    snprintf(path, sizeof path, "%s/closed.smesh", dir);
    write_smesh(path, &s, skip);
    double w0 = now();
    snprintf(command, sizeof command, "cd %s && tetgen -dQ closed.smesh > tetgen-d.log 2>&1", dir);
    run(command); /* exits non-zero when it finds intersections; the faces are in closed.1.face */
    uint32_t rows;
    snprintf(path, sizeof path, "%s/closed.1.face", dir);
    double *bad = read_table(path, 3, &rows);
    if (rows > 0) {
        uint64_t *keys = xmalloc(rows * sizeof *keys);
        for (uint32_t i = 0; i < rows; i++)
            keys[i] = face_key((uint32_t)bad[3 * i], (uint32_t)bad[3 * i + 1], (uint32_t)bad[3 * i + 2]);
        qsort(keys, rows, sizeof *keys, compare_u64);
        for (uint32_t f = 0; f < s.nt; f++) {
            uint64_t key = face_key(s.t[3 * f], s.t[3 * f + 1], s.t[3 * f + 2]);
            skip[f] = bsearch(&key, keys, rows, sizeof key, compare_u64) != NULL;
            info->removed += skip[f];
        }
        free(keys);
    }
    free(bad);
    snprintf(path, sizeof path, "%s/kept.smesh", dir);
    write_smesh(path, &s, skip);
    free(skip);
    snprintf(command, sizeof command, "cd %s && tetgen -pYcQ kept.smesh > tetgen-p.log 2>&1", dir);
    int ok = run(command);
    info->tetgen_wall = now() - w0;
    snprintf(path, sizeof path, "%s/kept.1.node", dir);
    double *nodes = ok ? read_table(path, 3, &info->nodes) : NULL;
    snprintf(path, sizeof path, "%s/kept.1.ele", dir);
    double *tets = ok ? read_table(path, 4, &info->hull_tets) : NULL;
    if (!ok || nodes == NULL || tets == NULL) {
        printf("tetgen -pYcQ failed on %s (see %s/tetgen-p.log)\n", tg->name, dir);
        free(nodes), free(tets), free(s.p), free(s.t);
        return NULL;
    }
    info->steiner = info->nodes - s.nv;
    ray_grid grid;
    ray_grid_build(&grid, &s);
    uint64_t *edges = xmalloc(6 * (size_t)info->hull_tets * sizeof *edges);
    uint64_t *faces = xmalloc(4 * (size_t)info->hull_tets * sizeof *faces);
    size_t ne = 0, nf = 0;
    for (uint32_t i = 0; i < info->hull_tets; i++) {
        uint32_t v[4];
        double c[3] = {0, 0, 0};
        for (int k = 0; k < 4; k++) {
            v[k] = (uint32_t)tets[4 * (size_t)i + k];
            for (int d = 0; d < 3; d++)
                c[d] += nodes[3 * (size_t)v[k] + d] / 4;
        }
        if (!ray_inside(&grid, &s, c))
            continue;
        info->tets++;
        for (int a = 0; a < 4; a++) {
            faces[nf++] = face_key(v[(a + 1) % 4], v[(a + 2) % 4], v[(a + 3) % 4]);
            for (int b = a + 1; b < 4; b++)
                edges[ne++] = v[a] < v[b] ? (uint64_t)v[a] << 32 | v[b] : (uint64_t)v[b] << 32 | v[a];
        }
    }
    qsort(edges, ne, sizeof *edges, compare_u64);
    qsort(faces, nf, sizeof *faces, compare_u64);
    for (size_t i = 0; i < nf; i++)
        info->faces += i == 0 || faces[i] != faces[i - 1];
    uint32_t *pairs = xmalloc(2 * ne * sizeof *pairs + 1);
    for (size_t i = 0; i < ne; i++) {
        if (i > 0 && edges[i] == edges[i - 1])
            continue;
        info->edges++;
        uint32_t a = (uint32_t)(edges[i] >> 32), b = (uint32_t)edges[i];
        const double *p = s.p + 3 * (size_t)a, *q = s.p + 3 * (size_t)(b < s.nv ? b : a);
        if (b >= s.nv) { /* a < b: the larger end decides */
            info->to_steiner++;
            continue;
        }
        if (b > CLOSED_LAST) {
            info->to_cap++;
            continue;
        }
        if (p[0] == q[0] && p[1] == q[1] && p[2] == q[2]) {
            info->coincident++;
            continue;
        }
        pairs[2 * info->pairs] = a, pairs[2 * info->pairs + 1] = b;
        info->pairs++;
    }
    free(edges), free(faces), free(nodes), free(tets), free(grid.first), free(grid.tri), free(s.p), free(s.t);
    return pairs;
}

typedef struct {
    double build, assemble, solve; /* wall seconds of the fastest run's steps */
} tet_times;

/* The volumetric whole set: tet_pairs (both TetGen runs, classification), the pairs as host edges,
 * assembly and factorization, all shapes solved (closing-relative) into `out`. TetGen's CPU time is
 * counted. Returns the solver, or NULL when TetGen failed. */
static vebs_solver *tets_whole_set(const template_set *t, const target *tg, const char *dir, double *out,
                                   tet_info *info, timing *best, tet_times *split, int run)
{
    double w0 = now(), c0 = cpu_now() + children_cpu();
    uint32_t *pairs = tet_pairs(tg, dir, info);
    if (pairs == NULL)
        return NULL;
    vebs_vedges *tet;
    check(vebs_vedges_from_pairs(g_ctx, tg->mesh, pairs, info->pairs, &tet), "tet pairs");
    free(pairs);
    double w1 = now();
    vebs_solver *solver = make_solver(t, tg, tet); /* copies the edges */
    vebs_vedges_destroy(tet);
    double w2 = now();
    solve_all(solver, t, VEBS_VE_MODE_CLOSING_RELATIVE, out);
    double w3 = now();
    if (run == 0 || w3 - w0 < best->wall)
        split->build = w1 - w0, split->assemble = w2 - w1, split->solve = w3 - w2;
    keep_fastest(best, w3 - w0, cpu_now() + children_cpu() - c0, run);
    return solver;
}

static void table_volumetric(const template_set *t, const target *tg, penetration *pen, double *out)
{
    printf("\n== Table 5: volumetric baseline on %s (load %.1f)\n", tg->name, load_average());
    char dir[] = "/tmp/bench_paper.XXXXXX";
    if (mkdtemp(dir) == NULL) {
        perror("mkdtemp");
        return;
    }
    /* The virtual edges' whole set, then the tets', back to back, RUNS times: the ratio of the fastest
     * runs is the figure. Both solve in the same mode (closing-relative). */
    timing edges_best = {0, 0}, tets_best = {0, 0};
    tet_times split = {0, 0, 0};
    tet_info info;
    int64_t ve_edges;
    vebs_solver *solver = NULL;
    for (int run = 0; run < RUNS; run++) {
        vebs_vedges *ve;
        double thin;
        vebs_solver_destroy(solver);
        solver = edges_whole_set(t, tg, -1, out, &ve, &thin, &edges_best, run);
        check(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &ve_edges), "count");
        vebs_solver_destroy(solver);
        vebs_vedges_destroy(ve);
        solver = tets_whole_set(t, tg, dir, out, &info, &tets_best, &split, run);
        if (solver == NULL) {
            printf("(no volumetric result for %s; files left in %s)\n", tg->name, dir);
            return;
        }
    }
    int64_t nonzeros;
    check(vebs_solver_get_i64(solver, VEBS_SOLVER_NONZERO_COUNT, &nonzeros), "nonzeros");
    printf("closed surface      welded component 0-%u: %u boundary loop(s) of %u vertices capped by a centroid fan"
           " (eyes and mouth are closed pockets already); %u self-intersecting faces left out for TetGen\n",
           CLOSED_LAST, info.loops, info.loop_vertices, info.removed);
    printf("tetgen -pYcQ        %u nodes (%u interior Steiner points), %u tets in the hull, %u inside; %.3f s"
           " for both tetgen runs\n",
           info.nodes, info.steiner, info.hull_tets, info.tets, info.tetgen_wall);
    printf("structure           inside tets: %u faces, %u edges; %u edges fed as host pairs against %lld virtual"
           " edges (left out: %u to a cap centroid, %u to a Steiner point, %u with coincident ends); factor %lld"
           " nonzeros\n",
           info.faces, info.edges, info.pairs, (long long)ve_edges, info.to_cap, info.to_steiner, info.coincident,
           (long long)nonzeros);
    printf("whole set, 57       fastest of %d: virtual edges %.3f s [%.3f] = %.4f s a shape; tets %.3f s [%.3f] ="
           " %.4f s a shape (tetgen+classify %.3f, assemble %.3f, solve %.3f): ratio %.1f wall, %.1f CPU (tetgen's"
           " included)\n",
           RUNS, edges_best.wall, edges_best.cpu, edges_best.wall / t->count, tets_best.wall, tets_best.cpu,
           tets_best.wall / t->count, split.build, split.assemble, split.solve, tets_best.wall / edges_best.wall,
           tets_best.cpu / edges_best.cpu);
    printf("paper: about 200,000 tet faces for a 20,000-vertex face against < 1,000 virtual edges; 29.6 s against"
           " 10.4 s a blendshape\n");
    print_score_header();
    score closing, gradient;
    score_results(t, tg, pen, out, &closing);
    solve_all(solver, t, VEBS_VE_MODE_GRADIENT, out);
    score_results(t, tg, pen, out, &gradient);
    print_score(t, "tets, gradient", info.pairs, &gradient);
    print_score(t, "tets, closing-rel.", info.pairs, &closing);
    vebs_solver_destroy(solver);
    char command[4200];
    snprintf(command, sizeof command, "rm -rf %s", dir); /* the folder mkdtemp made above */
    if (getenv("BENCH_PAPER_KEEP"))
        printf("TetGen's files kept in %s (BENCH_PAPER_KEEP is set)\n", dir);
    else
        run(command);
}

int main(int argc, char **argv)
{
    const char *ict;
    char parts[4096];
    if (!ict_arguments(argc, argv, &ict, parts, sizeof parts))
        return 2;
    double w_start = now(), c_start = cpu_now();
    check(vebs_context_create(&g_ctx), "context");
    check(vebs_context_set_i32(g_ctx, VEBS_CONTEXT_THREADS, 0), "threads");
    template_set t;
    load_template(g_ctx, ict, parts, &t);
    penetration pen;
    penetration_init(&pen, &t);
    const char *names[2] = {"thin_cheek_a", "identity_b"};
    target targets[2];
    for (int i = 0; i < 2; i++)
        target_load(&targets[i], &t, ict, names[i]);
    printf("loaded the ICT template (%u vertices, %u triangles, %u shapes) and two targets in %.2f s (load %.1f)\n",
           t.n, t.m, t.count, now() - w_start, load_average());
    double *out = xmalloc(3 * (size_t)t.n * t.count * sizeof *out);
    table_density(&t, &targets[0], &pen, out);
    for (int i = 0; i < 2; i++)
        table_regions(&t, &targets[i], &pen, out);
    if (!run("command -v tetgen > /dev/null 2>&1"))
        printf("\n== Table 5: skipped, no `tetgen` program on the PATH (Debian: apt-get install tetgen)\n");
    else
        for (int i = 0; i < 2; i++)
            table_volumetric(&t, &targets[i], &pen, out);
    printf("\nbench_paper: %.1f s wall [%.1f s CPU], load %.1f at the end\n", now() - w_start, cpu_now() - c_start,
           load_average());
    free(out);
    for (int i = 0; i < 2; i++)
        target_free(&targets[i]);
    penetration_free(&pen, t.count);
    free_template(&t);
    vebs_context_destroy(g_ctx);
    return 0;
}
