cmake_minimum_required(VERSION 3.16)
project(vebs VERSION 1.0.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type (debug info kept for the ABI check)" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

option(VEBS_BUILD_TESTS "Build the tests" ON)
option(VEBS_BUILD_BENCH "Build the benchmark programs" ON)
option(VEBS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(VEBS_DATA_DIR "$ENV{VEBS_DATA_DIR}" CACHE PATH "Folder holding ict-facekit/ (shared/data)")

include(GNUInstallDirs)
find_package(SuiteSparse REQUIRED)
find_package(OpenBLAS REQUIRED)
find_package(Threads REQUIRED)
# JSON (the glTF reader, writer and rewrite in lib/io/, the vebs program's reports): Debian's jansson,
# found through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)

if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wno-unused-parameter)
endif()
if(VEBS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# The library: one object set, linked as libvebs.so.1 and libvebs.a. lib/ holds one folder per
# capability, lowest layer first (docs/architecture.md; tests/check_layers.sh checks the includes).
set(VEBS_LIB_FOLDERS base geometry numeric vedges corr transfer retarget rig measure io demo)
set(VEBS_SOURCES)
foreach(folder ${VEBS_LIB_FOLDERS})
  file(GLOB folder_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/${folder}/*.c)
  list(APPEND VEBS_SOURCES ${folder_sources})
endforeach()
add_library(vebs_objects OBJECT ${VEBS_SOURCES})
set_target_properties(vebs_objects PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)
target_include_directories(vebs_objects PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/lib)
target_link_libraries(vebs_objects PRIVATE SuiteSparse::CHOLMOD OpenBLAS::OpenBLAS PkgConfig::JANSSON)
target_compile_definitions(vebs_objects PRIVATE VEBS_BUILDING_SHARED _GNU_SOURCE)

set(VEBS_DEPS SuiteSparse::CHOLMOD OpenBLAS::OpenBLAS PkgConfig::JANSSON Threads::Threads m)
add_library(vebs SHARED $<TARGET_OBJECTS:vebs_objects>)
set_target_properties(vebs PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(vebs PRIVATE ${VEBS_DEPS})
target_link_options(vebs PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/lib/vebs.map"
                    "LINKER:--no-undefined")
set_property(TARGET vebs APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/vebs.map)
target_include_directories(vebs PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

add_library(vebs_static STATIC $<TARGET_OBJECTS:vebs_objects>)
set_target_properties(vebs_static PROPERTIES OUTPUT_NAME vebs)
target_link_libraries(vebs_static PUBLIC ${VEBS_DEPS})
target_include_directories(vebs_static PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# The programs built on the library, the vebs command-line program first: programs/CMakeLists.txt.
add_subdirectory(programs)
# The example hosts (engine importer, tutorial program): examples/CMakeLists.txt.
add_subdirectory(examples)

# Installation, in the components that the Debian packages take (cmake/packaging.cmake): runtime
# (libvebs.so.1), dev (header, libvebs.so, libvebs.a, vebs.pc, CMake package), cli (the vebs program
# and its viewer) and python (the ctypes package).
install(TARGETS vebs EXPORT vebsTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev)
install(TARGETS vebs_static EXPORT vebsTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(TARGETS vebs_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT cli)
install(FILES include/vebs/vebs.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vebs COMPONENT dev)
# The .pc file finds its prefix from its own location, so the installed tree is relocatable.
file(RELATIVE_PATH VEBS_PC_PREFIX_FROM_PCDIR "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
set(VEBS_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
set(VEBS_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
configure_file(pkgconfig/vebs.pc.in ${CMAKE_CURRENT_BINARY_DIR}/vebs.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vebs.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
include(CMakePackageConfigHelpers)
set(VEBS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vebs)
configure_package_config_file(cmake/vebsConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/vebsConfig.cmake
                              INSTALL_DESTINATION ${VEBS_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vebsConfigVersion.cmake
                                 COMPATIBILITY SameMajorVersion)
install(EXPORT vebsTargets NAMESPACE vebs:: DESTINATION ${VEBS_CMAKE_DIR} COMPONENT dev)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vebsConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/vebsConfigVersion.cmake
              cmake/FindSuiteSparse.cmake cmake/FindOpenBLAS.cmake DESTINATION ${VEBS_CMAKE_DIR} COMPONENT dev)

# The viewer that `vebs view` serves, at share/vebs/viewer (where it looks from bin/): the page and its
# script, and the three.js files it imports once tests/gltf/setup.sh has staged them from npm into
# build/viewer (ctest's glTF checks run it; without it the viewer folder lacks three/ and `vebs view`
# says so).
install(FILES docs/viewer/index.html docs/viewer/viewer.js DESTINATION ${CMAKE_INSTALL_DATADIR}/vebs/viewer COMPONENT cli)
install(DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/viewer/three DESTINATION ${CMAKE_INSTALL_DATADIR}/vebs/viewer
        COMPONENT cli OPTIONAL)

# The Python package, into VEBS_PYTHON_DIR under the prefix (Debian's dist-packages: on python3's path
# for the prefix /usr; elsewhere add PREFIX/lib/python3/dist-packages to PYTHONPATH). The generated
# _location.py tells it where the library is installed, relative to the package, so the installed
# package loads the installed libvebs.so.1 without VEBS_LIBRARY.
set(VEBS_PYTHON_DIR lib/python3/dist-packages CACHE STRING "Where cmake --install puts the Python package, under the prefix")
file(RELATIVE_PATH VEBS_PY_LIBRARY_FROM_PACKAGE "/p/${VEBS_PYTHON_DIR}/vebs" "/p/${CMAKE_INSTALL_LIBDIR}/libvebs.so.${PROJECT_VERSION_MAJOR}")
configure_file(python/_location.py.in ${CMAKE_CURRENT_BINARY_DIR}/python/_location.py @ONLY)
install(DIRECTORY python/vebs DESTINATION ${VEBS_PYTHON_DIR} COMPONENT python
        FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/python/_location.py DESTINATION ${VEBS_PYTHON_DIR}/vebs COMPONENT python)
add_subdirectory(blender)  # the Blender add-on, installed beside the package (docs/blender.md)
include(cmake/packaging.cmake)

if(VEBS_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(VEBS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
