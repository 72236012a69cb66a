/* The OBJ reader's texture coordinates and the glTF seam split on arbitrary bytes: the texcoord parse
 * fails exactly when the mesh read fails (one parser); when both succeed and every corner names a vt,
 * the builder splits the vertices so that each written vertex copies a mesh vertex, every mesh vertex
 * is written, each triangle's corners copy the mesh triangle's vertices, and the GLB has the size its
 * query gave. */
#include "fuzz.h"

#include <stdlib.h>
#include <string.h>

#include "io/gltf.h"
#include "io/obj.h"
#include "vebs/vebs.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    vebs_mesh *mesh = NULL;
    int32_t read = vebs_obj_read_memory(NULL, data, size, &mesh);
    vebs__obj_texcoords tc = {0};
    int32_t parsed = vebs__obj_parse_texcoords(vebs__context_or_default(NULL), (const char *)data, size, &tc);
    /* One parser: the texcoord parse fails when the read does, and beyond that only on a vt line (whose
     * numbers the mesh read does not need). */
    fuzz_require(read != VEBS_ERROR_PARSE || parsed != VEBS_OK, "the texcoord parse fails when the read's parse does");
    fuzz_require(read != VEBS_OK || parsed == VEBS_OK || strstr(vebs_last_error_message(), "'vt u [v [w]]'"),
                 "beyond the read's failures, only a vt line fails the texcoord parse");
    if (parsed != VEBS_OK || read != VEBS_OK) {
        fuzz_require(tc.uvs == NULL && tc.corner_uvs == NULL, "a failed parse leaves nothing");
        vebs_mesh_destroy(mesh);
        return 0;
    }
    const vebs__topology *t = mesh->topo;
    fuzz_require(tc.corner_count == t->polygon_index_count, "one vt slot per face corner");
    int complete = tc.uv_count > 0 && tc.uv_count <= UINT32_MAX;
    for (size_t k = 0; complete && k < tc.corner_count; k++)
        complete = tc.corner_uvs[k] >= 0 && (size_t)tc.corner_uvs[k] < tc.uv_count;
    vebs_gltf *g = NULL;
    uint32_t *corner_uvs = complete ? malloc(tc.corner_count * sizeof *corner_uvs + 1) : NULL;
    if (corner_uvs && vebs_gltf_create(NULL, mesh, NULL, &g) == VEBS_OK) {
        for (size_t k = 0; k < tc.corner_count; k++)
            corner_uvs[k] = (uint32_t)tc.corner_uvs[k];
        int32_t status = vebs_gltf_set_texcoords(g, tc.uvs, (uint32_t)tc.uv_count, corner_uvs, tc.corner_count);
        if (status == VEBS_OK) {
            uint32_t n = t->vertex_count, out = g->out_count;
            fuzz_require(out >= n, "every mesh vertex is written");
            uint8_t *seen = calloc(n, 1);
            for (uint32_t i = 0; seen && i < out; i++) {
                fuzz_require(g->out_vertex[i] < n, "a written vertex copies a mesh vertex");
                fuzz_require(i == 0 || g->out_vertex[i] >= g->out_vertex[i - 1], "sorted by vertex");
                seen[g->out_vertex[i]] = 1;
            }
            for (uint32_t v = 0; seen && v < n; v++)
                fuzz_require(seen[v] && g->out_vertex[g->first_out[v]] == v, "each vertex has its first copy");
            free(seen);
            for (size_t c = 0; c < 3 * (size_t)t->triangle_count; c++)
                fuzz_require(g->out_vertex[g->out_triangles[c]] == t->triangles[c], "triangles copy the mesh's");
            uint64_t bytes = 0;
            if (vebs_gltf_write_memory(g, NULL, 0, &bytes) == VEBS_OK && bytes < (1u << 24)) {
                uint8_t *glb = malloc(bytes);
                uint64_t again = 0;
                fuzz_require(!glb || (vebs_gltf_write_memory(g, glb, bytes, &again) == VEBS_OK && again == bytes),
                             "the GLB has the size its query gave");
                free(glb);
            }
        } else {
            fuzz_require(status < 0 && vebs_last_error_message()[0] != '\0', "a refused split says why");
        }
    }
    vebs_gltf_destroy(g);
    free(corner_uvs);
    vebs__obj_texcoords_free(vebs__context_or_default(NULL), &tc);
    vebs_mesh_destroy(mesh);
    return 0;
}
