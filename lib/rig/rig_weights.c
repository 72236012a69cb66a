/* Example-based rigging's weight step: per example j, the weights w_j in [0, 1]^n minimising
 *
 *     E_j(w) = || S_j - B0 - sum_i w_i (B_i - B0) ||_N^2  +  eta || w - w_j(initial) ||^2
 *
 * for the current blendshapes B_i, where the norm N of a displacement field x over the target's
 * vertices is one of
 *
 *     edges (VEBS_RIG_NORM_EDGES, default):  ||x||^2 = sum over mesh edges (a, b) of |x_b - x_a|^2 / h^2
 *     vertices (VEBS_RIG_NORM_VERTICES):      ||x||^2 = sum over vertices v of |x_v|^2 / h^2
 *
 * with h the target's mean edge length, so that E_j has no unit and eta weighs the same whatever the
 * mesh's unit. The edge norm measures how a shape changes the mesh's edges (a discrete Dirichlet norm
 * of the displacement) and is blind to a translation of a whole part; the vertex norm is the plain
 * distance. The rig defaults to edges because the blendshapes it fits weights to are transfers of
 * the template: their errors are smooth, spread drifts (a jaw whose rotation lands a little off moves
 * every vertex below the mouth), which the vertex norm counts in full and then explains with small
 * shapes that move the same region (docs/rig.md has the figures on the ICT head).
 *
 * Both norms are sums over rows r (an edge or a vertex) of |L_r x|^2 / h^2, with L_r x = x_b - x_a or
 * x_v. With o_ir = L_r (B_i - B0) and y_jr = L_r (S_j - B0) (3-vectors), E_j expands to
 *
 *     E_j(w) = w^T G w - 2 w^T p_j + eta |w - w_j(initial)|^2 + const,
 *     G_ik = sum_r o_ir . o_kr / h^2,    p_ij = sum_r o_ir . y_jr / h^2,
 *
 * whose minimiser over the box is numeric/bounded_lsq.h's problem with H = G + eta I and the linear term
 * c = p_j + eta w_j(initial), solved exactly (active set), warm-started at the current weights. With
 * VEBS_RIG_FIT_ANCHORED the weights of the shapes example j's guess leaves at 0 stay 0 (the host said
 * which expressions the example shows): the same problem over the guess's nonzeros K alone, G_KK and
 * c_K (an example whose guess is all 0 is fitted over every shape). Otherwise a small shape takes up
 * what the large ones miss, with a weight the truth does not have.
 * G (n x n) and P (n x m) are sums over the rows: the rows are cut into fixed blocks of ROW_BLOCK,
 * each block's part of G and P is one BLAS dsyrk and one dgemm on a packed block of the o and y, the
 * blocks run on the context's threads and their parts are added in block order, so the sums do not
 * depend on the thread count. */
#include "base/parallel.h"
#include "numeric/bounded_lsq.h"
#include "rig/rig.h"

#include <cblas.h>

#include <math.h>
#include <string.h>

/* Rows per block: a packed block of the n shapes and m examples takes 3 ROW_BLOCK (n + m) doubles
 * (2 MB for the ICT head's 57 shapes and 20 examples). */
#define ROW_BLOCK 1024

typedef struct {
    const vebs__topology *topo;
    int32_t norm;
    const double *b0;
    const vebs_mesh *const *shapes;   /* n current blendshapes */
    const vebs_mesh *const *examples; /* m examples */
    uint32_t n, m, rows;
    double *block_gram;     /* per block: n x n (upper triangle, column-major) */
    double *block_products; /* per block: n x m, column-major */
    double *packed;         /* per worker: 3 ROW_BLOCK x (n + m), column-major */
} weight_job;

/* L_r (x - B0) of row r into out[3]. */
static void row_offset(const weight_job *job, const double *x, uint32_t r, double *out)
{
    if (job->norm == VEBS_RIG_NORM_VERTICES) {
        for (int c = 0; c < 3; c++)
            out[c] = x[3 * (size_t)r + c] - job->b0[3 * (size_t)r + c];
        return;
    }
    size_t a = 3 * (size_t)job->topo->edges[2 * (size_t)r], b = 3 * (size_t)job->topo->edges[2 * (size_t)r + 1];
    for (int c = 0; c < 3; c++)
        out[c] = (x[b + c] - x[a + c]) - (job->b0[b + c] - job->b0[a + c]);
}

static void block_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const weight_job *job = arg;
    uint32_t n = job->n, m = job->m;
    double *packed = job->packed + (size_t)worker * 3 * ROW_BLOCK * (n + m);
    for (uint32_t block = begin; block < end; block++) {
        uint32_t first = block * ROW_BLOCK;
        uint32_t count = job->rows - first < ROW_BLOCK ? job->rows - first : ROW_BLOCK;
        int k = (int)(3 * count); /* the rows of the packed block, also its leading dimension */
        /* Column i (< n): shape i's rows; column n + j: example j's. */
        for (uint32_t col = 0; col < n + m; col++) {
            const double *x = col < n ? job->shapes[col]->positions : job->examples[col - n]->positions;
            double *column = packed + (size_t)col * 3 * count;
            for (uint32_t r = 0; r < count; r++)
                row_offset(job, x, first + r, column + 3 * (size_t)r);
        }
        cblas_dsyrk(CblasColMajor, CblasUpper, CblasTrans, (int)n, k, 1.0, packed, k, 0.0,
                    job->block_gram + (size_t)block * n * n, (int)n);
        cblas_dgemm(CblasColMajor, CblasTrans, CblasNoTrans, (int)n, (int)m, k, 1.0, packed, k,
                    packed + (size_t)n * 3 * count, k, 0.0, job->block_products + (size_t)block * n * m, (int)n);
    }
}

int32_t vebs__rig_weight_step(const vebs_rig *rig, const vebs_mesh *const *shapes, double eta, double *weights,
                              double *change)
{
    vebs_context *ctx = rig->base.ctx;
    const vebs_mesh *b0 = vebs__solver_target(rig->solver);
    uint32_t n = rig->shape_count, m = rig->example_count;
    weight_job job = {b0->topo, rig->weight_norm, b0->positions, shapes, rig->examples, n, m, 0, NULL, NULL, NULL};
    job.rows = rig->weight_norm == VEBS_RIG_NORM_VERTICES ? b0->topo->vertex_count : b0->topo->edge_count;
    uint32_t blocks = (job.rows + ROW_BLOCK - 1) / ROW_BLOCK;
    uint32_t workers = vebs__parallel_workers(ctx, blocks, 1);
    size_t nn = (size_t)n * n, nm = (size_t)n * m;
    job.block_gram = vebs__malloc_array(ctx, blocks * nn, sizeof(double));
    job.block_products = vebs__malloc_array(ctx, blocks * nm, sizeof(double));
    job.packed = vebs__malloc_array(ctx, (size_t)workers * 3 * ROW_BLOCK, (n + m) * sizeof(double));
    double *gram = vebs__calloc(ctx, nn, sizeof *gram), *products = vebs__calloc(ctx, nm, sizeof *products);
    double *linear = vebs__malloc_array(ctx, n, sizeof *linear), *w = vebs__malloc_array(ctx, n, sizeof *w);
    void *work = vebs__malloc(ctx, vebs__bounded_lsq_work_size(n));
    uint32_t *index = vebs__malloc_array(ctx, n, sizeof *index);
    double *reduced = vebs__malloc_array(ctx, nn, sizeof *reduced);
    double *reduced_linear = vebs__malloc_array(ctx, n, sizeof *reduced_linear);
    double *reduced_w = vebs__malloc_array(ctx, n, sizeof *reduced_w);
    int32_t status = VEBS_OK;
    if (!job.block_gram || !job.block_products || !job.packed || !gram || !products || !linear || !w || !work ||
        !index || !reduced || !reduced_linear || !reduced_w)
        status = vebs__out_of_memory("the weight step");
    if (status == VEBS_OK) {
        vebs__parallel_for(ctx, blocks, 1, block_range, &job);
        double scale = 1 / (vebs__solver_mean_edge(rig->solver) * vebs__solver_mean_edge(rig->solver));
        for (uint32_t block = 0; block < blocks; block++) {
            const double *g = job.block_gram + block * nn, *p = job.block_products + block * nm;
            for (uint32_t k = 0; k < n; k++)
                for (uint32_t i = 0; i <= k; i++)
                    gram[(size_t)k * n + i] += g[(size_t)k * n + i];
            for (size_t q = 0; q < nm; q++)
                products[q] += p[q];
        }
        for (uint32_t k = 0; k < n; k++)
            for (uint32_t i = 0; i <= k; i++)
                gram[(size_t)i * n + k] = gram[(size_t)k * n + i] *= scale;
        *change = 0;
        for (uint32_t j = 0; j < m && status >= 0; j++) {
            const double *w0 = rig->initial_weights + (size_t)j * n;
            double *current = weights + (size_t)j * n;
            for (uint32_t i = 0; i < n; i++)
                linear[i] = scale * products[(size_t)j * n + i] + eta * w0[i];
            memcpy(w, current, n * sizeof *w);
            uint32_t k = 0;
            for (uint32_t i = 0; rig->weight_fit == VEBS_RIG_FIT_ANCHORED && i < n; i++)
                if (w0[i] != 0)
                    index[k++] = i;
            if (k > 0) {
                for (uint32_t a = 0; a < k; a++) {
                    for (uint32_t b = 0; b < k; b++)
                        reduced[(size_t)a * k + b] = gram[(size_t)index[a] * n + index[b]];
                    reduced_linear[a] = linear[index[a]];
                    reduced_w[a] = current[index[a]];
                }
                status = vebs__bounded_lsq_solve(k, reduced, eta, reduced_linear, reduced_w, work, NULL);
                memset(w, 0, n * sizeof *w);
                for (uint32_t a = 0; a < k; a++)
                    w[index[a]] = reduced_w[a];
            } else {
                status = vebs__bounded_lsq_solve(n, gram, eta, linear, w, work, NULL);
            }
            if (status < 0) {
                status = vebs__fail_within(status, "the weight fit of example %u%s", j,
                                           eta == 0 ? " (with eta = 0 every blendshape must change the mesh)" : "");
                break;
            }
            for (uint32_t i = 0; i < n; i++) {
                double d = fabs(w[i] - current[i]);
                *change = d > *change ? d : *change;
                current[i] = w[i];
            }
        }
    }
    vebs__free(ctx, job.block_gram);
    vebs__free(ctx, job.block_products);
    vebs__free(ctx, job.packed);
    vebs__free(ctx, gram);
    vebs__free(ctx, products);
    vebs__free(ctx, linear);
    vebs__free(ctx, w);
    vebs__free(ctx, work);
    vebs__free(ctx, index);
    vebs__free(ctx, reduced);
    vebs__free(ctx, reduced_linear);
    vebs__free(ctx, reduced_w);
    return status < 0 ? status : VEBS_OK;
}

/* The scale/weight trade and its anchor (VEBS_RIG_FIT_ANCHORED). The examples' terms of both steps do
 * not change when a shape's offset B_i - B0 is scaled by s and its weights w_ji by 1 / s; only the
 * blendshape step's prior (beta c_i, small in the last rounds) and eta's pull towards the guesses
 * tell the two apart, so a weight guessed too low stays low while its shape grows to match. After
 * every weight step but the last, each shape's scale against the template's own displacement carried
 * to the target, over the target vertices v,
 *
 *     s_i = sum_v o_iv . t_iv / sum_v |o_iv|^2,    o_iv = (B_i - B0)_v,
 *     t_iv = s R (A_i(p_v) - A0(p_v)),
 *
 * (p_v the correspondence's point of v on the source, s R the solver's alignment of the source's
 * frame onto the target's; s_i = 1 when either sum is not positive) divides its weights,
 * w_ji <- min(1, w_ji / s_i): a shape grown to twice the template's motion has its weights doubled,
 * and the next blendshape step fits it with them, back near the template's size. So a weight means
 * what it means on the template: w times the template's motion. A transfer as the reference (issue
 * 19's third pass) carries the transfer's own scale errors into the weights: the virtual edges'
 * closing-relative targets scale mouth shapes down (identity_b's mouthRollLower at 0.905 of the
 * template's motion), and plain transfer carries a brow's motion to a larger brow at 1.09
 * (docs/rig.md, fourth pass). The scale is the whole displacement's, whatever the weight step's
 * norm: the edge norm is blind to how far a part moves as a whole (a jaw, an eyeball). The last
 * weight step is not anchored, so the results are a consistent pair (the weights the step's
 * minimisers for the shapes returned). Serial sums in vertex order. */
int32_t vebs__rig_anchor_weights(const vebs_rig *rig, const vebs_mesh *const *shapes, double *weights)
{
    const vebs_solver *solver = rig->solver;
    const vebs_mesh *a0 = vebs__solver_source(solver), *b0 = vebs__solver_target(solver);
    const vebs__similarity *frame = vebs__solver_frame(solver);
    const double *R = frame->rotation;
    uint32_t n = rig->shape_count, m = rig->example_count;
    uint32_t ns = a0->topo->vertex_count, nt = b0->topo->vertex_count;
    double *d = vebs__malloc_array(rig->base.ctx, 3 * (size_t)ns, sizeof *d);
    if (d == NULL)
        return vebs__out_of_memory("the anchor's template displacement");
    for (uint32_t i = 0; i < n; i++) {
        const double *ai = rig->shapes[i]->positions, *bi = shapes[i]->positions;
        for (size_t k = 0; k < 3 * (size_t)ns; k++)
            d[k] = ai[k] - a0->positions[k];
        double along = 0, length = 0;
        for (uint32_t v = 0; v < nt; v++) {
            double p[3];
            vebs__corr_point(vebs__solver_corr(solver), d, v, p);
            for (int c = 0; c < 3; c++) {
                double t = frame->scale * (R[3 * c] * p[0] + R[3 * c + 1] * p[1] + R[3 * c + 2] * p[2]);
                double o = bi[3 * (size_t)v + c] - b0->positions[3 * (size_t)v + c];
                along += o * t, length += o * o;
            }
        }
        if (!(along > 0 && length > 0))
            continue;
        double s = along / length;
        for (uint32_t j = 0; j < m; j++) {
            double *w = weights + (size_t)j * n + i;
            *w = *w / s > 1 ? 1 : *w / s;
        }
    }
    vebs__free(rig->base.ctx, d);
    return VEBS_OK;
}
