# One GoogleTest binary from every tests/native/*.cpp; Embree 3 is linked here as the outside oracle only.
find_package(GTest REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
file(GLOB STBVH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(stbvh_tests ${STBVH_TEST_SOURCES})
target_include_directories(stbvh_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stbvh_tests PRIVATE stbvh_core embree GTest::gtest GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(stbvh_tests DISCOVERY_TIMEOUT 60)
