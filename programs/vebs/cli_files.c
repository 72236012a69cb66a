#include "cli_files.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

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
        if (n < 5 || strcasecmp(e->d_name + n - 4, ".obj") != 0) /* .obj, .OBJ, .Obj ... */
            continue;
        char *path = cli_join(dir, e->d_name);
        struct stat st;
        if (path && (stat(path, &st) != 0 || !S_ISREG(st.st_mode))) { /* a folder named x.obj */
            free(path);
            continue;
        }
        if (count + 1 >= capacity) {
            char **grown = realloc(list, 2 * capacity * sizeof *list);
            if (grown == NULL) {
                cli_free_list((list[count] = NULL, list));
                list = NULL;
                break;
            }
            list = grown, capacity *= 2;
        }
        list[count++] = path;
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
    if (n > 4 && strcasecmp(base + n - 4, ".obj") == 0)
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
