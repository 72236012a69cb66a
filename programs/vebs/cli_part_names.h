/* Part names in a label file: comment lines `# part N name` (N a label >= 0, name one word), which
 * readers of labels alone skip as comments (vebs_labels_read); other comments, "# part of ..." too,
 * stay comments. The summaries look for the names
 * skin, mouth_socket and eye_socket. */
#ifndef VEBS_CLI_PART_NAMES_H
#define VEBS_CLI_PART_NAMES_H

#include <stdint.h>

/* The labels a name may be given to: 0 .. 65535, the intersector's part tables' limit. */
#define CLI_PART_NAMES_MAX 65536u

typedef struct {
    uint32_t count; /* 1 + the largest named label; 0 when the file names none */
    char **names;   /* names[N] for N < count, NULL for a label without a name */
} cli_part_names;

/* Reads the names from `path` for `vebs <command> --parts`: 0, or 1 after a message naming the line
 * (a `# part` line without a label in 0 .. 65535 and a one-word name, a label named twice) or the
 * failure. */
int cli_part_names_read(const char *command, const char *path, cli_part_names *out);

/* The name of label `label`, or NULL. */
const char *cli_part_name(const cli_part_names *p, int64_t label);

/* The label named `name`, or -1. */
int32_t cli_part_names_find(const cli_part_names *p, const char *name);

void cli_part_names_free(cli_part_names *p);

#endif
