// disctrack: seeds in high-speed video -> one track CSV per seed, a summary (text or JSON) with
// launch state and ballistic coefficients, OUT/summary.csv (one row per track) and a QA picture.
// RunDisctrack is the testable body: it maps the options to TrackingOptions, calls TrackVideo
// (tracking/track_video.h) per video and writes the files; disctrack_main.cc only parses options.
//
// One video: its files go directly into out_dir (OUT/track_NNN.csv, OUT/qa.png). A batch (several
// inputs, or a folder holding video files): OUT/<video name>/track_NNN.csv and qa.png per video.
// Either way OUT/summary.csv holds one row per track of every video (SummaryCsvColumns()).
#pragma once

#include <cmath>
#include <iosfwd>
#include <string>
#include <vector>

namespace disc {

struct DisctrackOptions {
  std::string input;  // video file, image folder or printf pattern
  // Several inputs (a batch); a folder among them that holds video files stands for those videos
  // (sorted by name). Empty: `input` alone. One input that is not a folder of videos: one video.
  std::vector<std::string> inputs;
  std::string out_dir = "tracks";
  double fps = 0;  // camera rate; 0: the container's (a warning says so)
  // Calibration: scale, or two image points (x1 y1 x2 y2) and the distance between them. Neither:
  // tracks in pixels only (x_px, y_px; no x_m, y_m, no launch speed, no k_D, k_M), said plainly.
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
  int acquire_every = 8;      // full-frame acquisition search every N frames (plus look-back)
  int acquire_stride = 2;     // grid step of that search (px); seeds must span this many pixels
  bool raw_fast_path = true;  // uncompressed grey video: read packets, skip FFmpeg's BGR conversion
  // Linking.
  double gate_px = 4, max_step_px = 40;
  int max_gap = 8, min_length = 8;
  // Seeds born together: tracks that emerge from one blob are followed back to their launch
  // (tracking/burst.h); the burst's origin is reported.
  bool bursts = true;
  // Coefficients.
  double g_m_s2 = 9.81, rho_kg_m3 = 1.225;
  double mass_kg = 0, radius_m = 0, thickness_m = 0;  // all three > 0: C_D and C_M too
  double spin_hz = std::nan("");  // NaN: not given. Given: every track's `# spin_hz:` metadata
  // Progress on `err`: 0 none; 1 a line every few seconds; 2 one line rewritten (a terminal).
  int progress = 0;
  bool json = false;
  bool qa = true;  // write OUT_DIR/qa.png
  std::string
      qa_video;  // optional annotated video (.mkv or .avi, FFV1): every frame with the tracks
  std::string command_line;
  void Validate() const;  // throws TrackingOptionError naming the option
};

struct DisctrackResult {
  int videos = 1, failed = 0;  // failed: videos of a batch that gave an error (see summary.csv)
  bool batch = false;
  int tracks = 0;   // over all videos
  long frames = 0;  // frames analysed, over all videos
  double fps = 0;
  std::string fps_source;    // "--fps" or "container"
  double background_s = 0;   // wall time of the background scan
  double tracking_s = 0;     // wall time of decode + detection + linking
  double detect_link_s = 0;  // part of tracking_s spent in detection and linking
  std::vector<std::string> files;
  std::vector<std::string> warnings;  // also in the summary text, JSON and summary.csv
  std::string summary_csv;            // its path
  std::string summary_json;           // the --json object
};

// The columns of summary.csv, in order.
const std::vector<std::string>& SummaryCsvColumns();

// Runs the whole pipeline. Prints the summary (or JSON with options.json) on `out`, warnings and
// progress on `err`. One video: nothing is written unless everything succeeded; throws
// VideoError, TrackingOptionError (core/error.h) and disc::InputError (writing outputs). A batch:
// options and inputs are checked before anything is written (throws as above); then a video that
// fails is reported on `err` and as a `failed` row of summary.csv, the others go on, and
// result.failed counts it (the CLI exits 1).
DisctrackResult RunDisctrack(const DisctrackOptions& options, std::ostream& out, std::ostream& err);

}  // namespace disc
