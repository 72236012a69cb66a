# Example hosts, built with the library and run by ctest (tests/check_examples.sh, tests/check_tutorial.sh):
# the engine importer (examples/importer) and the tutorial's C program (examples/tutorial), linked to the
# shared library as a host would. The vebs command-line program is in programs/vebs.
add_executable(vebs_example_importer importer/importer.c)
add_executable(vebs_example_transfer tutorial/transfer.c)
foreach(example vebs_example_importer vebs_example_transfer)
  target_link_libraries(${example} PRIVATE vebs)
  string(REPLACE "vebs_example_" "" name ${example})
  set_target_properties(${example} PROPERTIES OUTPUT_NAME ${name} RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)
endforeach()
