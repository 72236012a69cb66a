/* Progress and time: a progress bar on a terminal for the library's progress calls and the commands'
 * own loops, and the clock the commands time their stages with. */
#ifndef VEBS_CLI_PROGRESS_H
#define VEBS_CLI_PROGRESS_H

#include <stdint.h>

/* A progress bar on stderr, drawn when `enabled` (a terminal): pass cli_progress_callback and the bar
 * to vebs_context_set_progress. */
typedef struct {
    int enabled;
    int32_t stage;
    int last;
} cli_progress_bar;
int32_t cli_progress_callback(void *user, int32_t stage, double fraction);
/* Draws one state of a bar under the label `what` (ends the line at 1). */
void cli_progress_draw(const char *what, double fraction);
/* Monotonic seconds. */
double cli_now(void);

#endif
