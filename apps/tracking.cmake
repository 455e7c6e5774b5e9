# Issue 5: disctrack (tracking/ on video) and discsim render (the synthetic camera).
# Included by apps/CMakeLists.txt.

# discsim render: RunRender (render.cc: trajectory CSVs in, video and truth out, around
# tracking/synthetic_camera.h) and the CLI11 subcommand (render_cli.cc). The lead links
# discsim against this and calls disc::AddRenderCommand(app).
add_library(disc_render_app render.cc render_cli.cc)
target_link_libraries(disc_render_app
  PUBLIC disc_app_common disc_tracking opencv_core opencv_imgcodecs opencv_videoio CLI11::CLI11)

# disctrack: RunDisctrack (disctrack.cc) + a thin main.
add_library(disc_track_app disctrack.cc)
target_link_libraries(disc_track_app
  PUBLIC disc_tracking disc_app_common nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs)
add_executable(disctrack disctrack_main.cc)
target_link_libraries(disctrack PRIVATE disc_track_app CLI11::CLI11)
