// disctrack: track seeds in high-speed video (issue 5). Parses options and calls RunDisctrack.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "apps/cli/vocabulary.h"
#include "apps/disctrack.h"
#include "core/error.h"

int main(int argc, char** argv) {
  // FFmpeg prints its own parser complaints for corrupt files; our message names the file and
  // the problem, so keep FFmpeg quiet unless the user asks (OPENCV_FFMPEG_LOGLEVEL set).
  setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);
  disc::DisctrackOptions o;
  CLI::App app{
      "disctrack: find every seed in a high-speed video, write one track CSV per seed "
      "(OUT/track_NNN.csv),\n"
      "a QA picture (OUT/qa.png), OUT/summary.csv and a summary with launch speed and angle, k_D "
      "and k_M (thesis 3.1).\n"
      "Several videos (or a folder of videos): one folder per video, OUT/NAME/track_NNN.csv, and "
      "one OUT/summary.csv.\n"
      "Without --scale or --calib-points (or --calibration FILE) the tracks are in pixels only.\n"
      "Example: disctrack flight.mkv --fps 2000 --scale 6e-4 --origin 40 600 -o tracks --mass "
      "1.7e-6 --radius 0.00125 --thickness 0.00046 --spin-hz 1000 --json\n"
      "Batch (one camera setup): disctrack videos/ --calibration camera.toml -o tracks"};
  disc::cli::AddVersionFlag(app);
  std::string config;
  disc::cli::AddConfigOption(&app, &config);
  app.add_option("input", o.inputs,
                 "Video (AVI, MOV, MP4, MKV, .cine), image folder, or pattern like f_%05d.png; "
                 "several, or a folder of videos, for a batch")
      ->required();
  std::string calibration;
  app.add_option("--calibration", calibration,
                 "TOML file of a camera setup with keys scale, calib-points, calib-distance, "
                 "origin, rotation-deg, fps (as the options; the command line wins)");
  disc::cli::AddOutOption(&app, &o.out_dir, "Output folder for track_NNN.csv and qa.png");
  app.add_option("--fps", o.fps,
                 "Camera frame rate (frames/s); default: the container's, with a warning");
  auto* scale = app.add_option("--scale", o.scale_m_per_px, "Calibration: metres per pixel");
  auto* pts =
      app.add_option("--calib-points", o.calib_points_px,
                     "Calibration: two image points X1 Y1 X2 Y2 (px) a known distance apart")
          ->expected(4);
  auto* dist =
      app.add_option("--calib-distance", o.calib_distance_m, "Distance between --calib-points (m)");
  scale->excludes(pts)->excludes(dist);
  pts->needs(dist);
  dist->needs(pts);
  app.add_option("--origin", o.origin_px, "Pixel X Y of the lab origin (default: first detection)")
      ->expected(2);
  app.add_option("--rotation-deg", o.rotation_deg,
                 "Direction of lab +x in the image, counter-clockwise from image right (deg)")
      ->capture_default_str();
  app.add_option("--first-frame", o.first_frame, "First frame analysed (0-based)")
      ->capture_default_str();
  app.add_option("--last-frame", o.last_frame, "Last frame analysed, inclusive (-1: to the end)")
      ->capture_default_str();
  app.add_option("--roi", o.roi_px, "Region of interest X Y W H (px)")->expected(4);
  app.add_option("--polarity", o.polarity,
                 "Seeds brighter or darker than the background: bright, dark, auto")
      ->capture_default_str();
  app.add_option("--threshold", o.threshold,
                 "Detection threshold in grey levels (0: --threshold-sigma x noise)")
      ->capture_default_str();
  app.add_option("--threshold-sigma", o.threshold_sigma,
                 "Automatic threshold in noise standard deviations")
      ->capture_default_str();
  app.add_option("--min-area", o.min_area_px, "Smallest blob (px above threshold)")
      ->capture_default_str();
  app.add_option("--max-area", o.max_area_px, "Largest blob (px)")->capture_default_str();
  app.add_option("--background-frames", o.background_frames, "Frames in the median background")
      ->capture_default_str();
  app.add_option("--background-span", o.background_span,
                 "Sample the background from the first N frames of the range only (0: all; saves a "
                 "decoding pass over long compressed videos)")
      ->capture_default_str();
  app.add_option("--acquire-every", o.acquire_every,
                 "Full-frame search for new seeds every N frames")
      ->capture_default_str();
  app.add_option("--acquire-stride", o.acquire_stride,
                 "Grid step of that search (px; seeds must span it)")
      ->capture_default_str();
  bool no_fast_raw = false;
  app.add_flag(
      "--no-fast-raw", no_fast_raw,
      "Decode uncompressed grey video through FFmpeg's BGR conversion instead of reading packets");
  bool no_bursts = false;
  app.add_flag("--no-bursts", no_bursts,
               "Do not follow seeds that emerge from one blob back to their launch (each track "
               "then starts where its blob separates)");
  app.add_option("--gate", o.gate_px, "Gate radius around the predicted position (px)")
      ->capture_default_str();
  app.add_option("--max-step", o.max_step_px, "Largest move per frame of a new track (px)")
      ->capture_default_str();
  app.add_option("--max-gap", o.max_gap, "Missed frames bridged within a track")
      ->capture_default_str();
  app.add_option("--min-length", o.min_length, "Shorter tracks are dropped (points)")
      ->capture_default_str();
  int fit_window = 0;  // accepted for old scripts; the ballistic estimate has no window any more
  app.add_option("--fit-window", fit_window,
                 "Ignored (k_D and k_M now come from a whole-track fit); kept for old scripts");
  disc::cli::AddQuantity(&app, "g", &o.g_m_s2, "; removed from the acceleration");
  disc::cli::AddQuantity(&app, "rho", &o.rho_kg_m3, "; for C_D, C_M");
  disc::cli::AddQuantity(&app, "mass", &o.mass_kg,
                         "; with --radius and --thickness gives C_D, C_M (0: not known)");
  disc::cli::AddQuantity(&app, "radius", &o.radius_m, "; C uses the edge-on area 2 r d");
  disc::cli::AddQuantity(&app, "thickness", &o.thickness_m);
  disc::cli::AddQuantity(&app, "spin-hz", &o.spin_hz,
                         "; written into every track file for discfit (not given: not written)");
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress line on stderr");
  app.add_flag("--json", o.json, "Print one JSON object instead of the text summary");
  app.add_option("--qa-video", o.qa_video,
                 "Also write an annotated video (FFV1 .mkv/.avi) of every frame");
  bool no_qa = false;
  app.add_flag("--no-qa", no_qa, "Do not write OUT/qa.png");

  return disc::cli::GuardedMain("disctrack", app, argc, argv, [&]() -> int {
    if (!calibration.empty()) {
      disc::cli::ApplyConfigFile(
          &app, calibration, "--calibration",
          {"scale", "calib-points", "calib-distance", "origin", "rotation-deg", "fps"});
    }
    if (!config.empty()) disc::cli::ApplyConfigFile(&app, config);
    // 0 is "not given" inside; given as 0 it is a bad value, not a request for pixels.
    if (scale->count() > 0 && o.scale_m_per_px == 0) {
      throw disc::InvalidArgument("--scale = 0: must be a finite number of metres per pixel > 0");
    }
    o.progress = quiet ? 0 : (isatty(STDERR_FILENO) ? 2 : 1);
    o.qa = !no_qa;
    o.raw_fast_path = !no_fast_raw;
    o.bursts = !no_bursts;
    o.command_line = disc::cli::JoinArgs(argc, argv);
    if (fit_window != 0) {
      std::cerr << "disctrack: warning: --fit-window is ignored: k_D and k_M come from a "
                   "whole-track fit (ballistic/ballistic.h)\n";
    }
    const disc::DisctrackResult r = disc::RunDisctrack(o, std::cout, std::cerr);
    if (r.failed > 0) {
      std::cerr << "disctrack: error: " << r.failed << " of " << r.videos
                << " videos failed (rows marked failed in " << r.summary_csv << ")\n";
      return 1;
    }
    return 0;
  });
}
