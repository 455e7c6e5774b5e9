add_executable(apps_tests
  track_csv_test.cc
  coefficients_json_test.cc
  discsim_test.cc
  discsim_cli_test.cc
  plot_test.cc
)
target_link_libraries(apps_tests PRIVATE disc_sim_app disc_app_common GTest::gtest_main)
target_compile_definitions(apps_tests PRIVATE DISCSIM_EXE="$<TARGET_FILE:discsim>")
add_dependencies(apps_tests discsim)
gtest_discover_tests(apps_tests TEST_PREFIX "apps." DISCOVERY_TIMEOUT 60)
