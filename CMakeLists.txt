cmake_minimum_required(VERSION 3.20)
project(stbvh LANGUAGES CXX)

# Options ---------------------------------------------------------------------------------------
option(STBVH_NATIVE_ARCH "Compile the C++ tests, benchmarks and tools for this machine's CPU (-march=native)" OFF)
option(STBVH_PORTABLE_KERNELS "x86-64: build the Python module twice (x86-64-v2 baseline, x86-64-v3 AVX2) and pick one at import" ON)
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
# Instruction sets. Nothing may execute an instruction the CPU lacks (a render-farm machine need not have the
# build machine's extensions), so no global -march=native: the Python module is built for a baseline
# (x86-64-v2: SSE4.2) and for AVX2 (x86-64-v3), and stbvh/__init__.py imports the one the CPU supports.
# The C++ tests, benchmarks and tools run on the build machine: they use the best of the two it supports
# (or -march=native with STBVH_NATIVE_ARCH).
set(STBVH_X86 OFF)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(STBVH_X86 ON)
endif()
set(STBVH_HOST_HAS_AVX2 OFF)
if(STBVH_X86 AND EXISTS /proc/cpuinfo)
  file(READ /proc/cpuinfo STBVH_CPUINFO)
  if(STBVH_CPUINFO MATCHES " avx2" AND STBVH_CPUINFO MATCHES " fma" AND STBVH_CPUINFO MATCHES " bmi2")
    set(STBVH_HOST_HAS_AVX2 ON)
  endif()
endif()
if(STBVH_X86)
  set(STBVH_ARCH_BASELINE -march=x86-64-v2)
  set(STBVH_ARCH_AVX2 -march=x86-64-v3)
else()
  set(STBVH_ARCH_BASELINE "")
  set(STBVH_ARCH_AVX2 "")
endif()
if(STBVH_NATIVE_ARCH)
  set(STBVH_ARCH_HOST -march=native)
elseif(STBVH_HOST_HAS_AVX2)
  set(STBVH_ARCH_HOST ${STBVH_ARCH_AVX2})
else()
  set(STBVH_ARCH_HOST ${STBVH_ARCH_BASELINE})
endif()
include(cmake/sanitizers.cmake)
include(cmake/fuzzing.cmake)

# Dependencies (Debian packages; `make deps` installs them) -------------------------------------
# STBVH_SELF_CONTAINED: static OpenImageIO, image libraries and TBB from STBVH_DEPS_PREFIX instead, for the
# Blender extension (cmake/self_contained.cmake; `make build-ext`).
option(STBVH_SELF_CONTAINED "Link OIIO, its image libraries and TBB statically from STBVH_DEPS_PREFIX, hide them" OFF)
set(STBVH_DEPS_PREFIX "" CACHE PATH "Prefix of native/deps/build_static_deps.sh (STBVH_SELF_CONTAINED)")
find_package(Python COMPONENTS Interpreter Development.Module NumPy REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
if(STBVH_SELF_CONTAINED)
  include(cmake/self_contained.cmake)
else()
  find_package(TBB REQUIRED)
  # Debian's OpenImageIO CMake package names /usr/include/opencv4, which only exists with OpenCV installed:
  # link the library directly instead.
  find_path(OIIO_INCLUDE_DIR OpenImageIO/imageio.h REQUIRED)
  find_library(OIIO_LIBRARY OpenImageIO REQUIRED)
  find_library(OIIO_UTIL_LIBRARY OpenImageIO_Util REQUIRED)
  add_library(oiio INTERFACE)
  target_include_directories(oiio INTERFACE ${OIIO_INCLUDE_DIR})
  target_link_libraries(oiio INTERFACE ${OIIO_LIBRARY} ${OIIO_UTIL_LIBRARY})
endif()

add_subdirectory(native)

if(STBVH_TESTS)
  enable_testing()
  add_subdirectory(tests/native)
endif()

if(STBVH_FUZZ OR STBVH_TESTS)
  add_subdirectory(tests/fuzz)  # libFuzzer targets, or their replays as ctests
endif()
