/* A small JSON writer with automatic commas, for the commands' reports. */
#ifndef VEBS_CLI_JSON_H
#define VEBS_CLI_JSON_H

#include <stdint.h>
#include <stdio.h>

typedef struct cli_json {
    FILE *file;
    int depth;
    int first[32];
} cli_json;
void cli_json_begin(cli_json *j, FILE *file);
void cli_json_object(cli_json *j, const char *key); /* key NULL inside arrays or at top level */
void cli_json_array(cli_json *j, const char *key);
void cli_json_end_object(cli_json *j);
void cli_json_end_array(cli_json *j);
void cli_json_number(cli_json *j, const char *key, double value);
void cli_json_integer(cli_json *j, const char *key, int64_t value);
void cli_json_string(cli_json *j, const char *key, const char *value);

#endif
