/* The reference side of the text-format fuzz targets (edges, markers): splitting text into lines and
 * a line into blank-separated tokens, as the formats' description says, written apart from lib/base/text.c
 * so that the reference parsers check the library rather than repeat it. */
#ifndef VEBS_FUZZ_TEXT_H
#define VEBS_FUZZ_TEXT_H

#include <string.h>

static inline int fuzz_blank(char c) { return c == ' ' || c == '\t'; }

/* The end of the line that starts at p, in text ending at `end`: lines end at '\n', and a '\r' before
 * it (or at the end of the text) is dropped. *next receives where the next line starts. */
static inline const char *fuzz_line_end(const char *p, const char *end, const char **next)
{
    const char *line_end = memchr(p, '\n', (size_t)(end - p));
    *next = line_end ? line_end + 1 : end;
    if (!line_end)
        line_end = end;
    if (line_end > p && line_end[-1] == '\r')
        line_end--;
    return line_end;
}

/* Splits [p, end) into blank-separated tokens; returns their count (at most 3 recorded). */
static inline int fuzz_tokens(const char *p, const char *end, const char *token[3][2])
{
    int count = 0;
    while (p < end) {
        while (p < end && fuzz_blank(*p))
            p++;
        if (p == end)
            break;
        const char *start = p;
        while (p < end && !fuzz_blank(*p))
            p++;
        if (count < 3)
            token[count][0] = start, token[count][1] = p;
        count++;
    }
    return count;
}

#endif
