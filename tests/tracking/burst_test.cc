// Seeds born together (issue 14, part 1): rendered bursts of 2-4 seeds leaving one point, tracked
// in process, against the synthetic camera's truth.
#include "tracking/burst.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/units.h"
#include "test_util.h"
#include "tracking/synthetic_camera.h"
#include "tracking/track_video.h"

namespace disc {
namespace {

struct SeedLaunch {
  double speed, angle_deg, k_d, k_m;
};

constexpr double kScale = 6e-4, kFps = 2000;
const cv::Point2d kOrigin(20, 540);
const double kX0 = 0.02, kY0 = 0.02;  // launch point, lab metres

// A point mass with constant k_D, k_M (as disctrack_test's ConstantKFlights), launched at
// t_launch from (kX0, kY0): RK4 steps of 10 us, sampled every 50 us with velocities, to 64 ms.
SyntheticSeed ConstantKSeed(const SeedLaunch& s, double t_launch) {
  using State = std::array<double, 4>;
  const auto deriv = [&](const State& u) {
    const double vv = std::hypot(u[2], u[3]);
    return State{u[2], u[3], -s.k_d * vv * u[2] - s.k_m * vv * u[3],
                 -9.81 - s.k_d * vv * u[3] + s.k_m * vv * u[2]};
  };
  const auto axpy = [](const State& u, double h, const State& d) {
    return State{u[0] + h * d[0], u[1] + h * d[1], u[2] + h * d[2], u[3] + h * d[3]};
  };
  State u = {kX0, kY0, s.speed * std::cos(s.angle_deg * kDegToRad),
             s.speed * std::sin(s.angle_deg * kDegToRad)};
  SyntheticSeed seed;
  const double h = 1e-5;
  for (int k = 0; t_launch + k * h <= 0.064; ++k) {
    if (k % 5 == 0) {
      seed.t_s.push_back(t_launch + k * h);
      seed.x_m.push_back(u[0]);
      seed.y_m.push_back(u[1]);
      seed.vx_m_s.push_back(u[2]);
      seed.vy_m_s.push_back(u[3]);
    }
    const State d1 = deriv(u), d2 = deriv(axpy(u, 0.5 * h, d1)), d3 = deriv(axpy(u, 0.5 * h, d2)),
                d4 = deriv(axpy(u, h, d3));
    for (int j = 0; j < 4; ++j) u[j] += h / 6 * (d1[j] + 2 * d2[j] + 2 * d3[j] + d4[j]);
  }
  return seed;
}

struct Rendered {
  std::vector<cv::Mat> frames;
  std::map<int, std::map<long, SeedTruth>> truth;  // seed -> frame -> truth
};

Rendered RenderBurst(const std::vector<SeedLaunch>& seeds, double t_launch, double exposure_s,
                     unsigned noise_seed) {
  std::vector<SyntheticSeed> ss;
  for (const SeedLaunch& s : seeds) ss.push_back(ConstantKSeed(s, t_launch));
  SyntheticCameraOptions o;  // default noise, background, disc level; the seed's default size
  o.width = 1100, o.height = 560;
  o.scale_m_per_px = kScale;
  o.origin_px = kOrigin;
  o.fps = kFps;
  o.exposure_s = exposure_s;
  o.noise_seed = noise_seed;
  SyntheticCamera cam(o, ss);
  Rendered r;
  std::vector<SeedTruth> rows;
  for (long f = 0; f < 121; ++f) r.frames.push_back(cam.Render(f, &rows));
  for (const SeedTruth& t : rows) {
    if (t.visible) r.truth[t.seed][t.frame] = t;
  }
  return r;
}

TrackingOptions Options() {
  TrackingOptions o;
  o.fps = kFps;
  o.scale_m_per_px = kScale;
  o.origin_px = {kOrigin.x, kOrigin.y};
  return o;
}

// The seed a track follows: the one nearest to its separated points.
int SeedOf(const VideoTrack& t, const Rendered& r) {
  std::map<int, double> dist;
  for (const auto& [seed, rows] : r.truth) {
    double s = 0;
    int n = 0;
    for (const PixelTrackPoint& p : t.points) {
      if (p.det.quality & kQualityMerged) continue;
      auto it = rows.find(p.frame);
      if (it == rows.end()) continue;
      s += std::hypot(p.det.x_px - it->second.centroid_x_px, p.det.y_px - it->second.centroid_y_px);
      ++n;
    }
    dist[seed] = n ? s / n : 1e9;
  }
  int best = 0;
  for (const auto& [seed, d] : dist) {
    if (best == 0 || d < dist[best]) best = seed;
  }
  return best;
}

// First frame after which no two seeds' outlines (semi-major + 1 px) overlap.
long TrueSeparation(const Rendered& r) {
  long last_joint = -1;
  for (const auto& [sa, ra] : r.truth) {
    for (const auto& [sb, rb] : r.truth) {
      if (sb <= sa) continue;
      for (const auto& [f, ta] : ra) {
        auto it = rb.find(f);
        if (it == rb.end()) continue;
        const SeedTruth& tb = it->second;
        const double d =
            std::hypot(ta.centroid_x_px - tb.centroid_x_px, ta.centroid_y_px - tb.centroid_y_px);
        if (d < ta.semi_major_px + tb.semi_major_px + 2.0) last_joint = std::max(last_joint, f);
      }
    }
  }
  return last_joint + 1;
}

struct Case {
  const char* name;
  std::vector<SeedLaunch> seeds;
  double t_launch_s, exposure_s;
  unsigned noise_seed;
};

void CheckBurst(const Case& c) {
  SCOPED_TRACE(c.name);
  const Rendered r = RenderBurst(c.seeds, c.t_launch_s, c.exposure_s, c.noise_seed);
  const long birth = r.truth.at(1).begin()->first;
  const long separation = TrueSeparation(r);
  std::printf("%s: %zu seeds born at frame %ld, separated from frame %ld (%ld joint frames)\n",
              c.name, c.seeds.size(), birth, separation, separation - birth);
  // The range: seeds separate after 2-8 frames.
  EXPECT_GE(separation - birth, 2);
  EXPECT_LE(separation - birth, 8);

  // Without the burst handling the launch is missing: some track starts 2 frames late or more.
  {
    TrackingOptions o = Options();
    o.bursts = false;
    testing::MemorySource src(r.frames, kFps);
    const TrackingResult plain = TrackVideo(src, o);
    long latest = 0;
    for (const VideoTrack& t : plain.tracks) latest = std::max(latest, t.points.front().frame);
    std::printf("  without burst handling: %zu tracks, latest start frame %ld\n",
                plain.tracks.size(), latest);
    EXPECT_GE(latest - birth, 2);
  }

  testing::MemorySource src(r.frames, kFps);
  const TrackingResult res = TrackVideo(src, Options());
  ASSERT_EQ(res.tracks.size(), c.seeds.size());
  std::map<int, int> tracks_of_seed;
  for (const VideoTrack& t : res.tracks) {
    const int seed = SeedOf(t, r);
    ++tracks_of_seed[seed];
    const SeedLaunch& s = c.seeds[static_cast<std::size_t>(seed - 1)];
    const std::map<long, SeedTruth>& truth = r.truth.at(seed);
    // Starts within one frame of the truth.
    const long first = t.points.front().frame;
    EXPECT_LE(std::abs(first - truth.begin()->first), 1) << "track " << t.id;
    // Merged-frame points: within 1 px, and with a larger uncertainty than a clean centroid.
    double worst = 0;
    int merged = 0;
    for (const PixelTrackPoint& p : t.points) {
      if (!(p.det.quality & kQualityMerged)) continue;
      ++merged;
      const SeedTruth& tr = truth.at(p.frame);
      const double e = std::hypot(p.det.x_px - tr.centroid_x_px, p.det.y_px - tr.centroid_y_px);
      worst = std::max(worst, e);
      EXPECT_GT(p.sigma_px, 0.05) << "frame " << p.frame;
    }
    EXPECT_GE(merged, 1) << "track " << t.id;
    EXPECT_LT(worst, 1.0) << "track " << t.id;
    ASSERT_TRUE(t.ballistic.valid) << t.ballistic.note;
    const double k_d = t.ballistic.k_d_per_m, k_m = t.ballistic.k_m_per_m;
    std::printf(
        "  track %d = seed %d: frames %ld.. (truth %ld), %d merged points within %.3f px; "
        "k_D %.5f (%+.2f %%), k_M %.5f (%+.2f %%)\n",
        t.id, seed, first, truth.begin()->first, merged, worst, k_d, 100 * (k_d / s.k_d - 1), k_m,
        100 * (k_m / s.k_m - 1));
    EXPECT_NEAR(k_d / s.k_d, 1.0, 0.02);  // as disctrack_test's ConstantKFlights
    EXPECT_NEAR(k_m / s.k_m, 1.0, 0.05);
  }
  for (std::size_t s = 1; s <= c.seeds.size(); ++s)
    EXPECT_EQ(tracks_of_seed[static_cast<int>(s)], 1) << "seed " << s;

  // One burst of every track, its origin at the launch point and time.
  ASSERT_EQ(res.bursts.size(), 1u);
  const Burst& b = res.bursts[0];
  EXPECT_EQ(b.tracks.size(), c.seeds.size());
  const cv::Point2d launch_px(kOrigin.x + kX0 / kScale, kOrigin.y - kY0 / kScale);
  std::printf(
      "  burst: origin (%.2f, %.2f) px (truth %.2f, %.2f), (%.5f, %.5f) m, launch frame %.2f "
      "(truth %.2f), spread %.2f px\n",
      b.origin_px.x, b.origin_px.y, launch_px.x, launch_px.y, b.origin_m.x, b.origin_m.y,
      b.launch_frame, c.t_launch_s * kFps, b.spread_px);
  EXPECT_LT(std::hypot(b.origin_px.x - launch_px.x, b.origin_px.y - launch_px.y), 1.0);
  EXPECT_NEAR(b.origin_m.x, kX0, kScale);
  EXPECT_NEAR(b.origin_m.y, kY0, kScale);
  EXPECT_NEAR(b.launch_frame, c.t_launch_s * kFps, 1.0);
  EXPECT_LE(std::abs(b.first_frame - birth), 1);
}

TEST(Burst, TwoSeedsFromOnePoint) {
  CheckBurst(
      {"two seeds 20 deg apart", {{10, 38, 0.12, 0.035}, {11, 58, 0.10, 0.020}}, 0.0031, 0, 11});
}

TEST(Burst, ThreeSeedsElevenDegreesApartWithBlur) {
  // The video: 10-12 m/s, 36-58 deg apart by 11 deg, exposure blur.
  CheckBurst({"three seeds 11 deg apart",
              {{10, 36, 0.12, 0.035}, {12, 47, 0.10, 0.020}, {11, 58, 0.11, 0.030}},
              0.0042,
              1e-4,
              12});
}

TEST(Burst, FourSeedsSeparatingLate) {
  CheckBurst({"four seeds 7 deg apart",
              {{9, 37, 0.12, 0.035},
               {10, 44, 0.10, 0.020},
               {9.5, 51, 0.11, 0.030},
               {10.5, 58, 0.09, 0.025}},
              0.0025,
              0,
              13});
}

// Seeds whose paths cross mid-flight share a blob too, and at a shallow angle the linker loses
// them there and starts new tracks where they separate, next to each other: the burst handling
// must not take that for seeds born together (burst.h, the guard). Two seeds in view from frame
// 0, crossing at frame 50 at 20, 10 and 6 degrees, 3 and 6 px in radius: no burst, and the tracks
// are those of the linker alone (without the guard, each of these but the 6 degree 6 px one gave
// a burst in mid-flight).
TEST(Burst, SeedsWhosePathsCrossAreNoBurst) {
  struct Crossing {
    double angle_deg, radius_m;
  };
  for (const Crossing& c : {Crossing{20, 6e-4}, Crossing{20, 1.2e-3}, Crossing{10, 6e-4},
                            Crossing{10, 1.2e-3}, Crossing{6, 6e-4}}) {
    SCOPED_TRACE(std::to_string(c.angle_deg) + " deg, radius " + std::to_string(c.radius_m));
    const double v = 1.0, vy = v * std::tan(0.5 * c.angle_deg * kDegToRad), t0 = -0.001,
                 t_cross = 0.025;
    std::vector<SyntheticSeed> seeds;
    for (double sign : {-1.0, 1.0}) {
      SyntheticSeed s;
      s.radius_m = c.radius_m;
      for (int k = 0; t0 + k * 5e-5 <= 0.06; ++k) {
        const double t = t0 + k * 5e-5;
        s.t_s.push_back(t);
        s.x_m.push_back(0.006 + v * (t - t0));
        s.y_m.push_back(0.016 + sign * vy * (t - t_cross) - 4.9 * (t - t0) * (t - t0));
        s.vx_m_s.push_back(v);
        s.vy_m_s.push_back(sign * vy - 9.8 * (t - t0));
      }
      seeds.push_back(s);
    }
    SyntheticCameraOptions o;
    o.width = 320, o.height = 160;
    o.scale_m_per_px = 2e-4;
    o.origin_px = {10, 150};
    SyntheticCamera cam(o, seeds);
    std::vector<cv::Mat> frames;
    for (long f = 0; f < 100; ++f) frames.push_back(cam.Render(f, nullptr));
    TrackingOptions to;
    to.fps = kFps;
    to.scale_m_per_px = 2e-4;
    to.origin_px = {10, 150};
    testing::MemorySource src(frames, kFps);
    const TrackingResult with = TrackVideo(src, to);
    to.bursts = false;
    const TrackingResult without = TrackVideo(src, to);
    std::printf("crossing at %.0f deg, radius %.1f mm: %zu tracks, %zu bursts\n", c.angle_deg,
                1e3 * c.radius_m, with.tracks.size(), with.bursts.size());
    EXPECT_TRUE(with.bursts.empty());
    ASSERT_EQ(with.tracks.size(), without.tracks.size());
    for (std::size_t i = 0; i < with.tracks.size(); ++i) {
      const VideoTrack &a = with.tracks[i], &b = without.tracks[i];
      ASSERT_EQ(a.points.size(), b.points.size()) << "track " << a.id;
      for (std::size_t k = 0; k < a.points.size(); ++k) {
        EXPECT_EQ(a.points[k].frame, b.points[k].frame);
        EXPECT_EQ(a.points[k].det.x_px, b.points[k].det.x_px);
        EXPECT_EQ(a.points[k].det.quality, b.points[k].det.quality);
      }
    }
  }
}

TEST(Burst, OptionsAreChecked) {
  BurstOptions o;
  o.min_model_points = 2;
  EXPECT_THROW(o.Validate(), TrackingOptionError);
  o = BurstOptions();
  o.prior_px = 0;
  EXPECT_THROW(o.Validate(), TrackingOptionError);
  o = BurstOptions();
  o.crossing_lookback_frames = 0;
  EXPECT_THROW(o.Validate(), TrackingOptionError);
  o = BurstOptions();
  o.origin_tolerance_px = -1;
  EXPECT_THROW(o.Validate(), TrackingOptionError);
}

}  // namespace
}  // namespace disc
