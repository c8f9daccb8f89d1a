# libFuzzer harnesses (PN_FUZZ=ON, clang only): one executable per reader,
# named after its folder in corpus/ and its dictionary <name>.dict; run them
# with scripts/run-fuzzers. fuzz_seeds writes the binary seed inputs.
set(PN_FUZZ_CLI_SOURCES ${PROJECT_SOURCE_DIR}/cli/npy.c ${PROJECT_SOURCE_DIR}/cli/tangent.c)

function(pn_fuzzer name src)
  add_executable(fuzz_${name} ${src} fuzz_common.c ${ARGN})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/cli)
  target_compile_options(fuzz_${name} PRIVATE ${PN_WARNINGS})
  target_link_libraries(fuzz_${name} PRIVATE penumbra)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

pn_fuzzer(scene fuzz_scene.c)
pn_fuzzer(obj fuzz_mesh.c)
pn_fuzzer(ply fuzz_mesh.c)
target_compile_definitions(fuzz_ply PRIVATE FUZZ_PLY)
pn_fuzzer(serialized fuzz_mesh.c)
target_compile_definitions(fuzz_serialized PRIVATE FUZZ_SERIALIZED)
foreach(ext exr png pfm npy)
  set(name image_${ext})
  if(ext STREQUAL "png")
    set(name image_stb)
  endif()
  pn_fuzzer(${name} fuzz_image.c)
  target_compile_definitions(fuzz_${name} PRIVATE FUZZ_EXT=".${ext}")
endforeach()
pn_fuzzer(tangent fuzz_tangent.c ${PN_FUZZ_CLI_SOURCES})

add_executable(fuzz_seeds fuzz_seeds.c ${PROJECT_SOURCE_DIR}/cli/npy.c)
target_include_directories(fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/cli
  ${OPENEXR_INCLUDE_DIRS})
target_compile_options(fuzz_seeds PRIVATE ${PN_WARNINGS})
target_link_libraries(fuzz_seeds PRIVATE penumbra)
