add_executable(ballistic_tests
  ballistic_test.cc
  point_mass_jacobian_test.cc
)
target_link_libraries(ballistic_tests PRIVATE disc_ballistic GTest::gtest_main)
gtest_discover_tests(ballistic_tests TEST_PREFIX "ballistic." DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS fast)
