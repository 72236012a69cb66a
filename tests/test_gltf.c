/* glTF export: every GLB is parsed back here by a reader written for this test (header, chunk lengths
 * and alignment, a JSON parser, accessors and bufferViews), and its arrays are compared with the
 * inputs: deltas equal input minus base to float precision, accessor min/max equal a brute-force
 * min/max of the stored data, normals equal analytic ones (flat and rotated planes) and a brute-force
 * area-weighted sum. The files are also left in the scratch folder, with the facts a client must find
 * (<name>.expect.json), for tests/check_gltf_clients.sh and tests/check_viewer.sh. */
#include "common.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------------------------------------- */
/* A small JSON reader (objects, arrays, strings with escapes, numbers, true/false/null)           */
/* ---------------------------------------------------------------------------------------------- */

enum { J_NULL, J_BOOL, J_NUMBER, J_STRING, J_ARRAY, J_OBJECT };

typedef struct jv {
    int type;
    double number;
    char *string;     /* J_STRING */
    size_t count;     /* J_ARRAY, J_OBJECT */
    struct jv *items; /* values */
    char **keys;      /* J_OBJECT */
} jv;

typedef struct {
    const char *p, *end;
} jcursor;

static void jskip(jcursor *c)
{
    while (c->p < c->end && (*c->p == ' ' || *c->p == '\n' || *c->p == '\r' || *c->p == '\t'))
        c->p++;
}

static void jexpect(jcursor *c, char ch)
{
    jskip(c);
    if (c->p >= c->end || *c->p != ch)
        fail_msg("JSON: expected '%c' at offset %ld", ch, (long)(c->end - c->p));
    c->p++;
}

static char *jstring(jcursor *c)
{
    jexpect(c, '"');
    size_t cap = 16, n = 0;
    char *s = malloc(cap);
    while (c->p < c->end && *c->p != '"') {
        unsigned char ch = (unsigned char)*c->p++;
        assert_true(ch >= 0x20); /* control characters must be escaped */
        if (n + 8 > cap)
            s = realloc(s, cap *= 2);
        if (ch != '\\') {
            s[n++] = (char)ch;
            continue;
        }
        char e = *c->p++;
        const char *simple = strchr("\"\\/bfnrt", e);
        if (e && simple) {
            s[n++] = "\"\\/\b\f\n\r\t"[simple - "\"\\/bfnrt"];
        } else {
            assert_int_equal(e, 'u');
            unsigned code = 0;
            for (int k = 0; k < 4; k++) {
                char h = *c->p++;
                code = code * 16 + (unsigned)(h <= '9' ? h - '0' : (h | 0x20) - 'a' + 10);
            }
            assert_true(code < 0x80); /* the writer escapes control characters only */
            s[n++] = (char)code;
        }
    }
    jexpect(c, '"');
    s[n] = '\0';
    return s;
}

static void jvalue(jcursor *c, jv *v);

static void jcontainer(jcursor *c, jv *v, int object)
{
    v->type = object ? J_OBJECT : J_ARRAY;
    size_t cap = 4;
    v->items = malloc(cap * sizeof *v->items);
    v->keys = object ? malloc(cap * sizeof *v->keys) : NULL;
    c->p++;
    jskip(c);
    if (*c->p == (object ? '}' : ']')) {
        c->p++;
        return;
    }
    for (;;) {
        if (v->count == cap) {
            cap *= 2;
            v->items = realloc(v->items, cap * sizeof *v->items);
            if (object)
                v->keys = realloc(v->keys, cap * sizeof *v->keys);
        }
        if (object) {
            v->keys[v->count] = jstring(c);
            jexpect(c, ':');
        }
        jvalue(c, &v->items[v->count++]);
        jskip(c);
        if (*c->p == ',') {
            c->p++;
            continue;
        }
        jexpect(c, object ? '}' : ']');
        return;
    }
}

static void jvalue(jcursor *c, jv *v)
{
    memset(v, 0, sizeof *v);
    jskip(c);
    assert_true(c->p < c->end);
    if (*c->p == '{' || *c->p == '[') {
        jcontainer(c, v, *c->p == '{');
    } else if (*c->p == '"') {
        v->type = J_STRING;
        v->string = jstring(c);
    } else if (strncmp(c->p, "true", 4) == 0 || strncmp(c->p, "false", 5) == 0) {
        v->type = J_BOOL;
        v->number = *c->p == 't';
        c->p += *c->p == 't' ? 4 : 5;
    } else if (strncmp(c->p, "null", 4) == 0) {
        c->p += 4;
    } else {
        char *stop;
        v->type = J_NUMBER;
        v->number = strtod(c->p, &stop);
        assert_true(stop > c->p);
        c->p = stop;
    }
}

static void jfree(jv *v)
{
    for (size_t i = 0; i < v->count; i++) {
        jfree(&v->items[i]);
        if (v->keys)
            free(v->keys[i]);
    }
    free(v->items);
    free(v->keys);
    free(v->string);
}

/* The member `key` of an object, or NULL. */
static const jv *jget(const jv *o, const char *key)
{
    assert_int_equal(o->type, J_OBJECT);
    for (size_t i = 0; i < o->count; i++)
        if (strcmp(o->keys[i], key) == 0)
            return &o->items[i];
    return NULL;
}

static const jv *jmust(const jv *o, const char *key)
{
    const jv *v = jget(o, key);
    if (v == NULL)
        fail_msg("JSON: no member '%s'", key);
    return v;
}

static const jv *jat(const jv *a, size_t i)
{
    assert_int_equal(a->type, J_ARRAY);
    assert_true(i < a->count);
    return &a->items[i];
}

static double jnum(const jv *o, const char *key)
{
    const jv *v = jmust(o, key);
    assert_int_equal(v->type, J_NUMBER);
    return v->number;
}

static size_t jindex(const jv *o, const char *key)
{
    double d = jnum(o, key);
    assert_true(d >= 0 && d == floor(d));
    return (size_t)d;
}

/* ---------------------------------------------------------------------------------------------- */
/* A GLB reader                                                                                    */
/* ---------------------------------------------------------------------------------------------- */

typedef struct {
    jv json;
    const uint8_t *bin;
    uint32_t bin_length;
} glb;

static uint32_t le32(const uint8_t *p) { return p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24; }

static float lef32(const uint8_t *p)
{
    uint32_t u = le32(p);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

/* Parses the container (glTF 2.0 "Binary glTF Layout") and checks everything about it that does not
 * depend on the content: header, chunk types, lengths, 4-byte alignment, JSON padding. */
static void glb_parse(const uint8_t *data, size_t size, glb *g)
{
    assert_true(size >= 28);
    assert_int_equal(le32(data), 0x46546C67u); /* "glTF" */
    assert_int_equal(le32(data + 4), 2);
    assert_int_equal(le32(data + 8), size);
    assert_int_equal(size % 4, 0);
    uint32_t json_length = le32(data + 12);
    assert_int_equal(le32(data + 16), 0x4E4F534Au); /* "JSON" */
    assert_int_equal(json_length % 4, 0);
    assert_true(20 + (size_t)json_length + 8 <= size);
    const char *json = (const char *)data + 20;
    jcursor c = {json, json + json_length};
    jvalue(&c, &g->json);
    assert_int_equal(g->json.type, J_OBJECT);
    for (; c.p < c.end; c.p++)
        assert_int_equal(*c.p, ' '); /* padding is spaces */
    const uint8_t *bin_header = data + 20 + json_length;
    g->bin_length = le32(bin_header);
    assert_int_equal(le32(bin_header + 4), 0x004E4942u); /* "BIN\0" */
    assert_int_equal(g->bin_length % 4, 0);
    assert_int_equal(20 + (size_t)json_length + 8 + g->bin_length, size);
    g->bin = bin_header + 8;
}

/* An accessor's data after checking its bufferView against the buffer: returns a pointer to the first
 * element and its count; components per element and component type are checked against `type` and
 * `component_type`. */
static size_t component_bytes(int component_type)
{
    return component_type == 5126 || component_type == 5125 ? 4 : component_type == 5122 ? 2 : 1;
}

static size_t type_components(const char *type)
{
    return strcmp(type, "VEC3") == 0 ? 3 : strcmp(type, "VEC2") == 0 ? 2 : 1;
}

/* An accessor's data after checking its bufferView against the buffer: returns a pointer to the first
 * element, its count and the element stride (the view's byteStride, or the packed size); components per
 * element and component type are checked against `type` and `component_type`. */
static const uint8_t *accessor_data_strided(const glb *g, size_t index, const char *type, int component_type,
                                            size_t *count, size_t *stride)
{
    const jv *a = jat(jmust(&g->json, "accessors"), index);
    assert_string_equal(jmust(a, "type")->string, type);
    assert_int_equal((int)jnum(a, "componentType"), component_type);
    *count = jindex(a, "count");
    size_t element = type_components(type) * component_bytes(component_type);
    const jv *view = jat(jmust(&g->json, "bufferViews"), jindex(a, "bufferView"));
    size_t offset = jindex(view, "byteOffset"), length = jindex(view, "byteLength");
    *stride = jget(view, "byteStride") ? jindex(view, "byteStride") : element;
    assert_int_equal(*stride % 4 == 0 || !jget(view, "byteStride"), 1); /* vertex attributes: 4-byte aligned */
    size_t accessor_offset = jget(a, "byteOffset") ? jindex(a, "byteOffset") : 0;
    assert_int_equal(jindex(view, "buffer"), 0);
    assert_int_equal(offset % 4, 0);
    assert_int_equal(accessor_offset % 4, 0);
    assert_true(*count == 0 || accessor_offset + (*count - 1) * *stride + element <= length);
    size_t buffer_length = jindex(jat(jmust(&g->json, "buffers"), 0), "byteLength");
    assert_true(offset + length <= buffer_length);
    assert_true(buffer_length <= g->bin_length && g->bin_length - buffer_length < 4);
    return g->bin + offset + accessor_offset;
}

static const uint8_t *accessor_data(const glb *g, size_t index, const char *type, int component_type, size_t *count)
{
    size_t stride;
    const uint8_t *p = accessor_data_strided(g, index, type, component_type, count, &stride);
    assert_int_equal(stride, type_components(type) * component_bytes(component_type));
    return p;
}

/* Component c of a float or normalized integer element as a client reads it (glTF 2.0 "Animations",
 * the normalization: max(q / 32767, -1) for shorts, max(q / 127, -1) for bytes). */
static float read_component(const uint8_t *p, int component_type)
{
    if (component_type == 5126)
        return lef32(p);
    double q = component_type == 5122 ? (double)(int16_t)(p[0] | p[1] << 8) : (double)(int8_t)p[0];
    double levels = component_type == 5122 ? 32767 : 127;
    return (float)fmax(q / levels, -1.0);
}

/* The bytes of a bufferView, checked to lie in the buffer. */
static const uint8_t *view_data(const glb *g, size_t index, size_t *length)
{
    const jv *view = jat(jmust(&g->json, "bufferViews"), index);
    size_t offset = jindex(view, "byteOffset");
    *length = jindex(view, "byteLength");
    assert_int_equal(offset % 4, 0);
    assert_true(offset + *length <= g->bin_length);
    return g->bin + offset;
}

/* An accessor's floats as a client sees them: its bufferView's, or zeros without one, then the
 * sparse substitution (glTF 2.0 "Sparse Accessors": strictly increasing uint indices below count). */
static const float *float_data(const glb *g, size_t index, const char *type, size_t *count)
{
    const jv *a = jat(jmust(&g->json, "accessors"), index);
    size_t components = type_components(type);
    int component_type = (int)jnum(a, "componentType");
    assert_true(component_type == 5126 || ((component_type == 5122 || component_type == 5120) &&
                                           jmust(a, "normalized")->type == J_BOOL && jmust(a, "normalized")->number == 1));
    size_t bytes = component_bytes(component_type), stride = 0;
    const uint8_t *p = NULL;
    if (jget(a, "bufferView"))
        p = accessor_data_strided(g, index, type, component_type, count, &stride);
    else
        assert_string_equal(jmust(a, "type")->string, type), *count = jindex(a, "count");
    size_t k = *count * components;
    float *f = calloc(k ? k : 1, sizeof *f);
    for (size_t e = 0; p && e < *count; e++)
        for (size_t c = 0; c < components; c++)
            f[e * components + c] = read_component(p + e * stride + c * bytes, component_type);
    const jv *sparse = jget(a, "sparse");
    if (sparse) {
        size_t stored = jindex(sparse, "count"), length;
        const jv *ind = jmust(sparse, "indices"), *val = jmust(sparse, "values");
        assert_int_equal((int)jnum(ind, "componentType"), 5125);
        const uint8_t *ip = view_data(g, jindex(ind, "bufferView"), &length);
        assert_true(stored >= 1 && 4 * stored <= length);
        const uint8_t *vp = view_data(g, jindex(val, "bufferView"), &length);
        assert_true(bytes * components * stored <= length); /* sparse values are packed */
        for (size_t e = 0; e < stored; e++) {
            uint32_t at = le32(ip + 4 * e);
            assert_true(at < *count);
            assert_true(e == 0 || at > le32(ip + 4 * (e - 1)));
            for (size_t c = 0; c < components; c++)
                f[at * components + c] = read_component(vp + bytes * (e * components + c), component_type);
        }
    }
    return f;
}

static uint32_t *index_data(const glb *g, size_t index, size_t *count)
{
    const uint8_t *p = accessor_data(g, index, "SCALAR", 5125, count);
    uint32_t *u = malloc((*count ? *count : 1) * sizeof *u);
    for (size_t i = 0; i < *count; i++)
        u[i] = le32(p + 4 * i);
    return u;
}

/* Every accessor with min/max: the declared bounds equal a brute-force min/max of the stored floats
 * exactly; POSITION accessors (base and morph targets) and animation inputs must have them. Every
 * bufferView lies inside the buffer, and the views do not overlap. */
static void check_accessors(const glb *g)
{
    const jv *accessors = jmust(&g->json, "accessors");
    for (size_t i = 0; i < accessors->count; i++) {
        const jv *a = jat(accessors, i);
        const jv *min = jget(a, "min"), *max = jget(a, "max");
        assert_true((min == NULL) == (max == NULL));
        int component_type = (int)jnum(a, "componentType");
        if (min == NULL || component_type == 5125)
            continue;
        double levels = component_type == 5122 ? 32767 : component_type == 5120 ? 127 : 0; /* quantized: integers */
        const char *type = jmust(a, "type")->string;
        size_t count, k = strcmp(type, "VEC3") == 0 ? 3 : 1;
        const float *f = float_data(g, i, type, &count);
        assert_int_equal(min->count, k);
        for (size_t c = 0; c < k; c++) {
            float lo = FLT_MAX, hi = -FLT_MAX;
            for (size_t e = 0; e < count; e++)
                lo = f[e * k + c] < lo ? f[e * k + c] : lo, hi = f[e * k + c] > hi ? f[e * k + c] : hi;
            assert_true(jat(min, c)->number == (levels ? round(lo * levels) : (double)lo));
            assert_true(jat(max, c)->number == (levels ? round(hi * levels) : (double)hi));
        }
        free((void *)f);
    }
    const jv *views = jmust(&g->json, "bufferViews");
    size_t end = 0;
    for (size_t i = 0; i < views->count; i++) {
        const jv *v = jat(views, i);
        assert_true(jindex(v, "byteOffset") >= end); /* views are written in order, disjoint */
        end = jindex(v, "byteOffset") + jindex(v, "byteLength");
    }
}

/* The accessor with min/max given as `key` of the attributes object `o`. */
static size_t attribute(const jv *o, const char *key) { return jindex(o, key); }

static glb *glb_read_memory(const vebs_gltf *gltf, uint8_t **bytes, uint64_t *size)
{
    CHECK_OK(vebs_gltf_write_memory(gltf, NULL, 0, size));
    *bytes = malloc(*size);
    uint64_t again = 0;
    CHECK_OK(vebs_gltf_write_memory(gltf, *bytes, *size, &again));
    assert_int_equal(again, *size);
    glb *g = calloc(1, sizeof *g);
    glb_parse(*bytes, *size, g);
    check_accessors(g);
    return g;
}

static void glb_free(glb *g, uint8_t *bytes)
{
    jfree(&g->json);
    free(g);
    free(bytes);
}

/* ---------------------------------------------------------------------------------------------- */
/* Meshes and references                                                                           */
/* ---------------------------------------------------------------------------------------------- */

/* Rotation by `angle` about the unit axis u (Rodrigues): R x = x cos a + (u x x) sin a + u (u.x)(1 - cos a). */
static void rotate(const double *u, double angle, const double *x, double *out)
{
    double c = cos(angle), s = sin(angle), d = u[0] * x[0] + u[1] * x[1] + u[2] * x[2];
    double ux[3] = {u[1] * x[2] - u[2] * x[1], u[2] * x[0] - u[0] * x[2], u[0] * x[1] - u[1] * x[0]};
    for (int k = 0; k < 3; k++)
        out[k] = x[k] * c + ux[k] * s + u[k] * d * (1 - c);
}

/* Brute-force area-weighted normals: for each vertex, the sum over all triangles that contain it of
 * the (unnormalised) cross product, normalised; `fallback` where the sum is zero. */
static void reference_normals(const double *p, uint32_t n, const uint32_t *tri, uint32_t t, const double *fallback,
                              double *out)
{
    for (uint32_t v = 0; v < n; v++) {
        double s[3] = {0, 0, 0};
        for (uint32_t f = 0; f < t; f++) {
            const uint32_t *q = tri + 3 * f;
            if (q[0] != v && q[1] != v && q[2] != v)
                continue;
            const double *a = p + 3 * q[0], *b = p + 3 * q[1], *c = p + 3 * q[2];
            double e[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, g[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            s[0] += e[1] * g[2] - e[2] * g[1], s[1] += e[2] * g[0] - e[0] * g[2], s[2] += e[0] * g[1] - e[1] * g[0];
        }
        double l = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
        for (int k = 0; k < 3; k++)
            out[3 * v + k] = l > 0 ? s[k] / l : fallback[3 * v + k];
    }
}

/* Deltas equal input minus base to float precision: |d - (x - b)| <= 2^-24 |x - b| (one rounding). */
static void assert_deltas(const float *d, const double *x, const double *b, size_t values)
{
    for (size_t i = 0; i < values; i++) {
        double exact = x[i] - b[i];
        if (!(fabs((double)d[i] - exact) <= 0x1p-24 * fabs(exact)))
            fail_msg("delta %zu (vertex %zu) is %.9g, expected %.17g", i % 3, i / 3, (double)d[i], exact);
    }
}

static void write_file(const char *name, const void *data, size_t size)
{
    char *path = test_tmp_path(name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, size, f), size);
    assert_int_equal(fclose(f), 0);
    free(path);
}

/* What a client must find in <stem>.glb, for the node and browser checks: vertex count, morph target
 * names in order, line count and animation frames (a JSON file written here, independently of the
 * library's writer). */
static void write_expect(const char *stem, uint32_t vertex_count, const char *const *names, uint32_t name_count,
                         uint32_t lines, uint32_t frames)
{
    char file[256];
    snprintf(file, sizeof file, "%s.expect.json", stem);
    char *path = test_tmp_path(file);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "{\"vertexCount\": %u, \"lineCount\": %u, \"frameCount\": %u, \"targetNames\": [", vertex_count,
            lines, frames);
    for (uint32_t i = 0; i < name_count; i++) {
        fprintf(f, "%s\"", i ? ", " : "");
        for (const char *c = names[i]; *c; c++) {
            if ((unsigned char)*c < 0x20)
                fprintf(f, "\\u%04x", *c);
            else
                fprintf(f, *c == '"' || *c == '\\' ? "\\%c" : "%c", *c);
        }
        fprintf(f, "\"");
    }
    fprintf(f, "]}\n");
    assert_int_equal(fclose(f), 0);
    free(path);
}

/* A report fixture for the viewer check (not a measured intersection): it lists, for `shape`, the skin
 * triangles (ICT vertices 0-9408) whose centroid lies within 2.5 cm of the skin's front-most vertex (the
 * nose tip), so the viewer has triangles facing its camera to paint red. */
static void write_report_fixture(const char *stem, const double *p, uint32_t n, const uint32_t *tri, uint32_t t,
                                 const char *shape)
{
    uint32_t front = 0;
    for (uint32_t v = 0; v < n && v <= 9408; v++)
        if (p[3 * v + 2] > p[3 * front + 2])
            front = v;
    char file[256];
    snprintf(file, sizeof file, "%s.report.json", stem);
    char *path = test_tmp_path(file);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "{\"shapes\": [{\"name\": \"%s\", \"intersecting_triangles\": [", shape);
    uint32_t listed = 0;
    for (uint32_t i = 0; i < t; i++) {
        const uint32_t *q = tri + 3 * i;
        if (q[0] > 9408 || q[1] > 9408 || q[2] > 9408)
            continue;
        double d2 = 0;
        for (int c = 0; c < 3; c++) {
            double centroid = (p[3 * q[0] + c] + p[3 * q[1] + c] + p[3 * q[2] + c]) / 3;
            d2 += (centroid - p[3 * front + c]) * (centroid - p[3 * front + c]);
        }
        if (d2 < 2.5 * 2.5)
            fprintf(f, "%s%u", listed++ ? ", " : "", i);
    }
    fprintf(f, "]}]}\n");
    assert_int_equal(fclose(f), 0);
    assert_true(listed > 10);
    free(path);
}

/* ---------------------------------------------------------------------------------------------- */
/* Tests                                                                                           */
/* ---------------------------------------------------------------------------------------------- */

/* The plainest file: base mesh and morph targets from float64 and strided float32 arrays. */
static void test_morph_targets(void **state)
{
    (void)state;
    vebs_mesh *base = test_quad_grid(4, 3, 1);
    uint32_t n;
    double *b = test_positions(base, &n);
    uint32_t tri[3 * 24];
    CHECK_OK(vebs_mesh_copy_triangles(base, tri, 24));
    const char *names[3] = {"bulge", "smile \"wide\" \\ \xc3\xa9t\xc3\xa9", "tab\there"};
    double *shapes = malloc(3 * 3 * (size_t)n * sizeof *shapes);
    uint64_t rng = 7;
    for (size_t i = 0; i < 3 * 3 * (size_t)n; i++)
        shapes[i] = b[i % (3 * n)] + (test_rand_uniform(&rng) - 0.5) * (i % 3 == 2 ? 3.0 : 0.01);
    /* Shape 1 as float32 at a 20-byte stride (an engine's interleaved buffer); its reference is the
     * float value read back, so the delta is float(x) - b. */
    uint8_t *interleaved = calloc(n, 20);
    for (uint32_t v = 0; v < n; v++) {
        float f[3] = {(float)shapes[3 * n + 3 * v], (float)shapes[3 * n + 3 * v + 1], (float)shapes[3 * n + 3 * v + 2]};
        memcpy(interleaved + 20 * v, f, sizeof f);
        for (int k = 0; k < 3; k++)
            shapes[3 * n + 3 * v + k] = f[k];
    }
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(NULL, base, "grid", &gltf));
    vebs_mesh_destroy(base); /* the builder keeps its base alive */
    CHECK_OK(vebs_gltf_add_morph(gltf, names[0], shapes, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_gltf_add_morph(gltf, names[1], interleaved, n, 20, VEBS_TYPE_FLOAT32));
    CHECK_OK(vebs_gltf_add_morph(gltf, names[2], shapes + 6 * n, n, 24, VEBS_TYPE_FLOAT64));
    int32_t count = 0;
    CHECK_OK(vebs_gltf_get_i32(gltf, VEBS_GLTF_MORPH_COUNT, &count));
    assert_int_equal(count, 3);

    uint8_t *bytes;
    uint64_t size;
    glb *g = glb_read_memory(gltf, &bytes, &size);
    const jv *j = &g->json;
    assert_string_equal(jmust(jmust(j, "asset"), "version")->string, "2.0");
    assert_int_equal(jindex(j, "scene"), 0);
    const jv *node = jat(jmust(j, "nodes"), 0);
    assert_int_equal(jindex(node, "mesh"), 0);
    assert_string_equal(jmust(node, "name")->string, "grid");
    const jv *mesh = jat(jmust(j, "meshes"), 0);
    const jv *names_json = jmust(jmust(mesh, "extras"), "targetNames");
    assert_int_equal(names_json->count, 3);
    for (size_t i = 0; i < 3; i++)
        assert_string_equal(jat(names_json, i)->string, names[i]);
    const jv *weights = jmust(mesh, "weights");
    assert_int_equal(weights->count, 3);
    const jv *primitives = jmust(mesh, "primitives");
    assert_int_equal(primitives->count, 1);
    const jv *prim = jat(primitives, 0);
    assert_int_equal(jindex(prim, "mode"), 4);
    const jv *attributes = jmust(prim, "attributes");
    assert_null(jget(attributes, "NORMAL"));

    size_t k;
    const float *p = float_data(g, attribute(attributes, "POSITION"), "VEC3", &k);
    assert_int_equal(k, n);
    for (size_t i = 0; i < 3 * (size_t)n; i++)
        assert_true(p[i] == (float)b[i]);
    free((void *)p);
    uint32_t *indices = index_data(g, jindex(prim, "indices"), &k);
    assert_int_equal(k, 3 * 24);
    assert_memory_equal(indices, tri, sizeof tri);
    free(indices);

    const jv *targets = jmust(prim, "targets");
    assert_int_equal(targets->count, 3);
    for (size_t t = 0; t < 3; t++) {
        const jv *target = jat(targets, t);
        assert_int_equal(target->count, 1);
        const float *d = float_data(g, attribute(target, "POSITION"), "VEC3", &k);
        assert_int_equal(k, n);
        assert_deltas(d, shapes + 3 * n * t, b, 3 * (size_t)n);
        free((void *)d);
    }
    write_file("gltf_grid.glb", bytes, size);
    write_expect("gltf_grid", n, names, 3, 0, 0);
    glb_free(g, bytes);
    vebs_gltf_destroy(gltf);
    free(interleaved), free(shapes), free(b);
}

/* Normals: on a flat grid every normal is +z (the isolated vertex too, by the documented fallback);
 * a rigid rotation R turns them into R z exactly, so NORMAL deltas are R z - z; on a random bend
 * they are the brute-force area-weighted normals minus the base's. */
static void test_normals(void **state)
{
    (void)state;
    vebs_mesh *base = test_quad_grid(3, 3, 1);
    uint32_t n;
    double *b = test_positions(base, &n);
    uint32_t tri[3 * 18];
    CHECK_OK(vebs_mesh_copy_triangles(base, tri, 18));
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(NULL, base, NULL, &gltf));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1));
    int32_t on = 0;
    CHECK_OK(vebs_gltf_get_i32(gltf, VEBS_GLTF_NORMALS, &on));
    assert_int_equal(on, 1);

    const double axis[3] = {0.6, 0.0, 0.8}, angle = 0.7, z[3] = {0, 0, 1};
    double rz[3], *turned = malloc(3 * (size_t)n * sizeof *turned), *bent = malloc(3 * (size_t)n * sizeof *bent);
    rotate(axis, angle, z, rz);
    uint64_t rng = 11;
    for (uint32_t v = 0; v < n; v++) {
        rotate(axis, angle, b + 3 * v, turned + 3 * v);
        for (int c = 0; c < 3; c++)
            bent[3 * v + c] = b[3 * v + c] + (c == 2 ? 0.8 * (test_rand_uniform(&rng) - 0.5) : 0);
    }
    CHECK_OK(vebs_gltf_add_morph(gltf, "turn", turned, n, 24, VEBS_TYPE_FLOAT64));
    CHECK_OK(vebs_gltf_add_morph(gltf, "bend", bent, n, 24, VEBS_TYPE_FLOAT64));
    assert_int_equal(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 0), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "before the first morph target"));

    uint8_t *bytes;
    uint64_t size;
    glb *g = glb_read_memory(gltf, &bytes, &size);
    const jv *prim = jat(jmust(jat(jmust(&g->json, "meshes"), 0), "primitives"), 0);
    size_t k;
    const float *normal = float_data(g, attribute(jmust(prim, "attributes"), "NORMAL"), "VEC3", &k);
    assert_int_equal(k, n);
    for (size_t i = 0; i < 3 * (size_t)n; i++)
        assert_true(normal[i] == (float)z[i % 3]);
    const jv *targets = jmust(prim, "targets");
    const float *dn = float_data(g, attribute(jat(targets, 0), "NORMAL"), "VEC3", &k);
    for (uint32_t v = 0; v + 1 < n; v++) /* the isolated vertex keeps the base normal: delta 0 */
        for (int c = 0; c < 3; c++)
            assert_float_equal(dn[3 * v + c], rz[c] - z[c], 1e-6);
    for (int c = 0; c < 3; c++)
        assert_true(dn[3 * (n - 1) + c] == 0);
    free((void *)dn);
    double *base_normals = malloc(3 * (size_t)n * sizeof *base_normals);
    double *bent_normals = malloc(3 * (size_t)n * sizeof *bent_normals);
    for (uint32_t v = 0; v < n; v++)
        memcpy(base_normals + 3 * v, z, sizeof z);
    reference_normals(bent, n, tri, 18, base_normals, bent_normals);
    dn = float_data(g, attribute(jat(targets, 1), "NORMAL"), "VEC3", &k);
    assert_deltas(dn, bent_normals, base_normals, 3 * (size_t)n);
    free((void *)dn);
    const float *dp = float_data(g, attribute(jat(targets, 1), "POSITION"), "VEC3", &k);
    assert_deltas(dp, bent, b, 3 * (size_t)n);
    free((void *)dp);
    free((void *)normal);
    glb_free(g, bytes);
    vebs_gltf_destroy(gltf);
    vebs_mesh_destroy(base);
    free(b), free(turned), free(bent), free(base_normals), free(bent_normals);
}

/* Lines and animation; the file written to disk equals the one written to memory. This is the file
 * the viewer check opens (it has every feature). */
static void test_lines_and_animation(void **state)
{
    (void)state;
    vebs_mesh *base = test_quad_grid(6, 4, 0);
    uint32_t n;
    double *b = test_positions(base, &n);
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(NULL, base, "sheet", &gltf));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1));
    const char *names[2] = {"lift", "fold"};
    double *shape = malloc(3 * (size_t)n * sizeof *shape);
    for (uint32_t v = 0; v < n; v++) {
        memcpy(shape + 3 * v, b + 3 * v, 3 * sizeof *shape);
        shape[3 * v + 2] += 0.5 * b[3 * v] * b[3 * v] / 6.0; /* a parabolic lift in x */
    }
    CHECK_OK(vebs_gltf_add_morph(gltf, names[0], shape, n, 24, VEBS_TYPE_FLOAT64));
    for (uint32_t v = 0; v < n; v++)
        shape[3 * v + 2] = b[3 * v + 2] + fabs(b[3 * v + 1] - 2.0); /* a fold along y = 2 */
    CHECK_OK(vebs_gltf_add_morph(gltf, names[1], shape, n, 24, VEBS_TYPE_FLOAT64));
    /* Lines from each bottom-row vertex to the vertex above it two rows up. */
    uint32_t pairs[2 * 7];
    for (uint32_t x = 0; x <= 6; x++)
        pairs[2 * x] = x, pairs[2 * x + 1] = x + 2 * 7;
    CHECK_OK(vebs_gltf_set_lines(gltf, "virtual edges", pairs, 7));
    const double times[4] = {0, 0.5, 1.25, 2};
    const double weights[8] = {0, 0, 1, 0, 0.5, 0.5, 0, 1};
    CHECK_OK(vebs_gltf_set_animation(gltf, "performance", times, 4, weights, 2));

    uint8_t *bytes;
    uint64_t size;
    glb *g = glb_read_memory(gltf, &bytes, &size);
    /* The lines are a node and a mesh of their own (clients import them as an object of their own). */
    const jv *meshes = jmust(&g->json, "meshes"), *nodes = jmust(&g->json, "nodes");
    assert_int_equal(meshes->count, 2);
    assert_int_equal(nodes->count, 2);
    assert_int_equal(jindex(jat(nodes, 1), "mesh"), 1);
    assert_int_equal(jmust(jat(jmust(&g->json, "scenes"), 0), "nodes")->count, 2);
    assert_int_equal(jmust(jat(meshes, 0), "primitives")->count, 1);
    assert_int_equal(jmust(jat(meshes, 1), "primitives")->count, 1);
    assert_string_equal(jmust(jat(meshes, 1), "name")->string, "virtual edges");
    const jv *tris = jat(jmust(jat(meshes, 0), "primitives"), 0), *lines = jat(jmust(jat(meshes, 1), "primitives"), 0);
    assert_int_equal(jindex(lines, "mode"), 1);
    assert_string_equal(jmust(jmust(lines, "extras"), "name")->string, "virtual edges");
    /* Same vertices and the same morph targets (the spec requires equal target counts). */
    assert_int_equal(jindex(jmust(lines, "attributes"), "POSITION"), jindex(jmust(tris, "attributes"), "POSITION"));
    const jv *lt = jmust(lines, "targets"), *tt = jmust(tris, "targets");
    assert_int_equal(lt->count, tt->count);
    for (size_t t = 0; t < lt->count; t++)
        assert_int_equal(jindex(jat(lt, t), "POSITION"), jindex(jat(tt, t), "POSITION"));
    size_t k;
    uint32_t *line_indices = index_data(g, jindex(lines, "indices"), &k);
    assert_int_equal(k, 14);
    assert_memory_equal(line_indices, pairs, sizeof pairs);
    free(line_indices);

    const jv *animation = jat(jmust(&g->json, "animations"), 0);
    assert_string_equal(jmust(animation, "name")->string, "performance");
    const jv *sampler = jat(jmust(animation, "samplers"), 0);
    assert_string_equal(jmust(sampler, "interpolation")->string, "LINEAR");
    /* One channel per node, face and lines, on the one sampler. */
    assert_int_equal(jmust(animation, "channels")->count, 2);
    for (size_t c = 0; c < 2; c++) {
        const jv *channel = jat(jmust(animation, "channels"), c);
        assert_int_equal(jindex(channel, "sampler"), 0);
        assert_int_equal(jindex(jmust(channel, "target"), "node"), c);
        assert_string_equal(jmust(jmust(channel, "target"), "path")->string, "weights");
    }
    const float *t = float_data(g, jindex(sampler, "input"), "SCALAR", &k);
    assert_int_equal(k, 4);
    for (size_t i = 0; i < 4; i++)
        assert_true(t[i] == (float)times[i]);
    const float *w = float_data(g, jindex(sampler, "output"), "SCALAR", &k);
    assert_int_equal(k, 8);
    for (size_t i = 0; i < 8; i++)
        assert_true(w[i] == (float)weights[i]);
    free((void *)t), free((void *)w);

    char *path = test_tmp_path("gltf_sheet.glb");
    CHECK_OK(vebs_gltf_write(gltf, path));
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    uint8_t *file = malloc(size + 1);
    assert_int_equal(fread(file, 1, size + 1, f), size);
    fclose(f);
    assert_memory_equal(file, bytes, size);
    free(file), free(path);
    write_expect("gltf_sheet", n, names, 2, 7, 4);
    glb_free(g, bytes);
    vebs_gltf_destroy(gltf);
    vebs_mesh_destroy(base);
    free(b), free(shape);
}

/* A strip of two quads whose middle column (vertices 1 and 4) is on a uv seam: the left quad maps it
 * to u = 0.5, the right quad to u = 0.25 (vt 5 and 6). Vertex 6 is isolated (no face). */
static const char SEAM_OBJ[] = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nv 5 5 5\n"
                               "vt 0 0\nvt 0.5 0\nvt 0 1\nvt 0.5 1\nvt 0.25 0\nvt 0.25 1\nvt 0.75 0\nvt 0.75 1\n"
                               "f 1/1 2/2 5/4 4/3\nf 2/5 3/7 6/8 5/6\n";
/* The same, as the reference: per face corner its vertex and vt (0-based). */
static const uint32_t SEAM_CORNER_VERTEX[8] = {0, 1, 4, 3, 1, 2, 5, 4};
static const uint32_t SEAM_CORNER_UV[8] = {0, 1, 3, 2, 4, 6, 7, 5};
static const double SEAM_UV[8][2] = {{0, 0}, {0.5, 0}, {0, 1}, {0.5, 1}, {0.25, 0}, {0.25, 1}, {0.75, 0}, {0.75, 1}};

/* TEXCOORD_0 from an OBJ's vt with seam vertices split, the vertex map, the unit (centimetres written
 * in metres) and sparse morph targets, all read back with the test's own GLB parser. */
static void test_texcoords_unit_sparse(void **state)
{
    (void)state;
    char *path = test_tmp_path("gltf_seam.obj");
    write_file("gltf_seam.obj", SEAM_OBJ, sizeof SEAM_OBJ - 1);
    vebs_mesh *base = test_load_obj(path);
    uint32_t n;
    double *b = test_positions(base, &n);
    assert_int_equal(n, 7);
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(NULL, base, "seam", &gltf));
    CHECK_OK(vebs_gltf_set_f64(gltf, VEBS_GLTF_UNIT_SCALE, 0.01));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_SPARSE, 1));
    CHECK_OK(vebs_gltf_set_f64(gltf, VEBS_GLTF_SPARSE_TOLERANCE, 1e-4)); /* metres: 0.01 cm */
    CHECK_OK(vebs_gltf_set_texcoords_obj(gltf, path));
    /* The reference split: the distinct (vertex, vt) of the corners sorted, plus the isolated vertex. */
    uint32_t ref_vertex[16], ref_uv[16], ref_count = 0;
    for (uint32_t v = 0; v < n; v++) {
        uint32_t first = ref_count;
        for (uint32_t uv = 0; uv < 8; uv++)
            for (uint32_t k = 0; k < 8; k++)
                if (SEAM_CORNER_VERTEX[k] == v && SEAM_CORNER_UV[k] == uv) {
                    ref_vertex[ref_count] = v, ref_uv[ref_count++] = uv;
                    break;
                }
        if (ref_count == first)
            ref_vertex[ref_count] = v, ref_uv[ref_count++] = UINT32_MAX;
    }
    assert_int_equal(ref_count, 9); /* 7 vertices, 2 of them on the seam */
    int32_t count = 0;
    CHECK_OK(vebs_gltf_get_i32(gltf, VEBS_GLTF_VERTEX_COUNT, &count));
    assert_int_equal(count, ref_count);
    uint32_t map[16];
    assert_int_equal(vebs_gltf_copy_vertex_map(gltf, map, 8), VEBS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(vebs_gltf_copy_vertex_map(gltf, map, 16));
    assert_memory_equal(map, ref_vertex, ref_count * sizeof *map);

    /* "corner": only vertex 0 moves (by 1 cm along z); "still": nothing moves beyond the tolerance;
     * "all": every vertex moves. */
    double *shape = malloc(3 * (size_t)n * sizeof *shape);
    memcpy(shape, b, 3 * (size_t)n * sizeof *shape);
    shape[2] += 1.0;
    shape[3 * 5 + 0] += 0.005; /* 0.05 mm: within the tolerance */
    CHECK_OK(vebs_gltf_add_morph(gltf, "corner", shape, n, 24, VEBS_TYPE_FLOAT64));
    assert_int_equal(vebs_gltf_set_f64(gltf, VEBS_GLTF_UNIT_SCALE, 1.0), VEBS_ERROR_INVALID_ARGUMENT);
    memcpy(shape, b, 3 * (size_t)n * sizeof *shape);
    CHECK_OK(vebs_gltf_add_morph(gltf, "still", shape, n, 24, VEBS_TYPE_FLOAT64));
    for (uint32_t v = 0; v < n; v++)
        shape[3 * v + 1] = b[3 * v + 1] + 0.5 * v;
    CHECK_OK(vebs_gltf_add_morph(gltf, "all", shape, n, 24, VEBS_TYPE_FLOAT64));

    uint8_t *bytes;
    uint64_t size;
    glb *g = glb_read_memory(gltf, &bytes, &size);
    write_file("gltf_seam.glb", bytes, size);
    static const char *const seam_names[3] = {"corner", "still", "all"};
    write_expect("gltf_seam", ref_count, seam_names, 3, 0, 0);
    const jv *prim = jat(jmust(jat(jmust(&g->json, "meshes"), 0), "primitives"), 0);
    const jv *attributes = jmust(prim, "attributes");
    size_t k;
    const float *pos = float_data(g, attribute(attributes, "POSITION"), "VEC3", &k);
    assert_int_equal(k, ref_count);
    const float *uv = float_data(g, attribute(attributes, "TEXCOORD_0"), "VEC2", &k);
    assert_int_equal(k, ref_count);
    for (uint32_t i = 0; i < ref_count; i++) {
        for (int c = 0; c < 3; c++) /* metres: the OBJ's centimetres times 0.01 */
            assert_true(pos[3 * i + c] == (float)(b[3 * ref_vertex[i] + c] * 0.01));
        double u = ref_uv[i] == UINT32_MAX ? 0 : SEAM_UV[ref_uv[i]][0];
        double v = ref_uv[i] == UINT32_MAX ? 0 : 1 - SEAM_UV[ref_uv[i]][1]; /* glTF's v runs down */
        assert_true(uv[2 * i] == (float)u && uv[2 * i + 1] == (float)v);
    }
    /* Every triangle corner is the copy of its vertex with the corner's vt (the fan of each quad). */
    uint32_t *tri = index_data(g, jindex(prim, "indices"), &k);
    assert_int_equal(k, 12);
    static const uint32_t fan[12] = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7}; /* face corners of each triangle */
    for (size_t c = 0; c < 12; c++) {
        assert_int_equal(ref_vertex[tri[c]], SEAM_CORNER_VERTEX[fan[c]]);
        assert_int_equal(ref_uv[tri[c]], SEAM_CORNER_UV[fan[c]]);
    }
    free(tri);
    const jv *targets = jmust(prim, "targets");
    const jv *corner = jat(jmust(&g->json, "accessors"), attribute(jat(targets, 0), "POSITION"));
    assert_int_equal(jindex(jmust(corner, "sparse"), "count"), 1); /* vertex 0, which has one copy */
    assert_null(jget(corner, "bufferView"));
    const jv *still = jat(jmust(&g->json, "accessors"), attribute(jat(targets, 1), "POSITION"));
    assert_null(jget(still, "bufferView")); /* all zeros: no data at all */
    assert_null(jget(still, "sparse"));
    const jv *all = jat(jmust(&g->json, "accessors"), attribute(jat(targets, 2), "POSITION"));
    assert_non_null(jget(all, "bufferView"));
    assert_null(jget(all, "sparse"));
    for (size_t t = 0; t < 3; t++) {
        const float *d = float_data(g, attribute(jat(targets, t), "POSITION"), "VEC3", &k);
        assert_int_equal(k, ref_count);
        for (uint32_t i = 0; i < ref_count; i++) {
            uint32_t v = ref_vertex[i];
            double expect[3] = {0, 0, 0};
            if (t == 0 && v == 0)
                expect[2] = 0.01;
            if (t == 2)
                expect[1] = 0.005 * v;
            for (int c = 0; c < 3; c++)
                assert_true(d[3 * i + c] == (float)expect[c]);
        }
        free((void *)d);
    }
    free((void *)pos), free((void *)uv);
    glb_free(g, bytes);

    /* Checked inputs: corners that are not the base's, a uv index out of range, an OBJ without vt. */
    double uvs[2] = {0, 0};
    uint32_t corner_uvs[8] = {0};
    assert_int_equal(vebs_gltf_set_texcoords(gltf, uvs, 1, corner_uvs, 7), VEBS_ERROR_MISMATCH);
    corner_uvs[3] = 1;
    assert_int_equal(vebs_gltf_set_texcoords(gltf, uvs, 1, corner_uvs, 8), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "corner 3 references uv 1"));
    CHECK_OK(vebs_gltf_get_i32(gltf, VEBS_GLTF_VERTEX_COUNT, &count));
    assert_int_equal(count, ref_count); /* unchanged by the failed calls */
    static const char NO_VT[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    write_file("gltf_no_vt.obj", NO_VT, sizeof NO_VT - 1);
    char *no_vt = test_tmp_path("gltf_no_vt.obj");
    assert_int_equal(vebs_gltf_set_texcoords_obj(gltf, no_vt), VEBS_ERROR_EMPTY);
    free(no_vt);
    static const char OTHER[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n";
    write_file("gltf_other.obj", OTHER, sizeof OTHER - 1);
    char *other = test_tmp_path("gltf_other.obj");
    assert_int_equal(vebs_gltf_set_texcoords_obj(gltf, other), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "has 3 face corners, but the base mesh has 8"));
    remove(other);
    free(other);
    CHECK_OK(vebs_gltf_set_texcoords(gltf, NULL, 0, NULL, 0)); /* removes them */
    CHECK_OK(vebs_gltf_get_i32(gltf, VEBS_GLTF_VERTEX_COUNT, &count));
    assert_int_equal(count, n);
    vebs_gltf_destroy(gltf);
    vebs_mesh_destroy(base);
    free(b), free(shape), free(path);
}

/* KHR_mesh_quantization: the node scale S is the largest |coordinate| of the base and the deltas (in
 * metres), the base is stored as float divided by S, and a client's reading of each quantized delta
 * (q / 32767 times S) lies within half a step (S / 65534) of the delta; sparse leaves out the vertices
 * whose delta rounds to 0. Read back with the test's own parser and dequantization. */
static void test_quantization(void **state)
{
    (void)state;
    vebs_mesh *base = test_quad_grid(6, 4, 0);
    uint32_t n;
    double *b = test_positions(base, &n);
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(NULL, base, "quantized", &gltf));
    CHECK_OK(vebs_gltf_set_f64(gltf, VEBS_GLTF_UNIT_SCALE, 0.01));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_QUANTIZE, 1));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_SPARSE, 1));
    double *shape = malloc(3 * (size_t)n * sizeof *shape);
    for (uint32_t v = 0; v < n; v++) { /* a bump over x < 2 (cm); elsewhere a move far below a step */
        memcpy(shape + 3 * v, b + 3 * v, 3 * sizeof *shape);
        shape[3 * v + 2] += b[3 * v] < 2 ? 0.3 * (2 - b[3 * v]) * (1 + 0.1 * b[3 * v + 1]) : 1e-9;
    }
    CHECK_OK(vebs_gltf_add_morph(gltf, "bump", shape, n, 24, VEBS_TYPE_FLOAT64));
    double largest = 0; /* the reference S */
    for (uint32_t i = 0; i < 3 * n; i++)
        largest = fmax(largest, fmax(fabs(b[i] * 0.01), fabs((double)(float)((shape[i] - b[i]) * 0.01))));
    double S = (double)(float)largest;

    uint8_t *bytes;
    uint64_t size;
    glb *g = glb_read_memory(gltf, &bytes, &size);
    write_file("gltf_quantized.glb", bytes, size);
    static const char *const quantized_names[1] = {"bump"};
    write_expect("gltf_quantized", n, quantized_names, 1, 0, 0);
    const jv *required = jmust(&g->json, "extensionsRequired");
    assert_int_equal(required->count, 1);
    assert_string_equal(jat(required, 0)->string, "KHR_mesh_quantization");
    const jv *scale = jmust(jat(jmust(&g->json, "nodes"), 0), "scale");
    for (size_t c = 0; c < 3; c++)
        assert_true(jat(scale, c)->number == S);
    const jv *prim = jat(jmust(jat(jmust(&g->json, "meshes"), 0), "primitives"), 0);
    size_t k;
    const float *pos = float_data(g, attribute(jmust(prim, "attributes"), "POSITION"), "VEC3", &k);
    assert_int_equal(k, n);
    for (uint32_t i = 0; i < 3 * n; i++)
        assert_true(fabs(pos[i] * S - b[i] * 0.01) <= 1e-7 * S);
    const jv *target = jat(jmust(prim, "targets"), 0);
    const jv *accessor = jat(jmust(&g->json, "accessors"), attribute(target, "POSITION"));
    assert_int_equal((int)jnum(accessor, "componentType"), 5122);
    uint32_t moving = 0;
    for (uint32_t v = 0; v < n; v++)
        moving += b[3 * v] < 2;
    assert_int_equal(jindex(jmust(accessor, "sparse"), "count"), moving);
    const float *d = float_data(g, attribute(target, "POSITION"), "VEC3", &k);
    for (uint32_t i = 0; i < 3 * n; i++) {
        double delta = (shape[i] - b[i]) * 0.01;
        assert_true(fabs(d[i] * S - delta) <= S / 65534 * (1 + 1e-6));
    }
    const jv *normal = jat(jmust(&g->json, "accessors"), attribute(target, "NORMAL"));
    assert_int_equal((int)jnum(normal, "componentType"), 5120); /* the bump turns normals by less than 90 degrees */
    free((void *)pos), free((void *)d);
    glb_free(g, bytes);
    vebs_gltf_destroy(gltf);
    vebs_mesh_destroy(base);
    free(b), free(shape);
}

/* Every precondition is checked and reported; a failed call changes nothing. */
static void test_errors(void **state)
{
    (void)state;
    vebs_mesh *base = test_quad_grid(2, 2, 0), *small = test_quad_grid(1, 1, 0);
    uint32_t n;
    double *b = test_positions(base, &n);
    vebs_gltf *gltf = (vebs_gltf *)0x1;
    assert_int_equal(vebs_gltf_create(NULL, NULL, NULL, &gltf), VEBS_ERROR_INVALID_ARGUMENT);
    assert_null(gltf);
    assert_int_equal(vebs_gltf_create(NULL, base, "bad \xff name", &gltf), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "byte 4"));
    double huge[9] = {0, 0, 0, 1, 0, 0, 0, 1e300, 0};
    const uint32_t one[3] = {0, 1, 2};
    vebs_mesh *far = NULL;
    CHECK_OK(vebs_mesh_create(NULL, huge, 3, 24, VEBS_TYPE_FLOAT64, one, 1, 12, &far));
    assert_int_equal(vebs_gltf_create(NULL, far, NULL, &gltf), VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 2"));
    vebs_mesh_destroy(far);
    CHECK_OK(vebs_gltf_create(NULL, base, NULL, &gltf));

    assert_int_equal(vebs_gltf_add_morph(gltf, "a", b, n - 1, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH);
    assert_non_null(strstr(vebs_last_error_message(), "has 8 vertices, but the base mesh has 9"));
    assert_int_equal(vebs_gltf_add_morph(gltf, "a", b, n, 16, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_add_morph(gltf, "", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_add_morph(gltf, "\xc0\xaf", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_add_morph(gltf, "\xed\xa0\x80", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    b[7] = NAN;
    assert_int_equal(vebs_gltf_add_morph(gltf, "a", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "vertex 2"));
    b[7] = 1e300;
    assert_int_equal(vebs_gltf_add_morph(gltf, "a", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_NON_FINITE);
    b[7] = 0;
    CHECK_OK(vebs_gltf_add_morph(gltf, "a", b, n, 24, VEBS_TYPE_FLOAT64));
    assert_int_equal(vebs_gltf_add_morph(gltf, "a", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "morph target 0 is already named 'a'"));
    CHECK_OK(vebs_gltf_add_morph(gltf, "b", b, n, 24, VEBS_TYPE_FLOAT64));

    const uint32_t out_of_range[4] = {0, 1, 2, 9}, self[2] = {3, 3};
    assert_int_equal(vebs_gltf_set_lines(gltf, "ve", out_of_range, 2), VEBS_ERROR_OUT_OF_RANGE);
    assert_non_null(strstr(vebs_last_error_message(), "line 1 references vertex 9, but the mesh has 9 vertices"));
    assert_int_equal(vebs_gltf_set_lines(gltf, "ve", self, 1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_set_lines(gltf, NULL, out_of_range, 1), VEBS_ERROR_INVALID_ARGUMENT);

    const double times[3] = {0, 1, 1}, bad_times[2] = {-1, 1}, weights[6] = {0, 1, 0, 1, 0, 1};
    const double close_times[2] = {1, 1 + 1e-12};
    assert_int_equal(vebs_gltf_set_animation(gltf, "x", times, 3, weights, 2), VEBS_ERROR_INVALID_ARGUMENT);
    assert_non_null(strstr(vebs_last_error_message(), "frame 2's time"));
    assert_int_equal(vebs_gltf_set_animation(gltf, "x", close_times, 2, weights, 2), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_set_animation(gltf, "x", bad_times, 2, weights, 2), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_set_animation(gltf, "x", times, 2, weights, 3), VEBS_ERROR_MISMATCH);
    const double nan_weights[4] = {0, 1, NAN, 0};
    assert_int_equal(vebs_gltf_set_animation(gltf, "x", times, 2, nan_weights, 2), VEBS_ERROR_NON_FINITE);
    assert_non_null(strstr(vebs_last_error_message(), "frame 1's weight 0"));
    CHECK_OK(vebs_gltf_set_animation(gltf, "x", times, 2, weights, 2));
    assert_int_equal(vebs_gltf_add_morph(gltf, "c", b, n, 24, VEBS_TYPE_FLOAT64), VEBS_ERROR_MISMATCH);
    assert_int_equal(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_set_i32(gltf, 999, 1), VEBS_ERROR_UNKNOWN_KEY);
    int32_t value;
    assert_int_equal(vebs_gltf_get_i32(gltf, 999, &value), VEBS_ERROR_UNKNOWN_KEY);
    assert_int_equal(vebs_gltf_get_i32(gltf, VEBS_GLTF_MORPH_COUNT, NULL), VEBS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(vebs_gltf_get_i32(gltf, VEBS_GLTF_MORPH_COUNT, &value));
    assert_int_equal(value, 2); /* the failed add changed nothing */

    uint64_t size = 0;
    CHECK_OK(vebs_gltf_write_memory(gltf, NULL, 0, &size));
    uint8_t *bytes = malloc(size);
    uint64_t reported = 0;
    assert_int_equal(vebs_gltf_write_memory(gltf, bytes, size - 1, &reported), VEBS_ERROR_BUFFER_TOO_SMALL);
    assert_int_equal(reported, size);
    assert_int_equal(vebs_gltf_write_memory(gltf, NULL, 5, &reported), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs_gltf_write(gltf, "/nonexistent-folder/x.glb"), VEBS_ERROR_IO);
    /* Removing the animation and lines (count 0) restores the plainer file. */
    CHECK_OK(vebs_gltf_set_animation(gltf, NULL, NULL, 0, NULL, 0));
    CHECK_OK(vebs_gltf_add_morph(gltf, "c", b, n, 24, VEBS_TYPE_FLOAT64));
    free(bytes);
    vebs_gltf_destroy(gltf);
    vebs_gltf_destroy(NULL);

    /* The builder may outlive its context's host reference and its mesh. */
    vebs_context *ctx = NULL;
    CHECK_OK(vebs_context_create(&ctx));
    CHECK_OK(vebs_gltf_create(ctx, small, NULL, &gltf));
    vebs_context_destroy(ctx);
    vebs_mesh_destroy(small);
    CHECK_OK(vebs_gltf_write_memory(gltf, NULL, 0, &size));
    vebs_gltf_destroy(gltf);
    vebs_mesh_destroy(base);
    free(b);
}

/* An allocator that fails its n-th request and counts what is outstanding. */
typedef struct {
    long calls, fail_at, outstanding;
} failing;

static void *failing_malloc(void *user, uint64_t size)
{
    failing *f = user;
    if (f->calls++ == f->fail_at)
        return NULL;
    void *p = malloc(size);
    f->outstanding += p != NULL;
    return p;
}

static void *failing_realloc(void *user, void *pointer, uint64_t size)
{
    failing *f = user;
    if (f->calls++ == f->fail_at)
        return NULL;
    void *p = realloc(pointer, size);
    f->outstanding += p != NULL && pointer == NULL;
    return p;
}

static void failing_free(void *user, void *pointer)
{
    failing *f = user;
    f->outstanding -= pointer != NULL;
    free(pointer);
}

/* Every allocation of the builder and the writers fails in turn: each failure is reported as
 * VEBS_ERROR_OUT_OF_MEMORY by the call that made it, and nothing leaks. */
static void test_allocation_failures(void **state)
{
    (void)state;
    vebs_mesh *base = test_quad_grid(3, 2, 0);
    uint32_t n;
    double *b = test_positions(base, &n);
    const uint32_t pairs[4] = {0, 5, 2, 9};
    const double times[2] = {0, 1}, weights[4] = {0, 1, 1, 0};
    char *path = test_tmp_path("gltf_allocation.glb");
    uint8_t *buffer = NULL;
    /* Variant 1 also splits seams (a uv per corner parity), and writes sparse and quantized. */
    int64_t corner_count = 0;
    CHECK_OK(vebs_mesh_get_i64(base, VEBS_MESH_POLYGON_INDEX_COUNT, &corner_count));
    uint32_t *corner_uvs = malloc((size_t)corner_count * sizeof *corner_uvs);
    for (int64_t c = 0; c < corner_count; c++)
        corner_uvs[c] = (uint32_t)(c % 2);
    const double uvs[4] = {0, 0, 1, 1};
    for (int variant = 0; variant < 2; variant++) {
    int completed = 0;
    for (long k = 0; !completed; k++) {
        failing f = {0, k, 0};
        vebs_context *ctx = NULL;
        CHECK_OK(vebs_context_create(&ctx));
        CHECK_OK(vebs_context_set_allocator(ctx, failing_malloc, failing_realloc, failing_free, &f));
        vebs_gltf *gltf = NULL;
        uint64_t size = 0;
        int32_t status = vebs_gltf_create(ctx, base, "grid", &gltf);
        if (status == VEBS_OK)
            status = vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1);
        if (status == VEBS_OK && variant)
            status = vebs_gltf_set_texcoords(gltf, uvs, 2, corner_uvs, (uint64_t)corner_count);
        if (status == VEBS_OK && variant)
            status = vebs_gltf_set_i32(gltf, VEBS_GLTF_SPARSE, 1);
        if (status == VEBS_OK && variant)
            status = vebs_gltf_set_i32(gltf, VEBS_GLTF_QUANTIZE, 1);
        for (int m = 0; m < 2 && status == VEBS_OK; m++)
            status = vebs_gltf_add_morph(gltf, m ? "b" : "a", b, n, 24, VEBS_TYPE_FLOAT64);
        if (status == VEBS_OK)
            status = vebs_gltf_set_lines(gltf, "virtual edges", pairs, 2);
        if (status == VEBS_OK)
            status = vebs_gltf_set_animation(gltf, "performance", times, 2, weights, 2);
        if (status == VEBS_OK)
            status = vebs_gltf_write_memory(gltf, NULL, 0, &size);
        if (status == VEBS_OK) {
            buffer = realloc(buffer, size);
            status = vebs_gltf_write_memory(gltf, buffer, size, &size);
        }
        if (status == VEBS_OK)
            status = vebs_gltf_write(gltf, path);
        if (status != VEBS_OK) {
            assert_int_equal(status, VEBS_ERROR_OUT_OF_MEMORY);
            assert_true(f.calls > k); /* it failed because an allocation did */
        }
        completed = status == VEBS_OK;
        vebs_gltf_destroy(gltf);
        vebs_context_destroy(ctx);
        assert_int_equal(f.outstanding, 0);
    }
    }
    free(corner_uvs);
    remove(path); /* the scratch folder holds only the files meant for the client checks */
    free(buffer), free(path), free(b);
    vebs_mesh_destroy(base);
}

/* The ICT neutral (quads, triangulated by the library, 56 components) with a few template shapes,
 * including PupilDilate_L whose pupil rings collapse to zero area (normals must stay finite and unit). */
static void test_ict(void **state)
{
    (void)state;
    test_require_ict();
    static const char *const names[] = {"jawOpen", "mouthPucker", "eyeBlink_L", "mouthSmile_L", "PupilDilate_L"};
    enum { SHAPES = sizeof names / sizeof names[0] };
    char *path = test_ict_path("FaceXModel/generic_neutral_mesh.obj");
    vebs_mesh *base = test_load_obj(path);
    free(path);
    uint32_t n;
    double *b = test_positions(base, &n);
    int64_t t = 0;
    CHECK_OK(vebs_mesh_get_i64(base, VEBS_MESH_TRIANGLE_COUNT, &t));
    uint32_t *tri = malloc(3 * (size_t)t * sizeof *tri);
    CHECK_OK(vebs_mesh_copy_triangles(base, tri, (uint32_t)t));
    vebs_gltf *gltf = NULL;
    CHECK_OK(vebs_gltf_create(NULL, base, "ict_neutral", &gltf));
    CHECK_OK(vebs_gltf_set_i32(gltf, VEBS_GLTF_NORMALS, 1));
    double *shapes[SHAPES];
    for (int s = 0; s < SHAPES; s++) {
        char file[64];
        snprintf(file, sizeof file, "FaceXModel/%s.obj", names[s]);
        path = test_ict_path(file);
        vebs_mesh *shape = test_load_obj(path);
        free(path);
        shapes[s] = test_positions(shape, NULL);
        vebs_mesh_destroy(shape);
        CHECK_OK(vebs_gltf_add_morph(gltf, names[s], shapes[s], n, 24, VEBS_TYPE_FLOAT64));
    }
    /* Lines: the neutral's virtual edges (detection with the estimated tau_d, thinned to 0.8 cm). */
    vebs_vedges *ve = NULL;
    double tau_d = 0;
    int64_t edge_count = 0;
    CHECK_OK(vebs_vedges_create(NULL, base, &ve));
    CHECK_OK(vebs_vedges_estimate_tau_d_auto(base, &tau_d));
    CHECK_OK(vebs_vedges_set_f64(ve, VEBS_VE_TAU_D, tau_d));
    CHECK_OK(vebs_vedges_detect(ve));
    CHECK_OK(vebs_vedges_thin(ve, 0.8));
    CHECK_OK(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &edge_count));
    assert_true(edge_count > 0);
    uint32_t *pairs = malloc(2 * (size_t)edge_count * sizeof *pairs);
    CHECK_OK(vebs_vedges_copy_pairs(ve, pairs, (uint32_t)edge_count));
    vebs_vedges_destroy(ve);
    CHECK_OK(vebs_gltf_set_lines(gltf, "virtual edges", pairs, (uint32_t)edge_count));
    uint8_t *bytes;
    uint64_t size;
    glb *g = glb_read_memory(gltf, &bytes, &size);
    const jv *prim = jat(jmust(jat(jmust(&g->json, "meshes"), 0), "primitives"), 0);
    size_t k;
    uint32_t *indices = index_data(g, jindex(prim, "indices"), &k);
    assert_int_equal(k, 3 * (size_t)t);
    assert_memory_equal(indices, tri, 3 * (size_t)t * sizeof *tri);
    free(indices);
    const float *normal = float_data(g, attribute(jmust(prim, "attributes"), "NORMAL"), "VEC3", &k);
    assert_int_equal(k, n);
    for (uint32_t v = 0; v < n; v++) {
        const float *q = normal + 3 * v;
        assert_float_equal(sqrt((double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2]), 1.0, 1e-6);
    }
    const jv *targets = jmust(prim, "targets");
    assert_int_equal(targets->count, SHAPES);
    for (int s = 0; s < SHAPES; s++) {
        const float *d = float_data(g, attribute(jat(targets, s), "POSITION"), "VEC3", &k);
        assert_int_equal(k, n);
        assert_deltas(d, shapes[s], b, 3 * (size_t)n);
        free((void *)d);
        const float *dn = float_data(g, attribute(jat(targets, s), "NORMAL"), "VEC3", &k);
        for (uint32_t v = 0; v < n; v++) {
            double m[3] = {(double)normal[3 * v] + dn[3 * v], (double)normal[3 * v + 1] + dn[3 * v + 1],
                           (double)normal[3 * v + 2] + dn[3 * v + 2]};
            assert_float_equal(sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]), 1.0, 1e-5);
        }
        free((void *)dn);
    }
    free((void *)normal);
    const jv *lines = jat(jmust(jat(jmust(&g->json, "meshes"), 1), "primitives"), 0);
    uint32_t *line_indices = index_data(g, jindex(lines, "indices"), &k);
    assert_int_equal(k, 2 * (size_t)edge_count);
    assert_memory_equal(line_indices, pairs, 2 * (size_t)edge_count * sizeof *pairs);
    free(line_indices);
    write_file("gltf_ict.glb", bytes, size);
    write_expect("gltf_ict", n, names, SHAPES, (uint32_t)edge_count, 0);
    write_report_fixture("gltf_ict", b, n, tri, (uint32_t)t, names[0]);
    glb_free(g, bytes);
    vebs_gltf_destroy(gltf);
    vebs_mesh_destroy(base);
    for (int s = 0; s < SHAPES; s++)
        free(shapes[s]);
    free(b), free(tri), free(pairs);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_morph_targets),
        cmocka_unit_test(test_normals),
        cmocka_unit_test(test_lines_and_animation),
        cmocka_unit_test(test_texcoords_unit_sparse),
        cmocka_unit_test(test_quantization),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_allocation_failures),
        cmocka_unit_test(test_ict),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
