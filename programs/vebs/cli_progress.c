#include "cli_progress.h"

#include <stdio.h>
#include <time.h>

#include "vebs/vebs.h"

static const char *stage_name(int32_t stage)
{
    switch (stage) {
    case VEBS_STAGE_DETECT: return "detecting";
    case VEBS_STAGE_THIN: return "thinning";
    case VEBS_STAGE_ASSEMBLE: return "factorizing";
    case VEBS_STAGE_SOLVE: return "solving";
    case VEBS_STAGE_RIG: return "rigging";
    case VEBS_STAGE_RETARGET: return "fitting";
    case VEBS_STAGE_INTERSECT: return "measuring";
    case VEBS_STAGE_CORRESPOND: return "corresponding";
    default: return "working";
    }
}

void cli_progress_draw(const char *what, double fraction)
{
    int filled = (int)(fraction * 30 + 0.5);
    fprintf(stderr, "\r  %-12s [%.*s%*s] %3d%%", what, filled, "##############################", 30 - filled, "",
            (int)(100 * fraction + 0.5));
    if (fraction >= 1)
        fputs("\n", stderr);
    fflush(stderr);
}

int32_t cli_progress_callback(void *user, int32_t stage, double fraction)
{
    cli_progress_bar *b = user;
    int step = (int)(fraction * 100);
    if (b->lines && stage != b->stage) {
        b->stage = stage;
        cli_progress_stage(b, stage_name(stage));
    }
    if (b->enabled && (stage != b->stage || step != b->last)) {
        if (stage != b->stage && b->stage != 0 && b->last < 100)
            fputs("\n", stderr);
        b->stage = stage, b->last = step;
        cli_progress_draw(stage_name(stage), fraction);
    }
    return 0;
}

void cli_progress_stage(const cli_progress_bar *b, const char *what)
{
    if (b->lines) {
        fprintf(stderr, "vebs %s: %s\n", b->command, what);
        fflush(stderr);
    }
}

double cli_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}
