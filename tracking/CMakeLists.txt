# tracking: video -> detections -> tracks. Depends on core, ballistic and OpenCV (STYLE.md: knows nothing of the model).
add_library(disc_tracking
  background.cc
  calibration.cc
  detector.cc
  frame_source.cc
  linker.cc
  synthetic_camera.cc
  track_video.cc
)
target_include_directories(disc_tracking PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(disc_tracking PUBLIC disc_core disc_ballistic opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
                      Threads::Threads)
