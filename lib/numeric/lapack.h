/* The LAPACK routines the library calls (OpenBLAS exports them; its lapack.h is not always
 * installed). Fortran calling convention: every argument by address, and the hidden length of each
 * character argument, which gfortran passes last. */
#ifndef VEBS_LAPACK_H
#define VEBS_LAPACK_H

#include <stddef.h>

/* Cholesky factorisation and solve of a symmetric positive definite system with several right-hand
 * sides. */
extern void dposv_(const char *uplo, const int *n, const int *nrhs, double *a, const int *lda, double *b,
                   const int *ldb, int *info, size_t uplo_length);

#endif
