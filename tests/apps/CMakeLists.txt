add_executable(apps_tests
  track_csv_test.cc
  coefficients_json_test.cc
  discsim_test.cc
  discsim_cli_test.cc
  plot_test.cc
  figure_style_test.cc
  cli_vocabulary_test.cc
  help_examples_test.cc
)
target_link_libraries(apps_tests PRIVATE disc_sim_app disc_app_common GTest::gtest_main)
target_compile_definitions(apps_tests PRIVATE DISCSIM_EXE="$<TARGET_FILE:discsim>"
                                             DISC_SHARED_DATA_DIR="${DISC_SHARED_DATA_DIR}")
target_compile_definitions(apps_tests PRIVATE DISC_APPS_DIR="${PROJECT_SOURCE_DIR}/apps")
add_dependencies(apps_tests discsim)
# The CLI tests run every tool that is built.
if(TARGET disctrack)
  target_compile_definitions(apps_tests PRIVATE DISCTRACK_EXE="$<TARGET_FILE:disctrack>")
  add_dependencies(apps_tests disctrack)
endif()
if(TARGET discfit)
  target_compile_definitions(apps_tests PRIVATE DISCFIT_EXE="$<TARGET_FILE:discfit>")
  add_dependencies(apps_tests discfit)
endif()
if(TARGET disc_render_app)
  target_compile_definitions(apps_tests PRIVATE DISCSIM_HAS_RENDER=1)
endif()
set(_fast "TrackCsv.*:CoefficientJson.*:ParseGrid.*:BuildSpec.*:RunFly.*:RunSweep.*")
gtest_discover_tests(apps_tests TEST_PREFIX "apps." DISCOVERY_TIMEOUT 60 TEST_FILTER "${_fast}"
                     PROPERTIES LABELS fast)
# Label heavy (left out of CI's sanitizer run, see tests/fitting/CMakeLists.txt): every --help
# example run as printed, and the sweep maps (gnuplot over whole sweeps).
set(_heavy "HelpExamples.*:Figures.SweepMaps*:FigureStyle.SweepMaps*")
gtest_discover_tests(apps_tests TEST_PREFIX "apps." DISCOVERY_TIMEOUT 60
                     TEST_FILTER "-${_fast}:${_heavy}" PROPERTIES LABELS slow)
gtest_discover_tests(apps_tests TEST_PREFIX "apps." DISCOVERY_TIMEOUT 60 TEST_FILTER "${_heavy}"
                     PROPERTIES LABELS heavy)

# The README's main job end to end; needs every tool.
if(TARGET disctrack AND TARGET discfit)
  add_executable(demo_tests demo_test.cc)
  target_link_libraries(demo_tests PRIVATE disc_app_common GTest::gtest_main)
  target_compile_definitions(demo_tests PRIVATE
    DEMO_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/run_demo.sh"
    DEMO_BATCH_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/run_demo_batch.sh"
    DEMO_BIN_DIR="$<TARGET_FILE_DIR:discsim>")
  add_dependencies(demo_tests discsim disctrack discfit demo_report)
  # The whole demo, single and batch: heavy (left out of CI's sanitizer run).
  gtest_discover_tests(demo_tests TEST_PREFIX "demo." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600 LABELS heavy)
endif()
