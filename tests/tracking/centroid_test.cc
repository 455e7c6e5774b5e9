// Centroids at the noise limit (issue 14, part 2) and their per-point uncertainty (part 3):
// TrackVideo over in-memory frames of the synthetic camera, centroids compared with the camera's
// truth and with the Cramér-Rao bound of each frame, sigma_px with the measured scatter.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "apps/disctrack.h"
#include "apps/render.h"
#include "test_util.h"
#include "tracking/synthetic_camera.h"
#include "tracking/track_video.h"

namespace disc {
namespace {

using testing::MemorySource;
using testing::TempDir;

constexpr double kScale = 2e-4, kFps = 2000;
const cv::Point2d kOrigin(20, 130);

struct Scene {
  std::string name;
  SyntheticCameraOptions camera;
  SyntheticSeed seed;
};

// A seed on a parabola from the left, about 5 px per frame, 60 frames of 320 x 160 px, exposure
// blur of 1 px; the camera at `discsim render`'s defaults unless a scene changes them.
Scene BaseScene(const std::string& name, unsigned noise_seed) {
  Scene s;
  s.name = name;
  for (int i = 0; i <= 70; ++i) {
    const double t = -0.002 + i * 0.0005;
    s.seed.t_s.push_back(t);
    s.seed.x_m.push_back(0.004 + 1.0 * t);
    s.seed.y_m.push_back(0.004 + 0.4 * t - 4.9 * t * t);
    s.seed.vx_m_s.push_back(1.0);
    s.seed.vy_m_s.push_back(0.4 - 9.8 * t);
  }
  s.camera.width = 320, s.camera.height = 160;
  s.camera.scale_m_per_px = kScale;
  s.camera.origin_px = kOrigin;
  s.camera.fps = kFps;
  s.camera.exposure_s = 2e-4;
  s.camera.noise_seed = noise_seed;
  return s;
}

struct Measured {
  int points = 0;
  double rms_px = 0;  // RMS of the 2-D error |centroid - truth|
  double bias_x = 0, bias_y = 0;
  double crb_px = 0;       // RMS over frames of the 2-D bound sqrt(crb_x^2 + crb_y^2)
  double sigma_px = 0;     // RMS of the estimated per-axis sigma_px
  double axis_rms_px = 0;  // measured per-axis scatter: rms_px / sqrt(2)
  double z_rms = 0;        // RMS over points and axes of error / sigma_px
};

Measured Measure(const Scene& s) {
  SyntheticCamera cam(s.camera, {s.seed});
  std::vector<cv::Mat> frames;
  std::vector<SeedTruth> rows;
  for (long f = 0; f < 60; ++f) frames.push_back(cam.Render(f, &rows));
  std::map<long, SeedTruth> truth;
  for (const SeedTruth& r : rows) truth[r.frame] = r;
  MemorySource src(frames, 0);
  TrackingOptions o;
  o.fps = kFps;
  o.scale_m_per_px = kScale;
  o.origin_px = {kOrigin.x, kOrigin.y};
  const TrackingResult r = TrackVideo(src, o);
  Measured m;
  EXPECT_EQ(r.tracks.size(), 1u) << s.name;
  if (r.tracks.empty()) return m;
  double e2 = 0, s2 = 0, c2 = 0, z2 = 0;
  int nc = 0;
  for (const PixelTrackPoint& p : r.tracks[0].points) {
    if (p.det.quality != 0) continue;  // edge: biased by design, flagged
    const SeedTruth& t = truth.at(p.frame);
    const double dx = p.det.x_px - t.centroid_x_px, dy = p.det.y_px - t.centroid_y_px;
    e2 += dx * dx + dy * dy;
    m.bias_x += dx;
    m.bias_y += dy;
    s2 += p.det.sigma_px * p.det.sigma_px;
    z2 += 0.5 * (dx * dx + dy * dy) / (p.det.sigma_px * p.det.sigma_px);
    ++m.points;
    if (p.frame % 4 == 0) {
      const PositionBound b = PositionCramerRao(s.camera, s.seed, p.frame);
      EXPECT_TRUE(b.valid);
      c2 += b.x_px * b.x_px + b.y_px * b.y_px;
      ++nc;
    }
  }
  const double n = m.points;
  m.rms_px = std::sqrt(e2 / n);
  m.axis_rms_px = m.rms_px / std::sqrt(2.0);
  m.bias_x /= n;
  m.bias_y /= n;
  m.sigma_px = std::sqrt(s2 / n);
  m.crb_px = std::sqrt(c2 / nc);
  m.z_rms = std::sqrt(z2 / n);
  std::cout << s.name << ": " << m.points << " points, centroid RMS " << m.rms_px << " px (bias "
            << m.bias_x << ", " << m.bias_y << "), Cramer-Rao bound " << m.crb_px
            << " px, RMS/bound " << m.rms_px / m.crb_px << "; sigma_px " << m.sigma_px
            << " vs measured per-axis scatter " << m.axis_rms_px << ", RMS(error/sigma_px) "
            << m.z_rms << "\n";
  return m;
}

// The target: <= 0.025 px RMS (2-D) on uneven backgrounds with blur and noise at the
// render defaults and darker. sigma_px: the RMS of the estimate, and the RMS of error / sigma_px,
// within a factor 1.5 of the measured per-axis scatter and of 1 (about 50 points: the scatter
// itself is known to ~10 %; the estimate leaves out the 8-bit rounding's correlation with the
// signal and scales the model's mismatch roughly, see tracking/centroid.cc).
void CheckSigma(const Measured& m) {
  EXPECT_GT(m.sigma_px, m.axis_rms_px / 1.5);
  EXPECT_LT(m.sigma_px, m.axis_rms_px * 1.5);
  EXPECT_GT(m.z_rms, 1 / 1.5);
  EXPECT_LT(m.z_rms, 1.5);
}

void Check(const Measured& m) {
  EXPECT_GE(m.points, 45);
  EXPECT_LE(m.rms_px, 0.025);
  // No estimator beats the bound (a check of the bound itself), but the model fit comes within
  // 5 % of it, and the RMS of ~50 points x 2 axes scatters by 1 / sqrt(2 x 100) = 7 % about
  // its expectation: 0.8 is three of those below the bound.
  EXPECT_GE(m.rms_px, 0.8 * m.crb_px);
  CheckSigma(m);
}

// The centroid's efficiency: RMS error within `factor` of the Cramer-Rao bound (the model fit
// measured 1.03-1.11x on the bench's scenes of 120 frames; the aperture centroid it replaced
// 1.66-2.48x).
void CheckNearBound(const Measured& m, double factor) { EXPECT_LE(m.rms_px, factor * m.crb_px); }

TEST(Centroid, BrightSeedOnAGradientAtRenderDefaults) {
  Scene s = BaseScene("bright, gradient, render defaults", 11);
  s.camera.gradient_x = 2e-4, s.camera.gradient_y = -1e-4;
  Check(Measure(s));
}

TEST(Centroid, DarkSeedOnABacklitGradient) {
  Scene s = BaseScene("dark on backlit gradient", 12);
  s.camera.background = 0.7, s.camera.disc_level = 0.12;
  s.camera.gradient_x = 8e-4, s.camera.gradient_y = 4e-4;
  s.camera.noise_sigma = 0.015;
  Check(Measure(s));
}

TEST(Centroid, DimBrightSeedOnATexturedBackground) {
  Scene s = BaseScene("dim bright seed, textured", 13);
  s.camera.background = 0.1, s.camera.disc_level = 0.35;
  s.camera.texture = 0.03;
  Check(Measure(s));
}

TEST(Centroid, DarkSmallTiltedSeedOnATexturedBackground) {
  Scene s = BaseScene("dark small tilted seed, textured", 14);
  s.camera.background = 0.6, s.camera.disc_level = 0.15;
  s.camera.texture = 0.08;
  s.seed.radius_m = 8e-4;
  s.seed.thickness_m = 3e-4;
  s.seed.nx.assign(s.seed.t_s.size(), 0.5);
  s.seed.ny.assign(s.seed.t_s.size(), 0.3);
  s.seed.nz.assign(s.seed.t_s.size(), std::sqrt(1 - 0.25 - 0.09));
  Check(Measure(s));
}

// The bench's hardest feasible scene (bench_tracking --centroids): a dark 3 px seed over a
// strongly textured backlit gradient, contrast/noise 30, bound 0.017 px. The aperture centroid
// gave 0.028 px (1.66x the bound) there. 1.3: the fit's 1.03x on the bench plus three sampling
// deviations of the RMS of 60 points (7 % each, see Check).
TEST(Centroid, DarkThreePixelSeedOnATexturedBackgroundNearTheBound) {
  Scene s = BaseScene("dark 3 px seed, textured", 16);
  s.camera.background = 0.6, s.camera.disc_level = 0.15;
  s.camera.texture = 0.08;
  s.camera.gradient_x = 8e-4, s.camera.gradient_y = -1e-4;
  s.camera.noise_sigma = 0.015;
  s.seed.radius_m = 6e-4;
  const Measured m = Measure(s);
  Check(m);
  CheckNearBound(m, 1.3);
}

// Below the target's reach: contrast/noise 12 on a textured background, where the bound itself
// (0.028 px) is above 0.025 px. The estimate stays near the bound (the aperture centroid: 2.48x
// on the bench's scene); 1.4: the fit's 1.11x there plus three sampling deviations.
TEST(Centroid, DimmerSeedOnATexturedBackgroundNearTheBound) {
  Scene s = BaseScene("dimmer bright seed, textured", 17);
  s.camera.background = 0.1, s.camera.disc_level = 0.22;
  s.camera.texture = 0.03;
  const Measured m = Measure(s);
  EXPECT_GE(m.points, 45);
  EXPECT_GE(m.rms_px, 0.8 * m.crb_px);
  CheckNearBound(m, 1.4);
  CheckSigma(m);
}

TEST(Centroid, BrightSeedBlurredOverAWholeFrame) {
  Scene s = BaseScene("bright, blurred 2.5 px (exposure = 1/fps), gradient", 15);
  s.camera.exposure_s = 1.0 / kFps;
  s.camera.gradient_x = 5e-4;
  Check(Measure(s));
}

// disctrack end to end: the track CSV carries sigma_px and sigma_m = sigma_px x scale, and
// sigma_px agrees with the scatter about the rendered truth (factor 1.5, as above).
TEST(CentroidCli, TrackCsvHasSigmaColumns) {
  TempDir dir;
  testing::WriteTrajectory(dir / "traj.csv", 0, 0.07, 0.0005, [](double t, double* x, double* y) {
    *x = 0.002 + 0.45 * t;
    *y = 0.004 + 0.5 * t - 4.9 * t * t;
  });
  RenderOptions ro;
  ro.trajectories = {dir / "traj.csv"};
  ro.output = dir / "flight.mkv";
  ro.width = 320, ro.height = 160;
  ro.origin_px = {10, 140};
  ro.frames = 121;
  ro.exposure_s = 2e-4;
  ro.gradient = {2e-4, -1e-4};
  ro.background = 0.6, ro.disc_level = 0.15;  // dark seed, 1.25 mm (6.25 px) radius
  RunRender(ro);
  DisctrackOptions o;
  o.input = dir / "flight.mkv";
  o.out_dir = dir / "tracks";
  o.fps = 2000;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {10, 140};
  std::ostringstream out, err;
  ASSERT_EQ(RunDisctrack(o, out, err).tracks, 1) << out.str() << err.str();
  const TrackTable t = ReadTrackCsv((dir / "tracks/track_001.csv").string());
  ASSERT_TRUE(t.HasColumn("sigma_px"));
  ASSERT_TRUE(t.HasColumn("sigma_m"));
  EXPECT_NE(t.Meta("sigma_px").find("standard deviation"), std::string::npos);
  const auto truth = testing::ReadTruth(dir / "flight.truth.csv", 1);
  int n = 0;
  const double rms = testing::CentroidRms(t, truth, &n, 1);
  double s2 = 0;
  for (const auto& r : t.rows) {
    const double sp = r[t.Column("sigma_px")];
    EXPECT_GT(sp, 0);
    EXPECT_NEAR(r[t.Column("sigma_m")], sp * 2e-4, 1e-15);
    s2 += sp * sp;
  }
  const double sigma = std::sqrt(s2 / t.rows.size()), axis = rms / std::sqrt(2.0);
  std::cout << "disctrack: " << n << " points, centroid RMS " << rms << " px, sigma_px " << sigma
            << " vs measured per-axis " << axis << "\n";
  EXPECT_GE(n, 100);
  EXPECT_LE(rms, 0.025);
  EXPECT_GT(sigma, axis / 1.5);
  EXPECT_LT(sigma, axis * 1.5);
}

}  // namespace
}  // namespace disc
