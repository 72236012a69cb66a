/* Virtual-edge detection (Li, Shen and Liu 2023): the candidates of every vertex by a Euclidean grid
 * search and a bounded Dijkstra, the k nearest kept; and the estimates of the threshold tau_d. */
#include "base/parallel.h"
#include "geometry/geodesic.h"
#include "geometry/spatial_grid.h"
#include "vedges/vedges.h"

#include <math.h>
#include <string.h>

/* ---- detection ----------------------------------------------------------------------------------- */

/* Candidates of vertex i: every j != i with 0 < d_ij < tau_d and g_ij > tau_f d_ij, where d is the
 * Euclidean distance and g the edge-path distance (infinite across components; with
 * VEBS_VE_CROSS_COMPONENTS = 0 such pairs are not candidates at all). Each vertex keeps its k nearest
 * candidates (ties by index); the set is the union of the kept pairs.
 *
 * Per vertex: the Euclidean neighbours N(i) = {j : 0 < d_ij < tau_d} come from a uniform grid and are
 * taken nearest first, by (d, index). A Dijkstra from i runs only until every neighbour
 * it still needs is decided:
 *   - j in another component: a candidate at once;
 *   - j reached by a path no longer than tau_f d_ij (settled, or queued with that tentative distance,
 *     an upper bound on g_ij): not a candidate;
 *   - j settled with g_ij > tau_f d_ij: a candidate;
 *   - the front R (every unsettled vertex is at least R away) passes tau_f d_ij: g_ij >= R > tau_f d_ij,
 *     so j is a candidate whether it is settled later or never.
 * Neighbours are decided in (d, index) order, so the search stops as soon as k candidates are known,
 * or when the whole list is decided; and nothing beyond tau_f * tau_d is ever queued (anything not
 * reached by then has g > tau_f * d for every neighbour). */

typedef struct {
    double d;
    uint32_t v;
} neighbour;

static int neighbour_less(const neighbour *a, const neighbour *b)
{
    return a->d < b->d || (a->d == b->d && a->v < b->v);
}

/* Neighbours in (d, index) order without sorting them all: a counting sort into BUCKETS buckets by d
 * (monotone in d), each bucket then put in order by insertion only when the search first reaches it.
 * Most searches stop after a few of the nearest neighbours (k candidates found), and a bucket holds a
 * handful of the hundreds of neighbours a ball holds around teeth and eyes at tau_d = 1.5 cm. */
#define BUCKETS 64

static void insertion_sort(neighbour *a, uint32_t n)
{
    for (uint32_t i = 1; i < n; i++) {
        neighbour x = a[i];
        uint32_t j = i;
        while (j > 0 && neighbour_less(&x, &a[j - 1])) {
            a[j] = a[j - 1];
            j--;
        }
        a[j] = x;
    }
}

typedef struct {
    vebs__geodesic geo;
    uint32_t capacity;
    uint32_t *ids;
    double *distance;
    neighbour *gathered, *ordered;    /* a shell's neighbours as found, and bucketed */
    uint32_t bucket_start[BUCKETS + 1]; /* bucket b is ordered[bucket_start[b] .. bucket_start[b + 1]) */
} detect_scratch;

typedef struct {
    const vebs_vedges *ve;
    const vebs__grid *grid; /* the vertices that may be endpoints */
    detect_scratch *scratch; /* one per worker */
    uint32_t k;
    uint32_t *kept;         /* k per vertex */
    double *kept_distance;  /* k per vertex */
    uint8_t *kept_count;    /* per vertex */
    uint32_t done;          /* atomic: vertices finished */
    int32_t stop;           /* atomic: 1 after cancellation or failure */
    int32_t status;         /* written by worker 0 (cancellation) or the first failing worker */
    uint64_t examined;      /* atomic: Euclidean neighbours gathered by all searches (for the log) */
    uint64_t settled;       /* atomic: vertices settled by all searches (for the log) */
} detect_job;

static int grow_scratch(vebs_context *ctx, detect_scratch *s, uint32_t needed)
{
    uint32_t capacity = s->capacity ? s->capacity : 256;
    while (capacity < needed)
        capacity = capacity > UINT32_MAX / 2 ? needed : 2 * capacity;
    uint32_t *ids = vebs__realloc(ctx, s->ids, (size_t)capacity * sizeof *ids);
    if (ids)
        s->ids = ids;
    double *distance = vebs__realloc(ctx, s->distance, (size_t)capacity * sizeof *distance);
    if (distance)
        s->distance = distance;
    neighbour *gathered = vebs__realloc(ctx, s->gathered, (size_t)capacity * sizeof *gathered);
    if (gathered)
        s->gathered = gathered;
    neighbour *ordered = vebs__realloc(ctx, s->ordered, (size_t)capacity * sizeof *ordered);
    if (ordered)
        s->ordered = ordered;
    if (!ids || !distance || !gathered || !ordered)
        return 0;
    s->capacity = capacity;
    return 1;
}

/* The neighbours of shell [inner, outer) of vertex i into the scratch buckets; returns their count,
 * or UINT32_MAX when the scratch could not grow. */
static uint32_t shell_neighbours(const detect_job *job, detect_scratch *s, uint32_t i, double inner, double outer)
{
    const vebs_vedges *ve = job->ve;
    const uint32_t *component = ve->mesh->topo->components;
    const double *q = ve->mesh->positions + 3 * (size_t)i;
    uint32_t found = vebs__grid_within(job->grid, q, outer, s->ids, s->distance, s->capacity);
    if (found > s->capacity) {
        if (!grow_scratch(ve->base.ctx, s, found))
            return UINT32_MAX;
        found = vebs__grid_within(job->grid, q, outer, s->ids, s->distance, s->capacity);
    }
    uint32_t m = 0, *start = s->bucket_start;
    double scale = BUCKETS / (outer - inner);
    memset(start, 0, sizeof s->bucket_start);
    for (uint32_t a = 0; a < found; a++) {
        double d = s->distance[a];
        uint32_t j = s->ids[a];
        if (d > 0 && d >= inner && (ve->cross_components || component[j] == component[i])) {
            s->gathered[m++] = (neighbour){d, j};
            uint32_t b = (uint32_t)((d - inner) * scale);
            start[(b < BUCKETS ? b : BUCKETS - 1) + 1]++;
        }
    }
    for (uint32_t b = 0; b < BUCKETS; b++)
        start[b + 1] += start[b];
    uint32_t fill[BUCKETS];
    memcpy(fill, start, sizeof fill);
    for (uint32_t a = 0; a < m; a++) {
        uint32_t b = (uint32_t)((s->gathered[a].d - inner) * scale);
        s->ordered[fill[b < BUCKETS ? b : BUCKETS - 1]++] = s->gathered[a];
    }
    return m;
}

/* The k nearest candidates of vertex i into job->kept; returns 0 when scratch could not grow.
 * Neighbours are gathered in shells of radius tau_d/4, tau_d/2 and tau_d: around eyes and teeth a
 * ball of tau_d holds hundreds of vertices of other layers, and the k nearest candidates are usually
 * known within the first shell. The shells partition [0, tau_d), so the decisions are those of one
 * search over all neighbours in (d, index) order. */
static int detect_vertex(detect_job *job, detect_scratch *s, uint32_t i, uint64_t *examined, uint64_t *settled)
{
    const vebs_vedges *ve = job->ve;
    const uint32_t *component = ve->mesh->topo->components;
    uint32_t ci = component[i], k = job->k, kept = 0;
    uint32_t *out = job->kept + (size_t)i * k;
    double *out_distance = job->kept_distance + (size_t)i * k;
    double tau_f = ve->tau_f, inner = 0;
    int searching = 0; /* the Dijkstra from i is started when a neighbour first needs it */
    for (int shell = 0; shell < 3 && kept < k; shell++) {
        double outer = shell == 2 ? ve->tau_d : ldexp(ve->tau_d, shell - 2);
        uint32_t m = shell_neighbours(job, s, i, inner, outer);
        if (m == UINT32_MAX)
            return 0;
        *examined += m;
        inner = outer;
        uint32_t next = 0, bucket = 0; /* the nearest undecided neighbour; buckets below are in order */
        for (;;) {
            while (next < m && kept < k) {
                while (next == s->bucket_start[bucket]) { /* entering a bucket: order it */
                    insertion_sort(s->ordered + next, s->bucket_start[bucket + 1] - next);
                    bucket++;
                }
                const neighbour nb = s->ordered[next];
                double limit = tau_f * nb.d;
                int candidate = 1;
                if (component[nb.v] == ci) {
                    if (!searching) {
                        vebs__geodesic_start(&s->geo, i, tau_f * ve->tau_d);
                        searching = 1;
                    }
                    if (vebs__geodesic_reached(&s->geo, nb.v) <= limit)
                        candidate = 0; /* a path no longer than tau_f d is known (settled or queued) */
                    else if (vebs__geodesic_settled(&s->geo, nb.v) == INFINITY &&
                             !(vebs__geodesic_front(&s->geo) > limit))
                        break; /* undecided: the search must go on */
                }
                if (candidate) {
                    out[kept] = nb.v;
                    out_distance[kept++] = nb.d;
                }
                next++;
            }
            if (next == m || kept == k)
                break;
            vebs__geodesic_settle(&s->geo);
        }
    }
    if (searching)
        *settled += s->geo.settled_count;
    job->kept_count[i] = (uint8_t)kept;
    return 1;
}

static void detect_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    detect_job *job = arg;
    detect_scratch *s = &job->scratch[worker];
    uint64_t examined = 0, settled = 0;
    for (uint32_t a = begin; a < end; a++) {
        if (__atomic_load_n(&job->stop, __ATOMIC_RELAXED))
            return;
        if (!detect_vertex(job, s, job->grid->ids[a], &examined, &settled)) {
            if (__atomic_exchange_n(&job->stop, 1, __ATOMIC_ACQ_REL) == 0)
                job->status = VEBS_ERROR_OUT_OF_MEMORY;
            return;
        }
    }
    __atomic_fetch_add(&job->examined, examined, __ATOMIC_RELAXED);
    __atomic_fetch_add(&job->settled, settled, __ATOMIC_RELAXED);
    uint32_t done = __atomic_add_fetch(&job->done, end - begin, __ATOMIC_RELAXED);
    /* Worker 0 is the calling thread: the only one that may call the host's progress hook. */
    if (worker == 0 && vebs__progress(job->ve->base.ctx, VEBS_STAGE_DETECT, (double)done / job->grid->count) != VEBS_OK)
        if (__atomic_exchange_n(&job->stop, 1, __ATOMIC_ACQ_REL) == 0)
            job->status = VEBS_ERROR_CANCELLED;
}

/* The vertices that may be endpoints: the mask's, or all. */
static int32_t endpoint_grid(const vebs_vedges *ve, vebs__grid *grid)
{
    uint32_t n = ve->mesh->topo->vertex_count, count = 0;
    uint32_t *ids = vebs__malloc_array(ve->base.ctx, n, sizeof *ids);
    if (ids == NULL)
        return vebs__out_of_memory("the detection grid");
    for (uint32_t v = 0; v < n; v++)
        if (ve->mask == NULL || ve->mask[v])
            ids[count++] = v;
    /* Processing vertices in the grid's cell order keeps neighbouring searches in cache. */
    int32_t status = vebs__grid_build(ve->base.ctx, ve->mesh->positions, ids, count, ve->tau_d / 2, grid);
    vebs__free(ve->base.ctx, ids);
    return status;
}

/* Per-vertex kept candidates to CSR partner lists. */
static int32_t kept_to_lists(const detect_job *job, uint32_t n, uint32_t **start_out, uint32_t **list_out,
                             double **distance_out)
{
    vebs_context *ctx = job->ve->base.ctx;
    uint32_t *start = vebs__malloc_array(ctx, (size_t)n + 1, sizeof *start);
    if (start == NULL)
        return vebs__out_of_memory("virtual-edge lists");
    start[0] = 0;
    for (uint32_t v = 0; v < n; v++)
        start[v + 1] = start[v] + job->kept_count[v];
    uint32_t *list = vebs__malloc_array(ctx, start[n], sizeof *list);
    double *distance = vebs__malloc_array(ctx, start[n], sizeof *distance);
    if (!list || !distance) {
        vebs__free(ctx, start), vebs__free(ctx, list), vebs__free(ctx, distance);
        return vebs__out_of_memory("virtual-edge lists");
    }
    for (uint32_t v = 0; v < n; v++) {
        memcpy(list + start[v], job->kept + (size_t)v * job->k, job->kept_count[v] * sizeof *list);
        memcpy(distance + start[v], job->kept_distance + (size_t)v * job->k, job->kept_count[v] * sizeof *distance);
    }
    *start_out = start, *list_out = list, *distance_out = distance;
    return VEBS_OK;
}

VEBS_API int32_t vebs_vedges_detect(vebs_vedges *ve)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    vebs_context *ctx = ve->base.ctx;
    const vebs_mesh *mesh = ve->mesh;
    uint32_t n = mesh->topo->vertex_count;
    int32_t status = vebs__progress(ctx, VEBS_STAGE_DETECT, 0);
    if (status != VEBS_OK)
        return status;
    detect_job job = {.ve = ve, .k = (uint32_t)ve->per_vertex};
    vebs__grid grid = {0};
    double *length = NULL;
    uint32_t workers = 0, *start = NULL, *list = NULL, *pairs = NULL, count = 0;
    double *list_distance = NULL, *lengths = NULL;
    job.kept = vebs__malloc_array(ctx, (size_t)n * job.k, sizeof *job.kept);
    job.kept_distance = vebs__malloc_array(ctx, (size_t)n * job.k, sizeof *job.kept_distance);
    job.kept_count = vebs__calloc(ctx, n, 1);
    if (!job.kept || !job.kept_distance || !job.kept_count) {
        status = vebs__out_of_memory("virtual-edge detection");
        goto done;
    }
    if ((status = endpoint_grid(ve, &grid)) != VEBS_OK || (status = vebs__edge_lengths(ctx, mesh, &length)) != VEBS_OK)
        goto done;
    job.grid = &grid;
    const uint32_t grain = 64;
    uint32_t wanted = vebs__parallel_workers(ctx, grid.count, grain);
    job.scratch = vebs__calloc(ctx, wanted, sizeof *job.scratch);
    if (job.scratch == NULL) {
        status = vebs__out_of_memory("detection scratch");
        goto done;
    }
    for (; workers < wanted; workers++)
        if ((status = vebs__geodesic_init(ctx, mesh, length, &job.scratch[workers].geo)) != VEBS_OK ||
            !grow_scratch(ctx, &job.scratch[workers], 256)) {
            workers++;
            status = status != VEBS_OK ? status : vebs__out_of_memory("detection scratch");
            goto done;
        }
    vebs__parallel_for(ctx, grid.count, grain, detect_range, &job);
    if (job.stop) {
        /* The cancelling progress call set its own message on this thread. */
        status = job.status == VEBS_ERROR_CANCELLED ? VEBS_ERROR_CANCELLED
                                                    : vebs__out_of_memory("neighbour lists during detection");
        goto done;
    }
    vebs__log(ctx, VEBS_LOG_DEBUG,
              "virtual-edge detection: %u vertices searched, %llu Euclidean neighbours examined, %llu settled by "
              "Dijkstra", grid.count, (unsigned long long)job.examined, (unsigned long long)job.settled);
    if ((status = kept_to_lists(&job, n, &start, &list, &list_distance)) != VEBS_OK ||
        (status = vebs__vedges_thin_lists(ctx, mesh, start, list, list_distance, 0, &pairs, &lengths, &count)) !=
            VEBS_OK)
        goto done;
    status = vebs__progress(ctx, VEBS_STAGE_DETECT, 1);
    if (status == VEBS_OK) {
        status = vebs__vedges_set_detected(ve, start, list, list_distance, pairs, lengths, count);
        start = list = pairs = NULL;
        list_distance = lengths = NULL;
    }
done:
    for (uint32_t w = 0; w < workers; w++) {
        vebs__geodesic_free(&job.scratch[w].geo);
        vebs__free(ctx, job.scratch[w].ids);
        vebs__free(ctx, job.scratch[w].distance);
        vebs__free(ctx, job.scratch[w].gathered);
        vebs__free(ctx, job.scratch[w].ordered);
    }
    vebs__free(ctx, job.scratch);
    vebs__free(ctx, job.kept);
    vebs__free(ctx, job.kept_distance);
    vebs__free(ctx, job.kept_count);
    vebs__free(ctx, length);
    vebs__grid_free(&grid);
    vebs__free(ctx, start);
    vebs__free(ctx, list);
    vebs__free(ctx, list_distance);
    vebs__free(ctx, pairs);
    vebs__free(ctx, lengths);
    return status;
}

/* ---- threshold estimates ------------------------------------------------------------------------- */

/* The paper's workflow: the user picks a vertex on each side of the thinnest region to protect;
 * tau_d = 1.25 |a - b| leaves a margin so that pairs a little farther apart than the pick still count. */
VEBS_API int32_t vebs_vedges_estimate_tau_d(const vebs_mesh *mesh, uint32_t vertex_a, uint32_t vertex_b,
                                            double *tau_d)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(tau_d);
    uint32_t n = mesh->topo->vertex_count;
    if (vertex_a >= n || vertex_b >= n)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vertices %u and %u were picked, but the mesh has %u vertices",
                          vertex_a, vertex_b, n);
    double d = vebs__vertex_distance(mesh->positions, vertex_a, vertex_b);
    if (d == 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vertices %u and %u are at the same position: pick one vertex on each side of the "
                          "thin region", vertex_a, vertex_b);
    *tau_d = 1.25 * d;
    return VEBS_OK;
}

/* Automatic rule: tau_d = max(D / 32, 4 h), D the bounding-box diagonal and h the mean edge length.
 * D / 32 is the scale term: the thin regions of a face (cheek wall against the mouth cavity, eyelids,
 * nostril walls) are about a thirtieth of a head's size or less, in any unit (1.49 cm on the ICT
 * head's 47.5 cm diagonal), and it does not change when the same face is remeshed finer. 4 h is the
 * density floor: the partner of a vertex on the facing layer may sit up to about an edge length to
 * the side, so the ball must span a few edges to reach it on a coarse mesh. */
VEBS_API int32_t vebs_vedges_estimate_tau_d_auto(const vebs_mesh *mesh, double *tau_d)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(tau_d);
    double diagonal = 0;
    for (int c = 0; c < 3; c++)
        diagonal += (mesh->bounds_max[c] - mesh->bounds_min[c]) * (mesh->bounds_max[c] - mesh->bounds_min[c]);
    diagonal = sqrt(diagonal);
    double estimate = fmax(diagonal / 32, 4 * mesh->mean_edge_length);
    if (!(estimate > 0))
        return vebs__fail(VEBS_ERROR_EMPTY, "the mesh has no extent (all vertices coincide): no scale for tau_d");
    *tau_d = estimate;
    return VEBS_OK;
}
