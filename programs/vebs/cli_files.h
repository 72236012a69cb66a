/* Files, folders and paths: the OBJs of a folder, names and joins, whole text files, new folders; and
 * the vertex count of a mesh read from one. */
#ifndef VEBS_CLI_FILES_H
#define VEBS_CLI_FILES_H

#include <stdint.h>

#include "vebs/vebs.h"

/* The regular *.obj files of a folder (the extension in any case), sorted by name; returns a NULL-terminated malloc'd list of malloc'd
 * full paths, or NULL (with errno set) when the folder cannot be read. */
char **cli_list_obj(const char *dir);
void cli_free_list(char **list);
/* The file name without folder and without ".obj". Newly allocated. */
char *cli_stem(const char *path);
/* Joins folder and file name. Newly allocated. */
char *cli_join(const char *dir, const char *name);
/* The whole file as a NUL-terminated string. Newly allocated; NULL with errno set when it cannot be
 * opened or read (EIO) or memory runs out (ENOMEM). */
char *cli_read_text(const char *path);
/* Nonzero when both paths resolve (realpath) to the same file. */
int cli_same_file(const char *a, const char *b);
/* The vertex count of a mesh. */
uint32_t cli_vertex_count(const vebs_mesh *mesh);
/* Creates a folder if it does not exist; returns 0 on success. */
int cli_make_dir(const char *dir);

#endif
