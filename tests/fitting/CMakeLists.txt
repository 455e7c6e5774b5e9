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
# Label heavy: the statistical tests (hundreds of fits each) and the long flights, 3 to 25 s
# each in release; label testbed: the test bed's replicas and flag sets. The sanitizer run of
# CI leaves both out (ASan/UBSan make these fits 11-15 times slower: 300 s and more each, past
# CI's budget); the same fitting code runs there in every other fitting test.
# (One label per test: gtest_discover_tests flattens a list of labels to its first.)
set(_heavy "Fit.NinetyFivePercent*:Fit.FarOrientation*:Fit.JointFitOfTen*:DiscfitTest.LongTrack*")
set(_testbed "Testbed/*:TestbedCoverage.*Near95Percent:TestbedRealTrack.*")
gtest_discover_tests(fitting_tests TEST_PREFIX "fitting." DISCOVERY_TIMEOUT 60
                     TEST_FILTER "-${_fast}:${_heavy}:${_testbed}" PROPERTIES TIMEOUT 300 LABELS slow)
gtest_discover_tests(fitting_tests TEST_PREFIX "fitting." DISCOVERY_TIMEOUT 60
                     TEST_FILTER "${_heavy}" PROPERTIES TIMEOUT 300 LABELS heavy)
gtest_discover_tests(fitting_tests TEST_PREFIX "fitting." DISCOVERY_TIMEOUT 60
                     TEST_FILTER "${_testbed}" PROPERTIES TIMEOUT 900 LABELS testbed)
