/* The OBJ writer's number formatting (base/decimal_format.c, through vebs__format_f64) against the C
 * library's printf "%.*g" as the reference, byte for byte, for every precision 1..17: random bit
 * patterns over the whole double range, random coordinates of mesh size, exact decimal ties (k / 2^j,
 * where rounding to even decides), powers of ten and their neighbours, and values that round up to the
 * next power of ten. Also counts how many of the mesh-size values the fast path took (the rest went to
 * printf), so that a fast path that always declines fails. */
#include "common.h"

#include "base/text.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint64_t g_state = 0x9e3779b97f4a7c15u;

static uint64_t next_random(void)
{
    g_state ^= g_state << 13;
    g_state ^= g_state >> 7;
    g_state ^= g_state << 17;
    return g_state;
}

static uint64_t g_fast; /* values the fast path formatted */

static void expect_printf(double value)
{
    for (int digits = 1; digits <= 17; digits++) {
        char want[64], got[32];
        snprintf(want, sizeof want, "%.*g", digits, value);
        if (value == 0)
            snprintf(want, sizeof want, "%s", signbit(value) ? "-0" : "0");
        int n = vebs__format_f64(value, digits, got);
        if (n != (int)strlen(want) || strcmp(got, want) != 0)
            fail_msg("%.17g with %d digits: printf gives '%s', vebs__format_f64 '%s' (length %d)", value, digits, want,
                     got, n);
        char fast[32];
        g_fast += vebs__format_general(value, digits, fast) >= 0;
    }
}

static void test_random_bits(void **state)
{
    (void)state;
    for (int i = 0; i < 200000; i++) {
        uint64_t bits = next_random();
        double value;
        memcpy(&value, &bits, sizeof value);
        if (isfinite(value))
            expect_printf(value);
    }
}

static void test_mesh_coordinates(void **state)
{
    (void)state;
    g_fast = 0;
    uint64_t tried = 0;
    for (int i = 0; i < 200000; i++) {
        /* |x| from 1e-6 to 1e4, both signs: positions in cm, mm or m */
        double u = (double)(next_random() >> 11) / 9007199254740992.0;
        double value = pow(10, -6 + 10 * u) * (next_random() & 1 ? -1 : 1);
        expect_printf(value);
        tried += 17;
    }
    print_message("fast path: %llu of %llu conversions\n", (unsigned long long)g_fast, (unsigned long long)tried);
    assert_true(g_fast > tried * 9 / 10);
}

static void test_ties_and_boundaries(void **state)
{
    (void)state;
    /* k / 2^j has a finite decimal expansion: for small j its digits end in 5 exactly where a precision
     * cuts them, and the tie goes to the even digit. */
    for (int j = 1; j <= 20; j++)
        for (int k = -4000; k <= 4000; k++)
            expect_printf(ldexp(k, -j));
    for (int e = -20; e <= 20; e++) {
        double p = pow(10, e);
        expect_printf(p);
        expect_printf(nextafter(p, 0));
        expect_printf(nextafter(p, 1e300));
        expect_printf(-p);
        /* 9.99...95 x 10^e and its neighbours: rounding carries into the next power of ten */
        for (int digits = 1; digits <= 16; digits++) {
            double nines = (1 - 0.5 * pow(10, -digits)) * p;
            expect_printf(nines);
            expect_printf(nextafter(nines, 0));
            expect_printf(nextafter(nines, 1e300));
        }
    }
    expect_printf(0.0);
    expect_printf(-0.0);
    expect_printf(5e-324);
    expect_printf(2.2250738585072014e-308);
    expect_printf(1.7976931348623157e308);
    expect_printf(9007199254740993.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_bits),
        cmocka_unit_test(test_mesh_coordinates),
        cmocka_unit_test(test_ties_and_boundaries),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
