/* glTF import and rewrite (lib/io/gltf_read*.c, gltf_weld.c, gltf_rewrite.c).
 *
 * References: the export's own vertex map (vebs_gltf_copy_vertex_map: which mesh vertex each written
 * vertex copies) is the truth the weld must find again on a uv seam; surfaces built here with known
 * parts (lips touching at their corners, lips closed along a line and parted by a morph target, a
 * folded pair, a doubled sheet) must keep their parts; quantized sparse files must give the float
 * file's positions within the quantization step; the rewrite's JSON is compared, object by object, with
 * the input's (jansson's json_equal), and its binary chunk byte by byte; messages must name the JSON
 * path or the chunk. */
#include "common.h"

#include <jansson.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Helpers -------------------------------------------------------------------------------- */

typedef struct {
    uint8_t *data;
    uint64_t size;
} bytes;

/* A quad mesh of (w+1) x (h+1) vertices at positions f(x, y) (3 doubles), offset by `first`. */
typedef void (*surface_fn)(uint32_t x, uint32_t y, double *p);

static void add_sheet(double *p, uint32_t *idx, uint32_t *n, uint32_t *faces, uint32_t w, uint32_t h, surface_fn f)
{
    uint32_t first = *n;
    for (uint32_t y = 0; y <= h; y++)
        for (uint32_t x = 0; x <= w; x++)
            f(x, y, p + 3 * (size_t)(*n)++);
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            uint32_t v = first + y * (w + 1) + x, *q = idx + 4 * (size_t)(*faces)++;
            q[0] = v, q[1] = v + 1, q[2] = v + w + 2, q[3] = v + w + 1;
        }
}

static vebs_mesh *quads(const double *p, uint32_t n, const uint32_t *idx, uint32_t faces)
{
    uint32_t *sizes = malloc(faces * sizeof *sizes);
    for (uint32_t f = 0; f < faces; f++)
        sizes[f] = 4;
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_mesh_create_polygons(NULL, p, n, 24, VEBS_TYPE_FLOAT64, sizes, faces, idx, 4 * (uint64_t)faces, &mesh));
    free(sizes);
    return mesh;
}

/* The GLB of `mesh` with normals, optional uvs and morph targets (absolute positions, packed). */
static bytes export_glb(const vebs_mesh *mesh, const double *uvs, uint32_t uv_count, const uint32_t *corner_uvs,
                        uint64_t corners, const double *morphs, uint32_t morph_count, int quantize, uint32_t **map,
                        uint32_t *written)
{
    vebs_gltf *g = NULL;
    CHECK_OK(vebs_gltf_create(NULL, mesh, "face", &g));
    CHECK_OK(vebs_gltf_set_i32(g, VEBS_GLTF_NORMALS, 1));
    if (quantize) {
        CHECK_OK(vebs_gltf_set_i32(g, VEBS_GLTF_QUANTIZE, 1));
        CHECK_OK(vebs_gltf_set_i32(g, VEBS_GLTF_SPARSE, 1));
    }
    if (uvs)
        CHECK_OK(vebs_gltf_set_texcoords(g, uvs, uv_count, corner_uvs, corners));
    int64_t n = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n);
    for (uint32_t k = 0; k < morph_count; k++) {
        char name[32];
        snprintf(name, sizeof name, "shape%u", k);
        CHECK_OK(vebs_gltf_add_morph(g, name, morphs + (size_t)k * 3 * n, (uint32_t)n, 24, VEBS_TYPE_FLOAT64));
    }
    int32_t out = 0;
    CHECK_OK(vebs_gltf_get_i32(g, VEBS_GLTF_VERTEX_COUNT, &out));
    if (map) {
        *map = malloc((size_t)out * sizeof **map);
        CHECK_OK(vebs_gltf_copy_vertex_map(g, *map, (uint32_t)out));
        *written = (uint32_t)out;
    }
    bytes b = {0};
    CHECK_OK(vebs_gltf_write_memory(g, NULL, 0, &b.size));
    b.data = malloc(b.size);
    CHECK_OK(vebs_gltf_write_memory(g, b.data, b.size, &b.size));
    vebs_gltf_destroy(g);
    return b;
}

static uint32_t le32(const uint8_t *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }
static void put32(uint8_t *p, uint32_t v) { p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24); }

static bytes make_glb(const char *json, const uint8_t *bin, uint32_t bin_size)
{
    bytes out;
    out.data = test_make_glb(json, bin, bin_size, &out.size);
    return out;
}

/* The JSON chunk of a GLB, parsed, and its BIN chunk. */
static json_t *glb_json(const bytes *b, const uint8_t **bin, uint32_t *bin_size)
{
    uint32_t j = le32(b->data + 12);
    json_error_t e;
    json_t *root = json_loadb((const char *)b->data + 20, j, 0, &e);
    if (root == NULL)
        fail_msg("JSON chunk: %s", e.text);
    if (bin) {
        *bin_size = 20 + j < b->size ? le32(b->data + 20 + j) : 0;
        *bin = b->data + 28 + j;
    }
    return root;
}

static vebs_gltf_file *read_bytes(const bytes *b)
{
    vebs_gltf_file *f = NULL;
    CHECK_OK(vebs_gltf_file_read_memory(NULL, b->data, b->size, &f));
    return f;
}

/* The file `f` written as GLB into memory (malloc'd). */
static bytes rewritten(const vebs_gltf_file *f)
{
    bytes out = {0};
    CHECK_OK(vebs_gltf_file_write_memory(f, NULL, 0, &out.size));
    out.data = malloc(out.size);
    CHECK_OK(vebs_gltf_file_write_memory(f, out.data, out.size, &out.size));
    return out;
}

static int64_t mesh_count(const vebs_mesh *m, int32_t key)
{
    int64_t v = 0;
    CHECK_OK(vebs_mesh_get_i64(m, key, &v));
    return v;
}

/* ---- A uv seam welds back to the exported mesh --------------------------------------------- */

static void half_cylinder(uint32_t x, uint32_t y, double *p)
{
    double a = 0.4 * x;
    p[0] = cos(a), p[1] = 0.5 * y, p[2] = sin(a);
}

/* The half cylinder of W x H quads with uvs one per vertex, except that the faces right of column 3
 * use uvs of their own on it: a seam the export splits (H + 1 more written vertices). */
enum { W = 6, H = 4 };
typedef struct {
    double p[3 * 64], uvs[2 * 64];
    uint32_t idx[4 * 64], corner_uvs[4 * 64], n, faces;
    vebs_mesh *mesh;
} seam_sheet;

static void seam_sheet_make(seam_sheet *s)
{
    s->n = s->faces = 0;
    add_sheet(s->p, s->idx, &s->n, &s->faces, W, H, half_cylinder);
    s->mesh = quads(s->p, s->n, s->idx, s->faces);
    for (uint32_t v = 0; v < s->n; v++)
        s->uvs[2 * v] = (v % (W + 1)) / (double)W, s->uvs[2 * v + 1] = (v / (W + 1)) / (double)H;
    for (uint32_t y = 0; y <= H; y++)
        s->uvs[2 * (s->n + y)] = 0.9, s->uvs[2 * (s->n + y) + 1] = y / (double)H;
    for (uint32_t f = 0; f < s->faces; f++)
        for (int c = 0; c < 4; c++) {
            uint32_t v = s->idx[4 * f + c];
            s->corner_uvs[4 * f + c] = f % W >= 3 && v % (W + 1) == 3 ? s->n + v / (W + 1) : v;
        }
}

static void test_seam_welds(void **state)
{
    (void)state;
    seam_sheet s;
    seam_sheet_make(&s);
    const double *p = s.p;
    uint32_t n = s.n;
    vebs_mesh *mesh = s.mesh;
    /* two morph targets: a bulge and a shift, the same on both sides of the seam */
    double morphs[2 * 3 * 64];
    for (uint32_t v = 0; v < n; v++)
        for (int c = 0; c < 3; c++) {
            morphs[3 * v + c] = p[3 * v + c] * (1 + 0.1 * sin(v));
            morphs[3 * (n + v) + c] = p[3 * v + c] + (c == 1 ? 0.25 : 0);
        }
    uint32_t *map = NULL, written = 0;
    bytes glb = export_glb(mesh, s.uvs, n + H + 1, s.corner_uvs, 4 * (uint64_t)s.faces, morphs, 2, 0, &map, &written);
    assert_int_equal(written, n + H + 1); /* the seam split H + 1 vertices */
    vebs_gltf_file *f = read_bytes(&glb);
    uint32_t index = 99, file_vertices = 0, morph_count = 0;
    CHECK_OK(vebs_gltf_file_find_mesh(f, NULL, &index));
    assert_int_equal(index, 0);
    CHECK_OK(vebs_gltf_file_find_mesh(f, "face", &index));
    vebs_mesh *read = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &read));
    CHECK_OK(vebs_gltf_file_get_counts(f, 0, &file_vertices, &morph_count));
    assert_int_equal(file_vertices, written);
    assert_int_equal(morph_count, 2);
    assert_int_equal(mesh_count(read, VEBS_MESH_VERTEX_COUNT), n);
    assert_int_equal(mesh_count(read, VEBS_MESH_COMPONENT_COUNT), 1);
    assert_int_equal(mesh_count(read, VEBS_MESH_TRIANGLE_COUNT), mesh_count(mesh, VEBS_MESH_TRIANGLE_COUNT));
    /* the weld joins exactly the copies the export made of one vertex */
    uint32_t *weld = malloc(written * sizeof *weld);
    CHECK_OK(vebs_gltf_file_copy_weld_map(f, 0, weld, written));
    for (uint32_t i = 0; i < written; i++)
        for (uint32_t j = 0; j < written; j++)
            assert_int_equal(weld[i] == weld[j], map[i] == map[j]);
    double *x = test_positions(read, NULL), *shape = malloc(3 * n * sizeof *shape);
    for (uint32_t k = 0; k < 2; k++) {
        char name[32];
        uint32_t length = 0;
        CHECK_OK(vebs_gltf_file_copy_morph_name(f, 0, k, name, sizeof name, &length));
        char expected[32];
        snprintf(expected, sizeof expected, "shape%u", k);
        assert_string_equal(name, expected);
        CHECK_OK(vebs_gltf_file_copy_morph(f, 0, k, shape, n, 24, VEBS_TYPE_FLOAT64));
        for (uint32_t i = 0; i < written; i++)
            for (int c = 0; c < 3; c++) {
                /* base and delta are each one float rounding away */
                assert_true(fabs(x[3 * weld[i] + c] - p[3 * map[i] + c]) <= 1e-7);
                assert_true(fabs(shape[3 * weld[i] + c] - morphs[3 * ((size_t)k * n + map[i]) + c]) <= 3e-7);
            }
    }
    free(x), free(shape), free(weld), free(map), free(glb.data);
    vebs_mesh_destroy(read);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(mesh);
}

/* ---- Touching layers stay apart -------------------------------------------------------------- */

/* Upper lip: y in [0, 2], lower lip: y in [-2, 0]; at y = 0 they meet at the corners only (the rest of
 * the lip line is open by 0.1), or along the whole line (closed). */
static int g_closed;
static void upper_lip(uint32_t x, uint32_t y, double *p)
{
    p[0] = x, p[1] = y, p[2] = 0;
    if (y == 0 && !g_closed && x > 0 && x < 4)
        p[1] = 0.1;
}
static void lower_lip(uint32_t x, uint32_t y, double *p)
{
    p[0] = x, p[1] = -2.0 + y, p[2] = 0;
    if (y == 2 && !g_closed && x > 0 && x < 4)
        p[1] = -0.1;
}
static void folded_lower_lip(uint32_t x, uint32_t y, double *p)
{
    lower_lip(x, y, p);
    p[2] = -0.7 * p[1]; /* a fold along the lip line: the normals there differ */
}

/* The two lips as one mesh, exported and read back: the welded vertex count and components. */
static void lips(surface_fn lower, const double *opening, int64_t *vertices, int64_t *components)
{
    double p[3 * 64];
    uint32_t idx[4 * 64], n = 0, faces = 0;
    add_sheet(p, idx, &n, &faces, 4, 2, upper_lip);
    add_sheet(p, idx, &n, &faces, 4, 2, lower);
    vebs_mesh *mesh = quads(p, n, idx, faces);
    double *morph = NULL;
    if (opening) { /* the lower lip moves down */
        morph = malloc(3 * n * sizeof *morph);
        memcpy(morph, p, 3 * n * sizeof *morph);
        for (uint32_t v = 15; v < n; v++)
            morph[3 * v + 1] -= *opening;
    }
    bytes glb = export_glb(mesh, NULL, 0, NULL, 0, morph, morph ? 1 : 0, 0, NULL, NULL);
    vebs_gltf_file *f = read_bytes(&glb);
    vebs_mesh *read = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &read));
    *vertices = mesh_count(read, VEBS_MESH_VERTEX_COUNT);
    *components = mesh_count(read, VEBS_MESH_COMPONENT_COUNT);
    vebs_mesh_destroy(read);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(mesh);
    free(morph), free(glb.data);
}

static void test_touching_layers_stay_apart(void **state)
{
    (void)state;
    int64_t vertices = 0, components = 0;
    /* lips meeting at the mouth corners (same position and normal): a point contact, not a seam */
    g_closed = 0;
    lips(lower_lip, NULL, &vertices, &components);
    assert_int_equal(vertices, 30);
    assert_int_equal(components, 2);
    /* lips closed along the whole line, parted by a morph target (mouth open) */
    g_closed = 1;
    double opening = 0.3;
    lips(lower_lip, &opening, &vertices, &components);
    assert_int_equal(vertices, 30);
    assert_int_equal(components, 2);
    /* closed and folded: the exporter's normals differ on the two sides */
    lips(folded_lower_lip, NULL, &vertices, &components);
    assert_int_equal(vertices, 30);
    assert_int_equal(components, 2);
    /* the same closed flat lips with no morph target and equal normals are a seam to the weld: the
     * one case it cannot tell apart (docs/gltf.md); here it must join them into one sheet */
    lips(lower_lip, NULL, &vertices, &components);
    assert_int_equal(vertices, 25);
    assert_int_equal(components, 1);
    g_closed = 0;
}

static void flat(uint32_t x, uint32_t y, double *p)
{
    p[0] = x, p[1] = y, p[2] = 0;
}

static void test_doubled_sheet_stays_apart(void **state)
{
    (void)state;
    double p[3 * 64];
    uint32_t idx[4 * 64], n = 0, faces = 0;
    add_sheet(p, idx, &n, &faces, 3, 3, flat);
    add_sheet(p, idx, &n, &faces, 3, 3, flat); /* the same sheet again: every edge would have 4 triangles */
    vebs_mesh *mesh = quads(p, n, idx, faces);
    bytes glb = export_glb(mesh, NULL, 0, NULL, 0, NULL, 0, 0, NULL, NULL);
    vebs_gltf_file *f = read_bytes(&glb);
    vebs_mesh *read = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &read));
    assert_int_equal(mesh_count(read, VEBS_MESH_VERTEX_COUNT), 32);
    assert_int_equal(mesh_count(read, VEBS_MESH_COMPONENT_COUNT), 2);
    vebs_mesh_destroy(read);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(mesh);
    free(glb.data);
}

/* ---- Quantized and sparse morph targets ------------------------------------------------------- */

static void test_quantized_sparse(void **state)
{
    (void)state;
    double p[3 * 64];
    uint32_t idx[4 * 64], n = 0, faces = 0;
    add_sheet(p, idx, &n, &faces, 6, 4, half_cylinder);
    vebs_mesh *mesh = quads(p, n, idx, faces);
    double morph[3 * 64];
    memcpy(morph, p, sizeof morph);
    for (uint32_t v = 0; v < n; v += 3) /* a third of the vertices move: sparse */
        morph[3 * v + 2] += 0.05 * (1 + v % 5);
    bytes glb = export_glb(mesh, NULL, 0, NULL, 0, morph, 1, 1, NULL, NULL);
    json_t *root = glb_json(&glb, NULL, NULL);
    json_t *scale = json_object_get(json_array_get(json_object_get(root, "nodes"), 0), "scale");
    double s = json_number_value(json_array_get(scale, 0));
    assert_true(s > 0);
    json_t *morph_accessor = json_array_get(json_object_get(root, "accessors"),
        (size_t)json_integer_value(json_object_get(json_array_get(json_object_get(json_array_get(json_object_get(
            json_array_get(json_object_get(root, "meshes"), 0), "primitives"), 0), "targets"), 0), "POSITION")));
    assert_non_null(json_object_get(morph_accessor, "sparse"));
    assert_int_equal(json_integer_value(json_object_get(morph_accessor, "componentType")), 5122);
    json_decref(root);
    vebs_gltf_file *f = read_bytes(&glb);
    vebs_mesh *read = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &read));
    assert_int_equal(mesh_count(read, VEBS_MESH_VERTEX_COUNT), n);
    double *x = test_positions(read, NULL), shape[3 * 64];
    CHECK_OK(vebs_gltf_file_copy_morph(f, 0, 0, shape, n, 24, VEBS_TYPE_FLOAT64));
    /* mesh-local coordinates are in units of the node scale s; a delta is within s / 32767 / 2 */
    for (uint32_t i = 0; i < 3 * n; i++) {
        assert_true(fabs(x[i] * s - p[i]) <= 1e-6);
        assert_true(fabs((shape[i] - x[i]) * s - (morph[i] - p[i])) <= s / 32767 * 0.5 + 1e-6);
    }
    free(x), free(glb.data);
    vebs_mesh_destroy(read);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(mesh);
}

/* ---- The rewrite keeps everything ------------------------------------------------------------ */

/* The seam mesh's GLB with more in it: a second node and mesh (a copy of the first's primitive), a
 * node with weights, a skin, an image in the buffer, a texture and sampler, unknown members, an
 * extension, and an animation of the face's weights. */
static bytes character(const bytes *plain, json_t **original)
{
    const uint8_t *bin;
    uint32_t bin_size;
    json_t *root = glb_json(plain, &bin, &bin_size);
    json_t *meshes = json_object_get(root, "meshes"), *nodes = json_object_get(root, "nodes");
    json_t *second = json_deep_copy(json_array_get(meshes, 0));
    json_object_set_new(second, "name", json_string("eyes"));
    json_object_del(json_array_get(json_object_get(second, "primitives"), 0), "targets");
    json_object_del(second, "extras");
    json_array_append_new(meshes, second);
    json_object_set_new(json_array_get(nodes, 0), "weights", json_pack("[f,f]", 0.25, 0.5));
    json_array_append_new(nodes, json_pack("{s:s,s:i,s:[f,f,f]}", "name", "eyes", "mesh", 1, "translation", 0.0, 0.1, 0.0));
    json_array_append_new(nodes, json_pack("{s:s}", "name", "joint"));
    json_t *scene_nodes = json_object_get(json_array_get(json_object_get(root, "scenes"), 0), "nodes");
    json_array_append_new(scene_nodes, json_integer(1));
    json_array_append_new(scene_nodes, json_integer(2));
    json_object_set_new(root, "skins", json_pack("[{s:[i],s:s}]", "joints", 2, "name", "rig"));
    json_object_set_new(root, "x_studio", json_pack("{s:s,s:[i,i]}", "note", "kept as is", "ids", 7, 9));
    json_object_set_new(root, "extensionsUsed", json_pack("[s]", "EXT_studio_private"));
    json_object_set_new(json_array_get(nodes, 0), "extensions", json_pack("{s:{s:i}}", "EXT_studio_private", "id", 3));
    json_object_set_new(root, "images", json_pack("[{s:i,s:s,s:s}]", "bufferView", 0, "mimeType", "image/png", "name", "not really"));
    json_object_set_new(root, "samplers", json_pack("[{s:i}]", "magFilter", 9729));
    json_object_set_new(root, "textures", json_pack("[{s:i,s:i}]", "sampler", 0, "source", 0));
    /* an animation: times and 2 weights per frame, appended to the binary chunk */
    uint32_t extra = 3 * 4 + 6 * 4, at = (bin_size + 3) / 4 * 4;
    uint8_t *grown = calloc(1, at + extra);
    memcpy(grown, bin, bin_size);
    float values[9] = {0, 0.5f, 1, 0, 1, 0.5f, 0.5f, 1, 0};
    memcpy(grown + at, values, sizeof values);
    json_t *views = json_object_get(root, "bufferViews"), *accessors = json_object_get(root, "accessors");
    json_array_append_new(views, json_pack("{s:i,s:i,s:i}", "buffer", 0, "byteOffset", at, "byteLength", extra));
    int view = (int)json_array_size(views) - 1, time = (int)json_array_size(accessors);
    json_array_append_new(accessors, json_pack("{s:i,s:i,s:i,s:s,s:[f],s:[f]}", "bufferView", view, "componentType", 5126,
                                               "count", 3, "type", "SCALAR", "min", 0.0, "max", 1.0));
    json_array_append_new(accessors, json_pack("{s:i,s:i,s:i,s:i,s:s}", "bufferView", view, "byteOffset", 12,
                                               "componentType", 5126, "count", 6, "type", "SCALAR"));
    json_object_set_new(root, "animations", json_pack("[{s:s,s:[{s:i,s:i}],s:[{s:i,s:{s:i,s:s}}]}]", "name", "talk",
                                                      "samplers", "input", time, "output", time + 1, "channels",
                                                      "sampler", 0, "target", "node", 0, "path", "weights"));
    json_object_set_new(json_array_get(json_object_get(root, "buffers"), 0), "byteLength", json_integer(at + extra));
    char *text = json_dumps(root, JSON_COMPACT);
    bytes out = make_glb(text, grown, at + extra);
    free(text), free(grown);
    *original = root;
    return out;
}

static void test_rewrite_keeps_everything(void **state)
{
    (void)state;
    seam_sheet s;
    seam_sheet_make(&s);
    double morphs[2 * 3 * 64];
    uint32_t n = s.n;
    for (uint32_t i = 0; i < 3 * n; i++)
        morphs[i] = s.p[i] * 1.1, morphs[3 * n + i] = s.p[i] - 0.2;
    vebs_mesh *mesh = s.mesh;
    uint32_t *map = NULL, written = 0;
    bytes plain = export_glb(mesh, s.uvs, n + H + 1, s.corner_uvs, 4 * (uint64_t)s.faces, morphs, 2, 0, &map, &written);
    json_t *before = NULL;
    bytes input = character(&plain, &before);
    const uint8_t *old_bin;
    uint32_t old_bin_size;
    json_decref(glb_json(&input, &old_bin, &old_bin_size));
    vebs_gltf_file *f = read_bytes(&input);
    vebs_mesh *read = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &read));
    assert_int_equal(mesh_count(read, VEBS_MESH_VERTEX_COUNT), n);
    /* two new targets: a lift of the welded vertices by their index */
    double *x = test_positions(read, NULL), *added = malloc(2 * 3 * n * sizeof *added);
    for (uint32_t v = 0; v < n; v++)
        for (int c = 0; c < 3; c++) {
            added[3 * v + c] = x[3 * v + c] + (c == 2 ? 0.01 * v : 0);
            added[3 * (n + v) + c] = x[3 * v + c] - (c == 0 ? 0.003 * v : 0);
        }
    CHECK_OK(vebs_gltf_file_add_morph(f, 0, "lift", added, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_gltf_file_add_morph(f, 0, "press", added + 3 * n, n, 24, VEBS_TYPE_FLOAT64));
    assert_int_equal(vebs_gltf_file_add_morph(f, 0, "lift", added, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_file_add_morph(f, 0, "shape0", added, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    bytes output = rewritten(f);
    const uint8_t *new_bin;
    uint32_t new_bin_size;
    json_t *after = glb_json(&output, &new_bin, &new_bin_size);
    /* the binary chunk: the old one byte for byte, then the new data */
    assert_true(new_bin_size > old_bin_size);
    assert_memory_equal(new_bin, old_bin, old_bin_size);
    /* every top-level member equal, except the arrays that grow and the objects extended */
    const char *key;
    json_t *value;
    json_object_foreach(before, key, value) {
        json_t *now = json_object_get(after, key);
        assert_non_null(now);
        if (strcmp(key, "accessors") == 0 || strcmp(key, "bufferViews") == 0) {
            assert_true(json_array_size(now) > json_array_size(value));
            for (size_t i = 0; i < json_array_size(value); i++)
                assert_true(json_equal(json_array_get(value, i), json_array_get(now, i)));
        } else if (strcmp(key, "meshes") == 0 || strcmp(key, "nodes") == 0 || strcmp(key, "animations") == 0 ||
                   strcmp(key, "buffers") == 0) {
            assert_int_equal(json_array_size(now), json_array_size(value));
            for (size_t i = 1; i < json_array_size(value); i++) /* all but the first are untouched */
                assert_true(json_equal(json_array_get(value, i), json_array_get(now, i)));
        } else {
            assert_true(json_equal(value, now));
        }
    }
    assert_int_equal(json_object_size(after), json_object_size(before));
    /* the extended objects: old content as a prefix, one entry per new target */
    json_t *old_mesh = json_array_get(json_object_get(before, "meshes"), 0);
    json_t *new_mesh = json_array_get(json_object_get(after, "meshes"), 0);
    json_t *names = json_object_get(json_object_get(new_mesh, "extras"), "targetNames");
    assert_int_equal(json_array_size(names), 4);
    assert_string_equal(json_string_value(json_array_get(names, 0)), "shape0");
    assert_string_equal(json_string_value(json_array_get(names, 2)), "lift");
    assert_string_equal(json_string_value(json_array_get(names, 3)), "press");
    json_t *old_prim = json_array_get(json_object_get(old_mesh, "primitives"), 0);
    json_t *new_prim = json_array_get(json_object_get(new_mesh, "primitives"), 0);
    json_object_foreach(old_prim, key, value) {
        if (strcmp(key, "targets") != 0)
            assert_true(json_equal(value, json_object_get(new_prim, key)));
    }
    json_t *targets = json_object_get(new_prim, "targets");
    assert_int_equal(json_array_size(targets), 4);
    for (size_t k = 0; k < 2; k++)
        assert_true(json_equal(json_array_get(json_object_get(old_prim, "targets"), k), json_array_get(targets, k)));
    json_t *weights = json_object_get(json_array_get(json_object_get(after, "nodes"), 0), "weights");
    assert_int_equal(json_array_size(weights), 4);
    assert_true(json_number_value(json_array_get(weights, 1)) == 0.5 && json_number_value(json_array_get(weights, 3)) == 0);
    assert_true(json_equal(json_object_get(json_array_get(json_object_get(before, "nodes"), 0), "extensions"),
                           json_object_get(json_array_get(json_object_get(after, "nodes"), 0), "extensions")));
    json_decref(after);
    /* the new targets read back: every file copy carries its vertex's delta; the animation keeps its
     * values, each frame padded with zeros for the new targets */
    vebs_gltf_file *g = read_bytes(&output);
    uint32_t morph_count = 0;
    CHECK_OK(vebs_gltf_file_get_counts(g, 0, NULL, &morph_count));
    assert_int_equal(morph_count, 4);
    vebs_mesh *again = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(g, 0, &again));
    assert_int_equal(mesh_count(again, VEBS_MESH_VERTEX_COUNT), n);
    double *shape = malloc(3 * n * sizeof *shape);
    for (uint32_t k = 0; k < 2; k++) {
        CHECK_OK(vebs_gltf_file_copy_morph(g, 0, 2 + k, shape, n, 24, VEBS_TYPE_FLOAT64));
        for (uint32_t i = 0; i < 3 * n; i++)
            assert_true(fabs(shape[i] - added[3 * (size_t)k * n + i]) <= 1e-6);
    }
    json_t *out_root = glb_json(&output, &new_bin, &new_bin_size);
    json_t *sampler = json_array_get(json_object_get(json_array_get(json_object_get(out_root, "animations"), 0), "samplers"), 0);
    json_t *acc = json_array_get(json_object_get(out_root, "accessors"), (size_t)json_integer_value(json_object_get(sampler, "output")));
    json_t *view = json_array_get(json_object_get(out_root, "bufferViews"), (size_t)json_integer_value(json_object_get(acc, "bufferView")));
    assert_int_equal(json_integer_value(json_object_get(acc, "count")), 12);
    float got[12];
    memcpy(got, new_bin + json_integer_value(json_object_get(view, "byteOffset")), sizeof got);
    const float expect[12] = {0, 1, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0};
    assert_memory_equal(got, expect, sizeof got);
    json_decref(out_root);
    free(shape), free(x), free(added), free(map);
    free(plain.data), free(input.data), free(output.data);
    json_decref(before);
    vebs_mesh_destroy(again);
    vebs_mesh_destroy(read);
    vebs_gltf_file_destroy(g);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(mesh);
}

/* vebs's own export with lines and an animation: one sampler drives the face (mesh 0) and the lines
 * (mesh 1). A target added to the face gets a sampler of its own; the lines keep theirs unchanged. */
static void test_shared_sampler(void **state)
{
    (void)state;
    seam_sheet s;
    seam_sheet_make(&s);
    vebs_gltf *g = NULL;
    CHECK_OK(vebs_gltf_create(NULL, s.mesh, "face", &g));
    double up[3 * 64];
    for (uint32_t i = 0; i < 3 * s.n; i++)
        up[i] = s.p[i] + (i % 3 == 2 ? 0.5 : 0);
    CHECK_OK(vebs_gltf_add_morph(g, "up", up, s.n, 24, VEBS_TYPE_FLOAT64));
    const uint32_t pairs[4] = {0, 1, 1, 2};
    CHECK_OK(vebs_gltf_set_lines(g, "lines", pairs, 2));
    const double times[2] = {0, 1}, weights[2] = {0, 1};
    CHECK_OK(vebs_gltf_set_animation(g, "talk", times, 2, weights, 1));
    bytes glb = {0};
    CHECK_OK(vebs_gltf_write_memory(g, NULL, 0, &glb.size));
    glb.data = malloc(glb.size);
    CHECK_OK(vebs_gltf_write_memory(g, glb.data, glb.size, &glb.size));
    vebs_gltf_destroy(g);
    json_t *before = glb_json(&glb, NULL, NULL);
    vebs_gltf_file *f = read_bytes(&glb);
    vebs_mesh *mesh = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &mesh));
    double *x = test_positions(mesh, NULL);
    CHECK_OK(vebs_gltf_file_add_morph(f, 0, "down", x, s.n, 24, VEBS_TYPE_FLOAT64));
    bytes out = rewritten(f);
    json_t *after = glb_json(&out, NULL, NULL);
    json_t *old_animation = json_array_get(json_object_get(before, "animations"), 0);
    json_t *animation = json_array_get(json_object_get(after, "animations"), 0);
    json_t *samplers = json_object_get(animation, "samplers"), *channels = json_object_get(animation, "channels");
    assert_int_equal(json_array_size(samplers), 2);
    assert_true(json_equal(json_array_get(samplers, 0), json_array_get(json_object_get(old_animation, "samplers"), 0)));
    for (size_t c = 0; c < json_array_size(channels); c++) {
        json_t *channel = json_array_get(channels, c);
        json_int_t node = json_integer_value(json_object_get(json_object_get(channel, "target"), "node"));
        json_int_t sampler = json_integer_value(json_object_get(channel, "sampler"));
        assert_int_equal(sampler, node == 0 ? 1 : 0); /* the face's own copy; the lines' old one */
    }
    json_t *output = json_array_get(json_object_get(after, "accessors"),
                                    (size_t)json_integer_value(json_object_get(json_array_get(samplers, 1), "output")));
    assert_int_equal(json_integer_value(json_object_get(output, "count")), 4); /* 2 frames x 2 targets */
    json_decref(before), json_decref(after);
    free(x), free(glb.data), free(out.data);
    vebs_mesh_destroy(mesh);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(s.mesh);
}

/* ---- Errors name the JSON path or the chunk -------------------------------------------------- */

static const char TRIANGLE_JSON[] =
    "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":48}],\"bufferViews\":[{\"buffer\":0,"
    "\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":12}],\"accessors\":[{\"bufferView\":0,"
    "\"componentType\":5126,\"count\":%s,\"type\":\"VEC3\"},{\"bufferView\":1,\"componentType\":5125,\"count\":3,"
    "\"type\":\"SCALAR\"}],\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":%s},\"indices\":1}]}]}";

static bytes triangle(const char *count, const char *position)
{
    char json[1024];
    snprintf(json, sizeof json, TRIANGLE_JSON, count, position);
    uint8_t bin[48] = {0};
    float x[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t t[3] = {0, 1, 2};
    memcpy(bin, x, 36), memcpy(bin + 36, t, 12);
    return make_glb(json, bin, 48);
}

/* Reads `b` and its first mesh; expects `status` and a message containing `text`. */
static void expect_error(const bytes *b, int32_t status, const char *text)
{
    vebs_gltf_file *f = NULL;
    int32_t got = vebs_gltf_file_read_memory(NULL, b->data, b->size, &f);
    vebs_mesh *m = NULL;
    if (got == VEBS_OK) {
        got = vebs_gltf_file_get_mesh(f, 0, &m);
        vebs_gltf_file_destroy(f);
    }
    if (got != status || strstr(vebs_last_error_message(), text) == NULL)
        fail_msg("expected %s with '%s', got %s: %s", vebs_status_string(status), text, vebs_status_string(got),
                 vebs_last_error_message());
    assert_null(m);
}

static void test_errors(void **state)
{
    (void)state;
    bytes good = triangle("3", "0");
    vebs_gltf_file *f = read_bytes(&good);
    vebs_mesh *m = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &m));
    assert_int_equal(mesh_count(m, VEBS_MESH_VERTEX_COUNT), 3);
    vebs_mesh_destroy(m);
    assert_int_equal(vebs_gltf_file_find_mesh(f, "nose", &(uint32_t){0}), VEBS_ERROR_OUT_OF_RANGE);
    vebs_gltf_file_destroy(f);
    bytes b = triangle("3", "7");
    expect_error(&b, VEBS_ERROR_OUT_OF_RANGE, "meshes[0].primitives[0].attributes.POSITION: accessor 7 out of range");
    free(b.data);
    b = triangle("2147483648", "0");
    expect_error(&b, VEBS_ERROR_TOO_LARGE, "accessors[0].count: 2147483648 elements");
    free(b.data);
    b = triangle("4", "0"); /* 4 floats VEC3 need 48 bytes of a 36-byte view */
    expect_error(&b, VEBS_ERROR_OUT_OF_RANGE, "bufferViews[0] holds 36");
    free(b.data);
    /* truncated: the BIN chunk claims more than the file has */
    bytes t = {malloc(good.size), good.size - 8};
    memcpy(t.data, good.data, good.size);
    put32(t.data + 8, (uint32_t)t.size);
    expect_error(&t, VEBS_ERROR_PARSE, "GLB chunk 1: length 48");
    put32(t.data + 8, (uint32_t)good.size);
    expect_error(&t, VEBS_ERROR_PARSE, "GLB header: length");
    free(t.data);
    bytes draco = make_glb("{\"asset\":{\"version\":\"2.0\"},\"extensionsRequired\":[\"KHR_draco_mesh_compression\"]}",
                           NULL, 0);
    expect_error(&draco, VEBS_ERROR_PARSE, "extensionsRequired[0]: KHR_draco_mesh_compression (compressed geometry)");
    free(draco.data);
    bytes bad_json = make_glb("{\"asset\":{\"version\":\"2.0\"},", NULL, 0);
    expect_error(&bad_json, VEBS_ERROR_PARSE, "GLB chunk 0 (JSON): line 1");
    free(bad_json.data);
    free(good.data);
    /* a .gltf whose buffer leaves the folder, one with a scheme, and one beside it that works */
    const char *names[] = {"leaves.gltf", "scheme.gltf", "beside.gltf"};
    const char *uris[] = {"../secret.bin", "file:///etc/passwd", "tri%20angle.bin"};
    char *bin_path = test_tmp_path("tri angle.bin");
    FILE *bf = fopen(bin_path, "wb");
    float x[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    uint32_t tri[3] = {0, 1, 2};
    fwrite(x, 4, 9, bf), fwrite(tri, 4, 3, bf);
    fclose(bf);
    for (int i = 0; i < 3; i++) {
        char json[1024], buffers[128];
        snprintf(json, sizeof json, TRIANGLE_JSON, "3", "0");
        snprintf(buffers, sizeof buffers, "\"buffers\":[{\"byteLength\":48,\"uri\":\"%s\"}]", uris[i]);
        char *at = strstr(json, "\"buffers\":[{\"byteLength\":48}]"), rest[1024];
        strcpy(rest, at + strlen("\"buffers\":[{\"byteLength\":48}]"));
        strcpy(at, buffers), strcat(json, rest);
        char *path = test_tmp_path(names[i]);
        FILE *jf = fopen(path, "w");
        fputs(json, jf);
        fclose(jf);
        int32_t status = vebs_gltf_file_read(NULL, path, &f);
        if (i == 0) {
            assert_int_equal(status, VEBS_ERROR_INVALID_ARGUMENT);
            assert_non_null(strstr(vebs_last_error_message(), "buffers[0].uri: '../secret.bin' leaves the folder"));
        } else if (i == 1) {
            assert_int_equal(status, VEBS_ERROR_INVALID_ARGUMENT);
            assert_non_null(strstr(vebs_last_error_message(), "is not a relative path"));
        } else {
            CHECK_OK(status);
            CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &m));
            assert_int_equal(mesh_count(m, VEBS_MESH_TRIANGLE_COUNT), 1);
            vebs_mesh_destroy(m);
            /* written as GLB: the one buffer becomes the BIN chunk, its uri dropped */
            bytes out = rewritten(f);
            const uint8_t *bin;
            uint32_t bin_size;
            json_t *root = glb_json(&out, &bin, &bin_size);
            assert_null(json_object_get(json_array_get(json_object_get(root, "buffers"), 0), "uri"));
            assert_int_equal(bin_size, 48);
            assert_memory_equal(bin, x, 36);
            json_decref(root);
            free(out.data);
            vebs_gltf_file_destroy(f);
        }
        free(path);
    }
    free(bin_path);
}

/* ---- The ICT head: an exported target with uvs welds back to the OBJ's vertices ------------- */

static void test_ict_target(void **state)
{
    (void)state;
    test_require_ict();
    char *obj = test_ict_path("targets/thin_cheek_a.obj");
    vebs_mesh *mesh = test_load_obj(obj);
    vebs_gltf *g = NULL;
    CHECK_OK(vebs_gltf_create(NULL, mesh, "head", &g));
    CHECK_OK(vebs_gltf_set_i32(g, VEBS_GLTF_NORMALS, 1));
    CHECK_OK(vebs_gltf_set_f64(g, VEBS_GLTF_UNIT_SCALE, 0.01));
    CHECK_OK(vebs_gltf_set_texcoords_obj(g, obj));
    int32_t written = 0;
    CHECK_OK(vebs_gltf_get_i32(g, VEBS_GLTF_VERTEX_COUNT, &written));
    uint32_t *map = malloc((size_t)written * sizeof *map);
    CHECK_OK(vebs_gltf_copy_vertex_map(g, map, (uint32_t)written));
    bytes b = {0};
    CHECK_OK(vebs_gltf_write_memory(g, NULL, 0, &b.size));
    b.data = malloc(b.size);
    CHECK_OK(vebs_gltf_write_memory(g, b.data, b.size, &b.size));
    vebs_gltf_destroy(g);
    vebs_gltf_file *f = read_bytes(&b);
    vebs_mesh *read = NULL;
    CHECK_OK(vebs_gltf_file_get_mesh(f, 0, &read));
    /* every uv-seam copy welded, and none of the head's own coincident vertices (separate layers) */
    assert_int_equal(mesh_count(read, VEBS_MESH_VERTEX_COUNT), mesh_count(mesh, VEBS_MESH_VERTEX_COUNT));
    assert_int_equal(mesh_count(read, VEBS_MESH_COMPONENT_COUNT), mesh_count(mesh, VEBS_MESH_COMPONENT_COUNT));
    uint32_t *weld = malloc((size_t)written * sizeof *weld), *seen = malloc((size_t)written * sizeof *seen);
    CHECK_OK(vebs_gltf_file_copy_weld_map(f, 0, weld, (uint32_t)written));
    for (int32_t i = 0; i < written; i++)
        seen[i] = UINT32_MAX;
    for (int32_t i = 0; i < written; i++) { /* weld and the export's map partition alike */
        if (seen[weld[i]] == UINT32_MAX)
            seen[weld[i]] = map[i];
        assert_int_equal(seen[weld[i]], map[i]);
    }
    free(weld), free(seen), free(map), free(b.data), free(obj);
    vebs_mesh_destroy(read);
    vebs_gltf_file_destroy(f);
    vebs_mesh_destroy(mesh);
}

/* ---- Allocation failures --------------------------------------------------------------------- */

/* Read, weld, add a target and write on `ctx`: the first failing status, or VEBS_OK. */
static int32_t read_add_write(vebs_context *ctx, const bytes *glb)
{
    vebs_gltf_file *f = NULL;
    vebs_mesh *mesh = NULL;
    double x[3 * 64];
    uint64_t size = 0;
    uint8_t out[1 << 14];
    int32_t status = vebs_gltf_file_read_memory(ctx, glb->data, glb->size, &f);
    if (status == VEBS_OK)
        status = vebs_gltf_file_get_mesh(f, 0, &mesh);
    if (status == VEBS_OK)
        status = vebs_mesh_copy_positions(mesh, x, 35, 24, VEBS_TYPE_FLOAT64);
    if (status == VEBS_OK)
        status = vebs_gltf_file_add_morph(f, 0, "again", x, 35, 24, VEBS_TYPE_FLOAT64);
    if (status == VEBS_OK)
        status = vebs_gltf_file_write_memory(f, out, sizeof out, &size);
    vebs_mesh_destroy(mesh);
    vebs_gltf_file_destroy(f);
    return status;
}

static void test_allocation_failures(void **state)
{
    (void)state;
    seam_sheet s;
    seam_sheet_make(&s);
    double morphs[3 * 64];
    for (uint32_t i = 0; i < 3 * s.n; i++)
        morphs[i] = s.p[i] * 1.2;
    bytes glb = export_glb(s.mesh, s.uvs, s.n + H + 1, s.corner_uvs, 4 * (uint64_t)s.faces, morphs, 1, 0, NULL, NULL);
    test_allocator a;
    test_allocator_init(&a, -1);
    vebs_context *ctx = test_allocator_context(&a, 1);
    CHECK_OK(read_add_write(ctx, &glb));
    long calls = a.calls;
    assert_true(calls > 10);
    assert_int_equal(a.live, 0);
    for (long k = 0; k < calls; k++) { /* every allocation failing in turn: a clean error, nothing held */
        test_allocator_init(&a, k);
        int32_t status = read_add_write(ctx, &glb);
        if (status != VEBS_ERROR_OUT_OF_MEMORY)
            fail_msg("allocation %ld of %ld failing gave %s: %s", k, calls, vebs_status_string(status),
                     vebs_last_error_message());
        assert_int_equal(a.live, 0);
    }
    vebs_context_destroy(ctx);
    vebs_mesh_destroy(s.mesh);
    free(glb.data);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_seam_welds),
        cmocka_unit_test(test_touching_layers_stay_apart),
        cmocka_unit_test(test_doubled_sheet_stays_apart),
        cmocka_unit_test(test_quantized_sparse),
        cmocka_unit_test(test_rewrite_keeps_everything),
        cmocka_unit_test(test_shared_sampler),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_ict_target),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
