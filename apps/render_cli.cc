#include "apps/render_cli.h"

#include <CLI/CLI.hpp>
#include <iostream>
#include <memory>

#include "apps/cli/vocabulary.h"
#include "apps/render.h"

namespace disc {

CLI::App* AddRenderCommand(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* sub = app.add_subcommand(
      "render",
      "Render trajectory CSVs as a high-speed camera would film them (orthographic view along -z,\n"
      "image x = lab x, image y down = lab -y), with a ground-truth CSV beside the output.\n"
      "Example: discsim render seed.csv -o flight.mkv --frame-width 1024 --frame-height 640 "
      "--scale 6e-4 --origin 40 600 --fps 2000 --exposure 5e-5");
  sub->add_option(
         "trajectories", o->trajectories,
         "Trajectory CSVs (t_s,x_m,y_m; optional vx_m_s,vy_m_s and nx,ny,nz), one per seed")
      ->required();
  cli::AddOutOption(sub, &o->output,
                    "Video .mkv/.avi (FFmpeg) or image pattern such as frames/f_%05d.png (or .tif)")
      ->required();
  sub->add_option("--truth", o->truth,
                  "Ground-truth CSV (default OUT_STEM.truth.csv; sequences DIR/truth.csv)");
  sub->add_option("--codec", o->codec, "Video codec: ffv1 (lossless) or raw (uncompressed)")
      ->capture_default_str();
  sub->add_option("--frame-width,--width", o->width, "Frame width (px)")->capture_default_str();
  sub->add_option("--frame-height", o->height, "Frame height (px)")->capture_default_str();
  // --height is the launch height (m) in fly and sweep; the frame's is --frame-height.
  sub->add_option_function<std::string>(
         "--height",
         [](const std::string&) {
           throw CLI::ValidationError("--height",
                                      "the frame height is --frame-height (px); --height is the "
                                      "launch height (m) of fly and sweep");
         })
      ->group("");
  sub->add_option("--scale", o->scale_m_per_px, "Pixel scale (m/px)")->capture_default_str();
  sub->add_option("--origin", o->origin_px,
                  "Pixel x y of the lab origin (default 32, frame height - 32)")
      ->expected(2);
  sub->add_option("--fps", o->fps, "Camera frame rate (frames/s)")->capture_default_str();
  sub->add_option(
      "--container-fps", o->container_fps,
      "Frame rate stored in the video container (default: --fps); a wrong rate on purpose");
  sub->add_option("--t0", o->t0_s, "Time of frame 0 (s)")->capture_default_str();
  sub->add_option("--frames", o->frames, "Number of frames (0: until the last trajectory ends)")
      ->capture_default_str();
  sub->add_option("--exposure", o->exposure_s,
                  "Exposure time (s) centred on each frame time; 0: no blur")
      ->capture_default_str();
  sub->add_option("--blur-samples", o->blur_samples, "Sub-frame positions per exposure")
      ->capture_default_str();
  sub->add_option("--supersample", o->supersample, "Samples per pixel side on the disc edge")
      ->capture_default_str();
  sub->add_option("--radius", o->radius_m,
                  "Disc radius (m; 0: trajectory metadata radius_m, else 1.25 mm)")
      ->capture_default_str();
  sub->add_option("--thickness", o->thickness_m,
                  "Disc thickness (m; <0: metadata thickness_m, else 0.46 mm)")
      ->capture_default_str();
  sub->add_option("--background", o->background, "Background level (fraction of full scale)")
      ->capture_default_str();
  sub->add_option("--gradient", o->gradient,
                  "Background gradient gx gy (fraction of full scale per px)")
      ->expected(2);
  sub->add_option("--texture", o->texture, "Amplitude of a smooth background texture (fraction)")
      ->capture_default_str();
  sub->add_option("--level", o->disc_level,
                  "Disc grey level (fraction; below --background: dark seed)")
      ->capture_default_str();
  sub->add_option("--noise", o->noise_sigma, "Gaussian noise sigma (fraction of full scale)")
      ->capture_default_str();
  sub->add_option("--bits", o->bit_depth, "Bit depth 8 or 16 (16: image sequences only)")
      ->capture_default_str();
  sub->add_option("--seed", o->noise_seed, "Noise random seed")->capture_default_str();
  sub->add_option("--drop-frames", o->drop_frames,
                  "Frames in which no seed is drawn (missed frames)")
      ->delimiter(',');
  sub->callback([o]() {
    const RenderSummary s = RunRender(*o);
    std::cout << "discsim render: " << s.frames << " frames, " << s.seeds << " seed(s) -> "
              << s.output << " (container " << s.container_fps << " frames/s";
    const std::string& out = s.output;
    if (s.container_fps > 1000 && out.size() > 4 && out.compare(out.size() - 4, 4, ".mkv") == 0) {
      std::cout
          << "; Matroska keeps millisecond timestamps, so readers report 1000: track with --fps";
    }
    std::cout << "); truth " << s.truth << "\n";
  });
  return sub;
}

}  // namespace disc
