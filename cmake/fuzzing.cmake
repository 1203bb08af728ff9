# libFuzzer builds: -DSTBVH_FUZZ=ON with CMAKE_CXX_COMPILER=clang++-14 (Debian clang-14 + libclang-rt-14-dev).
# Everything is instrumented for coverage and built with ASan + UBSan; tests/fuzz/fuzz_*.cpp become fuzz targets
# (`make fuzz` / `make test-fuzz` use build-fuzz/).
option(STBVH_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)
if(STBVH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "STBVH_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
