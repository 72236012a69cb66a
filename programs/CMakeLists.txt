# The vebs command-line program (programs/vebs): one source per subcommand (cmd_<name>.c) and one per
# shared idea. Built into the top of the build tree as `vebs`, where the tests find it
# ($<TARGET_FILE:vebs_cli>) and tests/gltf/setup.sh stages the viewer next to it.
file(GLOB VEBS_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vebs/*.c)
# lib/base/utf8.c is compiled in too: the program sees only the public API, and its reports check
# UTF-8 as the glTF writer does.
add_executable(vebs_cli ${VEBS_CLI_SOURCES} ${PROJECT_SOURCE_DIR}/lib/base/utf8.c)
target_include_directories(vebs_cli PRIVATE ${PROJECT_SOURCE_DIR}/lib)
set_target_properties(vebs_cli PROPERTIES OUTPUT_NAME vebs RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(vebs_cli PRIVATE vebs PkgConfig::JANSSON Threads::Threads m ${CMAKE_DL_LIBS}) # jansson: the reports (cli_json.c); threads: the measuring (cmd_transfer.c); dl: cli_blas.c
target_compile_definitions(vebs_cli PRIVATE _GNU_SOURCE)
