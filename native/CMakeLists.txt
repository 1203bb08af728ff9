# The library: header-first core plus the .cpp side (builders, renderer, scene assembly).
file(GLOB_RECURSE STBVH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(stbvh_core STATIC ${STBVH_SOURCES})
target_include_directories(stbvh_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(stbvh_core PUBLIC TBB::tbb oiio)

# The Python package: build/python/stbvh/{__init__.py, ..., _native*.so}
set(STBVH_PY_DIR ${CMAKE_BINARY_DIR}/python/stbvh)
file(GLOB STBVH_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/*.cpp)
pybind11_add_module(_native ${STBVH_BINDINGS})
target_link_libraries(_native PRIVATE stbvh_core)
set_target_properties(_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${STBVH_PY_DIR})
file(GLOB STBVH_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/stbvh/*.py)
add_custom_target(stbvh_python ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${STBVH_PY_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${STBVH_PY_FILES} ${STBVH_PY_DIR}
  DEPENDS ${STBVH_PY_FILES}
  COMMENT "Copying the stbvh Python package into the build tree")
add_dependencies(_native stbvh_python)

# Command-line tools and benchmarks.
add_subdirectory(tools)
if(STBVH_BENCH)
  add_subdirectory(bench)
endif()
