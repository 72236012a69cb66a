/* Text files: whole-file reading, locale-independent numbers, and atomic writing. Shared by the OBJ,
 * label and pair readers and writers. */
#ifndef VEBS_TEXT_H
#define VEBS_TEXT_H

#include "base/core.h"

#include <stdio.h>

/* A whole file read into a NUL-terminated buffer from a context's allocator: what every reader of a
 * text format starts with. */
typedef struct {
    vebs_context *ctx; /* whose allocator holds `text`: the default context when the reader got NULL */
    char *text;        /* `size` bytes and a NUL */
    size_t size;
} vebs__text_file;

/* Reads `path` whole; `ctx` may be NULL (the default context). Returns VEBS_OK, or VEBS_ERROR_IO
 * ("cannot open '<path>': <reason>", "cannot read '<path>': <reason>"), VEBS_ERROR_TOO_LARGE or
 * VEBS_ERROR_OUT_OF_MEMORY with the message set and nothing held. */
int32_t vebs__text_file_read(vebs_context *ctx, const char *path, vebs__text_file *file);
/* Frees the text of a file read with vebs__text_file_read. */
void vebs__text_file_free(vebs__text_file *file);

/* A cursor over one line of text: [p, end). */
typedef struct {
    const char *p, *end;
} vebs__span;

/* Splits the next line off *text (which ends at text_end); strips "\r\n" or "\n". Returns 0 at end. */
int vebs__next_line(const char **text, const char *text_end, vebs__span *line);
/* Skips spaces and tabs. */
void vebs__skip_blank(vebs__span *s);
/* Nonzero when only blanks remain. */
int vebs__at_end(vebs__span *s);
/* Parses a decimal number in the C locale at the cursor (after blanks); 0 on success. Non-finite
 * values are rejected (returns -2), malformed text returns -1. */
int vebs__parse_f64(vebs__span *s, double *out);
/* Parses a (possibly negative) decimal integer that fits int64; 0 on success. */
int vebs__parse_i64(vebs__span *s, int64_t *out);

/* Formats a double as the shortest decimal text reading back to it (digits 0) or with `digits`
 * significant digits, in the C locale. Returns the length written (buffer of 32 bytes). */
int vebs__format_f64(double value, int digits, char *buffer);
/* printf's "%.*g" with `digits` 1..17 of a finite nonzero double, byte for byte, for the values it can
 * convert exactly in integers (decimal_format.c: a mesh's coordinates); returns the length written
 * (buffer of 32 bytes), or -1 for the others, which are left to printf. */
int vebs__format_general(double value, int digits, char *buffer);

/* Writing through a temporary file renamed over the target on success, so a failed write never
 * leaves a truncated file behind. */
typedef struct {
    FILE *file;
    char *temp_path;
    const char *path;
    vebs_context *ctx;
} vebs__atomic_file;
int32_t vebs__atomic_open(vebs_context *ctx, const char *path, vebs__atomic_file *f);
/* Closes and renames (status VEBS_OK) or closes and deletes (any other status); returns the final
 * status (a write error turns VEBS_OK into VEBS_ERROR_IO). */
int32_t vebs__atomic_close(vebs__atomic_file *f, int32_t status);

#endif
