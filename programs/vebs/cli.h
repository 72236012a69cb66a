/* The vebs command-line program: shared helpers of its subcommands (one file per subcommand). */
#ifndef VEBS_CLI_H
#define VEBS_CLI_H

#include <stdint.h>
#include <stdio.h>

#include "vebs/vebs.h"

/* Each subcommand: argv[0] is the subcommand's name. Returns the process exit code. */
typedef int (*cli_command_fn)(int argc, char **argv);

/* Prints "vebs <command>: <what>: <status>: <library message>" to stderr; returns 1 (an exit code). */
int cli_fail(const char *command, const char *what, int32_t status);
/* Prints "vebs <command>: <message>" to stderr; returns 2 (usage error exit code). */
int cli_usage_error(const char *command, const char *format, ...);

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

/* The *.obj files of a folder, sorted by name; returns a NULL-terminated malloc'd list of malloc'd
 * full paths, or NULL (with errno set) when the folder cannot be read. */
char **cli_list_obj(const char *dir);
void cli_free_list(char **list);
/* The file name without folder and without ".obj". Newly allocated. */
char *cli_stem(const char *path);
/* Joins folder and file name. Newly allocated. */
char *cli_join(const char *dir, const char *name);
/* The whole file as a NUL-terminated string. Newly allocated; NULL with errno set when it cannot be
 * opened or read (EIO) or memory runs out (ENOMEM). */
char *cli_read_text(const char *path);
/* Nonzero when both paths resolve (realpath) to the same file. */
int cli_same_file(const char *a, const char *b);
/* The vertex count of a mesh. */
uint32_t cli_vertex_count(const vebs_mesh *mesh);
/* Creates a folder if it does not exist; returns 0 on success. */
int cli_make_dir(const char *dir);
/* Monotonic seconds. */
double cli_now(void);

/* A small JSON writer with automatic commas. */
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
