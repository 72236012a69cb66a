#include "base/text.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

static locale_t g_c_locale;
static pthread_once_t g_c_locale_once = PTHREAD_ONCE_INIT;

static void make_c_locale(void) { g_c_locale = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0); }

/* strtod and printf follow the thread's locale; numbers in files follow the C locale whatever the host
 * set, so parsing and formatting run under a thread-local C locale. */
static locale_t use_c_locale(void)
{
    pthread_once(&g_c_locale_once, make_c_locale);
    return g_c_locale ? uselocale(g_c_locale) : (locale_t)0;
}

static void restore_locale(locale_t previous)
{
    if (previous)
        uselocale(previous);
}

int32_t vebs__text_file_read(vebs_context *ctx, const char *path, vebs__text_file *file)
{
    ctx = vebs__context_or_default(ctx);
    file->ctx = ctx;
    file->text = NULL;
    file->size = 0;
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return vebs__fail(VEBS_ERROR_IO, "cannot open '%s': %s", path, strerror(errno));
    size_t capacity = 1 << 16, n = 0;
    char *buffer = vebs__malloc(ctx, capacity);
    int32_t status = VEBS_OK;
    while (buffer) {
        if (n + 1 >= capacity) {
            if (capacity > (SIZE_MAX >> 2)) {
                status = vebs__fail(VEBS_ERROR_TOO_LARGE, "'%s' is too large to read", path);
                break;
            }
            char *grown = vebs__realloc(ctx, buffer, capacity * 2);
            if (grown == NULL) { /* the rest of the file is unread: never return it cut short */
                status = vebs__out_of_memory("a file buffer");
                break;
            }
            buffer = grown, capacity *= 2;
        }
        size_t got = fread(buffer + n, 1, capacity - 1 - n, f);
        n += got;
        if (got == 0) {
            if (ferror(f))
                status = vebs__fail(VEBS_ERROR_IO, "cannot read '%s': %s", path, strerror(errno));
            break;
        }
    }
    fclose(f);
    if (buffer == NULL)
        status = vebs__out_of_memory("a file buffer");
    if (status != VEBS_OK) {
        vebs__free(ctx, buffer);
        return status;
    }
    buffer[n] = '\0';
    file->text = buffer;
    file->size = n;
    return VEBS_OK;
}

void vebs__text_file_free(vebs__text_file *file)
{
    vebs__free(file->ctx, file->text);
    file->text = NULL;
    file->size = 0;
}

int vebs__next_line(const char **text, const char *text_end, vebs__span *line)
{
    const char *p = *text;
    if (p >= text_end)
        return 0;
    const char *nl = memchr(p, '\n', (size_t)(text_end - p));
    const char *end = nl ? nl : text_end;
    *text = nl ? nl + 1 : text_end;
    if (end > p && end[-1] == '\r')
        end--;
    line->p = p;
    line->end = end;
    return 1;
}

void vebs__skip_blank(vebs__span *s)
{
    while (s->p < s->end && (*s->p == ' ' || *s->p == '\t'))
        s->p++;
}

int vebs__at_end(vebs__span *s)
{
    vebs__skip_blank(s);
    return s->p >= s->end;
}

/* Copies the next token (up to a blank, at most 63 chars) into a NUL-terminated buffer. */
static size_t token(vebs__span *s, char *buffer, size_t capacity)
{
    vebs__skip_blank(s);
    size_t n = 0;
    const char *p = s->p;
    while (p < s->end && *p != ' ' && *p != '\t' && n + 1 < capacity)
        buffer[n++] = *p++;
    if (p < s->end && *p != ' ' && *p != '\t')
        return 0; /* longer than any number we accept */
    buffer[n] = '\0';
    return n;
}

/* Clinger's fast path: a plain decimal [sign] digits [. digits] of at most 15 digits is an integer
 * m < 2^53 over 10^k (k <= 15), both exact in binary, so one IEEE division rounds it correctly: the
 * same double strtod returns, without the token copy, the locale switch and strtod's generality.
 * Returns 0 (and moves s->p past the number) or -1 when the token is anything else. */
static int parse_plain_decimal(vebs__span *s, double *out)
{
    static const double POWERS[16] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7,
                                      1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    const char *p = s->p, *end = s->end;
    int negative = 0, digits = 0, fraction = -1;
    uint64_t m = 0;
    if (p < end && (*p == '-' || *p == '+'))
        negative = *p++ == '-';
    for (; p < end; p++) {
        if (*p >= '0' && *p <= '9') {
            if (++digits > 15)
                return -1;
            m = 10 * m + (uint64_t)(*p - '0');
            if (fraction >= 0)
                fraction++;
        } else if (*p == '.' && fraction < 0) {
            fraction = 0;
        } else {
            break;
        }
    }
    if (digits == 0 || (p < end && *p != ' ' && *p != '\t'))
        return -1;
    double v = (double)m;
    if (fraction > 0)
        v /= POWERS[fraction];
    *out = negative ? -v : v;
    s->p = p;
    return 0;
}

int vebs__parse_f64(vebs__span *s, double *out)
{
    vebs__skip_blank(s);
    if (parse_plain_decimal(s, out) == 0)
        return 0;
    char buffer[128];
    size_t n = token(s, buffer, sizeof buffer);
    if (n == 0)
        return -1;
    locale_t previous = use_c_locale();
    char *end;
    errno = 0;
    double v = strtod(buffer, &end);
    restore_locale(previous);
    if (end != buffer + n)
        return -1;
    if (!isfinite(v))
        return -2;
    s->p += n; /* token() already stepped over the leading blanks */
    *out = v;
    return 0;
}

int vebs__parse_i64(vebs__span *s, int64_t *out)
{
    vebs__skip_blank(s);
    const char *p = s->p;
    int negative = 0;
    if (p < s->end && (*p == '-' || *p == '+'))
        negative = *p++ == '-';
    if (p >= s->end || *p < '0' || *p > '9')
        return -1;
    uint64_t v = 0;
    while (p < s->end && *p >= '0' && *p <= '9') {
        if (v > (uint64_t)INT64_MAX / 10)
            return -1;
        v = v * 10 + (uint64_t)(*p++ - '0');
        if (v > (uint64_t)INT64_MAX)
            return -1;
    }
    s->p = p;
    *out = negative ? -(int64_t)v : (int64_t)v;
    return 0;
}

int vebs__format_f64(double value, int digits, char *buffer)
{
    int fast = digits > 0 ? vebs__format_general(value, digits, buffer) : -1;
    if (fast >= 0)
        return fast;
    locale_t previous = use_c_locale();
    int n;
    if (value == 0) {
        n = snprintf(buffer, 32, "%s", signbit(value) ? "-0" : "0");
    } else if (digits > 0) {
        n = snprintf(buffer, 32, "%.*g", digits, value);
    } else {
        /* The shortest round-tripping precision: reading back is monotone in the digit count, so a
         * binary search over 1..17 finds it in at most five tries. */
        int lo = 1, hi = 17;
        while (lo < hi) {
            int mid = (lo + hi) / 2;
            snprintf(buffer, 32, "%.*g", mid, value);
            if (strtod(buffer, NULL) == value)
                hi = mid;
            else
                lo = mid + 1;
        }
        n = snprintf(buffer, 32, "%.*g", lo, value);
    }
    restore_locale(previous);
    return n;
}

int32_t vebs__atomic_open(vebs_context *ctx, const char *path, vebs__atomic_file *f)
{
    memset(f, 0, sizeof *f);
    size_t n = strlen(path) + 16;
    f->temp_path = vebs__malloc(ctx, n);
    if (f->temp_path == NULL)
        return vebs__out_of_memory("a file name");
    snprintf(f->temp_path, n, "%s.vebs-tmp", path);
    f->file = fopen(f->temp_path, "wb");
    if (f->file == NULL) {
        int32_t status = vebs__fail(VEBS_ERROR_IO, "cannot create '%s': %s", f->temp_path, strerror(errno));
        vebs__free(ctx, f->temp_path);
        f->temp_path = NULL;
        return status;
    }
    f->path = path;
    f->ctx = ctx;
    return VEBS_OK;
}

int32_t vebs__atomic_close(vebs__atomic_file *f, int32_t status)
{
    if (f->file == NULL)
        return status;
    int write_error = ferror(f->file);
    int close_error = fclose(f->file);
    f->file = NULL;
    if (status == VEBS_OK && (write_error || close_error))
        status = vebs__fail(VEBS_ERROR_IO, "cannot write '%s': %s", f->path, strerror(errno));
    if (status == VEBS_OK && rename(f->temp_path, f->path) != 0)
        status = vebs__fail(VEBS_ERROR_IO, "cannot rename '%s' to '%s': %s", f->temp_path, f->path,
                            strerror(errno));
    if (status != VEBS_OK)
        remove(f->temp_path);
    vebs__free(f->ctx, f->temp_path);
    f->temp_path = NULL;
    return status;
}
