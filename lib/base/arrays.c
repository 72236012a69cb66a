/* Host arrays: pointer + count + byte stride + element type, read into and written from packed
 * doubles (everything inside the library is double). */
#include "base/core.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static uint32_t element_size(int32_t type)
{
    return type == VEBS_TYPE_FLOAT32 ? 4u : type == VEBS_TYPE_FLOAT64 ? 8u : 0u;
}

int32_t vebs__check_positions(const void *positions, uint32_t count, uint32_t stride, int32_t type,
                              const char *name)
{
    uint32_t size = element_size(type);
    if (size == 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: element type %d is not VEBS_TYPE_FLOAT32 (1) or VEBS_TYPE_FLOAT64 (2)",
                          name, type);
    if (stride < 3 * size)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "%s: stride %u bytes is smaller than one vertex (%u bytes)", name, stride, 3 * size);
    if (count > 0 && positions == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: pointer is NULL but count is %u", name, count);
    return VEBS_OK;
}

void vebs__read_position(const void *positions, uint32_t stride, int32_t type, uint32_t i, double *xyz)
{
    const unsigned char *p = (const unsigned char *)positions + (size_t)i * stride;
    if (type == VEBS_TYPE_FLOAT32) {
        float f[3];
        memcpy(f, p, sizeof f);
        xyz[0] = f[0], xyz[1] = f[1], xyz[2] = f[2];
    } else {
        memcpy(xyz, p, 3 * sizeof(double));
    }
}

int32_t vebs__import_positions(const void *positions, uint32_t count, uint32_t stride, int32_t type,
                               double *out, const char *name)
{
    for (uint32_t i = 0; i < count; i++) {
        vebs__read_position(positions, stride, type, i, out + 3 * (size_t)i);
        for (int c = 0; c < 3; c++)
            if (!isfinite(out[3 * (size_t)i + c]))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "%s: vertex %u has a non-finite coordinate %c",
                                  name, i, "xyz"[c]);
    }
    return VEBS_OK;
}

void vebs__export_positions(const double *xyz, uint32_t count, void *out, uint32_t stride, int32_t type)
{
    unsigned char *p = out;
    for (uint32_t i = 0; i < count; i++, p += stride) {
        if (type == VEBS_TYPE_FLOAT32) {
            float f[3] = {(float)xyz[3 * (size_t)i], (float)xyz[3 * (size_t)i + 1], (float)xyz[3 * (size_t)i + 2]};
            memcpy(p, f, sizeof f);
        } else {
            memcpy(p, xyz + 3 * (size_t)i, 3 * sizeof(double));
        }
    }
}

int32_t vebs__copy_positions_out(const double *xyz, uint32_t count, void *out, uint32_t capacity, uint32_t stride,
                                 int32_t type, const char *call)
{
    char name[96];
    snprintf(name, sizeof name, "%s output", call);
    int32_t status = vebs__check_positions(out, capacity, stride, type, name);
    if (status == VEBS_OK)
        status = vebs__check_capacity(capacity, count, "vertices");
    if (status == VEBS_OK)
        vebs__export_positions(xyz, count, out, stride, type);
    return status;
}

int32_t vebs__check_capacity(uint64_t capacity, uint64_t needed, const char *what)
{
    if (capacity < needed)
        return vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "the output holds %llu %s, but %llu are needed",
                          (unsigned long long)capacity, what, (unsigned long long)needed);
    return VEBS_OK;
}
