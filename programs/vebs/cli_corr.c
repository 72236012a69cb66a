#include "cli_corr.h"
#include "cli_messages.h"
#include "cli_options.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_RANGES 1024
#define MAX_SCHEDULE 64

void cli_corr_defaults(cli_corr_options *o)
{
    memset(o, 0, sizeof *o);
    o->w_smooth = o->w_identity = o->cutoff = o->threshold = o->align = -1;
}

int cli_corr_cut(const char *command, const vebs_mesh *source, const cli_corr_options *o, cli_source *out)
{
    memset(out, 0, sizeof *out);
    int64_t n = 0;
    vebs_mesh_get_i64(source, VEBS_MESH_VERTEX_COUNT, &n);
    out->full_count = out->vertex_count = (uint32_t)n;
    out->mesh = source;
    if (o->source_ranges == NULL)
        return 0;
    uint32_t ranges[2 * MAX_RANGES];
    int count = cli_parse_ranges(o->source_ranges, ranges, MAX_RANGES);
    if (count <= 0)
        return cli_usage_error(command, "--source-vertices needs ranges like 0-14061,20000-20010, not '%s'",
                               o->source_ranges);
    out->old_index = malloc((size_t)n * sizeof *out->old_index);
    if (out->old_index == NULL)
        return cli_usage_error(command, "out of memory cutting the source");
    int32_t status = vebs_mesh_subset(source, ranges, (uint32_t)count, out->old_index, (uint32_t)n, &out->cut);
    if (status < 0) {
        cli_source_free(out);
        return cli_fail(command, "--source-vertices", status);
    }
    out->mesh = out->cut;
    int64_t kept = 0;
    vebs_mesh_get_i64(out->cut, VEBS_MESH_VERTEX_COUNT, &kept);
    out->vertex_count = (uint32_t)kept;
    return 0;
}

void cli_source_free(cli_source *s)
{
    vebs_mesh_destroy(s->cut);
    free(s->old_index);
    memset(s, 0, sizeof *s);
}

void cli_source_cut_positions(const cli_source *s, const double *full, double *out)
{
    for (uint32_t v = 0; v < s->vertex_count; v++)
        memcpy(out + 3 * (size_t)v, full + 3 * (size_t)(s->old_index ? s->old_index[v] : v), 3 * sizeof *out);
}

/* Source vertex of the file -> vertex of the cut, or UINT32_MAX when it was cut away. */
static uint32_t *inverse_index(const cli_source *s)
{
    uint32_t *map = malloc((size_t)s->full_count * sizeof *map);
    if (map == NULL)
        return NULL;
    for (uint32_t v = 0; v < s->full_count; v++)
        map[v] = s->old_index ? UINT32_MAX : v;
    if (s->old_index)
        for (uint32_t v = 0; v < s->vertex_count; v++)
            map[s->old_index[v]] = v;
    return map;
}

/* With the alignment on, the markers must fix a similarity (at least 3, not all on one line, not
 * mirrored): checked here, before the fit, so that the mistake is named in the terms of --markers.
 * Markers naming a target vertex past the target's count are left to the fit's own check. */
static int check_marker_frame(const char *command, const char *path, const vebs_mesh *source,
                              const vebs_mesh *target, const uint32_t *markers, uint32_t count)
{
    int64_t ns = 0, nt = 0;
    vebs_mesh_get_i64(source, VEBS_MESH_VERTEX_COUNT, &ns);
    vebs_mesh_get_i64(target, VEBS_MESH_VERTEX_COUNT, &nt);
    for (uint32_t i = 0; i < count; i++)
        if (markers[2 * i + 1] >= nt)
            return 0;
    double *sp = malloc(3 * (size_t)ns * sizeof *sp), *tp = malloc(3 * (size_t)nt * sizeof *tp);
    double *from = malloc(3 * (size_t)(count ? count : 1) * sizeof *from);
    double *to = malloc(3 * (size_t)(count ? count : 1) * sizeof *to), frame[13];
    int32_t status = sp && tp && from && to ? VEBS_OK : VEBS_ERROR_OUT_OF_MEMORY;
    if (status == VEBS_OK)
        status = vebs_mesh_copy_positions(source, sp, (uint32_t)ns, 24, VEBS_TYPE_FLOAT64);
    if (status == VEBS_OK)
        status = vebs_mesh_copy_positions(target, tp, (uint32_t)nt, 24, VEBS_TYPE_FLOAT64);
    for (uint32_t i = 0; status == VEBS_OK && i < count; i++)
        for (int c = 0; c < 3; c++) {
            from[3 * i + c] = sp[3 * (size_t)markers[2 * i] + c];
            to[3 * i + c] = tp[3 * (size_t)markers[2 * i + 1] + c];
        }
    if (status == VEBS_OK)
        status = vebs_similarity_estimate(from, to, NULL, count, frame);
    int code = 0;
    if (status == VEBS_ERROR_OUT_OF_MEMORY)
        code = cli_fail(command, "the markers' alignment", status);
    else if (status < 0) {
        fprintf(stderr,
                "vebs %s: --markers %s: the markers give no alignment: %s; give at least 3 markers not on one "
                "line, or --align none to fit the template as it is\n",
                command, path, vebs_last_error_message());
        code = 1;
    }
    free(sp), free(tp), free(from), free(to);
    return code;
}

int cli_corr_build(const char *command, vebs_context *ctx, const cli_source *source, const vebs_mesh *target,
                   const cli_corr_options *o, vebs_corr **out)
{
    *out = NULL;
    uint32_t count = 0, *markers = NULL, *map = NULL;
    vebs_corr_options *options = NULL;
    int code = 0;
    int32_t status = vebs_markers_read(ctx, o->markers_path, NULL, 0, &count);
    if (status == VEBS_OK && (markers = malloc(2 * (size_t)(count ? count : 1) * sizeof *markers)) == NULL)
        status = VEBS_ERROR_OUT_OF_MEMORY;
    if (status == VEBS_OK)
        status = vebs_markers_read(ctx, o->markers_path, markers, count, &count);
    if (status < 0) {
        code = cli_fail(command, o->markers_path, status);
        goto done;
    }
    if ((map = inverse_index(source)) == NULL) {
        code = cli_usage_error(command, "out of memory mapping the markers");
        goto done;
    }
    for (uint32_t i = 0; i < count; i++) {
        uint32_t v = markers[2 * i];
        if (v >= source->full_count || map[v] == UINT32_MAX) {
            code = cli_usage_error(command,
                                   "%s: marker %u names source vertex %u, which %s", o->markers_path, i + 1, v,
                                   v >= source->full_count ? "is past the source's vertex count"
                                                           : "--source-vertices cut away");
            goto done;
        }
        markers[2 * i] = map[v];
    }
    if (o->align >= 0.5 && (code = check_marker_frame(command, o->markers_path, source->mesh, target, markers, count)) != 0)
        goto done;
    const char *what = "options";
    status = vebs_corr_options_create(ctx, &options);
    const struct {
        int32_t key;
        double value;
    } set[] = {{VEBS_CORR_OPTION_W_SMOOTH, o->w_smooth},
               {VEBS_CORR_OPTION_W_IDENTITY, o->w_identity},
               {VEBS_CORR_OPTION_CUTOFF, o->cutoff},
               {VEBS_CORR_OPTION_CENTROID_THRESHOLD, o->threshold},
               {VEBS_CORR_OPTION_ALIGN, o->align}};
    for (size_t k = 0; k < sizeof set / sizeof set[0] && status == VEBS_OK; k++)
        if (set[k].value >= 0)
            status = vebs_corr_options_set_f64(options, set[k].key, set[k].value);
    if (status == VEBS_OK && o->schedule) {
        double weights[MAX_SCHEDULE];
        uint32_t steps = 0;
        what = "--schedule";
        char *text = strdup(o->schedule), *token = text ? strtok(text, ",") : NULL;
        while (token && steps < MAX_SCHEDULE && cli_parse_f64(token, &weights[steps]) == 0) {
            steps++;
            token = strtok(NULL, ",");
        }
        int malformed = text == NULL || token != NULL;
        free(text);
        if (malformed) {
            code = cli_usage_error(command, "--schedule needs up to %d weights like 1,50,500,5000, not '%s'",
                                   MAX_SCHEDULE, o->schedule);
            goto done;
        }
        status = vebs_corr_options_set_schedule(options, weights, steps);
    }
    if (status == VEBS_OK)
        what = "marker correspondence",
        status = vebs_corr_from_markers(ctx, source->mesh, target, markers, count, options, out);
    if (status < 0)
        code = cli_fail(command, what, status);
done:
    vebs_corr_options_destroy(options);
    free(markers);
    free(map);
    return code;
}
