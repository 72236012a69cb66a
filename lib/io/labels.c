/* Part labels: one integer per vertex, one per line; '#' comments and blank lines skipped. */
#include "base/text.h"

VEBS_API int32_t vebs_labels_read(vebs_context *ctx, const char *path, int32_t *out, uint32_t capacity,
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
    const char *cursor = file.text;
    vebs__span s;
    uint32_t line = 0, n = 0;
    while (status == VEBS_OK && vebs__next_line(&cursor, file.text + file.size, &s)) {
        line++;
        if (vebs__at_end(&s) || *s.p == '#')
            continue;
        int64_t label;
        if (vebs__parse_i64(&s, &label) != 0 || !vebs__at_end(&s) || label < INT32_MIN || label > INT32_MAX)
            status = vebs__fail(VEBS_ERROR_PARSE, "%s: line %u: expected one integer label", path, line);
        else if (n == UINT32_MAX)
            status = vebs__fail(VEBS_ERROR_TOO_LARGE, "%s: too many labels", path);
        else if (out && n >= capacity)
            status = vebs__fail(VEBS_ERROR_BUFFER_TOO_SMALL, "%s: more than the %u labels the output holds", path,
                                capacity);
        else if (out)
            out[n++] = (int32_t)label;
        else
            n++;
    }
    vebs__text_file_free(&file);
    if (status == VEBS_OK)
        *count = n;
    return status;
}
