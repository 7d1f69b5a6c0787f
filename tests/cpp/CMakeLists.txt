find_package(GTest REQUIRED)
# One test file per concept: test_<module>_*.cpp.
file(GLOB DEWING_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(dewing_tests ${DEWING_TESTS})
target_link_libraries(dewing_tests PRIVATE dewing dewing_warnings GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(dewing_tests DISCOVERY_TIMEOUT 60)
