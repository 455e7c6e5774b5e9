#include "apps/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "test_util.h"

namespace disc {
namespace {

using testing::ReadTruth;
using testing::TempDir;
using testing::WriteTrajectory;

// Intensity-weighted centroid and second moments of (img - bg) over the whole frame.
void Moments(const cv::Mat& img, double bg, double* cx, double* cy, double* major, double* minor,
             double* angle_deg) {
  double s0 = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const double w =
          (img.depth() == CV_16U ? img.at<unsigned short>(y, x) : img.at<unsigned char>(y, x)) - bg;
      s0 += w, sx += w * x, sy += w * y, sxx += w * x * x, syy += w * y * y, sxy += w * x * y;
    }
  }
  *cx = sx / s0, *cy = sy / s0;
  const double mxx = sxx / s0 - *cx * *cx, myy = syy / s0 - *cy * *cy, mxy = sxy / s0 - *cx * *cy;
  const double tr = 0.5 * (mxx + myy), d = std::sqrt(0.25 * (mxx - myy) * (mxx - myy) + mxy * mxy);
  *major = 2 * std::sqrt(tr + d);
  *minor = 2 * std::sqrt(tr - d);
  *angle_deg = 0.5 * std::atan2(2 * mxy, mxx - myy) * 180 / std::acos(-1.0);
  if (*angle_deg < 0) *angle_deg += 180;
}

TEST(Render, NoiseFreeImageMatchesTruth) {
  TempDir dir;
  // A tilted disc moving on a parabola, 16-bit so quantisation does not matter.
  const std::vector<double> n = {0.5, 0.3, std::sqrt(1 - 0.25 - 0.09)};
  WriteTrajectory(
      dir / "traj.csv", 0, 0.02, 0.001,
      [](double t, double* x, double* y) {
        *x = 0.01 + 1.0 * t;
        *y = 0.01 + 0.5 * t - 4.9 * t * t;
      },
      n);
  RenderOptions o;
  o.trajectories = {dir / "traj.csv"};
  o.output = dir / "f_%03d.png";
  o.width = 200, o.height = 120;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {10, 110};
  o.fps = 1000;
  o.radius_m = 1.6e-3;  // 8 px
  o.thickness_m = 0;
  o.noise_sigma = 0;
  o.bit_depth = 16;
  o.background = 0.1;
  o.disc_level = 0.9;
  const RenderSummary s = RunRender(o);
  EXPECT_EQ(s.frames, 21);
  EXPECT_TRUE(std::filesystem::exists(dir / "truth.csv"));
  const auto truth = ReadTruth(dir / "truth.csv", 1);
  ASSERT_EQ(truth.size(), 21u);
  for (long f : {0L, 7L, 20L}) {
    const cv::Mat img =
        cv::imread(dir / ("f_" + std::string(f < 10 ? "00" : "0") + std::to_string(f) + ".png"),
                   cv::IMREAD_ANYDEPTH);
    ASSERT_EQ(img.depth(), CV_16U);
    double cx, cy, a, b, ang;
    Moments(img, std::round(0.1 * 65535), &cx, &cy, &a, &b, &ang);
    const testing::TruthRow& t = truth.at(f);
    EXPECT_NEAR(cx, t.cx, 0.01) << "frame " << f;
    EXPECT_NEAR(cy, t.cy, 0.01) << "frame " << f;
    EXPECT_NEAR(a, 8.0, 0.05);
    EXPECT_NEAR(a, t.major, 0.05);
    EXPECT_NEAR(b, 8.0 * n[2], 0.05);
    EXPECT_NEAR(b, t.minor, 0.05);
    // Minor axis along n's image-plane part (nx, -ny): the major axis is perpendicular to it.
    EXPECT_NEAR(ang, t.angle, 0.5);
    EXPECT_NEAR(t.x_px, 10 + (0.01 + f * 1e-3) / 2e-4, 1e-9);
  }
}

TEST(Render, MotionBlurCentroidIsTheExposureMean) {
  TempDir dir;
  WriteTrajectory(dir / "traj.csv", 0, 0.01, 0.001, [](double t, double* x, double* y) {
    *x = 0.004 + 2.0 * t;
    *y = 0.01;
  });
  RenderOptions o;
  o.trajectories = {dir / "traj.csv"};
  o.output = dir / "v.mkv";
  o.width = 160, o.height = 64;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {0, 60};
  o.fps = 1000;
  o.exposure_s = 0.0008;  // 8 px of blur
  o.radius_m = 6e-4;
  o.noise_sigma = 0;
  const RenderSummary s = RunRender(o);
  EXPECT_EQ(s.frames, 11);
  cv::VideoCapture cap(o.output, cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened());
  cv::Mat f, g;
  int count = 0;
  const auto truth = ReadTruth(dir / "v.truth.csv", 1);
  while (cap.read(f)) {
    cv::extractChannel(f, g, 0);
    double cx, cy, a, b, ang;
    Moments(g, std::round(0.15 * 255), &cx, &cy, &a, &b, &ang);
    if (count >= 1 && count <= 9) {
      EXPECT_NEAR(cx, truth.at(count).cx, 0.03) << count;
      EXPECT_GT(a, 4.0);  // smeared along x: the moment ellipse is longer than the disc (3 px)
    }
    ++count;
  }
  EXPECT_EQ(count, 11);  // lossless FFV1 round trip keeps every frame
}

TEST(Render, RejectsBadOptionsAndLeavesNothing) {
  TempDir dir;
  WriteTrajectory(dir / "traj.csv", 0, 0.01, 0.001, [](double t, double* x, double* y) {
    *x = t;
    *y = 0;
  });
  RenderOptions o;
  o.trajectories = {dir / "traj.csv"};
  o.output = dir / "v.avi";
  o.fps = 5000;  // AVI cannot store it
  EXPECT_THROW(RunRender(o), InvalidArgument);
  o.output = dir / "v.mkv";
  o.bit_depth = 16;  // video cannot carry 16 bit here
  EXPECT_THROW(RunRender(o), InvalidArgument);
  o.bit_depth = 8;
  o.output = dir / "v.mp3";
  EXPECT_THROW(RunRender(o), InvalidArgument);
  o.output = dir / "v.mkv";
  o.trajectories = {dir / "missing.csv"};
  EXPECT_THROW(RunRender(o), InputError);
  o.trajectories = {dir / "traj.csv"};
  o.exposure_s = 1.0;  // longer than a frame
  EXPECT_THROW(RunRender(o), InvalidArgument);
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    files += e.path().filename() != "traj.csv";
  EXPECT_EQ(files, 0);
}

}  // namespace
}  // namespace disc
