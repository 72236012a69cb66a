# The Blender add-on (docs/blender.md): installed with the Python package (component python, so the
# python3-vebs Debian package carries it) as VEBS_PYTHON_DIR/vebs_blender, and zipped for Blender's
# Preferences > Add-ons > Install by the target vebs_blender_zip: build/vebs_blender.zip holds the
# folder vebs_blender/ with a copy of the vebs package inside (vebs_blender/vebs), so the zip needs
# only libvebs (installed, or VEBS_LIBRARY).
file(GLOB VEBS_BLENDER_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vebs_blender/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/vebs_blender/*.toml)
file(GLOB VEBS_BLENDER_PYTHON CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/vebs/*.py)

install(FILES ${VEBS_BLENDER_FILES} DESTINATION ${VEBS_PYTHON_DIR}/vebs_blender COMPONENT python)

set(VEBS_BLENDER_STAGE ${CMAKE_CURRENT_BINARY_DIR}/stage)
set(VEBS_BLENDER_ZIP ${CMAKE_BINARY_DIR}/vebs_blender.zip)
add_custom_command(OUTPUT ${VEBS_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${VEBS_BLENDER_STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${VEBS_BLENDER_STAGE}/vebs_blender/vebs
  COMMAND ${CMAKE_COMMAND} -E copy ${VEBS_BLENDER_FILES} ${VEBS_BLENDER_STAGE}/vebs_blender/
  COMMAND ${CMAKE_COMMAND} -E copy ${VEBS_BLENDER_PYTHON} ${VEBS_BLENDER_STAGE}/vebs_blender/vebs/
  COMMAND ${CMAKE_COMMAND} -E rm -f ${VEBS_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E chdir ${VEBS_BLENDER_STAGE} ${CMAKE_COMMAND} -E tar cf ${VEBS_BLENDER_ZIP} --format=zip vebs_blender
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  DEPENDS ${VEBS_BLENDER_FILES} ${VEBS_BLENDER_PYTHON}
  COMMENT "Zipping the Blender add-on into vebs_blender.zip"
  VERBATIM)
add_custom_target(vebs_blender_zip ALL DEPENDS ${VEBS_BLENDER_ZIP})
