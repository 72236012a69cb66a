#include "cli_same_vertices.h"
#include "cli_messages.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Reads `vebs correspond --pairs` output: "source_triangle target_triangle" per line ('#' comments,
 * blank lines skipped); a source of -1 (the identity deformation) is left out, as vebs_corr_from_pairs
 * gives every target triangle in no pair the identity. */
static int read_pairs(const char *command, const char *path, uint32_t **pairs, uint32_t *count)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "vebs %s: --triangle-pairs %s: %s\n", command, path, strerror(errno));
        return 1;
    }
    size_t capacity = 1024, n = 0;
    uint32_t *p = malloc(2 * capacity * sizeof *p);
    char line[256];
    int code = p ? 0 : cli_usage_error(command, "out of memory reading --triangle-pairs %s", path);
    for (unsigned long number = 1; code == 0 && fgets(line, sizeof line, f); number++) {
        char *hash = strchr(line, '#');
        if (hash)
            *hash = '\0';
        long long s, t;
        char rest;
        int fields = sscanf(line, "%lld %lld %c", &s, &t, &rest);
        if (fields <= 0)
            continue; /* blank */
        if (fields != 2 || s < -1 || s > (long long)UINT32_MAX - 1 || t < 0 || t > (long long)UINT32_MAX - 1) {
            code = cli_usage_error(command, "--triangle-pairs %s, line %lu: expected 'source_triangle target_triangle' "
                                            "(0-based, -1 for the identity)", path, number);
            break;
        }
        if (s == -1)
            continue;
        if (n == capacity) {
            uint32_t *grown = realloc(p, 4 * capacity * sizeof *p);
            if (grown == NULL) {
                code = cli_usage_error(command, "out of memory reading --triangle-pairs %s", path);
                break;
            }
            p = grown, capacity *= 2;
        }
        p[2 * n] = (uint32_t)s, p[2 * n + 1] = (uint32_t)t;
        n++;
    }
    fclose(f);
    if (code != 0) {
        free(p);
        return code;
    }
    *pairs = p, *count = (uint32_t)n;
    return 0;
}

int cli_corr_same_vertices(const char *command, vebs_context *ctx, cli_source *source, const vebs_mesh *target,
                           const char *triangle_pairs, vebs_corr **out, int *retriangulated)
{
    *out = NULL;
    *retriangulated = 0;
    int32_t status;
    if (triangle_pairs) {
        uint32_t *pairs = NULL, count = 0;
        if (read_pairs(command, triangle_pairs, &pairs, &count) != 0)
            return 1;
        status = vebs_corr_from_pairs(ctx, source->mesh, target, pairs, count, out);
        free(pairs);
        return status < 0 ? cli_fail(command, triangle_pairs, status) : 0;
    }
    if ((status = vebs_corr_identity(ctx, source->mesh, target, out)) >= 0)
        return 0;
    int64_t ns = 0, nt = 0;
    vebs_mesh_get_i64(source->mesh, VEBS_MESH_VERTEX_COUNT, &ns);
    vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &nt);
    if (ns != nt) {
        fprintf(stderr,
                "vebs %s: the target has %lld vertices and the template %lld: a target of another topology needs "
                "--markers FILE (docs/correspondence.md), or --source-vertices RANGES when it is a part of the "
                "template\n",
                command, (long long)nt, (long long)ns);
        return 1;
    }
    /* The same vertices, other triangles: the template with the target's triangles. */
    double *p = malloc(3 * (size_t)ns * sizeof *p);
    vebs_mesh *mesh = NULL;
    status = p ? vebs_mesh_copy_positions(source->mesh, p, (uint32_t)ns, 24, VEBS_TYPE_FLOAT64) : VEBS_ERROR_OUT_OF_MEMORY;
    if (status >= 0)
        status = vebs_mesh_with_positions(target, p, (uint32_t)ns, 24, VEBS_TYPE_FLOAT64, &mesh);
    free(p);
    if (status >= 0)
        status = vebs_corr_identity(ctx, mesh, target, out);
    if (status < 0) {
        vebs_mesh_destroy(mesh);
        return cli_fail(command, "the template retriangulated like the target", status);
    }
    vebs_mesh_destroy(source->cut);
    source->cut = mesh;
    source->mesh = mesh;
    *retriangulated = 1;
    return 0;
}
