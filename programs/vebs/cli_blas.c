/* The library's own threads (VEBS_CONTEXT_THREADS, all cores by default) split a batch of shapes among
 * them. OpenBLAS, left to itself, also takes every core: it starts its threads on the few large blocks
 * of a solve and leaves them spinning after each call, on the cores the library's workers need for
 * the next right-hand sides, so a batch solve of 57 shapes took 1.00 s of wall where it takes 0.58 s
 * with OpenBLAS on one thread (bench/README.md, "solve stage"). `vebs transfer` therefore runs
 * OpenBLAS on one thread unless the user chose otherwise (the other commands keep OpenBLAS's default:
 * the rig's fits carry rounding differences further, and its tests compare the program's files with
 * the library run in the test's own process). The results differ from OpenBLAS on all cores by
 * rounding alone (below 3e-15 of the bounding box on the ICT head). openblas_set_num_threads is looked
 * up at run time, so that a libvebs built against another BLAS leaves it alone. */
#include "cli_blas.h"

#include <dlfcn.h>
#include <stdlib.h>

void cli_blas_one_thread(void)
{
    if (getenv("OPENBLAS_NUM_THREADS") || getenv("GOTO_NUM_THREADS") || getenv("OMP_NUM_THREADS"))
        return;
    void *symbol = dlsym(RTLD_DEFAULT, "openblas_set_num_threads");
    if (symbol == NULL)
        return;
    void (*set_threads)(int);
    *(void **)&set_threads = symbol;
    set_threads(1);
}
