/* A mesh of a glTF file as a vebs_mesh with its morph targets.
 *
 * Read: the mesh's primitives in TRIANGLES mode (4, the default): POSITION, NORMAL (for the weld only),
 * the indices (or 0, 1, 2, ... without them), and per morph target its POSITION deltas. Primitives
 * that share a POSITION accessor share their vertices. Points and lines (modes 0 to 3) are not part of
 * the surface and are left out (the rewrite gives them zero morph targets); strips and fans (5, 6) are
 * refused. Positions are mesh-local: the node transforms that place the mesh in the scene are not
 * applied (a result is written back in the same mesh-local space, so the file's nodes still place it).
 * Morph target k's positions are base + delta_k; its name is mesh.extras.targetNames[k] when that is
 * an array of as many strings, else "target k". The split vertices are then welded (gltf_weld.c). */
#include "io/gltf_file.h"

#include <stdio.h>
#include <string.h>

void vebs__gltf_mesh_free(vebs_context *ctx, vebs__gltf_mesh *m)
{
    vebs__free(ctx, m->block_accessor);
    vebs__free(ctx, m->block_start);
    vebs__free(ctx, m->block_primitive);
    vebs__free(ctx, m->file_positions);
    vebs__free(ctx, m->weld);
    vebs__free(ctx, m->first_file);
    vebs_mesh_destroy(m->mesh);
    for (uint32_t k = 0; m->morph_names && k < m->morph_count; k++)
        vebs__free(ctx, m->morph_names[k]);
    vebs__free(ctx, m->morph_names);
    vebs__free(ctx, m->morphs);
    for (uint32_t k = 0; k < m->added_count; k++)
        vebs__free(ctx, m->added_names[k]);
    vebs__free(ctx, m->added_names);
    vebs__free(ctx, m->added_deltas);
    memset(m, 0, sizeof *m);
}

static char *copy_text(vebs_context *ctx, const char *text)
{
    size_t n = strlen(text) + 1;
    char *copy = vebs__malloc(ctx, n);
    if (copy)
        memcpy(copy, text, n);
    return copy;
}

/* What the pass over the primitives collects. */
typedef struct {
    uint32_t *triangles;    /* 3 per triangle, file vertices */
    uint64_t triangle_count, triangle_capacity;
    double *normals;        /* 3 per file vertex; zeros where a block has no NORMAL */
    double *morphs;         /* morph_count * 3 * file_count, absolute */
} collected;

static int32_t grow(vebs_context *ctx, void **data, uint64_t *capacity, uint64_t needed, size_t element)
{
    if (needed <= *capacity)
        return VEBS_OK;
    uint64_t c = *capacity ? *capacity : 1024;
    while (c < needed)
        c *= 2;
    void *grown = vebs__realloc(ctx, *data, (size_t)c * element);
    if (grown == NULL)
        return vebs__out_of_memory("a glTF mesh");
    *data = grown, *capacity = c;
    return VEBS_OK;
}

/* The triangle primitives' blocks: their POSITION accessors, counts and first primitives. */
static int32_t find_blocks(vebs_gltf_file *f, vebs__gltf_mesh *m, const json_t *primitives, const char *mesh_path)
{
    vebs_context *ctx = f->base.ctx;
    size_t n = json_array_size(primitives);
    m->block_accessor = vebs__malloc_array(ctx, n, sizeof *m->block_accessor);
    m->block_start = vebs__malloc_array(ctx, n + 1, sizeof *m->block_start);
    m->block_primitive = vebs__malloc_array(ctx, n, sizeof *m->block_primitive);
    if (!m->block_accessor || !m->block_start || !m->block_primitive)
        return vebs__out_of_memory("a glTF mesh");
    uint64_t total = 0;
    for (size_t p = 0; p < n; p++) {
        char path[VEBS__GLTF_PATH];
        snprintf(path, sizeof path, "%.60s.primitives[%zu]", mesh_path, p);
        const json_t *prim = json_array_get(primitives, p);
        if (!json_is_object(prim))
            return vebs__fail(VEBS_ERROR_PARSE, "%s: not an object", path);
        json_int_t mode, position;
        int32_t status = vebs__gltf_integer(prim, "mode", 4, path, &mode);
        if (status != VEBS_OK)
            return status;
        if (mode == 5 || mode == 6)
            return vebs__fail(VEBS_ERROR_PARSE, "%s.mode: %lld (triangle %s) is not read; export triangles", path,
                              (long long)mode, mode == 5 ? "strips" : "fans");
        if (mode != 4)
            continue;
        const json_t *attributes = json_object_get(prim, "attributes");
        if (!json_is_object(attributes))
            return vebs__fail(VEBS_ERROR_PARSE, "%s.attributes: missing or not an object", path);
        snprintf(path + strlen(path), sizeof path - strlen(path), ".attributes");
        if ((status = vebs__gltf_integer(attributes, "POSITION", -1, path, &position)) != VEBS_OK)
            return status;
        uint32_t b = 0;
        while (b < m->block_count && m->block_accessor[b] != (uint32_t)position)
            b++;
        if (b < m->block_count)
            continue;
        snprintf(path + strlen(path), sizeof path - strlen(path), ".POSITION");
        uint64_t count;
        if ((status = vebs__gltf_accessor_count(f, position, path, 3, &count)) != VEBS_OK)
            return status;
        if (total + count > VEBS_MAX_ELEMENTS)
            return vebs__fail(VEBS_ERROR_TOO_LARGE, "%s: the mesh's vertices add up to more than 2^31 - 1", path);
        m->block_accessor[b] = (uint32_t)position, m->block_primitive[b] = (uint32_t)p;
        m->block_start[b] = (uint32_t)total;
        total += count;
        m->block_count++;
    }
    m->block_start[m->block_count] = (uint32_t)total;
    m->file_count = (uint32_t)total;
    if (m->block_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "%s: no primitive of triangles (mode 4)", mesh_path);
    return VEBS_OK;
}

/* Positions, normals and morph targets of each block, from its first primitive. */
static int32_t read_blocks(vebs_gltf_file *f, vebs__gltf_mesh *m, const json_t *primitives, const char *mesh_path,
                           collected *c)
{
    vebs_context *ctx = f->base.ctx;
    size_t n3 = 3 * (size_t)m->file_count;
    m->file_positions = vebs__malloc_array(ctx, n3, sizeof(double));
    c->normals = vebs__calloc(ctx, n3 ? n3 : 1, sizeof(double));
    const json_t *targets0 = json_object_get(json_array_get(primitives, m->block_primitive[0]), "targets");
    size_t morphs = json_is_array(targets0) ? json_array_size(targets0) : 0;
    if (morphs > 65535)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%.60s.primitives[%u].targets: %zu morph targets", mesh_path,
                          m->block_primitive[0], morphs);
    /* What the morph targets take (twice: per file vertex and welded) is bounded, as files can name
     * many targets without data: 2^25 vertex positions, e.g. 300 targets of 110,000 vertices. */
    if ((uint64_t)morphs * m->file_count > (1u << 25))
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%.60s.primitives[%u].targets: %zu morph targets of %u vertices, "
                          "more than the 2^25 positions read", mesh_path, m->block_primitive[0], morphs, m->file_count);
    m->morph_count = (uint32_t)morphs;
    c->morphs = morphs ? vebs__malloc_array(ctx, morphs * n3, sizeof(double)) : NULL;
    if (!m->file_positions || !c->normals || (morphs && !c->morphs))
        return vebs__out_of_memory("a glTF mesh");
    double *delta = NULL;
    int32_t status = VEBS_OK;
    for (uint32_t b = 0; b < m->block_count && status == VEBS_OK; b++) {
        char path[VEBS__GLTF_PATH];
        uint32_t p = m->block_primitive[b];
        const json_t *prim = json_array_get(primitives, p), *attributes = json_object_get(prim, "attributes");
        uint64_t count = m->block_start[b + 1] - m->block_start[b];
        double *x = m->file_positions + 3 * (size_t)m->block_start[b];
        snprintf(path, sizeof path, "%.60s.primitives[%u].attributes.POSITION", mesh_path, p);
        if ((status = vebs__gltf_read_accessor(f, m->block_accessor[b], path, 3, x, &count)) != VEBS_OK)
            break;
        json_int_t normal;
        snprintf(path, sizeof path, "%.60s.primitives[%u].attributes", mesh_path, p);
        if ((status = vebs__gltf_integer(attributes, "NORMAL", INT32_MAX, path, &normal)) != VEBS_OK)
            break;
        strncat(path, ".NORMAL", sizeof path - strlen(path) - 1);
        if (normal != INT32_MAX &&
            (status = vebs__gltf_read_accessor(f, normal, path, 3, c->normals + 3 * (size_t)m->block_start[b], &count)) !=
                VEBS_OK)
            break;
        const json_t *targets = json_object_get(prim, "targets");
        size_t own = json_is_array(targets) ? json_array_size(targets) : 0;
        if (own != morphs) {
            status = vebs__fail(VEBS_ERROR_MISMATCH, "%.60s.primitives[%u].targets: %zu morph targets, but primitive %u "
                                "has %zu (all primitives of a mesh must have the same)", mesh_path, p, own,
                                m->block_primitive[0], morphs);
            break;
        }
        if (morphs && delta == NULL && (delta = vebs__malloc_array(ctx, n3, sizeof *delta)) == NULL) {
            status = vebs__out_of_memory("a glTF morph target");
            break;
        }
        for (size_t k = 0; k < morphs && status == VEBS_OK; k++) {
            snprintf(path, sizeof path, "%.60s.primitives[%u].targets[%zu]", mesh_path, p, k);
            json_int_t accessor;
            double *out = c->morphs + k * n3 + 3 * (size_t)m->block_start[b];
            status = vebs__gltf_integer(json_array_get(targets, k), "POSITION", INT32_MAX, path, &accessor);
            if (status != VEBS_OK)
                break;
            strncat(path, ".POSITION", sizeof path - strlen(path) - 1);
            if (accessor == INT32_MAX)
                memset(delta, 0, 3 * count * sizeof *delta);
            else if ((status = vebs__gltf_read_accessor(f, accessor, path, 3, delta, &count)) != VEBS_OK)
                break;
            for (size_t i = 0; i < 3 * count; i++)
                out[i] = x[i] + delta[i];
        }
    }
    vebs__free(ctx, delta);
    return status;
}

/* The triangles of every triangle primitive, in file vertices. */
static int32_t read_triangles(vebs_gltf_file *f, vebs__gltf_mesh *m, const json_t *primitives, const char *mesh_path,
                              collected *c)
{
    vebs_context *ctx = f->base.ctx;
    double *indices = NULL;
    uint64_t capacity = 0;
    int32_t status = VEBS_OK;
    for (size_t p = 0; p < json_array_size(primitives) && status == VEBS_OK; p++) {
        const json_t *prim = json_array_get(primitives, p);
        char path[VEBS__GLTF_PATH];
        snprintf(path, sizeof path, "%.60s.primitives[%zu]", mesh_path, p);
        json_int_t mode, position, accessor;
        vebs__gltf_integer(prim, "mode", 4, path, &mode); /* checked by find_blocks */
        if (mode != 4)
            continue;
        vebs__gltf_integer(json_object_get(prim, "attributes"), "POSITION", 0, path, &position);
        uint32_t b = 0;
        while (m->block_accessor[b] != (uint32_t)position)
            b++;
        uint64_t block = m->block_start[b + 1] - m->block_start[b], count = 0;
        if ((status = vebs__gltf_integer(prim, "indices", INT32_MAX, path, &accessor)) != VEBS_OK)
            break;
        strncat(path, ".indices", sizeof path - strlen(path) - 1);
        if (accessor != INT32_MAX) {
            if ((status = vebs__gltf_accessor_count(f, accessor, path, 1, &count)) != VEBS_OK)
                break;
            /* the spec's index types: unsigned 8-, 16- or 32-bit integers, not normalized */
            const json_t *a = json_array_get(json_object_get(f->root, "accessors"), (size_t)accessor);
            json_int_t type = json_integer_value(json_object_get(a, "componentType"));
            if ((type != 5121 && type != 5123 && type != 5125) || json_is_true(json_object_get(a, "normalized"))) {
                status = vebs__fail(VEBS_ERROR_PARSE, "%s (accessor %lld): componentType %lld%s; indices are unsigned "
                                    "integers (5121, 5123, 5125), not normalized", path, (long long)accessor,
                                    (long long)type, json_is_true(json_object_get(a, "normalized")) ? " normalized" : "");
                break;
            }
            if ((status = grow(ctx, (void **)&indices, &capacity, count ? count : 1, sizeof *indices)) != VEBS_OK ||
                (status = vebs__gltf_read_accessor(f, accessor, path, 1, indices, &count)) != VEBS_OK)
                break;
        } else {
            count = block;
        }
        if (count % 3 != 0) {
            status = vebs__fail(VEBS_ERROR_PARSE, "%s: %llu indices, not a multiple of 3 (triangles)", path,
                                (unsigned long long)count);
            break;
        }
        if (c->triangle_count + count / 3 > VEBS_MAX_ELEMENTS) {
            status = vebs__fail(VEBS_ERROR_TOO_LARGE, "%s: the mesh's triangles add up to more than 2^31 - 1", path);
            break;
        }
        if ((status = grow(ctx, (void **)&c->triangles, &c->triangle_capacity, 3 * (c->triangle_count + count / 3),
                           sizeof *c->triangles)) != VEBS_OK)
            break;
        uint32_t *t = c->triangles + 3 * c->triangle_count;
        for (uint64_t i = 0; i < count; i++) {
            uint64_t v = accessor != INT32_MAX ? (uint64_t)indices[i] : i;
            if (v >= block) {
                status = vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s: index %llu is %llu, but POSITION has %llu vertices",
                                    path, (unsigned long long)i, (unsigned long long)v, (unsigned long long)block);
                break;
            }
            t[i] = m->block_start[b] + (uint32_t)v;
        }
        c->triangle_count += count / 3;
    }
    vebs__free(ctx, indices);
    if (status == VEBS_OK && c->triangle_count == 0)
        status = vebs__fail(VEBS_ERROR_EMPTY, "%s: its triangle primitives have no triangles", mesh_path);
    return status;
}

static int32_t read_names(vebs_gltf_file *f, vebs__gltf_mesh *m, const json_t *mesh)
{
    vebs_context *ctx = f->base.ctx;
    const json_t *names = json_object_get(json_object_get(mesh, "extras"), "targetNames");
    int use = json_is_array(names) && json_array_size(names) == m->morph_count;
    for (uint32_t k = 0; use && k < m->morph_count; k++)
        use = json_is_string(json_array_get(names, k));
    m->morph_names = vebs__calloc(ctx, m->morph_count ? m->morph_count : 1, sizeof *m->morph_names);
    if (m->morph_names == NULL)
        return vebs__out_of_memory("glTF morph target names");
    for (uint32_t k = 0; k < m->morph_count; k++) {
        char fallback[32];
        snprintf(fallback, sizeof fallback, "target %u", k);
        m->morph_names[k] = copy_text(ctx, use ? json_string_value(json_array_get(names, k)) : fallback);
        if (m->morph_names[k] == NULL)
            return vebs__out_of_memory("glTF morph target names");
    }
    return VEBS_OK;
}

/* The welded mesh and morph targets from the file vertices. */
static int32_t build(vebs_gltf_file *f, vebs__gltf_mesh *m, const collected *c)
{
    vebs_context *ctx = f->base.ctx;
    uint32_t n = 0;
    int32_t status = vebs__gltf_weld(ctx, m, c->triangles, (uint32_t)c->triangle_count, c->normals, c->morphs,
                                     m->morph_count, &n);
    if (status != VEBS_OK)
        return status;
    double *x = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *x);
    uint32_t *t = vebs__malloc_array(ctx, 3 * (size_t)c->triangle_count, sizeof *t);
    m->morphs = m->morph_count ? vebs__malloc_array(ctx, (size_t)m->morph_count * 3 * n, sizeof *m->morphs) : NULL;
    if (!x || !t || (m->morph_count && !m->morphs)) {
        vebs__free(ctx, x);
        vebs__free(ctx, t);
        return vebs__out_of_memory("a glTF mesh");
    }
    for (uint32_t v = 0; v < n; v++) {
        memcpy(x + 3 * (size_t)v, m->file_positions + 3 * (size_t)m->first_file[v], 3 * sizeof *x);
        for (uint32_t k = 0; k < m->morph_count; k++)
            memcpy(m->morphs + ((size_t)k * n + v) * 3, c->morphs + ((size_t)k * m->file_count + m->first_file[v]) * 3,
                   3 * sizeof *x);
    }
    for (size_t i = 0; i < 3 * (size_t)c->triangle_count; i++)
        t[i] = m->weld[c->triangles[i]];
    status = vebs__mesh_build(ctx, x, n, NULL, (uint32_t)c->triangle_count, t, 3 * c->triangle_count, &m->mesh);
    vebs__free(ctx, x);
    vebs__free(ctx, t);
    return status;
}

int32_t vebs__gltf_load_mesh(vebs_gltf_file *f, uint32_t index, vebs__gltf_mesh **out)
{
    for (uint32_t i = 0; i < f->mesh_count; i++)
        if (f->meshes[i].index == index) {
            *out = &f->meshes[i];
            return VEBS_OK;
        }
    vebs_context *ctx = f->base.ctx;
    char mesh_path[VEBS__GLTF_PATH];
    snprintf(mesh_path, sizeof mesh_path, "meshes[%u]", index);
    const json_t *meshes = json_object_get(f->root, "meshes");
    const json_t *mesh = json_array_get(meshes, index);
    if (!json_is_object(mesh))
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s: mesh %u out of range (the file has %zu)", mesh_path, index,
                          json_is_array(meshes) ? json_array_size(meshes) : 0);
    const json_t *primitives = json_object_get(mesh, "primitives");
    if (!json_is_array(primitives) || json_array_size(primitives) == 0)
        return vebs__fail(VEBS_ERROR_PARSE, "%s.primitives: missing or empty", mesh_path);
    vebs__gltf_mesh *grown = vebs__realloc(ctx, f->meshes, (f->mesh_count + 1) * sizeof *grown);
    if (grown == NULL)
        return vebs__out_of_memory("a glTF mesh");
    f->meshes = grown;
    vebs__gltf_mesh m = {0};
    m.index = index;
    collected c = {0};
    int32_t status = find_blocks(f, &m, primitives, mesh_path);
    if (status == VEBS_OK)
        status = read_blocks(f, &m, primitives, mesh_path, &c);
    if (status == VEBS_OK)
        status = read_triangles(f, &m, primitives, mesh_path, &c);
    if (status == VEBS_OK)
        status = read_names(f, &m, mesh);
    if (status == VEBS_OK)
        status = build(f, &m, &c);
    vebs__free(ctx, c.triangles);
    vebs__free(ctx, c.normals);
    vebs__free(ctx, c.morphs);
    if (status != VEBS_OK) {
        vebs__gltf_mesh_free(ctx, &m);
        return status;
    }
    f->meshes[f->mesh_count] = m;
    *out = &f->meshes[f->mesh_count++];
    return VEBS_OK;
}

/* ---- The public queries ------------------------------------------------------------------------- */

int32_t vebs__gltf_file_mesh(vebs_gltf_file *f, uint32_t mesh, const char *caller, vebs__gltf_mesh **out)
{
    vebs__clear_error();
    if (f == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: argument 'file' is NULL", caller);
    return vebs__gltf_load_mesh(f, mesh, out);
}

VEBS_API int32_t vebs_gltf_file_get_mesh(vebs_gltf_file *f, uint32_t mesh, vebs_mesh **out)
{
    VEBS__CHECK_NULL(out);
    *out = NULL;
    vebs__gltf_mesh *m;
    int32_t status = vebs__gltf_file_mesh(f, mesh, __func__, &m);
    if (status != VEBS_OK)
        return status;
    vebs__object_retain(&m->mesh->base);
    *out = m->mesh;
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_file_get_counts(vebs_gltf_file *f, uint32_t mesh, uint32_t *file_vertex_count,
                                           uint32_t *morph_count)
{
    vebs__gltf_mesh *m;
    int32_t status = vebs__gltf_file_mesh(f, mesh, __func__, &m);
    if (status != VEBS_OK)
        return status;
    if (file_vertex_count)
        *file_vertex_count = m->file_count;
    if (morph_count)
        *morph_count = m->morph_count;
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_file_copy_morph_name(vebs_gltf_file *f, uint32_t mesh, uint32_t morph, char *out,
                                                uint32_t capacity, uint32_t *length)
{
    VEBS__CHECK_NULL(length);
    vebs__gltf_mesh *m;
    int32_t status = vebs__gltf_file_mesh(f, mesh, __func__, &m);
    if (status != VEBS_OK)
        return status;
    if (morph >= m->morph_count)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vebs_gltf_file_copy_morph_name: morph target %u, but mesh %u has "
                          "%u", morph, mesh, m->morph_count);
    size_t n = strlen(m->morph_names[morph]);
    *length = (uint32_t)n;
    if (out == NULL && capacity == 0)
        return VEBS_OK;
    VEBS__CHECK_NULL(out);
    if ((status = vebs__check_capacity(capacity, n + 1, "bytes (the name and its NUL)")) != VEBS_OK)
        return status;
    memcpy(out, m->morph_names[morph], n + 1);
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_file_copy_morph(vebs_gltf_file *f, uint32_t mesh, uint32_t morph, void *out,
                                           uint32_t count, uint32_t stride, int32_t type)
{
    vebs__gltf_mesh *m;
    int32_t status = vebs__gltf_file_mesh(f, mesh, __func__, &m);
    if (status != VEBS_OK)
        return status;
    uint32_t n = m->mesh->topo->vertex_count;
    if (morph >= m->morph_count)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vebs_gltf_file_copy_morph: morph target %u, but mesh %u has %u",
                          morph, mesh, m->morph_count);
    if ((status = vebs__check_positions(out, count, stride, type, "vebs_gltf_file_copy_morph: out")) != VEBS_OK)
        return status;
    if (count != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_gltf_file_copy_morph: out holds %u vertices, but the welded mesh "
                          "has %u", count, n);
    vebs__export_positions(m->morphs + (size_t)morph * 3 * n, n, out, stride, type);
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_file_copy_weld_map(vebs_gltf_file *f, uint32_t mesh, uint32_t *out, uint32_t capacity)
{
    VEBS__CHECK_NULL(out);
    vebs__gltf_mesh *m;
    int32_t status = vebs__gltf_file_mesh(f, mesh, __func__, &m);
    if (status != VEBS_OK)
        return status;
    if ((status = vebs__check_capacity(capacity, m->file_count, "file vertices")) != VEBS_OK)
        return status;
    memcpy(out, m->weld, (size_t)m->file_count * sizeof *out);
    return VEBS_OK;
}
