#include "cli_gltf.h"

const cli_choice CLI_GLTF_UNITS[] = {{"cm", 10}, {"mm", 1}, {"m", 1000}, {NULL, 0}};

void cli_gltf_defaults(cli_gltf_options *o)
{
    o->unit = 10;
    o->no_normals = 0;
    o->lines = 0;
    o->sparse = -1;
    o->quantize = 0;
}

int32_t cli_gltf_create(vebs_context *ctx, const vebs_mesh *base, const char *obj_path, const char *name,
                        const cli_gltf_options *o, vebs_gltf **out)
{
    vebs_gltf *g = NULL;
    int32_t status = vebs_gltf_create(ctx, base, name, &g);
    if (status >= 0)
        status = vebs_gltf_set_f64(g, VEBS_GLTF_UNIT_SCALE, o->unit / 1000.0);
    if (status >= 0)
        status = vebs_gltf_set_i32(g, VEBS_GLTF_NORMALS, !o->no_normals);
    if (status >= 0 && o->sparse >= 0)
        status = vebs_gltf_set_i32(g, VEBS_GLTF_SPARSE, 1);
    if (status >= 0)
        status = vebs_gltf_set_i32(g, VEBS_GLTF_QUANTIZE, o->quantize);
    if (status >= 0 && o->sparse >= 0)
        status = vebs_gltf_set_f64(g, VEBS_GLTF_SPARSE_TOLERANCE, o->sparse);
    if (status >= 0) {
        /* An OBJ without vt has no texture coordinates to write: not an error. */
        status = vebs_gltf_set_texcoords_obj(g, obj_path);
        if (status == VEBS_ERROR_EMPTY)
            status = VEBS_OK;
    }
    if (status < 0) {
        vebs_gltf_destroy(g);
        return status;
    }
    *out = g;
    return VEBS_OK;
}
