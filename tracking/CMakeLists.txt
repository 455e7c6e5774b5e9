# tracking: video -> detections -> tracks. Depends on core, ballistic and OpenCV (STYLE.md: knows nothing of the model).
add_library(disc_tracking
  background.cc
  burst.cc
  calibration.cc
  centroid.cc
  cine_source.cc
  detector.cc
  ffmpeg_source.cc
  frame_source.cc
  linker.cc
  synthetic_camera.cc
  track_video.cc
)
target_include_directories(disc_tracking PUBLIC ${PROJECT_SOURCE_DIR})
# Square roots inline, without a call for errno (never read here): the centroid's model
# evaluation takes two per pixel and the detector's moments a few per blob. Without trapping
# math (no floating-point trap is enabled anywhere; the values are the same) the centroid's
# per-pixel selects compile branch-free, so its pixel loops vectorise.
set_source_files_properties(detector.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)
set_source_files_properties(centroid.cc PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
target_link_libraries(disc_tracking PUBLIC disc_core disc_ballistic opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
                      Threads::Threads)
# libavformat/libavcodec for grey video of more than 8 bits (ffmpeg_source.cc); private: no
# FFmpeg type in a public header, and only tracking links it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil)
target_link_libraries(disc_tracking PRIVATE PkgConfig::LIBAV)
