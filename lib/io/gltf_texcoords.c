/* TEXCOORD_0 for the glTF export: glTF gives each vertex one set of attributes, while an OBJ gives
 * each face corner its own `vt`, so a vertex on a UV seam (whose corners use different `vt`) is
 * written once per distinct uv, and its morph deltas and normals are copied to every copy. The split
 * is kept as a map from written vertices to mesh vertices (vebs_gltf_copy_vertex_map), so a host maps
 * results and reports back. */
#include "io/gltf.h"
#include "io/obj.h"

#include "base/text.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void vebs__gltf_free_texcoords(vebs_gltf *g)
{
    vebs__free(g->ctx, g->out_vertex);
    vebs__free(g->ctx, g->first_out);
    vebs__free(g->ctx, g->out_triangles);
    vebs__free(g->ctx, g->out_uv);
    g->out_vertex = g->first_out = g->out_triangles = NULL;
    g->out_uv = NULL;
    g->out_count = 0;
}

static int compare_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* The written vertex of key (vertex << 32 | uv) among the sorted distinct keys. */
static uint32_t find_key(const uint64_t *keys, uint32_t count, uint64_t key)
{
    uint32_t lo = 0, hi = count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (keys[mid] < key)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

#define NO_UV 0xFFFFFFFFu /* the key's uv of a vertex no corner uses */

VEBS_API int32_t vebs_gltf_set_texcoords(vebs_gltf *g, const double *uvs, uint32_t uv_count,
                                         const uint32_t *corner_uvs, uint64_t corner_count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    if (corner_count == 0 && uv_count == 0) {
        vebs__gltf_free_texcoords(g);
        return VEBS_OK;
    }
    VEBS__CHECK_NULL(uvs);
    VEBS__CHECK_NULL(corner_uvs);
    const vebs__topology *t = g->base->topo;
    uint32_t n = t->vertex_count;
    if (corner_count != t->polygon_index_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_gltf_set_texcoords: %llu corner uv indices, but the base "
                          "mesh's %u polygons have %llu corners", (unsigned long long)corner_count,
                          t->polygon_count, (unsigned long long)t->polygon_index_count);
    for (uint64_t k = 0; k < corner_count; k++)
        if (corner_uvs[k] >= uv_count)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vebs_gltf_set_texcoords: corner %llu references uv %u, but "
                              "%u are given", (unsigned long long)k, corner_uvs[k], uv_count);
    for (size_t i = 0; i < 2 * (size_t)uv_count; i++)
        if (!(fabs(uvs[i]) <= FLT_MAX))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_gltf_set_texcoords: uv %zu's %c = %g is not finite in "
                              "float", i / 2, "uv"[i % 2], uvs[i]);
    vebs_context *ctx = g->ctx;
    /* One key per corner and per vertex (so that vertices no corner uses are written too). */
    uint64_t key_count = corner_count + n;
    if (key_count > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_gltf_set_texcoords: %llu corners, over the limit of %u",
                          (unsigned long long)corner_count, VEBS_MAX_ELEMENTS);
    uint64_t *keys = vebs__malloc_array(ctx, (size_t)key_count, sizeof *keys);
    if (keys == NULL)
        return vebs__out_of_memory("the glTF seam split");
    for (uint64_t k = 0; k < corner_count; k++)
        keys[k] = (uint64_t)t->polygon_indices[k] << 32 | corner_uvs[k];
    for (uint32_t v = 0; v < n; v++)
        keys[corner_count + v] = (uint64_t)v << 32 | NO_UV;
    qsort(keys, (size_t)key_count, sizeof *keys, compare_u64);
    /* Distinct keys; a vertex's NO_UV key (sorted last among its keys) only when it has no other. */
    uint32_t count = 0;
    for (uint64_t k = 0; k < key_count; k++) {
        uint32_t v = (uint32_t)(keys[k] >> 32);
        if (count > 0 && keys[count - 1] == keys[k])
            continue;
        if ((uint32_t)keys[k] == NO_UV && count > 0 && (uint32_t)(keys[count - 1] >> 32) == v)
            continue;
        keys[count++] = keys[k];
    }
    vebs__gltf_free_texcoords(g);
    g->out_vertex = vebs__malloc_array(ctx, count, sizeof *g->out_vertex);
    g->first_out = vebs__malloc_array(ctx, n, sizeof *g->first_out);
    g->out_triangles = vebs__malloc_array(ctx, 3 * (size_t)t->triangle_count, sizeof *g->out_triangles);
    g->out_uv = vebs__malloc_array(ctx, 2 * (size_t)count, sizeof *g->out_uv);
    if (!g->out_vertex || !g->first_out || !g->out_triangles || !g->out_uv) {
        vebs__free(ctx, keys);
        vebs__gltf_free_texcoords(g);
        return vebs__out_of_memory("the glTF seam split");
    }
    g->out_count = count;
    for (uint32_t i = count; i-- > 0;) {
        uint32_t v = (uint32_t)(keys[i] >> 32), uv = (uint32_t)keys[i];
        g->out_vertex[i] = v;
        g->first_out[v] = i;
        /* glTF's uv origin is the top left of the image, OBJ's the bottom left. */
        g->out_uv[2 * (size_t)i] = uv == NO_UV ? 0.0f : (float)uvs[2 * (size_t)uv];
        g->out_uv[2 * (size_t)i + 1] = uv == NO_UV ? 0.0f : (float)(1.0 - uvs[2 * (size_t)uv + 1]);
    }
    /* Triangles in written vertices: the fan of polygon p (mesh.c) has corners (0, c, c + 1). */
    uint32_t tri = 0;
    for (uint32_t p = 0; p < t->polygon_count; p++) {
        uint64_t at = t->polygon_offsets[p];
        for (uint32_t c = 1; c + 1 < t->polygon_sizes[p]; c++, tri++) {
            uint64_t corner[3] = {at, at + c, at + c + 1};
            for (int k = 0; k < 3; k++)
                g->out_triangles[3 * (size_t)tri + k] =
                    find_key(keys, count, (uint64_t)t->polygon_indices[corner[k]] << 32 | corner_uvs[corner[k]]);
        }
    }
    vebs__free(ctx, keys);
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_set_texcoords_obj(vebs_gltf *g, const char *obj_path)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    VEBS__CHECK_NULL(obj_path);
    const vebs__topology *t = g->base->topo;
    vebs__text_file file;
    int32_t status = vebs__text_file_read(g->ctx, obj_path, &file);
    if (status != VEBS_OK)
        return status;
    vebs__obj_texcoords tc = {0};
    status = vebs__obj_parse_texcoords(g->ctx, file.text, file.size, &tc);
    vebs__text_file_free(&file);
    if (status != VEBS_OK)
        return vebs__fail_within(status, "%s", obj_path);
    if (tc.uv_count == 0) {
        vebs__obj_texcoords_free(g->ctx, &tc);
        return vebs__fail(VEBS_ERROR_EMPTY, "%s has no 'vt' lines: no texture coordinates to write", obj_path);
    }
    if (tc.uv_count > VEBS_MAX_ELEMENTS) {
        size_t count = tc.uv_count;
        vebs__obj_texcoords_free(g->ctx, &tc);
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%s has %zu 'vt' lines, over the limit of %u", obj_path, count,
                          VEBS_MAX_ELEMENTS);
    }
    if (tc.corner_count != t->polygon_index_count) {
        size_t count = tc.corner_count;
        vebs__obj_texcoords_free(g->ctx, &tc);
        return vebs__fail(VEBS_ERROR_MISMATCH, "%s has %zu face corners, but the base mesh has %llu: it is not the "
                          "base mesh's file", obj_path, count, (unsigned long long)t->polygon_index_count);
    }
    /* Each corner (taken to be the base's corner of the same number) has its vt. */
    uint32_t *corner_uvs = vebs__malloc_array(g->ctx, tc.corner_count, sizeof *corner_uvs);
    if (corner_uvs == NULL)
        status = vebs__out_of_memory("OBJ texture coordinates");
    for (size_t k = 0; status == VEBS_OK && k < tc.corner_count; k++) {
        if (tc.corner_uvs[k] < 0)
            status = vebs__fail(VEBS_ERROR_PARSE, "%s: face corner %zu has no texture coordinate (every corner "
                                "needs v/vt when the file has vt lines)", obj_path, k);
        corner_uvs[k] = (uint32_t)tc.corner_uvs[k];
    }
    if (status == VEBS_OK)
        status = vebs_gltf_set_texcoords(g, tc.uvs, (uint32_t)tc.uv_count, corner_uvs, tc.corner_count);
    vebs__free(g->ctx, corner_uvs);
    vebs__obj_texcoords_free(g->ctx, &tc);
    return status;
}

VEBS_API int32_t vebs_gltf_copy_vertex_map(const vebs_gltf *g, uint32_t *out, uint32_t capacity)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    VEBS__CHECK_NULL(out);
    uint32_t count = vebs__gltf_out_count(g);
    int32_t status = vebs__check_capacity(capacity, count, "vertex indices");
    if (status != VEBS_OK)
        return status;
    for (uint32_t i = 0; i < count; i++)
        out[i] = vebs__gltf_source_vertex(g, i);
    return VEBS_OK;
}
