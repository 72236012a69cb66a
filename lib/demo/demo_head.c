/*
 * The embedded demo: a procedural head with a mouth cavity, two eye pockets, a template expression
 * set and a thin-cheeked target, built from formulas alone (no files, no random numbers), so that
 * `vebs demo`, the tests and every host (Python, LuaJIT) can run the whole pipeline anywhere.
 *
 * Construction. Units are centimetres; y is up, z points out of the face, x to the person's left.
 * Every point of the head is written as a direction and a radius from the head centre C = 0:
 *
 *     p = R * u(w),   u(w) = (2X e1 + 2Y e2 + (1 - |w|^2) m) / (1 + |w|^2),   w = X + iY,
 *
 * u the inverse stereographic projection of the plane w onto the sphere of directions, with the pole
 * m pointing through the mouth (27 degrees below the horizontal), e1 = x and e2 = m x e1 (up). As long
 * as R > 0 this map is one-to-one, so two surfaces cannot cross when, at every direction they share,
 * one has the smaller radius: the whole construction is arranged that way.
 *
 * The surface is one closed tube of rings of vertices (a topological sphere), joined by quads:
 *   head pole - skin rings - lip roll - mouth lining - fold - back wall - cavity pole.
 * The skin rings are circles rho e^{i phi} of a plane zeta mapped by Joukowski's w = zeta + c^2/zeta,
 * which turns the circle |zeta| = rho_rim into a thin ellipse (the lips' edge) and larger circles into
 * rounder ellipses: the grid is conformal, so its quads stay square-ish down to the mouth corners.
 * From the lips' edge the surface rolls inward (the red of the lips, bulging forward and toward the
 * lips' contact line, so the lips almost touch), then runs back outward behind the skin as the
 * mouth-socket lining at a radius smaller by the lip and cheek thickness, folds at the cavity rim and
 * closes as the back wall of the cavity, deep behind the mouth.
 * Each eye is the same construction at a smaller scale (an almond opening, the eyelid margin rolling
 * into a socket lining and a socket back wall), set into a rectangle of skin-grid vertices whose
 * interior was left out: the rectangle's border is the eye patch's outer ring, and the rings between
 * it and the eyelid edge are spokes interpolated (in log radius) from the border to the almond.
 *
 * Expressions are displacements of (w, R) given per vertex as smooth functions of its material
 * coordinates (the opening, spoke and ring it belongs to), followed for the jaw by a rotation about a
 * horizontal axis. Cheek-compressing shapes (cheek suck, pucker, funnel, jaw open, mouth left) move
 * the skin inward by a larger fraction of the local lip/cheek thickness than the lining, so on the
 * template the gap narrows but stays open; on the target, whose lining sits at 27% of the template's
 * depth, the same deformation gradients drive the cheek through the lining unless virtual edges hold
 * the gap. Vertices are numbered by part like ICT-FaceKit (skin, head and neck, mouth socket, eye
 * sockets) so the part ranges are contiguous.
 *
 * Determinism: the topology comes from integer constants alone; positions from + - * / sqrt and
 * libm's sin, cos, tan, atan, exp, log on fixed inputs, so they are the same bit for bit on every run
 * with one libm (another libm may differ in the last bit of some coordinates).
 */
#include "base/core.h"
#include "geometry/mesh.h"

#include <math.h>
#include <string.h>

#define DEMO_PI 3.14159265358979323846

/* Grid of the mouth system (the whole head). */
#define SPOKES 80          /* vertices per ring around the mouth (multiple of 4: symmetric) */
#define SKIN_FRONT 31      /* log-spaced skin rings from the lips out to |w| ~ 1 */
#define SKIN_BACK 18       /* skin rings at even polar angle behind, toward the head pole */
#define SKIN_RINGS (SKIN_FRONT + SKIN_BACK)
#define LIP_STEPS 6        /* lip roll: interior rings at t = k / LIP_STEPS, k = 1 .. 5 */
#define INNER_RINGS 9      /* mouth-socket lining rings, the first at the end of the lip roll */
#define FOLD_STEPS 3       /* fold at the cavity rim: interior rings k = 1, 2 */
#define BACK_RINGS 8       /* back wall rings, then the cavity pole */
/* Eye systems. */
#define EYE_HALF 5         /* the eye rectangle spans 2 * EYE_HALF skin rings and spokes */
#define EYE_SPOKES (8 * EYE_HALF)
#define EYE_SKIN_STEPS 6   /* rings from the rectangle border (k = 0) to the lid edge (k = 6) */
#define EYE_LID_STEPS 4
#define EYE_INNER_RINGS 4
#define EYE_FOLD_STEPS 3
#define EYE_BACK_RINGS 4
static const int EYE_RING = 21;                        /* skin ring of the eye centres */
static const int EYE_SPOKE[2] = {14, SPOKES / 2 - 14}; /* left (x > 0) and right eye centre spokes */

/* Layout constants of the mouth system. */
#define MOUTH_TILT_DEG 27.0
#define RHO_RIM 0.0925   /* lips' edge circle in zeta */
#define JOUKOWSKI_C2 0.003932 /* c^2: the edge ellipse has semi-axes 0.135 x 0.05 in w (5 x 1.9 cm) */
#define LIP_KAPPA 0.92   /* the lip roll reaches 8% of the edge height from the contact line */
/* Cavity rim rho_cav = RHO_RIM (k0 + k1 cos 2 phi + k2 sin phi): 0.30 sideways, 0.12 up, 0.16 down. */
static const double CAVITY_K[3] = {2.43, 0.66, -0.185};
#define FOLD_OUT 0.03    /* the fold bulges 3% past the cavity rim */
#define FOLD_IN 0.06     /* and the back wall starts 6% inside it */
/* Eye systems (lengths in the eye plane eta, about centimetres). */
#define EYE_SCALE 0.0675 /* eta = (w - w_eye) / EYE_SCALE */
#define EYE_RHO_RIM 0.95
#define EYE_C2 0.4275    /* almond 2.8 x 1.0 cm */
#define EYE_KAPPA 0.12
#define EYE_SOCKET 1.6   /* socket lining out to 1.6 x the rim radius in zeta */

typedef enum { K_SKIN, K_LIP, K_INNER, K_FOLD, K_BACK, K_CAVITY_POLE, K_HEAD_POLE } point_kind;

/* Material coordinates of one vertex: which opening (0 mouth, 1 left eye, 2 right eye), which layer,
 * its spoke direction in that opening's zeta plane, its zeta radius and its parameter along the layer
 * (lip roll and fold: 0..1; lining: 0 at the lips' edge .. 1 at the cavity rim; back wall: the scale s;
 * eye skin: 0 at the rectangle border .. 1 at the lid edge). */
typedef struct {
    uint8_t system, kind, part;
    double sx, sy, rho, t;
} demo_point;

typedef struct {
    uint32_t vertex_count, face_count;
    uint64_t index_count;
    demo_point *points;
    uint32_t *face_sizes, *indices;
    uint32_t lip_upper, lip_lower; /* generation ids of the lip contact vertices (spokes 1/4, 3/4) */
} demo_layout;

/* Head proportions: template and target differ here only. */
typedef struct {
    double ax, ay, az;                    /* ellipsoid semi-axes about C */
    double chin, nose, brow, cheekbone, orbit, lips; /* feature heights (cm) */
    double mouth_gap;                     /* scale of lip and cheek thickness (template 1) */
} head_shape;

static const head_shape TEMPLATE_HEAD = {7.2, 10.5, 9.5, 1.6, 2.2, 0.6, 0.5, -0.6, 0.35, 1.0};
/* The target: narrower, longer face, a larger nose and chin, and the mouth-socket lining at 27% of
 * the template's depth below the skin (the thin-cheeked case). */
#define TARGET_GAP 0.27
static const head_shape TARGET_HEAD = {6.7, 11.1, 9.1, 2.1, 2.6, 0.8, 0.8, -0.7, 0.3, TARGET_GAP};

/* Template layer thickness (cm): lips at their edge, cheeks at the cavity rim; eyelids. */
#define LIP_GAP 1.0
#define CHEEK_GAP 1.3
#define LIP_PROTRUDE 0.35
#define FOLD_DEPTH 1.0
#define CAVITY_DEPTH 4.5
#define EYE_GAP 0.35
#define EYE_PROTRUDE 0.05
#define EYE_FOLD_DEPTH 0.3
#define EYE_DEPTH 0.9

/* ---- small helpers ------------------------------------------------------------------------- */

static double clamp01(double x) { return x < 0 ? 0 : x > 1 ? 1 : x; }
/* Smoothstep: 0 below 0, 1 above 1, 3x^2 - 2x^3 between (C1). */
static double smooth(double x)
{
    x = clamp01(x);
    return x * x * (3 - 2 * x);
}
/* Compact bump (1 - s^2)^3 on s < 1 (C2), of an ellipse in w. */
static double bump(double x, double y, double cx, double cy, double rx, double ry)
{
    double dx = (x - cx) / rx, dy = (y - cy) / ry, s2 = dx * dx + dy * dy;
    if (s2 >= 1)
        return 0;
    double q = 1 - s2;
    return q * q * q;
}
static double bump1(double s) { return s <= -1 || s >= 1 ? 0 : (1 - s * s) * (1 - s * s) * (1 - s * s); }

/* Joukowski w = zeta + c^2 / zeta for zeta = rho (sx + i sy), |(sx, sy)| = 1. */
static void joukowski(double c2, double rho, double sx, double sy, double *x, double *y)
{
    *x = (rho + c2 / rho) * sx;
    *y = (rho - c2 / rho) * sy;
}

/* The inverse: the root of zeta^2 - w zeta + c^2 = 0 outside |zeta| = c, as radius and unit spoke. */
static void joukowski_inverse(double c2, double x, double y, double *rho, double *sx, double *sy)
{
    /* q = w^2 - 4 c^2, its principal square root r, zeta = (w + r) / 2 or (w - r) / 2. */
    double qx = x * x - y * y - 4 * c2, qy = 2 * x * y, m = sqrt(qx * qx + qy * qy);
    double rx = sqrt(0.5 * (m + qx)), ry = sqrt(0.5 * (m - qx));
    if (qy < 0)
        ry = -ry;
    double ax = 0.5 * (x + rx), ay = 0.5 * (y + ry), bx = 0.5 * (x - rx), by = 0.5 * (y - ry);
    double na = ax * ax + ay * ay, nb = bx * bx + by * by;
    if (nb > na)
        ax = bx, ay = by, na = nb;
    *rho = sqrt(na);
    *sx = ax / *rho, *sy = ay / *rho;
}

/* Cavity rim radius in zeta along spoke (sx, sy) of the mouth; eye sockets are round in zeta. */
static double cavity_rho(int system, double sx, double sy)
{
    if (system != 0)
        return EYE_SOCKET * EYE_RHO_RIM;
    return RHO_RIM * (CAVITY_K[0] + CAVITY_K[1] * (sx * sx - sy * sy) + CAVITY_K[2] * sy);
}

/* The eye centre in w: the skin-grid vertex at (EYE_RING, EYE_SPOKE[eye]). */
static double skin_rho(int ring);
static void eye_centre(int eye, double *x, double *y)
{
    double a = 2 * DEMO_PI * EYE_SPOKE[eye] / SPOKES;
    joukowski(JOUKOWSKI_C2, skin_rho(EYE_RING), cos(a), sin(a), x, y);
}

/* Skin ring radii in zeta: log-spaced (square cells) to |w| ~ 1, then even polar angle to 175.5 deg
 * (the head pole is at 180). */
static double skin_rho(int ring)
{
    double dt = 2 * DEMO_PI / SPOKES;
    if (ring < SKIN_FRONT)
        return RHO_RIM * exp(ring * dt);
    double theta0 = 2 * atan(RHO_RIM * exp((SKIN_FRONT - 1) * dt));
    double theta = theta0 + (ring - (SKIN_FRONT - 1)) * (175.5 * DEMO_PI / 180.0 - theta0) / SKIN_BACK;
    return tan(0.5 * theta);
}

/* ---- neutral geometry ------------------------------------------------------------------------ */

/* Position in w (the direction) of a point, before any expression. */
static void point_w(const demo_point *p, double *x, double *y)
{
    double c2 = p->system ? EYE_C2 : JOUKOWSKI_C2, rim = p->system ? EYE_RHO_RIM : RHO_RIM;
    double kappa = p->system ? EYE_KAPPA : LIP_KAPPA, ex, ey, cx = 0, cy = 0, scale = 1;
    if (p->system) {
        eye_centre(p->system - 1, &cx, &cy);
        scale = EYE_SCALE;
    }
    switch (p->kind) {
    case K_SKIN:
    case K_INNER:
        joukowski(c2, p->rho, p->sx, p->sy, &ex, &ey);
        break;
    case K_LIP: /* the lips' edge point pulled toward the contact line: Y (1 - kappa sin(pi t)) */
        joukowski(c2, rim, p->sx, p->sy, &ex, &ey);
        ey *= 1 - kappa * sin(DEMO_PI * p->t);
        break;
    case K_FOLD: { /* half an ellipse in (scale of the rim, depth) past the cavity rim and back */
        double s = 1 + FOLD_OUT * sin(DEMO_PI * p->t) - 0.5 * FOLD_IN * (1 - cos(DEMO_PI * p->t));
        joukowski(c2, cavity_rho(p->system, p->sx, p->sy), p->sx, p->sy, &ex, &ey);
        ex *= s, ey *= s;
        break;
    }
    case K_BACK:
        joukowski(c2, cavity_rho(p->system, p->sx, p->sy), p->sx, p->sy, &ex, &ey);
        ex *= p->t, ey *= p->t;
        break;
    default: /* poles: the centre of the opening; the head pole is handled by point_direction */
        ex = ey = 0;
        break;
    }
    *x = cx + scale * ex;
    *y = cy + scale * ey;
}

/* The frame: e1 = x, e2 = up tilted, m = through the mouth. */
static void frame(double e2[3], double m[3])
{
    double a = MOUTH_TILT_DEG * DEMO_PI / 180.0, s = sin(a), c = cos(a);
    m[0] = 0, m[1] = -s, m[2] = c;
    e2[0] = 0, e2[1] = c, e2[2] = s;
}

/* u(w): inverse stereographic projection; the head pole is -m. */
static void direction(double x, double y, int head_pole, double u[3])
{
    double e2[3], m[3];
    frame(e2, m);
    if (head_pole) {
        for (int k = 0; k < 3; k++)
            u[k] = -m[k];
        return;
    }
    double w2 = x * x + y * y, inv = 1 / (1 + w2);
    for (int k = 0; k < 3; k++)
        u[k] = (2 * y * e2[k] + (1 - w2) * m[k]) * inv;
    u[0] += 2 * x * inv;
}

static double ellipsoid_radius(const head_shape *h, const double u[3])
{
    return 1 / sqrt(u[0] * u[0] / (h->ax * h->ax) + u[1] * u[1] / (h->ay * h->ay) + u[2] * u[2] / (h->az * h->az));
}

/* Radius of the smooth base (ellipsoid and chin): the mouth socket lining follows it. */
static double base_radius(const head_shape *h, double x, double y, const double u[3])
{
    return ellipsoid_radius(h, u) + h->chin * bump(x, y, 0, -0.30, 0.22, 0.16);
}

/* Radius of the skin: the base plus nose, brow ridge, cheekbones, eye orbits and a lip rise. */
static double skin_radius(const head_shape *h, double x, double y, const double u[3])
{
    double ex, ey;
    eye_centre(0, &ex, &ey);
    return base_radius(h, x, y, u) + h->nose * bump(x, y, 0, 0.215, 0.07, 0.13) +
           h->brow * bump(x, y, 0, 0.62, 0.45, 0.10) +
           h->cheekbone * (bump(x, y, 0.28, 0.28, 0.12, 0.12) + bump(x, y, -0.28, 0.28, 0.12, 0.12)) +
           h->orbit * (bump(x, y, ex, ey, 0.12, 0.12) + bump(x, y, -ex, ey, 0.12, 0.12)) +
           h->lips * bump(x, y, 0, 0, 0.17, 0.09);
}

/* Template thickness of the layer pair at lining parameter t (0 lips' edge .. 1 cavity rim). */
static double layer_gap(int system, double t)
{
    if (system != 0)
        return EYE_GAP;
    return LIP_GAP + (CHEEK_GAP - LIP_GAP) * smooth(t);
}

/* Radius of the lining at direction (x, y, u), lining parameter t. */
static double lining_radius(const head_shape *h, int system, double x, double y, const double u[3], double t)
{
    if (system != 0)
        return skin_radius(h, x, y, u) - EYE_GAP;
    return base_radius(h, x, y, u) - h->mouth_gap * layer_gap(0, t);
}

/* Neutral radius of a point at neutral direction (x, y, u). */
static double point_radius(const head_shape *h, const demo_point *p, double x, double y, const double u[3])
{
    int sys = p->system;
    double c2 = sys ? EYE_C2 : JOUKOWSKI_C2, rim = sys ? EYE_RHO_RIM : RHO_RIM;
    double cx = 0, cy = 0, scale = sys ? EYE_SCALE : 1, ex, ey, eu[3];
    if (sys)
        eye_centre(sys - 1, &cx, &cy);
    double gap_scale = sys ? 1 : h->mouth_gap;
    double fold_depth = sys ? EYE_FOLD_DEPTH : FOLD_DEPTH;
    switch (p->kind) {
    case K_SKIN:
        return skin_radius(h, x, y, u);
    case K_LIP: { /* from the skin at the edge to the lining at the edge, bulging forward */
        joukowski(c2, rim, p->sx, p->sy, &ex, &ey);
        ex = cx + scale * ex, ey = cy + scale * ey;
        direction(ex, ey, 0, eu);
        double rs = skin_radius(h, ex, ey, eu), ri = lining_radius(h, sys, ex, ey, eu, 0);
        double protrude = (sys ? EYE_PROTRUDE : LIP_PROTRUDE) * p->sy * p->sy;
        double a = DEMO_PI * p->t;
        return rs - (0.5 * (rs - ri) * (1 - cos(a)) - protrude * sin(a));
    }
    case K_INNER:
        return lining_radius(h, sys, x, y, u, p->t);
    case K_FOLD: {
        joukowski(c2, cavity_rho(sys, p->sx, p->sy), p->sx, p->sy, &ex, &ey);
        ex = cx + scale * ex, ey = cy + scale * ey;
        direction(ex, ey, 0, eu);
        return lining_radius(h, sys, ex, ey, eu, 1) - fold_depth * 0.5 * (1 - cos(DEMO_PI * p->t));
    }
    case K_BACK:
    case K_CAVITY_POLE: {
        /* depth below the base grows from the fold's to the cavity depth at the pole */
        double s = p->kind == K_BACK ? p->t / (1 - FOLD_IN) : 0;
        double rim_depth = gap_scale * layer_gap(sys, 1) + fold_depth;
        double depth = rim_depth + ((sys ? EYE_DEPTH : CAVITY_DEPTH) - rim_depth) * (1 - s * s);
        return (sys ? skin_radius(h, x, y, u) : base_radius(h, x, y, u)) - depth;
    }
    default: /* the head pole, w at infinity: no feature reaches it */
        return ellipsoid_radius(h, u);
    }
}

/* ---- expressions ----------------------------------------------------------------------------- */

typedef enum {
    SHAPE_JAW_OPEN,
    SHAPE_MOUTH_PUCKER,
    SHAPE_CHEEK_SUCK,
    SHAPE_MOUTH_SMILE,
    SHAPE_MOUTH_FUNNEL,
    SHAPE_CHEEK_PUFF,
    SHAPE_MOUTH_LEFT,
    SHAPE_EYE_BLINK_L,
    SHAPE_EYE_BLINK_R,
    SHAPE_BROW_RAISE,
    SHAPE_COUNT
} demo_shape;

static const char *const SHAPE_NAMES[SHAPE_COUNT] = {"jawOpen",     "mouthPucker", "cheekSuck",  "mouthSmile",
                                                     "mouthFunnel", "cheekPuff",   "mouthLeft",  "eyeBlink_L",
                                                     "eyeBlink_R",  "browRaise"};

/* Jaw: rotation about the x axis through JAW_AXIS by JAW_ANGLE times the vertex's jaw weight, plus a
 * forward slide of the same weight. */
#define JAW_ANGLE_DEG 16.0
static const double JAW_AXIS[3] = {0, -1.0, -0.5};
#define JAW_SLIDE 0.6

/* Where the vertex sits across the lip/cheek double layer, for the compressing shapes: 0 on the
 * skin, 1 on the lining (the lip roll runs between); the template thickness of the layer pair along
 * the vertex's spoke; the fold carries the lining's motion to the back wall, which does not move. */
typedef struct {
    double depth;  /* 0 skin .. 1 lining; < 0: not part of the double layer (back wall, poles, eyes) */
    double fade;   /* 1, or (1 - t) along the fold */
    double gap;    /* template thickness (cm) */
    double lip;    /* lip weight: 1 on the lips, fading out over one lip radius */
    double jaw;    /* jaw weight */
} mouth_weights;

static mouth_weights weights(const demo_point *p, double x, double y)
{
    mouth_weights w = {-1, 1, 0, 0, 0};
    if (p->system != 0 || p->kind == K_HEAD_POLE)
        return w;
    double rcav = cavity_rho(0, p->sx, p->sy), ratio = log(rcav / RHO_RIM);
    double jaw_phi = smooth((0.35 - p->sy) / 0.7);
    w.jaw = jaw_phi;
    switch (p->kind) {
    case K_SKIN:
        w.depth = 0;
        w.gap = layer_gap(0, log(p->rho / RHO_RIM) / ratio);
        w.lip = bump1(p->rho / RHO_RIM - 1);
        w.jaw = jaw_phi * (1 - smooth((sqrt(x * x + y * y) - 0.6) / 0.45));
        break;
    case K_LIP: /* the depth fraction of the roll's profile, (1 - cos(pi t)) / 2 */
        w.depth = 0.5 * (1 - cos(DEMO_PI * p->t)), w.gap = LIP_GAP, w.lip = 1;
        break;
    case K_INNER:
        w.depth = 1, w.gap = layer_gap(0, p->t), w.lip = bump1(p->rho / RHO_RIM - 1);
        break;
    case K_FOLD:
        w.depth = 1, w.fade = 1 - p->t, w.gap = CHEEK_GAP;
        w.lip = bump1(rcav / RHO_RIM - 1) * (1 - p->t);
        break;
    case K_BACK:
        w.jaw = 0.5 + (jaw_phi - 0.5) * smooth(p->t / 0.5);
        break;
    default: /* cavity pole */
        w.jaw = 0.5;
        break;
    }
    return w;
}

/* Radial move of the double layer under a cheek mask: the skin moves out by `skin` times the
 * template thickness, the lining by `lining` times it (negative: inward), the lip roll in between. */
static double layer_move(const mouth_weights *w, double mask, double skin, double lining)
{
    if (w->depth < 0 || mask == 0)
        return 0;
    double d = w->depth > 1 ? 1 : w->depth;
    return mask * w->fade * w->gap * (skin + (lining - skin) * d);
}

/* Mask of both cheeks (mirror pair of bumps). */
static double cheeks(double x, double y, double cx, double cy, double r)
{
    return bump(x, y, cx, cy, r, r) + bump(x, y, -cx, cy, r, r);
}

/* Displacement of one vertex by one shape: (dx, dy) in w, dr in cm, and its jaw weight. */
static void expression(int shape, const demo_point *p, double x, double y, double *dx, double *dy,
                       double *dr, double *jaw)
{
    mouth_weights w = weights(p, x, y);
    *dx = *dy = *dr = *jaw = 0;
    switch (shape) {
    case SHAPE_JAW_OPEN:
        *jaw = w.jaw;
        *dr = layer_move(&w, cheeks(x, y, 0.17, -0.05, 0.10), -0.50, -0.05);
        break;
    case SHAPE_MOUTH_PUCKER: /* lips forward and narrower, cheeks drawn in beside the corners */
        *dr = 1.0 * w.lip + layer_move(&w, cheeks(x, y, 0.16, -0.01, 0.09), -0.55, -0.05);
        *dx = -0.3 * x * w.lip;
        break;
    case SHAPE_CHEEK_SUCK:
        *dr = layer_move(&w, cheeks(x, y, 0.19, -0.015, 0.10), -0.75, -0.10);
        break;
    case SHAPE_MOUTH_SMILE: /* corners out and up, cheeks rounder */
        *dx = 0.02 * p->sx * w.lip;
        *dy = 0.02 * p->sx * p->sx * w.lip;
        if (w.depth >= 0)
            *dr = cheeks(x, y, 0.20, 0.04, 0.10) * w.fade * (0.35 + (0.25 - 0.35) * (w.depth > 1 ? 1 : w.depth));
        break;
    case SHAPE_MOUTH_FUNNEL: /* lips forward and open in a round */
        *dr = 0.8 * w.lip + layer_move(&w, cheeks(x, y, 0.16, -0.01, 0.09), -0.45, -0.05);
        *dx = -0.2 * x * w.lip;
        *dy = 0.035 * p->sy * fabs(p->sy) * w.lip;
        break;
    case SHAPE_CHEEK_PUFF: /* the cavity inflates: skin and lining out together */
        if (w.depth >= 0)
            *dr = 0.9 * w.fade * (bump(x, y, 0.19, -0.02, 0.13, 0.12) + bump(x, y, -0.19, -0.02, 0.13, 0.12));
        break;
    case SHAPE_MOUTH_LEFT: /* mouth to the left (+x), the right cheek stretched thin */
        *dx = 0.035 * w.lip;
        *dr = layer_move(&w, bump(x, y, -0.18, -0.01, 0.10, 0.10), -0.60, -0.05);
        break;
    case SHAPE_EYE_BLINK_L:
    case SHAPE_EYE_BLINK_R: {
        /* the upper lid comes down to just above the lower lid, which rises a little; the socket
         * lining follows the lid and stays at the fornix; the back wall (the eye) does not move */
        if (p->system != 1 + (shape - SHAPE_EYE_BLINK_L))
            break;
        double f = p->kind == K_SKIN ? p->t * p->t : p->kind == K_LIP ? 1 : p->kind == K_INNER ? 1 - p->t * p->t : 0;
        double b = EYE_RHO_RIM - EYE_C2 / EYE_RHO_RIM; /* half height of the almond */
        *dy = EYE_SCALE * b * p->sy * p->sy * f * (p->sy > 0 ? -1.45 : 0.1);
        break;
    }
    case SHAPE_BROW_RAISE: /* forehead up, the upper lid skin with it, fading to the lid edge */
        if (p->kind == K_SKIN) {
            double f = p->system == 0 ? 1 : (1 - p->t) * (1 - p->t);
            *dy = 0.03 * bump(x, y, 0, 0.68, 0.5, 0.22) * f;
        }
        break;
    default:
        break;
    }
}

/* ---- layout: vertices, parts and faces ------------------------------------------------------- */

#define MAIN_RINGS (SKIN_RINGS + (LIP_STEPS - 1) + INNER_RINGS + (FOLD_STEPS - 1) + BACK_RINGS)
#define EYE_RINGS (EYE_SKIN_STEPS + (EYE_LID_STEPS - 1) + EYE_INNER_RINGS + (EYE_FOLD_STEPS - 1) + EYE_BACK_RINGS)
#define MAX_VERTICES (MAIN_RINGS * SPOKES + 2 + 2 * (EYE_RINGS * EYE_SPOKES + 1))
#define MAX_FACES (MAIN_RINGS * SPOKES + 2 * (EYE_RINGS * EYE_SPOKES + EYE_SPOKES))

typedef struct {
    demo_layout *L;
    int32_t main_ids[MAIN_RINGS][SPOKES]; /* tube order: outermost skin ring first */
} layout_builder;

static uint32_t add_point(demo_layout *L, int system, point_kind kind, int part, double sx, double sy,
                          double rho, double t)
{
    demo_point *p = &L->points[L->vertex_count];
    p->system = (uint8_t)system, p->kind = (uint8_t)kind, p->part = (uint8_t)part;
    p->sx = sx, p->sy = sy, p->rho = rho, p->t = t;
    return L->vertex_count++;
}

static void add_face(demo_layout *L, int n, const uint32_t *v)
{
    L->face_sizes[L->face_count++] = (uint32_t)n;
    for (int k = 0; k < n; k++)
        L->indices[L->index_count++] = v[k];
}

/* Cell (skin ring i .. i + 1, spoke j .. j + 1) lies inside an eye rectangle: left to the eye patch. */
static int eye_cell(int i, int j)
{
    for (int e = 0; e < 2; e++)
        if (i >= EYE_RING - EYE_HALF && i < EYE_RING + EYE_HALF && j >= EYE_SPOKE[e] - EYE_HALF &&
            j < EYE_SPOKE[e] + EYE_HALF)
            return 1;
    return 0;
}

/* Quads between consecutive rings a (outer) and b (toward the opening), spokes in counterclockwise
 * order seen from outside: (a_j, a_j+1, b_j+1, b_j) faces outward. `skin_ring` >= 0 names the inner
 * skin ring of the band, whose cells inside the eye rectangles are left out. */
static void add_band(demo_layout *L, const int32_t *a, const int32_t *b, int spokes, int skin_ring)
{
    for (int j = 0; j < spokes; j++) {
        if (skin_ring >= 0 && eye_cell(skin_ring, j))
            continue;
        int k = (j + 1) % spokes;
        uint32_t q[4] = {(uint32_t)a[j], (uint32_t)a[k], (uint32_t)b[k], (uint32_t)b[j]};
        add_face(L, 4, q);
    }
}

/* Skin-grid vertex strictly inside an eye rectangle: left out, the eye patch takes its place. */
static int eye_interior(int ring, int spoke)
{
    for (int e = 0; e < 2; e++) {
        int di = ring - EYE_RING, dj = spoke - EYE_SPOKE[e];
        if (di > -EYE_HALF && di < EYE_HALF && dj > -EYE_HALF && dj < EYE_HALF)
            return 1;
    }
    return 0;
}

/* The mouth system: skin rings, head pole, lip roll, lining, fold, back wall, cavity pole. */
static void build_mouth(layout_builder *B)
{
    demo_layout *L = B->L;
    double sx[SPOKES], sy[SPOKES];
    for (int j = 0; j < SPOKES; j++) {
        sx[j] = cos(2 * DEMO_PI * j / SPOKES);
        sy[j] = sin(2 * DEMO_PI * j / SPOKES);
    }
    for (int i = 0; i < SKIN_RINGS; i++) {
        int a = SKIN_RINGS - 1 - i;
        for (int j = 0; j < SPOKES; j++)
            B->main_ids[a][j] = eye_interior(i, j)
                                    ? -1
                                    : (int32_t)add_point(L, 0, K_SKIN, i < SKIN_FRONT ? 0 : 1, sx[j],
                                                         sy[j], skin_rho(i), 0);
    }
    uint32_t head_pole = add_point(L, 0, K_HEAD_POLE, 1, 1, 0, 0, 0);
    int a = SKIN_RINGS;
    for (int k = 1; k < LIP_STEPS; k++, a++)
        for (int j = 0; j < SPOKES; j++) {
            double t = (double)k / LIP_STEPS;
            B->main_ids[a][j] = (int32_t)add_point(L, 0, K_LIP, 2 * k <= LIP_STEPS ? 0 : 2, sx[j], sy[j], RHO_RIM, t);
            if (2 * k == LIP_STEPS && j == SPOKES / 4)
                L->lip_upper = (uint32_t)B->main_ids[a][j];
            if (2 * k == LIP_STEPS && j == 3 * SPOKES / 4)
                L->lip_lower = (uint32_t)B->main_ids[a][j];
        }
    for (int l = 0; l < INNER_RINGS; l++, a++)
        for (int j = 0; j < SPOKES; j++) {
            double t = (double)l / (INNER_RINGS - 1);
            double rho = RHO_RIM * exp(t * log(cavity_rho(0, sx[j], sy[j]) / RHO_RIM));
            B->main_ids[a][j] = (int32_t)add_point(L, 0, K_INNER, 2, sx[j], sy[j], rho, t);
        }
    for (int k = 1; k < FOLD_STEPS; k++, a++)
        for (int j = 0; j < SPOKES; j++)
            B->main_ids[a][j] = (int32_t)add_point(L, 0, K_FOLD, 2, sx[j], sy[j], 0, (double)k / FOLD_STEPS);
    for (int b = 0; b < BACK_RINGS; b++, a++)
        for (int j = 0; j < SPOKES; j++)
            B->main_ids[a][j] = (int32_t)add_point(L, 0, K_BACK, 2, sx[j], sy[j], 0,
                                                   (1 - FOLD_IN) * (1 - (double)b / BACK_RINGS));
    uint32_t cavity_pole = add_point(L, 0, K_CAVITY_POLE, 2, 1, 0, 0, 0);

    for (int j = 0; j < SPOKES; j++) {
        uint32_t t[3] = {head_pole, (uint32_t)B->main_ids[0][(j + 1) % SPOKES], (uint32_t)B->main_ids[0][j]};
        add_face(L, 3, t);
    }
    /* tube pair (r, r + 1) on the skin is skin ring pair (i + 1, i), i = SKIN_RINGS - 2 - r */
    for (int r = 0; r + 1 < MAIN_RINGS; r++)
        add_band(L, B->main_ids[r], B->main_ids[r + 1], SPOKES, r < SKIN_RINGS - 1 ? SKIN_RINGS - 2 - r : -1);
    for (int j = 0; j < SPOKES; j++) {
        uint32_t t[3] = {(uint32_t)B->main_ids[MAIN_RINGS - 1][j], (uint32_t)B->main_ids[MAIN_RINGS - 1][(j + 1) % SPOKES],
                         cavity_pole};
        add_face(L, 3, t);
    }
}

/* An eye patch: the border of its rectangle (skin-grid vertices, counterclockwise in (ring, spoke),
 * which is counterclockwise seen from outside) is its outer ring. Each border vertex, taken into the
 * eye's plane eta and through the inverse Joukowski map, gives a spoke direction and a radius; the
 * rings toward the lid edge interpolate the radius in log from the border's to the rim's. */
static int32_t build_eye(layout_builder *B, int eye)
{
    demo_layout *L = B->L;
    int32_t rings[EYE_RINGS + 1][EYE_SPOKES];
    double sx[EYE_SPOKES], sy[EYE_SPOKES], rho_border[EYE_SPOKES], cx, cy;
    int bi[EYE_SPOKES], bj[EYE_SPOKES], m = 0;
    int i0 = EYE_RING - EYE_HALF, i1 = EYE_RING + EYE_HALF, j0 = EYE_SPOKE[eye] - EYE_HALF, j1 = EYE_SPOKE[eye] + EYE_HALF;
    for (int i = i0; i < i1; i++)
        bi[m] = i, bj[m++] = j0;
    for (int j = j0; j < j1; j++)
        bi[m] = i1, bj[m++] = j;
    for (int i = i1; i > i0; i--)
        bi[m] = i, bj[m++] = j1;
    for (int j = j1; j > j0; j--)
        bi[m] = i0, bj[m++] = j;
    eye_centre(eye, &cx, &cy);
    for (m = 0; m < EYE_SPOKES; m++) {
        int32_t id = B->main_ids[SKIN_RINGS - 1 - bi[m]][bj[m]];
        double x, y;
        rings[0][m] = id;
        point_w(&L->points[id], &x, &y);
        joukowski_inverse(EYE_C2, (x - cx) / EYE_SCALE, (y - cy) / EYE_SCALE, &rho_border[m], &sx[m], &sy[m]);
    }
    for (m = 0; m < EYE_SPOKES; m++) {
        int n = (m + 1) % EYE_SPOKES;
        if (sx[m] * sy[n] - sy[m] * sx[n] <= 0)
            return vebs__fail(VEBS_ERROR_INTERNAL, "demo head: eye %d spokes %d and %d are not in order", eye, m, n);
    }
    int sys = eye + 1, r = 1;
    for (int k = 1; k <= EYE_SKIN_STEPS; k++, r++)
        for (m = 0; m < EYE_SPOKES; m++) {
            double f = (double)k / EYE_SKIN_STEPS;
            double rho = exp((1 - f) * log(rho_border[m]) + f * log(EYE_RHO_RIM));
            rings[r][m] = (int32_t)add_point(L, sys, K_SKIN, 0, sx[m], sy[m], k == EYE_SKIN_STEPS ? EYE_RHO_RIM : rho, f);
        }
    for (int k = 1; k < EYE_LID_STEPS; k++, r++)
        for (m = 0; m < EYE_SPOKES; m++)
            rings[r][m] = (int32_t)add_point(L, sys, K_LIP, 2 * k <= EYE_LID_STEPS ? 0 : 3, sx[m], sy[m],
                                             EYE_RHO_RIM, (double)k / EYE_LID_STEPS);
    for (int l = 0; l < EYE_INNER_RINGS; l++, r++)
        for (m = 0; m < EYE_SPOKES; m++) {
            double t = (double)l / (EYE_INNER_RINGS - 1);
            rings[r][m] = (int32_t)add_point(L, sys, K_INNER, 3, sx[m], sy[m], EYE_RHO_RIM * exp(t * log(EYE_SOCKET)), t);
        }
    for (int k = 1; k < EYE_FOLD_STEPS; k++, r++)
        for (m = 0; m < EYE_SPOKES; m++)
            rings[r][m] = (int32_t)add_point(L, sys, K_FOLD, 3, sx[m], sy[m], 0, (double)k / EYE_FOLD_STEPS);
    for (int b = 0; b < EYE_BACK_RINGS; b++, r++)
        for (m = 0; m < EYE_SPOKES; m++)
            rings[r][m] = (int32_t)add_point(L, sys, K_BACK, 3, sx[m], sy[m], 0,
                                             (1 - FOLD_IN) * (1 - (double)b / EYE_BACK_RINGS));
    uint32_t pole = add_point(L, sys, K_CAVITY_POLE, 3, 1, 0, 0, 0);
    for (r = 0; r < EYE_RINGS; r++)
        add_band(L, rings[r], rings[r + 1], EYE_SPOKES, -1);
    for (m = 0; m < EYE_SPOKES; m++) {
        uint32_t t[3] = {(uint32_t)rings[EYE_RINGS][m], (uint32_t)rings[EYE_RINGS][(m + 1) % EYE_SPOKES], pole};
        add_face(L, 3, t);
    }
    return VEBS_OK;
}

static void layout_free(vebs_context *ctx, demo_layout *L)
{
    vebs__free(ctx, L->points);
    vebs__free(ctx, L->face_sizes);
    vebs__free(ctx, L->indices);
    memset(L, 0, sizeof *L);
}

/* Builds the layout and numbers the vertices by part (0 skin, 1 head and neck, 2 mouth socket,
 * 3 eye sockets), keeping the generation order within a part. */
static int32_t layout_build(vebs_context *ctx, demo_layout *L)
{
    memset(L, 0, sizeof *L);
    layout_builder *B = vebs__malloc(ctx, sizeof *B);
    L->points = vebs__malloc_array(ctx, MAX_VERTICES, sizeof *L->points);
    L->face_sizes = vebs__malloc_array(ctx, MAX_FACES, sizeof *L->face_sizes);
    L->indices = vebs__malloc_array(ctx, 4 * (size_t)MAX_FACES, sizeof *L->indices);
    uint32_t *renumber = vebs__malloc_array(ctx, MAX_VERTICES, sizeof *renumber);
    demo_point *sorted = vebs__malloc_array(ctx, MAX_VERTICES, sizeof *sorted);
    int32_t status = VEBS_OK;
    if (!B || !L->points || !L->face_sizes || !L->indices || !renumber || !sorted) {
        status = vebs__out_of_memory("demo head");
        goto done;
    }
    B->L = L;
    build_mouth(B);
    for (int e = 0; e < 2 && status == VEBS_OK; e++)
        status = build_eye(B, e);
    if (status != VEBS_OK)
        goto done;
    uint32_t next = 0;
    for (int part = 0; part < 4; part++)
        for (uint32_t v = 0; v < L->vertex_count; v++)
            if (L->points[v].part == part) {
                renumber[v] = next;
                sorted[next++] = L->points[v];
            }
    memcpy(L->points, sorted, L->vertex_count * sizeof *sorted);
    for (uint64_t i = 0; i < L->index_count; i++)
        L->indices[i] = renumber[L->indices[i]];
    L->lip_upper = renumber[L->lip_upper];
    L->lip_lower = renumber[L->lip_lower];
done:
    vebs__free(ctx, B);
    vebs__free(ctx, renumber);
    vebs__free(ctx, sorted);
    if (status != VEBS_OK)
        layout_free(ctx, L);
    return status;
}

/* Positions of every vertex of head `h` in expression `shape` (-1: neutral), packed xyz. */
static void layout_positions(const demo_layout *L, const head_shape *h, int shape, double *out)
{
    double a = JAW_ANGLE_DEG * DEMO_PI / 180.0;
    for (uint32_t v = 0; v < L->vertex_count; v++) {
        const demo_point *p = &L->points[v];
        int pole = p->kind == K_HEAD_POLE;
        double x, y, u[3], dx = 0, dy = 0, dr = 0, jaw = 0;
        point_w(p, &x, &y);
        direction(x, y, pole, u);
        double R = point_radius(h, p, x, y, u);
        if (shape >= 0) {
            expression(shape, p, x, y, &dx, &dy, &dr, &jaw);
            direction(x + dx, y + dy, pole, u);
            R += dr;
        }
        double *q = out + 3 * (size_t)v;
        for (int k = 0; k < 3; k++)
            q[k] = R * u[k];
        if (jaw != 0) {
            /* rotation about the x axis through JAW_AXIS by jaw * JAW_ANGLE, opening the chin
             * downward and back, then a forward slide */
            double c = cos(jaw * a), s = sin(jaw * a);
            double yy = q[1] - JAW_AXIS[1], zz = q[2] - JAW_AXIS[2];
            q[1] = JAW_AXIS[1] + c * yy - s * zz;
            q[2] = JAW_AXIS[2] + s * yy + c * zz + jaw * JAW_SLIDE;
        }
    }
}

/* ---- public API -------------------------------------------------------------------------------- */

VEBS_API int32_t vebs_demo_shape_count(int32_t *count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(count);
    *count = SHAPE_COUNT;
    return VEBS_OK;
}

VEBS_API int32_t vebs_demo_shape_name(int32_t shape, char *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    if (shape < 0 || shape >= SHAPE_COUNT)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "demo shape %d does not exist: the demo has shapes 0 to %d",
                          shape, SHAPE_COUNT - 1);
    size_t n = strlen(SHAPE_NAMES[shape]);
    if (capacity < n + 1)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "demo shape name '%s' needs %zu bytes, capacity is %u",
                          SHAPE_NAMES[shape], n + 1, capacity);
    memcpy(out, SHAPE_NAMES[shape], n + 1);
    return VEBS_OK;
}

static int32_t demo_mesh(vebs_context *ctx, const head_shape *h, int shape, vebs_mesh **out)
{
    vebs_context *c = vebs__context_or_default(ctx);
    demo_layout L;
    int32_t status = layout_build(c, &L);
    if (status != VEBS_OK)
        return status;
    double *positions = vebs__malloc_array(c, 3 * (size_t)L.vertex_count, sizeof *positions);
    if (positions == NULL) {
        layout_free(c, &L);
        return vebs__out_of_memory("demo head positions");
    }
    layout_positions(&L, h, shape, positions);
    status = vebs__mesh_build(c, positions, L.vertex_count, L.face_sizes, L.face_count, L.indices, L.index_count, out);
    vebs__free(c, positions);
    layout_free(c, &L);
    return status;
}

VEBS_API int32_t vebs_demo_template(vebs_context *ctx, int32_t shape, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    if (shape < -1 || shape >= SHAPE_COUNT)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE,
                          "demo shape %d does not exist: use -1 for the neutral or 0 to %d", shape, SHAPE_COUNT - 1);
    return demo_mesh(ctx, &TEMPLATE_HEAD, shape, out);
}

VEBS_API int32_t vebs_demo_target(vebs_context *ctx, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    return demo_mesh(ctx, &TARGET_HEAD, -1, out);
}

VEBS_API int32_t vebs_demo_labels(int32_t *labels, uint32_t capacity, uint32_t *count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(count);
    vebs_context *c = vebs__default_context();
    demo_layout L;
    int32_t status = layout_build(c, &L);
    if (status != VEBS_OK)
        return status;
    *count = L.vertex_count;
    if (labels != NULL && capacity < L.vertex_count)
        status = vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "the demo head has %u vertices, capacity is %u",
                            L.vertex_count, capacity);
    else if (labels != NULL)
        for (uint32_t v = 0; v < L.vertex_count; v++)
            labels[v] = L.points[v].part;
    layout_free(c, &L);
    return status;
}

VEBS_API int32_t vebs_demo_lip_pair(uint32_t *upper, uint32_t *lower)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(upper);
    VEBS__CHECK_NULL(lower);
    demo_layout L;
    vebs_context *c = vebs__default_context();
    int32_t status = layout_build(c, &L);
    if (status != VEBS_OK)
        return status;
    *upper = L.lip_upper;
    *lower = L.lip_lower;
    layout_free(c, &L);
    return VEBS_OK;
}
