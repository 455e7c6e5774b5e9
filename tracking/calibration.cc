#include "tracking/calibration.h"

#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/format.h"

namespace disc {
namespace {}  // namespace

void Calibration::Validate() const {
  if (!(std::isfinite(scale_m_per_px) && scale_m_per_px > 0)) {
    throw TrackingOptionError("Calibration.scale_m_per_px = " + FormatSig(scale_m_per_px, 10) +
                              ": must be a finite number > 0 (metres per pixel)");
  }
  if (!std::isfinite(origin_px.x) || !std::isfinite(origin_px.y)) {
    throw TrackingOptionError("Calibration.origin_px: must be finite");
  }
  if (!std::isfinite(rotation_rad)) {
    throw TrackingOptionError("Calibration.rotation_rad = " + FormatSig(rotation_rad, 10) +
                              ": must be finite");
  }
}

cv::Point2d Calibration::ToMetres(const cv::Point2d& px) const {
  const double dx = px.x - origin_px.x;
  const double dy = origin_px.y - px.y;  // image rows grow downward, lab y up
  const double c = std::cos(rotation_rad), s = std::sin(rotation_rad);
  return {scale_m_per_px * (c * dx + s * dy), scale_m_per_px * (-s * dx + c * dy)};
}

cv::Point2d Calibration::ToPixels(const cv::Point2d& m) const {
  const double c = std::cos(rotation_rad), s = std::sin(rotation_rad);
  const double dx = (c * m.x - s * m.y) / scale_m_per_px;
  const double dy = (s * m.x + c * m.y) / scale_m_per_px;
  return {origin_px.x + dx, origin_px.y - dy};
}

double ScaleFromPoints(const cv::Point2d& a_px, const cv::Point2d& b_px, double distance_m) {
  if (!(std::isfinite(distance_m) && distance_m > 0)) {
    throw TrackingOptionError("calibration distance = " + FormatSig(distance_m, 10) +
                              ": must be a finite number of metres > 0");
  }
  const double d = std::hypot(b_px.x - a_px.x, b_px.y - a_px.y);
  if (!(std::isfinite(d)) || d < 1.0) {
    throw TrackingOptionError("calibration points (" + FormatSig(a_px.x, 10) + "," +
                              FormatSig(a_px.y, 10) + ") and (" + FormatSig(b_px.x, 10) + "," +
                              FormatSig(b_px.y, 10) + "): must be at least 1 pixel apart");
  }
  return distance_m / d;
}

}  // namespace disc
