/* vebs: the command-line host of libvebs. Each subcommand lives in cmd_<name>.c. */
#include "commands.h"
#include "vebs/vebs.h"

#include <stdio.h>
#include <string.h>

typedef struct {
    const char *name;
    const cli_command *command;
    const char *summary;
} command;

static const command COMMANDS[] = {
#define VEBS_COMMAND(name, summary) {#name, &cmd_##name, summary},
    VEBS_COMMANDS
#undef VEBS_COMMAND
};

static void usage(FILE *f)
{
    fprintf(f, "usage: vebs <command> [options]   (libvebs %d.%d.%d)\n\ncommands:\n", VEBS_VERSION_MAJOR,
            VEBS_VERSION_MINOR, VEBS_VERSION_PATCH);
    for (size_t i = 0; i < sizeof COMMANDS / sizeof COMMANDS[0]; i++)
        fprintf(f, "  %-12s %s\n", COMMANDS[i].name, COMMANDS[i].summary);
    fprintf(f, "\n'vebs <command> --help' describes a command's options.\n");
}

/* The one --help rule of every command: --help or -h anywhere among its arguments. */
static int wants_help(int argc, char **argv)
{
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0)
            return 1;
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (strcmp(argv[1], "--version") == 0) {
        int v = vebs_version_number();
        printf("vebs %d.%d.%d\n", v / 10000, v / 100 % 100, v % 100);
        return 0;
    }
    for (size_t i = 0; i < sizeof COMMANDS / sizeof COMMANDS[0]; i++)
        if (strcmp(argv[1], COMMANDS[i].name) == 0) {
            if (wants_help(argc - 1, argv + 1)) {
                cli_usage(stdout, COMMANDS[i].name, COMMANDS[i].command);
                return 0;
            }
            return COMMANDS[i].command->run(argc - 1, argv + 1);
        }
    fprintf(stderr, "vebs: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
