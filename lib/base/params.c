/* Typed parameters driven by their descriptor tables (params.h). */
#include "base/params.h"

#include <math.h>

static const vebs__param *find(const vebs__param_table *table, int32_t key)
{
    for (size_t i = 0; i < table->count; i++)
        if (table->params[i].key == key)
            return &table->params[i];
    return NULL;
}

static const char *type_word(int32_t type) { return type == VEBS__PARAM_F64 ? "real" : "integer"; }
static const char *type_suffix(int32_t type) { return type == VEBS__PARAM_F64 ? "f64" : "i32"; }

const vebs__param *vebs__param_check(const vebs__param_table *table, int32_t key, int32_t type, double value,
                                     int32_t *status)
{
    const vebs__param *p = find(table, key);
    *status = VEBS_OK;
    if (p == NULL)
        *status = vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "%s_set_%s: no %s parameter with key %d", table->call,
                             type_suffix(type), type_word(type), key);
    else if (p->type != type)
        *status = vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "key %d is %s parameter: use %s_set_%s", key,
                             p->type == VEBS__PARAM_F64 ? "a real" : "an integer", table->call, type_suffix(p->type));
    else if (!isfinite(value))
        *status = vebs__fail(VEBS_ERROR_NON_FINITE, "%s must be finite", p->name);
    else if (value >= p->min && value <= p->max)
        return p;
    else if (type == VEBS__PARAM_I32 && p->rule)
        *status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s %s, got %d", p->name, p->rule, (int32_t)value);
    else if (type == VEBS__PARAM_I32)
        *status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s must be in [%d, %d], got %d", p->name, (int32_t)p->min,
                             (int32_t)p->max, (int32_t)value);
    else if (p->rule)
        *status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s %s, got %g", p->name, p->rule, value);
    else
        *status =
            vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s must be in [%g, %g], got %g", p->name, p->min, p->max, value);
    return NULL;
}

int32_t vebs__param_set_f64(const vebs__param_table *table, void *object, int32_t key, double value, int *stale)
{
    vebs__clear_error();
    if (object == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s_set_f64: argument '%s' is NULL", table->call, table->handle);
    int32_t status;
    const vebs__param *p = vebs__param_check(table, key, VEBS__PARAM_F64, value, &status);
    if (p == NULL)
        return status;
    double *field = (double *)((char *)object + p->offset);
    if (stale)
        *stale = p->marks_stale && *field != value;
    *field = value;
    return VEBS_OK;
}

int32_t vebs__param_set_i32(const vebs__param_table *table, void *object, int32_t key, int32_t value, int *stale)
{
    vebs__clear_error();
    if (object == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s_set_i32: argument '%s' is NULL", table->call, table->handle);
    int32_t status;
    const vebs__param *p = vebs__param_check(table, key, VEBS__PARAM_I32, value, &status);
    if (p == NULL)
        return status;
    int32_t *field = (int32_t *)((char *)object + p->offset);
    if (stale)
        *stale = p->marks_stale && *field != value;
    *field = value;
    return VEBS_OK;
}

/* What the get calls share: the checks, and the parameter of `type` with `key` (NULL when the table
 * has none: *status is then VEBS_OK and the caller asks its query, or reports the key unknown). */
static const vebs__param *get_check(const vebs__param_table *table, const void *object, int32_t key, int32_t type,
                                    const void *value, int32_t *status)
{
    vebs__clear_error();
    *status = VEBS_OK;
    if (object == NULL || value == NULL) {
        *status = vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s_get_%s: argument '%s' is NULL", table->call,
                             type_suffix(type), object == NULL ? table->handle : "value");
        return NULL;
    }
    const vebs__param *p = find(table, key);
    return p != NULL && p->type == type ? p : NULL;
}

/* The failure of a get call whose key neither the table (in `type`) nor the handle's query has. */
static int32_t get_unknown(const vebs__param_table *table, int32_t key, int32_t type, int has_query)
{
    const vebs__param *p = find(table, key);
    if (p != NULL)
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "key %d is %s parameter: use %s_get_%s", key,
                          p->type == VEBS__PARAM_F64 ? "a real" : "an integer", table->call, type_suffix(p->type));
    return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "%s_get_%s: no %s parameter%s with key %d", table->call,
                      type_suffix(type), type_word(type), has_query ? " or query" : "", key);
}

int32_t vebs__param_get_f64(const vebs__param_table *table, const void *object, int32_t key, double *value,
                            vebs__query_f64 query)
{
    int32_t status;
    const vebs__param *p = get_check(table, object, key, VEBS__PARAM_F64, value, &status);
    if (status != VEBS_OK || (query && query(object, key, value)))
        return status;
    if (p == NULL)
        return get_unknown(table, key, VEBS__PARAM_F64, query != NULL);
    *value = *(const double *)((const char *)object + p->offset);
    return VEBS_OK;
}

int32_t vebs__param_get_i32(const vebs__param_table *table, const void *object, int32_t key, int32_t *value,
                            vebs__query_i32 query)
{
    int32_t status;
    const vebs__param *p = get_check(table, object, key, VEBS__PARAM_I32, value, &status);
    if (status != VEBS_OK || (query && query(object, key, value)))
        return status;
    if (p == NULL)
        return get_unknown(table, key, VEBS__PARAM_I32, query != NULL);
    *value = *(const int32_t *)((const char *)object + p->offset);
    return VEBS_OK;
}

int32_t vebs__param_bounds(const vebs__param_table *table, int32_t key, double *min_value, double *max_value)
{
    vebs__clear_error();
    if (min_value == NULL || max_value == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "%s_bounds_f64: argument '%s' is NULL", table->call,
                          min_value == NULL ? "min_value" : "max_value");
    const vebs__param *p = find(table, key);
    if (p == NULL || !(p->type & table->bounds_types))
        return vebs__fail(VEBS_ERROR_UNKNOWN_KEY, "%s_bounds_f64: no %sparameter with key %d", table->call,
                          table->bounds_types == VEBS__PARAM_F64 ? "real " : "", key);
    *min_value = p->min;
    *max_value = p->max;
    return VEBS_OK;
}
