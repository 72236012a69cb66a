/* The ICT template's expressions, for the tests and benchmarks on the ICT head: the OBJ files of
 * FaceXModel but the neutral (generic_neutral_mesh.obj) and the identity components (identity*.obj),
 * named without .obj and sorted by name. Header-only (static functions) so that tests/ and bench/
 * programs share one definition. */
#ifndef VEBS_ICT_EXPRESSIONS_H
#define VEBS_ICT_EXPRESSIONS_H

#include <dirent.h>
#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static inline int ict_expressions_compare(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Frees the `count` names of ict_expressions_list and the array (NULL is a no-op). */
static inline void ict_expressions_free(char **names, uint32_t count)
{
    if (names == NULL)
        return;
    for (uint32_t i = 0; i < count; i++)
        free(names[i]);
    free(names);
}

/* The expressions in `folder` (the ICT data's FaceXModel/): each name newly allocated without .obj,
 * sorted; `*count` receives how many. Returns NULL when the folder cannot be opened or memory runs
 * out (errno says which). The caller frees the result with ict_expressions_free. */
static inline char **ict_expressions_list(const char *folder, uint32_t *count)
{
    *count = 0;
    DIR *d = opendir(folder);
    if (d == NULL)
        return NULL;
    uint32_t n = 0, capacity = 64;
    char **names = malloc(capacity * sizeof *names);
    for (struct dirent *e; names != NULL && (e = readdir(d)) != NULL;) {
        size_t len = strlen(e->d_name);
        if (len < 5 || strcmp(e->d_name + len - 4, ".obj") != 0 || strncmp(e->d_name, "identity", 8) == 0 ||
            strcmp(e->d_name, "generic_neutral_mesh.obj") == 0)
            continue;
        if (n == capacity) {
            char **grown = realloc(names, 2 * capacity * sizeof *names);
            if (grown == NULL) {
                ict_expressions_free(names, n);
                names = NULL;
                break;
            }
            names = grown, capacity *= 2;
        }
        if ((names[n] = malloc(len - 3)) == NULL) {
            ict_expressions_free(names, n);
            names = NULL;
            break;
        }
        memcpy(names[n], e->d_name, len - 4);
        names[n++][len - 4] = '\0';
    }
    closedir(d);
    if (names == NULL) {
        errno = ENOMEM;
        return NULL;
    }
    qsort(names, n, sizeof *names, ict_expressions_compare);
    *count = n;
    return names;
}

#endif
