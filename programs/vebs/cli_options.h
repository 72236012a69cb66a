/* Reading a command's options: values of --name VALUE pairs, and strict numbers and vertex ranges. */
#ifndef VEBS_CLI_OPTIONS_H
#define VEBS_CLI_OPTIONS_H

#include <stdint.h>

/* Option parsing: --name VALUE pairs. cli_arg_value returns argv[i+1] and advances *i, or NULL (after
 * printing an error) when the value is missing. */
const char *cli_arg_value(int argc, char **argv, int *i, const char *command);
/* An option of a table: when argv[*i] is one of the `count` names, sets *which to its index, takes its
 * value into *value as cli_arg_value does and returns 1 (2 when the value is missing); returns 0 for
 * any other argument. */
int cli_option_take(int argc, char **argv, int *i, const char *command, const char *const *names, int count,
                    int *which, const char **value);
/* Strict numeric parsing: the whole string must be a number; returns 0 on success. */
int cli_parse_f64(const char *text, double *out);
int cli_parse_i32(const char *text, int32_t *out);
/* Vertex ranges "0-14061,20000-20010,5": fills ranges (2 per range, inclusive), returns the count, or
 * -1 on malformed text or when more than `capacity` ranges are given. */
int cli_parse_ranges(const char *text, uint32_t *ranges, int capacity);

#endif
