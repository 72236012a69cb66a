/* UTF-8 sequences, for the text that goes into JSON (glTF names, the CLI's reports). Self-contained
 * (no other library header), so that the vebs program, which sees only the public API, compiles this
 * source in as well rather than writing the check again. */
#ifndef VEBS_UTF8_H
#define VEBS_UTF8_H

#include <stddef.h>

/* The length of the UTF-8 sequence at p (`left` bytes remain, left >= 1), or 0 when p begins none. */
size_t vebs__utf8_length(const unsigned char *p, size_t left);

#endif
