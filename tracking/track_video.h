// The tracking library's entry point: a video in, calibrated tracks out. Background and noise,
// threshold and polarity, one pass of detection and linking over the frame range, calibration
// to metres and the kinematics of every track. The library never prints: warnings come back as
// strings in the result.
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ballistic/ballistic.h"
#include "tracking/background.h"
#include "tracking/burst.h"
#include "tracking/calibration.h"
#include "tracking/detector.h"
#include "tracking/frame_source.h"
#include "tracking/linker.h"

namespace disc {

struct TrackingOptions {
  double fps = 0;  // camera rate (frames/s); 0: the container's (a warning says so)
  // Calibration: scale_m_per_px, or two image points (x1 y1 x2 y2) and the distance between them.
  // Neither: the video is tracked in pixels only (TrackingResult.calibrated = false).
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
  long background_span = 0;  // > 0: take the background from the first N frames of the range only
  // Full-frame acquisition search for new seeds every N frames; a seed it finds is followed back
  // through the frames since the previous search (kept in memory), so its track still starts at
  // its first frame. The last frame of the range is always searched. A seed visible for fewer
  // than N frames in a row may be missed: keep N <= min_length.
  int acquire_every = 8;
  int acquire_stride = 2;           // grid step of that search (px); seeds must span this many rows
  bool scalar_acquisition = false;  // the pre-issue-12 scan kernel (benchmark reference only)
  // Frames decoded ahead on a second thread, an image sequence on one thread per core
  // (frame_source.h FrameReadAhead), queue depth; 0: the source is read on the calling thread
  // (always for raw packets, which cost less to read than the hand-over between threads).
  int read_ahead = 4;
  // Linking.
  double gate_px = 4, max_step_px = 40;
  int max_gap = 8, min_length = 8;
  // Ballistic estimate (ballistic/ballistic.h).
  double g_m_s2 = 9.81;
  // Seeds born together (tracking/burst.h): follow tracks that emerge from one blob back to
  // their first frame.
  bool bursts = true;

  bool Calibrated() const { return scale_m_per_px != 0 || !calib_points_px.empty(); }
  // Throws TrackingOptionError naming the field, value and rule
  // ("TrackingOptions.gate_px = 0: must be > 0 pixels"), or the calibration's own message.
  void Validate() const;
};

enum class FpsSource { kOptions, kContainer };

// One track: the linked pixel points and, per point, its time and lab position.
struct VideoTrack {
  int id = 0;                           // 1-based, in order of the first frame
  std::vector<PixelTrackPoint> points;  // image pixels (OpenCV coordinates)
  std::vector<double> t_s;              // frame / fps
  std::vector<double> x_m, y_m;  // lab metres (calibration of the result); empty uncalibrated
  int clean_points = 0;          // points with quality 0 (the ballistic estimate uses only these)
  // Launch state, k_D and k_M from the clean points (ballistic/ballistic.h: the same estimator
  // discfit reports); valid = false with too few clean points, the reason in its note.
  BallisticEstimate ballistic;
};

struct TrackingResult {
  std::vector<VideoTrack> tracks;  // empty when the range shows no seed (not an error here)
  std::vector<Burst> bursts;       // seeds born together (options.bursts); origin_m when calibrated
  long frames = 0;                 // frames analysed; 0 when the range holds none
  long expected_frames = 0;        // frames the container says it holds (0: unknown)
  double fps = 0;
  FpsSource fps_source = FpsSource::kOptions;
  double container_fps = 0;  // the source's stored rate (0: none)
  bool calibrated = true;    // false: no calibration given, tracks in pixels only (x_m, y_m empty,
                             // ballistic.valid = false), calibration.scale_m_per_px = 0
  Calibration calibration;   // origin: options.origin_px, else the first detection of track 1
  bool origin_from_detection = false;
  cv::Rect roi;
  Polarity polarity = Polarity::kBright;  // given, or detected with polarity "auto"
  double threshold = 0;                   // grey levels used
  double full_scale = 255;                // 255 (8 bit) or 65535 (16 bit)
  Background background;                  // image, noise, frames used (samples cleared)
  std::vector<cv::Point2d> detections;    // every detection's centroid (up to 200000), px
  double background_s = 0;                // wall time of the background scan and polarity
  double tracking_s = 0;                  // wall time of decode + detection + linking
  double detect_link_s = 0;               // part of tracking_s spent in detection and linking
  double bursts_s = 0;  // wall time of the burst handling (re-reading frames included)
  // Each warning starts with the field it concerns ("TrackingOptions.fps = 0: ...").
  std::vector<std::string> warnings;
};

// Called after each analysed frame with its index and the number of frames analysed so far.
using TrackingProgress = std::function<void(long frame, long frames_done)>;

// Runs the pipeline over `source` (rewound first; left at an unspecified position). Throws
// TrackingOptionError (options, including fps = 0 for a source without a stored rate and an ROI
// outside the frame) and VideoError (decoding, an empty background range).
TrackingResult TrackVideo(FrameSource& source, const TrackingOptions& options,
                          const TrackingProgress& progress = nullptr);

// The ballistic estimate of `track` from its clean points (t_s, x_m, y_m filled).
void EstimateTrackBallistic(const TrackingOptions& options, VideoTrack* track);

}  // namespace disc
