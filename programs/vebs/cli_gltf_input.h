/* glTF inputs of vebs transfer (docs/gltf.md, "Reading glTF"): --template T.glb, the glTF counterpart
 * of --source-rest plus --source-dir (its mesh's morph targets are the source shapes), a --target that
 * is a .glb or .gltf file, --template-mesh and --target-mesh; and the character file written again
 * with the results as new morph targets of the target mesh (--glb OUT.glb). */
#ifndef VEBS_CLI_GLTF_INPUT_H
#define VEBS_CLI_GLTF_INPUT_H

#include <stddef.h>
#include <stdint.h>

#include <vebs/vebs.h>

#include "cli_corr.h"
#include "cli_gltf.h"
#include "cli_options.h"

typedef struct {
    const char *template_path;  /* --template (NULL: the OBJ template) */
    const char *template_mesh;  /* --template-mesh (NULL: the first mesh) */
    const char *target_mesh;    /* --target-mesh (NULL: the first mesh) */
} cli_gltf_input_options;

/* What was read: the files, their meshes' indices. */
typedef struct {
    vebs_gltf_file *template_file, *target; /* NULL when that input is OBJ */
    uint32_t template_mesh, target_mesh;
    double template_scale; /* target units per template unit: 1, or between metres (glTF) and --unit (OBJ) */
} cli_gltf_inputs;

#define CLI_GLTF_INPUT_OPTIONS(type, field)                                                              \
    {.kind = CLI_TEXT, .name = "--template", .value = "T.glb",                                           \
     .help = "or the template as a glTF file (.glb, .gltf): its mesh with its morph targets, instead "   \
             "of --source-rest and --source-dir",                                                         \
     .offset = offsetof(type, field.template_path)},                                                     \
    {.kind = CLI_TEXT, .name = "--template-mesh", .value = "NAME",                                       \
     .help = "the template's mesh in T.glb (default: the first)",                                        \
     .offset = offsetof(type, field.template_mesh)},                                                     \
    {.kind = CLI_TEXT, .name = "--target-mesh", .value = "NAME",                                         \
     .help = "the target's mesh when the target is a glTF file (default: the first)",                    \
     .offset = offsetof(type, field.target_mesh)}

/* Nonzero when `path` names a glTF file (.glb or .gltf, any case). */
int cli_is_gltf(const char *path);

/* The usage checks of the inputs and outputs: either --template or --source-rest with --source-dir
 * (`have_sources`: --source-dir or --source given), the mesh options only with glTF files, --out
 * required unless the output is --glb, and not with a glTF target (OBJ results are written like the
 * target's OBJ); the GLB export's --sparse, --quantize and --lines only with an OBJ target. Returns 0
 * or prints the error and returns the exit code. */
int cli_gltf_input_check(const char *command, const char *source_rest, int have_sources, const char *target,
                         const char *out, const char *glb, const cli_gltf_options *export_options,
                         const cli_gltf_input_options *o);

/* Reads the template's rest (the glTF template's mesh, or the OBJ `source_rest`) and the target (the
 * glTF target's mesh, or the OBJ). glTF is in metres and an OBJ in `obj_unit_mm` millimetres (--unit):
 * when one is glTF and the other OBJ, the rest is scaled into the target's unit (the transfer's
 * displacement terms are not scale-free), and cli_gltf_scale_shapes scales the shapes alike. Returns
 * 0 or prints the error and returns the exit code. */
int cli_gltf_read_inputs(const char *command, vebs_context *ctx, const char *source_rest, const char *target,
                         int32_t obj_unit_mm, const cli_gltf_input_options *o, cli_gltf_inputs *in,
                         vebs_mesh **rest, vebs_mesh **target_mesh);
/* Scales `count` packed template positions into the target's unit (nothing when the units agree). */
void cli_gltf_scale_shapes(const cli_gltf_inputs *in, double *positions, size_t count);
/* The glTF template's shapes: `*names` (NULL-terminated, malloc'd, each "<target name>.obj", the
 * name a result gets) and `*paths` (malloc'd, each the template's path), `*count` of them. */
int cli_gltf_template_names(const char *command, const cli_gltf_input_options *o, cli_gltf_inputs *in,
                            char ***names, const char ***paths, uint32_t *count);
/* Every morph target of the glTF template, cut like its rest (packed doubles, cut->vertex_count per
 * shape, one after the other). */
int cli_gltf_template_positions(const char *command, const cli_gltf_input_options *o, cli_gltf_inputs *in,
                                const cli_source *cut, double *out);
/* Before the solve: no result name (`names`, file names without ".obj") is already a morph target
 * of the glTF target's mesh (nothing to check for an OBJ target). */
int cli_gltf_check_names(const char *command, const char *target, cli_gltf_inputs *in, uint32_t count,
                         const char *const *names);
/* The target file again with one morph target per result (`names`: file names, written without
 * ".obj"), as GLB at `glb`. */
int cli_gltf_write_character(const char *command, cli_gltf_inputs *in, const double *results, uint32_t nt,
                             uint32_t count, const char *const *names, const char *glb);
void cli_gltf_inputs_free(cli_gltf_inputs *in);

#endif
