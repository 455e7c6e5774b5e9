// Static background of a video, estimated from the video itself: the per-pixel median of frames
// sampled evenly over the analysed frame range, and the noise level of a frame about it.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "tracking/frame_source.h"

namespace disc {

struct BackgroundOptions {
  int frames = 25;        // number of frames in the median (>= 3)
  long first_frame = 0;   // analysed range, inclusive
  long last_frame = -1;   // -1: to the end
  long span = 0;          // > 0: sample only the first `span` frames of the range (saves a
                          // decoding pass over long compressed videos); 0: the whole range
  void Validate() const;  // throws TrackingOptionError
};

struct Background {
  cv::Mat image;           // CV_32FC1, grey levels of the source's scale
  double noise_sigma = 0;  // robust standard deviation of one frame's noise (grey levels)
  int frames_used = 0;
  long frames_in_range = 0;      // frames of the range that the scan saw (all of them unless span)
  std::vector<cv::Mat> samples;  // the grey frames of the median (source depth), in frame order
};

// Scans the range once (frames not sampled are skipped without conversion) and returns the
// median. The source is rewound afterwards. Throws VideoError when the range holds no frame.
Background EstimateBackground(FrameSource& source, const BackgroundOptions& options);

// Grey view of `roi` of a frame as CV_32FC1 (BGR converted with the usual luma weights).
void ToGray32F(const cv::Mat& frame, const cv::Rect& roi, cv::Mat* gray);

}  // namespace disc
