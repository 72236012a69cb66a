# Unit tests: every tests/test_*.c is one cmocka program and one ctest test, linked statically so that
# it may also check internals. Tests that need the ICT-FaceKit data find it through VEBS_ICT_DIR, which
# the ict_data fixture fills by unpacking ${VEBS_DATA_DIR}/ict-facekit once per build tree. Without
# VEBS_DATA_DIR, VEBS_ICT_DIR is not set at all: those tests skip (cmocka's skip inside a program,
# exit status 77 = ctest's "Skipped" for a program or check that runs on the data alone).
find_library(CMOCKA_LIBRARY cmocka REQUIRED)
find_path(CMOCKA_INCLUDE_DIR cmocka.h REQUIRED)
find_package(Python3 COMPONENTS Interpreter)

set(VEBS_TEST_ENV "VEBS_DATA_DIR=${VEBS_DATA_DIR}" "VEBS_CLI=$<TARGET_FILE:vebs_cli>")
if(VEBS_DATA_DIR)
  if(NOT EXISTS ${VEBS_DATA_DIR}/ict-facekit/expand.py)
    message(FATAL_ERROR "VEBS_DATA_DIR=${VEBS_DATA_DIR} holds no ict-facekit/expand.py: give the folder that "
                        "holds ict-facekit/ (in this project's layout, ../shared/data), or leave it empty to "
                        "skip the tests on the ICT-FaceKit data")
  endif()
  set(VEBS_ICT_DIR ${CMAKE_BINARY_DIR}/ict)
  list(APPEND VEBS_TEST_ENV "VEBS_ICT_DIR=${VEBS_ICT_DIR}")
  add_test(NAME ict_data COMMAND ${Python3_EXECUTABLE} ${VEBS_DATA_DIR}/ict-facekit/expand.py ${VEBS_ICT_DIR})
  set_tests_properties(ict_data PROPERTIES FIXTURES_SETUP ict_data)
endif()

add_library(vebs_test_common STATIC common.c)
target_include_directories(vebs_test_common PUBLIC ${CMOCKA_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(vebs_test_common PUBLIC vebs_static ${CMOCKA_LIBRARY})

file(GLOB VEBS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${VEBS_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE vebs_test_common)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
    ENVIRONMENT "${VEBS_TEST_ENV};VEBS_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp")
  if(VEBS_DATA_DIR)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED ict_data)
  endif()
endforeach()

# test_cli_json checks the vebs program's report writer itself: its sources are compiled in.
target_sources(test_cli_json PRIVATE ${PROJECT_SOURCE_DIR}/programs/vebs/cli_json.c
               ${PROJECT_SOURCE_DIR}/programs/vebs/cli_part_names.c)
target_include_directories(test_cli_json PRIVATE ${PROJECT_SOURCE_DIR}/programs/vebs)
target_compile_definitions(test_cli_json PRIVATE _GNU_SOURCE)

# Checks written as scripts: tests/check_*.sh, run with the build and source trees as arguments.
file(GLOB VEBS_CHECKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/check_*.sh)
foreach(script ${VEBS_CHECKS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${script} ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800
    ENVIRONMENT "${VEBS_TEST_ENV};VEBS_LIBRARY=$<TARGET_FILE:vebs>")
  if(VEBS_DATA_DIR)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED ict_data)
  endif()
endforeach()

# Fuzz targets (tests/fuzz/fuzz_<name>.c): as replay programs over tests/fuzz/corpus/<name>/ in every
# build (run by check_fuzz_corpus.sh), and as libFuzzer programs when configured with VEBS_FUZZ=ON
# under clang (run by check_fuzz.sh in a tree of its own).
option(VEBS_FUZZ "Build the libFuzzer targets (clang)" OFF)
file(GLOB VEBS_FUZZ_TARGETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.c)
foreach(src ${VEBS_FUZZ_TARGETS})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "fuzz_" "replay_" replay ${name})
  add_executable(${replay} ${src} fuzz/replay_main.c)
  target_link_libraries(${replay} PRIVATE vebs_static)
  target_include_directories(${replay} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fuzz ${PROJECT_SOURCE_DIR}/lib)
  set_target_properties(${replay} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  if(VEBS_FUZZ)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(${name} PRIVATE VEBS_LIBFUZZER)
    target_link_libraries(${name} PRIVATE vebs_static)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fuzz ${PROJECT_SOURCE_DIR}/lib)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endif()
endforeach()
