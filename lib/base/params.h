/* Typed parameters of a handle, each described once in a table that drives the handle's set, get
 * and bounds calls, so that what a setter accepts and what its bounds call reports cannot disagree
 * (zstd's ZSTD_cParam_getBounds is likewise the one check its setters make). */
#ifndef VEBS_PARAMS_H
#define VEBS_PARAMS_H

#include "base/core.h"

/* Parameter types, as bits so that a table can say which types its bounds call answers for. */
#define VEBS__PARAM_F64 1 /* a double field */
#define VEBS__PARAM_I32 2 /* an int32_t field */

typedef struct vebs__param {
    int32_t key;         /* the pinned VEBS_* number */
    int32_t type;        /* VEBS__PARAM_F64 or VEBS__PARAM_I32 */
    const char *name;    /* the key's macro name, for messages */
    double min, max;     /* a value is accepted exactly when it is finite and min <= value <= max */
    size_t offset;       /* of the value in the handle's struct; unused when a handle stores it itself */
    int32_t marks_stale; /* a change of value makes the handle's assembled state stale */
    const char *rule;    /* the accepted set in words ("must be > 0"); NULL: "must be in [min, max]" */
} vebs__param;

typedef struct vebs__param_table {
    const char *call;   /* the public calls' prefix ("vebs_vedges"), for messages */
    const char *handle; /* the name of their handle argument ("ve"), for messages */
    const vebs__param *params;
    size_t count;
    int32_t bounds_types; /* the types the handle's bounds call answers for */
} vebs__param_table;

#define VEBS__PARAM_TABLE(call, handle, params, bounds_types)                                                          \
    {                                                                                                                  \
        call, handle, params, sizeof params / sizeof params[0], bounds_types                                           \
    }

/* The parameter `key` of `type` when `value` is acceptable for it; else NULL, the failure reported
 * (VEBS_ERROR_UNKNOWN_KEY, VEBS_ERROR_NON_FINITE, VEBS_ERROR_INVALID_ARGUMENT) into *status. */
const vebs__param *vebs__param_check(const vebs__param_table *table, int32_t key, int32_t type, double value,
                                     int32_t *status);
/* The whole of a handle's set call (clearing the error, checking `object` is not NULL): sets a
 * parameter stored at its offset in `object` after checking it; *stale (when not NULL) becomes 1
 * when the value changed and the parameter marks the handle stale, else 0. */
int32_t vebs__param_set_f64(const vebs__param_table *table, void *object, int32_t key, double value, int *stale);
int32_t vebs__param_set_i32(const vebs__param_table *table, void *object, int32_t key, int32_t value, int *stale);
/* A handle's read-only values of one type that are not parameters (counts, results of its last
 * run): writes the value of `key` into *value and returns 1, or returns 0 when it has no such query. */
typedef int (*vebs__query_f64)(const void *object, int32_t key, double *value);
typedef int (*vebs__query_i32)(const void *object, int32_t key, int32_t *value);
/* The whole of a handle's get call (clearing the error, checking `object` and `value` are not NULL):
 * answers `key` from `query` (NULL when the handle has no queries of the type; a query comes first,
 * so it may answer a parameter the handle keeps in its own way), else reads parameter `key` of the
 * type into *value; VEBS_ERROR_UNKNOWN_KEY, naming the call to use for a parameter of the
 * other type, when neither has it. */
int32_t vebs__param_get_f64(const vebs__param_table *table, const void *object, int32_t key, double *value,
                            vebs__query_f64 query);
int32_t vebs__param_get_i32(const vebs__param_table *table, const void *object, int32_t key, int32_t *value,
                            vebs__query_i32 query);
/* The whole of a handle's bounds call: the inclusive bounds of parameter `key` (of a type the
 * table's bounds call answers for), exactly the values its setter accepts; VEBS_ERROR_UNKNOWN_KEY
 * otherwise. */
int32_t vebs__param_bounds(const vebs__param_table *table, int32_t key, double *min_value, double *max_value);

#endif
