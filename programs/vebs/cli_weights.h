/* Weight tables as CSV files: a first line "<key>,<column>,<column>,..." naming the columns (blendshapes),
 * then one line "<row>,<value>,..." per row (an example, a frame). Blank lines are skipped; fields are
 * trimmed of blanks. */
#ifndef VEBS_CLI_WEIGHTS_H
#define VEBS_CLI_WEIGHTS_H

#include <stdint.h>

typedef struct {
    uint32_t rows, columns;
    char **row_names;    /* rows */
    char **column_names; /* columns */
    double *values;      /* rows x columns, row after row */
} cli_weights_table;

/* Reads `path`; the first header field must be `key`. Every row must have as many fields as the
 * header, every value must be a finite number, and no row or column name may repeat. Returns 0, or
 * prints what is wrong (with the line and column) and returns an exit code. */
int cli_weights_read(const char *command, const char *path, const char *key, cli_weights_table *out);
void cli_weights_free(cli_weights_table *t);
/* Splits a line in place at commas, trimming blanks (and a '\r'): stores the first `capacity` fields
 * as pointers into the line and returns how many there are. */
uint32_t cli_weights_split(char *line, char **fields, uint32_t capacity);
/* Writes a table in the same format (values with 10 significant digits). Returns 0, or prints the
 * error and returns an exit code. */
int cli_weights_write(const char *command, const char *path, const char *key, char *const *row_names,
                      uint32_t rows, char *const *column_names, uint32_t columns, const double *values);

#endif
