#define _POSIX_C_SOURCE 200809L /* mkdtemp */
#include "cli_check.h"
#include "cli_files.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int report(const char *command, const char *flag, const char *path, const char *what, int error)
{
    fprintf(stderr, "vebs %s: %s %s: %s%s%s\n", command, flag, path, what, error ? ": " : "",
            error ? strerror(error) : "");
    return 1;
}

int cli_check_readable(const char *command, const char *flag, const char *path)
{
    if (path == NULL)
        return 0;
    struct stat st;
    if (stat(path, &st) != 0)
        return report(command, flag, path, "cannot be read", errno);
    if (S_ISDIR(st.st_mode))
        return report(command, flag, path, "is a folder, not a file", 0);
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return report(command, flag, path, "cannot be read", errno);
    fclose(f);
    return 0;
}

/* Creates and removes a probe file in the existing folder `dir`; the errno of a failure, else 0. */
static int probe(const char *dir)
{
    char *pattern = cli_join(dir, ".vebs-probe-XXXXXX");
    if (pattern == NULL)
        return ENOMEM;
    int fd = mkstemp(pattern), error = fd < 0 ? errno : 0;
    if (fd >= 0) {
        close(fd);
        unlink(pattern);
    }
    free(pattern);
    return error;
}

/* The folder holding `path` ("." when it has none). Newly allocated. */
static char *parent(const char *path)
{
    const char *slash = strrchr(path, '/');
    if (slash == NULL)
        return strdup(".");
    if (slash == path)
        return strdup("/");
    char *p = malloc((size_t)(slash - path) + 1);
    if (p) {
        memcpy(p, path, (size_t)(slash - path));
        p[slash - path] = '\0';
    }
    return p;
}

int cli_check_writable_file(const char *command, const char *flag, const char *path)
{
    if (path == NULL)
        return 0;
    struct stat st;
    if (stat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode))
            return report(command, flag, path, "is a folder, not a file", 0);
        FILE *f = fopen(path, "ab");
        if (f == NULL)
            return report(command, flag, path, "cannot be written", errno);
        fclose(f);
        return 0;
    }
    char *dir = parent(path);
    struct stat ds;
    int error = dir == NULL ? ENOMEM : stat(dir, &ds) != 0 ? errno : !S_ISDIR(ds.st_mode) ? ENOTDIR : probe(dir);
    free(dir);
    return error ? report(command, flag, path, "cannot be written", error) : 0;
}

int cli_check_writable_dir(const char *command, const char *flag, const char *dir)
{
    if (dir == NULL)
        return 0;
    struct stat st;
    if (stat(dir, &st) == 0) {
        if (!S_ISDIR(st.st_mode))
            return report(command, flag, dir, "is a file, not a folder", 0);
        int error = probe(dir);
        return error ? report(command, flag, dir, "cannot be written in", error) : 0;
    }
    char *up = parent(dir);
    struct stat ps;
    int error = up == NULL ? ENOMEM : stat(up, &ps) != 0 ? errno : !S_ISDIR(ps.st_mode) ? ENOTDIR : probe(up);
    free(up);
    return error ? report(command, flag, dir, "cannot be created", error) : 0;
}
