add_executable(fitting_tests
  ballistic_test.cc
  fit_test.cc
  fit_stages_test.cc
  discfit_test.cc
  sample_tracks_test.cc
  landing_test.cc
  per_track_test.cc
  weights_test.cc
  testbed_test.cc
)
target_link_libraries(fitting_tests PRIVATE disc_fitting disc_fit_app disc_sim_app disc_app_common
                      GTest::gtest_main)
add_dependencies(fitting_tests discfit make_sample_tracks)
target_compile_definitions(fitting_tests PRIVATE
  DISC_SHARED_DATA_DIR="${DISC_SHARED_DATA_DIR}"
  DISC_SAMPLE_TRACKS_DIR="${PROJECT_SOURCE_DIR}/sample_tracks"
  DISCFIT_EXE="$<TARGET_FILE:discfit>"
  MAKE_SAMPLE_TRACKS_EXE="$<TARGET_FILE:make_sample_tracks>")
# Label fast (ctest -L fast): the unit-sized suites; the fits over many tracks and the CLI runs
# are slow, and so is the test bed of issue 10 (testbed_test.cc: some 100 fits).
set(_fast "Ballistic.*:FitStages.*:FitWeights.*:Landing.*:Fit.RecoversPlanar*:Fit.EIsNot*:Fit.CmNot*:Fit.Unconverged*:Fit.BadOptions*:TestbedGenerator.*:TestbedCoverage.Binomial*")
gtest_discover_tests(fitting_tests TEST_PREFIX "fitting." DISCOVERY_TIMEOUT 60 TEST_FILTER "${_fast}"
                     PROPERTIES TIMEOUT 300 LABELS fast)
# The test bed's replicas and flag sets (hundreds of fits) also get the label testbed, which the
# sanitizer run of CI leaves out: under ASan they take an hour, and the same fitting code runs
# there in every other fitting test.
set(_testbed "Testbed/*:TestbedCoverage.*Near95Percent:TestbedRealTrack.*")
gtest_discover_tests(fitting_tests TEST_PREFIX "fitting." DISCOVERY_TIMEOUT 60
                     TEST_FILTER "-${_fast}:${_testbed}" PROPERTIES TIMEOUT 300 LABELS slow)
gtest_discover_tests(fitting_tests TEST_PREFIX "fitting." DISCOVERY_TIMEOUT 60
                     TEST_FILTER "${_testbed}" PROPERTIES TIMEOUT 900 LABELS "slow;testbed")
