# Each tools/*.cpp is one command-line program linked against the library.
file(GLOB STBVH_TOOLS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${STBVH_TOOLS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE stbvh_core)
endforeach()
