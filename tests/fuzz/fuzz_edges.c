/* The virtual-edge file reader (vebs_vedges_read's memory entry) on arbitrary bytes, against a
 * reference parser written from the format's description: lines end at '\n' (a '\r' before it, or at
 * the end of the text, is dropped); lines of spaces and tabs are skipped; a line whose first non-blank
 * is '#' is a comment, except that "# vertices N" (N a decimal integer, nothing after it) must name the
 * mesh's vertex count (VEBS_ERROR_MISMATCH); any other line is exactly two decimal integers separated
 * by blanks (VEBS_ERROR_PARSE otherwise), each a vertex of the mesh (VEBS_ERROR_OUT_OF_RANGE). The
 * first failing line decides. Then, as vebs_vedges_from_pairs: a pair joining a vertex to itself or to
 * a vertex at the same position, or a pair given twice in either order, is VEBS_ERROR_INVALID_ARGUMENT.
 * On success the set holds the pairs in file order with their Euclidean rest lengths.
 *
 * The first input byte picks the mesh: 2 + byte % 30 vertices on a grid, the last one at the position
 * of vertex 0 (so the same-position rule is reachable). */
#include "fuzz.h"
#include "fuzz_text.h"

#include <math.h>
#include <string.h>

#include "vedges/vedges.h"

/* A decimal integer token [p, end) with an optional sign whose digits fit int64. */
static int reference_integer(const char *p, const char *end, int64_t *out)
{
    int negative = 0;
    if (p < end && (*p == '+' || *p == '-'))
        negative = *p++ == '-';
    if (p == end)
        return -1;
    int64_t v = 0;
    for (; p < end; p++) {
        if (*p < '0' || *p > '9')
            return -1;
        if (v > INT64_MAX / 10 || v * 10 > INT64_MAX - (*p - '0'))
            return -2; /* does not fit int64: malformed */
        v = v * 10 + (*p - '0');
    }
    *out = negative ? -v : v;
    return 0;
}

static int32_t reference_parse(const char *text, size_t size, uint32_t n, const double *xyz, uint32_t *pairs,
                               uint32_t *count)
{
    uint32_t m = 0;
    const char *p = text, *end = text + size;
    while (p < end) {
        const char *next, *line_end = fuzz_line_end(p, end, &next);
        const char *q = p;
        while (q < line_end && fuzz_blank(*q))
            q++;
        p = next;
        if (q == line_end)
            continue;
        const char *token[3][2];
        if (*q == '#') {
            int k = fuzz_tokens(q + 1, line_end, token);
            int64_t v;
            if (k == 2 && token[0][1] - token[0][0] == 8 && memcmp(token[0][0], "vertices", 8) == 0 &&
                reference_integer(token[1][0], token[1][1], &v) == 0 && v != n)
                return VEBS_ERROR_MISMATCH;
            continue;
        }
        int k = fuzz_tokens(q, line_end, token);
        int64_t v[2];
        for (int c = 0; c < 2; c++) {
            if (c >= k || reference_integer(token[c][0], token[c][1], &v[c]) != 0)
                return VEBS_ERROR_PARSE;
            if (v[c] < 0 || v[c] >= n)
                return VEBS_ERROR_OUT_OF_RANGE;
        }
        if (k != 2)
            return VEBS_ERROR_PARSE;
        pairs[2 * m] = (uint32_t)v[0], pairs[2 * m + 1] = (uint32_t)v[1];
        m++;
    }
    for (uint32_t e = 0; e < m; e++) {
        uint32_t a = pairs[2 * e], b = pairs[2 * e + 1];
        if (a == b || memcmp(xyz + 3 * a, xyz + 3 * b, 3 * sizeof *xyz) == 0)
            return VEBS_ERROR_INVALID_ARGUMENT;
        for (uint32_t f = 0; f < e; f++)
            if ((pairs[2 * f] == a && pairs[2 * f + 1] == b) || (pairs[2 * f] == b && pairs[2 * f + 1] == a))
                return VEBS_ERROR_INVALID_ARGUMENT;
    }
    *count = m;
    return VEBS_OK;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0)
        return 0;
    uint32_t n = 2 + data[0] % 30;
    const char *text = (const char *)data + 1;
    size--;
    double xyz[3 * 32];
    for (uint32_t v = 0; v < n; v++)
        xyz[3 * v] = v % 5, xyz[3 * v + 1] = v / 5, xyz[3 * v + 2] = 0.25 * (v % 3);
    memcpy(xyz + 3 * (n - 1), xyz, 3 * sizeof *xyz);
    const uint32_t triangles[] = {0, 1, 2 % n};
    vebs_mesh *mesh = NULL;
    fuzz_require(vebs_mesh_create(NULL, xyz, n, 24, VEBS_TYPE_FLOAT64, triangles, 1, 12, &mesh) == VEBS_OK,
                 "the fuzzer's mesh");

    uint32_t max_pairs = (uint32_t)(size / 3 + 1), expected_count = 0;
    uint32_t *expected = malloc(2 * (size_t)max_pairs * sizeof *expected);
    fuzz_require(expected != NULL, "test buffer");
    int32_t want = reference_parse(text, size, n, xyz, expected, &expected_count);

    vebs_vedges *ve = (vebs_vedges *)0x1;
    int32_t status = vebs__vedges_parse(NULL, mesh, text, size, "fuzz", &ve);
    fuzz_require(status == want, "status as the reference parser");
    if (status != VEBS_OK) {
        fuzz_require(ve == NULL, "a failed read returns no set");
        fuzz_require(vebs_last_error_message()[0] != '\0', "a failure says why");
    } else {
        int64_t count = -1;
        fuzz_require(vebs_vedges_get_i64(ve, VEBS_VE_EDGE_COUNT, &count) == VEBS_OK && count == expected_count,
                     "edge count as the reference's");
        uint32_t *got = malloc(2 * ((size_t)count + 1) * sizeof *got);
        double *lengths = malloc(((size_t)count + 1) * sizeof *lengths);
        fuzz_require(got && lengths, "test buffers");
        fuzz_require(vebs_vedges_copy_pairs(ve, got, (uint32_t)count) == VEBS_OK &&
                         memcmp(got, expected, 2 * (size_t)count * sizeof *got) == 0,
                     "pairs in file order");
        fuzz_require(vebs_vedges_copy_lengths(ve, lengths, (uint32_t)count) == VEBS_OK, "lengths");
        for (int64_t e = 0; e < count; e++) {
            const double *a = xyz + 3 * got[2 * e], *b = xyz + 3 * got[2 * e + 1];
            double d = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
            fuzz_require(fabs(lengths[e] - d) <= 1e-12 * d, "rest lengths are the distances");
        }
        free(got), free(lengths);
        vebs_vedges_destroy(ve);
    }
    free(expected);
    vebs_mesh_destroy(mesh);
    return 0;
}
