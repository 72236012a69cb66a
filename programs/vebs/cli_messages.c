#include "cli_messages.h"

#include <stdarg.h>
#include <stdio.h>

#include "vebs/vebs.h"

int cli_fail(const char *command, const char *what, int32_t status)
{
    fprintf(stderr, "vebs %s: %s: %s: %s\n", command, what, vebs_status_string(status), vebs_last_error_message());
    return 1;
}

int cli_usage_error(const char *command, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fprintf(stderr, "vebs %s: ", command);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    return 2;
}
