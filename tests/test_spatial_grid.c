/* The uniform grid's radius queries against brute force: every point within the radius (strictly),
 * with its distance to the last bit, for random clouds, subsets, coincident points, radii larger than
 * the cloud, and cell sizes small enough to force the cell-count limit. */
#include "common.h"
#include "geometry/spatial_grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double distance(const double *a, const double *b)
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static double *random_cloud(uint32_t n, uint64_t seed, double scale)
{
    double *p = malloc(3 * (size_t)n * sizeof *p);
    assert_non_null(p);
    for (uint32_t i = 0; i < 3 * n; i++)
        p[i] = (test_rand_uniform(&seed) - 0.5) * scale;
    return p;
}

/* Checks one query against brute force over the points in `ids` (or all) of the `total` in p. */
static void check_query(const vebs__grid *grid, const double *p, uint32_t total, const uint32_t *ids,
                        uint32_t count, const double *q, double radius)
{
    uint32_t *found = malloc((count + 1) * sizeof *found);
    double *found_d = malloc((count + 1) * sizeof *found_d);
    uint8_t *seen = calloc(count ? count : 1, 1);
    uint32_t *slot_of = malloc(total * sizeof *slot_of); /* point id -> its slot in ids */
    assert_true(found && found_d && seen && slot_of);
    uint32_t m = vebs__grid_within(grid, q, radius, found, found_d, count + 1);
    uint32_t expected = 0;
    for (uint32_t s = 0; s < total; s++)
        slot_of[s] = UINT32_MAX;
    for (uint32_t s = 0; s < count; s++) {
        uint32_t id = ids ? ids[s] : s;
        slot_of[id] = s;
        if (distance(q, p + 3 * (size_t)id) < radius)
            expected++;
    }
    assert_int_equal(m, expected);
    for (uint32_t i = 0; i < m; i++) {
        uint32_t s = slot_of[found[i]];
        assert_true(s < count);
        assert_false(seen[s]); /* each point once */
        seen[s] = 1;
        double d = distance(q, p + 3 * (size_t)found[i]);
        assert_true(d < radius);
        assert_true(found_d[i] == d); /* the same rounding as a direct computation */
    }
    free(found), free(found_d), free(seen), free(slot_of);
}

static void test_random_clouds(void **state)
{
    (void)state;
    const uint32_t n = 3000;
    double *p = random_cloud(n, 7, 10);
    const double cells[] = {0.05, 0.4, 1.0, 3.0, 50.0};
    const double radii[] = {0.2, 1.0, 2.5, 30.0};
    uint64_t seed = 99;
    for (size_t c = 0; c < sizeof cells / sizeof cells[0]; c++) {
        vebs__grid grid;
        CHECK_OK(vebs__grid_build(vebs__default_context(), p, NULL, n, cells[c], &grid));
        assert_int_equal(grid.count, n);
        /* The cell-count limit: about 2n + 4096 cells at most. */
        assert_true((double)grid.dims[0] * grid.dims[1] * grid.dims[2] <= 2.0 * n + 4096);
        for (size_t r = 0; r < sizeof radii / sizeof radii[0]; r++)
            for (int t = 0; t < 20; t++) {
                double q[3];
                if (t % 2) /* at a point of the cloud: itself at distance 0 is inside */
                    memcpy(q, p + 3 * (size_t)(test_rand_u64(&seed) % n), sizeof q);
                else
                    for (int k = 0; k < 3; k++)
                        q[k] = (test_rand_uniform(&seed) - 0.5) * 14; /* partly outside the cloud */
                check_query(&grid, p, n, NULL, n, q, radii[r]);
            }
        vebs__grid_free(&grid);
    }
    free(p);
}

static void test_subset_and_capacity(void **state)
{
    (void)state;
    const uint32_t n = 2000;
    double *p = random_cloud(n, 11, 4);
    uint32_t ids[700];
    for (uint32_t i = 0; i < 700; i++)
        ids[i] = (i * 2654435761u) % n; /* distinct: 2654435761 is odd and n = 2^4 * 125, gcd = 1 */
    vebs__grid grid;
    CHECK_OK(vebs__grid_build(vebs__default_context(), p, ids, 700, 0.5, &grid));
    for (uint32_t t = 0; t < 40; t++)
        check_query(&grid, p, n, ids, 700, p + 3 * (size_t)(t * 37 % n), 0.8);
    /* A short buffer still gets the full count, and its entries are true answers. */
    uint32_t out[3];
    double out_d[3];
    const double *q = p + 3 * (size_t)ids[5];
    uint32_t all = vebs__grid_within(&grid, q, 3.0, NULL, NULL, 0);
    uint32_t m = vebs__grid_within(&grid, q, 3.0, out, out_d, 3);
    assert_int_equal(m, all);
    assert_true(all > 3);
    for (int i = 0; i < 3; i++)
        assert_true(distance(q, p + 3 * (size_t)out[i]) < 3.0);
    vebs__grid_free(&grid);
    free(p);
}

static void test_degenerate_clouds(void **state)
{
    (void)state;
    /* All points at one place: one cell; a query there finds all, a query 1 away none. */
    double p[3 * 50];
    for (int i = 0; i < 50; i++)
        p[3 * i] = 1.5, p[3 * i + 1] = -2, p[3 * i + 2] = 0.25;
    vebs__grid grid;
    CHECK_OK(vebs__grid_build(vebs__default_context(), p, NULL, 50, 0.1, &grid));
    double q[3] = {1.5, -2, 0.25}, far[3] = {2.5, -2, 0.25};
    assert_int_equal(vebs__grid_within(&grid, q, 1e-9, NULL, NULL, 0), 50);
    assert_int_equal(vebs__grid_within(&grid, far, 1.0, NULL, NULL, 0), 0); /* strict: at exactly 1 */
    assert_int_equal(vebs__grid_within(&grid, far, 1.0 + 1e-12, NULL, NULL, 0), 50);
    assert_int_equal(vebs__grid_within(&grid, q, 0, NULL, NULL, 0), 0);
    vebs__grid_free(&grid);
    /* No points. */
    CHECK_OK(vebs__grid_build(vebs__default_context(), p, NULL, 0, 1.0, &grid));
    assert_int_equal(vebs__grid_within(&grid, q, 10, NULL, NULL, 0), 0);
    vebs__grid_free(&grid);
    /* A bad cell size is refused. */
    assert_int_equal(vebs__grid_build(vebs__default_context(), p, NULL, 50, 0, &grid), VEBS_ERROR_INVALID_ARGUMENT);
    assert_int_equal(vebs__grid_build(vebs__default_context(), p, NULL, 50, NAN, &grid), VEBS_ERROR_INVALID_ARGUMENT);
    vebs__grid_free(&grid); /* freeing a failed build is harmless */
    /* Points whose span overflows a double are refused, not looped on. */
    const double huge[6] = {-1.5e308, 0, 0, 1.5e308, 0, 0};
    assert_int_equal(vebs__grid_build(vebs__default_context(), huge, NULL, 2, 1.0, &grid), VEBS_ERROR_INVALID_ARGUMENT);
    const double wide[6] = {-1e307, 0, 0, 1e307, 1, 1};
    CHECK_OK(vebs__grid_build(vebs__default_context(), wide, NULL, 2, 1e-300, &grid));
    assert_int_equal(vebs__grid_within(&grid, wide, 1.0, NULL, NULL, 0), 1);
    vebs__grid_free(&grid);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_clouds),
        cmocka_unit_test(test_subset_and_capacity),
        cmocka_unit_test(test_degenerate_clouds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
