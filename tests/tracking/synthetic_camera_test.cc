// The synthetic camera on its own: frames in memory, no files.
#include "tracking/synthetic_camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/error.h"

namespace disc {
namespace {

// A seed resting at lab (x_m, y_m) from t = 0 to t_end.
SyntheticSeed RestingSeed(double x_m, double y_m, double radius_m, double t_end = 0.01) {
  SyntheticSeed s;
  s.t_s = {0, t_end};
  s.x_m = {x_m, x_m};
  s.y_m = {y_m, y_m};
  s.radius_m = radius_m;
  s.thickness_m = 0;
  return s;
}

SyntheticCameraOptions NoiseFree16Bit() {
  SyntheticCameraOptions o;
  o.width = 96, o.height = 64;
  o.scale_m_per_px = 1e-4;
  o.origin_px = {10, 60};
  o.fps = 1000;
  o.noise_sigma = 0;
  o.bit_depth = 16;
  o.background = 0.1;
  o.disc_level = 0.9;
  return o;
}

// Intensity-weighted centroid of img - bg.
void Centroid(const cv::Mat& img, double bg, double* cx, double* cy) {
  double s0 = 0, sx = 0, sy = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const double w = img.at<unsigned short>(y, x) - bg;
      s0 += w, sx += w * x, sy += w * y;
    }
  }
  *cx = sx / s0, *cy = sy / s0;
}

TEST(SyntheticCamera, DiscIsDrawnWhereTheCameraModelPutsIt) {
  const SyntheticCameraOptions o = NoiseFree16Bit();
  // Lab (3.37 mm, 2.71 mm) -> pixel (10 + 33.7, 60 - 27.1) = (43.7, 32.9); radius 5 px.
  SyntheticCamera cam(o, {RestingSeed(3.37e-3, 2.71e-3, 5e-4)});
  std::vector<SeedTruth> truth;
  const cv::Mat img = cam.Render(3, &truth);
  ASSERT_EQ(img.type(), CV_16UC1);
  ASSERT_EQ(img.size(), cv::Size(96, 64));
  ASSERT_EQ(truth.size(), 1u);
  EXPECT_EQ(truth[0].frame, 3);
  EXPECT_DOUBLE_EQ(truth[0].t_s, 0.003);
  EXPECT_EQ(truth[0].seed, 1);
  EXPECT_NEAR(truth[0].x_px, 43.7, 1e-9);
  EXPECT_NEAR(truth[0].y_px, 32.9, 1e-9);
  EXPECT_NEAR(truth[0].centroid_x_px, 43.7, 1e-9);
  EXPECT_NEAR(truth[0].semi_major_px, 5.0, 1e-9);
  EXPECT_NEAR(truth[0].semi_minor_px, 5.0, 1e-9);  // face-on: a circle
  EXPECT_TRUE(truth[0].visible);

  const double bg = std::round(0.1 * 65535);
  double cx, cy;
  Centroid(img, bg, &cx, &cy);
  EXPECT_NEAR(cx, 43.7, 0.01);
  EXPECT_NEAR(cy, 32.9, 0.01);
  EXPECT_EQ(img.at<unsigned short>(33, 44), static_cast<unsigned short>(std::round(0.9 * 65535)));
  EXPECT_EQ(img.at<unsigned short>(0, 0), static_cast<unsigned short>(bg));
  // The disc covers pi r^2 pixels (anti-aliased edge included; 8 x 8 samples per edge pixel).
  const double area = (cv::sum(img)[0] - bg * static_cast<double>(img.total())) / (0.8 * 65535);
  EXPECT_NEAR(area, std::acos(-1.0) * 25, 0.2);
}

TEST(SyntheticCamera, DroppedFrameShowsOnlyTheBackgroundAndTruthSaysSo) {
  SyntheticCameraOptions o = NoiseFree16Bit();
  o.drop_frames = {2};
  SyntheticCamera cam(o, {RestingSeed(3e-3, 3e-3, 5e-4)});
  std::vector<SeedTruth> truth;
  cam.Render(1, &truth);
  const cv::Mat dropped = cam.Render(2, &truth);
  ASSERT_EQ(truth.size(), 2u);
  EXPECT_TRUE(truth[0].visible);
  EXPECT_FALSE(truth[1].visible);
  double lo, hi;
  cv::minMaxLoc(dropped, &lo, &hi);
  EXPECT_EQ(lo, std::round(0.1 * 65535));
  EXPECT_EQ(hi, lo);
  // After the trajectory ends no truth row is added and nothing is drawn.
  truth.clear();
  const cv::Mat after = cam.Render(50, &truth);
  EXPECT_TRUE(truth.empty());
  cv::minMaxLoc(after, &lo, &hi);
  EXPECT_EQ(hi, lo);
  EXPECT_EQ(cam.FramesToEnd(), 11);
}

TEST(SyntheticCamera, NoiseIsSeededAndHasTheRequestedSigma) {
  SyntheticCameraOptions o = NoiseFree16Bit();
  o.noise_sigma = 0.01;
  o.noise_seed = 7;
  SyntheticCamera a(o, {RestingSeed(3e-3, 3e-3, 5e-4)}), b(o, {RestingSeed(3e-3, 3e-3, 5e-4)});
  const cv::Mat fa = a.Render(0, nullptr), fb = b.Render(0, nullptr);
  EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0);
  // Background corner region: standard deviation of the noise in grey levels.
  cv::Scalar mean, sd;
  cv::meanStdDev(fa(cv::Rect(60, 0, 36, 20)), mean, sd);
  EXPECT_NEAR(sd[0], 0.01 * 65535, 0.1 * 0.01 * 65535);
  o.noise_seed = 8;
  SyntheticCamera c(o, {RestingSeed(3e-3, 3e-3, 5e-4)});
  EXPECT_GT(cv::norm(fa, c.Render(0, nullptr), cv::NORM_INF), 0.0);
}

TEST(SyntheticCamera, BadInputNamesTheField) {
  SyntheticCameraOptions o = NoiseFree16Bit();
  SyntheticSeed s = RestingSeed(3e-3, 3e-3, 0);
  try {
    SyntheticCamera cam(o, {s});
    FAIL() << "radius 0 accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("SyntheticSeed.radius_m = 0"), std::string::npos)
        << e.what();
  }
  o.bit_depth = 12;
  try {
    SyntheticCamera cam(o, {RestingSeed(3e-3, 3e-3, 5e-4)});
    FAIL() << "12 bit accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("SyntheticCameraOptions.bit_depth = 12"),
              std::string::npos)
        << e.what();
  }
  s = RestingSeed(3e-3, 3e-3, 5e-4);
  s.t_s = {0, 0};
  EXPECT_THROW(SyntheticCamera(NoiseFree16Bit(), {s}), InvalidArgument);
}

}  // namespace
}  // namespace disc
