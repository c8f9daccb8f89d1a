cmake_minimum_required(VERSION 3.18)
project(penumbra VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# errno is never read after math calls: let sqrtf and friends inline.
set(CMAKE_C_FLAGS_RELEASE "-O2 -g -fno-math-errno")

option(PN_WERROR "Treat warnings as errors" OFF)
option(PN_ASAN "Build with AddressSanitizer and UBSan" OFF)
# libFuzzer harnesses (tests/fuzz/, scripts/run-fuzzers): only the library and
# them are built, all instrumented for coverage and the sanitizers
option(PN_FUZZ "Build the fuzz harnesses (clang)" OFF)
# The Python module (python/): built when CPython's headers are found; a
# wheel build (scikit-build-core sets SKBUILD) builds only the library and it.
option(PN_PYTHON "Build the Python module penumbra._core" ON)
option(PN_REQUIRE_PYTHON "Fail when the Python module cannot be built" OFF)

set(PN_WARNINGS -Wall -Wextra -Wshadow -Wconversion -Wdouble-promotion
    -Wswitch-enum -Wmissing-prototypes -Wno-sign-conversion)
if(PN_WERROR)
  list(APPEND PN_WARNINGS -Werror)
endif()
if(PN_ASAN)
  # float-cast-overflow is not part of GCC's "undefined"; no recovery, so
  # that a UBSan report fails its test instead of only printing
  set(PN_SANITIZE -fsanitize=address,undefined,float-cast-overflow)
  # -O1 (after the Debug -O0, so it wins): the sanitizers' usual level, several
  # times faster than -O0 and still exact in its reports
  add_compile_options(${PN_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer -O1)
  add_link_options(${PN_SANITIZE})
endif()
if(PN_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PN_FUZZ needs clang (libFuzzer): configure with CC=clang")
  endif()
  if(PN_ASAN)
    message(FATAL_ERROR "PN_FUZZ already builds with the sanitizers: leave PN_ASAN off")
  endif()
  # the harness executables add -fsanitize=fuzzer (libFuzzer's main) when linked
  set(PN_SANITIZE -fsanitize=address,undefined,float-cast-overflow)
  add_compile_options(-fsanitize=fuzzer-no-link ${PN_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(${PN_SANITIZE})
  set(PN_PYTHON OFF)
endif()

find_package(PkgConfig REQUIRED)
find_package(embree 3 REQUIRED)
pkg_check_modules(EXPAT REQUIRED IMPORTED_TARGET expat)
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

file(GLOB PN_SOURCES CONFIGURE_DEPENDS
  src/core/*.c src/scene/*.c src/io/*.c src/shapes/*.c src/bsdfs/*.c src/emitters/*.c
  src/textures/*.c src/accel/*.c src/render/*.c src/api/*.c)

add_library(penumbra ${PN_SOURCES})
target_include_directories(penumbra PUBLIC include PRIVATE src)
target_compile_options(penumbra PRIVATE ${PN_WARNINGS})
# OpenEXR's pkg-config entry names the C++ libraries; penumbra only uses the C
# core library (OpenEXRCore), so link that one directly.
target_include_directories(penumbra PRIVATE ${OPENEXR_INCLUDE_DIRS})
target_link_libraries(penumbra PUBLIC embree PkgConfig::EXPAT OpenEXRCore
  PkgConfig::STB ZLIB::ZLIB Threads::Threads m)

if(PN_PYTHON)
  if(PN_REQUIRE_PYTHON)
    find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  else()
    find_package(Python3 COMPONENTS Interpreter Development.Module)
  endif()
  if(Python3_FOUND)
    # the static library goes into a shared module
    set_target_properties(penumbra PROPERTIES POSITION_INDEPENDENT_CODE ON)
    add_subdirectory(python)
  else()
    message(STATUS "penumbra: no Python development headers; the Python module is not built")
  endif()
endif()
if(SKBUILD)
  return()
endif()
if(PN_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_executable(penumbra_cli cli/main.c cli/npy.c cli/tangent.c)
set_target_properties(penumbra_cli PROPERTIES OUTPUT_NAME penumbra)
target_compile_options(penumbra_cli PRIVATE ${PN_WARNINGS})
target_link_libraries(penumbra_cli PRIVATE penumbra)
# MPI (optional): `mpirun -n N penumbra render|forward|backward|fd ...` splits
# a render over the ranks (cli/mpi.c; the library itself has no MPI)
option(PN_MPI "Build the penumbra command with MPI when MPI is found" ON)
if(PN_MPI)
  find_package(MPI COMPONENTS C)
endif()
if(MPI_C_FOUND)
  target_sources(penumbra_cli PRIVATE cli/mpi.c)
  target_compile_definitions(penumbra_cli PRIVATE PN_HAVE_MPI)
  target_link_libraries(penumbra_cli PRIVATE MPI::MPI_C)
  message(STATUS "penumbra: the penumbra command is built with MPI (${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "penumbra: no MPI; the penumbra command runs as one process")
endif()

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
