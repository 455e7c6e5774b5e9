add_executable(tracking_tests
  background_test.cc
  burst_test.cc
  calibration_test.cc
  camera_formats_test.cc
  render_test.cc
  render_cli_test.cc
  disctrack_test.cc
  bad_input_test.cc
  synthetic_camera_test.cc
  centroid_test.cc
  track_video_test.cc
)
target_link_libraries(tracking_tests PRIVATE
  disc_track_app disc_render_app disc_tracking disc_model GTest::gtest_main)
target_compile_definitions(tracking_tests PRIVATE DISCTRACK_EXE="$<TARGET_FILE:disctrack>")
add_dependencies(tracking_tests disctrack)
set(_fast "Background.*:Centroid.*:Calibration.*:Render.*:SyntheticCamera.*:TrackVideo.*:Cine.*")
gtest_discover_tests(tracking_tests TEST_PREFIX "tracking." DISCOVERY_TIMEOUT 30 TEST_FILTER "${_fast}"
                     PROPERTIES LABELS fast)
# Label heavy (left out of CI's sanitizer run, see tests/fitting/CMakeLists.txt): five whole
# flights rendered, tracked and fitted.
set(_heavy "Disctrack.ConstantK*")
gtest_discover_tests(tracking_tests TEST_PREFIX "tracking." DISCOVERY_TIMEOUT 30
                     TEST_FILTER "-${_fast}:${_heavy}" PROPERTIES LABELS slow)
gtest_discover_tests(tracking_tests TEST_PREFIX "tracking." DISCOVERY_TIMEOUT 30
                     TEST_FILTER "${_heavy}" PROPERTIES LABELS heavy)
