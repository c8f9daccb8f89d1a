# Benchmarks: programs that print their figures (never run by ctest).
file(GLOB PN_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
foreach(src ${PN_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_include_directories(bench_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(bench_${name} PRIVATE ${PN_WARNINGS})
  target_link_libraries(bench_${name} PRIVATE penumbra)
endforeach()
