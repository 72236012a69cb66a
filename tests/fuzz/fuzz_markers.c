/* The marker file reader (vebs_markers_read's memory entry) on arbitrary bytes, against a reference
 * parser written from the format's description alone: lines end at '\n' (a '\r' before it, or at the
 * end of the text, is dropped); '#' starts a comment running to the end of the line; a line holding
 * only spaces and tabs is skipped; any other line is exactly two decimal integers (an optional sign,
 * digits) separated by spaces or tabs, each from 0 to 2^31 - 2. Both must agree on the status, the
 * count and every index; the counting call (no output) agrees with the reading one, and an output one
 * pair too small gives VEBS_ERROR_BUFFER_TOO_SMALL. */
#include "fuzz.h"
#include "fuzz_text.h"

#include <string.h>

#include "io/markers.h"

/* One index token [p, end): returns 0 and the value, or -1. */
static int reference_index(const char *p, const char *end, uint32_t *out)
{
    int negative = 0;
    if (p < end && (*p == '+' || *p == '-'))
        negative = *p++ == '-';
    if (p == end)
        return -1;
    uint64_t v = 0;
    for (; p < end; p++) {
        if (*p < '0' || *p > '9')
            return -1;
        if (v < (1ull << 40))
            v = v * 10 + (uint64_t)(*p - '0'); /* beyond 2^40 it is out of range anyway */
    }
    if (negative && v != 0)
        return -1;
    if (v > 0x7ffffffeull)
        return -1;
    *out = (uint32_t)v;
    return 0;
}

/* Returns the status the reader must give; fills pairs (capacity 2 * max_pairs) and *count. */
static int32_t reference_parse(const char *text, size_t size, uint32_t *pairs, uint32_t max_pairs, uint32_t *count)
{
    uint32_t n = 0;
    const char *p = text, *end = text + size;
    while (p < end) {
        const char *next, *line_end = fuzz_line_end(p, end, &next);
        for (const char *q = p; q < line_end; q++)
            if (*q == '#') {
                line_end = q;
                break;
            }
        const char *token[3][2];
        int tokens = fuzz_tokens(p, line_end, token);
        if (tokens != 0) {
            uint32_t a, b;
            if (tokens != 2 || reference_index(token[0][0], token[0][1], &a) != 0 ||
                reference_index(token[1][0], token[1][1], &b) != 0)
                return VEBS_ERROR_PARSE;
            if (n < max_pairs)
                pairs[2 * n] = a, pairs[2 * n + 1] = b;
            n++;
        }
        p = next;
    }
    *count = n;
    return VEBS_OK;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *text = (const char *)data;
    uint32_t expected_count = 0;
    uint32_t max_pairs = (uint32_t)(size / 3 + 1); /* a pair takes at least 3 bytes ("0 0") */
    uint32_t *expected = malloc(2 * (size_t)max_pairs * sizeof *expected);
    uint32_t *got = malloc(2 * (size_t)max_pairs * sizeof *got);
    fuzz_require(expected && got, "test buffers");
    int32_t want = reference_parse(text, size, expected, max_pairs, &expected_count);

    uint32_t count = 12345;
    int32_t status = vebs__markers_parse(text, size, "fuzz", NULL, 0, &count);
    fuzz_require(status == want, "counting call: status as the reference parser");
    fuzz_require(status != VEBS_OK || count == expected_count, "counting call: the reference's count");
    fuzz_require(status == VEBS_OK || count == 0, "a failed call reports no pairs");
    fuzz_require(status == VEBS_OK || vebs_last_error_message()[0] != '\0', "a failure says why");
    if (status == VEBS_OK) {
        uint32_t again = 0;
        fuzz_require(vebs__markers_parse(text, size, "fuzz", got, count, &again) == VEBS_OK && again == count,
                     "reading call with the counted capacity");
        fuzz_require(memcmp(got, expected, 2 * (size_t)count * sizeof *got) == 0, "indices as the reference's");
        if (count > 0)
            fuzz_require(vebs__markers_parse(text, size, "fuzz", got, count - 1, &again) ==
                             VEBS_ERROR_BUFFER_TOO_SMALL && again == 0,
                         "one pair too few: VEBS_ERROR_BUFFER_TOO_SMALL");
    }
    free(expected), free(got);
    return 0;
}
