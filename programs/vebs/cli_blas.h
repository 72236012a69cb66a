/* The BLAS's own threads for the program's run (cli_blas.c says why one). */
#ifndef VEBS_CLI_BLAS_H
#define VEBS_CLI_BLAS_H

/* Gives OpenBLAS one thread unless the user chose a count (OPENBLAS_NUM_THREADS, GOTO_NUM_THREADS or
 * OMP_NUM_THREADS in the environment); does nothing with another BLAS. `vebs transfer` calls it before any library call. */
void cli_blas_one_thread(void);

#endif
