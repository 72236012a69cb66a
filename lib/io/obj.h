/* Wavefront OBJ internals shared within io/: the texture coordinates of a file, read by the same
 * parser as its positions and faces (obj.c), for the glTF export's TEXCOORD_0 (gltf_texcoords.c). */
#ifndef VEBS_OBJ_H
#define VEBS_OBJ_H

#include "geometry/mesh.h"

typedef struct {
    double *uvs;         /* 2 per `vt` line, as written (OBJ's v axis points up) */
    size_t uv_count;
    int64_t *corner_uvs; /* per face corner in file order (the mesh's polygon corners): 0-based vt, -1: none */
    size_t corner_count;
} vebs__obj_texcoords;

/* Parses OBJ text (the checks of vebs_obj_read_memory) for its `vt` lines and the `vt` of each face
 * corner. On failure *out holds nothing to free. */
int32_t vebs__obj_parse_texcoords(vebs_context *ctx, const char *text, size_t size, vebs__obj_texcoords *out);
void vebs__obj_texcoords_free(vebs_context *ctx, vebs__obj_texcoords *t);

#endif
