# Every tests/test_*.c is one cmocka program and one ctest test (shared
# helpers are headers: chi2.h, boundary_check.h). Tests find
# their data through PN_TEST_DATA (tests/data) and PN_SHARED_DATA (../shared/data).
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
file(GLOB PN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
# The library again, with the counting and failing allocator of
# core/alloc.c (PN_ALLOC_FAULTS), for test_alloc_sweep only.
add_library(penumbra_faults STATIC ${PN_SOURCES})
target_include_directories(penumbra_faults PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${PROJECT_SOURCE_DIR}/src ${OPENEXR_INCLUDE_DIRS})
target_compile_options(penumbra_faults PRIVATE ${PN_WARNINGS})
target_compile_definitions(penumbra_faults PUBLIC PN_ALLOC_FAULTS)
get_target_property(PN_LIBRARY_DEPS penumbra LINK_LIBRARIES)
target_link_libraries(penumbra_faults PUBLIC ${PN_LIBRARY_DEPS})
# Programs run as several ctest tests, each a slice of their cases: the
# derivative checks take about 900 s in all under the sanitizers on a busy
# 2-core machine, past one test's timeout.
set(PN_TEST_SLICES_test_derivative 4)
foreach(src ${PN_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${OPENEXR_INCLUDE_DIRS})
  target_compile_options(${name} PRIVATE ${PN_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    PN_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    PN_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    PN_CLI="$<TARGET_FILE:penumbra_cli>")
  if(name STREQUAL "test_alloc_sweep")
    target_link_libraries(${name} PRIVATE penumbra_faults PkgConfig::CMOCKA)
  else()
    target_link_libraries(${name} PRIVATE penumbra PkgConfig::CMOCKA)
  endif()
  add_dependencies(${name} penumbra_cli)
  if(DEFINED PN_TEST_SLICES_${name})
    # one ctest test per slice of the program's cases (tests/shards.h)
    math(EXPR last "${PN_TEST_SLICES_${name}} - 1")
    foreach(i RANGE ${last})
      add_test(NAME ${name}_${i} COMMAND ${name} ${i}/${PN_TEST_SLICES_${name}})
      set_tests_properties(${name}_${i} PROPERTIES TIMEOUT 900)
    endforeach()
    continue()
  endif()
  add_test(NAME ${name} COMMAND ${name})
  # No program takes more than about 115 CPU-s (under 60 s alone on 2 cores:
  # the statistical boundary checks, split into test_boundary_*.c to stay
  # so); 900 s, eight times that, leaves room for a machine shared by several
  # builds and test runs, and still ends a hang.
  set_tests_properties(${name} PROPERTIES TIMEOUT 900)
  if(name STREQUAL "test_alloc_sweep" AND PN_ASAN)
    # about ten times slower there: only the 1-thread sweeps (every
    # allocation point, about 300 CPU-s), with a timeout to match
    target_compile_definitions(${name} PRIVATE PN_UNDER_SANITIZER)
    set_tests_properties(${name} PROPERTIES TIMEOUT 2700)
  endif()
endforeach()

# The sweep sees only allocations that go through core/alloc.h: no call of
# the C library's allocator elsewhere in src/ (comments aside).
add_test(NAME alloc_layer_only COMMAND sh -c
  "! grep -rnE '(^|[^_[:alnum:]])(malloc|calloc|realloc|free|strdup|strndup)[[:space:]]*[(]' --include=*.c --include=*.h src | grep -vE '^src/core/alloc[.](c|h):|^[^:]*:[0-9]+:[[:space:]]*([*]|/[*])'"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The Python tests (tests/python/test_*.py), one ctest test per file, run
# with the build tree's package (build/python) by the interpreter CMake
# found. They need pytest and NumPy (scripts/install-python-deps).
if(TARGET penumbra_python)
  set(PN_PY_ENV "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PN_CLI=$<TARGET_FILE:penumbra_cli>;PN_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data;PN_SHARED_DATA=${PROJECT_SOURCE_DIR}/../shared/data")
  if(PN_ASAN)
    # the interpreter is not instrumented: the sanitizers' runtimes must load first
    execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE PN_LIBASAN OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libubsan.so OUTPUT_VARIABLE PN_LIBUBSAN OUTPUT_STRIP_TRAILING_WHITESPACE)
    # (PN_UNDER_SANITIZER: test_examples skips its minutes-long runs)
    list(APPEND PN_PY_ENV "LD_PRELOAD=${PN_LIBASAN} ${PN_LIBUBSAN}" "ASAN_OPTIONS=detect_leaks=0" "PN_UNDER_SANITIZER=1")
  endif()
  file(GLOB PN_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  foreach(src ${PN_PY_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_test(NAME python_${name} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${src})
    # pytest exits 5 when it collected nothing, as when a module skips itself
    # (test_torch.py without torch): ctest reports that as skipped, not failed
    set_tests_properties(python_${name} PROPERTIES TIMEOUT 900 ENVIRONMENT "${PN_PY_ENV}" SKIP_RETURN_CODE 5)
  endforeach()
endif()

# Renders over MPI (tests/mpi_check.sh) when the penumbra command is built
# with it: 1, 2 and 3 ranks against one process, and a failing rank.
if(MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
  add_test(NAME mpi_ranks COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mpi_check.sh ${MPIEXEC_EXECUTABLE}
    $<TARGET_FILE:penumbra_cli> ${CMAKE_CURRENT_SOURCE_DIR}/data)
  set_tests_properties(mpi_ranks PROPERTIES TIMEOUT 900)
endif()
