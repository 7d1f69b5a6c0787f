find_package(GTest REQUIRED)
add_executable(dewing_tests
  test_materials.cpp
  test_fe_hex8.cpp
  test_fe_structural_model.cpp
)
target_link_libraries(dewing_tests PRIVATE dewing dewing_warnings GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(dewing_tests DISCOVERY_TIMEOUT 60)
