// Frame-to-frame linking of detections into tracks: constant-acceleration prediction from the
// recent points, gating, bridging of missed frames, crossing seeds (a blob claimed by two tracks
// is given to neither), tracks that leave the frame ended, short fragments dropped.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "tracking/detector.h"

namespace disc {

struct LinkerOptions {
  double gate_px = 4;       // gate radius around a constant-acceleration prediction (>= 3 points)
  double max_step_px = 40;  // largest displacement per frame when a track has one point
  int max_gap = 8;          // missed frames bridged; a longer gap ends the track
  int min_length = 5;       // tracks with fewer points are dropped
  int history = 8;          // points used for the prediction
  void Validate() const;    // throws TrackingOptionError
};

// One linked detection; PixelTrack is a track in image pixels (fitting/fit.h's disc::Track is
// the metre track a fit reads).
struct PixelTrackPoint {
  long frame = 0;
  Detection det;
  // Standard error of the position (px); 0: not estimated. Set for the points ResolveBursts
  // (tracking/burst.h) resolves inside a joint blob (quality kQualityMerged).
  double sigma_px = 0;
};

struct PixelTrack {
  int id = 0;  // 1-based, in order of the first frame after dropping short fragments
  std::vector<PixelTrackPoint> points;
};

class Linker {
 public:
  Linker(const LinkerOptions& options, const cv::Rect& region);

  // Search windows (one per live track) for `frame`: the prediction plus gate and blob size.
  // With `last`: also each window's track's last detection, in the same order (the detector's
  // hints, Detector::DetectFrame).
  std::vector<cv::Rect> SearchWindows(long frame, std::vector<Detection>* last = nullptr) const;
  // Links the detections of `frame` (frames must increase).
  void Update(long frame, const std::vector<Detection>& detections);
  // Adds a live track with `points` (frames increasing, the last one before the frame of the next
  // Update or equal to the frame of the last one): a seed found late, with the history a
  // look-back recovered. Throws InvalidArgument for an empty or unordered list.
  void AddTrack(std::vector<PixelTrackPoint> points);
  // Ends every track and returns those with at least min_length points, numbered from 1.
  std::vector<PixelTrack> Finish();

  std::size_t live_tracks() const { return live_.size(); }

 private:
  struct Live {
    PixelTrack track;
    long last_frame = 0;
    // The last prediction (SearchWindows, Update and its end test ask for the same frame with
    // the same points): valid for pred_frame while the track holds pred_points points.
    mutable long pred_frame = -1;
    mutable std::size_t pred_points = 0;
    mutable cv::Point2d pred_p;
    mutable double pred_gate = 0;
  };
  // Prediction for `frame`; false if the track has no point. *gate is the gate radius.
  bool Predict(const Live& t, long frame, cv::Point2d* p, double* gate) const;
  double BlobRadius(const Live& t) const;

  LinkerOptions options_;
  cv::Rect region_;
  std::vector<Live> live_;
  std::vector<PixelTrack> done_;
  int next_id_ = 1;
};

}  // namespace disc
