# tests/fuzz/fuzz_*.cpp: with -DSTBVH_FUZZ=ON (clang, see cmake/fuzzing.cmake) each becomes a libFuzzer binary;
# otherwise each becomes replay_<name>, a ctest that runs tests/fuzz/regressions/<name> and tests/fuzz/corpus/<name>
# through the same checks (any compiler; FuzzedDataProvider.h is a header of Debian's libclang-common-14-dev).
file(GLOB STBVH_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
file(GLOB _fdp_headers /usr/lib/llvm-*/lib/clang/*/include/fuzzer/FuzzedDataProvider.h)
if(NOT STBVH_FUZZ AND NOT _fdp_headers)
  message(WARNING "fuzzer/FuzzedDataProvider.h not found (apt-get install libclang-common-14-dev): no fuzz replays")
  return()
endif()
foreach(src ${STBVH_FUZZERS})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" short ${name})
  if(STBVH_FUZZ)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE stbvh_core)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  else()
    # A copy of the one header: clang's include directory would shadow GCC's own intrinsics headers.
    list(GET _fdp_headers 0 _fdp)
    set(_fdp_dir ${CMAKE_CURRENT_BINARY_DIR}/include)
    configure_file(${_fdp} ${_fdp_dir}/fuzzer/FuzzedDataProvider.h COPYONLY)
    add_executable(replay_${short} ${src} replay_main.cpp)
    target_include_directories(replay_${short} PRIVATE ${_fdp_dir})
    target_link_libraries(replay_${short} PRIVATE stbvh_core)
    add_test(NAME FuzzReplay.${short}
             COMMAND replay_${short} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${short} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${short})
  endif()
endforeach()
