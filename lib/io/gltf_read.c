/* glTF 2.0 reading: the container, the JSON tree, the buffers and the accessors.
 *
 * A GLB file (specification, "Binary glTF Layout") is a 12-byte header (magic "glTF", version 2, total
 * length), then chunks of (length, type, data): the first is JSON, an optional second BIN holds
 * buffers[0] when that buffer has no uri. A .gltf file is the JSON text alone; its buffers are files
 * named by relative URIs beside it (percent-decoded; a URI that is absolute, has a scheme or a ".."
 * segment, that is one leaving the folder, is refused) or data: URIs in base64.
 * The JSON is parsed by jansson into a tree that the rewrite (gltf_rewrite.c) modifies and dumps.
 *
 * An accessor's element i, component c, lies at
 *   buffer offset = bufferView.byteOffset + accessor.byteOffset + i * stride + c * size(componentType)
 * with stride = bufferView.byteStride or the element's packed size; an accessor without a bufferView is
 * zeros. Normalized integers map to reals as the spec's "Animations" table says:
 *   signed b-bit c -> max(c / (2^(b-1) - 1), -1),  unsigned c -> c / (2^b - 1);
 * integers not normalized (KHR_mesh_quantization allows them for POSITION) are read as they are.
 * A sparse accessor then replaces the elements named by its indices with its values. Every offset is
 * checked against the view and the buffer before it is read. */
#include "io/gltf_file.h"

#include "base/text.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define GLB_MAGIC 0x46546C67u
#define GLB_CHUNK_JSON 0x4E4F534Au
#define GLB_CHUNK_BIN 0x004E4942u

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

int32_t vebs__gltf_integer(const json_t *object, const char *key, json_int_t fallback, const char *path,
                           json_int_t *out)
{
    *out = 0; /* also on failure, so that no caller reads an unset value */
    const json_t *v = json_object_get(object, key);
    if (v == NULL) {
        if (fallback < 0)
            return vebs__fail(VEBS_ERROR_PARSE, "%s.%s: missing (required)", path, key);
        *out = fallback;
        return VEBS_OK;
    }
    if (!json_is_integer(v) || json_integer_value(v) < 0)
        return vebs__fail(VEBS_ERROR_PARSE, "%s.%s: not a non-negative integer", path, key);
    *out = json_integer_value(v);
    return VEBS_OK;
}

/* The object `array`[index] of the root, or an error naming `path`. */
static int32_t element(const json_t *root, const char *array, json_int_t index, const char *path, json_t **out)
{
    const json_t *a = json_object_get(root, array);
    size_t n = json_is_array(a) ? json_array_size(a) : 0;
    *out = NULL;
    if (index < 0 || (uint64_t)index >= n)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s: %.*s %lld out of range (the file has %zu)", path,
                          (int)(strlen(array) - (strcmp(array, "meshes") == 0 ? 2 : 1)), array, (long long)index, n);
    *out = json_array_get(a, (size_t)index);
    if (!json_is_object(*out))
        return vebs__fail(VEBS_ERROR_PARSE, "%s[%lld]: not an object", array, (long long)index);
    return VEBS_OK;
}

/* ---- Buffers ------------------------------------------------------------------------------------ */

static int hex_digit(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

/* The percent-decoded relative path of a URI, or an error: no scheme, not absolute, no ".." segment,
 * no backslash, no NUL. `out` has room for strlen(uri) + 1. */
static int32_t relative_path(const char *uri, const char *path, char *out)
{
    size_t n = 0;
    for (const char *p = uri; *p; p++) {
        if (*p == '%') {
            int hi = hex_digit(p[1]), lo = hi >= 0 ? hex_digit(p[2]) : -1;
            if (lo < 0)
                return vebs__fail(VEBS_ERROR_PARSE, "%s: '%s' has a malformed %%-escape", path, uri);
            out[n++] = (char)(hi * 16 + lo), p += 2;
        } else {
            out[n++] = *p;
        }
    }
    out[n] = '\0';
    if (n == 0 || memchr(out, '\0', n) || out[0] == '/' || strchr(out, '\\') || strchr(out, ':'))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: '%s' is not a relative path inside the folder of the "
                          ".gltf file (no scheme, no absolute path; refused)", path, uri);
    for (const char *s = out; s; s = strchr(s, '/') ? strchr(s, '/') + 1 : NULL)
        if (s[0] == '.' && s[1] == '.' && (s[2] == '/' || s[2] == '\0'))
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: '%s' leaves the folder of the .gltf file (refused)",
                              path, uri);
    return VEBS_OK;
}

/* Base64 (RFC 4648) of a data: URI after its comma, into `out` (3/4 of its length); the decoded size. */
static int32_t base64(const char *text, const char *path, uint8_t *out, uint64_t *size)
{
    uint64_t n = 0;
    uint32_t bits = 0;
    int have = 0;
    for (const char *p = text; *p && *p != '='; p++) {
        char c = *p;
        int v = c >= 'A' && c <= 'Z' ? c - 'A' : c >= 'a' && c <= 'z' ? c - 'a' + 26 : c >= '0' && c <= '9' ? c - '0' + 52
                : c == '+' ? 62 : c == '/' ? 63 : -1;
        if (v < 0)
            return vebs__fail(VEBS_ERROR_PARSE, "%s: the data: URI has '%c' at %zu, not base64", path, c,
                              (size_t)(p - text));
        bits = bits << 6 | (uint32_t)v;
        if ((have += 6) >= 8) {
            have -= 8;
            out[n++] = (uint8_t)(bits >> have);
        }
    }
    *size = n;
    return VEBS_OK;
}

/* Loads buffers[i]: the GLB's BIN chunk, a data: URI or a file beside `gltf_path` (NULL: memory, where
 * only the BIN chunk and data: URIs can be read). */
static int32_t load_buffer(vebs_gltf_file *f, uint32_t i, const uint8_t *bin, uint64_t bin_length, const char *gltf_path)
{
    vebs_context *ctx = f->base.ctx;
    char path[VEBS__GLTF_PATH];
    snprintf(path, sizeof path, "buffers[%u]", i);
    json_t *b = json_array_get(json_object_get(f->root, "buffers"), i);
    if (!json_is_object(b))
        return vebs__fail(VEBS_ERROR_PARSE, "%s: not an object", path);
    json_int_t length;
    int32_t status = vebs__gltf_integer(b, "byteLength", -1, path, &length);
    if (status != VEBS_OK)
        return status;
    const json_t *uri = json_object_get(b, "uri");
    if (uri == NULL) {
        if (i != 0 || !f->glb)
            return vebs__fail(VEBS_ERROR_PARSE, "%s: no uri (only the first buffer of a GLB file may be its BIN "
                              "chunk)", path);
        if (bin == NULL)
            return vebs__fail(VEBS_ERROR_PARSE, "%s: refers to the BIN chunk, but the GLB file has none", path);
        if ((uint64_t)length > bin_length)
            return vebs__fail(VEBS_ERROR_PARSE, "%s.byteLength: %lld, but the BIN chunk holds %llu bytes", path,
                              (long long)length, (unsigned long long)bin_length);
        f->buffer_data[i] = bin, f->buffer_length[i] = bin_length;
        return VEBS_OK;
    }
    if (!json_is_string(uri))
        return vebs__fail(VEBS_ERROR_PARSE, "%s.uri: not a string", path);
    const char *text = json_string_value(uri);
    strncat(path, ".uri", sizeof path - strlen(path) - 1);
    if (strncmp(text, "data:", 5) == 0) {
        const char *comma = strchr(text, ',');
        if (comma == NULL || strstr(text, ";base64,") != comma - 7)
            return vebs__fail(VEBS_ERROR_PARSE, "%s: a data: URI that is not base64", path);
        uint8_t *data = vebs__malloc(ctx, strlen(comma) / 4 * 3 + 3);
        if (data == NULL)
            return vebs__out_of_memory("a glTF data: URI");
        f->owned[i] = data;
        uint64_t size = 0;
        if ((status = base64(comma + 1, path, data, &size)) != VEBS_OK)
            return status;
        f->buffer_data[i] = data, f->buffer_length[i] = size;
    } else {
        char *relative = vebs__malloc(ctx, strlen(text) + 1);
        if (relative == NULL)
            return vebs__out_of_memory("a glTF buffer path");
        status = relative_path(text, path, relative);
        if (status == VEBS_OK && gltf_path == NULL)
            status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s: '%s' names a file, but the glTF was read from "
                                "memory", path, text);
        if (status != VEBS_OK) {
            vebs__free(ctx, relative);
            return status;
        }
        const char *slash = strrchr(gltf_path, '/');
        size_t folder = slash ? (size_t)(slash - gltf_path) + 1 : 0;
        char *full = vebs__malloc(ctx, folder + strlen(text) + 1);
        if (full == NULL) {
            vebs__free(ctx, relative);
            return vebs__out_of_memory("a glTF buffer path");
        }
        memcpy(full, gltf_path, folder);
        strcpy(full + folder, relative);
        vebs__text_file file;
        status = vebs__text_file_read(ctx, full, &file);
        if (status != VEBS_OK)
            status = vebs__fail_within(status, "%s", path);
        else
            f->owned[i] = (uint8_t *)file.text, f->buffer_data[i] = f->owned[i], f->buffer_length[i] = file.size;
        vebs__free(ctx, relative);
        vebs__free(ctx, full);
        if (status != VEBS_OK)
            return status;
    }
    if ((uint64_t)length > f->buffer_length[i])
        return vebs__fail(VEBS_ERROR_PARSE, "%s.byteLength: %lld, but the buffer holds %llu bytes", path,
                          (long long)length, (unsigned long long)f->buffer_length[i]);
    return VEBS_OK;
}

/* ---- The file ----------------------------------------------------------------------------------- */

VEBS_API void vebs_gltf_file_destroy(vebs_gltf_file *f)
{
    if (f == NULL || !vebs__object_release(&f->base))
        return;
    vebs_context *ctx = f->base.ctx;
    for (uint32_t i = 0; i < f->mesh_count; i++)
        vebs__gltf_mesh_free(ctx, &f->meshes[i]);
    vebs__free(ctx, f->meshes);
    for (uint32_t i = 0; f->owned && i < f->buffer_count; i++)
        vebs__free(ctx, f->owned[i]);
    vebs__free(ctx, f->owned);
    vebs__free(ctx, f->buffer_data);
    vebs__free(ctx, f->buffer_length);
    json_decref(f->root);
    vebs__free(ctx, f->bytes);
    vebs__free(ctx, f);
    vebs__context_release(ctx);
}

/* Parses `bytes` (owned by f from here on). */
static int32_t parse(vebs_gltf_file *f, const char *gltf_path)
{
    const uint8_t *json = f->bytes, *bin = NULL;
    uint64_t json_length = f->size, bin_length = 0;
    f->glb = f->size >= 4 && le32(f->bytes) == GLB_MAGIC;
    if (f->glb) {
        if (f->size < 20)
            return vebs__fail(VEBS_ERROR_PARSE, "GLB header: the file has %llu bytes, fewer than a header and a "
                              "chunk header (20)", (unsigned long long)f->size);
        uint32_t version = le32(f->bytes + 4), total = le32(f->bytes + 8);
        if (version != 2)
            return vebs__fail(VEBS_ERROR_PARSE, "GLB header: version %u (only glTF 2 is read)", version);
        if (total > f->size)
            return vebs__fail(VEBS_ERROR_PARSE, "GLB header: length %u, but the file has %llu bytes (truncated)",
                              total, (unsigned long long)f->size);
        uint64_t at = 12;
        for (int chunk = 0; at < total; chunk++) {
            if (total - at < 8)
                return vebs__fail(VEBS_ERROR_PARSE, "GLB chunk %d: a truncated chunk header at byte %llu", chunk,
                                  (unsigned long long)at);
            uint32_t length = le32(f->bytes + at), type = le32(f->bytes + at + 4);
            if (length > total - at - 8)
                return vebs__fail(VEBS_ERROR_PARSE, "GLB chunk %d: length %u at byte %llu, but only %llu bytes "
                                  "follow (truncated)", chunk, length, (unsigned long long)at,
                                  (unsigned long long)(total - at - 8));
            if (chunk == 0 && type != GLB_CHUNK_JSON)
                return vebs__fail(VEBS_ERROR_PARSE, "GLB chunk 0: type 0x%08x, not JSON", type);
            if (chunk == 0)
                json = f->bytes + at + 8, json_length = length;
            else if (chunk == 1 && type == GLB_CHUNK_BIN)
                bin = f->bytes + at + 8, bin_length = length;
            at += 8 + (uint64_t)length;
        }
    }
    json_error_t error;
    f->root = json_loadb((const char *)json, (size_t)json_length, JSON_REJECT_DUPLICATES, &error);
    if (f->root == NULL)
        return vebs__fail(VEBS_ERROR_PARSE, "%s: line %d, column %d: %s", f->glb ? "GLB chunk 0 (JSON)" : "JSON",
                          error.line, error.column, error.text);
    if (!json_is_object(f->root))
        return vebs__fail(VEBS_ERROR_PARSE, "the JSON is not an object");
    const json_t *version = json_object_get(json_object_get(f->root, "asset"), "version");
    if (!json_is_string(version) || strncmp(json_string_value(version), "2.", 2) != 0)
        return vebs__fail(VEBS_ERROR_PARSE, "asset.version: missing or not \"2.x\" (only glTF 2 is read)");
    /* Compressed geometry is not decoded: its accessors have no data of their own. */
    const json_t *required = json_object_get(f->root, "extensionsRequired");
    for (size_t i = 0; i < json_array_size(required); i++) {
        const char *name = json_string_value(json_array_get(required, i));
        if (name && (strcmp(name, "KHR_draco_mesh_compression") == 0 || strcmp(name, "EXT_meshopt_compression") == 0))
            return vebs__fail(VEBS_ERROR_PARSE, "extensionsRequired[%zu]: %s (compressed geometry) is not read; export "
                              "the file without compression", i, name);
    }
    const json_t *buffers = json_object_get(f->root, "buffers");
    if (buffers && !json_is_array(buffers))
        return vebs__fail(VEBS_ERROR_PARSE, "buffers: not an array");
    size_t count = buffers ? json_array_size(buffers) : 0;
    if (count > 1u << 20)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "buffers: %zu buffers", count);
    vebs_context *ctx = f->base.ctx;
    f->buffer_count = (uint32_t)count;
    f->buffer_data = vebs__calloc(ctx, count + 1, sizeof *f->buffer_data);
    f->buffer_length = vebs__calloc(ctx, count + 1, sizeof *f->buffer_length);
    f->owned = vebs__calloc(ctx, count + 1, sizeof *f->owned);
    if (!f->buffer_data || !f->buffer_length || !f->owned)
        return vebs__out_of_memory("the glTF buffers");
    for (uint32_t i = 0; i < f->buffer_count; i++) {
        int32_t status = load_buffer(f, i, bin, bin_length, gltf_path);
        if (status != VEBS_OK)
            return status;
    }
    return VEBS_OK;
}

static int32_t read_bytes(vebs_context *ctx, uint8_t *bytes, uint64_t size, const char *path, vebs_gltf_file **out)
{
    ctx = vebs__context_or_default(ctx);
    vebs_gltf_file *f = vebs__calloc(ctx, 1, sizeof *f);
    if (f == NULL) {
        vebs__free(ctx, bytes);
        return vebs__out_of_memory("a glTF file");
    }
    vebs__object_init(&f->base, ctx);
    f->bytes = bytes, f->size = size;
    int32_t status = parse(f, path);
    if (status != VEBS_OK) {
        vebs_gltf_file_destroy(f);
        return status;
    }
    *out = f;
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_file_read(vebs_context *ctx, const char *path, vebs_gltf_file **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(path);
    vebs__text_file whole; /* binary too: its bytes and a NUL */
    int32_t status = vebs__text_file_read(ctx, path, &whole); /* the message names the path */
    if (status == VEBS_OK && (status = read_bytes(whole.ctx, (uint8_t *)whole.text, whole.size, path, out)) != VEBS_OK)
        status = vebs__fail_within(status, "%s", path);
    return status;
}

VEBS_API int32_t vebs_gltf_file_read_memory(vebs_context *ctx, const void *data, uint64_t size,
                                            vebs_gltf_file **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(data);
    if (size > (uint64_t)SIZE_MAX - 1)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_gltf_file_read_memory: %llu bytes", (unsigned long long)size);
    vebs_context *c = vebs__context_or_default(ctx);
    uint8_t *bytes = vebs__malloc(c, (size_t)size + 1);
    if (bytes == NULL)
        return vebs__out_of_memory("a glTF file");
    memcpy(bytes, data, (size_t)size);
    bytes[size] = 0;
    return read_bytes(c, bytes, size, NULL, out);
}

VEBS_API int32_t vebs_gltf_file_find_mesh(const vebs_gltf_file *f, const char *name, uint32_t *mesh)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(f);
    VEBS__CHECK_NULL(mesh);
    const json_t *meshes = json_object_get(f->root, "meshes");
    size_t n = json_is_array(meshes) ? json_array_size(meshes) : 0;
    for (size_t i = 0; i < n && i <= UINT32_MAX; i++) {
        const json_t *m = json_array_get(meshes, i), *own = json_object_get(m, "name");
        if (name ? json_is_string(own) && strcmp(json_string_value(own), name) == 0 : json_is_object(m)) {
            *mesh = (uint32_t)i;
            return VEBS_OK;
        }
    }
    if (name == NULL)
        return vebs__fail(VEBS_ERROR_EMPTY, "meshes: the file has no mesh");
    return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "meshes: no mesh is named '%s' (%zu meshes)", name, n);
}

/* ---- Accessors ---------------------------------------------------------------------------------- */

static int component_size(json_int_t type)
{
    switch (type) {
    case 5120: case 5121: return 1;
    case 5122: case 5123: return 2;
    case 5125: case 5126: return 4;
    default: return 0;
    }
}

/* Component `type` at p as a double, normalized when asked. */
static double component(const uint8_t *p, json_int_t type, int normalized)
{
    switch (type) {
    case 5120: return normalized ? fmax((int8_t)p[0] / 127.0, -1.0) : (int8_t)p[0];
    case 5121: return normalized ? p[0] / 255.0 : p[0];
    case 5122: {
        int16_t v = (int16_t)(uint16_t)(p[0] | p[1] << 8);
        return normalized ? fmax(v / 32767.0, -1.0) : v;
    }
    case 5123: {
        uint16_t v = (uint16_t)(p[0] | p[1] << 8);
        return normalized ? v / 65535.0 : v;
    }
    case 5125: return le32(p);
    default: {
        uint32_t bits = le32(p);
        float x;
        memcpy(&x, &bits, 4);
        return x;
    }
    }
}

/* A bufferView's bytes for `count` elements of `element` bytes at `offset` into it, with its stride;
 * `path` names the referrer. */
static int32_t view_bytes(const vebs_gltf_file *f, json_int_t index, json_int_t offset, uint64_t count,
                          uint64_t element_size, int allow_stride, const char *path, const uint8_t **data, uint64_t *stride)
{
    json_t *v;
    char here[VEBS__GLTF_PATH];
    int32_t status = element(f->root, "bufferViews", index, path, &v);
    if (status != VEBS_OK)
        return status;
    snprintf(here, sizeof here, "bufferViews[%lld]", (long long)index);
    json_int_t buffer, view_offset, length, byte_stride;
    if ((status = vebs__gltf_integer(v, "buffer", -1, here, &buffer)) != VEBS_OK ||
        (status = vebs__gltf_integer(v, "byteOffset", 0, here, &view_offset)) != VEBS_OK ||
        (status = vebs__gltf_integer(v, "byteLength", -1, here, &length)) != VEBS_OK ||
        (status = vebs__gltf_integer(v, "byteStride", 0, here, &byte_stride)) != VEBS_OK)
        return status;
    if ((uint64_t)buffer >= f->buffer_count)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s.buffer: buffer %lld out of range (the file has %u)", here,
                          (long long)buffer, f->buffer_count);
    uint64_t available = f->buffer_length[buffer];
    if ((uint64_t)view_offset > available || (uint64_t)length > available - (uint64_t)view_offset)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s: bytes %lld to %lld, but buffer %lld holds %llu", here,
                          (long long)view_offset, (long long)(view_offset + length), (long long)buffer,
                          (unsigned long long)available);
    if (byte_stride && (!allow_stride || byte_stride < 4 || byte_stride > 252 || (uint64_t)byte_stride < element_size))
        return vebs__fail(VEBS_ERROR_PARSE, "%s.byteStride: %lld is not valid for %s", here, (long long)byte_stride,
                          path);
    *stride = byte_stride ? (uint64_t)byte_stride : element_size;
    uint64_t needed = count ? (uint64_t)offset + (count - 1) * *stride + element_size : 0;
    if ((uint64_t)offset > (uint64_t)length || needed > (uint64_t)length)
        return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s: %llu elements from byte %lld need %llu bytes, but %s holds "
                          "%lld", path, (unsigned long long)count, (long long)offset, (unsigned long long)needed, here,
                          (long long)length);
    *data = f->buffer_data[buffer] + view_offset + offset;
    return VEBS_OK;
}

/* The accessor object, its type's components and count, checked. */
static int32_t accessor_head(const vebs_gltf_file *f, json_int_t index, const char *path, int components,
                             json_t **a, char *here, uint64_t *count)
{
    int32_t status = element(f->root, "accessors", index, path, a);
    if (status != VEBS_OK)
        return status;
    snprintf(here, VEBS__GLTF_PATH, "accessors[%lld]", (long long)index);
    const json_t *type = json_object_get(*a, "type");
    static const char *const names[] = {"", "SCALAR", "VEC2", "VEC3"};
    if (!json_is_string(type) || strcmp(json_string_value(type), names[components]) != 0)
        return vebs__fail(VEBS_ERROR_PARSE, "%s (accessor %lld): type %s, but %s is needed", path, (long long)index,
                          json_is_string(type) ? json_string_value(type) : "missing", names[components]);
    json_int_t n;
    if ((status = vebs__gltf_integer(*a, "count", -1, here, &n)) != VEBS_OK)
        return status;
    if ((uint64_t)n > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "%s.count: %lld elements, over the limit of 2^31 - 1", here,
                          (long long)n);
    *count = (uint64_t)n;
    return VEBS_OK;
}

/* An accessor's layout, checked against its bufferView and buffer (data NULL: no bufferView, zeros). */
typedef struct {
    json_t *a;
    char here[VEBS__GLTF_PATH];
    uint64_t n, stride, element_bytes;
    json_int_t type;
    int normalized;
    const uint8_t *data;
} layout;

static int32_t accessor_layout(const vebs_gltf_file *f, json_int_t index, const char *path, int components,
                               uint64_t required, layout *l)
{
    int32_t status = accessor_head(f, index, path, components, &l->a, l->here, &l->n);
    if (status != VEBS_OK)
        return status;
    if (required && l->n != required)
        return vebs__fail(VEBS_ERROR_MISMATCH, "%s (accessor %lld): %llu elements, but %llu are needed", path,
                          (long long)index, (unsigned long long)l->n, (unsigned long long)required);
    json_int_t offset, view;
    if ((status = vebs__gltf_integer(l->a, "componentType", -1, l->here, &l->type)) != VEBS_OK ||
        (status = vebs__gltf_integer(l->a, "byteOffset", 0, l->here, &offset)) != VEBS_OK ||
        (status = vebs__gltf_integer(l->a, "bufferView", INT32_MAX, l->here, &view)) != VEBS_OK)
        return status;
    if (component_size(l->type) == 0)
        return vebs__fail(VEBS_ERROR_PARSE, "%s.componentType: %lld is not a glTF component type", l->here,
                          (long long)l->type);
    l->normalized = json_is_true(json_object_get(l->a, "normalized"));
    if (l->normalized && (l->type == 5125 || l->type == 5126))
        return vebs__fail(VEBS_ERROR_PARSE, "%s.normalized: true for componentType %lld (only 8- and 16-bit "
                          "integers may be normalized)", l->here, (long long)l->type);
    l->element_bytes = (uint64_t)components * component_size(l->type);
    l->data = NULL;
    /* Zeros (no bufferView) are read only where the count is fixed by another accessor (morph
     * targets): elsewhere nothing in the file would bound what they make us allocate. */
    if (view == INT32_MAX && required == 0)
        return vebs__fail(VEBS_ERROR_PARSE, "%s (accessor %lld): no bufferView (an accessor of zeros is read only "
                          "for morph targets)", path, (long long)index);
    if (view != INT32_MAX)
        return view_bytes(f, view, offset, l->n, l->element_bytes, 1, l->here, &l->data, &l->stride);
    return VEBS_OK;
}

int32_t vebs__gltf_accessor_count(const vebs_gltf_file *f, json_int_t index, const char *path, int components,
                                  uint64_t *count)
{
    layout l;
    int32_t status = accessor_layout(f, index, path, components, 0, &l);
    *count = l.n;
    return status;
}

/* Reads `count` elements of `components` of `type` from `data` (stride apart) into out. */
static void read_elements(const uint8_t *data, uint64_t stride, uint64_t count, int components, json_int_t type,
                          int normalized, double *out)
{
    int size = component_size(type);
    for (uint64_t i = 0; i < count; i++)
        for (int c = 0; c < components; c++)
            out[i * components + c] = component(data + i * stride + (uint64_t)c * size, type, normalized);
}

int32_t vebs__gltf_read_accessor(const vebs_gltf_file *f, json_int_t index, const char *path, int components,
                                 double *out, uint64_t *count)
{
    layout l;
    int32_t status = accessor_layout(f, index, path, components, *count, &l);
    if (status != VEBS_OK)
        return status;
    json_t *a = l.a;
    const char *here = l.here;
    uint64_t n = l.n, element_bytes = l.element_bytes;
    json_int_t type = l.type;
    int normalized = l.normalized;
    if (l.data == NULL)
        memset(out, 0, n * components * sizeof *out);
    else
        read_elements(l.data, l.stride, n, components, type, normalized, out);
    const json_t *sparse = json_object_get(a, "sparse");
    if (sparse) {
        char at[VEBS__GLTF_PATH];
        snprintf(at, sizeof at, "%.60s.sparse", here);
        json_int_t k, index_view, index_offset, index_type, value_view, value_offset;
        const json_t *indices = json_object_get(sparse, "indices"), *values = json_object_get(sparse, "values");
        if (!json_is_object(indices) || !json_is_object(values))
            return vebs__fail(VEBS_ERROR_PARSE, "%s: indices or values missing", at);
        if ((status = vebs__gltf_integer(sparse, "count", -1, at, &k)) != VEBS_OK ||
            (status = vebs__gltf_integer(indices, "bufferView", -1, at, &index_view)) != VEBS_OK ||
            (status = vebs__gltf_integer(indices, "byteOffset", 0, at, &index_offset)) != VEBS_OK ||
            (status = vebs__gltf_integer(indices, "componentType", -1, at, &index_type)) != VEBS_OK ||
            (status = vebs__gltf_integer(values, "bufferView", -1, at, &value_view)) != VEBS_OK ||
            (status = vebs__gltf_integer(values, "byteOffset", 0, at, &value_offset)) != VEBS_OK)
            return status;
        if ((uint64_t)k > n)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s.count: %lld, more than the accessor's %llu elements", at,
                              (long long)k, (unsigned long long)n);
        if (index_type != 5121 && index_type != 5123 && index_type != 5125)
            return vebs__fail(VEBS_ERROR_PARSE, "%s.indices.componentType: %lld (5121, 5123 or 5125 are allowed)", at,
                              (long long)index_type);
        const uint8_t *index_data, *value_data;
        uint64_t index_stride, value_stride;
        snprintf(at + strlen(at), sizeof at - strlen(at), ".indices");
        if ((status = view_bytes(f, index_view, index_offset, (uint64_t)k, (uint64_t)component_size(index_type), 0, at,
                                 &index_data, &index_stride)) != VEBS_OK)
            return status;
        snprintf(at, sizeof at, "%.60s.sparse.values", here);
        if ((status = view_bytes(f, value_view, value_offset, (uint64_t)k, element_bytes, 0, at, &value_data,
                                 &value_stride)) != VEBS_OK)
            return status;
        for (uint64_t i = 0; i < (uint64_t)k; i++) {
            uint64_t target = (uint64_t)component(index_data + i * index_stride, index_type, 0);
            if (target >= n)
                return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%.60s.sparse.indices: index %llu is %llu, but the accessor "
                                  "has %llu elements", here, (unsigned long long)i, (unsigned long long)target,
                                  (unsigned long long)n);
            read_elements(value_data + i * value_stride, value_stride, 1, components, type, normalized,
                          out + target * components);
        }
    }
    for (uint64_t i = 0; i < n * components; i++)
        if (!isfinite(out[i]))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "%s: element %llu is not finite", here,
                              (unsigned long long)(i / components));
    *count = n;
    return VEBS_OK;
}
