/* Shared by the tests: cmocka, data locations, small mesh builders and references. */
#ifndef VEBS_TEST_COMMON_H
#define VEBS_TEST_COMMON_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "test_rand.h"

#include "vebs/vebs.h"

/* Fails the test with the library's message when a call does not return VEBS_OK. */
#define CHECK_OK(call)                                                                              \
    do {                                                                                            \
        int32_t status_ = (call);                                                                   \
        if (status_ != VEBS_OK)                                                                     \
            fail_msg("%s returned %s: %s", #call, vebs_status_string(status_), vebs_last_error_message()); \
    } while (0)

/* The unpacked ICT-FaceKit folder (holding FaceXModel/ and targets/), or NULL when the build was
 * configured without VEBS_DATA_DIR; tests then skip (CI always configures it). */
const char *test_ict_dir(void);
/* Skips the calling test unless the ICT data is there; returns the folder. */
const char *test_require_ict(void);
/* The exit status that ctest reports as a skipped test (SKIP_RETURN_CODE in tests/CMakeLists.txt). */
#define TEST_SKIPPED 77
/* For a program whose every test needs the ICT data: nonzero, after saying what is missing, when the
 * data is not there; main then returns TEST_SKIPPED instead of running the group. */
int test_ict_program_skipped(void);
/* A path under the ICT folder: test_ict_path("FaceXModel/jawOpen.obj"). Static buffer per call site
 * is not needed: returns a newly allocated string that the caller frees. */
char *test_ict_path(const char *relative);
/* Reads an OBJ, failing the test on error. */
vebs_mesh *test_load_obj(const char *path);
/* Reads an OBJ under the ICT folder (test_ict_path), failing the test on error. */
vebs_mesh *test_load_ict_obj(const char *relative);
/* A writable scratch folder for this test program (created on demand); returns a new string. */
char *test_tmp_path(const char *name);
/* Copies all positions of a mesh as packed doubles (malloc'd). */
double *test_positions(const vebs_mesh *mesh, uint32_t *count);
/* A w x h grid of unit quads in z = 0 (counter-clockwise seen from +z), given as polygons, plus one
 * isolated vertex at (10, 10, 10) when `isolated`; fails the test on error. */
vebs_mesh *test_quad_grid(uint32_t w, uint32_t h, int isolated);
/* A GLB file (malloc'd, `*size` bytes) of the JSON text `json` (padded with spaces) and, when
 * `bin_size` > 0, a BIN chunk of `bin` (padded with zeros): for tests that write glTF by hand. */
uint8_t *test_make_glb(const char *json, const uint8_t *bin, uint32_t bin_size, uint64_t *size);
/* The product's virtual edges on `mesh` (vebs transfer's defaults: the automatic tau_d, thinning at
 * 0.4 x the mean edge length). */
vebs_vedges *test_default_vedges(vebs_context *ctx, const vebs_mesh *mesh);
/* The ICT expressions `names` (FaceXModel/<name>.obj, `n` vertices each) one after another, packed
 * xyz; malloc'd. */
double *test_ict_shapes(const char *const *names, int count, uint32_t n);
/* FNV-1a hashing of outputs, to compare runs: test_fnv continues the hash `h` (start from
 * TEST_FNV_OFFSET) over `size` bytes of `data`. */
#define TEST_FNV_OFFSET 0xcbf29ce484222325ull
uint64_t test_fnv(uint64_t h, const void *data, size_t size);

/* A host allocator for tests of allocation failures and leaks: counts calls (malloc and realloc)
 * and live blocks, and makes call number `fail_at` (0-based; -1 never) return NULL. Thread-safe
 * (atomic counters). Set it on a fresh context with test_allocator_context. */
typedef struct {
    long calls, live, fail_at, failed;
} test_allocator;
void test_allocator_init(test_allocator *a, long fail_at);
/* A new context using `a`, with `threads` worker threads; fails the test on error. */
vebs_context *test_allocator_context(test_allocator *a, int32_t threads);

#endif
