# One GoogleTest binary from every tests/native/*.cpp; Embree 3 is linked here as the outside oracle only.
find_package(GTest REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
file(GLOB STBVH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(stbvh_tests ${STBVH_TEST_SOURCES})
target_include_directories(stbvh_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stbvh_tests PRIVATE stbvh_core embree GTest::gtest GTest::gtest_main)
include(GoogleTest)
if(STBVH_SANITIZE STREQUAL "address")
  # OpenImageIO 2.4 (Debian 12) frees a private TextureSystem through TextureSystemImpl's class operator delete,
  # `::delete ((char*)todel)` (src/libtexture/texture_pvt.h): a sized delete of 1 byte for its 184-byte object, which
  # ASan reports as new-delete-type-mismatch inside TextureSystem::destroy (a 5-line create(false) / destroy program
  # gives the same report; see docs/robustness.md). ASan cannot suppress that check per library, so only the one test
  # that destroys a private TextureSystem (OIIO's reference system) runs without it; every other test keeps it.
  set(_private_texture_system_tests Texture.MatchesOiioTextureCall)
  gtest_discover_tests(stbvh_tests DISCOVERY_TIMEOUT 60 TEST_FILTER -${_private_texture_system_tests})
  gtest_discover_tests(stbvh_tests DISCOVERY_TIMEOUT 60 TEST_FILTER ${_private_texture_system_tests}
                       PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:new_delete_type_mismatch=0")
else()
  gtest_discover_tests(stbvh_tests DISCOVERY_TIMEOUT 60)
endif()
