/* The commands' reports: a JSON tree built with jansson, container by container, and written
 * indented when the report is closed; the frame every report shares (docs/reports.md, the key lists
 * in docs/report-keys.json). */
#ifndef VEBS_CLI_JSON_H
#define VEBS_CLI_JSON_H

#include "cli_part_names.h"

#include <jansson.h>
#include <stdint.h>
#include <stdio.h>

#define CLI_JSON_DEPTH 32

typedef struct cli_json {
    FILE *file;
    json_t *root;
    json_t *open[CLI_JSON_DEPTH]; /* the open containers, innermost last (borrowed from root) */
    int depth;
    int failed; /* jansson could not allocate (or nesting deeper than CLI_JSON_DEPTH): the tree is incomplete */
} cli_json;
void cli_json_object(cli_json *j, const char *key); /* key NULL inside arrays or at top level */
void cli_json_array(cli_json *j, const char *key);
void cli_json_end_object(cli_json *j);
void cli_json_end_array(cli_json *j);
void cli_json_number(cli_json *j, const char *key, double value); /* null when not finite */
void cli_json_integer(cli_json *j, const char *key, int64_t value);
/* A string; bytes that are not UTF-8 (a file name in another encoding) become U+FFFD. */
void cli_json_string(cli_json *j, const char *key, const char *value);

/* The report schema's name and version, the first two keys of every report. */
#define CLI_REPORT_SCHEMA "vebs-report"
#define CLI_REPORT_VERSION 1

/* Opens `path` for `vebs <command>`'s report and begins the top-level object with the keys every
 * report has: "schema", "version", "command", "library_version". 0, or 1 after a message naming the
 * command and the path. */
int cli_report_open(cli_json *j, const char *command, const char *path);

/* Ends the top-level object, writes the tree and closes the file: 0, or 1 after "vebs <command>:
 * writing the report PATH failed" (a write error or a failed close, e.g. a full disk) or "... out of
 * memory". */
int cli_report_close(cli_json *j, const char *command, const char *path);

/* Begins one entry of a "part_pairs" array (or the object `key` when not NULL): "part_a" and
 * "part_b", a <= b, and "name_a", "name_b" for the parts `names` (NULL: none) names; the caller adds
 * the counts and ends the object. */
void cli_report_part_pair(cli_json *j, const char *key, int64_t a, int64_t b, const cli_part_names *names);

#endif
