add_executable(bench_fitting ${CMAKE_CURRENT_LIST_DIR}/bench_fitting.cc)
target_link_libraries(bench_fitting PRIVATE disc_fitting)
# Tracks for timing discfit --per-track (issue 9): make_bench_tracks OUTDIR [N] [--3d].
add_executable(make_bench_tracks ${CMAKE_CURRENT_LIST_DIR}/make_bench_tracks.cc)
target_link_libraries(make_bench_tracks PRIVATE disc_fitting disc_app_common)
# The test bed of issue 10 under every flag set: times, intervals, reliable flags, coverage.
# bench_fit_testbed [replicas=20] [real_track.csv]
add_executable(bench_fit_testbed ${CMAKE_CURRENT_LIST_DIR}/bench_fit_testbed.cc)
target_link_libraries(bench_fit_testbed PRIVATE disc_fitting disc_app_common)
