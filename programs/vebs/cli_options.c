#include "cli_options.h"

#include "cli_messages.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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

/* ---- Parsing by the table -------------------------------------------------------------------- */

static const cli_option *find_option(const cli_command *c, const char *arg)
{
    for (size_t k = 0; k < c->count; k++) {
        const cli_option *o = &c->options[k];
        if (o->name && (strcmp(arg, o->name) == 0 || (o->alias && strcmp(arg, o->alias) == 0)))
            return o;
    }
    return NULL;
}

static const cli_option *find_operand(const cli_command *c)
{
    for (size_t k = 0; k < c->count; k++)
        if (c->options[k].kind == CLI_OPERAND)
            return &c->options[k];
    return NULL;
}

/* An integer of the row's range; 0 on success. */
static int parse_integer(const cli_option *o, const char *text, int32_t *out)
{
    return cli_parse_i32(text, out) != 0 || *out < o->min || *out > o->max ? -1 : 0;
}

/* Takes the value (or, for CLI_I32_PAIR, the two values) of the option argv[*i], advancing *i past
 * them, and stores it at `at`, within the command's options `base`. Returns 0, or 2 after a message. */
static int take_value(const char *command, const cli_option *o, int argc, char **argv, int *i, char *base)
{
    void *at = base + o->offset;
    if (o->kind == CLI_I32_PAIR) {
        if (*i + 2 >= argc)
            return cli_usage_error(command, o->missing ? o->missing : o->invalid);
        const char *a = argv[*i + 1], *b = argv[*i + 2];
        /* A pair of vertex indices may be stored as uint32_t[2]: its values are >= 0 then (min 0), and
         * a signed and an unsigned int32 of the same value share their representation. */
        int32_t *pair = at;
        if (parse_integer(o, a, &pair[0]) != 0 || parse_integer(o, b, &pair[1]) != 0)
            return cli_usage_error(command, o->invalid, a, b);
        *i += 2;
        return 0;
    }
    if (o->kind == CLI_FLAG) {
        *(int *)at = 1;
        return 0;
    }
    if (*i + 1 >= argc)
        return cli_usage_error(command, "option %s needs a value", argv[*i]);
    const char *v = argv[++*i];
    switch (o->kind) {
    case CLI_TEXT:
        *(const char **)at = v;
        return 0;
    case CLI_F64: {
        double x;
        if (cli_parse_f64(v, &x) != 0)
            return cli_usage_error(command, o->invalid, v);
        if (x < o->min || x > o->max)
            return cli_usage_error(command, o->outside ? o->outside : o->invalid, v);
        *(double *)at = x;
        return 0;
    }
    case CLI_I32:
        return parse_integer(o, v, at) != 0 ? cli_usage_error(command, o->invalid, v) : 0;
    case CLI_CHOICE:
        for (const cli_choice *w = o->choices; w->word; w++)
            if (strcmp(v, w->word) == 0) {
                *(int32_t *)at = w->number;
                return 0;
            }
        return cli_usage_error(command, o->invalid, v);
    case CLI_CUSTOM:
        return o->take(command, v, base);
    case CLI_HEADING: /* never found: headings and operands have no name */
    case CLI_OPERAND:
    case CLI_I32_PAIR:
    case CLI_FLAG:
        break;
    }
    return 0;
}

int cli_parse(const cli_command *c, int argc, char **argv, void *options)
{
    const char *command = argv[0];
    char *base = options;
    const cli_option *operand = find_operand(c);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const cli_option *o = find_option(c, a);
        if (o) {
            int code = take_value(command, o, argc, argv, &i, base);
            if (code != 0)
                return code;
            if (o->given)
                *(int *)(base + o->given - 1) = 1;
            continue;
        }
        int is_option = a[0] == '-';
        if (!is_option && operand) {
            const char **slot = (const char **)(base + operand->offset);
            if (*slot)
                return cli_usage_error(command, c->extra, a, *slot);
            *slot = a;
            continue;
        }
        if (!is_option && c->unexpected)
            return cli_usage_error(command, c->unexpected, a);
        cli_usage_error(command, c->unknown, a);
        if (c->usage_after_unknown)
            cli_usage(stdout, command, c);
        return 2;
    }
    return 0;
}

/* ---- The usage from the table ---------------------------------------------------------------- */

#define USAGE_WIDTH 100   /* columns the usage is wrapped to */
#define LABEL_WIDTH 22    /* at most this wide, the option labels are a column of their own */

/* A line being written: items go on it separated by a space, or on the next line at `indent` when
 * they would pass USAGE_WIDTH. */
typedef struct {
    FILE *file;
    int column, indent, empty;
} usage_line;

static void line_start(usage_line *l, FILE *file, int column, int indent)
{
    l->file = file, l->column = column, l->indent = indent, l->empty = 1;
}

static void line_put(usage_line *l, const char *item, int length)
{
    if (!l->empty && l->column + 1 + length > USAGE_WIDTH) {
        fprintf(l->file, "\n%*s", l->indent, "");
        l->column = l->indent;
    } else if (!l->empty) {
        fputc(' ', l->file);
        l->column++;
    }
    fprintf(l->file, "%.*s", length, item);
    l->column += length, l->empty = 0;
}

/* Puts the words of `text`, each an item. */
static void line_words(usage_line *l, const char *text)
{
    for (const char *p = text; *p;) {
        int length = (int)strcspn(p, " ");
        if (length > 0)
            line_put(l, p, length);
        p += length;
        p += strspn(p, " ");
    }
}

/* "--name VALUE" (the alias first when `with_alias`, "-o, --out FILE"; or the alias alone when not,
 * "-o FILE") into `out`; returns its length. */
static int label(const cli_option *o, int with_alias, char *out, size_t size)
{
    const char *value = o->value;
    if (o->kind == CLI_OPERAND)
        return snprintf(out, size, "%s", value);
    if (o->alias && with_alias)
        return snprintf(out, size, "%s, %s%s%s", o->alias, o->name, value ? " " : "", value ? value : "");
    return snprintf(out, size, "%s%s%s", o->alias ? o->alias : o->name, value ? " " : "", value ? value : "");
}

/* The synopsis: every row in order, required ones bare, others in brackets, alternatives sharing
 * them; the rows under a heading with an abbreviation are that abbreviation. */
static void print_synopsis(FILE *f, const char *name, const cli_command *c)
{
    int prefix = fprintf(f, "usage: vebs %s", name);
    usage_line l;
    line_start(&l, f, prefix, prefix + 1);
    l.empty = 0;
    for (size_t k = 0; k < c->count;) {
        const cli_option *o = &c->options[k];
        char item[512];
        int n = 0;
        if (o->kind == CLI_HEADING) {
            k++;
            if (o->value == NULL)
                continue;
            n = snprintf(item, sizeof item, "[%s]", o->value);
            while (k < c->count && c->options[k].kind != CLI_HEADING)
                k++;
            line_put(&l, item, n);
            continue;
        }
        size_t last = k; /* the alternatives of row k: the rows after it marked CLI_OR */
        while (last + 1 < c->count && (c->options[last + 1].flags & CLI_OR))
            last++;
        int bare = (o->flags & CLI_REQUIRED) && last == k, required = o->flags & CLI_REQUIRED;
        if (!bare)
            item[n++] = required ? '(' : '[';
        for (size_t r = k; r <= last; r++) {
            if (r > k)
                n += snprintf(item + n, sizeof item - (size_t)n, " | ");
            n += label(&c->options[r], 0, item + n, sizeof item - (size_t)n);
            if (c->options[r].flags & CLI_REPEAT)
                n += snprintf(item + n, sizeof item - (size_t)n, " ...");
        }
        if (!bare)
            item[n++] = required ? ')' : ']';
        line_put(&l, item, n);
        k = last + 1;
    }
    fputc('\n', f);
}

void cli_usage(FILE *f, const char *name, const cli_command *c)
{
    print_synopsis(f, name, c);
    fputs(c->description, f);
    int width = 0; /* the label column: as wide as the widest label that fits LABEL_WIDTH */
    for (size_t k = 0; k < c->count; k++) {
        char text[256];
        int n = c->options[k].kind == CLI_HEADING ? 0 : label(&c->options[k], 1, text, sizeof text);
        if (n <= LABEL_WIDTH && n > width)
            width = n;
    }
    for (size_t k = 0; k < c->count; k++) {
        const cli_option *o = &c->options[k];
        if (o->kind == CLI_HEADING) {
            fprintf(f, "%s\n", o->help);
            continue;
        }
        /* The labels of the rows explained together, then the help. */
        char text[512];
        int n = 0;
        for (; k + 1 < c->count && c->options[k].help == NULL; k++)
            n += label(&c->options[k], 1, text + n, sizeof text - (size_t)n),
                n += snprintf(text + n, sizeof text - (size_t)n, ", ");
        n += label(&c->options[k], 1, text + n, sizeof text - (size_t)n);
        int column = fprintf(f, "  %-*s  ", width, text);
        usage_line l;
        line_start(&l, f, column, 2 + width + 2);
        line_words(&l, c->options[k].help);
        fputc('\n', f);
    }
    if (c->notes)
        fputs(c->notes, f);
}
