#include "base/parallel.h"

#include <pthread.h>

typedef struct {
    vebs__range_fn fn;
    void *arg;
    uint32_t count, grain, next; /* next: atomic */
} job;

typedef struct {
    job *work;
    uint32_t worker;
} worker_arg;

static void run(job *j, uint32_t worker)
{
    for (;;) {
        uint32_t begin = __atomic_fetch_add(&j->next, j->grain, __ATOMIC_RELAXED);
        if (begin >= j->count)
            return;
        uint32_t end = j->count - begin < j->grain ? j->count : begin + j->grain;
        j->fn(j->arg, begin, end, worker);
    }
}

static void *thread_main(void *p)
{
    worker_arg *w = p;
    run(w->work, w->worker);
    return NULL;
}

uint32_t vebs__parallel_workers(const vebs_context *ctx, uint32_t count, uint32_t grain)
{
    uint32_t workers = (uint32_t)vebs__context_threads(ctx);
    uint32_t chunks = grain ? (count + grain - 1) / grain : count;
    if (workers > chunks)
        workers = chunks ? chunks : 1;
    return workers;
}

void vebs__parallel_for(const vebs_context *ctx, uint32_t count, uint32_t grain, vebs__range_fn fn,
                        void *arg)
{
    if (grain == 0)
        grain = 1;
    job j = {fn, arg, count, grain, 0};
    uint32_t workers = vebs__parallel_workers(ctx, count, grain);
    pthread_t threads[256];
    worker_arg args[256];
    uint32_t started = 0;
    for (uint32_t w = 1; w < workers; w++) {
        args[w].work = &j;
        args[w].worker = w;
        if (pthread_create(&threads[w], NULL, thread_main, &args[w]) != 0)
            break;
        started = w;
    }
    /* Worker ids stay below `workers`: the caller is worker 0, threads 1..started. */
    run(&j, 0);
    for (uint32_t w = 1; w <= started; w++)
        pthread_join(threads[w], NULL);
}
