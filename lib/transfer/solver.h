/* The transfer solver's internals, shared by assembly.c (the normal equations' matrix, once), rhs.c
 * (their right-hand side, per shape) and solver.c (the handle, its settings, and the solves).
 * docs/energy.md states the energy; the comments in assembly.c derive each term. */
#ifndef VEBS_SOLVER_H
#define VEBS_SOLVER_H

#include "corr/corr.h"
#include "geometry/similarity.h"
#include "numeric/cholmod_factor.h"

#define VEBS__SOLVER_NOT_ASSEMBLED 0
#define VEBS__SOLVER_ASSEMBLED 1
#define VEBS__SOLVER_STALE 2

/* What assembly fixes until the next assembly: the unknowns, the factorized matrix, and the data the
 * right-hand side needs that depends on the settings (pins, virtual edges, weights). */
typedef struct vebs__system {
    uint32_t unknown_count;
    uint32_t *unknown_of;     /* per target vertex: its unknown (row), or UINT32_MAX when pinned */
    uint32_t *vertex_of;      /* per unknown: its target vertex */
    /* Matrix entries between unknown r and pinned vertices, moved to the right-hand side:
     * [pin_start[r], pin_start[r+1]) index pin_slot (position in the pin list) and pin_value. */
    uint32_t *pin_start;
    uint32_t *pin_slot;
    double *pin_value;
    /* Virtual edges in the system (a, b), with weight alpha / |e0|^2, and per target vertex the
     * edges at it: vertex_edges[vertex_edge_start[v] ..] = 2 * e + (0 if v is a, 1 if v is b). */
    uint32_t edge_count;
    uint32_t *edges;
    double *edge_weight;
    uint32_t *vertex_edge_start;
    uint32_t *vertex_edges;
    double anchor_weight;     /* eps / h^2 */
    vebs__cholmod *factor;    /* NULL when every vertex is pinned */
} vebs__system;

struct vebs_solver {
    vebs__object base; /* the count and the context */
    vebs_mesh *source;        /* retained: source rest */
    vebs_mesh *target;        /* the target rest in the working frame: the host's target mapped into the
                                 source's frame by the inverse of `frame` (shares its topology) */
    vebs_mesh *rest_target;   /* retained: the host's target rest */
    vebs_corr *corr;          /* retained */
    /* Settings. */
    double alpha, eps;
    int32_t mode;
    double ve_floor;          /* ONE_SIDED's floor fraction phi */
    int32_t align;            /* VEBS_ALIGN_* */
    /* The similarity source frame -> host target frame estimated at creation (from every target
     * vertex and its corresponding source point), its failure if any, and the one applied (the
     * estimate with VEBS_ALIGN_ALWAYS, and with VEBS_ALIGN_AUTO when it is clearly away from the identity;
     * the identity otherwise): solves run on `target` and
     * every result is mapped back by `frame`. */
    vebs__similarity estimate, frame;
    int32_t estimate_status;
    int estimate_clear;       /* the estimate is outside VEBS_ALIGN_AUTO's dead zone (solver.c) */
    char estimate_message[320];
    uint32_t pin_count;
    uint32_t *pins;           /* target vertices, in the order given */
    uint32_t vedge_count;
    uint32_t *vedges;         /* 2 per edge: the pairs given by vebs_solver_set_vedges */
    /* Fixed at creation from the rest meshes and the correspondence. */
    double *source_inverse;   /* V^-1 of every source rest triangle (9 each) */
    double *source_fourth;    /* the third column v4 - v1 of every source rest frame (3 each) */
    uint8_t *source_degenerate;
    double *target_operator;  /* q1, q2, q3 of every target triangle (9 each; geometry/gradients.h) */
    double *target_weight;    /* k_t: valid pairs on target triangle t (0: left out) */
    uint32_t *pair_start;     /* per target triangle: its valid pairs' sources, */
    uint32_t *pair_source;    /* pair_source[pair_start[t] .. pair_start[t+1]) */
    double *pair_operator;    /* per valid pair: W = V_s^-1 Q_t^T (9 each; Q_t^T for identity pairs) */
    double *rest_points;      /* p_v: every target vertex's corresponding point on the source rest */
    uint32_t *corner_start;   /* target vertex -> triangle corners (geometry/incidence.h) */
    uint32_t *corners;
    double mean_edge;         /* h: mean target rest edge length, in the working frame */
    uint32_t excluded_count;  /* target triangles left out of the transfer term */
    int32_t state;            /* VEBS__SOLVER_* */
    vebs__system *system;     /* when assembled (or stale) */
    vebs__system *plain_system; /* ONE_SIDED with virtual edges: the same without them (H_0), else NULL */
    void *solve_cache[2];     /* the last solve's buffers for one shape and for more, for the next
                               * (solver.c: take_buffers), or NULL */
};

/* What the rig reads of a solver, without its struct: the rest meshes, the valid correspondence pairs
 * grouped by target triangle (pairs vebs__solver_pair_first(t) .. vebs__solver_pair_first(t + 1) - 1
 * are target triangle t's; pair_first(triangle count) is the number of pairs), each pair's source
 * triangle (or VEBS__CORR_IDENTITY_SOURCE), k_t (a target triangle's valid pairs; 0: left out of the
 * transfer term), the mean target rest edge h (of the host's target), and the assembly state (VEBS__SOLVER_*). */
static inline const vebs_mesh *vebs__solver_source(const vebs_solver *s) { return s->source; }
static inline const vebs_mesh *vebs__solver_target(const vebs_solver *s) { return s->rest_target; }
static inline uint32_t vebs__solver_pair_first(const vebs_solver *s, uint32_t t) { return s->pair_start[t]; }
static inline uint32_t vebs__solver_pair_source(const vebs_solver *s, uint32_t k) { return s->pair_source[k]; }
static inline double vebs__solver_target_weight(const vebs_solver *s, uint32_t t) { return s->target_weight[t]; }
static inline double vebs__solver_mean_edge(const vebs_solver *s) { return s->rest_target->mean_edge_length; }
static inline int32_t vebs__solver_state(const vebs_solver *s) { return s->state; }
static inline int32_t vebs__solver_mode(const vebs_solver *s) { return s->mode; }
static inline const vebs_corr *vebs__solver_corr(const vebs_solver *s) { return s->corr; }
/* The similarity applied: the working (source's) frame onto the host target's (a source displacement
 * d is scale R d there). */
static inline const vebs__similarity *vebs__solver_frame(const vebs_solver *s) { return &s->frame; }
/* The assembled system (its virtual edges: edge_count, edges), or NULL before assembly. */
static inline const vebs__system *vebs__solver_system(const vebs_solver *s) { return s->system; }

/* Builds and factorizes the normal equations for the solver's current settings; on success the
 * solver's system is replaced. Reports progress in VEBS_STAGE_ASSEMBLE. */
int32_t vebs__assemble(vebs_solver *solver, vebs__system **out);
void vebs__system_free(vebs_context *ctx, vebs__system *system);

/* Inputs of one shape's right-hand side. */
typedef struct vebs__shape {
    const double *source;       /* deformed source positions, packed xyz */
    const double *displacement; /* the same minus the source rest positions */
    const double *gradients;    /* NULL, or 9 per target triangle in place of the source's */
    const double *pins;         /* 3 per pin: the pinned vertices' positions */
    const double *edge_offsets; /* NULL, or g_e - e0 per system edge (3 each) in place of the mode's */
} vebs__shape;

/* Shapes whose right-hand sides one worker builds at once (rhs.c: shapes in lanes). */
#define VEBS__RHS_LANES 4

/* Per-call scratch of a right-hand side: sized by vebs__rhs_scratch_alloc for the current mode. */
typedef struct vebs__rhs_scratch {
    double *corner_terms;     /* transfer term per triangle corner (3 per corner, corner 3t + i): the
                               * gradient mode's parallel path only (one shape at a time) */
    double *vertex_sums;      /* the sums of them per target vertex (3 per vertex per lane) */
    double *source;           /* the lanes' source positions and displacements, lane-interleaved (not
                               * allocated for one shape at a time: one lane needs neither) */
    double *displacement;
    double *gradient_offsets; /* D_t = R_t - k_t I (9 per target triangle): the gradient mode only */
    double *edge_offsets;     /* g_e - e0 (3 per system edge per lane) */
} vebs__rhs_scratch;
int32_t vebs__rhs_scratch_alloc(const vebs_solver *solver, const vebs__system *system, int32_t one_shape,
                                vebs__rhs_scratch *s);
void vebs__rhs_scratch_free(const vebs_solver *solver, vebs__rhs_scratch *s);

/* D_t = R_t - k_t I for every target triangle: R_t the sum of S over t's pairs (or k_t G_t for given
 * gradients), 9 per target triangle. */
void vebs__gradient_offsets(const vebs_solver *solver, const vebs__shape *shape, double *offsets);
/* g_e - e0 for every virtual edge of the system, for the solver's mode (3 per edge); the gradient mode
 * reads D_t from `gradient_offsets`. */
/* g_e - e0 of one edge (a, b) for the source-relative and closing-relative modes, from the
 * displacements da, db of the corresponding source points of a and b (rhs.c states the formulas). */
void vebs__vedge_offset(const vebs_solver *solver, int32_t mode, uint32_t a, uint32_t b, const double *da,
                        const double *db, double *offset);
void vebs__vedge_offsets(const vebs_solver *solver, const vebs__system *system, const vebs__shape *shape,
                         double *gradient_offsets, double *offsets);
/* b - H x0 for one shape (the system is solved for u = x - x0): column c (x, y, z) at
 * b + c * column_stride, row r (unknown r) at position[r] of it (the factor's permuted order). On the
 * context's threads when `parallel`, else on the calling thread alone; the bits are the same. */
void vebs__rhs(const vebs_solver *solver, const vebs__system *system, const vebs__shape *shape,
               vebs__rhs_scratch *scratch, int32_t parallel, const uint32_t *position, double *b,
               size_t column_stride);
/* Counts of the one-sided corrections made (transfer/onesided.h; added to by vebs__onesided_correct). */
typedef struct vebs__onesided_stats {
    uint64_t shapes;     /* shapes given */
    uint64_t corrected;  /* of those, the shapes with an edge below its floor in the plain solution */
    uint64_t solves;     /* correction solves, summed over the shapes (3 columns each) */
    uint64_t active;     /* active edges at the end, summed over the shapes */
    uint64_t unmet;      /* shapes still with an edge below floor - tolerance after the last solve */
    uint32_t max_solves; /* the most correction solves of one shape */
} vebs__onesided_stats;

/* A group of `count` shapes (at most VEBS__RHS_LANES) on the calling thread, shape k in lane k: each,
 * once loaded, is queued (its positions copied into lane `lane`; returns 1), or, where lanes do not
 * apply (one shape, given gradients, the gradient mode), has its right-hand side built at once by
 * vebs__rhs (returns 0). vebs__rhs_lanes then builds the queued lanes' right-hand sides: shape k's
 * column c at b + k * shape_stride + c * column_stride, rows as vebs__rhs, reading only the shapes'
 * pins. Each shape's bits are those of vebs__rhs for it alone. */
int32_t vebs__rhs_queue(const vebs_solver *solver, const vebs__system *system, const vebs__shape *shape,
                        uint32_t lane, uint32_t count, vebs__rhs_scratch *scratch, const uint32_t *position,
                        double *b, size_t column_stride);
void vebs__rhs_lanes(const vebs_solver *solver, const vebs__system *system, const vebs__shape *shapes,
                     uint32_t count, vebs__rhs_scratch *scratch, const uint32_t *position, double *b,
                     size_t column_stride, size_t shape_stride);
/* Where the solves made on this thread spent their time, in seconds (wall clock, measured by the
 * calling thread around each phase of solve_shapes), accumulated until reset: internal, for
 * bench_transfer (a static build reads it through this header). Thread-local, so solves running at
 * once on other threads neither race with nor disturb it. */
typedef struct vebs__solve_phases {
    double alloc; /* the call's buffers and CHOLMOD workspace, allocated and freed */
    double rhs;   /* the shapes loaded (source positions imported and checked, displacements, pins)
                   * and their right-hand sides */
    double solve; /* CHOLMOD's forward and backward substitution (of a batch's last chunk) */
    double overlap; /* a chunk's solve beside the next chunk's right-hand sides (every chunk of a
                     * batch but the last) */
    double overlap_solve; /* of which the solve's own time (on whichever worker ran it) */
    double correct; /* ONE_SIDED's corrections (transfer/onesided.h) */
    double store; /* x = x0 + u, the finiteness checks, the export into the caller's buffer */
    uint64_t shapes, chunks;
    vebs__onesided_stats onesided; /* ONE_SIDED's corrections (transfer/onesided.h) */
} vebs__solve_phases;
vebs__solve_phases *vebs__solve_phases_this_thread(void);

/* vebs_solver_solve_gradients with given virtual-edge offsets g_e - e0 (3 per system edge per shape,
 * in the system's edge order) in place of the mode's; packed float64 positions. For the
 * rig, whose edge targets come from its examples. */
int32_t vebs__solver_solve_targets(const vebs_solver *solver, uint32_t shape_count, const double *gradients,
                                   const double *edge_offsets, const double *source_positions, double *out);

/* Default value of a pinned vertex v: its rest position plus its source point's displacement. */
void vebs__default_pin(const vebs_solver *solver, const double *displacement, uint32_t v, double *xyz);

#endif
