# Issue 5 benchmark: decode vs decode + detection + linking on a 1024x512 8-bit noisy video.
add_executable(bench_tracking bench_tracking.cc)
target_link_libraries(bench_tracking PRIVATE disc_render_app disc_tracking opencv_videoio opencv_imgcodecs)
