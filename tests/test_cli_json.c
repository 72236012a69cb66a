/* The vebs program's report writer (programs/vebs/cli_json.c, compiled into this test): a report
 * read back by jansson holds exactly the values set, keys in the order set, the frame keys first;
 * its text has the 2-space layout; non-finite reals are null; a string that is not UTF-8 has U+FFFD
 * for each byte that begins no UTF-8 sequence (valid multi-byte characters kept). With jansson's
 * allocator replaced by one failing its k-th call, for every k until a report completes,
 * cli_report_close returns 1 with "out of memory" in its message and every block is freed. */
#include "common.h"

#include "cli_json.h"

#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char *g_names[] = {"skin", NULL, "mouth_socket"};
static const cli_part_names NAMES = {3, g_names}; /* parts 0 and 2 named, 1 not */

/* The report every test writes. */
static void write_body(cli_json *j)
{
    cli_json_object(j, "counts");
    cli_json_integer(j, "vertices", 7202);
    cli_json_integer(j, "big", INT64_C(-9007199254740993));
    cli_json_end_object(j);
    cli_json_array(j, "values");
    cli_json_number(j, NULL, 0.1);
    cli_json_number(j, NULL, 2.0);
    cli_json_number(j, NULL, -1.0 / 3.0);
    cli_json_number(j, NULL, NAN);
    cli_json_number(j, NULL, INFINITY);
    cli_json_number(j, NULL, 6.02214076e23);
    cli_json_end_array(j);
    cli_json_array(j, "empty");
    cli_json_end_array(j);
    cli_json_string(j, "escapes", "a \"quoted\"\\ tab\t newline\n \x01 caf\xC3\xA9");
    cli_json_string(j, "latin1", "caf\xE9 \xC3\xA9 \xE2\x82 x\xF0\x9F\x98\x80");
    cli_json_array(j, "part_pairs");
    cli_report_part_pair(j, NULL, 0, 2, &NAMES);
    cli_json_integer(j, "intersecting_pairs", 3);
    cli_json_end_object(j);
    cli_report_part_pair(j, NULL, 1, 2, NULL);
    cli_json_end_object(j);
    cli_json_end_array(j);
}

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    static char text[4096];
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    return text;
}

static void test_values_and_layout(void **state)
{
    (void)state;
    char *path = test_tmp_path("cli_json_report.json");
    cli_json j;
    assert_int_equal(cli_report_open(&j, "transfer", path), 0);
    write_body(&j);
    assert_int_equal(cli_report_close(&j, "transfer", path), 0);
    json_error_t error;
    json_t *r = json_load_file(path, JSON_REJECT_DUPLICATES, &error);
    assert_non_null(r);
    /* the frame, then the keys in the order set */
    const char *order[] = {"schema", "version", "command", "library_version", "counts", "values", "empty",
                           "escapes", "latin1", "part_pairs"};
    assert_int_equal(json_object_size(r), 10);
    const char *key;
    json_t *value;
    size_t at = 0;
    json_object_foreach(r, key, value) assert_string_equal(key, order[at++]);
    assert_string_equal(json_string_value(json_object_get(r, "schema")), CLI_REPORT_SCHEMA);
    assert_int_equal(json_integer_value(json_object_get(r, "version")), CLI_REPORT_VERSION);
    assert_string_equal(json_string_value(json_object_get(r, "command")), "transfer");
    assert_int_equal(json_integer_value(json_object_get(r, "library_version")), vebs_version_number());
    json_t *counts = json_object_get(r, "counts");
    assert_true(json_is_integer(json_object_get(counts, "vertices")));
    assert_int_equal(json_integer_value(json_object_get(counts, "vertices")), 7202);
    assert_true(json_integer_value(json_object_get(counts, "big")) == INT64_C(-9007199254740993));
    /* reals read back as the same doubles (17 digits), integral ones still reals; non-finite: null */
    json_t *values = json_object_get(r, "values");
    const double want[] = {0.1, 2.0, -1.0 / 3.0, 0, 0, 6.02214076e23};
    assert_int_equal(json_array_size(values), 6);
    for (size_t i = 0; i < 6; i++) {
        json_t *v = json_array_get(values, i);
        if (i == 3 || i == 4)
            assert_true(json_is_null(v));
        else
            assert_true(json_is_real(v) && json_real_value(v) == want[i]);
    }
    assert_true(json_is_array(json_object_get(r, "empty")) && json_array_size(json_object_get(r, "empty")) == 0);
    assert_string_equal(json_string_value(json_object_get(r, "escapes")),
                        "a \"quoted\"\\ tab\t newline\n \x01 caf\xC3\xA9");
    /* E9 alone and the truncated E2 82 begin no sequence: one U+FFFD per byte; C3 A9 and the emoji stay */
    assert_string_equal(json_string_value(json_object_get(r, "latin1")),
                        "caf\xEF\xBF\xBD \xC3\xA9 \xEF\xBF\xBD\xEF\xBF\xBD x\xF0\x9F\x98\x80");
    json_t *pair = json_array_get(json_object_get(r, "part_pairs"), 0);
    assert_int_equal(json_integer_value(json_object_get(pair, "part_a")), 0);
    assert_int_equal(json_integer_value(json_object_get(pair, "part_b")), 2);
    assert_int_equal(json_integer_value(json_object_get(pair, "intersecting_pairs")), 3);
    assert_string_equal(json_string_value(json_object_get(pair, "name_a")), "skin");
    assert_string_equal(json_string_value(json_object_get(pair, "name_b")), "mouth_socket");
    pair = json_array_get(json_object_get(r, "part_pairs"), 1);
    assert_int_equal(json_object_size(pair), 2); /* no names given */
    assert_int_equal(json_integer_value(json_object_get(pair, "part_a")), 1);
    json_decref(r);
    /* the layout: 2 spaces per level, "key": value, empty containers closed on their line, a final newline */
    const char *text = read_text(path);
    assert_non_null(strstr(text, "{\n  \"schema\": \"vebs-report\",\n  \"version\": 1,\n"));
    assert_non_null(strstr(text, "\n  \"counts\": {\n    \"vertices\": 7202,\n"));
    assert_non_null(strstr(text, "\n    2.0,\n"));
    assert_non_null(strstr(text, "\n    null,\n"));
    assert_non_null(strstr(text, "\n  \"empty\": [],\n"));
    assert_string_equal(text + strlen(text) - 3, "\n}\n");
    remove(path);
    free(path);
}

/* jansson's allocator for the sweep: call `fail_at` (0-based) fails; live blocks are counted. */
static long g_calls, g_fail_at, g_live;

static void *failing_malloc(size_t size)
{
    if (g_calls++ == g_fail_at)
        return NULL;
    void *p = malloc(size);
    g_live += p != NULL;
    return p;
}

static void counting_free(void *p)
{
    g_live -= p != NULL;
    free(p);
}

static void test_allocation_failures(void **state)
{
    (void)state;
    char *path = test_tmp_path("cli_json_failing.json"), *log = test_tmp_path("cli_json_failing.log");
    json_malloc_t saved_malloc;
    json_free_t saved_free;
    json_get_alloc_funcs(&saved_malloc, &saved_free);
    json_set_alloc_funcs(failing_malloc, counting_free);
    int completed = 0;
    long k;
    for (k = 0; !completed && k < 10000; k++) {
        g_calls = 0, g_fail_at = k, g_live = 0;
        fflush(stderr);
        int saved = dup(2), redirected = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        assert_true(saved >= 0 && redirected >= 0);
        dup2(redirected, 2);
        close(redirected);
        cli_json j;
        assert_int_equal(cli_report_open(&j, "check", path), 0);
        write_body(&j);
        int status = cli_report_close(&j, "check", path);
        fflush(stderr);
        dup2(saved, 2);
        close(saved);
        assert_int_equal(g_live, 0);
        completed = g_calls <= k; /* no call failed */
        if (completed) {
            assert_int_equal(status, 0);
        } else {
            assert_int_equal(status, 1);
            assert_non_null(strstr(read_text(log), "vebs check: writing the report "));
            assert_non_null(strstr(read_text(log), "failed: out of memory"));
        }
    }
    json_set_alloc_funcs(saved_malloc, saved_free);
    assert_true(completed);
    assert_true(k > 20); /* the report's allocations were each failed in turn */
    print_message("%ld jansson allocations failed in turn, then the report completed\n", k - 1);
    json_t *r = json_load_file(path, 0, NULL);
    assert_non_null(r);
    assert_int_equal(json_object_size(r), 10);
    json_decref(r);
    remove(path), remove(log);
    free(path), free(log);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_values_and_layout),
        cmocka_unit_test(test_allocation_failures),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
