add_executable(apps_tests
  track_csv_test.cc
  coefficients_json_test.cc
  discsim_test.cc
  discsim_cli_test.cc
  plot_test.cc
)
target_link_libraries(apps_tests PRIVATE disc_sim_app disc_app_common GTest::gtest_main)
target_compile_definitions(apps_tests PRIVATE DISCSIM_EXE="$<TARGET_FILE:discsim>"
                                             DISC_SHARED_DATA_DIR="${DISC_SHARED_DATA_DIR}")
add_dependencies(apps_tests discsim)
gtest_discover_tests(apps_tests TEST_PREFIX "apps." DISCOVERY_TIMEOUT 60)

# The README's main job end to end; needs every tool.
if(TARGET disctrack AND TARGET discfit)
  add_executable(demo_tests demo_test.cc)
  target_link_libraries(demo_tests PRIVATE disc_app_common GTest::gtest_main)
  target_compile_definitions(demo_tests PRIVATE
    DEMO_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/run_demo.sh"
    DEMO_BIN_DIR="$<TARGET_FILE_DIR:discsim>")
  add_dependencies(demo_tests discsim disctrack discfit demo_report)
  gtest_discover_tests(demo_tests TEST_PREFIX "demo." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600)
endif()
