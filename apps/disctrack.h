// disctrack: seeds in high-speed video -> one track CSV per seed, a summary (text or JSON) with
// launch state and ballistic coefficients, and a QA picture. RunDisctrack is the testable body: it
// maps the options to TrackingOptions, calls TrackVideo (tracking/track_video.h) and writes the
// files; disctrack_main.cc only parses options.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace disc {

struct DisctrackOptions {
  std::string input;  // video file, image folder or printf pattern
  std::string out_dir = "tracks";
  double fps = 0;  // camera rate; 0: the container's (a warning says so)
  // Calibration: scale, or two image points (x1 y1 x2 y2) and the distance between them.
  double scale_m_per_px = 0;
  std::vector<double> calib_points_px;
  double calib_distance_m = 0;
  std::vector<double> origin_px;  // x y; empty: the first detection of the first track
  double rotation_deg = 0;        // direction of lab +x in the image, counter-clockwise, y up
  long first_frame = 0, last_frame = -1;  // inclusive; -1: to the end
  std::vector<int> roi_px;                // x y w h; empty: the whole frame
  std::string polarity = "auto";          // bright, dark or auto
  double threshold = 0;                   // grey levels; 0: threshold_sigma x noise
  double threshold_sigma = 5;
  int min_area_px = 4, max_area_px = 100000;
  int background_frames = 25;
  long background_span = 0;   // > 0: take the background from the first N frames of the range only
  int acquire_every = 1;      // full-frame acquisition search every N frames
  int acquire_stride = 2;     // grid step of that search (px); seeds must span this many pixels
  bool raw_fast_path = true;  // uncompressed grey video: read packets, skip FFmpeg's BGR conversion
  // Linking.
  double gate_px = 4, max_step_px = 40;
  int max_gap = 8, min_length = 8;
  // Coefficients.
  double g_m_s2 = 9.81, rho_kg_m3 = 1.225;
  double mass_kg = 0, radius_m = 0, thickness_m = 0;  // all three > 0: C_D and C_M too
  bool json = false;
  bool qa = true;  // write OUT_DIR/qa.png
  std::string
      qa_video;  // optional annotated video (.mkv or .avi, FFV1): every frame with the tracks
  std::string command_line;
  void Validate() const;  // throws TrackingOptionError naming the option
};

struct DisctrackResult {
  int tracks = 0;
  long frames = 0;  // frames analysed
  double fps = 0;
  std::string fps_source;    // "--fps" or "container"
  double background_s = 0;   // wall time of the background scan
  double tracking_s = 0;     // wall time of decode + detection + linking
  double detect_link_s = 0;  // part of tracking_s spent in detection and linking
  std::vector<std::string> files;
  std::string summary_json;  // the --json object
};

// Runs the whole pipeline. Prints the summary (or JSON with options.json) on `out`, warnings on
// `err`. Nothing is written unless everything succeeded. Throws VideoError, TrackingOptionError
// (core/error.h) and disc::InputError (writing outputs).
DisctrackResult RunDisctrack(const DisctrackOptions& options, std::ostream& out, std::ostream& err);

}  // namespace disc
