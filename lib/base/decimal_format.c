/* printf's "%.*g" for the doubles a mesh holds, without printf: the same bytes, several times faster
 * (an OBJ file is mostly such numbers).
 *
 * For a finite x != 0 and precision P (1..17), |x| = m 2^q with m the 53-bit significand and q < 0.
 * With X the decimal exponent of |x| after rounding to P digits and k = P - 1 - X, the digits are the
 * integer N = round(|x| 10^k) = round(m 10^k / 2^s), s = -q, in [10^(P-1), 10^P): exact in 128-bit
 * integers while m 10^k < 2^128 (k <= 22) and s < 128. The rounding is to nearest with ties to even on
 * the exact value, as glibc's printf rounds in the default rounding mode: R = m 10^k mod 2^s against
 * 2^(s-1). The exponent starts at floor(e2 log10 2) (e2 = q + 52, the binary exponent of |x|;
 * floor(log10 |x|) is that or one more) and moves by one while the truncated N falls
 * outside [10^(P-1), 10^P), which makes it the exact
 * exponent of |x|; when rounding then carries to 10^P, N = 10^(P-1) and X is one more.
 * %g then writes N's digits in the style of %e when X < -4 or X >= P, else of %f, without trailing
 * zeros (nor a point when no fraction digits are left), the exponent signed and of two digits at least.
 * Anything else (q >= 0, k outside [0, 22], s >= 128, subnormals, no 128-bit integers) returns -1 for
 * the caller's printf. */
#include "base/text.h"

#include <math.h>
#include <string.h>

#if defined(__SIZEOF_INT128__)

typedef unsigned __int128 u128;

/* N and its exponent for precision `digits`; 0 when not exact in 128 bits. */
static int decimal_digits(uint64_t m, int q, int digits, uint64_t *digits_out, int *exponent)
{
    static const uint64_t POWERS[20] = {1u, 10u, 100u, 1000u, 10000u, 100000u, 1000000u, 10000000u, 100000000u,
                                        1000000000u, 10000000000u, 100000000000u, 1000000000000u,
                                        10000000000000u, 100000000000000u, 1000000000000000u,
                                        10000000000000000u, 100000000000000000u, 1000000000000000000u,
                                        10000000000000000000u};
    uint64_t low = POWERS[digits - 1], high = POWERS[digits];
    /* floor(log10 |x|) is floor(e2 log10 2) or one more, e2 the binary exponent of |x| */
    int x = (int)floor((q + 52) * 0.30102999566398119521);
    for (int tries = 0; tries < 3; tries++) {
        int k = digits - 1 - x, s = -q;
        if (k < 0 || k > 22 || s >= 128)
            return 0;
        u128 power = k < 20 ? (u128)POWERS[k] : (u128)POWERS[19] * POWERS[k - 19];
        u128 product = (u128)m * power, n = product >> s, rest = product - (n << s), half = (u128)1 << (s - 1);
        if (n >= high) {
            x++;
        } else if (n < low) {
            x--;
        } else {
            if (rest > half || (rest == half && (n & 1)))
                n++;
            if (n == high) /* rounded up to 10^P: 10^(P-1) at the next exponent */
                n = low, x++;
            *digits_out = (uint64_t)n;
            *exponent = x;
            return 1;
        }
    }
    return 0;
}

int vebs__format_general(double value, int digits, char *buffer)
{
    if (!(digits >= 1 && digits <= 17) || !isfinite(value) || value == 0)
        return -1;
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    int biased = (int)(bits >> 52 & 0x7ff);
    if (biased == 0)
        return -1; /* subnormal */
    uint64_t m = (bits & ((UINT64_C(1) << 52) - 1)) | UINT64_C(1) << 52;
    int q = biased - 1075;
    if (q >= 0)
        return -1;
    uint64_t n;
    int x;
    if (!decimal_digits(m, q, digits, &n, &x))
        return -1;
    char d[17];
    for (int i = digits - 1; i >= 0; i--, n /= 10)
        d[i] = (char)('0' + n % 10);
    int used = digits; /* digits left after dropping trailing zeros */
    while (used > 1 && d[used - 1] == '0')
        used--;
    char *out = buffer;
    if (signbit(value))
        *out++ = '-';
    if (x < -4 || x >= digits) {
        *out++ = d[0];
        if (used > 1) {
            *out++ = '.';
            memcpy(out, d + 1, (size_t)used - 1);
            out += used - 1;
        }
        *out++ = 'e';
        *out++ = x < 0 ? '-' : '+';
        int e = x < 0 ? -x : x;
        if (e >= 100)
            *out++ = (char)('0' + e / 100);
        *out++ = (char)('0' + e / 10 % 10);
        *out++ = (char)('0' + e % 10);
    } else if (x >= 0) {
        memcpy(out, d, (size_t)x + 1);
        out += x + 1;
        if (used > x + 1) {
            *out++ = '.';
            memcpy(out, d + x + 1, (size_t)(used - x - 1));
            out += used - x - 1;
        }
    } else {
        *out++ = '0';
        *out++ = '.';
        for (int i = 0; i < -x - 1; i++)
            *out++ = '0';
        memcpy(out, d, (size_t)used);
        out += used;
    }
    *out = '\0';
    return (int)(out - buffer);
}

#else

int vebs__format_general(double value, int digits, char *buffer)
{
    (void)value, (void)digits, (void)buffer;
    return -1;
}

#endif
