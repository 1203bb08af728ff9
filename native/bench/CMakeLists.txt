# Benchmarks: each bench/*.cpp is one program; Embree 3 is the peer (never linked into the renderer).
find_package(embree 3 CONFIG REQUIRED)
file(GLOB STBVH_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${STBVH_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/tests/native)
  target_link_libraries(${name} PRIVATE stbvh_core embree)
endforeach()
