#include "cli_weights.h"
#include "cli_files.h"
#include "cli_messages.h"
#include "cli_options.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cli_weights_free(cli_weights_table *t)
{
    for (uint32_t r = 0; t->row_names && r < t->rows; r++)
        free(t->row_names[r]);
    for (uint32_t c = 0; t->column_names && c < t->columns; c++)
        free(t->column_names[c]);
    free(t->row_names);
    free(t->column_names);
    free(t->values);
    memset(t, 0, sizeof *t);
}

uint32_t cli_weights_split(char *line, char **fields, uint32_t capacity)
{
    uint32_t count = 0;
    char *p = line;
    for (;;) {
        char *comma = strchr(p, ',');
        if (comma)
            *comma = '\0';
        while (*p == ' ' || *p == '\t')
            p++;
        char *end = p + strlen(p);
        while (end > p && (end[-1] == ' ' || end[-1] == '\t' || end[-1] == '\r'))
            *--end = '\0';
        if (count < capacity)
            fields[count] = p;
        count++;
        if (!comma)
            return count;
        p = comma + 1;
    }
}

/* Splits a line as cli_weights_split does; returns the number of fields and, in *fields, a malloc'd
 * array of pointers into the line (NULL when out of memory). */
static uint32_t split(char *line, char ***fields)
{
    uint32_t count = 1;
    for (const char *p = line; *p; p++)
        count += *p == ',';
    *fields = malloc(count * sizeof **fields);
    return *fields ? cli_weights_split(line, *fields, count) : 0;
}

static int find_name(char *const *names, uint32_t count, const char *name)
{
    for (uint32_t k = 0; k < count; k++)
        if (strcmp(names[k], name) == 0)
            return (int)k;
    return -1;
}

int cli_weights_read(const char *command, const char *path, const char *key, cli_weights_table *out)
{
    memset(out, 0, sizeof *out);
    char *text = cli_read_text(path);
    if (text == NULL) {
        fprintf(stderr, "vebs %s: cannot read %s: %s\n", command, path, strerror(errno));
        return 1;
    }
    int rc = 0, header = 0;
    uint32_t line_no = 0, row_capacity = 0;
    char **fields = NULL;
    for (char *line = text, *next; rc == 0 && line && *line; line = next) {
        next = strchr(line, '\n');
        if (next)
            *next++ = '\0';
        line_no++;
        if (line[strspn(line, " \t\r")] == '\0')
            continue;
        free(fields);
        uint32_t count = split(line, &fields);
        if (fields == NULL) {
            rc = cli_usage_error(command, "out of memory reading %s", path);
            break;
        }
        if (!header) {
            header = 1;
            if (strcmp(fields[0], key) != 0) {
                fprintf(stderr, "vebs %s: %s line %u: the header must start with '%s', not '%s'\n", command, path,
                        line_no, key, fields[0]);
                rc = 1;
                break;
            }
            out->column_names = calloc(count, sizeof *out->column_names);
            if (out->column_names == NULL) {
                rc = cli_usage_error(command, "out of memory reading %s", path);
                break;
            }
            for (uint32_t c = 1; rc == 0 && c < count; c++) {
                if (fields[c][0] == '\0' || find_name(out->column_names, out->columns, fields[c]) >= 0) {
                    fprintf(stderr, "vebs %s: %s line %u, column %u: %s column name '%s'\n", command, path, line_no,
                            c + 1, fields[c][0] ? "a repeated" : "an empty", fields[c]);
                    rc = 1;
                } else if ((out->column_names[out->columns] = strdup(fields[c])) == NULL) {
                    rc = cli_usage_error(command, "out of memory reading %s", path);
                } else {
                    out->columns++;
                }
            }
            continue;
        }
        if (count != out->columns + 1) {
            fprintf(stderr, "vebs %s: %s line %u has %u fields, but the header has %u\n", command, path, line_no,
                    count, out->columns + 1);
            rc = 1;
            break;
        }
        if (fields[0][0] == '\0' || find_name(out->row_names, out->rows, fields[0]) >= 0) {
            fprintf(stderr, "vebs %s: %s line %u: %s row name '%s'\n", command, path, line_no,
                    fields[0][0] ? "a repeated" : "an empty", fields[0]);
            rc = 1;
            break;
        }
        if (out->rows == row_capacity) {
            row_capacity = row_capacity ? 2 * row_capacity : 64;
            char **names = realloc(out->row_names, row_capacity * sizeof *names);
            if (names)
                out->row_names = names;
            double *values = names ? realloc(out->values, (size_t)row_capacity * (out->columns ? out->columns : 1) *
                                                              sizeof *values)
                                   : NULL;
            if (values)
                out->values = values;
            if (!names || !values) {
                rc = cli_usage_error(command, "out of memory reading %s", path);
                break;
            }
        }
        double *row = out->values + (size_t)out->rows * out->columns;
        for (uint32_t c = 0; rc == 0 && c < out->columns; c++)
            if (cli_parse_f64(fields[c + 1], &row[c]) != 0) {
                fprintf(stderr, "vebs %s: %s line %u, column %u ('%s'): '%s' is not a number\n", command, path,
                        line_no, c + 2, out->column_names[c], fields[c + 1]);
                rc = 1;
            }
        if (rc == 0 && (out->row_names[out->rows] = strdup(fields[0])) == NULL)
            rc = cli_usage_error(command, "out of memory reading %s", path);
        if (rc == 0)
            out->rows++;
    }
    free(fields);
    free(text);
    if (rc == 0 && !header) {
        fprintf(stderr, "vebs %s: %s is empty: it needs a header line '%s,<shape>,...'\n", command, path, key);
        rc = 1;
    }
    if (rc != 0)
        cli_weights_free(out);
    return rc;
}

int cli_weights_write(const char *command, const char *path, const char *key, char *const *row_names,
                      uint32_t rows, char *const *column_names, uint32_t columns, const double *values)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "vebs %s: cannot write %s: %s\n", command, path, strerror(errno));
        return 1;
    }
    fputs(key, f);
    for (uint32_t c = 0; c < columns; c++)
        fprintf(f, ",%s", column_names[c]);
    fputc('\n', f);
    for (uint32_t r = 0; r < rows; r++) {
        fputs(row_names[r], f);
        for (uint32_t c = 0; c < columns; c++)
            fprintf(f, ",%.10g", values[(size_t)r * columns + c]);
        fputc('\n', f);
    }
    if (ferror(f) | fclose(f)) {
        fprintf(stderr, "vebs %s: writing %s failed\n", command, path);
        return 1;
    }
    return 0;
}
