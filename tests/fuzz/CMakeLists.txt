# One libFuzzer binary per tests/fuzz/fuzz_*.cpp (configured only with -DSTBVH_FUZZ=ON, see cmake/fuzzing.cmake).
file(GLOB STBVH_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${STBVH_FUZZERS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE stbvh_core)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
