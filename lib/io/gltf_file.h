/* glTF 2.0 import and rewrite: a file read whole (gltf_read.c: the GLB container or .gltf text, its
 * JSON tree from jansson, its buffers, the accessors decoded), a mesh of it as a vebs_mesh with its
 * morph targets (gltf_read_mesh.c), the split vertices welded for the solve (gltf_weld.c), and the
 * file written again with morph targets added (gltf_rewrite.c). docs/gltf.md says what is read. */
#ifndef VEBS_GLTF_FILE_H
#define VEBS_GLTF_FILE_H

#include "geometry/mesh.h"

#include <jansson.h>

/* The largest path text of a message ("meshes[12].primitives[3].targets[56].POSITION"). */
#define VEBS__GLTF_PATH 160

/* A mesh of the file as read: its triangle primitives' vertices, one block per distinct POSITION
 * accessor (primitives that share one share its vertices), concatenated ("file vertices"), welded
 * into the vebs_mesh's vertices. */
typedef struct {
    uint32_t index;             /* in meshes[] */
    uint32_t block_count;
    uint32_t *block_accessor;   /* block_count: its POSITION accessor */
    uint32_t *block_start;      /* block_count + 1: its first file vertex */
    uint32_t *block_primitive;  /* block_count: the first primitive using it (its targets are read) */
    uint32_t file_count;        /* file vertices */
    double *file_positions;     /* 3 per file vertex, mesh-local */
    uint32_t *weld;             /* file_count: the mesh vertex of each file vertex */
    uint32_t *first_file;       /* vertex_count: the first file vertex of each mesh vertex */
    vebs_mesh *mesh;            /* welded */
    uint32_t morph_count;       /* the file's own targets */
    char **morph_names;         /* morph_count (from extras.targetNames, else "target <i>") */
    double *morphs;             /* morph_count * 3 * vertex_count: absolute positions, welded */
    uint32_t added_count, added_capacity;
    char **added_names;
    float *added_deltas;        /* added_count * 3 * vertex_count: POSITION deltas, welded */
} vebs__gltf_mesh;

struct vebs_gltf_file {
    vebs__object base;
    json_t *root;
    uint8_t *bytes;             /* the file read whole (the GLB's BIN chunk points into it) */
    uint64_t size;
    int glb;                    /* 1: GLB container, 0: .gltf text */
    uint32_t buffer_count;
    const uint8_t **buffer_data; /* per buffers[i]: its bytes (NULL when not loaded) */
    uint64_t *buffer_length;    /* the bytes available (at least byteLength) */
    uint8_t **owned;            /* per buffer: memory to free (external files, data: URIs) */
    uint32_t mesh_count;        /* read so far */
    vebs__gltf_mesh *meshes;
};

/* Reads `count` elements of accessor `index` as doubles, `components` per element (1, 2 or 3; the
 * accessor's type must match), into `out` (count * components), with normalized integer types mapped
 * as the spec says and sparse substitutions applied. `*count` is in/out: 0 on entry means any count,
 * else the count required. `path` names the referring JSON member in messages. */
int32_t vebs__gltf_read_accessor(const struct vebs_gltf_file *f, json_int_t index, const char *path,
                                 int components, double *out, uint64_t *count);
/* The element count of accessor `index` (checked in range and below 2^31), with its type's
 * components; `path` as above. */
int32_t vebs__gltf_accessor_count(const struct vebs_gltf_file *f, json_int_t index, const char *path,
                                  int components, uint64_t *count);
/* Reads a non-negative integer member `key` of `object` (absent: `fallback`, or an error when
 * fallback < 0); `path` names the object. */
int32_t vebs__gltf_integer(const json_t *object, const char *key, json_int_t fallback, const char *path,
                           json_int_t *out);

/* Reads mesh `index` (gltf_read_mesh.c) into f->meshes, welded; returns the slot. */
int32_t vebs__gltf_load_mesh(struct vebs_gltf_file *f, uint32_t index, vebs__gltf_mesh **out);
void vebs__gltf_mesh_free(vebs_context *ctx, vebs__gltf_mesh *m);
/* The start of every public call on a mesh of a file: clears the message, checks `f` (the message
 * names `caller`) and loads the mesh. */
int32_t vebs__gltf_file_mesh(struct vebs_gltf_file *f, uint32_t mesh, const char *caller, vebs__gltf_mesh **out);

/* Welds the file vertices of `m` (gltf_weld.c): fills m->weld, m->first_file and returns the mesh
 * vertex count. `triangles` are in file vertices; `normals` (3 per file vertex) may be NULL, `morphs`
 * (morph_count * 3 * file_count absolute positions) may be NULL when morph_count is 0. */
int32_t vebs__gltf_weld(vebs_context *ctx, vebs__gltf_mesh *m, const uint32_t *triangles, uint32_t triangle_count,
                        const double *normals, const double *morphs, uint32_t morph_count, uint32_t *vertex_count);

#endif
