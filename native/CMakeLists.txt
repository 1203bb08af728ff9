# The library: header-first core plus the .cpp side (builders, renderer, scene assembly), compiled once per
# instruction set it is used with (see the top-level CMakeLists.txt).
file(GLOB_RECURSE STBVH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
function(stbvh_add_core name)
  add_library(${name} STATIC ${STBVH_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PUBLIC TBB::tbb oiio)
  target_compile_options(${name} PUBLIC ${ARGN})
endfunction()

# The Python package: build/python/stbvh/{__init__.py, ..., _native*.so}
set(STBVH_PY_DIR ${CMAKE_BINARY_DIR}/python/stbvh)
file(GLOB STBVH_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/*.cpp)
file(GLOB STBVH_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/stbvh/*.py)
add_custom_target(stbvh_python ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${STBVH_PY_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${STBVH_PY_FILES} ${STBVH_PY_DIR}
  DEPENDS ${STBVH_PY_FILES}
  COMMENT "Copying the stbvh Python package into the build tree")
# One extension module per instruction set: stbvh._native_<variant>, linked to the core built for it.
function(stbvh_add_module variant core)
  pybind11_add_module(_native_${variant} ${STBVH_BINDINGS})
  target_compile_definitions(_native_${variant} PRIVATE STBVH_MODULE_NAME=_native_${variant})
  target_link_libraries(_native_${variant} PRIVATE ${core} ${CMAKE_DL_LIBS})  # dlopen: oidn_library.cpp
  set_target_properties(_native_${variant} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${STBVH_PY_DIR})
  add_dependencies(_native_${variant} stbvh_python)
  if(STBVH_SELF_CONTAINED)
    stbvh_self_contained_module(_native_${variant})
  endif()
endfunction()
# The CPU check that picks the variant, compiled for plain x86-64 so it runs anywhere (no pybind11, no C++ lib).
Python_add_library(_cpu MODULE WITH_SOABI ${CMAKE_CURRENT_SOURCE_DIR}/python/cpu/cpu_features.cpp)
set_target_properties(_cpu PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${STBVH_PY_DIR})
add_dependencies(_cpu stbvh_python)
if(STBVH_SELF_CONTAINED)
  stbvh_self_contained_module(_cpu)
endif()

if(STBVH_X86 AND STBVH_PORTABLE_KERNELS)
  stbvh_add_core(stbvh_core_baseline ${STBVH_ARCH_BASELINE})
  stbvh_add_core(stbvh_core_avx2 ${STBVH_ARCH_AVX2})
  stbvh_add_module(baseline stbvh_core_baseline)
  stbvh_add_module(avx2 stbvh_core_avx2)
  # Tests, benchmarks and tools: the variant this machine runs (unless -march=native is asked for).
  if(STBVH_NATIVE_ARCH)
    stbvh_add_core(stbvh_core ${STBVH_ARCH_HOST})
  elseif(STBVH_HOST_HAS_AVX2)
    add_library(stbvh_core ALIAS stbvh_core_avx2)
  else()
    add_library(stbvh_core ALIAS stbvh_core_baseline)
  endif()
  set(STBVH_HOST_MODULE _native_baseline)
  if(STBVH_HOST_HAS_AVX2)
    set(STBVH_HOST_MODULE _native_avx2)
  endif()
else()
  stbvh_add_core(stbvh_core ${STBVH_ARCH_HOST})
  stbvh_add_module(host stbvh_core)
  set(STBVH_HOST_MODULE _native_host)
endif()
# The Python package with only the module variant this machine imports (sanitizer builds build just this).
add_custom_target(stbvh_host_module)
add_dependencies(stbvh_host_module _cpu ${STBVH_HOST_MODULE})

# Command-line tools and benchmarks.
add_subdirectory(tools)
if(STBVH_BENCH)
  add_subdirectory(bench)
endif()
