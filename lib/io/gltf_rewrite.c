/* Writing a glTF file read by vebs_gltf_file_read again as GLB, with morph targets added to its meshes.
 *
 * The JSON tree jansson read is copied, extended and dumped; everything not named here is kept as it
 * was (other meshes, nodes, skins, materials, textures, images, animations of other nodes,
 * extensions, extras, unknown members). The binary chunk is the file's buffer 0 byte for byte (the
 * GLB's BIN chunk, or the one buffer of a .gltf, whose uri is then dropped), then the new data, each
 * new bufferView 4-byte aligned. What is extended, per mesh with added morph targets:
 *   - every primitive's `targets` gets one {"POSITION": accessor} per added target: in a triangle
 *     primitive, the float VEC3 deltas of its vertices (every copy of a welded vertex gets that
 *     vertex's delta, so seams stay closed), with the min/max the spec requires; in a point or line
 *     primitive, an accessor without bufferView (zeros), so that all primitives have as many targets;
 *   - mesh.extras.targetNames gets the new names (created with the file's names when absent);
 *   - mesh.weights and the weights of every node using the mesh get a 0 per added target;
 *   - an animation sampler driving the weights of such a node gets a new output accessor, its old
 *     values with a 0 per added target in every keyframe (three groups per keyframe for CUBICSPLINE);
 *     a sampler that also drives something else (the lines of vebs's own export) is copied first, so
 *     that the other keeps its values.
 * buffers[0].byteLength is the new length. Positions are mesh-local, as read. */
#include "io/gltf_file.h"
#include "io/gltf_json.h"

#include "base/text.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GLB_MAGIC 0x46546C67u
#define GLB_CHUNK_JSON 0x4E4F534Au
#define GLB_CHUNK_BIN 0x004E4942u

VEBS_API int32_t vebs_gltf_file_add_morph(vebs_gltf_file *f, uint32_t mesh, const char *name, const void *positions,
                                          uint32_t count, uint32_t stride, int32_t type)
{
    VEBS__CHECK_NULL(name);
    vebs__gltf_mesh *m;
    int32_t status = vebs__gltf_file_mesh(f, mesh, __func__, &m);
    if (status != VEBS_OK)
        return status;
    vebs_context *ctx = f->base.ctx;
    uint32_t n = m->mesh->topo->vertex_count;
    if ((status = vebs__check_positions(positions, count, stride, type, "vebs_gltf_file_add_morph: positions")) !=
        VEBS_OK)
        return status;
    if (count != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_gltf_file_add_morph: '%s' has %u vertices, but the welded mesh %u "
                          "has %u", name, count, mesh, n);
    if (name[0] == '\0')
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_file_add_morph: the name is empty");
    json_t *check = json_string(name);
    if (check == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_file_add_morph: the name is not valid UTF-8");
    json_decref(check);
    for (uint32_t k = 0; k < m->morph_count + m->added_count; k++)
        if (strcmp(k < m->morph_count ? m->morph_names[k] : m->added_names[k - m->morph_count], name) == 0)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_file_add_morph: mesh %u already has a morph "
                              "target named '%s'", mesh, name);
    if (m->added_count == m->added_capacity) {
        uint32_t capacity = m->added_capacity ? 2 * m->added_capacity : 16;
        char **names = vebs__realloc(ctx, m->added_names, capacity * sizeof *names);
        if (names == NULL)
            return vebs__out_of_memory("glTF morph targets");
        m->added_names = names;
        float *deltas = vebs__realloc(ctx, m->added_deltas, (size_t)capacity * 3 * n * sizeof *deltas);
        if (deltas == NULL)
            return vebs__out_of_memory("glTF morph targets");
        m->added_deltas = deltas;
        m->added_capacity = capacity;
    }
    float *d = m->added_deltas + (size_t)m->added_count * 3 * n;
    const double *base = m->mesh->positions;
    for (uint32_t v = 0; v < n; v++) {
        double x[3];
        vebs__read_position(positions, stride, type, v, x);
        for (int c = 0; c < 3; c++) {
            double delta = x[c] - base[3 * (size_t)v + c];
            if (!(fabs(delta) <= FLT_MAX))
                return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_gltf_file_add_morph: '%s' moves vertex %u by %g along "
                                  "%c, not a finite float", name, v, delta, "xyz"[c]);
            d[3 * (size_t)v + c] = (float)delta;
        }
    }
    size_t length = strlen(name) + 1;
    if ((m->added_names[m->added_count] = vebs__malloc(ctx, length)) == NULL)
        return vebs__out_of_memory("a glTF morph target name");
    memcpy(m->added_names[m->added_count], name, length);
    m->added_count++;
    return VEBS_OK;
}

/* ---- The new binary data ------------------------------------------------------------------------ */

typedef struct {
    vebs_context *ctx;
    uint8_t *data;
    uint64_t length, capacity;
    json_t *root;             /* the copy being extended */
    json_t *views, *accessors;
    int failed;
} appendix;

static int append(appendix *a, const void *bytes, uint64_t size)
{
    if (a->length + size + 3 > a->capacity) {
        uint64_t c = a->capacity ? a->capacity : 1 << 16;
        while (c < a->length + size + 3)
            c *= 2;
        uint8_t *grown = vebs__realloc(a->ctx, a->data, (size_t)c);
        if (grown == NULL)
            return a->failed = 1, 0;
        a->data = grown, a->capacity = c;
    }
    memcpy(a->data + a->length, bytes, (size_t)size);
    a->length += size;
    return 1;
}

static void put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24);
}

/* A new accessor of `count` float elements of `components` (values, little-endian) on a new view at
 * `base` + its offset in the appendix; min/max when `bounds`. Returns its index, or -1. */
static json_int_t add_float_accessor(appendix *a, uint64_t base, const float *values, uint64_t count, int components,
                                     int bounds, int vertex_data)
{
    while (a->length % 4)
        append(a, "", 1);
    uint64_t offset = a->length;
    float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
    for (uint64_t i = 0; i < count * components && !a->failed; i++) {
        uint32_t bits;
        memcpy(&bits, &values[i], 4);
        uint8_t b[4];
        put_le32(b, bits);
        append(a, b, 4);
        lo[i % components] = fminf(lo[i % components], values[i]);
        hi[i % components] = fmaxf(hi[i % components], values[i]);
    }
    json_t *view =
        vebs__gltf_view_json(base + offset, count * components * 4, vertex_data ? VEBS__GL_ARRAY_BUFFER : 0, 0);
    static const char *const types[] = {"", "SCALAR", "VEC2", "VEC3"};
    json_t *acc = vebs__gltf_accessor_json((json_int_t)json_array_size(a->views), VEBS__GL_FLOAT, count,
                                           types[components], 0, bounds && count ? components : 0, lo, hi);
    if (!view || !acc || json_array_append_new(a->views, view) != 0 || json_array_append_new(a->accessors, acc) != 0) {
        a->failed = 1;
        return -1;
    }
    return (json_int_t)json_array_size(a->accessors) - 1;
}

/* An accessor of `count` zero VEC3 (no bufferView), for the targets of point and line primitives. */
static json_int_t add_zero_accessor(appendix *a, json_int_t count)
{
    static const float zero[3] = {0, 0, 0};
    json_t *acc = vebs__gltf_accessor_json(-1, VEBS__GL_FLOAT, (uint64_t)count, "VEC3", 0, 3, zero, zero);
    if (!acc || json_array_append_new(a->accessors, acc) != 0) {
        a->failed = 1;
        return -1;
    }
    return (json_int_t)json_array_size(a->accessors) - 1;
}

static json_t *array_member(json_t *object, const char *key)
{
    json_t *v = json_object_get(object, key);
    if (v == NULL) {
        v = json_array();
        if (v == NULL || json_object_set_new(object, key, v) != 0)
            return NULL;
    }
    return json_is_array(v) ? v : NULL;
}

static void append_zeros(json_t *array, uint32_t count)
{
    for (uint32_t k = 0; k < count; k++)
        json_array_append_new(array, json_real(0));
}

/* ---- Extending the JSON ------------------------------------------------------------------------- */

static int32_t extend_mesh(const vebs_gltf_file *f, const vebs__gltf_mesh *m, appendix *a, uint64_t base)
{
    vebs_context *ctx = f->base.ctx;
    char path[VEBS__GLTF_PATH];
    json_t *mesh = json_array_get(json_object_get(a->root, "meshes"), m->index);
    json_t *primitives = json_object_get(mesh, "primitives");
    uint32_t n = m->mesh->topo->vertex_count;
    /* one accessor per block and added target */
    json_int_t *block_accessors = vebs__malloc_array(ctx, (size_t)m->block_count * m->added_count, sizeof(json_int_t));
    float *deltas = vebs__malloc_array(ctx, 3 * (size_t)m->file_count, sizeof *deltas);
    if (!block_accessors || !deltas) {
        vebs__free(ctx, block_accessors);
        vebs__free(ctx, deltas);
        return vebs__out_of_memory("the glTF rewrite");
    }
    for (uint32_t b = 0; b < m->block_count; b++)
        for (uint32_t k = 0; k < m->added_count; k++) {
            uint32_t first = m->block_start[b], count = m->block_start[b + 1] - first;
            const float *d = m->added_deltas + (size_t)k * 3 * n;
            for (uint32_t i = 0; i < count; i++)
                memcpy(deltas + 3 * (size_t)i, d + 3 * (size_t)m->weld[first + i], 3 * sizeof *deltas);
            block_accessors[(size_t)b * m->added_count + k] = add_float_accessor(a, base, deltas, count, 3, 1, 1);
        }
    vebs__free(ctx, deltas);
    for (size_t p = 0; p < json_array_size(primitives) && !a->failed; p++) {
        json_t *prim = json_array_get(primitives, p);
        snprintf(path, sizeof path, "meshes[%u].primitives[%zu]", m->index, p);
        json_int_t mode = 4, position = -1;
        vebs__gltf_integer(prim, "mode", 4, path, &mode);
        vebs__gltf_integer(json_object_get(prim, "attributes"), "POSITION", -1, path, &position);
        json_t *targets = array_member(prim, "targets");
        if (targets == NULL) {
            vebs__free(ctx, block_accessors);
            return vebs__fail(VEBS_ERROR_PARSE, "%s.targets: not an array", path);
        }
        uint32_t b = 0;
        while (mode == 4 && m->block_accessor[b] != (uint32_t)position)
            b++;
        uint64_t count = 0;
        if (mode != 4 && position >= 0 && vebs__gltf_accessor_count(f, position, path, 3, &count) != VEBS_OK)
            count = 0;
        for (uint32_t k = 0; k < m->added_count; k++) {
            json_int_t acc = mode == 4 ? block_accessors[(size_t)b * m->added_count + k]
                                       : add_zero_accessor(a, (json_int_t)count);
            json_array_append_new(targets, json_pack("{s:I}", "POSITION", acc));
        }
    }
    vebs__free(ctx, block_accessors);
    /* names */
    json_t *extras = json_object_get(mesh, "extras");
    if (extras == NULL && json_object_set_new(mesh, "extras", extras = json_object()) != 0)
        a->failed = 1;
    if (!json_is_object(extras))
        return vebs__fail(VEBS_ERROR_PARSE, "meshes[%u].extras: not an object, so targetNames cannot be added",
                          m->index);
    json_t *names = json_object_get(extras, "targetNames");
    if (!json_is_array(names) || json_array_size(names) != m->morph_count) {
        names = json_array();
        for (uint32_t k = 0; k < m->morph_count; k++)
            json_array_append_new(names, json_string(m->morph_names[k]));
        json_object_set_new(extras, "targetNames", names);
    }
    for (uint32_t k = 0; k < m->added_count; k++)
        json_array_append_new(names, json_string(m->added_names[k]));
    json_t *weights = json_object_get(mesh, "weights");
    if (json_is_array(weights))
        append_zeros(weights, m->added_count);
    return a->failed ? vebs__out_of_memory("the glTF rewrite") : VEBS_OK;
}

/* Nonzero when sampler `s` also drives something other than the weights of a node of mesh `mesh`. */
static int sampler_shared(const json_t *channels, const json_t *nodes, json_int_t s, uint32_t mesh)
{
    for (size_t c = 0; c < json_array_size(channels); c++) {
        const json_t *channel = json_array_get(channels, c), *target = json_object_get(channel, "target");
        if (json_integer_value(json_object_get(channel, "sampler")) != s)
            continue;
        const json_t *what = json_object_get(target, "path");
        const json_t *node = json_array_get(nodes, (size_t)json_integer_value(json_object_get(target, "node")));
        const json_t *uses = json_object_get(node, "mesh");
        if (!json_is_string(what) || strcmp(json_string_value(what), "weights") != 0 || !json_is_integer(uses) ||
            json_integer_value(uses) != mesh)
            return 1;
    }
    return 0;
}

/* Node weights and animation samplers of the nodes that use mesh m. */
static int32_t extend_users(const vebs_gltf_file *f, const vebs__gltf_mesh *m, appendix *a, uint64_t base)
{
    vebs_context *ctx = f->base.ctx;
    json_t *nodes = json_object_get(a->root, "nodes");
    for (size_t i = 0; i < json_array_size(nodes); i++) {
        json_t *node = json_array_get(nodes, i), *weights = json_object_get(node, "weights");
        const json_t *uses = json_object_get(node, "mesh");
        if (json_is_integer(uses) && json_integer_value(uses) == m->index && json_is_array(weights))
            append_zeros(weights, m->added_count);
    }
    uint32_t old = m->morph_count;
    size_t old_accessors = json_array_size(json_object_get(f->root, "accessors"));
    json_t *animations = json_object_get(a->root, "animations");
    for (size_t i = 0; i < json_array_size(animations); i++) {
        json_t *animation = json_array_get(animations, i), *channels = json_object_get(animation, "channels");
        json_t *samplers = json_object_get(animation, "samplers");
        for (size_t c = 0; c < json_array_size(channels); c++) {
            json_t *target = json_object_get(json_array_get(channels, c), "target");
            const json_t *what = json_object_get(target, "path");
            json_int_t node = json_integer_value(json_object_get(target, "node"));
            if (!json_is_string(what) || strcmp(json_string_value(what), "weights") != 0 ||
                json_integer_value(json_object_get(json_array_get(nodes, (size_t)node), "mesh")) != m->index ||
                !json_object_get(json_array_get(nodes, (size_t)node), "mesh"))
                continue;
            json_t *channel = json_array_get(channels, c);
            json_int_t s = json_integer_value(json_object_get(channel, "sampler"));
            json_t *sampler = json_array_get(samplers, (size_t)s);
            json_int_t output = json_integer_value(json_object_get(sampler, "output"));
            if (!json_is_object(sampler) || (size_t)output >= old_accessors) /* two channels: extended already */
                continue;
            if (sampler_shared(channels, nodes, s, m->index)) { /* the other user keeps the old one */
                sampler = json_deep_copy(sampler);
                if (sampler == NULL || json_array_append_new(samplers, sampler) != 0)
                    return vebs__out_of_memory("the glTF rewrite");
                s = (json_int_t)json_array_size(samplers) - 1;
                json_object_set_new(channel, "sampler", json_integer(s));
            }
            char path[VEBS__GLTF_PATH];
            snprintf(path, sizeof path, "animations[%zu].samplers[%lld].output", i, (long long)s);
            uint64_t values = 0;
            int32_t status = vebs__gltf_accessor_count(f, output, path, 1, &values);
            if (status != VEBS_OK)
                return status;
            if (old == 0 || values % old != 0)
                return vebs__fail(VEBS_ERROR_MISMATCH, "%s: %llu weights, not a multiple of the mesh's %u morph "
                                  "targets", path, (unsigned long long)values, old);
            uint64_t groups = values / old, wide = old + m->added_count;
            double *in = vebs__malloc_array(ctx, values > 0 ? (size_t)values : 1, sizeof *in);
            float *out = vebs__calloc(ctx, groups * wide > 0 ? (size_t)(groups * wide) : 1, sizeof *out);
            if (!in || !out) {
                vebs__free(ctx, in);
                vebs__free(ctx, out);
                return vebs__out_of_memory("the glTF rewrite");
            }
            status = vebs__gltf_read_accessor(f, output, path, 1, in, &values);
            for (uint64_t g = 0; g < groups && status == VEBS_OK; g++)
                for (uint32_t k = 0; k < old; k++)
                    out[g * wide + k] = (float)in[g * old + k];
            json_int_t fresh = status == VEBS_OK ? add_float_accessor(a, base, out, groups * wide, 1, 0, 0) : -1;
            vebs__free(ctx, in);
            vebs__free(ctx, out);
            if (status != VEBS_OK)
                return status;
            json_object_set_new(sampler, "output", json_integer(fresh));
        }
    }
    return a->failed ? vebs__out_of_memory("the glTF rewrite") : VEBS_OK;
}

/* The GLB bytes of the extended file into *out (from the context's allocator). */
static int32_t rewrite(const vebs_gltf_file *f, uint8_t **out, uint64_t *size)
{
    vebs_context *ctx = f->base.ctx;
    appendix a = {ctx, NULL, 0, 0, json_deep_copy(f->root), NULL, NULL, 0};
    if (a.root == NULL)
        return vebs__out_of_memory("the glTF rewrite");
    json_t *buffers = array_member(a.root, "buffers");
    a.views = array_member(a.root, "bufferViews");
    a.accessors = array_member(a.root, "accessors");
    int32_t status = buffers && a.views && a.accessors ? VEBS_OK
                                                       : vebs__fail(VEBS_ERROR_PARSE, "buffers, bufferViews or accessors: not an array");
    /* buffer 0 becomes the BIN chunk: the GLB's, or the single buffer of a .gltf */
    const uint8_t *original = NULL;
    uint64_t original_length = 0;
    int adding = 0;
    for (uint32_t i = 0; i < f->mesh_count; i++)
        adding |= f->meshes[i].added_count > 0;
    if (status == VEBS_OK && f->buffer_count > 0) {
        json_t *first = json_array_get(buffers, 0);
        if (!f->glb && f->buffer_count > 1 && adding)
            status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "buffers: %u buffers; a .gltf file is written as GLB "
                                "only with one buffer", f->buffer_count);
        else if (f->glb && json_object_get(first, "uri"))
            status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "buffers[0].uri: the GLB's first buffer is a file, so "
                                "there is no BIN chunk to add the morph targets to");
        else if (f->glb || f->buffer_count == 1) {
            original = f->buffer_data[0], original_length = f->buffer_length[0];
            json_object_del(first, "uri");
        }
    } else if (status == VEBS_OK && json_array_append_new(buffers, json_pack("{s:i}", "byteLength", 0)) != 0) {
        status = vebs__out_of_memory("the glTF rewrite");
    }
    uint64_t base = (original_length + 3) / 4 * 4;
    for (uint32_t i = 0; i < f->mesh_count && status == VEBS_OK; i++)
        if (f->meshes[i].added_count > 0 && (status = extend_mesh(f, &f->meshes[i], &a, base)) == VEBS_OK)
            status = extend_users(f, &f->meshes[i], &a, base);
    while (status == VEBS_OK && a.length % 4)
        append(&a, "", 1);
    if (status == VEBS_OK && a.failed)
        status = vebs__out_of_memory("the glTF rewrite");
    uint64_t bin = original ? base + a.length : a.length;
    if (status == VEBS_OK && (a.length > 0 || original))
        json_object_set_new(json_array_get(buffers, 0), "byteLength", json_integer((json_int_t)bin));
    char *text = status == VEBS_OK ? json_dumps(a.root, JSON_COMPACT) : NULL;
    if (status == VEBS_OK && text == NULL)
        status = vebs__out_of_memory("the glTF JSON text");
    uint64_t json_length = text ? (strlen(text) + 3) / 4 * 4 : 0;
    uint64_t total = 12 + 8 + json_length + (bin ? 8 + bin : 0);
    if (status == VEBS_OK && total > 0xFFFFFFFFu)
        status = vebs__fail(VEBS_ERROR_TOO_LARGE, "the GLB would take %llu bytes, over GLB's 4 GiB",
                            (unsigned long long)total);
    uint8_t *glb = status == VEBS_OK ? vebs__calloc(ctx, (size_t)total, 1) : NULL;
    if (status == VEBS_OK && glb == NULL)
        status = vebs__out_of_memory("the GLB file");
    if (status == VEBS_OK) {
        put_le32(glb, GLB_MAGIC), put_le32(glb + 4, 2), put_le32(glb + 8, (uint32_t)total);
        put_le32(glb + 12, (uint32_t)json_length), put_le32(glb + 16, GLB_CHUNK_JSON);
        memset(glb + 20, ' ', (size_t)json_length);
        memcpy(glb + 20, text, strlen(text));
        if (bin) {
            uint8_t *chunk = glb + 20 + json_length;
            put_le32(chunk, (uint32_t)bin), put_le32(chunk + 4, GLB_CHUNK_BIN);
            if (original)
                memcpy(chunk + 8, original, (size_t)original_length);
            if (a.length)
                memcpy(chunk + 8 + (original ? base : 0), a.data, (size_t)a.length);
        }
        *out = glb, *size = total;
    }
    free(text);
    vebs__free(ctx, a.data);
    json_decref(a.root);
    return status;
}

VEBS_API int32_t vebs_gltf_file_write_memory(const vebs_gltf_file *f, void *out, uint64_t capacity, uint64_t *size)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(f);
    VEBS__CHECK_NULL(size);
    uint8_t *glb = NULL;
    int32_t status = rewrite(f, &glb, size);
    if (status != VEBS_OK)
        return status;
    if (out == NULL && capacity == 0)
        status = VEBS_OK;
    else if (out == NULL || capacity < *size)
        status = vebs__fail(out ? VEBS_ERROR_BUFFER_TOO_SMALL : VEBS_ERROR_INVALID_ARGUMENT,
                            "vebs_gltf_file_write_memory: the GLB takes %llu bytes, but the buffer %s",
                            (unsigned long long)*size, out ? "is smaller" : "is NULL with a nonzero capacity");
    else
        memcpy(out, glb, (size_t)*size);
    vebs__free(f->base.ctx, glb);
    return status;
}

VEBS_API int32_t vebs_gltf_file_write(const vebs_gltf_file *f, const char *path)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(f);
    VEBS__CHECK_NULL(path);
    uint8_t *glb = NULL;
    uint64_t size = 0;
    int32_t status = rewrite(f, &glb, &size);
    if (status != VEBS_OK)
        return status;
    vebs__atomic_file file;
    status = vebs__atomic_open(f->base.ctx, path, &file);
    if (status == VEBS_OK) {
        if (fwrite(glb, 1, (size_t)size, file.file) != size)
            status = vebs__fail(VEBS_ERROR_IO, "cannot write '%s'", path);
        status = vebs__atomic_close(&file, status);
    }
    vebs__free(f->base.ctx, glb);
    return status;
}
