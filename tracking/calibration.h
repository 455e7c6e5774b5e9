// Pixel <-> metre conversion. Pixels are OpenCV image coordinates (origin at the centre of the
// top-left pixel, x right, y down); metres are lab coordinates in the image plane with y up.
#pragma once

#include <opencv2/core.hpp>

namespace disc {

struct Calibration {
  double scale_m_per_px = 0;    // > 0
  cv::Point2d origin_px{0, 0};  // pixel of the lab origin
  // Direction of lab +x in the image, counter-clockwise from image right as seen with y up.
  double rotation_rad = 0;

  void Validate() const;  // throws TrackingOptionError naming the field
  cv::Point2d ToMetres(const cv::Point2d& px) const;
  cv::Point2d ToPixels(const cv::Point2d& m) const;
};

// Scale from two image points a known distance apart. Throws TrackingOptionError when the points
// coincide or the distance is not a positive finite number.
double ScaleFromPoints(const cv::Point2d& a_px, const cv::Point2d& b_px, double distance_m);

}  // namespace disc
