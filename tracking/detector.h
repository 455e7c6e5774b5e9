// Seed detection against a static background: threshold of the background-subtracted frame,
// connected components with area limits, intensity-weighted sub-pixel centroid, area and the
// ellipse of the blob's second moments.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "tracking/centroid.h"

namespace disc {

enum class Polarity { kBright, kDark };

struct DetectorOptions {
  Polarity polarity = Polarity::kBright;
  double threshold = 0;  // grey levels above (bright) / below (dark) the background; > 0
  int min_area_px = 3;   // components smaller or larger are ignored
  int max_area_px = 100000;
  int margin_px = 2;       // the blob's moments sum over the component grown by this many pixels,
                           // so the faint anti-aliased rim is not cut off by the threshold
  int acquire_stride = 2;  // grid step of the full-frame acquisition search (seeds must span
                           // at least this many pixels)
  bool grey_bgr = false;   // BGR frames of a grey video: acquisition reads one channel
  // Noise of one frame (grey levels) and the number of frames in the median background: the
  // centroid's standard deviation (Detection::sigma_px) is propagated from them. 0 noise: only
  // the rounding to integer grey levels is counted.
  double noise_sigma = 0;
  int background_frames = 0;  // 0: the background's own noise is not counted
  // The pre-issue-12 acquisition kernel (a scalar test of each grid point); the benchmark's
  // reference. false: grey frames are compared a whole row at a time (SIMD), x stride 1.
  bool scalar_acquisition = false;
  void Validate() const;  // throws TrackingOptionError
};

// Quality flags of a detection (bit mask; 0 is a clean detection).
enum DetectionQuality : int {
  kQualityEdge = 1,        // the blob touches the frame or analysis-region edge (centroid biased)
  kQualityMerged = 2,      // shared by two tracks (set by the linker)
  kQualityDegenerate = 4,  // moments give no ellipse (line-like or too few pixels)
};

struct Detection {
  // Centroid, OpenCV image coordinates: the centre of a blob image fitted to the pixels, over a
  // plane fitted to the local background (see DetectIn).
  double x_px = 0, y_px = 0;
  double sigma_px = 0;   // standard deviation of x_px and of y_px (RMS of the two) from the noise
  double area_px = 0;    // pixels above threshold
  double intensity = 0;  // summed background-subtracted signal (grey levels)
  double semi_major_px = 0, semi_minor_px = 0;  // of the uniform ellipse with these moments
  double angle_deg = 0;  // major axis, from image +x towards image +y (down), in [0, 180)
  int quality = 0;
  bool touches_window = false;  // blob reaches the search window's edge (window too small)
  DiscShape shape;  // the centroid's model fit (valid when it converged): the next frame's start
};

// The detections of `dets` that are not within 1 px of one in `known` (the same blob found twice).
std::vector<Detection> Unknown(const std::vector<Detection>& dets,
                               const std::vector<Detection>& known);

class Detector {
 public:
  static constexpr int kChunk = 32;  // pixels per chunk of the acquisition's row test

  // `background` is CV_32FC1 of the frame size; `region` restricts all searches (the ROI).
  Detector(const cv::Mat& background, const DetectorOptions& options, const cv::Rect& region);

  // Detections whose pixels lie in `window` (clipped to the region). Blobs touching the window
  // edge are flagged `touches_window`; the caller may retry with a larger window.
  //
  // Centroid: components of the thresholded frame find the blobs; the position is then measured
  // free of the threshold, by a least-squares fit of an opaque blob image to the window's pixels
  // (tracking/centroid.h: an ellipse of fitted size, shape and edge blur over the median
  // background plus a fitted plane, started from the blob's moment centroid); sigma_px is that
  // fit's standard error from the pixel noise (frame and median background). Where the fit does
  // not converge to a seed-like blob, the aperture centroid: an elliptical aperture (the blob's
  // moment ellipse grown by 1 px) centred on the current estimate; a plane fitted to the ring
  // around it (3 px wide, outliers clipped) is the local background left over by the median
  // background; each pixel's weight is its coverage by the seed, signal / (seed level -
  // background), so that an opaque seed over an uneven background is not pulled towards its
  // brighter-contrast side. Up to four passes, re-centred each time. sigma_px then propagates
  // the pixel noise and the plane's slope error through that estimator (first order).
  //
  // `hint`: the same track's detection on the previous frame; a blob in the window whose moment
  // ellipse is that of the hint (semi-axes within 25 %) starts its model fit from the hint's
  // fitted shape (DiscStart::warm), and from the moments again when that fit fails.
  std::vector<Detection> DetectIn(const cv::Mat& frame, const cv::Rect& window,
                                  const Detection* hint = nullptr) const;

  // Full-frame acquisition on a grid of step `acquire_stride`: windows around clusters of
  // above-threshold grid points, ignoring points inside `exclude` (windows of known tracks).
  std::vector<cv::Rect> Acquire(const cv::Mat& frame, const std::vector<cv::Rect>& exclude) const;

  // DetectIn, growing the window (up to three times) while a blob touches its edge.
  std::vector<Detection> DetectGrowing(const cv::Mat& frame, cv::Rect window,
                                       const Detection* hint = nullptr) const;

  // Seeds outside the `exclude` windows: DetectGrowing in each acquisition window, without the
  // detections of `known` (found already through the windows of known tracks).
  std::vector<Detection> AcquireNew(const cv::Mat& frame, const std::vector<cv::Rect>& exclude,
                                    const std::vector<Detection>& known) const;

  // One frame: DetectGrowing in each window, then (when `acquire`) the full-frame acquisition
  // outside them; detections found twice through overlapping windows are kept once. `hints`:
  // empty, or one per window (DetectIn's hint; Linker::SearchWindows gives them).
  std::vector<Detection> DetectFrame(const cv::Mat& frame, const std::vector<cv::Rect>& windows,
                                     bool acquire, const std::vector<Detection>& hints = {}) const;

  const cv::Rect& region() const { return region_; }
  const DetectorOptions& options() const { return options_; }

 private:
  template <typename T, int C>
  void AcquireGrid(const cv::Mat& frame, cv::Mat* hits, const std::vector<cv::Rect>& exclude) const;
  // Grey frames (and grey BGR): every acquire_stride-th row tested against row_thr8_/16_ in
  // chunks of kChunk pixels; a chunk whose extreme value does not pass the chunk's loosest
  // threshold (chunk_thr_) is skipped without a per-pixel test. Appends the hits outside
  // `exclude` as (pixel x, grid row) in raster order; false when the frame type has no row kernel.
  bool AcquireRows(const cv::Mat& frame, const std::vector<cv::Rect>& exclude,
                   std::vector<cv::Point>* hits) const;
  template <typename T, int C>
  void ScanRows(const cv::Mat& frame, const std::vector<cv::Rect>& exclude,
                std::vector<cv::Point>* hits) const;

  cv::Mat background_;
  // Per grid point: integer thresholds (bright: v > hi, dark: v < lo) in grey levels.
  cv::Mat grid_lo_, grid_hi_;  // CV_32S
  // Per pixel of every acquire_stride-th region row: the threshold of the polarity, clamped to
  // the pixel range (bright: hit when v > thr; dark: v < thr), 8 and 16 bit.
  cv::Mat row_thr8_, row_thr16_;
  // Per grid row and chunk of kChunk pixels: the loosest threshold of the chunk (bright: the
  // least, dark: the greatest), clamped as row_thr16_.
  cv::Mat chunk_thr_;  // CV_32S
  DetectorOptions options_;
  cv::Rect region_;
};

}  // namespace disc
