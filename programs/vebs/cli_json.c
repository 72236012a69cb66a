/* The reports as jansson trees: each value is set in the innermost open container; the tree is
 * written with a 2-space indent, keys in the order they were set, reals with 17 significant digits
 * (each reads back to the same double). jansson refuses non-finite reals and strings that are not
 * UTF-8: the first are written null, the second with U+FFFD for each byte that begins no UTF-8
 * sequence. */
#include "cli_json.h"

#include "base/utf8.h"
#include "vebs/vebs.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Sets `value` (a new reference, NULL when jansson failed to make it) in the innermost container. */
static void add(cli_json *j, const char *key, json_t *value)
{
    json_t *parent = j->depth > 0 && j->depth <= CLI_JSON_DEPTH ? j->open[j->depth - 1] : NULL;
    int status = json_is_object(parent) ? json_object_set_new(parent, key, value)
                                        : json_array_append_new(parent, value);
    if (status != 0)
        j->failed = 1;
}

static void open_scope(cli_json *j, const char *key, json_t *container)
{
    if (j->depth == 0) {
        json_decref(j->root);
        j->root = container;
        j->failed |= container == NULL;
    } else {
        add(j, key, container);
    }
    if (j->depth < CLI_JSON_DEPTH)
        j->open[j->depth] = j->failed ? NULL : container;
    else
        j->failed = 1;
    j->depth++;
}

static void close_scope(cli_json *j)
{
    if (j->depth > 0)
        j->depth--;
}

void cli_json_object(cli_json *j, const char *key) { open_scope(j, key, json_object()); }
void cli_json_array(cli_json *j, const char *key) { open_scope(j, key, json_array()); }
void cli_json_end_object(cli_json *j) { close_scope(j); }
void cli_json_end_array(cli_json *j) { close_scope(j); }

void cli_json_number(cli_json *j, const char *key, double value)
{
    add(j, key, isfinite(value) ? json_real(value) : json_null());
}

void cli_json_integer(cli_json *j, const char *key, int64_t value)
{
    add(j, key, json_integer((json_int_t)value));
}

/* `text` as a JSON string, each byte that begins no UTF-8 sequence replaced by U+FFFD. */
static json_t *utf8_string(const char *text)
{
    const unsigned char *t = (const unsigned char *)text;
    size_t n = strlen(text), i = 0, k;
    while (i < n && (k = vebs__utf8_length(t + i, n - i)) > 0)
        i += k;
    if (i == n)
        return json_stringn(text, n);
    char *copy = malloc(3 * n + 1), *out = copy;
    if (copy == NULL)
        return NULL;
    for (i = 0; i < n; i += k ? k : 1) {
        k = vebs__utf8_length(t + i, n - i);
        memcpy(out, k ? text + i : "\xEF\xBF\xBD", k ? k : 3);
        out += k ? k : 3;
    }
    json_t *s = json_stringn(copy, (size_t)(out - copy));
    free(copy);
    return s;
}

void cli_json_string(cli_json *j, const char *key, const char *value)
{
    add(j, key, utf8_string(value));
}

int cli_report_open(cli_json *j, const char *command, const char *path)
{
    memset(j, 0, sizeof *j);
    j->file = fopen(path, "w");
    if (j->file == NULL) {
        fprintf(stderr, "vebs %s: cannot write the report %s: %s\n", command, path, strerror(errno));
        return 1;
    }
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
    int out_of_memory = j->failed || j->root == NULL, failed = out_of_memory;
    if (!failed && json_dumpf(j->root, j->file, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17)) != 0)
        failed = 1, out_of_memory = !ferror(j->file); /* jansson failed, not the file */
    failed = failed || fputc('\n', j->file) == EOF || ferror(j->file);
    json_decref(j->root);
    j->root = NULL;
    if (fclose(j->file) != 0 || failed) {
        fprintf(stderr, "vebs %s: writing the report %s failed%s\n", command, path,
                out_of_memory ? ": out of memory" : "");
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
