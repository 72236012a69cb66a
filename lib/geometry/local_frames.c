/* Local frames of a mesh's triangles and their inverses (local_frames.h). */
#include "geometry/local_frames.h"

#include "geometry/gradients.h"

#include <string.h>

uint32_t vebs__local_frames(const double *positions, const uint32_t *triangles, uint32_t triangle_count,
                            double *frames, double *inverses, uint8_t *ok)
{
    uint32_t bad = 0;
    for (uint32_t t = 0; t < triangle_count; t++) {
        double *m = frames + 9 * (size_t)t, *inverse = inverses + 9 * (size_t)t;
        vebs__local_frame(positions, triangles + 3 * (size_t)t, m);
        ok[t] = (uint8_t)vebs__invert3(m, inverse);
        if (!ok[t]) {
            memset(inverse, 0, 9 * sizeof *inverse);
            bad++;
        }
    }
    return bad;
}
