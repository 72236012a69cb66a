# Debian packages through CPack (`cpack -G DEB` in the build tree, or `cmake --build build --target
# package`): one package per install component, named as Debian names them.
#   libvebs1      runtime   libvebs.so.1 (shlibs and the ldconfig trigger generated)
#   libvebs-dev   dev       header, libvebs.so, libvebs.a, vebs.pc, the CMake package
#   vebs          cli       the vebs program and its viewer
#   python3-vebs  python    the ctypes package, in /usr/lib/python3/dist-packages
# Each carries /usr/share/doc/PACKAGE/copyright and changelog.Debian.gz (cmake/debian/). The packages are
# made for the prefix /usr: tests/check_package.sh builds them, unpacks them into an empty root, and
# uses them from there.
set(VEBS_DEB_MAINTAINER "libvebs developers <libvebs@example.org>" CACHE STRING
    "The Maintainer field of the Debian packages: set it to yours when you publish them")
set(VEBS_DEB_RELEASE 1)
set(VEBS_DEB_VERSION ${PROJECT_VERSION}-${VEBS_DEB_RELEASE})

set(VEBS_DEB_PACKAGES libvebs1 libvebs-dev vebs python3-vebs)
set(VEBS_DEB_COMPONENTS runtime dev cli python)
# changelog.Debian.gz as Debian wants it: gzip -9n (no name, no time stamp), so the bytes are stable.
find_program(VEBS_GZIP gzip)
set(VEBS_DEB_CHANGELOG ${CMAKE_CURRENT_BINARY_DIR}/debian/changelog.Debian.gz)
configure_file(${CMAKE_CURRENT_LIST_DIR}/debian/changelog.in ${CMAKE_CURRENT_BINARY_DIR}/debian/changelog @ONLY)
if(VEBS_GZIP)
  execute_process(COMMAND ${VEBS_GZIP} -9nc ${CMAKE_CURRENT_BINARY_DIR}/debian/changelog
                  OUTPUT_FILE ${VEBS_DEB_CHANGELOG})
endif()
foreach(package component IN ZIP_LISTS VEBS_DEB_PACKAGES VEBS_DEB_COMPONENTS)
  install(FILES ${CMAKE_CURRENT_LIST_DIR}/debian/copyright DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/${package}
          COMPONENT ${component})
  if(VEBS_GZIP)
    install(FILES ${VEBS_DEB_CHANGELOG} DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/${package} COMPONENT ${component})
  endif()
  string(TOUPPER ${component} COMPONENT)
  set(CPACK_DEBIAN_${COMPONENT}_PACKAGE_NAME ${package})
  set(CPACK_DEBIAN_${COMPONENT}_FILE_NAME ${package}_${VEBS_DEB_VERSION}_amd64.deb)
endforeach()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME libvebs)
set(CPACK_PACKAGE_VENDOR "libvebs")
set(CPACK_PACKAGE_CONTACT ${VEBS_DEB_MAINTAINER})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev cli python)
set(CPACK_DEBIAN_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_DEBIAN_PACKAGE_RELEASE ${VEBS_DEB_RELEASE})
set(CPACK_DEBIAN_PACKAGE_MAINTAINER ${VEBS_DEB_MAINTAINER})
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

# Descriptions: the synopsis, then the extended text (CPack indents it; an empty line is a paragraph).
set(VEBS_DEB_SYNOPSIS "facial blendshapes by transfer with virtual edges")
set(VEBS_DEB_ABOUT "libvebs generates a person's facial blendshapes from a template blendshape
set by deformation transfer (Sumner and Popovic 2004) with virtual-edge
constraints (Li, Shen and Liu 2023), which keep thin double layers such as
cheek and mouth cavity from passing through each other.")
# ldconfig runs through its trigger, as Debian's libraries do.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/debian/triggers "activate-noawait ldconfig\n")

set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION libs)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_BINARY_DIR}/debian/triggers)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY "=")
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "${VEBS_DEB_SYNOPSIS}\n${VEBS_DEB_ABOUT}\n\nThis package holds the shared library.")

set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "libvebs1 (= ${VEBS_DEB_VERSION}), libsuitesparse-dev, libopenblas-dev | libblas-dev, libjansson-dev")
set(CPACK_COMPONENT_DEV_DESCRIPTION "${VEBS_DEB_SYNOPSIS} - development files\n${VEBS_DEB_ABOUT}\n\nThis package holds the header, the static library, the pkg-config file and\nthe CMake package.")

set(CPACK_DEBIAN_CLI_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_CLI_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${CMAKE_CURRENT_BINARY_DIR})
set(CPACK_DEBIAN_CLI_PACKAGE_DEPENDS "libvebs1 (= ${VEBS_DEB_VERSION})")
set(CPACK_COMPONENT_CLI_DESCRIPTION "${VEBS_DEB_SYNOPSIS} - program\n${VEBS_DEB_ABOUT}\n\nThis package holds the vebs program (detect, transfer, correspond, retarget,\nrig, check, view) and the web viewer it serves.")

set(CPACK_DEBIAN_PYTHON_PACKAGE_SECTION python)
set(CPACK_DEBIAN_PYTHON_PACKAGE_DEPENDS "python3, python3-numpy, libvebs1 (= ${VEBS_DEB_VERSION})")
set(CPACK_DEBIAN_PYTHON_PACKAGE_SUGGESTS "python3-distributed")
set(CPACK_COMPONENT_PYTHON_DESCRIPTION "${VEBS_DEB_SYNOPSIS} - Python 3\n${VEBS_DEB_ABOUT}\n\nThis package holds the Python 3 package vebs (ctypes bindings and NumPy).")
include(CPack)
