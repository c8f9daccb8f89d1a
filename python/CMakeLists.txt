# The Python package: the extension penumbra._core (python/_core.c, on the
# public header only) and the pure-Python modules of python/penumbra/. The
# build tree gets an importable package in build/python (the tests use it);
# a wheel installs the same files.
Python3_add_library(penumbra_python MODULE WITH_SOABI _core.c)
set_target_properties(penumbra_python PROPERTIES OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/penumbra)
# Python's headers do not build under -Wconversion -Wshadow; the binding
# keeps -Wall -Wextra.
target_compile_options(penumbra_python PRIVATE -Wall -Wextra $<$<BOOL:${PN_WERROR}>:-Werror>)
target_link_libraries(penumbra_python PRIVATE penumbra)

file(GLOB PN_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/penumbra/*.py)
add_custom_target(penumbra_python_files ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/python/penumbra
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PN_PY_FILES} ${PROJECT_BINARY_DIR}/python/penumbra/
  DEPENDS ${PN_PY_FILES}
  COMMENT "Copying the Python package into the build tree")

if(SKBUILD)
  install(TARGETS penumbra_python LIBRARY DESTINATION penumbra)
endif()
