/* A command's options as a table, as libgit2's CLI keeps them: each row names an option, says where its
 * value goes in the command's options struct and how it is checked, and carries its help. cli_parse
 * reads a command line by the table and cli_usage prints the command's usage from the same rows, so
 * the usage and the parsing cannot disagree. Also strict numbers and vertex ranges. */
#ifndef VEBS_CLI_OPTIONS_H
#define VEBS_CLI_OPTIONS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef enum {
    CLI_HEADING,  /* no option: `help` heads the rows after it in the usage; `value`, when given, stands
                     for them in the synopsis (e.g. "[rig options]") */
    CLI_OPERAND,  /* an argument that is no option (a const char *), named `value` in the usage; a second
                     one is an error (cli_command.extra) */
    CLI_TEXT,     /* --name VALUE: the text (const char *) */
    CLI_F64,      /* --name X: a double in [min, max] */
    CLI_I32,      /* --name N: an int32_t in [min, max] */
    CLI_I32_PAIR, /* --name A B: two int32_t in [min, max], an array of two */
    CLI_CHOICE,   /* --name WORD: the number of one of the words of `choices` (int32_t) */
    CLI_CUSTOM,   /* --name VALUE: `take` checks and stores it */
    CLI_FLAG      /* --name: sets an int to 1 (no value) */
} cli_kind;

/* Row flags, for the synopsis: a required option is shown without brackets, an alternative to the row
 * before it shares its brackets ("[--a X | --b Y]"), a repeatable one ends with "...". */
enum { CLI_REQUIRED = 1, CLI_OR = 2, CLI_REPEAT = 4 };

typedef struct {
    const char *word;
    int32_t number;
} cli_choice;

typedef struct {
    cli_kind kind;
    const char *name, *alias; /* "--out" and "-o"; alias NULL when there is none */
    const char *value;        /* the value in the usage: "FILE", "A B", "on|off" (NULL: no value) */
    const char *help;         /* NULL: explained on the next row's line ("--kappa K, --theta T  ...") */
    int32_t flags;            /* CLI_REQUIRED, CLI_OR, CLI_REPEAT */
    size_t offset;            /* of the value in the command's options struct */
    size_t given;             /* CLI_GIVEN(type, field): an int set to 1 when the option is given; 0: none */
    double min, max;          /* CLI_F64, CLI_I32, CLI_I32_PAIR: the values allowed */
    const char *invalid;      /* the message for a bad value: a format given the value (and the second
                                 value of a pair) */
    const char *outside;      /* the message for a number outside [min, max] (NULL: `invalid`) */
    const char *missing;      /* CLI_I32_PAIR: the message when a value is missing (NULL: `invalid`) */
    const cli_choice *choices; /* CLI_CHOICE: ended by a NULL word */
    /* CLI_CUSTOM: stores `value` into the command's options; returns 0, or an exit code after a message. */
    int (*take)(const char *command, const char *value, void *options);
} cli_option;

#define CLI_GIVEN(type, field) (offsetof(type, field) + 1)

typedef struct {
    /* Runs the command: argv[0] is the command's name. Returns the process exit code. */
    int (*run)(int argc, char **argv);
    const cli_option *options;
    size_t count;
    const char *description; /* printed after the synopsis */
    const char *notes;       /* printed after the options (NULL: none) */
    const char *unknown;     /* the message for an unknown option: a format given it */
    const char *unexpected;  /* for an argument that is no option, when the command takes no operand
                                (NULL: `unknown`) */
    const char *extra;       /* for a second operand: a format given it and the first */
    int usage_after_unknown; /* print the usage (to stdout) after the unknown-option message */
} cli_command;

/* In a cli_command initializer: the rows, an array, and their count. */
#define CLI_TABLE(rows) .options = (rows), .count = sizeof(rows) / sizeof((rows)[0])

/* Reads argv[1..argc-1] into `options` by the command's table; argv[0] is the command's name, which
 * the messages use. Options may come in any order (a repeated one keeps the last value; CLI_CUSTOM
 * decides for itself); an argument starting with '-' that names no row is an unknown option. The
 * operand's field must be NULL before. Returns 0, or 2 after printing a usage error. */
int cli_parse(const cli_command *command, int argc, char **argv, void *options);
/* The usage of `vebs <name>`: the synopsis, the description, every option's help and the notes. */
void cli_usage(FILE *file, const char *name, const cli_command *command);

/* Strict numeric parsing: the whole string must be a number; returns 0 on success. */
int cli_parse_f64(const char *text, double *out);
int cli_parse_i32(const char *text, int32_t *out);
/* Vertex ranges "0-14061,20000-20010,5": fills ranges (2 per range, inclusive), returns the count, or
 * -1 on malformed text or when more than `capacity` ranges are given. */
int cli_parse_ranges(const char *text, uint32_t *ranges, int capacity);

#endif
