/* The glTF reader and rewrite on arbitrary bytes: a read either fails with an error status and a
 * message (and no handle), or gives a file whose meshes either fail likewise or give a welded mesh
 * whose weld map is in range and onto it; a morph target added to such a mesh is written, and the
 * written GLB reads back with the same welded vertex count and one morph target more. */
#include "fuzz.h"

#include <string.h>

#include "vebs/vebs.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    vebs_gltf_file *f = (vebs_gltf_file *)0x1;
    int32_t status = vebs_gltf_file_read_memory(NULL, data, size, &f);
    fuzz_require(vebs_last_error_message() != NULL, "message never NULL");
    if (status != VEBS_OK) {
        fuzz_require(status < 0 && f == NULL, "a failed read returns no file");
        fuzz_require(vebs_last_error_message()[0] != '\0', "a failed read says why");
        return 0;
    }
    for (uint32_t index = 0; index < 3; index++) {
        vebs_mesh *mesh = (vebs_mesh *)0x1;
        status = vebs_gltf_file_get_mesh(f, index, &mesh);
        if (status != VEBS_OK) {
            fuzz_require(status < 0 && mesh == NULL && vebs_last_error_message()[0], "a failed mesh says why");
            continue;
        }
        int64_t n = 0;
        uint32_t files = 0, morphs = 0;
        fuzz_require(vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n) == VEBS_OK && n > 0, "vertex count");
        fuzz_require(vebs_gltf_file_get_counts(f, index, &files, &morphs) == VEBS_OK && files >= n, "counts");
        uint32_t *weld = malloc((size_t)files * sizeof *weld);
        uint8_t *hit = calloc((size_t)n, 1);
        double *x = malloc((size_t)n * 3 * sizeof *x);
        if (weld && hit && x) {
            fuzz_require(vebs_gltf_file_copy_weld_map(f, index, weld, files) == VEBS_OK, "weld map");
            for (uint32_t i = 0; i < files; i++) {
                fuzz_require(weld[i] < (uint64_t)n, "weld map in range");
                hit[weld[i]] = 1;
            }
            for (int64_t v = 0; v < n; v++)
                fuzz_require(hit[v], "every welded vertex has a file vertex");
            for (uint32_t k = 0; k < morphs; k++)
                fuzz_require(vebs_gltf_file_copy_morph(f, index, k, x, (uint32_t)n, 24, VEBS_TYPE_FLOAT64) == VEBS_OK,
                             "morph positions");
            vebs_mesh_copy_positions(mesh, x, (uint32_t)n, 24, VEBS_TYPE_FLOAT64);
            status = vebs_gltf_file_add_morph(f, index, "fuzz \xc3\xa9", x, (uint32_t)n, 24, VEBS_TYPE_FLOAT64);
            uint64_t written = 0;
            if (status == VEBS_OK && vebs_gltf_file_write_memory(f, NULL, 0, &written) == VEBS_OK) {
                uint8_t *out = malloc(written);
                vebs_gltf_file *g = NULL;
                if (out && vebs_gltf_file_write_memory(f, out, written, &written) == VEBS_OK) {
                    fuzz_require(vebs_gltf_file_read_memory(NULL, out, written, &g) == VEBS_OK, "the rewrite reads");
                    vebs_mesh *again = NULL;
                    uint32_t more = 0;
                    int64_t m = 0;
                    fuzz_require(vebs_gltf_file_get_mesh(g, index, &again) == VEBS_OK, "the rewritten mesh reads");
                    vebs_mesh_get_i64(again, VEBS_MESH_VERTEX_COUNT, &m);
                    fuzz_require(vebs_gltf_file_get_counts(g, index, NULL, &more) == VEBS_OK && more == morphs + 1,
                                 "one morph target more");
                    fuzz_require(m == n, "the same welded mesh");
                    vebs_mesh_destroy(again);
                    vebs_gltf_file_destroy(g);
                }
                free(out);
            }
        }
        free(weld), free(hit), free(x);
        vebs_mesh_destroy(mesh);
    }
    vebs_gltf_file_destroy(f);
    return 0;
}
