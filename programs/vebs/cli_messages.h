/* What vebs says when something fails, always in the terms of the command the user typed. */
#ifndef VEBS_CLI_MESSAGES_H
#define VEBS_CLI_MESSAGES_H

#include <stdint.h>

/* Prints "vebs <command>: <what>: <status>: <library message>" to stderr; returns 1 (an exit code). */
int cli_fail(const char *command, const char *what, int32_t status);
/* Prints "vebs <command>: <message>" to stderr; returns 2 (usage error exit code). */
int cli_usage_error(const char *command, const char *format, ...);

#endif
