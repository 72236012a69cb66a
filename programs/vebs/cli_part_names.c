#include "cli_part_names.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Room for labels 0 .. count - 1, the new ones unnamed. */
static int grow(cli_part_names *p, uint32_t count)
{
    char **names = realloc(p->names, count * sizeof *names);
    if (names == NULL)
        return 1;
    memset(names + p->count, 0, (count - p->count) * sizeof *names);
    p->names = names, p->count = count;
    return 0;
}

int cli_part_names_read(const char *command, const char *path, cli_part_names *out)
{
    const uint32_t parts = CLI_PART_NAMES_MAX;
    memset(out, 0, sizeof *out);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "vebs %s: --parts %s: %s\n", command, path, strerror(errno));
        return 1;
    }
    char line[512];
    int code = 0;
    for (unsigned number = 1; code == 0 && fgets(line, sizeof line, f); number++) {
        long label = -1;
        char name[256], rest[2];
        if (strncmp(line, "# part ", 7) != 0 || !isdigit((unsigned char)line[7]))
            continue; /* another comment, e.g. "# part of each vertex: ..." */
        int fields = sscanf(line + 7, "%ld %255s %1s", &label, name, rest);
        if (fields != 2 || label < 0 || (unsigned long)label >= parts) {
            fprintf(stderr,
                    "vebs %s: --parts %s: line %u: '# part N name' needs a label N in 0 .. %u and a "
                    "one-word name\n",
                    command, path, number, parts - 1);
            code = 1;
        } else if ((uint32_t)label >= out->count && grow(out, (uint32_t)label + 1) != 0) {
            fprintf(stderr, "vebs %s: out of memory\n", command);
            code = 1;
        } else if (out->names[label] != NULL) {
            fprintf(stderr, "vebs %s: --parts %s: line %u: part %ld is named twice\n", command, path, number, label);
            code = 1;
        } else if ((out->names[label] = strdup(name)) == NULL) {
            fprintf(stderr, "vebs %s: out of memory\n", command);
            code = 1;
        }
    }
    fclose(f);
    if (code != 0)
        cli_part_names_free(out);
    return code;
}

int32_t cli_part_names_find(const cli_part_names *p, const char *name)
{
    for (uint32_t k = 0; p->names && k < p->count; k++)
        if (p->names[k] && strcmp(p->names[k], name) == 0)
            return (int32_t)k;
    return -1;
}

const char *cli_part_name(const cli_part_names *p, int64_t label)
{
    return label >= 0 && label < p->count ? p->names[label] : NULL;
}

void cli_part_names_free(cli_part_names *p)
{
    for (uint32_t k = 0; p->names && k < p->count; k++)
        free(p->names[k]);
    free(p->names);
    p->names = NULL, p->count = 0;
}
