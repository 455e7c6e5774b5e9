// TrackVideo called in-process: frames from the synthetic camera (in memory, and through a
// rendered video file), tracks compared with the camera's truth.
#include "tracking/track_video.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "apps/render.h"
#include "core/error.h"
#include "test_util.h"
#include "tracking/synthetic_camera.h"

namespace disc {
namespace {

using testing::MemorySource;
using testing::TempDir;
using testing::WriteTrajectory;

constexpr double kScale = 2e-4, kFps = 2000;
const cv::Point2d kOrigin(10, 110);

// One face-on seed on a parabola, 2 px per frame, 80 frames of 240 x 128 px; frames and truth.
void RenderFlight(std::vector<cv::Mat>* frames, std::map<long, SeedTruth>* truth,
                  bool draw_seed = true) {
  SyntheticSeed s;
  for (int i = 0; i <= 90; ++i) {
    const double t = -0.002 + i * 0.0005;
    s.t_s.push_back(t);
    s.x_m.push_back(0.004 + 0.8 * t);
    s.y_m.push_back(0.006 + 0.3 * t - 4.9 * t * t);
    s.vx_m_s.push_back(0.8);
    s.vy_m_s.push_back(0.3 - 9.8 * t);
  }
  s.radius_m = 6e-4;  // 3 px
  s.thickness_m = 0;
  SyntheticCameraOptions o;
  o.width = 240, o.height = 128;
  o.scale_m_per_px = kScale;
  o.origin_px = kOrigin;
  o.fps = kFps;
  o.noise_sigma = 0.01;
  o.noise_seed = 3;
  if (!draw_seed) o.origin_px = {5000, 110};
  SyntheticCamera cam(o, {s});
  std::vector<SeedTruth> rows;
  for (long f = 0; f < 80; ++f) frames->push_back(cam.Render(f, &rows));
  for (const SeedTruth& r : rows) (*truth)[r.frame] = r;
}

TrackingOptions Options() {
  TrackingOptions o;
  o.fps = kFps;
  o.scale_m_per_px = kScale;
  o.origin_px = {kOrigin.x, kOrigin.y};
  return o;
}

TEST(TrackVideo, InMemoryFlightMatchesTheTruthInPixelsAndMetres) {
  std::vector<cv::Mat> frames;
  std::map<long, SeedTruth> truth;
  RenderFlight(&frames, &truth);
  MemorySource src(frames, 0);
  long calls = 0, last = -1;
  const TrackingResult r = TrackVideo(src, Options(), [&](long frame, long done) {
    ++calls;
    EXPECT_EQ(frame, last + 1);
    EXPECT_EQ(done, frame + 1);
    last = frame;
  });
  EXPECT_EQ(calls, 80);
  EXPECT_EQ(r.frames, 80);
  EXPECT_EQ(r.fps, kFps);
  EXPECT_EQ(r.fps_source, FpsSource::kOptions);
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.polarity, Polarity::kBright);
  EXPECT_FALSE(r.origin_from_detection);
  EXPECT_EQ(r.roi, cv::Rect(0, 0, 240, 128));
  EXPECT_TRUE(r.background.samples.empty());
  ASSERT_EQ(r.tracks.size(), 1u);
  const VideoTrack& t = r.tracks[0];
  EXPECT_EQ(t.id, 1);
  EXPECT_GE(t.points.size(), 75u);
  ASSERT_EQ(t.t_s.size(), t.points.size());
  ASSERT_EQ(t.x_m.size(), t.points.size());
  double px2 = 0, m2 = 0;
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const SeedTruth& tr = truth.at(t.points[i].frame);
    EXPECT_DOUBLE_EQ(t.t_s[i], t.points[i].frame / kFps);
    px2 += std::pow(t.points[i].det.x_px - tr.centroid_x_px, 2) +
           std::pow(t.points[i].det.y_px - tr.centroid_y_px, 2);
    m2 += std::pow(t.x_m[i] - tr.x_m, 2) + std::pow(t.y_m[i] - tr.y_m, 2);
  }
  const double n = static_cast<double>(t.points.size());
  EXPECT_LT(std::sqrt(px2 / n), 0.1);          // px
  EXPECT_LT(std::sqrt(m2 / n), 0.1 * kScale);  // the same in metres: calibration is exact
  // Launch state of the analytic flight: v(0) = (0.8, 0.3) m/s.
  ASSERT_TRUE(t.ballistic.valid) << t.ballistic.note;
  EXPECT_EQ(t.clean_points, static_cast<int>(t.points.size()));
  EXPECT_NEAR(t.ballistic.launch_speed_m_s, std::hypot(0.8, 0.3), 0.02);
  EXPECT_NEAR(t.ballistic.launch_angle_deg, std::atan2(0.3, 0.8) * 180 / std::acos(-1.0), 1.5);
}

// Issue 12: the acquisition search runs every acquire_every frames only; a seed launched between
// two searches is followed back through the kept frames, so its track starts at its launch frame
// as it does with a search on every frame (the old path) and with the old scalar scan kernel.
TEST(TrackVideo, SeedLaunchedBetweenAcquisitionsIsTrackedFromItsFirstFrame) {
  auto seed = [](double t0, double x0, double y0, double vx, double vy) {
    SyntheticSeed s;
    for (int i = 0; i <= 90; ++i) {
      const double t = t0 + i * 0.0005;
      s.t_s.push_back(t);
      s.x_m.push_back(x0 + vx * (t - t0));
      s.y_m.push_back(y0 + vy * (t - t0) - 4.9 * (t - t0) * (t - t0));
      s.vx_m_s.push_back(vx);
      s.vy_m_s.push_back(vy - 9.8 * (t - t0));
    }
    s.radius_m = 6e-4;
    s.thickness_m = 0;
    return s;
  };
  SyntheticCameraOptions co;
  co.width = 240, co.height = 128;
  co.scale_m_per_px = kScale;
  co.origin_px = kOrigin;
  co.fps = kFps;
  co.noise_sigma = 0.01;
  co.noise_seed = 5;
  // Seed 1 from frame 0; seed 2 launched at frame 13 (searches at 0, 8, 16, ...), seed 3 at
  // frame 66, so that the last search is the one on the last frame (79).
  SyntheticCamera cam(co,
                      {seed(-0.002, 0.004, 0.006, 0.8, 0.3), seed(0.0065, 0.030, 0.012, -0.6, 0.5),
                       seed(0.033, 0.010, 0.016, 0.7, -0.2)});
  std::vector<cv::Mat> frames;
  std::vector<SeedTruth> rows;
  for (long f = 0; f < 80; ++f) frames.push_back(cam.Render(f, &rows));
  std::map<int, long> first_visible;
  for (const SeedTruth& r : rows) {
    if (r.visible && !first_visible.count(r.seed)) first_visible[r.seed] = r.frame;
  }
  ASSERT_EQ(first_visible.size(), 3u);
  ASSERT_EQ(first_visible.at(2), 13);
  ASSERT_EQ(first_visible.at(3), 66);

  auto run = [&](int every, bool scalar) {
    MemorySource src(frames, 0);
    TrackingOptions o = Options();
    o.acquire_every = every;
    o.scalar_acquisition = scalar;
    return TrackVideo(src, o);
  };
  const TrackingResult fast = run(8, false), old_path = run(1, true), every_frame = run(1, false);
  ASSERT_EQ(fast.tracks.size(), 3u);
  std::vector<long> starts;
  for (const VideoTrack& t : fast.tracks) starts.push_back(t.points.front().frame);
  EXPECT_EQ(starts, (std::vector<long>{first_visible.at(1), 13, 66}));
  // The same points whatever the acquisition schedule. The look-back visits a late-found seed's
  // frames backwards, and the centroid fit starts from the track's previous point (centroid.h
  // DiscStart::warm) and stops at a step below a quarter of the centre's standard error, so its
  // points differ from the forward pass's by far less than that error (measured: up to
  // 1.4e-4 px, 0.026 sigma_px): a tenth of sigma_px. Forward passes agree exactly.
  for (const TrackingResult* ref : {&old_path, &every_frame}) {
    ASSERT_EQ(ref->tracks.size(), fast.tracks.size());
    for (std::size_t k = 0; k < fast.tracks.size(); ++k) {
      const VideoTrack &a = fast.tracks[k], &b = ref->tracks[k];
      const VideoTrack& c = every_frame.tracks[k];
      ASSERT_EQ(a.points.size(), b.points.size()) << "track " << k + 1;
      for (std::size_t i = 0; i < a.points.size(); ++i) {
        EXPECT_EQ(a.points[i].frame, b.points[i].frame);
        EXPECT_NEAR(a.points[i].det.x_px, b.points[i].det.x_px, 0.1 * a.points[i].det.sigma_px);
        EXPECT_NEAR(a.points[i].det.y_px, b.points[i].det.y_px, 0.1 * a.points[i].det.sigma_px);
        EXPECT_DOUBLE_EQ(b.points[i].det.x_px, c.points[i].det.x_px);
        EXPECT_DOUBLE_EQ(b.points[i].det.y_px, c.points[i].det.y_px);
      }
    }
  }
}

TEST(TrackVideo, ContainerRateIsUsedWithAWarningAndOriginFromTheFirstDetection) {
  std::vector<cv::Mat> frames;
  std::map<long, SeedTruth> truth;
  RenderFlight(&frames, &truth);
  MemorySource src(frames, 1000);
  TrackingOptions o = Options();
  o.fps = 0;
  o.origin_px.clear();
  const TrackingResult r = TrackVideo(src, o);
  EXPECT_EQ(r.fps, 1000);
  EXPECT_EQ(r.fps_source, FpsSource::kContainer);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0].rfind("TrackingOptions.fps = 0: using the container's 1000", 0), 0u)
      << r.warnings[0];
  ASSERT_EQ(r.tracks.size(), 1u);
  EXPECT_TRUE(r.origin_from_detection);
  const VideoTrack& t = r.tracks[0];
  EXPECT_EQ(r.calibration.origin_px.x, t.points[0].det.x_px);
  EXPECT_EQ(t.x_m[0], 0.0);
  EXPECT_EQ(t.y_m[0], 0.0);
  EXPECT_DOUBLE_EQ(t.t_s[1], t.points[1].frame / 1000.0);
}

TEST(TrackVideo, AnEmptySceneGivesNoTrackAndNoError) {
  std::vector<cv::Mat> frames;
  std::map<long, SeedTruth> truth;
  RenderFlight(&frames, &truth, /*draw_seed=*/false);
  MemorySource src(frames, 0);
  const TrackingResult r = TrackVideo(src, Options());
  EXPECT_EQ(r.frames, 80);
  EXPECT_TRUE(r.tracks.empty());
  EXPECT_GT(r.threshold, 0);
}

TEST(TrackVideo, BadOptionsNameTheField) {
  std::vector<cv::Mat> frames;
  std::map<long, SeedTruth> truth;
  RenderFlight(&frames, &truth);
  MemorySource src(frames, 0);
  struct Case {
    std::function<void(TrackingOptions*)> change;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](TrackingOptions* o) { o->gate_px = 0; }, "TrackingOptions.gate_px = 0: must be > 0"},
      {[](TrackingOptions* o) { o->polarity = "up"; }, "TrackingOptions.polarity = up"},
      {[](TrackingOptions* o) { o->min_length = 2; }, "TrackingOptions.min_length = 2"},
      {[](TrackingOptions* o) { o->last_frame = 3, o->first_frame = 5; },
       "TrackingOptions.last_frame = 3"},
      {[](TrackingOptions* o) { o->fps = 0; }, "TrackingOptions.fps = 0: memory stores no frame"},
      {[](TrackingOptions* o) {
         o->roi_px = {200, 0, 64, 64};
       },
       "TrackingOptions.roi_px = 200 0 64 64: must lie inside the 240x128 frame"},
  };
  for (const Case& c : cases) {
    TrackingOptions o = Options();
    c.change(&o);
    try {
      TrackVideo(src, o);
      ADD_FAILURE() << "accepted: " << c.message;
    } catch (const TrackingOptionError& e) {
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
    }
  }
}

TEST(TrackVideo, RenderedVideoFileThroughFrameSource) {
  TempDir dir;
  WriteTrajectory(dir / "traj.csv", -0.002, 0.042, 0.0005, [](double t, double* x, double* y) {
    *x = 0.004 + 0.8 * t;
    *y = 0.006 + 0.3 * t - 4.9 * t * t;
  });
  RenderOptions ro;
  ro.trajectories = {dir / "traj.csv"};
  ro.output = dir / "flight.mkv";
  ro.width = 240, ro.height = 128;
  ro.scale_m_per_px = kScale;
  ro.origin_px = {kOrigin.x, kOrigin.y};
  ro.fps = kFps;
  ro.frames = 80;
  ro.radius_m = 6e-4;
  ro.thickness_m = 0;
  RunRender(ro);
  const std::map<long, testing::TruthRow> truth = testing::ReadTruth(dir / "flight.truth.csv", 1);
  std::unique_ptr<FrameSource> src = FrameSource::Open(dir / "flight.mkv");
  const TrackingResult r = TrackVideo(*src, Options());
  EXPECT_EQ(r.frames, 80);
  ASSERT_EQ(r.tracks.size(), 1u);
  double s2 = 0;
  for (std::size_t i = 0; i < r.tracks[0].points.size(); ++i) {
    const testing::TruthRow& tr = truth.at(r.tracks[0].points[i].frame);
    s2 += std::pow(r.tracks[0].x_m[i] - tr.x_m, 2) + std::pow(r.tracks[0].y_m[i] - tr.y_m, 2);
  }
  EXPECT_LT(std::sqrt(s2 / r.tracks[0].points.size()), 0.1 * kScale);
}

}  // namespace
}  // namespace disc
