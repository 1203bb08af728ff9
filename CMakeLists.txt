cmake_minimum_required(VERSION 3.20)
project(stbvh LANGUAGES CXX)

# Options ---------------------------------------------------------------------------------------
option(STBVH_NATIVE_ARCH "Compile for this machine's CPU (AVX2 where present)" ON)
option(STBVH_TESTS "Build the GoogleTest suite" ON)
option(STBVH_BENCH "Build benchmarks (needs Embree 3 as the peer)" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# No silent a*b+c contraction: the BVH and brute force must compute bit-identical hits wherever inlined.
add_compile_options(-ffp-contract=off)
if(STBVH_NATIVE_ARCH)
  add_compile_options(-march=native)
endif()
include(cmake/sanitizers.cmake)
include(cmake/fuzzing.cmake)

# Dependencies (Debian packages; `make deps` installs them) -------------------------------------
find_package(TBB REQUIRED)
find_package(Python COMPONENTS Interpreter Development.Module NumPy REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
# Debian's OpenImageIO CMake package names /usr/include/opencv4, which only exists with OpenCV installed:
# link the library directly instead.
find_path(OIIO_INCLUDE_DIR OpenImageIO/imageio.h REQUIRED)
find_library(OIIO_LIBRARY OpenImageIO REQUIRED)
find_library(OIIO_UTIL_LIBRARY OpenImageIO_Util REQUIRED)
add_library(oiio INTERFACE)
target_include_directories(oiio INTERFACE ${OIIO_INCLUDE_DIR})
target_link_libraries(oiio INTERFACE ${OIIO_LIBRARY} ${OIIO_UTIL_LIBRARY})

add_subdirectory(native)

if(STBVH_TESTS)
  enable_testing()
  add_subdirectory(tests/native)
endif()

if(STBVH_FUZZ OR STBVH_TESTS)
  add_subdirectory(tests/fuzz)  # libFuzzer targets, or their replays as ctests
endif()
