#include "tracking/calibration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace disc {
namespace {

TEST(Calibration, YUpAndRotationRoundTrip) {
  Calibration c;
  c.scale_m_per_px = 1e-3;
  c.origin_px = {100, 50};
  // One pixel to the right and one up: (1 mm, 1 mm) without rotation.
  cv::Point2d m = c.ToMetres({101, 49});
  EXPECT_NEAR(m.x, 1e-3, 1e-15);
  EXPECT_NEAR(m.y, 1e-3, 1e-15);
  // Lab +x pointing 90 degrees counter-clockwise (image up): a point above the origin is at +x.
  c.rotation_rad = std::acos(-1.0) / 2;
  m = c.ToMetres({100, 40});
  EXPECT_NEAR(m.x, 10e-3, 1e-12);
  EXPECT_NEAR(m.y, 0, 1e-12);
  c.rotation_rad = 0.3;
  const cv::Point2d p = c.ToPixels(c.ToMetres({123.25, 7.5}));
  EXPECT_NEAR(p.x, 123.25, 1e-9);
  EXPECT_NEAR(p.y, 7.5, 1e-9);
}

TEST(Calibration, ScaleFromPointsAndNonsense) {
  EXPECT_NEAR(ScaleFromPoints({0, 0}, {30, 40}, 0.05), 1e-3, 1e-15);
  EXPECT_THROW(ScaleFromPoints({5, 5}, {5, 5}, 0.01), TrackingOptionError);
  EXPECT_THROW(ScaleFromPoints({0, 0}, {10, 0}, -1), TrackingOptionError);
  EXPECT_THROW(ScaleFromPoints({0, 0}, {10, 0}, NAN), TrackingOptionError);
  Calibration c;
  c.scale_m_per_px = 0;
  EXPECT_THROW(c.Validate(), TrackingOptionError);
  try {
    c.Validate();
  } catch (const TrackingOptionError& e) {
    EXPECT_NE(std::string(e.what()).find("scale_m_per_px"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace disc
