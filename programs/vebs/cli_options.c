#include "cli_options.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <stdlib.h>

#include "cli_messages.h"

const char *cli_arg_value(int argc, char **argv, int *i, const char *command)
{
    if (*i + 1 >= argc) {
        cli_usage_error(command, "option %s needs a value", argv[*i]);
        return NULL;
    }
    return argv[++*i];
}

int cli_option_take(int argc, char **argv, int *i, const char *command, const char *const *names, int count,
                    int *which, const char **value)
{
    for (*which = 0; *which < count; ++*which)
        if (strcmp(argv[*i], names[*which]) == 0)
            return (*value = cli_arg_value(argc, argv, i, command)) != NULL ? 1 : 2;
    return 0;
}

int cli_parse_f64(const char *text, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

int cli_parse_i32(const char *text, int32_t *out)
{
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE || v < INT32_MIN || v > INT32_MAX)
        return -1;
    *out = (int32_t)v;
    return 0;
}

static int parse_u32(const char **s, uint32_t *out)
{
    char *end;
    errno = 0;
    if (**s < '0' || **s > '9')
        return -1;
    unsigned long v = strtoul(*s, &end, 10);
    if (errno == ERANGE || v > UINT32_MAX)
        return -1;
    *out = (uint32_t)v;
    *s = end;
    return 0;
}

int cli_parse_ranges(const char *text, uint32_t *ranges, int capacity)
{
    int count = 0;
    const char *s = text;
    while (*s) {
        uint32_t a, b;
        if (parse_u32(&s, &a) != 0)
            return -1;
        b = a;
        if (*s == '-') {
            s++;
            if (parse_u32(&s, &b) != 0 || b < a)
                return -1;
        }
        if (count >= capacity)
            return -1;
        ranges[2 * count] = a, ranges[2 * count + 1] = b;
        count++;
        if (*s == ',')
            s++;
        else if (*s != '\0')
            return -1;
    }
    return count;
}
