#include "cli_json.h"

#include "vebs/vebs.h"

#include <errno.h>
#include <math.h>
#include <string.h>

static void write_escaped(FILE *f, const char *text)
{
    fputc('"', f);
    for (const char *c = text; *c; c++)
        if (*c == '"' || *c == '\\')
            fprintf(f, "\\%c", *c);
        else if ((unsigned char)*c < 0x20)
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*c);
        else
            fputc(*c, f);
    fputc('"', f);
}

static void json_key(cli_json *j, const char *key)
{
    if (j->depth > 0) {
        if (!j->first[j->depth])
            fputc(',', j->file);
        j->first[j->depth] = 0;
        fprintf(j->file, "\n%*s", 2 * j->depth, "");
    }
    if (key) {
        write_escaped(j->file, key);
        fputs(": ", j->file);
    }
}

void cli_json_begin(cli_json *j, FILE *file)
{
    memset(j, 0, sizeof *j);
    j->file = file;
}

static void open_scope(cli_json *j, const char *key, char c)
{
    json_key(j, key);
    fputc(c, j->file);
    if (j->depth < 31)
        j->depth++;
    j->first[j->depth] = 1;
}

static void close_scope(cli_json *j, char c)
{
    int empty = j->first[j->depth];
    if (j->depth > 0)
        j->depth--;
    if (!empty)
        fprintf(j->file, "\n%*s", 2 * j->depth, "");
    fputc(c, j->file);
    if (j->depth == 0)
        fputc('\n', j->file);
}

void cli_json_object(cli_json *j, const char *key) { open_scope(j, key, '{'); }
void cli_json_array(cli_json *j, const char *key) { open_scope(j, key, '['); }
void cli_json_end_object(cli_json *j) { close_scope(j, '}'); }
void cli_json_end_array(cli_json *j) { close_scope(j, ']'); }

void cli_json_number(cli_json *j, const char *key, double value)
{
    json_key(j, key);
    if (isfinite(value))
        fprintf(j->file, "%.17g", value);
    else
        fputs("null", j->file);
}

void cli_json_integer(cli_json *j, const char *key, int64_t value)
{
    json_key(j, key);
    fprintf(j->file, "%lld", (long long)value);
}

void cli_json_string(cli_json *j, const char *key, const char *value)
{
    json_key(j, key);
    write_escaped(j->file, value);
}

int cli_report_open(cli_json *j, const char *command, const char *path)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "vebs %s: cannot write the report %s: %s\n", command, path, strerror(errno));
        return 1;
    }
    cli_json_begin(j, f);
    cli_json_object(j, NULL);
    cli_json_string(j, "schema", CLI_REPORT_SCHEMA);
    cli_json_integer(j, "version", CLI_REPORT_VERSION);
    cli_json_string(j, "command", command);
    cli_json_integer(j, "library_version", vebs_version_number());
    return 0;
}

int cli_report_close(cli_json *j, const char *command, const char *path)
{
    cli_json_end_object(j);
    int failed = ferror(j->file);
    if (fclose(j->file) != 0 || failed) {
        fprintf(stderr, "vebs %s: writing the report %s failed\n", command, path);
        return 1;
    }
    return 0;
}

void cli_report_part_pair(cli_json *j, const char *key, int64_t a, int64_t b, const cli_part_names *names)
{
    cli_json_object(j, key);
    cli_json_integer(j, "part_a", a);
    cli_json_integer(j, "part_b", b);
    const char *name_a = names ? cli_part_name(names, a) : NULL, *name_b = names ? cli_part_name(names, b) : NULL;
    if (name_a)
        cli_json_string(j, "name_a", name_a);
    if (name_b)
        cli_json_string(j, "name_b", name_b);
}
