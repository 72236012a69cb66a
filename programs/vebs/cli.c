#include "cli.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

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

static int compare_strings(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

char **cli_list_obj(const char *dir)
{
    DIR *d = opendir(dir);
    if (d == NULL)
        return NULL;
    size_t count = 0, capacity = 64;
    char **list = malloc(capacity * sizeof *list);
    struct dirent *e;
    while (list && (e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        if (n < 5 || strcmp(e->d_name + n - 4, ".obj") != 0)
            continue;
        if (count + 1 >= capacity) {
            char **grown = realloc(list, 2 * capacity * sizeof *list);
            if (grown == NULL) {
                cli_free_list((list[count] = NULL, list));
                list = NULL;
                break;
            }
            list = grown, capacity *= 2;
        }
        list[count++] = cli_join(dir, e->d_name);
    }
    closedir(d);
    if (list == NULL) {
        errno = ENOMEM;
        return NULL;
    }
    list[count] = NULL;
    qsort(list, count, sizeof *list, compare_strings);
    return list;
}

void cli_free_list(char **list)
{
    for (char **p = list; p && *p; p++)
        free(*p);
    free(list);
}

char *cli_stem(const char *path)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    size_t n = strlen(base);
    if (n > 4 && strcmp(base + n - 4, ".obj") == 0)
        n -= 4;
    char *s = malloc(n + 1);
    if (s) {
        memcpy(s, base, n);
        s[n] = '\0';
    }
    return s;
}

char *cli_join(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s/%s", dir, name);
    return s;
}

char *cli_read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    size_t size = 0, capacity = 1 << 16;
    char *text = malloc(capacity);
    for (size_t got; text && (got = fread(text + size, 1, capacity - size - 1, f)) > 0;) {
        size += got;
        if (size + 1 == capacity) {
            char *grown = realloc(text, capacity *= 2);
            if (grown == NULL)
                free(text);
            text = grown;
        }
    }
    int failed = ferror(f);
    fclose(f);
    if (text == NULL) {
        errno = ENOMEM;
        return NULL;
    }
    if (failed) {
        free(text);
        errno = EIO;
        return NULL;
    }
    text[size] = '\0';
    return text;
}

int cli_same_file(const char *a, const char *b)
{
    char *x = realpath(a, NULL), *y = realpath(b, NULL);
    int same = x && y && strcmp(x, y) == 0;
    free(x), free(y);
    return same;
}

uint32_t cli_vertex_count(const vebs_mesh *mesh)
{
    int64_t n = 0;
    vebs_mesh_get_i64(mesh, VEBS_MESH_VERTEX_COUNT, &n);
    return (uint32_t)n;
}

int cli_make_dir(const char *dir)
{
    struct stat st;
    if (stat(dir, &st) == 0)
        return S_ISDIR(st.st_mode) ? 0 : -1;
    return mkdir(dir, 0755);
}

double cli_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void write_escaped(FILE *f, const char *text)
{
    fputc('"', f);
    for (const char *c = text; *c; c++)
        if (*c == '"' || *c == '\\')
            fprintf(f, "\\%c", *c);
        else if ((unsigned char)*c < 0x20)
            fprintf(f, "\\u%04x", (unsigned)(unsigned char)*c);
        else
            fputc(*c, f);
    fputc('"', f);
}

static void json_key(cli_json *j, const char *key)
{
    if (j->depth > 0) {
        if (!j->first[j->depth])
            fputc(',', j->file);
        j->first[j->depth] = 0;
        fprintf(j->file, "\n%*s", 2 * j->depth, "");
    }
    if (key) {
        write_escaped(j->file, key);
        fputs(": ", j->file);
    }
}

void cli_json_begin(cli_json *j, FILE *file)
{
    memset(j, 0, sizeof *j);
    j->file = file;
}

static void open_scope(cli_json *j, const char *key, char c)
{
    json_key(j, key);
    fputc(c, j->file);
    if (j->depth < 31)
        j->depth++;
    j->first[j->depth] = 1;
}

static void close_scope(cli_json *j, char c)
{
    int empty = j->first[j->depth];
    if (j->depth > 0)
        j->depth--;
    if (!empty)
        fprintf(j->file, "\n%*s", 2 * j->depth, "");
    fputc(c, j->file);
    if (j->depth == 0)
        fputc('\n', j->file);
}

void cli_json_object(cli_json *j, const char *key) { open_scope(j, key, '{'); }
void cli_json_array(cli_json *j, const char *key) { open_scope(j, key, '['); }
void cli_json_end_object(cli_json *j) { close_scope(j, '}'); }
void cli_json_end_array(cli_json *j) { close_scope(j, ']'); }

void cli_json_number(cli_json *j, const char *key, double value)
{
    json_key(j, key);
    if (isfinite(value))
        fprintf(j->file, "%.17g", value);
    else
        fputs("null", j->file);
}

void cli_json_integer(cli_json *j, const char *key, int64_t value)
{
    json_key(j, key);
    fprintf(j->file, "%lld", (long long)value);
}

void cli_json_string(cli_json *j, const char *key, const char *value)
{
    json_key(j, key);
    write_escaped(j->file, value);
}
