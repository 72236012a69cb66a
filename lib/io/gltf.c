/* glTF 2.0 export as GLB (the binary container of glTF 2.0, section "Binary glTF Layout" of the
 * specification): a 12-byte header, a JSON chunk describing the scene, and a BIN chunk holding the
 * arrays the JSON's accessors point into. The JSON is built and dumped by jansson.
 *
 * What is written, accessor by accessor (one bufferView each, in this order, all 4-byte aligned):
 *   base POSITION (float VEC3, with min/max), base NORMAL (when normals are on), triangle indices
 *   (uint32), line indices (uint32, when lines are set), then per morph target its POSITION deltas
 *   (float VEC3, with min/max) and NORMAL deltas (when normals are on), then the animation's times
 *   (float, with min/max) and weights (float, frame_count * morph_count).
 * One node holds one mesh with one triangle primitive (the library's triangulation of the host's
 * polygons, in the library's triangle order, so reports that name triangles refer to the file's) and
 * optionally a LINES primitive on the same vertices and morph targets (the spec requires every
 * primitive of a mesh to have the same morph targets). Target names go in mesh.extras.targetNames. */
#include "io/gltf.h"
#include "io/gltf_json.h"

#include "base/params.h"
#include "base/text.h"
#include "base/utf8.h"
#include "geometry/normals.h"

#include <float.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define GLB_MAGIC 0x46546C67u      /* "glTF" little-endian */
#define GLB_VERSION 2u
#define GLB_CHUNK_JSON 0x4E4F534Au /* "JSON" */
#define GLB_CHUNK_BIN 0x004E4942u  /* "BIN\0" */
#define GL_BYTE 5120
#define GL_SHORT 5122
#define GL_UNSIGNED_INT 5125
#define GL_FLOAT 5126
#define GL_LINES 1
#define GL_TRIANGLES 4

/* ---------------------------------------------------------------------------------------------- */
/* Checks on host input                                                                            */
/* ---------------------------------------------------------------------------------------------- */

/* Byte offset of the first invalid UTF-8 sequence in s (JSON text must be Unicode), or -1 when all
 * of s is valid. */
static long utf8_error_offset(const char *s)
{
    const unsigned char *p = (const unsigned char *)s;
    size_t n = strlen(s), i = 0, k;
    while (i < n && (k = vebs__utf8_length(p + i, n - i)) > 0)
        i += k;
    return i == n ? -1 : (long)i;
}

/* A copy of a name for the JSON: non-empty valid UTF-8. `what` names it in messages. */
static int32_t copy_name(vebs_context *ctx, const char *name, const char *what, char **out)
{
    if (name[0] == '\0')
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s is empty", what);
    long bad = utf8_error_offset(name);
    if (bad >= 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s is not valid UTF-8 (byte %ld)", what, bad);
    size_t n = strlen(name) + 1;
    *out = vebs__malloc(ctx, n);
    if (*out == NULL)
        return vebs__out_of_memory(what);
    memcpy(*out, name, n);
    return VEBS_OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Normals                                                                                         */
/* ---------------------------------------------------------------------------------------------- */

/* Area-weighted unit vertex normals: n_v = N_v / |N_v| with N_v the sum vebs__vertex_normals gives
 * (geometry/normals.h: each triangle around v counts by its area). Where N_v vanishes (an isolated
 * vertex, or only collapsed triangles around it) the normal is taken from `fallback` (the base
 * mesh's normals) or, without one, +z: glTF requires unit normals. */
static void vertex_normals(const vebs__topology *t, const double *p, const double *fallback, double *out)
{
    vebs__vertex_normals(p, t->vertex_count, t->triangles, t->triangle_count, out);
    for (uint32_t v = 0; v < t->vertex_count; v++) {
        double *n = out + 3 * (size_t)v;
        double length = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (length > 1e-300) {
            n[0] /= length, n[1] /= length, n[2] /= length;
        } else if (fallback) {
            memcpy(n, fallback + 3 * (size_t)v, 3 * sizeof *n);
        } else {
            n[0] = 0, n[1] = 0, n[2] = 1;
        }
    }
}

/* ---------------------------------------------------------------------------------------------- */
/* The builder                                                                                     */
/* ---------------------------------------------------------------------------------------------- */

VEBS_API int32_t vebs_gltf_create(vebs_context *ctx, const vebs_mesh *base, const char *name,
                                  vebs_gltf **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(base);
    uint32_t n = base->topo->vertex_count;
    for (size_t i = 0; i < 3 * (size_t)n; i++)
        if (fabs(base->positions[i]) > FLT_MAX)
            return vebs__fail(VEBS_ERROR_NON_FINITE,
                              "vebs_gltf_create: vertex %zu coordinate %c = %g is beyond the range of float, "
                              "which glTF stores", i / 3, "xyz"[i % 3], base->positions[i]);
    ctx = vebs__context_or_default(ctx);
    vebs_gltf *g = vebs__calloc(ctx, 1, sizeof *g);
    if (g == NULL)
        return vebs__out_of_memory("a glTF builder");
    g->ctx = ctx;
    vebs__context_retain(ctx);
    g->base = base;
    vebs__object_retain(&base->base);
    g->scale = 1.0;
    int32_t status = copy_name(ctx, name ? name : "vebs", "vebs_gltf_create: the name", &g->name);
    if (status != VEBS_OK) {
        vebs_gltf_destroy(g);
        return status;
    }
    *out = g;
    return VEBS_OK;
}

static void free_animation(vebs_gltf *g)
{
    vebs__free(g->ctx, g->animation_name);
    vebs__free(g->ctx, g->times);
    vebs__free(g->ctx, g->weights);
    g->animation_name = NULL;
    g->times = g->weights = NULL;
    g->frame_count = 0;
}

static void free_lines(vebs_gltf *g)
{
    vebs__free(g->ctx, g->line_name);
    vebs__free(g->ctx, g->lines);
    g->line_name = NULL;
    g->lines = NULL;
    g->line_count = 0;
}

VEBS_API void vebs_gltf_destroy(vebs_gltf *g)
{
    if (g == NULL)
        return;
    vebs_context *ctx = g->ctx;
    for (uint32_t i = 0; i < g->morph_count; i++) {
        vebs__free(ctx, g->morphs[i].name);
        vebs__free(ctx, g->morphs[i].delta_positions);
        vebs__free(ctx, g->morphs[i].delta_normals);
    }
    vebs__free(ctx, g->morphs);
    vebs__free(ctx, g->base_normals);
    vebs__free(ctx, g->name);
    free_lines(g);
    free_animation(g);
    vebs__gltf_free_texcoords(g);
    vebs_mesh_destroy((vebs_mesh *)g->base);
    vebs__free(ctx, g);
    vebs__context_release(ctx);
}

/* VEBS_GLTF_NORMALS is kept as whether the base normals exist (offset unused); the others are
 * fields of the builder. */
static const vebs__param PARAMS[] = {
    {VEBS_GLTF_NORMALS, VEBS__PARAM_I32, "VEBS_GLTF_NORMALS", 0, 1, 0, 0, "must be 0 or 1"},
    {VEBS_GLTF_UNIT_SCALE, VEBS__PARAM_F64, "VEBS_GLTF_UNIT_SCALE", 1e-9, 1e9, offsetof(vebs_gltf, scale), 0,
     "must be in [1e-9, 1e9] metres per unit"},
    {VEBS_GLTF_SPARSE, VEBS__PARAM_I32, "VEBS_GLTF_SPARSE", 0, 1, offsetof(vebs_gltf, sparse), 0, "must be 0 or 1"},
    {VEBS_GLTF_QUANTIZE, VEBS__PARAM_I32, "VEBS_GLTF_QUANTIZE", 0, 1, offsetof(vebs_gltf, quantize), 0,
     "must be 0 or 1"},
    {VEBS_GLTF_SPARSE_TOLERANCE, VEBS__PARAM_F64, "VEBS_GLTF_SPARSE_TOLERANCE", 0, 1,
     offsetof(vebs_gltf, sparse_tolerance), 0, "must be in [0, 1] metres"},
};
static const vebs__param_table TABLE =
    VEBS__PARAM_TABLE("vebs_gltf", "g", PARAMS, VEBS__PARAM_I32 | VEBS__PARAM_F64);

static int32_t before_morphs(const vebs_gltf *g, const char *key)
{
    return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s must be set before the first morph target (%u added)", key,
                      g->morph_count);
}

VEBS_API int32_t vebs_gltf_set_i32(vebs_gltf *g, int32_t key, int32_t value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    int32_t status;
    if (vebs__param_check(&TABLE, key, VEBS__PARAM_I32, value, &status) == NULL)
        return status;
    if (key == VEBS_GLTF_SPARSE || key == VEBS_GLTF_QUANTIZE)
        return vebs__param_set_i32(&TABLE, g, key, value, NULL);
    if (value == (g->base_normals != NULL))
        return VEBS_OK;
    if (g->morph_count > 0)
        return before_morphs(g, "VEBS_GLTF_NORMALS");
    if (value == 0) {
        vebs__free(g->ctx, g->base_normals);
        g->base_normals = NULL;
        return VEBS_OK;
    }
    const vebs__topology *t = g->base->topo;
    g->base_normals = vebs__malloc_array(g->ctx, 3 * (size_t)t->vertex_count, sizeof(double));
    if (g->base_normals == NULL)
        return vebs__out_of_memory("glTF normals");
    vertex_normals(t, g->base->positions, NULL, g->base_normals);
    return VEBS_OK;
}

/* The writer's integer queries: what it holds (VEBS_GLTF_NORMALS is a parameter kept as whether the
 * base normals exist). */
static int gltf_query_i32(const void *object, int32_t key, int32_t *value)
{
    const vebs_gltf *g = object;
    if (key == VEBS_GLTF_NORMALS)
        *value = g->base_normals != NULL;
    else if (key == VEBS_GLTF_MORPH_COUNT)
        *value = (int32_t)g->morph_count;
    else if (key == VEBS_GLTF_VERTEX_COUNT)
        *value = (int32_t)vebs__gltf_out_count(g);
    else
        return 0;
    return 1;
}

VEBS_API int32_t vebs_gltf_get_i32(const vebs_gltf *g, int32_t key, int32_t *value)
{
    return vebs__param_get_i32(&TABLE, g, key, value, gltf_query_i32);
}

VEBS_API int32_t vebs_gltf_set_f64(vebs_gltf *g, int32_t key, double value)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    int32_t status;
    if (vebs__param_check(&TABLE, key, VEBS__PARAM_F64, value, &status) == NULL)
        return status;
    /* The deltas are stored in metres as they are added. */
    if (key == VEBS_GLTF_UNIT_SCALE && value != g->scale && g->morph_count > 0)
        return before_morphs(g, "VEBS_GLTF_UNIT_SCALE");
    return vebs__param_set_f64(&TABLE, g, key, value, NULL);
}

VEBS_API int32_t vebs_gltf_get_f64(const vebs_gltf *g, int32_t key, double *value)
{
    return vebs__param_get_f64(&TABLE, g, key, value, NULL);
}

/* Float deltas of `shape` from `base` (3 * n values), each difference taken in double and rounded
 * once; min and max per coordinate over the rounded values (what a validator recomputes). */
static int32_t float_deltas(const double *shape, const double *base, double scale, uint32_t n, float *out,
                            float *min, float *max, const char *what)
{
    for (int c = 0; c < 3; c++)
        min[c] = FLT_MAX, max[c] = -FLT_MAX;
    for (size_t i = 0; i < 3 * (size_t)n; i++) {
        double d = (shape[i] - base[i]) * scale;
        if (!(fabs(d) <= FLT_MAX))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "%s: vertex %zu moves by %g along %c, beyond the range of "
                              "float, which glTF stores", what, i / 3, d, "xyz"[i % 3]);
        float f = (float)d;
        out[i] = f;
        if (f < min[i % 3])
            min[i % 3] = f;
        if (f > max[i % 3])
            max[i % 3] = f;
    }
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_add_morph(vebs_gltf *g, const char *name, const void *positions, uint32_t count,
                                     uint32_t stride, int32_t type)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    VEBS__CHECK_NULL(name);
    VEBS__CHECK_NULL(positions);
    const vebs__topology *t = g->base->topo;
    uint32_t n = t->vertex_count;
    int32_t status = vebs__check_positions(positions, count, stride, type, "vebs_gltf_add_morph: positions");
    if (status != VEBS_OK)
        return status;
    if (count != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_gltf_add_morph: morph target '%s' has %u vertices, but the "
                          "base mesh has %u", name, count, n);
    if (g->animation_name)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_gltf_add_morph: an animation of %u morph targets is set; add "
                          "morph targets before vebs_gltf_set_animation", g->morph_count);
    for (uint32_t i = 0; i < g->morph_count; i++)
        if (strcmp(g->morphs[i].name, name) == 0)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_add_morph: morph target %u is already "
                              "named '%s' (names must be unique)", i, name);
    if (g->morph_count == g->morph_capacity) {
        uint32_t capacity = g->morph_capacity ? 2 * g->morph_capacity : 16;
        vebs__gltf_morph *grown = vebs__realloc(g->ctx, g->morphs, (size_t)capacity * sizeof *grown);
        if (grown == NULL)
            return vebs__out_of_memory("the glTF morph target list");
        g->morphs = grown;
        g->morph_capacity = capacity;
    }
    vebs_context *ctx = g->ctx;
    vebs__gltf_morph m = {0};
    double *shape = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *shape);
    double *normals = g->base_normals ? vebs__malloc_array(ctx, 3 * (size_t)n, sizeof *normals) : NULL;
    m.delta_positions = vebs__malloc_array(ctx, 3 * (size_t)n, sizeof(float));
    m.delta_normals = g->base_normals ? vebs__malloc_array(ctx, 3 * (size_t)n, sizeof(float)) : NULL;
    if (!shape || !m.delta_positions || (g->base_normals && (!normals || !m.delta_normals)))
        status = vebs__out_of_memory("a glTF morph target");
    if (status == VEBS_OK)
        status = vebs__import_positions(positions, n, stride, type, shape, "vebs_gltf_add_morph: positions");
    if (status == VEBS_OK)
        status = float_deltas(shape, g->base->positions, g->scale, n, m.delta_positions, m.min, m.max,
                              "vebs_gltf_add_morph");
    if (status == VEBS_OK && g->base_normals) {
        /* NORMAL deltas: the shape's own area-weighted normals minus the base's (unit both). */
        float unused_min[3], unused_max[3];
        vertex_normals(t, shape, g->base_normals, normals);
        status = float_deltas(normals, g->base_normals, 1.0, n, m.delta_normals, unused_min, unused_max,
                              "vebs_gltf_add_morph: normals");
    }
    if (status == VEBS_OK)
        status = copy_name(ctx, name, "vebs_gltf_add_morph: the morph target's name", &m.name);
    vebs__free(ctx, shape);
    vebs__free(ctx, normals);
    if (status != VEBS_OK) {
        vebs__free(ctx, m.delta_positions);
        vebs__free(ctx, m.delta_normals);
        return status;
    }
    g->morphs[g->morph_count++] = m;
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_set_lines(vebs_gltf *g, const char *name, const uint32_t *pairs, uint32_t pair_count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    if (pair_count == 0) {
        free_lines(g);
        return VEBS_OK;
    }
    VEBS__CHECK_NULL(name);
    VEBS__CHECK_NULL(pairs);
    uint32_t n = g->base->topo->vertex_count;
    for (uint32_t i = 0; i < pair_count; i++) {
        uint32_t a = pairs[2 * (size_t)i], b = pairs[2 * (size_t)i + 1];
        if (a >= n || b >= n)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "vebs_gltf_set_lines: line %u references vertex %u, but "
                              "the mesh has %u vertices", i, a >= n ? a : b, n);
        if (a == b)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_set_lines: line %u joins vertex %u to "
                              "itself", i, a);
    }
    char *copy_of_name = NULL;
    int32_t status = copy_name(g->ctx, name, "vebs_gltf_set_lines: the name", &copy_of_name);
    if (status != VEBS_OK)
        return status;
    uint32_t *lines = vebs__malloc_array(g->ctx, 2 * (size_t)pair_count, sizeof *lines);
    if (lines == NULL) {
        vebs__free(g->ctx, copy_of_name);
        return vebs__out_of_memory("glTF lines");
    }
    memcpy(lines, pairs, 2 * (size_t)pair_count * sizeof *lines);
    free_lines(g);
    g->line_name = copy_of_name;
    g->lines = lines;
    g->line_count = pair_count;
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_set_animation(vebs_gltf *g, const char *name, const double *times,
                                         uint32_t frame_count, const double *weights, uint32_t weights_per_frame)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    if (frame_count == 0) {
        free_animation(g);
        return VEBS_OK;
    }
    VEBS__CHECK_NULL(name);
    VEBS__CHECK_NULL(times);
    VEBS__CHECK_NULL(weights);
    if (g->morph_count == 0)
        return vebs__fail(VEBS_ERROR_EMPTY, "vebs_gltf_set_animation: add the morph targets before their animation");
    if (weights_per_frame != g->morph_count)
        return vebs__fail(VEBS_ERROR_MISMATCH, "vebs_gltf_set_animation: %u weights per frame, but %u morph targets "
                          "were added", weights_per_frame, g->morph_count);
    if ((uint64_t)frame_count * weights_per_frame > VEBS_MAX_ELEMENTS)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_gltf_set_animation: %u frames of %u weights are more than "
                          "2^31 values", frame_count, weights_per_frame);
    /* The spec: times in seconds, the first >= 0, strictly increasing (checked as stored, in float). */
    for (uint32_t f = 0; f < frame_count; f++) {
        if (!isfinite(times[f]) || times[f] < 0 || times[f] > FLT_MAX)
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_set_animation: frame %u's time %g is not a "
                              "finite number of seconds >= 0", f, times[f]);
        if (f > 0 && !((float)times[f] > (float)times[f - 1]))
            return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_gltf_set_animation: frame %u's time %.9g is not "
                              "after frame %u's %.9g (in float, as stored)", f, times[f], f - 1, times[f - 1]);
    }
    size_t values = (size_t)frame_count * weights_per_frame;
    for (size_t i = 0; i < values; i++)
        if (!(fabs(weights[i]) <= FLT_MAX))
            return vebs__fail(VEBS_ERROR_NON_FINITE, "vebs_gltf_set_animation: frame %zu's weight %zu (%g) is not "
                              "finite in float", i / weights_per_frame, i % weights_per_frame, weights[i]);
    char *copy_of_name = NULL;
    int32_t status = copy_name(g->ctx, name, "vebs_gltf_set_animation: the name", &copy_of_name);
    if (status != VEBS_OK)
        return status;
    float *t = vebs__malloc_array(g->ctx, frame_count, sizeof *t);
    float *w = vebs__malloc_array(g->ctx, values, sizeof *w);
    if (!t || !w) {
        vebs__free(g->ctx, copy_of_name);
        vebs__free(g->ctx, t);
        vebs__free(g->ctx, w);
        return vebs__out_of_memory("a glTF animation");
    }
    for (uint32_t f = 0; f < frame_count; f++)
        t[f] = (float)times[f];
    for (size_t i = 0; i < values; i++)
        w[i] = (float)weights[i];
    free_animation(g);
    g->animation_name = copy_of_name;
    g->frame_count = frame_count;
    g->times = t;
    g->weights = w;
    return VEBS_OK;
}

/* ---------------------------------------------------------------------------------------------- */
/* Layout: bufferViews one after the other in the BIN chunk, and the accessors on them             */
/* ---------------------------------------------------------------------------------------------- */

enum {
    VIEW_POSITION,
    VIEW_NORMAL,
    VIEW_TEXCOORD,
    VIEW_TRIANGLES,
    VIEW_LINES,
    VIEW_MORPH_POSITION,
    VIEW_MORPH_NORMAL,
    VIEW_SPARSE_INDICES,
    VIEW_SPARSE_POSITION,
    VIEW_SPARSE_NORMAL,
    VIEW_TIMES,
    VIEW_WEIGHTS
};

/* Per morph target and mesh vertex, when sparse: its position moves by more than the tolerance
 * (MOVES), and its normal may change, that is it or a neighbour moves (TURNS). Elsewhere the stored
 * delta is 0. */
#define MOVES 1
#define TURNS 2

typedef struct {
    int kind;
    uint32_t morph;          /* for the morph views */
    int bit;                 /* VIEW_SPARSE_INDICES: MOVES or TURNS */
    int component;           /* of the morph views' values: GL_FLOAT, GL_SHORT or GL_BYTE (quantized) */
    uint32_t stride;         /* of a quantized dense morph view (elements padded to 4 bytes), else 0 */
    uint64_t count;          /* elements */
    uint64_t offset, length; /* bytes in the BIN chunk */
} view;

typedef struct {
    int kind;                /* the VIEW_* of its data (of its values when sparse) */
    uint64_t count;
    int64_t view;            /* -1: none (sparse, or all zeros) */
    uint32_t sparse_count;   /* 0: not sparse */
    uint32_t sparse_indices, sparse_values;
    int component;           /* GL_FLOAT, or GL_SHORT / GL_BYTE normalized (quantized morph targets) */
    int has_bounds;
    float min[3], max[3];
} accessor;

typedef struct {
    view *views;
    uint32_t view_count;
    accessor *accessors;
    uint32_t accessor_count;
    uint32_t position, normal, texcoord, triangles, lines, times, weights; /* accessor index per kind */
    uint32_t *morph_position, *morph_normal;                              /* per morph target */
    uint8_t *flags;     /* morph_count * vertex_count when sparse, else NULL */
    double node_scale;  /* S, when quantized (KHR_mesh_quantization), else 1 */
    uint64_t bin_length;
    char *json;
    size_t json_length; /* padded to 4 bytes with spaces */
    uint64_t total;     /* the whole GLB */
} glb_plan;

static uint32_t add_view(glb_plan *p, int kind, uint32_t morph, int bit, uint64_t count, uint64_t element_bytes)
{
    view *v = &p->views[p->view_count];
    v->kind = kind, v->morph = morph, v->bit = bit, v->count = count;
    v->component = GL_FLOAT, v->stride = 0;
    v->offset = p->bin_length;
    v->length = count * element_bytes;
    p->bin_length += (v->length + 3) / 4 * 4; /* views start 4-byte aligned (quantized values are 3 or 6 bytes) */
    return p->view_count++;
}

/* An accessor on a view of its own. */
static uint32_t add_accessor(glb_plan *p, int kind, uint32_t morph, uint64_t count, uint64_t element_bytes)
{
    accessor *a = &p->accessors[p->accessor_count];
    memset(a, 0, sizeof *a);
    a->kind = kind, a->count = count;
    a->view = add_view(p, kind, morph, 0, count, element_bytes);
    return p->accessor_count++;
}

static void plan_free(vebs_context *ctx, glb_plan *p)
{
    vebs__free(ctx, p->views);
    vebs__free(ctx, p->accessors);
    vebs__free(ctx, p->morph_position);
    vebs__free(ctx, p->morph_normal);
    vebs__free(ctx, p->flags);
    vebs__free(ctx, p->json);
}

/* KHR_mesh_quantization: a morph POSITION delta d (metres) is stored as round(d / S * 32767), read back
 * as q / 32767 in units of the node's scale S; a NORMAL delta as round(dn * 127) (clients read q / 127),
 * when every component of the morph target's normal deltas lies in [-1, 1] (else as float). */
static int quantize(float x, double unit, int levels)
{
    double q = x / unit * levels;
    q = q > levels ? levels : q < -levels ? -levels : q;
    return (int)lround(q);
}

static int normals_fit_bytes(const vebs_gltf *g, uint32_t m)
{
    const float *d = g->morphs[m].delta_normals;
    for (size_t i = 0; i < 3 * (size_t)g->base->topo->vertex_count; i++)
        if (fabsf(d[i]) > 1.0f)
            return 0;
    return 1;
}

/* The MOVES and TURNS flags of every morph target (see above); a vertex whose quantized delta is 0
 * does not move. */
static void plan_flags(const vebs_gltf *g, const glb_plan *p, uint8_t *flags)
{
    const vebs__topology *t = g->base->topo;
    uint32_t n = t->vertex_count;
    float tolerance = (float)g->sparse_tolerance;
    for (uint32_t m = 0; m < g->morph_count; m++) {
        uint8_t *f = flags + (size_t)m * n;
        const float *d = g->morphs[m].delta_positions;
        for (uint32_t v = 0; v < n; v++) {
            const float *x = d + 3 * (size_t)v;
            int moves = 0, nonzero = !g->quantize;
            for (int c = 0; c < 3; c++) {
                moves |= fabsf(x[c]) > tolerance;
                nonzero |= g->quantize && quantize(x[c], p->node_scale, 32767) != 0;
            }
            f[v] = moves && nonzero ? MOVES : 0;
        }
        for (uint32_t v = 0; v < n; v++) {
            int turns = f[v] & MOVES;
            for (uint32_t k = t->adjacency_start[v]; k < t->adjacency_start[v + 1] && !turns; k++)
                turns = f[t->adjacency[k]] & MOVES;
            if (turns)
                f[v] |= TURNS;
        }
    }
}

/* A morph target's POSITION or NORMAL accessor (`bit` MOVES or TURNS): sparse when that is smaller
 * (a 4-byte index and a value per stored vertex against a value, padded to 4 bytes, per vertex), with
 * no data at all when nothing moves; min/max (positions) over the values as stored (the integers, when
 * quantized). */
static uint32_t add_morph_accessor(glb_plan *p, const vebs_gltf *g, uint32_t m, int bit)
{
    uint32_t n = g->base->topo->vertex_count, out = vebs__gltf_out_count(g);
    const uint8_t *f = p->flags ? p->flags + (size_t)m * n : NULL;
    const float *d = bit == MOVES ? g->morphs[m].delta_positions : g->morphs[m].delta_normals;
    int kind = bit == MOVES ? VIEW_MORPH_POSITION : VIEW_MORPH_NORMAL;
    int component = !g->quantize ? GL_FLOAT : bit == MOVES ? GL_SHORT : normals_fit_bytes(g, m) ? GL_BYTE : GL_FLOAT;
    uint32_t value_bytes = component == GL_FLOAT ? 12 : component == GL_SHORT ? 6 : 3;
    uint32_t padded = (value_bytes + 3) / 4 * 4;
    uint64_t stored = 0;
    for (uint32_t i = 0; i < out; i++)
        stored += !f || (f[vebs__gltf_source_vertex(g, i)] & bit);
    accessor *a = &p->accessors[p->accessor_count];
    memset(a, 0, sizeof *a);
    a->kind = kind, a->count = out, a->view = -1, a->component = component;
    if (bit == MOVES) {
        a->has_bounds = 1;
        for (int c = 0; c < 3; c++)
            a->min[c] = stored < out ? 0.0f : FLT_MAX, a->max[c] = stored < out ? 0.0f : -FLT_MAX;
        for (uint32_t v = 0; v < n; v++)
            if (!f || (f[v] & MOVES))
                for (int c = 0; c < 3; c++) {
                    float x = d[3 * (size_t)v + c];
                    if (g->quantize)
                        x = (float)quantize(x, p->node_scale, 32767);
                    a->min[c] = x < a->min[c] ? x : a->min[c];
                    a->max[c] = x > a->max[c] ? x : a->max[c];
                }
    }
    uint32_t at;
    if (f && stored * (4 + value_bytes) < (uint64_t)out * padded) {
        a->sparse_count = (uint32_t)stored;
        if (stored > 0) {
            a->sparse_indices = add_view(p, VIEW_SPARSE_INDICES, m, bit, stored, 4);
            a->sparse_values = at = add_view(p, bit == MOVES ? VIEW_SPARSE_POSITION : VIEW_SPARSE_NORMAL, m, bit,
                                             stored, value_bytes);
            p->views[at].component = component;
        }
    } else {
        a->view = at = add_view(p, kind, m, bit, out, padded);
        p->views[at].component = component;
        p->views[at].stride = component == GL_FLOAT ? 0 : padded;
    }
    return p->accessor_count++;
}

/* ---------------------------------------------------------------------------------------------- */
/* JSON text                                                                                       */
/* ---------------------------------------------------------------------------------------------- */

/* The JSON is a jansson tree dumped compact, keys in the order they are set. jansson allocates with
 * malloc, not the context's allocator (as in gltf_read.c); only the dumped text, which the plan keeps,
 * comes from the context. Reals are dumped with 17 significant digits, so each reads back to the same
 * double: the min/max of an accessor are exactly its float data converted to double, as a reader
 * comparing them finds. A failed allocation anywhere leaves *failed set and the tree incomplete. */

/* container[key] = value (an array's next element when key is NULL); value, or NULL when it failed. */
static json_t *add(int *failed, json_t *container, const char *key, json_t *value)
{
    int status = key ? json_object_set_new(container, key, value) : json_array_append_new(container, value);
    if (status != 0) {
        *failed = 1;
        return NULL;
    }
    return value;
}

static json_t *primitive_json(int *failed, const vebs_gltf *g, const glb_plan *p, int lines)
{
    json_t *primitive = json_object();
    json_t *attributes = add(failed, primitive, "attributes", json_pack("{s:I}", "POSITION", (json_int_t)p->position));
    if (g->base_normals && !lines)
        add(failed, attributes, "NORMAL", json_integer(p->normal));
    if (g->out_uv && !lines)
        add(failed, attributes, "TEXCOORD_0", json_integer(p->texcoord));
    add(failed, primitive, "indices", json_integer(lines ? p->lines : p->triangles));
    add(failed, primitive, "mode", json_integer(lines ? GL_LINES : GL_TRIANGLES));
    if (!lines)
        add(failed, primitive, "material", json_integer(0));
    if (g->morph_count) {
        json_t *targets = add(failed, primitive, "targets", json_array());
        for (uint32_t m = 0; m < g->morph_count; m++) {
            json_t *target =
                add(failed, targets, NULL, json_pack("{s:I}", "POSITION", (json_int_t)p->morph_position[m]));
            if (g->base_normals && !lines)
                add(failed, target, "NORMAL", json_integer(p->morph_normal[m]));
        }
    }
    if (lines)
        add(failed, primitive, "extras", json_pack("{s:s}", "name", g->line_name));
    return primitive;
}

/* A mesh of one primitive, its weights (all 0) and extras.targetNames. */
static json_t *mesh_json(int *failed, const vebs_gltf *g, const glb_plan *p, const char *name, int lines)
{
    json_t *mesh = json_pack("{s:s}", "name", name);
    add(failed, add(failed, mesh, "primitives", json_array()), NULL, primitive_json(failed, g, p, lines));
    if (g->morph_count) {
        json_t *weights = add(failed, mesh, "weights", json_array());
        for (uint32_t m = 0; m < g->morph_count; m++)
            add(failed, weights, NULL, json_integer(0));
    }
    json_t *names = add(failed, add(failed, mesh, "extras", json_object()), "targetNames", json_array());
    for (uint32_t m = 0; m < g->morph_count; m++)
        add(failed, names, NULL, json_string(g->morphs[m].name));
    return mesh;
}

static int is_index_view(int kind)
{
    return kind == VIEW_TRIANGLES || kind == VIEW_LINES || kind == VIEW_SPARSE_INDICES;
}

static json_t *accessor_json(int *failed, const accessor *a)
{
    int vec3 = a->kind == VIEW_POSITION || a->kind == VIEW_NORMAL || a->kind == VIEW_MORPH_POSITION ||
               a->kind == VIEW_MORPH_NORMAL;
    int component = is_index_view(a->kind) ? GL_UNSIGNED_INT : a->component ? a->component : GL_FLOAT;
    int bounds = !a->has_bounds ? 0 : a->kind == VIEW_TIMES ? 1 : 3;
    json_t *o = vebs__gltf_accessor_json(a->view, component, a->count,
                                         vec3 ? "VEC3" : a->kind == VIEW_TEXCOORD ? "VEC2" : "SCALAR",
                                         component == GL_SHORT || component == GL_BYTE, bounds, a->min, a->max);
    if (o && a->sparse_count > 0)
        add(failed, o, "sparse", json_pack("{s:I,s:{s:I,s:i},s:{s:I}}", "count", (json_int_t)a->sparse_count,
                                           "indices", "bufferView", (json_int_t)a->sparse_indices, "componentType",
                                           GL_UNSIGNED_INT, "values", "bufferView", (json_int_t)a->sparse_values));
    return o;
}

static json_t *view_json(const view *v)
{
    int target = v->kind == VIEW_TRIANGLES || v->kind == VIEW_LINES ? VEBS__GL_ELEMENT_ARRAY_BUFFER
                 : v->kind <= VIEW_MORPH_NORMAL                      ? VEBS__GL_ARRAY_BUFFER
                                                                     : 0;
    return vebs__gltf_view_json(v->offset, v->length, target, v->stride);
}

/* The node of the face (index 0) or of the lines (1): its name, its mesh, and the node scale S the
 * quantized deltas (and the base, divided by S) are in. */
static json_t *node_json(int *failed, const vebs_gltf *g, const glb_plan *p, int lines)
{
    json_t *node = json_pack("{s:s,s:i}", "name", lines ? g->line_name : g->name, "mesh", lines);
    if (g->quantize)
        add(failed, node, "scale", json_pack("[f,f,f]", p->node_scale, p->node_scale, p->node_scale));
    return node;
}

static json_t *gltf_json(int *failed, const vebs_gltf *g, const glb_plan *p)
{
    char generator[64];
    snprintf(generator, sizeof generator, "libvebs %d.%d.%d", VEBS_VERSION_MAJOR, VEBS_VERSION_MINOR,
             VEBS_VERSION_PATCH);
    json_t *root = json_object();
    add(failed, root, "asset", json_pack("{s:s,s:s}", "version", "2.0", "generator", generator));
    if (g->quantize) {
        add(failed, root, "extensionsUsed", json_pack("[s]", "KHR_mesh_quantization"));
        add(failed, root, "extensionsRequired", json_pack("[s]", "KHR_mesh_quantization"));
    }
    /* The lines, when set, are a node and a mesh of their own, so that a client imports them as an
     * object of its own rather than merged into the face. */
    add(failed, root, "scene", json_integer(0));
    json_t *scene_nodes = add(failed, add(failed, add(failed, root, "scenes", json_array()), NULL, json_object()),
                              "nodes", json_array());
    json_t *nodes = add(failed, root, "nodes", json_array()), *meshes = add(failed, root, "meshes", json_array());
    for (int lines = 0; lines <= (g->line_count > 0); lines++) {
        add(failed, scene_nodes, NULL, json_integer(lines));
        add(failed, nodes, NULL, node_json(failed, g, p, lines));
        add(failed, meshes, NULL, mesh_json(failed, g, p, lines ? g->line_name : g->name, lines));
    }
    /* A double-sided, non-metallic skin tone: faces have open borders and an inner mouth. */
    add(failed, root, "materials",
        json_pack("[{s:s,s:{s:[f,f,f,i],s:i,s:f},s:b}]", "name", "skin", "pbrMetallicRoughness", "baseColorFactor",
                  0.8, 0.62, 0.52, 1, "metallicFactor", 0, "roughnessFactor", 0.6, "doubleSided", 1));
    if (g->animation_name) {
        json_t *animation = add(failed, add(failed, root, "animations", json_array()), NULL,
                                json_pack("{s:s,s:[{s:I,s:I,s:s}]}", "name", g->animation_name, "samplers", "input",
                                          (json_int_t)p->times, "output", (json_int_t)p->weights, "interpolation",
                                          "LINEAR"));
        json_t *channels = add(failed, animation, "channels", json_array());
        for (int node = 0; node <= (g->line_count > 0); node++)
            add(failed, channels, NULL,
                json_pack("{s:i,s:{s:i,s:s}}", "sampler", 0, "target", "node", node, "path", "weights"));
    }
    json_t *accessors = add(failed, root, "accessors", json_array());
    for (uint32_t i = 0; i < p->accessor_count; i++)
        add(failed, accessors, NULL, accessor_json(failed, &p->accessors[i]));
    json_t *views = add(failed, root, "bufferViews", json_array());
    for (uint32_t i = 0; i < p->view_count; i++)
        add(failed, views, NULL, view_json(&p->views[i]));
    add(failed, root, "buffers", json_pack("[{s:I}]", "byteLength", (json_int_t)p->bin_length));
    return root;
}

/* The dumped text, appended to the plan's buffer (the context's allocator): 0, or -1 from the first
 * time it cannot grow on. The failure is kept, as jansson does not stop at every -1 (a piece it could
 * not append would be missing from a text otherwise complete). */
typedef struct {
    vebs_context *ctx;
    char *data;
    size_t length, capacity;
    int failed;
} json_text;

static int append_text(const char *buffer, size_t size, void *data)
{
    json_text *t = data;
    if (t->failed)
        return -1;
    if (size > t->capacity - t->length) {
        size_t capacity = 2 * t->capacity + size + 4; /* room for the padding */
        char *grown = vebs__realloc(t->ctx, t->data, capacity);
        if (grown == NULL) {
            t->failed = 1;
            return -1;
        }
        t->data = grown, t->capacity = capacity;
    }
    memcpy(t->data + t->length, buffer, size);
    t->length += size;
    return 0;
}

/* The JSON chunk of the file: the text padded to a multiple of 4 bytes with spaces (the spec's rule),
 * into p->json; 0, or -1 when an allocation failed. */
static int json_chunk(const vebs_gltf *g, glb_plan *p)
{
    int failed = 0;
    json_t *root = gltf_json(&failed, g, p);
    json_text t = {g->ctx, NULL, 0, 0, 0};
    if (root == NULL || failed ||
        json_dump_callback(root, append_text, &t, JSON_COMPACT | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17)) != 0)
        failed = 1;
    json_decref(root);
    while (!failed && !t.failed && t.length % 4)
        append_text(" ", 1, &t);
    failed |= t.failed;
    p->json = t.data, p->json_length = t.length;
    return failed ? -1 : 0;
}

/* The layout and the JSON text of the file `g` describes. */
static int32_t plan_build(const vebs_gltf *g, glb_plan *p)
{
    vebs_context *ctx = g->ctx;
    const vebs__topology *t = g->base->topo;
    uint32_t n = t->vertex_count, out = vebs__gltf_out_count(g), m = g->morph_count;
    memset(p, 0, sizeof *p);
    p->views = vebs__malloc_array(ctx, 8 + 4 * (size_t)m, sizeof *p->views);
    p->accessors = vebs__malloc_array(ctx, 8 + 2 * (size_t)m, sizeof *p->accessors);
    p->morph_position = vebs__malloc_array(ctx, m, sizeof *p->morph_position);
    p->morph_normal = vebs__malloc_array(ctx, m, sizeof *p->morph_normal);
    p->flags = g->sparse && m ? vebs__malloc_array(ctx, (size_t)m * n, 1) : NULL;
    if (!p->views || !p->accessors || !p->morph_position || !p->morph_normal || (g->sparse && m && !p->flags)) {
        plan_free(ctx, p);
        return vebs__out_of_memory("the glTF layout");
    }
    /* Quantized: S, the largest |coordinate| of the base and the deltas, in metres. */
    p->node_scale = 1.0;
    if (g->quantize) {
        double largest = 0;
        for (size_t i = 0; i < 3 * (size_t)n; i++)
            largest = fmax(largest, fabs(g->base->positions[i] * g->scale));
        for (uint32_t i = 0; i < m; i++)
            for (size_t k = 0; k < 3 * (size_t)n; k++)
                largest = fmax(largest, fabs((double)g->morphs[i].delta_positions[k]));
        p->node_scale = largest > 0 ? (double)(float)largest : 1.0;
    }
    if (p->flags)
        plan_flags(g, p, p->flags);
    p->position = add_accessor(p, VIEW_POSITION, 0, out, 12);
    accessor *position = &p->accessors[p->position];
    position->has_bounds = 1; /* bounds of the stored (float) base positions */
    for (int c = 0; c < 3; c++)
        position->min[c] = FLT_MAX, position->max[c] = -FLT_MAX;
    for (size_t i = 0; i < 3 * (size_t)n; i++) {
        float f = (float)(g->base->positions[i] * g->scale / p->node_scale);
        position->min[i % 3] = f < position->min[i % 3] ? f : position->min[i % 3];
        position->max[i % 3] = f > position->max[i % 3] ? f : position->max[i % 3];
    }
    if (g->base_normals)
        p->normal = add_accessor(p, VIEW_NORMAL, 0, out, 12);
    if (g->out_uv)
        p->texcoord = add_accessor(p, VIEW_TEXCOORD, 0, out, 8);
    p->triangles = add_accessor(p, VIEW_TRIANGLES, 0, 3 * (uint64_t)t->triangle_count, 4);
    if (g->line_count)
        p->lines = add_accessor(p, VIEW_LINES, 0, 2 * (uint64_t)g->line_count, 4);
    for (uint32_t i = 0; i < m; i++) {
        p->morph_position[i] = add_morph_accessor(p, g, i, MOVES);
        if (g->base_normals)
            p->morph_normal[i] = add_morph_accessor(p, g, i, TURNS);
    }
    if (g->animation_name) {
        p->times = add_accessor(p, VIEW_TIMES, 0, g->frame_count, 4);
        accessor *times = &p->accessors[p->times];
        times->has_bounds = 1;
        times->min[0] = g->times[0], times->max[0] = g->times[g->frame_count - 1];
        p->weights = add_accessor(p, VIEW_WEIGHTS, 0, (uint64_t)g->frame_count * m, 4);
    }
    if (json_chunk(g, p) != 0) {
        plan_free(ctx, p);
        return vebs__out_of_memory("the glTF JSON text");
    }
    /* Header (12 bytes), two chunk headers (8 bytes each), the chunks; GLB stores the total in 32 bits. */
    p->total = 12 + 8 + (uint64_t)p->json_length + 8 + p->bin_length;
    if (p->total > 0xFFFFFFFFu) {
        uint64_t total = p->total;
        plan_free(ctx, p);
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "the GLB file would take %llu bytes, but GLB files are limited "
                          "to 4 GiB (use fewer morph targets, sparse morph targets, or turn normals off)",
                          (unsigned long long)total);
    }
    return VEBS_OK;
}


/* ---------------------------------------------------------------------------------------------- */
/* Writing bytes (little-endian, as GLB requires, whatever the host's byte order)                  */
/* ---------------------------------------------------------------------------------------------- */

typedef struct {
    FILE *file;       /* either a file ... */
    uint8_t *memory;  /* ... or memory */
    uint64_t at;      /* bytes written to memory */
    uint8_t buffer[8192];
    size_t used;
} sink;

static void sink_flush(sink *s)
{
    if (s->file)
        fwrite(s->buffer, 1, s->used, s->file);
    else
        memcpy(s->memory + s->at, s->buffer, s->used);
    s->at += s->used;
    s->used = 0;
}

static void sink_bytes(sink *s, const void *data, size_t size)
{
    const uint8_t *b = data;
    while (size > 0) {
        if (s->used == sizeof s->buffer)
            sink_flush(s);
        size_t k = sizeof s->buffer - s->used;
        if (k > size)
            k = size;
        memcpy(s->buffer + s->used, b, k);
        s->used += k, b += k, size -= k;
    }
}

static void sink_u32(sink *s, uint32_t v)
{
    uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    sink_bytes(s, b, 4);
}

static void sink_f32(sink *s, float f)
{
    uint32_t v;
    memcpy(&v, &f, 4);
    sink_u32(s, v);
}

static void sink_vec(sink *s, const float *x, int k)
{
    for (int c = 0; c < k; c++)
        sink_f32(s, x[c]);
}

/* A morph delta as the view stores it: float, or quantized (KHR_mesh_quantization) and, in a dense
 * view (`pad`), padded to 4 bytes. */
static void sink_value(sink *s, const glb_plan *p, const view *w, const float *x, int pad)
{
    if (w->component == GL_FLOAT) {
        sink_vec(s, x, 3);
        return;
    }
    uint8_t b[8] = {0};
    if (w->component == GL_SHORT) {
        for (int c = 0; c < 3; c++) {
            uint16_t q = (uint16_t)(int16_t)quantize(x[c], p->node_scale, 32767);
            b[2 * c] = (uint8_t)q, b[2 * c + 1] = (uint8_t)(q >> 8);
        }
        sink_bytes(s, b, pad ? 8 : 6);
    } else {
        for (int c = 0; c < 3; c++)
            b[c] = (uint8_t)(int8_t)quantize(x[c], 1.0, 127);
        sink_bytes(s, b, pad ? 4 : 3);
    }
}

/* The data of one bufferView, written vertex by written vertex (seam copies repeat their vertex's
 * values). */
static void emit_view(const vebs_gltf *g, const glb_plan *p, const view *w, sink *s)
{
    const vebs__topology *t = g->base->topo;
    uint32_t n = t->vertex_count, out = vebs__gltf_out_count(g);
    const uint8_t *f = p->flags && w->kind >= VIEW_MORPH_POSITION && w->kind <= VIEW_SPARSE_NORMAL
                           ? p->flags + (size_t)w->morph * n : NULL;
    int bit = w->kind == VIEW_MORPH_POSITION || w->kind == VIEW_SPARSE_POSITION ? MOVES : TURNS;
    if (w->kind == VIEW_SPARSE_INDICES)
        bit = w->bit;
    const float *delta = w->kind >= VIEW_MORPH_POSITION && w->kind <= VIEW_SPARSE_NORMAL
                             ? (bit == MOVES ? g->morphs[w->morph].delta_positions : g->morphs[w->morph].delta_normals)
                             : NULL;
    static const float zero[3] = {0, 0, 0};
    switch (w->kind) {
    case VIEW_POSITION:
    case VIEW_NORMAL:
        for (uint32_t i = 0; i < out; i++) {
            const double *x = (w->kind == VIEW_POSITION ? g->base->positions : g->base_normals) +
                              3 * (size_t)vebs__gltf_source_vertex(g, i);
            double scale = w->kind == VIEW_POSITION ? g->scale / p->node_scale : 1.0;
            for (int c = 0; c < 3; c++)
                sink_f32(s, (float)(x[c] * scale));
        }
        break;
    case VIEW_TEXCOORD:
        for (uint32_t i = 0; i < out; i++)
            sink_vec(s, g->out_uv + 2 * (size_t)i, 2);
        break;
    case VIEW_TRIANGLES: {
        const uint32_t *tri = g->out_triangles ? g->out_triangles : t->triangles;
        for (size_t i = 0; i < 3 * (size_t)t->triangle_count; i++)
            sink_u32(s, tri[i]);
        break;
    }
    case VIEW_LINES:
        for (size_t i = 0; i < 2 * (size_t)g->line_count; i++)
            sink_u32(s, g->first_out ? g->first_out[g->lines[i]] : g->lines[i]);
        break;
    case VIEW_MORPH_POSITION:
    case VIEW_MORPH_NORMAL:
        for (uint32_t i = 0; i < out; i++) {
            uint32_t v = vebs__gltf_source_vertex(g, i);
            sink_value(s, p, w, !f || (f[v] & bit) ? delta + 3 * (size_t)v : zero, 1);
        }
        break;
    case VIEW_SPARSE_INDICES:
    case VIEW_SPARSE_POSITION:
    case VIEW_SPARSE_NORMAL:
        for (uint32_t i = 0; i < out; i++) {
            uint32_t v = vebs__gltf_source_vertex(g, i);
            if (!(f[v] & bit))
                continue;
            if (w->kind == VIEW_SPARSE_INDICES)
                sink_u32(s, i);
            else
                sink_value(s, p, w, delta + 3 * (size_t)v, 0);
        }
        break;
    case VIEW_TIMES:
        for (uint32_t i = 0; i < g->frame_count; i++)
            sink_f32(s, g->times[i]);
        break;
    default:
        for (size_t i = 0; i < (size_t)g->frame_count * g->morph_count; i++)
            sink_f32(s, g->weights[i]);
        break;
    }
}

static void emit(const vebs_gltf *g, const glb_plan *p, sink *s)
{
    sink_u32(s, GLB_MAGIC);
    sink_u32(s, GLB_VERSION);
    sink_u32(s, (uint32_t)p->total);
    sink_u32(s, (uint32_t)p->json_length);
    sink_u32(s, GLB_CHUNK_JSON);
    sink_bytes(s, p->json, p->json_length);
    sink_u32(s, (uint32_t)p->bin_length);
    sink_u32(s, GLB_CHUNK_BIN);
    static const uint8_t zeros[4] = {0, 0, 0, 0};
    for (uint32_t i = 0; i < p->view_count; i++) {
        emit_view(g, p, &p->views[i], s);
        sink_bytes(s, zeros, (size_t)((4 - p->views[i].length % 4) % 4)); /* to the next view's alignment */
    }
    sink_flush(s);
}


VEBS_API int32_t vebs_gltf_write_memory(const vebs_gltf *g, void *out, uint64_t capacity, uint64_t *size)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    VEBS__CHECK_NULL(size);
    glb_plan p;
    int32_t status = plan_build(g, &p);
    if (status != VEBS_OK)
        return status;
    *size = p.total;
    if (out == NULL && capacity == 0) {
        plan_free(g->ctx, &p);
        return VEBS_OK;
    }
    if (out == NULL || capacity < p.total) {
        plan_free(g->ctx, &p);
        return vebs__fail(out ? VEBS_ERROR_BUFFER_TOO_SMALL : VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_gltf_write_memory: the GLB takes %llu bytes, but the buffer %s", (unsigned long long)*size,
                          out ? "is smaller" : "is NULL with a nonzero capacity");
    }
    sink *s = vebs__calloc(g->ctx, 1, sizeof *s);
    if (s == NULL) {
        plan_free(g->ctx, &p);
        return vebs__out_of_memory("the glTF writer");
    }
    s->memory = out;
    emit(g, &p, s);
    vebs__free(g->ctx, s);
    plan_free(g->ctx, &p);
    return VEBS_OK;
}

VEBS_API int32_t vebs_gltf_write(const vebs_gltf *g, const char *path)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(g);
    VEBS__CHECK_NULL(path);
    glb_plan p;
    int32_t status = plan_build(g, &p);
    if (status != VEBS_OK)
        return status;
    sink *s = vebs__calloc(g->ctx, 1, sizeof *s);
    if (s == NULL) {
        plan_free(g->ctx, &p);
        return vebs__out_of_memory("the glTF writer");
    }
    vebs__atomic_file f;
    status = vebs__atomic_open(g->ctx, path, &f);
    if (status == VEBS_OK) {
        s->file = f.file;
        emit(g, &p, s);
        status = vebs__atomic_close(&f, VEBS_OK);
    }
    vebs__free(g->ctx, s);
    plan_free(g->ctx, &p);
    return status;
}
