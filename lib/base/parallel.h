/* A parallel loop over [0, count) on the context's threads. Work is handed out in chunks of `grain`
 * indices from a shared counter; callers write results per index, so the output never depends on the
 * thread count or the schedule. */
#ifndef VEBS_PARALLEL_H
#define VEBS_PARALLEL_H

#include "base/core.h"

/* Called for [begin, end) on worker `worker` (0 .. workers-1). */
typedef void (*vebs__range_fn)(void *arg, uint32_t begin, uint32_t end, uint32_t worker);

/* Number of workers vebs__parallel_for will use for `count` items. */
uint32_t vebs__parallel_workers(const vebs_context *ctx, uint32_t count, uint32_t grain);
/* Runs fn over [0, count). Falls back to the calling thread alone if threads cannot be started. */
void vebs__parallel_for(const vebs_context *ctx, uint32_t count, uint32_t grain, vebs__range_fn fn,
                        void *arg);

#endif
