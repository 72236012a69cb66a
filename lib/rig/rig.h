/* Example-based facial rigging (Li, Weise and Pauly 2010) on the transfer solver: the handle, and the
 * blendshape step's per-triangle fit, which tests compare with a direct solve. docs/rig.md states the
 * method; rig.c derives each step above its code. */
#ifndef VEBS_RIG_H
#define VEBS_RIG_H

#include "transfer/solver.h"

struct vebs_rig;

/* The elements a blendshape-step fit runs over: the target triangles (their frames, 9 entries) or
 * the solver's virtual edges (their edge vectors, 3 entries). Per element e and shape i, prior()
 * gives the template's prediction P_i of the offset from the rest and its stiffness c_i; residuals()
 * gives R_j = (example j's element) - (B0's) for every example j (column-major: entry q of example j
 * at r[q * m + j]). Elements with ok[e] == 0 are not fitted (NULL: all are). */
typedef struct vebs__rig_elements {
    uint32_t count;
    uint32_t width;
    const uint8_t *ok;
    const uint32_t *edges; /* the virtual edges' (a, b), for the edge set */
    void (*prior)(const struct vebs_rig *rig, const struct vebs__rig_elements *set, uint32_t e, uint32_t shape,
                  double *p, double *c);
    void (*residuals)(const struct vebs_rig *rig, const struct vebs__rig_elements *set, uint32_t e, double *r);
} vebs__rig_elements;

struct vebs_rig {
    vebs__object base; /* the count and the context */
    vebs_solver *solver;         /* retained: source rest A0, target rest B0, correspondence */
    const vebs_mesh **shapes;    /* retained: A_1 .. A_n */
    uint32_t shape_count;        /* n */
    const vebs_mesh **examples;  /* retained: S_1 .. S_m */
    uint32_t example_count;      /* m */
    double *initial_weights;     /* m x n, example after example */
    /* Parameters. */
    int32_t rounds, weight_norm, ve_targets, weight_fit;
    double tolerance, beta_start, beta_end, eta_start, eta_end, kappa, theta, ve_floor;
    /* Fixed at creation: local frames (geometry/local_frames.h) M(A0) of the source rest triangles, M(B0) of
     * the target rest triangles and their inverses, the target triangles the fit covers (in the
     * transfer term and with an invertible frame); per valid correspondence pair k (the solver's
     * pair_source order) the map T_k = M(A0_s)^-1 M(B0_t), or a flag for a pair whose template part
     * is the identity (an identity pair, or a source frame that cannot be inverted); and per shape and
     * source triangle whether the shape moves it (some vertex differs from A0's). */
    double *source_frames;
    double *target_frames, *target_inverses;
    uint8_t *target_ok;
    double *pair_maps;
    uint8_t *pair_identity;
    uint8_t *moving;             /* n x source triangles */
    vebs__rig_elements frames;   /* the target triangles, as fit elements */
    double *target_normals;      /* unit area-weighted vertex normals of B0 (0 for a vertex in no triangle) */
    /* Results of the last successful run (NULL before). */
    vebs_mesh **results;         /* B_1 .. B_n */
    double *weights;             /* m x n */
    int64_t rounds_run;
    double change, residual_rms;
};

/* The fit of one blendshape step: for weights W (m x n) and beta, per element the minimiser of the
 * element energy, stored compactly (rig.c explains the two forms). */
#define VEBS__RIG_PRIMAL 1 /* rows = the used shapes: their offsets D_i */
#define VEBS__RIG_DUAL 2   /* rows = the examples: Z = (I + W L^-1 W^T)^-1 (R - W P) */
typedef struct vebs__rig_fit {
    int32_t form;
    const vebs__rig_elements *set;
    uint32_t rows;        /* 0 when no shape is used */
    double beta;
    uint32_t *row_of;     /* per shape: its row (primal) or 0 (dual), UINT32_MAX when no example uses it */
    uint32_t *used;       /* the used shapes, ascending (rows of the primal form) */
    uint32_t used_count;
    /* W by shape (compressed columns): the examples j with w_ji != 0 and their weights. */
    uint32_t *column_start; /* n + 1 */
    uint32_t *column_example;
    double *column_weight;
    double *solution;     /* per element e: rows x width, column-major, at width * rows * e */
} vebs__rig_fit;

/* The prior's stiffness c = ((1 + delta) / (kappa + delta))^theta for a template change delta. */
double vebs__rig_stiffness(const vebs_rig *rig, double delta);
/* The blendshape step's fit over the elements `set` for `weights` (m x n, example after example)
 * and `beta`, on the rig context's threads. Returns VEBS_ERROR_NUMERICAL (naming the element) if a
 * per-element system is not positive definite to working precision. Free with vebs__rig_fit_free. */
int32_t vebs__rig_fit_elements(const vebs_rig *rig, const vebs__rig_elements *set, const double *weights,
                               double beta, vebs__rig_fit *fit);
/* The same over the target triangles' frames (rig->frames). */
int32_t vebs__rig_fit_frames(const vebs_rig *rig, const double *weights, double beta, vebs__rig_fit *fit);
void vebs__rig_fit_free(const vebs_rig *rig, vebs__rig_fit *fit);
/* The fitted offset D_i of shape `shape` on element `e` (width values; a frame's row-major), for an
 * element the fit covers (ok). */
void vebs__rig_offset(const vebs_rig *rig, const vebs__rig_fit *fit, uint32_t e, uint32_t shape, double *d);
/* The virtual edges of the rig's solver as fit elements (rig_edges.c): the prior is the solver mode's
 * target from the template shape, as in the transfer. The solver must be assembled. */
void vebs__rig_edge_elements(const vebs_rig *rig, vebs__rig_elements *set);
/* The rebuild's virtual-edge offsets g_e - e0 (3 per system edge) of shape `shape` from the edge fit:
 * the fitted offset kept above the floor (rig->ve_floor) for a shape some example uses, the prior
 * otherwise. */
void vebs__rig_edge_targets(const vebs_rig *rig, const vebs__rig_fit *fit, uint32_t shape, double *offsets);
/* The weight step (rig_weights.c) for the current blendshapes `shapes` (n, B0's topology) and `eta`
 * (with VEBS_RIG_FIT_ANCHORED over the shapes an example's guess has nonzero only): replaces
 * `weights` (m x n, example after example; also the warm start) by the minimisers and puts the
 * largest change in *change. On failure `weights` may be partly replaced. */
int32_t vebs__rig_weight_step(const vebs_rig *rig, const vebs_mesh *const *shapes, double eta, double *weights,
                              double *change);
/* VEBS_RIG_FIT_ANCHORED's anchor (rig_weights.c): each shape's weights divided by its scale s_i against
 * the template shape's displacement carried to the target (the correspondence's points, the solver's
 * alignment) over the vertices, capped at 1. Fails only for want of memory. */
int32_t vebs__rig_anchor_weights(const vebs_rig *rig, const vebs_mesh *const *shapes, double *weights);

#endif
