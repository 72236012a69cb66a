/* Status codes, their names, and the thread-local message of the last failing call. */
#include "base/core.h"

#include <stdio.h>
#include <string.h>

static _Thread_local char t_message[1024];

int32_t vebs__fail(int32_t status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(t_message, sizeof t_message, format, args);
    va_end(args);
    return status;
}

int32_t vebs__fail_within(int32_t status, const char *format, ...)
{
    char inner[sizeof t_message];
    memcpy(inner, t_message, sizeof inner);
    va_list args;
    va_start(args, format);
    int n = vsnprintf(t_message, sizeof t_message, format, args);
    va_end(args);
    if (n >= 0 && (size_t)n < sizeof t_message)
        snprintf(t_message + n, sizeof t_message - (size_t)n, ": %s", inner);
    return status;
}

int32_t vebs__out_of_memory(const char *what)
{
    return vebs__fail(VEBS_ERROR_OUT_OF_MEMORY, "out of memory while allocating %s", what);
}

void vebs__clear_error(void) { t_message[0] = '\0'; }

VEBS_API const char *vebs_last_error_message(void) { return t_message; }

VEBS_API const char *vebs_status_string(int32_t status)
{
    switch (status) {
    case VEBS_OK: return "VEBS_OK";
    case VEBS_WARNING_DEGENERATE: return "VEBS_WARNING_DEGENERATE";
    case VEBS_WARNING_NOT_CONVERGED: return "VEBS_WARNING_NOT_CONVERGED";
    case VEBS_ERROR_INVALID_ARGUMENT: return "VEBS_ERROR_INVALID_ARGUMENT";
    case VEBS_ERROR_OUT_OF_MEMORY: return "VEBS_ERROR_OUT_OF_MEMORY";
    case VEBS_ERROR_PARSE: return "VEBS_ERROR_PARSE";
    case VEBS_ERROR_IO: return "VEBS_ERROR_IO";
    case VEBS_ERROR_OUT_OF_RANGE: return "VEBS_ERROR_OUT_OF_RANGE";
    case VEBS_ERROR_NON_FINITE: return "VEBS_ERROR_NON_FINITE";
    case VEBS_ERROR_EMPTY: return "VEBS_ERROR_EMPTY";
    case VEBS_ERROR_TOO_LARGE: return "VEBS_ERROR_TOO_LARGE";
    case VEBS_ERROR_MISMATCH: return "VEBS_ERROR_MISMATCH";
    case VEBS_ERROR_NOT_ASSEMBLED: return "VEBS_ERROR_NOT_ASSEMBLED";
    case VEBS_ERROR_STALE: return "VEBS_ERROR_STALE";
    case VEBS_ERROR_NOT_POSITIVE_DEFINITE: return "VEBS_ERROR_NOT_POSITIVE_DEFINITE";
    case VEBS_ERROR_CANCELLED: return "VEBS_ERROR_CANCELLED";
    case VEBS_ERROR_UNKNOWN_KEY: return "VEBS_ERROR_UNKNOWN_KEY";
    case VEBS_ERROR_BUFFER_TOO_SMALL: return "VEBS_ERROR_BUFFER_TOO_SMALL";
    case VEBS_ERROR_NUMERICAL: return "VEBS_ERROR_NUMERICAL";
    case VEBS_ERROR_INTERNAL: return "VEBS_ERROR_INTERNAL";
    default: return "VEBS_UNKNOWN_STATUS";
    }
}
