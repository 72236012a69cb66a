/* Marker files: one pair `source_vertex target_vertex` (0-based) per line; '#' starts a comment that runs
 * to the end of the line; blank lines are skipped. */
#include "io/markers.h"

#include "base/text.h"

/* A vertex index: a decimal integer from 0 to VEBS_MAX_ELEMENTS - 1 (meshes hold fewer vertices than
 * VEBS_MAX_ELEMENTS). */
static int parse_index(vebs__span *s, uint32_t *out)
{
    int64_t v;
    if (vebs__parse_i64(s, &v) != 0 || v < 0 || v >= (int64_t)VEBS_MAX_ELEMENTS)
        return -1;
    /* The number must end at a blank, a comment or the end of the line ("12x" is not a number). */
    if (s->p < s->end && *s->p != ' ' && *s->p != '\t' && *s->p != '#')
        return -1;
    *out = (uint32_t)v;
    return 0;
}

int32_t vebs__markers_parse(const char *text, size_t size, const char *name, uint32_t *out, uint32_t capacity,
                            uint32_t *count)
{
    *count = 0;
    const char *cursor = text;
    vebs__span s;
    uint32_t line = 0, n = 0;
    int32_t status = VEBS_OK;
    while (status == VEBS_OK && vebs__next_line(&cursor, text + size, &s)) {
        line++;
        for (const char *p = s.p; p < s.end; p++)
            if (*p == '#') {
                s.end = p;
                break;
            }
        if (vebs__at_end(&s))
            continue;
        uint32_t a, b;
        if (parse_index(&s, &a) != 0 || parse_index(&s, &b) != 0 || !vebs__at_end(&s))
            status = vebs__fail(VEBS_ERROR_PARSE,
                                "%s: line %u: expected two vertex indices `source_vertex target_vertex` "
                                "(0-based, at most 2147483646), optionally followed by a # comment",
                                name, line);
        else if (n >= VEBS_MAX_ELEMENTS)
            status = vebs__fail(VEBS_ERROR_TOO_LARGE, "%s: more than %u marker pairs", name, VEBS_MAX_ELEMENTS);
        else if (out && n >= capacity)
            status = vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "%s: line %u: more than the %u pairs the output holds",
                                name, line, capacity);
        else {
            if (out)
                out[2 * (size_t)n] = a, out[2 * (size_t)n + 1] = b;
            n++;
        }
    }
    if (status == VEBS_OK)
        *count = n;
    return status;
}

VEBS_API int32_t vebs_markers_read(vebs_context *ctx, const char *path, uint32_t *out, uint32_t capacity,
                                   uint32_t *count)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(path);
    VEBS__CHECK_NULL(count);
    *count = 0;
    vebs__text_file file;
    int32_t status = vebs__text_file_read(ctx, path, &file);
    if (status != VEBS_OK)
        return status;
    status = vebs__markers_parse(file.text, file.size, path, out, capacity, count);
    vebs__text_file_free(&file);
    return status;
}
