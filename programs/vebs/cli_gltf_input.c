#include "cli_gltf_input.h"

#include "cli_files.h"
#include "cli_messages.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

int cli_is_gltf(const char *path)
{
    size_t n = path ? strlen(path) : 0;
    return (n >= 4 && strcasecmp(path + n - 4, ".glb") == 0) || (n >= 5 && strcasecmp(path + n - 5, ".gltf") == 0);
}

int cli_gltf_input_check(const char *command, const char *source_rest, int have_sources, const char *target,
                         const char *out, const char *glb, const cli_gltf_options *export_options,
                         const cli_gltf_input_options *o)
{
    if (o->template_path) {
        if (source_rest || have_sources)
            return cli_usage_error(command, "--template replaces --source-rest and --source-dir (give one or the other)");
        if (!cli_is_gltf(o->template_path))
            return cli_usage_error(command, "--template needs a glTF file (.glb or .gltf), not '%s' (an OBJ template "
                                   "is --source-rest with --source-dir)", o->template_path);
    } else {
        if (!source_rest)
            return cli_usage_error(command, "give --template T.glb, or --source-rest S0.obj with --source-dir DIR (see --help)");
        if (o->template_mesh)
            return cli_usage_error(command, "--template-mesh names a mesh of --template T.glb, which is not given");
    }
    if (!target)
        return cli_usage_error(command, "--target is required (see --help)");
    int gltf_target = cli_is_gltf(target);
    if (o->target_mesh && !gltf_target)
        return cli_usage_error(command, "--target-mesh names a mesh of a glTF target, but --target %s is not one", target);
    if (!out && !glb)
        return cli_usage_error(command, "give --out DIR (OBJ results) or --glb OUT.glb (see --help)");
    if (out && gltf_target)
        return cli_usage_error(command, "--out writes OBJ files like the target's OBJ, but --target %s is glTF: give "
                               "--glb OUT.glb alone", target);
    if (gltf_target && (export_options->sparse >= 0 || export_options->quantize || export_options->lines))
        return cli_usage_error(command, "--sparse, --quantize and --lines shape a new GLB; with a glTF --target the "
                               "GLB is that file again, with dense float morph targets added");
    return 0;
}

/* Reads `path` and finds its mesh `name` (NULL: the first). */
static int read_file(const char *command, vebs_context *ctx, const char *path, const char *name, const char *flag,
                     vebs_gltf_file **file, uint32_t *mesh, vebs_mesh **out)
{
    int32_t status = vebs_gltf_file_read(ctx, path, file);
    if (status < 0)
        return cli_fail(command, path, status);
    if ((status = vebs_gltf_file_find_mesh(*file, name, mesh)) < 0) {
        if (name)
            return cli_usage_error(command, "%s %s: %s has no mesh named '%s'", flag, name, path, name);
        return cli_fail(command, path, status);
    }
    if ((status = vebs_gltf_file_get_mesh(*file, *mesh, out)) < 0)
        return cli_fail(command, path, status);
    return 0;
}

/* The rest mesh with its positions times in->template_scale. */
static int scale_rest(const char *command, const cli_gltf_inputs *in, vebs_mesh **rest)
{
    uint32_t n = cli_vertex_count(*rest);
    double *x = malloc(3 * (size_t)n * sizeof *x);
    if (x == NULL)
        return cli_usage_error(command, "out of memory");
    vebs_mesh_copy_positions(*rest, x, n, 24, VEBS_TYPE_FLOAT64);
    cli_gltf_scale_shapes(in, x, n);
    vebs_mesh *scaled = NULL;
    int32_t status = vebs_mesh_with_positions(*rest, x, n, 24, VEBS_TYPE_FLOAT64, &scaled);
    free(x);
    if (status < 0)
        return cli_fail(command, "the template in the target's unit", status);
    vebs_mesh_destroy(*rest);
    *rest = scaled;
    return 0;
}

void cli_gltf_scale_shapes(const cli_gltf_inputs *in, double *positions, size_t count)
{
    for (size_t i = 0; in->template_scale != 1 && i < 3 * count; i++)
        positions[i] *= in->template_scale;
}

int cli_gltf_read_inputs(const char *command, vebs_context *ctx, const char *source_rest, const char *target,
                         int32_t obj_unit_mm, const cli_gltf_input_options *o, cli_gltf_inputs *in,
                         vebs_mesh **rest, vebs_mesh **target_mesh)
{
    int32_t status;
    int code = 0;
    double template_mm = o->template_path ? 1000 : obj_unit_mm, target_mm = cli_is_gltf(target) ? 1000 : obj_unit_mm;
    in->template_scale = template_mm / target_mm;
    if (o->template_path)
        code = read_file(command, ctx, o->template_path, o->template_mesh, "--template-mesh", &in->template_file,
                         &in->template_mesh, rest);
    else if ((status = vebs_obj_read(ctx, source_rest, rest)) < 0)
        code = cli_fail(command, source_rest, status);
    if (code != 0)
        return code;
    if (cli_is_gltf(target))
        code = read_file(command, ctx, target, o->target_mesh, "--target-mesh", &in->target, &in->target_mesh,
                         target_mesh);
    else if ((status = vebs_obj_read(ctx, target, target_mesh)) < 0)
        code = cli_fail(command, target, status);
    return code != 0 || in->template_scale == 1 ? code : scale_rest(command, in, rest);
}

int cli_gltf_template_names(const char *command, const cli_gltf_input_options *o, cli_gltf_inputs *in,
                            char ***names, const char ***paths, uint32_t *count)
{
    uint32_t morphs = 0;
    int32_t status = vebs_gltf_file_get_counts(in->template_file, in->template_mesh, NULL, &morphs);
    if (status < 0)
        return cli_fail(command, o->template_path, status);
    if (morphs == 0)
        return cli_usage_error(command, "--template %s: its mesh %u has no morph targets (the source shapes)",
                               o->template_path, in->template_mesh);
    *names = calloc((size_t)morphs + 1, sizeof **names);
    *paths = calloc(morphs, sizeof **paths);
    if (!*names || !*paths)
        return cli_usage_error(command, "out of memory for %u shapes", morphs);
    for (uint32_t k = 0; k < morphs; k++) {
        uint32_t length = 0;
        vebs_gltf_file_copy_morph_name(in->template_file, in->template_mesh, k, NULL, 0, &length);
        char *name = malloc((size_t)length + 5);
        if (name == NULL)
            return cli_usage_error(command, "out of memory for %u shapes", morphs);
        vebs_gltf_file_copy_morph_name(in->template_file, in->template_mesh, k, name, length + 1, &length);
        strcat(name, ".obj");
        (*names)[k] = name;
        (*paths)[k] = o->template_path;
        for (uint32_t j = 0; j < k; j++) /* results are named by their shapes */
            if (strcmp((*names)[j], name) == 0)
                return cli_usage_error(command, "--template %s: morph targets %u and %u are both named '%.*s'",
                                       o->template_path, j, k, (int)length, name);
    }
    *count = morphs;
    return 0;
}

int cli_gltf_template_positions(const char *command, const cli_gltf_input_options *o, cli_gltf_inputs *in,
                                const cli_source *cut, double *out)
{
    vebs_mesh *rest = NULL;
    uint32_t morphs = 0;
    vebs_gltf_file_get_counts(in->template_file, in->template_mesh, NULL, &morphs);
    int32_t status = vebs_gltf_file_get_mesh(in->template_file, in->template_mesh, &rest);
    uint32_t n = status < 0 ? 0 : cli_vertex_count(rest);
    vebs_mesh_destroy(rest);
    double *whole = cut->old_index && n ? malloc(3 * (size_t)n * sizeof *whole) : NULL;
    if (status >= 0 && cut->old_index && whole == NULL)
        return cli_usage_error(command, "out of memory reading the template's shapes");
    for (uint32_t k = 0; k < morphs && status >= 0; k++) {
        double *shape = out + 3 * (size_t)cut->vertex_count * k;
        status = vebs_gltf_file_copy_morph(in->template_file, in->template_mesh, k, whole ? whole : shape, n, 24,
                                           VEBS_TYPE_FLOAT64);
        if (status >= 0 && whole) /* other topology: the cut's vertices */
            cli_source_cut_positions(cut, whole, shape);
    }
    free(whole);
    return status < 0 ? cli_fail(command, o->template_path, status) : 0;
}

int cli_gltf_check_names(const char *command, const char *target, cli_gltf_inputs *in, uint32_t count,
                         const char *const *names)
{
    uint32_t morphs = 0;
    if (in->target == NULL || vebs_gltf_file_get_counts(in->target, in->target_mesh, NULL, &morphs) < 0)
        return 0;
    for (uint32_t k = 0; k < morphs; k++) {
        uint32_t length = 0;
        vebs_gltf_file_copy_morph_name(in->target, in->target_mesh, k, NULL, 0, &length);
        char *own = malloc((size_t)length + 1);
        if (own == NULL)
            return cli_usage_error(command, "out of memory");
        vebs_gltf_file_copy_morph_name(in->target, in->target_mesh, k, own, length + 1, &length);
        for (uint32_t s = 0; s < count; s++) {
            char *name = cli_stem(names[s]);
            int same = name && strcmp(name, own) == 0;
            free(name);
            if (same) {
                int code = cli_usage_error(command, "--target %s: its mesh %u already has a morph target named '%s', "
                                           "the name of a result (rename one of them)", target, in->target_mesh, own);
                free(own);
                return code;
            }
        }
        free(own);
    }
    return 0;
}

int cli_gltf_write_character(const char *command, cli_gltf_inputs *in, const double *results, uint32_t nt,
                             uint32_t count, const char *const *names, const char *glb)
{
    int32_t status = VEBS_OK;
    for (uint32_t s = 0; s < count && status >= 0; s++) {
        char *name = cli_stem(names[s]);
        status = name ? vebs_gltf_file_add_morph(in->target, in->target_mesh, name, results + 3 * (size_t)nt * s, nt,
                                                 24, VEBS_TYPE_FLOAT64)
                      : VEBS_ERROR_OUT_OF_MEMORY;
        free(name);
    }
    if (status >= 0)
        status = vebs_gltf_file_write(in->target, glb);
    return status < 0 ? cli_fail(command, glb, status) : 0;
}

void cli_gltf_inputs_free(cli_gltf_inputs *in)
{
    vebs_gltf_file_destroy(in->template_file);
    vebs_gltf_file_destroy(in->target);
}
