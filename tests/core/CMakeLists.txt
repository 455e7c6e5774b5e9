add_executable(core_tests
  format_test.cc
  parallel_test.cc
  robust_test.cc
  stats_test.cc
)
target_link_libraries(core_tests PRIVATE disc_core GTest::gtest_main)
gtest_discover_tests(core_tests TEST_PREFIX "core." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS fast)
