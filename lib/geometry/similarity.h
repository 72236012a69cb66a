/* The similarity (scale, rotation, translation) that best maps one set of weighted points onto
 * corresponding others, in closed form (Horn 1987 quaternions; Umeyama 1991 for the scale). */
#ifndef VEBS_SIMILARITY_H
#define VEBS_SIMILARITY_H

#include "base/core.h"

/* A similarity y = scale * R x + t; R row-major. */
typedef struct vebs__similarity {
    double scale;
    double rotation[9];
    double translation[3];
} vebs__similarity;

/* The identity similarity. */
void vebs__similarity_identity(vebs__similarity *out);

/* The similarity minimising sum_i w_i |to_i - (s R from_i + t)|^2 over proper rotations R, s > 0
 * (packed xyz, `weights` NULL for all 1). Fails (VEBS_ERROR_INVALID_ARGUMENT, the message begins
 * with `what`) for fewer than 3 points of positive weight, non-finite input, points that all
 * coincide or lie on one line (either set), and a mirror: when the best map is an improper
 * rotation, the message names the axis of `to` to flip. */
int32_t vebs__similarity_estimate(const double *from, const double *to, const double *weights, uint32_t count,
                                  const char *what, vebs__similarity *out);

/* y = s R x + t, and its inverse x = R^T (y - t) / s; in place is fine. */
void vebs__similarity_apply(const vebs__similarity *T, const double *x, double *y);
void vebs__similarity_unapply(const vebs__similarity *T, const double *y, double *x);
/* The rotation angle of R in degrees, in [0, 180]. */
double vebs__similarity_angle(const vebs__similarity *T);

#endif
