/* The glTF export options of the commands that write a GLB (vebs transfer, vebs retarget), as rows for
 * a command's option table, and the builder settings they make (docs/gltf.md). */
#ifndef VEBS_CLI_GLTF_H
#define VEBS_CLI_GLTF_H

#include <math.h>
#include <stdint.h>

#include <vebs/vebs.h>

#include "cli_options.h"

typedef struct {
    int32_t unit;    /* millimetres per unit of the OBJ inputs: 10 (cm), 1 (mm), 1000 (m) */
    int no_normals;  /* --no-normals */
    int lines;       /* --lines: the virtual edges as a node of lines */
    double sparse;   /* --sparse TOL: metres; < 0 dense */
    int quantize;    /* --quantize: KHR_mesh_quantization */
} cli_gltf_options;

void cli_gltf_defaults(cli_gltf_options *o);

/* --unit cm|mm|m, --no-normals, --sparse TOL, --quantize into the cli_gltf_options `field` of `type`. */
#define CLI_GLTF_OPTIONS(type, field)                                                                    \
    {.kind = CLI_CHOICE, .name = "--unit", .value = "cm|mm|m",                                           \
     .help = "the unit of the OBJ inputs (default cm); the GLB is written in metres, as glTF requires",  \
     .offset = offsetof(type, field.unit), .choices = CLI_GLTF_UNITS,                                    \
     .invalid = "--unit needs cm, mm or m, not '%s'"},                                                   \
    {.kind = CLI_FLAG, .name = "--no-normals",                                                           \
     .help = "write no vertex normals nor morph normals into the GLB (clients recompute them)",          \
     .offset = offsetof(type, field.no_normals)},                                                        \
    {.kind = CLI_F64, .name = "--sparse", .value = "TOL",                                                \
     .help = "sparse morph targets: store only the vertices that move by more than TOL metres (e.g. "    \
             "1e-7; 0: those that move at all)",                                                          \
     .offset = offsetof(type, field.sparse), .min = 0, .max = 1,                                         \
     .invalid = "--sparse needs a tolerance in metres in [0, 1], not '%s'"},                             \
    {.kind = CLI_FLAG, .name = "--quantize",                                                             \
     .help = "KHR_mesh_quantization: morph deltas as 16-bit and normal deltas as 8-bit integers (a "     \
             "fraction of the file; clients must support the extension)",                                \
     .offset = offsetof(type, field.quantize)}

/* --lines (for a command that has virtual edges). */
#define CLI_GLTF_LINES_OPTION(type, field)                                                               \
    {.kind = CLI_FLAG, .name = "--lines",                                                                \
     .help = "also write the virtual edges into the GLB, as a node of lines of its own",                 \
     .offset = offsetof(type, field.lines)}

extern const cli_choice CLI_GLTF_UNITS[];

/* Creates the builder on `base`, read from the OBJ `obj_path` (its `vt`, when it has them, become
 * TEXCOORD_0), with the options' unit, normals and sparseness. Returns a library status. */
int32_t cli_gltf_create(vebs_context *ctx, const vebs_mesh *base, const char *obj_path, const char *name,
                        const cli_gltf_options *o, vebs_gltf **out);

#endif
