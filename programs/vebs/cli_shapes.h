/* Choosing the template shapes of a folder (`vebs transfer --source-dir`): --include GLOB and
 * --exclude GLOB on the shape name (the file name without .obj; repeatable; fnmatch patterns),
 * --shapes FILE (one name a line, '#' comments). A pattern that matches no shape, a listed name with
 * no file, or no shape left at all is an error before any shape is read. The template's identity
 * components (ICT-FaceKit's identity000 .. identity019: shapes of the neutral, not expressions) are
 * left out unless an --include pattern or the --shapes list names them. */
#ifndef VEBS_CLI_SHAPES_H
#define VEBS_CLI_SHAPES_H

#include <stdint.h>

#define CLI_MAX_PATTERNS 64

typedef struct {
    const char *include[CLI_MAX_PATTERNS], *exclude[CLI_MAX_PATTERNS];
    int include_count, exclude_count;
    const char *shapes_file; /* --shapes FILE (NULL: not given) */
} cli_shape_options;

/* Adds a pattern (for the take function of a CLI_CUSTOM row); returns 0, or 2 after a usage error. */
int cli_shapes_add(const char *command, const char *option, const char *pattern, cli_shape_options *o);
/* Nonzero when any choice is given. */
int cli_shapes_given(const cli_shape_options *o);

/* The chosen shapes of the sorted `listed` paths (NULL-terminated; `rest` left out when it is one of
 * them) into the malloc'd *paths (pointing into `listed`) and *count; *identity_skipped counts the
 * identity components left out by default. Returns 0, or prints the error and returns an exit code. */
int cli_shapes_select(const char *command, const char *dir, char **listed, const char *rest,
                      const cli_shape_options *o, const char ***paths, uint32_t *count, uint32_t *identity_skipped);

#endif
