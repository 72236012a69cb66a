/* Progress and time: a progress bar on a terminal for the library's progress calls and the commands'
 * own loops, and the clock the commands time their stages with. */
#ifndef VEBS_CLI_PROGRESS_H
#define VEBS_CLI_PROGRESS_H

#include <stdint.h>

/* A progress bar on stderr, drawn when `enabled` (a terminal): pass cli_progress_callback and the bar
 * to vebs_context_set_progress. With `lines` (stderr not a terminal) each stage prints one line
 * "vebs <command>: <stage>" when it begins instead. */
typedef struct {
    int enabled;
    int32_t stage;
    int last;
    int lines;
    const char *command;
} cli_progress_bar;
int32_t cli_progress_callback(void *user, int32_t stage, double fraction);
/* A stage of the command's own (loading, writing, measuring): its line when `lines`. */
void cli_progress_stage(const cli_progress_bar *b, const char *what);
/* Draws one state of a bar under the label `what` (ends the line at 1). */
void cli_progress_draw(const char *what, double fraction);
/* Monotonic seconds. */
double cli_now(void);

#endif
