find_package(GTest REQUIRED)
add_executable(sdstylize_core_tests
  test_embedding.cpp
  test_energy_solve.cpp
  test_folds.cpp
  test_geometry.cpp
  test_skeleton.cpp
  test_weights_and_terms.cpp
  test_stylizer.cpp)
target_link_libraries(sdstylize_core_tests PRIVATE sdstylize_core GTest::gtest GTest::gtest_main)
target_compile_options(sdstylize_core_tests PRIVATE ${SDSTYLIZE_WARNINGS})
include(GoogleTest)
gtest_discover_tests(sdstylize_core_tests)
