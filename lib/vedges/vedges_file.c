/* The virtual-edge text format (EDGES.txt): one "a b" pair per line, 0-based vertex indices, anchor
 * first; '#' lines are comments. The writer puts the parameters in a header; the reader checks a
 * "# vertices N" header line against the mesh and ignores every other comment. */
#include "base/text.h"
#include "vedges/vedges.h"

#include <stdlib.h>
#include <string.h>

VEBS_API int32_t vebs_vedges_write(const vebs_vedges *ve, const char *path)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(ve);
    VEBS__CHECK_NULL(path);
    uint32_t n = ve->mesh->topo->vertex_count, masked = 0;
    for (uint32_t v = 0; ve->mask && v < n; v++)
        masked += ve->mask[v];
    char tau_d[32], tau_f[32], thin[32];
    vebs__format_f64(ve->tau_d, 0, tau_d);
    vebs__format_f64(ve->tau_f, 0, tau_f);
    vebs__format_f64(ve->thin_radius, 0, thin);
    vebs__atomic_file f;
    int32_t status = vebs__atomic_open(ve->base.ctx, path, &f);
    if (status != VEBS_OK)
        return status;
    fprintf(f.file,
            "# libvebs virtual edges: one \"a b\" pair per line, 0-based vertex indices, anchor first\n"
            "# vertices %u\n# edges %u\n# candidates %u\n# tau_d %s\n# tau_f %s\n# per_vertex %d\n"
            "# cross_components %d\n# thin_radius %s\n",
            n, ve->edge_count, ve->all_count, tau_d, tau_f, ve->per_vertex, ve->cross_components, thin);
    if (ve->mask)
        fprintf(f.file, "# mask %u of %u vertices\n", masked, n);
    else
        fprintf(f.file, "# mask none\n");
    for (uint32_t e = 0; e < ve->edge_count; e++)
        fprintf(f.file, "%u %u\n", ve->pairs[2 * (size_t)e], ve->pairs[2 * (size_t)e + 1]);
    return vebs__atomic_close(&f, VEBS_OK);
}

/* One data line: two vertex indices of the mesh. */
static int32_t parse_pair(vebs__span *s, const char *path, uint32_t line, uint32_t n, uint32_t *pair)
{
    for (int c = 0; c < 2; c++) {
        int64_t v;
        /* A number ends at a blank or the end of the line ("1+2" is not two numbers). */
        if (vebs__parse_i64(s, &v) != 0 || (s->p < s->end && *s->p != ' ' && *s->p != '\t'))
            return vebs__fail(VEBS_ERROR_PARSE, "%s: line %u: expected two vertex indices \"a b\"", path, line);
        if (v < 0 || v >= n)
            return vebs__fail(VEBS_ERROR_OUT_OF_RANGE, "%s: line %u: vertex %lld, but the mesh has %u vertices",
                              path, line, (long long)v, n);
        pair[c] = (uint32_t)v;
    }
    if (!vebs__at_end(s))
        return vebs__fail(VEBS_ERROR_PARSE, "%s: line %u: expected two vertex indices and nothing else", path, line);
    return VEBS_OK;
}

/* "# vertices N": the mesh the file was written for must be this one's size. */
static int32_t check_header(vebs__span *s, const char *path, uint32_t line, uint32_t n)
{
    static const char key[] = "vertices";
    s->p++;
    vebs__skip_blank(s);
    size_t length = sizeof key - 1;
    if ((size_t)(s->end - s->p) <= length || memcmp(s->p, key, length) != 0 ||
        (s->p[length] != ' ' && s->p[length] != '\t'))
        return VEBS_OK;
    s->p += length;
    int64_t v;
    if (vebs__parse_i64(s, &v) == 0 && vebs__at_end(s) && v != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "%s: line %u: the edges were written for a mesh of %lld vertices, "
                                               "but this mesh has %u", path, line, (long long)v, n);
    return VEBS_OK;
}

int32_t vebs__vedges_parse(vebs_context *ctx, const vebs_mesh *mesh, const char *text, size_t size,
                           const char *name, vebs_vedges **out)
{
    *out = NULL;
    ctx = vebs__context_or_default(ctx);
    uint32_t n = mesh->topo->vertex_count, count = 0, capacity = 0, line = 0;
    uint32_t *pairs = NULL;
    const char *cursor = text;
    vebs__span s;
    int32_t status = VEBS_OK;
    while (status == VEBS_OK && vebs__next_line(&cursor, text + size, &s)) {
        line++;
        if (vebs__at_end(&s))
            continue;
        if (*s.p == '#') {
            status = check_header(&s, name, line, n);
            continue;
        }
        if (count == capacity) {
            if (capacity >= VEBS_MAX_ELEMENTS / 2) {
                status = vebs__fail(VEBS_ERROR_TOO_LARGE, "%s: more than %u pairs", name, VEBS_MAX_ELEMENTS / 2);
                break;
            }
            capacity = capacity ? 2 * capacity : 1024;
            uint32_t *grown = vebs__realloc(ctx, pairs, (size_t)capacity * 2 * sizeof *pairs);
            if (grown == NULL) {
                status = vebs__out_of_memory("virtual-edge pairs");
                break;
            }
            pairs = grown;
        }
        if ((status = parse_pair(&s, name, line, n, pairs + 2 * (size_t)count)) == VEBS_OK)
            count++;
    }
    if (status == VEBS_OK)
        status = vebs_vedges_from_pairs(ctx, mesh, pairs, count, out);
    vebs__free(ctx, pairs);
    return status;
}

VEBS_API int32_t vebs_vedges_read(vebs_context *ctx, const vebs_mesh *mesh, const char *path,
                                  vebs_vedges **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(path);
    vebs__text_file file;
    int32_t status = vebs__text_file_read(ctx, path, &file);
    if (status != VEBS_OK)
        return status;
    status = vebs__vedges_parse(file.ctx, mesh, file.text, file.size, path, out);
    vebs__text_file_free(&file);
    return status;
}
