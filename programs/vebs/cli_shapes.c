#include "cli_shapes.h"
#include "cli_files.h"
#include "cli_messages.h"

#include <errno.h>
#include <fnmatch.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define IDENTITY_PATTERN "identity[0-9][0-9][0-9]"

int cli_shapes_add(const char *command, const char *option, const char *pattern, cli_shape_options *o)
{
    int exclude = strcmp(option, "--exclude") == 0;
    int *count = exclude ? &o->exclude_count : &o->include_count;
    if (*count == CLI_MAX_PATTERNS)
        return cli_usage_error(command, "more than %d %s patterns", CLI_MAX_PATTERNS, option);
    (exclude ? o->exclude : o->include)[(*count)++] = pattern;
    return 0;
}

int cli_shapes_given(const cli_shape_options *o)
{
    return o->include_count || o->exclude_count || o->shapes_file;
}

/* The names of --shapes FILE: one a line, '#' comments, blank lines skipped, ".obj" (any case)
 * dropped. A malloc'd NULL-terminated list of malloc'd names. */
static char **read_names(const char *command, const char *path, int *code)
{
    char *text = cli_read_text(path);
    *code = 0;
    if (text == NULL) {
        fprintf(stderr, "vebs %s: --shapes %s: %s\n", command, path, strerror(errno));
        *code = 1;
        return NULL;
    }
    size_t count = 0, capacity = 16;
    char **names = malloc(capacity * sizeof *names);
    for (char *line = text; names && line && *line;) {
        char *end = strchr(line, '\n'), *next = end ? end + 1 : NULL;
        if (end)
            *end = '\0';
        char *hash = strchr(line, '#');
        if (hash)
            *hash = '\0';
        while (*line == ' ' || *line == '\t')
            line++;
        size_t n = strlen(line);
        while (n > 0 && (line[n - 1] == ' ' || line[n - 1] == '\t' || line[n - 1] == '\r'))
            line[--n] = '\0';
        if (n > 0) {
            if (count + 1 >= capacity) {
                char **grown = realloc(names, 2 * capacity * sizeof *names);
                if (grown == NULL)
                    break;
                names = grown, capacity *= 2;
            }
            names[count++] = cli_stem(line);
        }
        line = next;
    }
    free(text);
    if (names == NULL) {
        *code = cli_usage_error(command, "out of memory reading --shapes %s", path);
        return NULL;
    }
    names[count] = NULL;
    return names;
}

int cli_shapes_select(const char *command, const char *dir, char **listed, const char *rest,
                      const cli_shape_options *o, const char ***paths, uint32_t *count, uint32_t *identity_skipped)
{
    size_t n = 0;
    while (listed[n])
        n++;
    *paths = malloc((n + 1) * sizeof **paths);
    *count = 0, *identity_skipped = 0;
    char **stems = calloc(n + 1, sizeof *stems);
    int include_hits[CLI_MAX_PATTERNS] = {0}, exclude_hits[CLI_MAX_PATTERNS] = {0}, code = 0;
    char **names = NULL;
    if (o->shapes_file && (names = read_names(command, o->shapes_file, &code)) == NULL) {
        free(stems);
        return code;
    }
    size_t name_count = 0;
    while (names && names[name_count])
        name_count++;
    char *found = calloc(name_count + 1, 1);
    if (*paths == NULL || stems == NULL || found == NULL)
        code = cli_usage_error(command, "out of memory listing the source shapes");
    for (size_t i = 0; code == 0 && i < n; i++) {
        if (rest && cli_same_file(listed[i], rest))
            continue;
        char *stem = stems[i] = cli_stem(listed[i]);
        if (stem == NULL) {
            code = cli_usage_error(command, "out of memory listing the source shapes");
            break;
        }
        int take = names == NULL && o->include_count == 0, asked = 0;
        for (size_t k = 0; k < name_count; k++)
            if (strcmp(names[k], stem) == 0)
                take = asked = found[k] = 1;
        for (int k = 0; k < o->include_count; k++)
            if (fnmatch(o->include[k], stem, 0) == 0)
                take = asked = include_hits[k] = 1;
        for (int k = 0; k < o->exclude_count; k++)
            if (fnmatch(o->exclude[k], stem, 0) == 0)
                take = 0, exclude_hits[k] = 1;
        if (take && !asked && fnmatch(IDENTITY_PATTERN, stem, 0) == 0) {
            take = 0;
            (*identity_skipped)++;
        }
        if (take)
            (*paths)[(*count)++] = listed[i];
    }
    for (int k = 0; code == 0 && k < o->include_count; k++)
        if (!include_hits[k])
            code = cli_usage_error(command, "--include '%s' matches no shape in %s", o->include[k], dir);
    for (int k = 0; code == 0 && k < o->exclude_count; k++)
        if (!exclude_hits[k])
            code = cli_usage_error(command, "--exclude '%s' matches no shape in %s", o->exclude[k], dir);
    for (size_t k = 0; code == 0 && k < name_count; k++)
        if (!found[k])
            code = cli_usage_error(command, "--shapes %s names '%s', but %s has no %s.obj", o->shapes_file, names[k],
                                   dir, names[k]);
    if (code == 0 && *count == 0)
        code = cli_usage_error(command, "no source shapes left in %s (%zu .obj files%s%s)", dir, n,
                               cli_shapes_given(o) ? " before --include, --exclude and --shapes" : "",
                               *identity_skipped ? "; identity components are left out unless --include "
                                                   "'identity*' asks for them" : "");
    for (size_t i = 0; i < n; i++)
        free(stems[i]);
    free(stems);
    cli_free_list(names);
    free(found);
    if (code != 0) {
        free(*paths);
        *paths = NULL;
    }
    return code;
}
