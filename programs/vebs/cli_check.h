/* Checks made before a command loads anything: every input file readable, every output writable (a
 * probe file is created and removed; nothing else is written), so that a wrong path fails in the
 * first second, naming the flag, instead of after the solving. Messages begin "vebs <command>: <flag>
 * <path>:"; the exit code is 1 (docs/cli.md, "Exit codes"). */
#ifndef VEBS_CLI_CHECK_H
#define VEBS_CLI_CHECK_H

/* `path` (given with `flag`; NULL: not given, fine) can be opened for reading. Returns 0 or 1. */
int cli_check_readable(const char *command, const char *flag, const char *path);
/* A file can be written at `path`: an existing file is opened for appending (not truncated), a new one
 * is created and removed again. Returns 0 or 1. */
int cli_check_writable_file(const char *command, const char *flag, const char *path);
/* Files can be written in folder `dir`: an existing folder gets a probe file, a new one must be
 * creatable (probed in its parent, which must exist). Returns 0 or 1. */
int cli_check_writable_dir(const char *command, const char *flag, const char *dir);

#endif
