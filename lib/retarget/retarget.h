/* Expression retargeting: a performance in the template's topology is expressed in the template's
 * blendshapes, frame by frame (the weight fit), and replayed on a target with its own blendshapes
 * (vebs_blend_shapes). See docs/retargeting.md.
 *
 * The fit of frame F, with the offsets D_i = A_i - A0 of the template shapes on the fit vertices:
 *
 *     w = argmin_{0 <= w <= 1}  || (F - A0) - D w ||^2 + lambda ||w||^2 + mu ||w - w_prev||^2
 *       = argmin  1/2 w^T (G + (lambda + mu) I) w - (D^T (F - A0) + mu w_prev)^T w,   G = D^T D.
 *
 * G is computed once per mask (BLAS dsyrk); a frame then costs one product with D^T (BLAS dgemm over
 * a block of frames, so D streams through memory once per block, not once per frame; on the host's
 * own array when it holds packed doubles, D^T (F - A0) = D^T F - D^T A0) and one small
 * bounded least-squares solve (numeric/bounded_lsq.h) warm-started from the previous frame. The first frame
 * of a sequence without a previous one has no temporal term (mu counts as 0 for it). */
#ifndef VEBS_RETARGET_H
#define VEBS_RETARGET_H

#include "geometry/mesh.h"

struct vebs_retarget {
    vebs__object base; /* the count and the context */
    const vebs_mesh *rest;      /* retained: A0 */
    const vebs_mesh **shapes;   /* retained: A_1 .. A_n */
    uint32_t shape_count;       /* n */
    uint32_t vertex_count;      /* of the template */
    uint32_t fit_count;         /* vertices in the fit (the mask's, or all) */
    uint32_t *fit_vertices;     /* their indices, ascending */
    double *basis;              /* 3 fit_count x n, column-major: column i is D_i on the fit vertices */
    double *gram;               /* n x n, both triangles: G = D^T D */
    double *rest_products;      /* n: D^T A0 when every vertex is fitted (else unused) */
    double lambda, mu;
};

/* Frames converted per block of the fit: enough that D is read once per block, few enough that the
 * block's residuals stay near the size of D. */
uint32_t vebs__retarget_block_frames(const vebs_retarget *rt);

/* The products of a block: for frames f < frame_count (frame f at byte f * frame_stride of
 * `positions`), products column f = D^T (F_f - A0) (n doubles each, in `products`): taken straight
 * from the host's array as D^T F_f - D^T A0 when the frames allow it (packed doubles, every vertex fitted), else through residual
 * columns F_f - A0 on the fit vertices (3 fit_count doubles each, in `residuals`, which may be NULL in
 * the direct case) converted on the context's threads. A non-finite fit coordinate gives
 * VEBS_ERROR_NON_FINITE naming frame (first_frame + f) and vertex. */
int32_t vebs__retarget_products(const vebs_retarget *rt, uint32_t frame_count, const void *positions,
                                uint64_t frame_stride, uint32_t stride, int32_t type, uint32_t first_frame,
                                double *residuals, double *products);

/* The solves of a block, in order: frame f's weights (n doubles at weights + f * n) from its products
 * and the weights before it (`previous`, or NULL when frame 0 has none). `work` holds
 * vebs__retarget_work_size(rt) bytes. `iterations` (may be NULL) accumulates the active-set steps.
 * Errors and warnings name the frame (first_frame + f); a warning does not stop the sequence. */
size_t vebs__retarget_work_size(const vebs_retarget *rt);
int32_t vebs__retarget_solve(const vebs_retarget *rt, uint32_t frame_count, const double *products,
                             const double *previous, double *weights, void *work, uint32_t first_frame,
                             uint64_t *iterations);

#endif
