// disctrack on rendered videos with known truth (issue 5, "a test bed that tells the truth").
#include "apps/disctrack.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <sstream>

#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "apps/render.h"
#include "ballistic/ballistic.h"
#include "core/error.h"
#include "core/format.h"
#include "model/params.h"
#include "model/simulate.h"
#include "test_util.h"

namespace disc {
namespace {

using testing::CentroidRms;
using testing::ReadTruth;
using testing::TempDir;
using testing::WriteTrajectory;

std::vector<TrackTable> ReadTracks(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("track_", 0) == 0) files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  std::vector<TrackTable> out;
  for (const auto& f : files) {
    out.push_back(ReadTrackCsv(f));
    ValidateTrack(out.back(), 5);
  }
  return out;
}

// The moderate-noise test flight: a tilted 3 px disc on a parabola, 2 px per frame, 0.4 px blur.
RenderOptions ModerateFlight(const TempDir& dir, const std::string& output) {
  // From before frame 0 to after the last frame, so every exposure is complete.
  WriteTrajectory(dir / "traj.csv", -0.002, 0.062, 0.0005,
                  [](double t, double* x, double* y) {
                    *x = 0.004 + 0.8 * t;
                    *y = 0.008 + 0.3 * t - 4.9 * t * t;
                  },
                  {0.3, 0.2, std::sqrt(1 - 0.13)});
  RenderOptions o;
  o.trajectories = {dir / "traj.csv"};
  o.output = output;
  o.width = 320, o.height = 160;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {10, 140};
  o.fps = 2000;
  o.frames = 121;
  o.exposure_s = 2e-4;
  o.radius_m = 6e-4;
  o.thickness_m = 2e-4;
  o.background = 0.15;
  o.gradient = {2e-4, -1e-4};
  o.disc_level = 0.8;
  o.noise_sigma = 0.01;  // 2.55 grey levels; contrast 166 levels
  return o;
}

DisctrackOptions TrackOptions(const std::string& input, const std::string& out) {
  DisctrackOptions t;
  t.input = input;
  t.out_dir = out;
  t.fps = 2000;
  t.scale_m_per_px = 2e-4;
  t.origin_px = {10, 140};
  return t;
}

TEST(Disctrack, CentroidRmsAtModerateNoise) {
  TempDir dir;
  RunRender(ModerateFlight(dir, dir / "flight.mkv"));
  std::ostringstream out, err;
  const DisctrackResult r =
      RunDisctrack(TrackOptions(dir / "flight.mkv", dir / "tracks"), out, err);
  ASSERT_EQ(r.tracks, 1) << out.str() << err.str();
  const auto tracks = ReadTracks(dir / "tracks");
  ASSERT_EQ(tracks.size(), 1u);
  const auto truth = ReadTruth(dir / "flight.truth.csv", 1);
  int n = 0;
  const double rms = CentroidRms(tracks[0], truth, &n, -1);
  std::cout << "centroid RMS " << rms << " px over " << n << " frames\n";
  EXPECT_GE(n, 110);
  EXPECT_LE(rms, 0.05);
  // Metres agree with the truth through the calibration.
  const auto& row = tracks[0].rows[20];
  const auto& tr = truth.at(std::lround(row[0]));
  EXPECT_NEAR(row[tracks[0].Column("x_m")], tr.x_m, 2e-4 * 0.2);
  EXPECT_NEAR(row[tracks[0].Column("y_m")], tr.y_m, 2e-4 * 0.2);
  // The fitted ellipse shows the tilt: minor/major about |n_z| (plus thickness and blur).
  EXPECT_NEAR(row[tracks[0].Column("semi_major_px")], 3.0, 0.5);
  EXPECT_TRUE(std::filesystem::exists(dir / "tracks/qa.png"));
  EXPECT_EQ(tracks[0].Meta("fps_source"), "--fps");
}

}  // namespace
}  // namespace disc

namespace disc {
namespace {

// A simulated seed (vector model) rendered at 4000 frames/s; k_D from the tracked video agrees
// with k_D computed the same way from the true positions at the frame times.
TEST(Disctrack, DragCoefficientOfARenderedFlight) {
  TempDir dir;
  FlightSpec spec = Preset("ruellia");
  spec.model.disc.radius_m = 2e-3;  // 4 px at 0.5 mm/px
  spec.model.disc.thickness_m = 5e-4;
  spec.model.disc.mass_kg = 4e-7;  // k_D about 0.9 /m: drag comparable to gravity
  spec.launch.speed_m_s = 3.0;
  spec.launch.beta_rad = 25 * kDegToRad;
  spec.launch.height_m = 0;
  const double fps = 4000, t_end = 0.06;
  SampleRequest req;
  for (int i = 0; i <= 480; ++i) req.times_s.push_back(i / 8000.0);  // twice the frame rate
  req.include_landing = false;
  const FlightResult fr = Simulate(spec, IntegratorOptions{}, &req, true);
  ASSERT_GE(fr.trajectory.back().t_s, t_end - 1e-12);
  TrackTable traj;
  traj.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s", "nx", "ny", "nz"};
  double k_model = 0;
  for (const Sample& s : fr.trajectory) {
    traj.rows.push_back({s.t_s, s.r.x(), s.r.y(), s.v.x(), s.v.y(), s.n.x(), s.n.y(), s.n.z()});
    k_model += -s.drag.dot(s.v.normalized()) / (spec.model.disc.mass_kg * s.v.squaredNorm());
  }
  k_model /= static_cast<double>(fr.trajectory.size());
  traj.metadata = {{"radius_m", "0.002"}, {"thickness_m", "0.0005"}};
  WriteTrackCsv(dir / "seed.csv", traj);

  RenderOptions o;
  o.trajectories = {dir / "seed.csv"};
  o.output = dir / "seed.mkv";
  o.width = 384, o.height = 192;
  o.scale_m_per_px = 5e-4;
  o.origin_px = {16, 176};
  o.fps = fps;
  o.frames = 240;
  o.exposure_s = 1e-4;
  o.noise_sigma = 0.01;
  RunRender(o);

  DisctrackOptions t = TrackOptions(dir / "seed.mkv", dir / "tracks");
  t.fps = fps;
  t.scale_m_per_px = 5e-4;
  t.origin_px = {16, 176};
  t.mass_kg = spec.model.disc.mass_kg;
  t.radius_m = 2e-3;
  t.thickness_m = 5e-4;
  std::ostringstream out, err;
  t.json = true;
  const DisctrackResult r = RunDisctrack(t, out, err);
  ASSERT_EQ(r.tracks, 1) << out.str();
  const auto tracks = ReadTracks(dir / "tracks");
  const auto truth = ReadTruth(dir / "seed.truth.csv", 1);
  std::vector<double> tt, mt;
  std::vector<Eigen::Vector3d> tr_m, mr_m;
  for (const auto& row : tracks[0].rows) {
    if (row[tracks[0].Column("quality")] != 0) continue;
    const auto& tr = truth.at(std::lround(row[0]));
    tt.push_back(tr.t_s), tr_m.emplace_back(tr.x_m, tr.y_m, 0.0);
    mt.push_back(row[1]), mr_m.emplace_back(row[2], row[3], 0.0);
  }
  const BallisticEstimate k_truth = EstimateBallistic(tt, tr_m, false);
  const BallisticEstimate k_track = EstimateBallistic(mt, mr_m, false);
  ASSERT_TRUE(k_truth.valid && k_track.valid) << k_truth.note << " / " << k_track.note;
  std::cout << "k_D tracked " << k_track.k_d_per_m << " +- " << k_track.k_d_stderr_per_m
            << ", from truth " << k_truth.k_d_per_m << ", model force " << k_model
            << " (1/m); error " << 100 * (k_track.k_d_per_m / k_truth.k_d_per_m - 1) << " %\n";
  EXPECT_GE(tt.size(), 230u);
  EXPECT_NEAR(k_track.k_d_per_m / k_truth.k_d_per_m, 1.0, 0.02);
  EXPECT_NEAR(k_truth.k_d_per_m / k_model, 1.0, 0.02);
  EXPECT_NEAR(k_track.launch_speed_m_s, 3.0, 0.03);
  // The JSON summary reports the same numbers and C_D with the edge-on area.
  const std::string js = out.str();
  EXPECT_NE(js.find("\"k_d_per_m\""), std::string::npos);
  EXPECT_NE(js.find("\"c_d\""), std::string::npos);
  EXPECT_NE(js.find("2 r d"), std::string::npos);
}

TEST(Disctrack, TwoSeedsWhosePathsCross) {
  TempDir dir;
  WriteTrajectory(dir / "a.csv", 0, 0.05, 0.0005, [](double t, double* x, double* y) {
    *x = 0.006 + 1.0 * t;
    *y = 0.006 + 0.4 * t;
  });
  WriteTrajectory(dir / "b.csv", 0, 0.05, 0.0005, [](double t, double* x, double* y) {
    *x = 0.006 + 1.0 * t;
    *y = 0.026 - 0.4 * t;
  });
  RenderOptions o;
  o.trajectories = {dir / "a.csv", dir / "b.csv"};
  o.output = dir / "cross.mkv";
  o.width = 320, o.height = 160;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {10, 150};
  o.fps = 2000;
  o.radius_m = 6e-4;
  o.noise_sigma = 0.01;
  RunRender(o);
  DisctrackOptions t = TrackOptions(dir / "cross.mkv", dir / "tracks");
  t.origin_px = {10, 150};
  std::ostringstream out, err;
  const DisctrackResult r = RunDisctrack(t, out, err);
  ASSERT_EQ(r.tracks, 2) << out.str();
  const auto tracks = ReadTracks(dir / "tracks");
  for (int seed = 1; seed <= 2; ++seed) {
    const auto truth = ReadTruth(dir / "cross.truth.csv", seed);
    // Track numbering follows the first point; find the track that starts on this seed.
    const TrackTable* mine = nullptr;
    for (const auto& tr : tracks) {
      const auto& t0 = truth.at(std::lround(tr.rows[0][0]));
      if (std::hypot(tr.rows[0][4] - t0.cx, tr.rows[0][5] - t0.cy) < 1) mine = &tr;
    }
    ASSERT_NE(mine, nullptr) << "seed " << seed;
    // Identity kept through the crossing: every point lies on this seed, and the track spans it.
    double worst = 0;
    for (const auto& row : mine->rows) {
      const auto& tr = truth.at(std::lround(row[0]));
      worst = std::max(worst, std::hypot(row[4] - tr.cx, row[5] - tr.cy));
    }
    EXPECT_LT(worst, 1.0) << "seed " << seed;
    EXPECT_LE(mine->rows.front()[0], 1);
    EXPECT_GE(mine->rows.back()[0], 99);
    EXPECT_GE(mine->rows.size(), 85u);
    int n = 0;
    const double rms = CentroidRms(*mine, truth, &n, 2);
    std::cout << "crossing seed " << seed << ": " << mine->rows.size() << " points, RMS " << rms
              << " px (unmerged points)\n";
    EXPECT_LE(rms, 0.2);
  }
}

TEST(Disctrack, MissedFramesAreBridged) {
  TempDir dir;
  RenderOptions o = ModerateFlight(dir, dir / "gaps.mkv");
  o.drop_frames = {30, 31, 32, 33, 60};
  RunRender(o);
  std::ostringstream out, err;
  const DisctrackResult r = RunDisctrack(TrackOptions(dir / "gaps.mkv", dir / "tracks"), out, err);
  ASSERT_EQ(r.tracks, 1) << out.str();
  const auto tracks = ReadTracks(dir / "tracks");
  std::set<long> frames;
  for (const auto& row : tracks[0].rows) frames.insert(std::lround(row[0]));
  for (long f : {30L, 31L, 32L, 33L, 60L}) EXPECT_EQ(frames.count(f), 0u) << f;
  for (long f : {0L, 29L, 34L, 59L, 61L, 120L}) EXPECT_EQ(frames.count(f), 1u) << f;
  int n = 0;
  const double rms = CentroidRms(tracks[0], ReadTruth(dir / "gaps.truth.csv", 1), &n, -1);
  std::cout << "missed frames: one track of " << tracks[0].rows.size() << " points, RMS " << rms
            << " px\n";
  EXPECT_LE(rms, 0.05);
}

TEST(Disctrack, SixteenBitPngSequence) {
  TempDir dir;
  RenderOptions o = ModerateFlight(dir, dir / "seq/f_%05d.png");
  o.bit_depth = 16;
  o.frames = 60;
  RunRender(o);
  ASSERT_TRUE(std::filesystem::exists(dir / "seq/f_00059.png"));
  std::ostringstream out, err;
  DisctrackOptions t = TrackOptions(dir / "seq", dir / "tracks");  // the folder form
  const DisctrackResult r = RunDisctrack(t, out, err);
  ASSERT_EQ(r.tracks, 1) << out.str();
  const auto tracks = ReadTracks(dir / "tracks");
  double thr = 0;
  ASSERT_TRUE(ParseFiniteDouble(tracks[0].Meta("threshold"), &thr));
  EXPECT_GT(thr, 255);  // the 16-bit scale was kept, not reduced to 8 bit
  int n = 0;
  const double rms = CentroidRms(tracks[0], ReadTruth(dir / "seq/truth.csv", 1), &n, -1);
  std::cout << "16-bit PNG sequence: RMS " << rms << " px over " << n << " frames\n";
  EXPECT_LE(rms, 0.05);
  EXPECT_GE(n, 58);
  // The printf-pattern form reads the same frames.
  t.input = dir / "seq/f_%05d.png";
  t.out_dir = dir / "tracks2";
  EXPECT_EQ(RunDisctrack(t, out, err).frames, 60);
}

TEST(Disctrack, WrongContainerRateAndFpsOverride) {
  TempDir dir;
  RenderOptions o = ModerateFlight(dir, dir / "wrong.mkv");
  o.container_fps = 25;  // as a camera that stores a playback rate
  RunRender(o);
  std::ostringstream out, err;
  DisctrackOptions t = TrackOptions(dir / "wrong.mkv", dir / "tracks");
  t.json = true;
  RunDisctrack(t, out, err);
  auto tracks = ReadTracks(dir / "tracks");
  EXPECT_EQ(tracks[0].Meta("fps"), "2000");
  EXPECT_EQ(tracks[0].Meta("fps_source"), "--fps");
  EXPECT_EQ(tracks[0].Meta("container_fps"), "25");
  EXPECT_NEAR(tracks[0].rows[10][1], tracks[0].rows[10][0] / 2000.0, 1e-15);
  EXPECT_EQ(err.str(), "");
  EXPECT_NE(out.str().find("\"fps_source\": \"--fps\""), std::string::npos);
  // Launch speed hypot(0.8, 0.3) m/s with the right rate.
  EXPECT_NEAR(std::stod(out.str().substr(out.str().find("\"launch_speed_m_s\"") + 20)),
              std::hypot(0.8, 0.3), 0.01);
  // Without --fps the container's rate is used, recorded and warned about.
  t.fps = 0;
  t.out_dir = dir / "tracks_container";
  std::ostringstream out2, err2;
  const DisctrackResult r = RunDisctrack(t, out2, err2);
  EXPECT_EQ(r.fps, 25);
  EXPECT_EQ(r.fps_source, "container");
  EXPECT_NE(err2.str().find("warning"), std::string::npos);
  EXPECT_NE(err2.str().find("--fps"), std::string::npos);
  tracks = ReadTracks(dir / "tracks_container");
  EXPECT_EQ(tracks[0].Meta("fps_source"), "container");
}

TEST(Disctrack, DarkSeedOnTexturedBackgroundWithRoiAndCalibrationPoints) {
  TempDir dir;
  RenderOptions o = ModerateFlight(dir, dir / "dark.mkv");
  o.background = 0.7;
  o.disc_level = 0.2;
  o.texture = 0.05;
  RunRender(o);
  DisctrackOptions t = TrackOptions(dir / "dark.mkv", dir / "tracks");
  t.scale_m_per_px = 0;
  t.calib_points_px = {10, 10, 310, 10};
  t.calib_distance_m = 0.06;  // 300 px = 60 mm: 2e-4 m/px
  t.roi_px = {0, 0, 200, 160};
  std::ostringstream out, err;
  ASSERT_EQ(RunDisctrack(t, out, err).tracks, 1) << out.str();
  const auto tracks = ReadTracks(dir / "tracks");
  EXPECT_EQ(tracks[0].Meta("polarity"), "dark");
  double scale = 0;
  ASSERT_TRUE(ParseFiniteDouble(tracks[0].Meta("scale_m_per_px"), &scale));
  EXPECT_NEAR(scale, 2e-4, 1e-15);
  // The ROI ends the track where the seed leaves it (x = 200 px); its last points are flagged.
  EXPECT_LT(tracks[0].rows.back()[4], 200);
  EXPECT_GT(tracks[0].rows.back()[4], 190);
  int n = 0;
  // Looser than the uniform case: the disc hides the texture, so the background-subtracted
  // weights vary across the blob by the texture's amplitude (5 % of full scale).
  EXPECT_LE(CentroidRms(tracks[0], ReadTruth(dir / "dark.truth.csv", 1), &n, 1), 0.1);
}

}  // namespace
}  // namespace disc

namespace disc {
namespace {

// Uncompressed grey video read as raw packets gives exactly the tracks of FFmpeg's decoding.
TEST(Disctrack, RawPacketReaderMatchesDecoding) {
  TempDir dir;
  RenderOptions o = ModerateFlight(dir, dir / "raw.mkv");
  o.codec = "raw";
  RunRender(o);
  std::ostringstream out, err;
  DisctrackOptions fast = TrackOptions(dir / "raw.mkv", dir / "fast");
  DisctrackOptions slow = TrackOptions(dir / "raw.mkv", dir / "slow");
  slow.raw_fast_path = false;
  ASSERT_EQ(RunDisctrack(fast, out, err).tracks, 1);
  ASSERT_EQ(RunDisctrack(slow, out, err).tracks, 1);
  const auto a = ReadTracks(dir / "fast"), b = ReadTracks(dir / "slow");
  EXPECT_NE(a[0].Meta("reader").find("raw packets"), std::string::npos) << a[0].Meta("reader");
  EXPECT_EQ(b[0].Meta("reader").find("raw packets"), std::string::npos) << b[0].Meta("reader");
  ASSERT_EQ(a[0].rows.size(), b[0].rows.size());
  for (std::size_t i = 0; i < a[0].rows.size(); ++i) EXPECT_EQ(a[0].rows[i], b[0].rows[i]) << i;
}

}  // namespace
}  // namespace disc

namespace disc {
namespace {

// Frame range, rotated axes and the first-detection origin, on the moderate flight.
TEST(Disctrack, FrameRangeRotationAndFirstDetectionOrigin) {
  TempDir dir;
  RunRender(ModerateFlight(dir, dir / "flight.mkv"));
  DisctrackOptions t = TrackOptions(dir / "flight.mkv", dir / "tracks");
  t.first_frame = 20;
  t.last_frame = 80;
  t.origin_px.clear();  // the first detection
  t.rotation_deg = 90;  // lab +x points up the image
  std::ostringstream out, err;
  const DisctrackResult r = RunDisctrack(t, out, err);
  ASSERT_EQ(r.tracks, 1);
  EXPECT_EQ(r.frames, 61);
  const auto tracks = ReadTracks(dir / "tracks");
  const auto& rows = tracks[0].rows;
  EXPECT_EQ(rows.front()[0], 20);
  EXPECT_EQ(rows.back()[0], 80);
  EXPECT_EQ(rows.front()[2], 0);  // origin at the first detection
  EXPECT_EQ(rows.front()[3], 0);
  // With lab x up the image, lab y points to image left: x_m = -(dy_px) s, y_m = -(dx_px) s.
  const auto& last = rows.back();
  EXPECT_NEAR(last[2], -(last[5] - rows.front()[5]) * 2e-4, 1e-12);
  EXPECT_NEAR(last[3], -(last[4] - rows.front()[4]) * 2e-4, 1e-12);
  EXPECT_NE(tracks[0].Meta("origin_source").find("first detection"), std::string::npos);
  // The annotated video has one frame per analysed frame.
  t.qa_video = dir / "qa/annotated.mkv";
  t.out_dir = dir / "tracks_video";
  RunDisctrack(t, out, err);
  cv::VideoCapture cap(t.qa_video, cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened());
  cv::Mat f;
  int n = 0;
  while (cap.read(f)) ++n;
  EXPECT_EQ(n, 61);
}

}  // namespace
}  // namespace disc

namespace disc {
namespace {

// Two seeds leaving one point together (issue 14): both tracks start at frame 0; their points in
// the joint blob are flagged merged and resolved (tracking/burst.h) to within 1 px of each seed,
// and each seed has its own clean track once they separate. The burst's origin is reported.
TEST(Disctrack, SeedsLaunchedTogetherSplit) {
  TempDir dir;
  WriteTrajectory(dir / "a.csv", -0.001, 0.05, 0.0005, [](double t, double* x, double* y) {
    *x = 0.004 + 1.0 * t;
    *y = 0.01 + 0.30 * t;
  });
  WriteTrajectory(dir / "b.csv", -0.001, 0.05, 0.0005, [](double t, double* x, double* y) {
    *x = 0.004 + 1.0 * t;
    *y = 0.01 - 0.05 * t;
  });
  RenderOptions o;
  o.trajectories = {dir / "a.csv", dir / "b.csv"};
  o.output = dir / "split.mkv";
  o.width = 320, o.height = 160;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {10, 150};
  o.fps = 2000;
  o.frames = 100;
  o.radius_m = 6e-4;
  o.noise_sigma = 0.01;
  RunRender(o);
  DisctrackOptions t = TrackOptions(dir / "split.mkv", dir / "tracks");
  t.origin_px = {10, 150};
  t.json = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunDisctrack(t, out, err).tracks, 2) << out.str();
  const auto tracks = ReadTracks(dir / "tracks");
  // Both tracks start at the launch; the joint frames are flagged merged, the separated ones not.
  long split = 0;
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(tracks[k].rows.front()[0], 0) << k;
    EXPECT_EQ(static_cast<int>(tracks[k].rows.front()[11]) & 2, 2) << k;
    long last_merged = -1;
    for (const auto& row : tracks[k].rows) {
      if (static_cast<int>(row[11]) & 2) {
        last_merged = std::lround(row[0]);
        const auto tr1 = ReadTruth(dir / "split.truth.csv", 1).at(last_merged);
        const auto tr2 = ReadTruth(dir / "split.truth.csv", 2).at(last_merged);
        EXPECT_LT(std::min(std::hypot(row[4] - tr1.cx, row[5] - tr1.cy),
                           std::hypot(row[4] - tr2.cx, row[5] - tr2.cy)),
                  1.0)
            << "track " << k + 1 << " frame " << last_merged;
      }
    }
    split = std::max(split, last_merged + 1);
    EXPECT_EQ(tracks[k].Meta("burst_origin_px").empty(), false) << k;
  }
  EXPECT_GT(split, 3);
  EXPECT_LT(split, 20);
  const nlohmann::json js = nlohmann::json::parse(out.str());
  ASSERT_EQ(js.at("bursts").size(), 1u);
  EXPECT_EQ(js["bursts"][0]["tracks"].size(), 2u);
  // Launched from (0.004, 0.01) m at t = 0 (the lab origin is the renderer's).
  EXPECT_NEAR(js["bursts"][0]["origin_m"][0].get<double>(), 0.004, 2e-4);
  EXPECT_NEAR(js["bursts"][0]["origin_m"][1].get<double>(), 0.01, 2e-4);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(tracks[k].rows.back()[0], 99);
    // After the split each track stays on one seed.
    double worst = 0;
    for (const auto& row : tracks[k].rows) {
      if (row[0] <= split + 1) continue;
      double best = 1e9;
      for (int seed = 1; seed <= 2; ++seed) {
        const auto tr = ReadTruth(dir / "split.truth.csv", seed).at(std::lround(row[0]));
        best = std::min(best, std::hypot(row[4] - tr.cx, row[5] - tr.cy));
      }
      worst = std::max(worst, best);
    }
    EXPECT_LT(worst, 0.3) << k;
  }
}

// ---- Issue 9: bare runs, calibration files, batches, metadata for discfit, loud warnings ----

struct ExeResult {
  int code = -1;
  std::string out, err;
};

ExeResult RunDisctrackExe(const TempDir& dir, const std::string& args) {
  const std::string o = dir / "stdout.txt", e = dir / "stderr.txt";
  const int status =
      std::system((std::string(DISCTRACK_EXE) + " " + args + " > " + o + " 2> " + e).c_str());
  ExeResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  const auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  r.out = slurp(o);
  r.err = slurp(e);
  return r;
}

// Rows of summary.csv (after the # lines and the header), split at commas outside quotes.
std::vector<std::vector<std::string>> SummaryRows(const std::string& path,
                                                  std::vector<std::string>* header) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  bool have_header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f(1);
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (c == '"') {
        if (quoted && i + 1 < line.size() && line[i + 1] == '"') {
          f.back() += '"';
          ++i;
        } else {
          quoted = !quoted;
        }
      } else if (c == ',' && !quoted) {
        f.emplace_back();
      } else {
        f.back() += c;
      }
    }
    if (!have_header) {
      *header = f;
      have_header = true;
    } else {
      rows.push_back(f);
    }
  }
  return rows;
}

std::string Cell(const std::vector<std::string>& header, const std::vector<std::string>& row,
                 const std::string& col) {
  for (std::size_t j = 0; j < header.size(); ++j) {
    if (header[j] == col) return j < row.size() ? row[j] : "(short row)";
  }
  return "(no column " + col + ")";
}

// A small fast flight (128x64 px, 60 frames at 2000 frames/s), stored with `container_fps`.
void RenderSmallFlight(const TempDir& dir, const std::string& output, double vx,
                       double container_fps = 0) {
  const std::string traj = output + ".traj.csv";
  WriteTrajectory(traj, -0.001, 0.031, 0.0005, [vx](double t, double* x, double* y) {
    *x = 0.002 + vx * t;
    *y = 0.008 + 0.2 * t - 4.9 * t * t;
  });
  RenderOptions o;
  o.trajectories = {traj};
  o.output = output;
  o.width = 128, o.height = 64;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {4, 56};
  o.fps = 2000;
  o.container_fps = container_fps;
  o.frames = 60;
  o.radius_m = 6e-4;
  o.noise_sigma = 0.01;
  RunRender(o);
  (void)dir;
}

TEST(DisctrackIssue9, BareVideoTracksInPixelsAndSaysWhatMetresNeed) {
  TempDir dir;
  RenderSmallFlight(dir, dir / "v.mkv", 0.6);
  const ExeResult r = RunDisctrackExe(
      dir, "'" + (dir / "v.mkv").string() + "' -o '" + (dir / "out").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  // Said in the summary itself, not only on stderr.
  EXPECT_NE(r.out.find("uncalibrated"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("k_D and k_M need --scale"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--calib-points"), std::string::npos) << r.out;
  const TrackTable t = ReadTrackCsv(dir / "out/track_001.csv");
  EXPECT_TRUE(t.HasColumn("x_px") && t.HasColumn("y_px") && t.HasColumn("t_s"));
  EXPECT_FALSE(t.HasColumn("x_m")) << "pixel tracks must not carry metre columns";
  EXPECT_EQ(t.Meta("calibration"), "none (pixels only)");
  EXPECT_NE(t.Meta("units").find("pixels"), std::string::npos);
  EXPECT_GE(t.rows.size(), 50u);
  std::vector<std::string> h;
  const auto rows = SummaryRows(dir / "out/summary.csv", &h);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_NE(Cell(h, rows[0], "flags").find("uncalibrated"), std::string::npos);
  EXPECT_EQ(Cell(h, rows[0], keys::kKD), "");
}

TEST(DisctrackIssue9, CalibrationFileActsAsTheOptionsAndRejectsUnknownKeys) {
  TempDir dir;
  RenderSmallFlight(dir, dir / "v.mkv", 0.6);
  {
    std::ofstream f(dir / "camera.toml");
    f << "# camera A, lens 2\nscale = 2e-4\norigin = [4, 56]\nrotation-deg = 0\nfps = 2000\n";
  }
  const ExeResult r = RunDisctrackExe(dir, "'" + (dir / "v.mkv").string() + "' -q --calibration '" +
                                               (dir / "camera.toml").string() + "' -o '" +
                                               (dir / "out").string() + "' --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const TrackTable t = ReadTrackCsv(dir / "out/track_001.csv");
  EXPECT_EQ(std::stod(t.Meta("scale_m_per_px")), 2e-4);
  EXPECT_EQ(t.Meta("fps"), "2000");
  EXPECT_EQ(t.Meta("fps_source"), "--fps");
  EXPECT_EQ(t.Meta("origin_px"), "4 56");
  EXPECT_TRUE(t.HasColumn("x_m"));
  const nlohmann::json js = nlohmann::json::parse(r.out);
  EXPECT_NEAR(js["tracks"][0][keys::kLaunchSpeed].get<double>(), std::hypot(0.6, 0.2), 0.02);
  // -q: no progress line; the rate came from the file, so no frame-rate warning.
  EXPECT_EQ(r.err.find("video 1 of 1"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("frame rate"), std::string::npos) << r.err;
  // An unknown key is a usage error naming it; nothing is written.
  {
    std::ofstream f(dir / "bad.toml");
    f << "scale = 2e-4\nfocal-length = 35\n";
  }
  const ExeResult bad = RunDisctrackExe(dir, "'" + (dir / "v.mkv").string() + "' --calibration '" +
                                                 (dir / "bad.toml").string() + "' -o '" +
                                                 (dir / "out_bad").string() + "'");
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_NE(bad.err.find("unknown key 'focal-length'"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out_bad"));
}

TEST(DisctrackIssue9, BatchGivesAFolderPerVideoAndOneSummaryWithMorphologyForDiscfit) {
  TempDir dir;
  std::filesystem::create_directories(dir.path() / "videos");
  const double vx[] = {0.4, 0.6, 0.8};
  const char* names[] = {"seed_a", "seed_b", "seed_c"};
  for (int i = 0; i < 3; ++i) {
    RenderSmallFlight(dir, dir / (std::string("videos/") + names[i] + ".mkv"), vx[i]);
  }
  DisctrackOptions o;
  o.inputs = {dir / "videos"};  // a folder of videos
  o.out_dir = dir / "tracks";
  o.fps = 2000;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {4, 56};
  o.mass_kg = 1.7e-6, o.radius_m = 1.25e-3, o.thickness_m = 4.6e-4;
  o.spin_hz = 1000;
  o.json = true;
  o.progress = 1;
  o.command_line = "disctrack videos/";
  std::ostringstream out, err;
  const DisctrackResult r = RunDisctrack(o, out, err);
  EXPECT_TRUE(r.batch);
  EXPECT_EQ(r.videos, 3);
  EXPECT_EQ(r.failed, 0);
  EXPECT_EQ(r.tracks, 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NE(err.str().find("video " + std::to_string(i + 1) + " of 3 (" + names[i] + ".mkv)"),
              std::string::npos)
        << err.str();
    const std::string folder = dir / (std::string("tracks/") + names[i]);
    const TrackTable t = ReadTrackCsv(folder + "/track_001.csv");
    EXPECT_TRUE(std::filesystem::exists(folder + "/qa.png"));
    EXPECT_FALSE(std::filesystem::exists(folder + "/track_002.csv"));
    // Morphology and spin reach discfit through the metadata, under the JSON key names.
    EXPECT_EQ(t.Meta(keys::kMass), "1.7e-06");
    EXPECT_EQ(t.Meta(keys::kRadius), "0.00125");
    EXPECT_EQ(t.Meta(keys::kThickness), "0.00046");
    EXPECT_EQ(t.Meta(keys::kSpin), "1000");
  }
  EXPECT_NE(err.str().find("frames/s"), std::string::npos);
  std::vector<std::string> h;
  const auto rows = SummaryRows(dir / "tracks/summary.csv", &h);
  EXPECT_EQ(h, SummaryCsvColumns());
  ASSERT_EQ(rows.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NE(Cell(h, rows[i], "source").find(names[i]), std::string::npos);
    EXPECT_EQ(Cell(h, rows[i], "track"), "1");
    EXPECT_GE(std::stoi(Cell(h, rows[i], "points")), 50);
    EXPECT_NEAR(std::stod(Cell(h, rows[i], keys::kLaunchSpeed)), std::hypot(vx[i], 0.2), 0.02);
    EXPECT_NEAR(std::stod(Cell(h, rows[i], keys::kBeta0)),
                std::atan2(0.2, vx[i]) * 180 / 3.141592653589793, 2.0);
    EXPECT_FALSE(Cell(h, rows[i], keys::kKDStderr).empty());
    EXPECT_FALSE(Cell(h, rows[i], keys::kCD).empty());  // morphology known: C_D from k_D
    EXPECT_FALSE(Cell(h, rows[i], keys::kCMStderr).empty());
  }
  const nlohmann::json js = nlohmann::json::parse(out.str());
  EXPECT_EQ(js["videos"].size(), 3u);
  EXPECT_EQ(js["videos_failed"], 0);
  // Listing the videos gives the same layout; a missing one is named before anything is written.
  o.inputs = {dir / "videos/seed_a.mkv", dir / "videos/missing.mkv"};
  o.out_dir = dir / "tracks2";
  std::ostringstream out2, err2;
  EXPECT_THROW(RunDisctrack(o, out2, err2), VideoError);
  EXPECT_FALSE(std::filesystem::exists(dir / "tracks2"));
}

TEST(DisctrackIssue9, ContainerRateIsNamedWithTheSpeedsItImpliesAndNegativeDragIsFlagged) {
  TempDir dir;
  // A 2000 frames/s flight stored at 1000 frames/s: every speed halves, gravity looks like g/4.
  RenderSmallFlight(dir, dir / "v.mkv", 0.6, 1000);
  DisctrackOptions o;
  o.input = dir / "v.mkv";
  o.out_dir = dir / "out";
  o.scale_m_per_px = 2e-4;
  o.origin_px = {4, 56};
  o.json = true;
  std::ostringstream out, err;
  RunDisctrack(o, out, err);
  const nlohmann::json js = nlohmann::json::parse(out.str());
  ASSERT_GE(js["warnings"].size(), 1u) << js.dump(2);
  std::string all;
  for (const auto& w : js["warnings"]) all += w.get<std::string>() + "\n";
  EXPECT_NE(all.find("container's 1000 frames/s"), std::string::npos) << all;
  const double v = js["tracks"][0][keys::kLaunchSpeed].get<double>();
  EXPECT_NEAR(v, std::hypot(0.6, 0.2) / 2, 0.02);
  EXPECT_NE(all.find("implies launch speeds of " + FormatSig(v, 3) + " m/s"), std::string::npos)
      << all;
  // Upward residual acceleration reads as a push forward: k_D < 0, flagged in every output.
  EXPECT_LT(js["tracks"][0][keys::kKD].get<double>(), 0);
  const auto& flags = js["tracks"][0]["flags"];
  EXPECT_NE(std::find(flags.begin(), flags.end(), "negative_k_d"), flags.end()) << flags;
  EXPECT_NE(std::find(flags.begin(), flags.end(), "fps_from_container"), flags.end()) << flags;
  EXPECT_NE(all.find("negative k_D"), std::string::npos) << all;
  std::vector<std::string> h;
  const auto rows = SummaryRows(dir / "out/summary.csv", &h);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_NE(Cell(h, rows[0], "flags").find("negative_k_d"), std::string::npos);
  EXPECT_NE(Cell(h, rows[0], "warnings").find("1000 frames/s"), std::string::npos);
  // The text summary says it too.
  o.json = false;
  std::ostringstream text, err2;
  RunDisctrack(o, text, err2);
  EXPECT_NE(text.str().find("disctrack: warning: track 1: negative k_D"), std::string::npos)
      << text.str();
  EXPECT_NE(text.str().find("container's 1000 frames/s"), std::string::npos) << text.str();
}

// A point mass with constant k_D and k_M (drag along -V, Magnus across V, counter-clockwise):
// dv/dt = -g y - k_D |v| v + k_M |v| (z x v), integrated with RK4 steps of 10 us and written as a
// trajectory for the renderer, from before frame 0 to after the last frame.
void WriteConstantKFlight(const std::string& path, double speed, double angle_deg, double k_d,
                          double k_m) {
  TrackTable t;
  t.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s"};
  // State x, y, vx, vy (plain arrays: GCC 12 warns falsely on small Eigen vectors here).
  using State = std::array<double, 4>;
  const auto deriv = [&](const State& u) {
    const double vv = std::hypot(u[2], u[3]);
    return State{u[2], u[3], -k_d * vv * u[2] - k_m * vv * u[3],
                 -9.81 - k_d * vv * u[3] + k_m * vv * u[2]};
  };
  const auto axpy = [](const State& u, double h, const State& d) {
    return State{u[0] + h * d[0], u[1] + h * d[1], u[2] + h * d[2], u[3] + h * d[3]};
  };
  const double h = 1e-5;
  State u = {0.02, 0.02, speed * std::cos(angle_deg * kDegToRad),
             speed * std::sin(angle_deg * kDegToRad)};
  // Start 2 ms before t = 0: RK4 backwards (a negative step) from the launch state.
  for (int k = 0; k < 200; ++k) {
    const State d1 = deriv(u), d2 = deriv(axpy(u, -0.5 * h, d1)), d3 = deriv(axpy(u, -0.5 * h, d2)),
                d4 = deriv(axpy(u, -h, d3));
    for (int j = 0; j < 4; ++j) u[j] -= h / 6 * (d1[j] + 2 * d2[j] + 2 * d3[j] + d4[j]);
  }
  for (int k = 0; k <= 6600; ++k) {  // -2 ms .. 64 ms
    if (k % 5 == 0) t.rows.push_back({-0.002 + k * h, u[0], u[1], u[2], u[3]});
    const State d1 = deriv(u), d2 = deriv(axpy(u, 0.5 * h, d1)), d3 = deriv(axpy(u, 0.5 * h, d2)),
                d4 = deriv(axpy(u, h, d3));
    for (int j = 0; j < 4; ++j) u[j] += h / 6 * (d1[j] + 2 * d2[j] + 2 * d3[j] + d4[j]);
  }
  WriteTrackCsv(path, t);
}

// The architecture issue's acceptance test of the one ballistic estimator: two seeds flying with
// constant k_D and k_M, rendered at discsim render's default noise, blur-free exposure and
// background; disctrack reports k_D within 2 % and k_M within 5 % of the truth (the windowed
// estimator it replaced gave k_M 14 % low on such a video), and the same numbers as the
// estimator run on the track CSV that discfit reads.
TEST(Disctrack, ConstantKFlightsGiveKWithinTwoAndFivePercent) {
  TempDir dir;
  struct Seed {
    double speed, angle_deg, k_d, k_m;
  };
  const Seed seeds[2] = {{10, 40, 0.12, 0.035}, {9, 55, 0.10, 0.020}};
  RenderOptions o;
  for (int i = 0; i < 2; ++i) {
    const std::string p = dir / ("seed" + std::to_string(i + 1) + ".csv");
    WriteConstantKFlight(p, seeds[i].speed, seeds[i].angle_deg, seeds[i].k_d, seeds[i].k_m);
    o.trajectories.push_back(p);
  }
  o.output = dir / "seeds.mkv";
  o.width = 1100, o.height = 560;
  o.scale_m_per_px = 6e-4;
  o.origin_px = {20, 540};
  o.fps = 2000;
  o.frames = 121;
  RunRender(o);  // default noise, background, disc level and size
  DisctrackOptions t = TrackOptions(dir / "seeds.mkv", dir / "tracks");
  t.fps = 2000;
  t.scale_m_per_px = 6e-4;
  t.origin_px = {20, 540};
  t.json = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunDisctrack(t, out, err).tracks, 2) << out.str() << err.str();
  const nlohmann::json js = nlohmann::json::parse(out.str());
  const auto tracks = ReadTracks(dir / "tracks");
  ASSERT_EQ(tracks.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const nlohmann::json& jt = js.at("tracks").at(i);
    // Tracks are numbered by first frame; both start at frame 0: tell them by launch angle.
    const double angle = jt.at("beta0_deg").get<double>();
    const Seed& s = std::abs(angle - seeds[0].angle_deg) < 5 ? seeds[0] : seeds[1];
    const double k_d = jt.at("k_d_per_m").get<double>(), k_m = jt.at("k_m_per_m").get<double>();
    std::printf(
        "seed at %.1f deg: k_D %.5f (truth %.3f, %+.2f %%), k_M %.5f (truth %.3f, %+.2f %%)\n",
        angle, k_d, s.k_d, 100 * (k_d / s.k_d - 1), k_m, s.k_m, 100 * (k_m / s.k_m - 1));
    EXPECT_NEAR(k_d / s.k_d, 1.0, 0.02);
    EXPECT_NEAR(k_m / s.k_m, 1.0, 0.05);
    // The estimator on the written track (what discfit's ballistic route reads) agrees.
    std::vector<double> ts;
    std::vector<Eigen::Vector3d> rs;
    const TrackTable& tt = tracks[jt.at("id").get<int>() - 1];
    for (const auto& row : tt.rows) {
      if (row[tt.Column("quality")] != 0) continue;
      ts.push_back(row[tt.Column("t_s")]);
      rs.emplace_back(row[tt.Column("x_m")], row[tt.Column("y_m")], 0.0);
    }
    const BallisticEstimate b = EstimateBallistic(ts, rs, false);
    EXPECT_NEAR(b.k_d_per_m, k_d, 1e-9 * std::abs(k_d));
    EXPECT_NEAR(b.k_m_per_m, k_m, 1e-9 * std::abs(k_m));
  }
}

}  // namespace
}  // namespace disc

namespace disc {
namespace {

// Issue 14 through the CLI path: three seeds leave (0.02, 0.02) m together at t = 4.2 ms (frame
// 8.4), 10-12 m/s, 36-58 deg apart by 11 deg, with exposure blur. Every track CSV starts at its
// seed's first frame (within 1), its merged-frame rows carry quality bit 2 and a larger sigma_px
// than its separated rows, and the burst's origin is in the JSON and the tracks' metadata. With
// --no-bursts (DisctrackOptions.bursts = false) the launch is missing.
TEST(Disctrack, BurstOfThreeSeedsStartsAtTheLaunchAndReportsItsOrigin) {
  TempDir dir;
  const double t_launch = 0.0042, x0 = 0.02, y0 = 0.02, scale = 6e-4;
  const double speeds[3] = {10, 12, 11}, angles[3] = {36, 47, 58};
  RenderOptions o;
  for (int i = 0; i < 3; ++i) {
    const std::string p = dir / ("seed" + std::to_string(i + 1) + ".csv");
    const double vx = speeds[i] * std::cos(angles[i] * kDegToRad),
                 vy = speeds[i] * std::sin(angles[i] * kDegToRad);
    // Nothing before the launch: the renderer draws a seed within its trajectory's times only.
    WriteTrajectory(p, t_launch, 0.04, 0.00005, [&](double t, double* x, double* y) {
      const double u = t - t_launch;
      *x = x0 + vx * u;
      *y = y0 + vy * u - 4.9 * u * u;
    });
    o.trajectories.push_back(p);
  }
  o.output = dir / "burst.mkv";
  o.width = 640, o.height = 400;
  o.scale_m_per_px = scale;
  o.origin_px = {20, 380};
  o.fps = 2000;
  o.frames = 60;
  o.exposure_s = 1e-4;
  RunRender(o);  // default noise, background, disc level and size
  std::map<int, long> first_true;
  for (int seed = 1; seed <= 3; ++seed) {
    for (const auto& [f, row] : ReadTruth(dir / "burst.truth.csv", seed)) {
      if (row.visible) {
        first_true[seed] = f;
        break;
      }
    }
    ASSERT_EQ(first_true.count(seed), 1u) << seed;
  }

  DisctrackOptions t = TrackOptions(dir / "burst.mkv", dir / "tracks");
  t.scale_m_per_px = scale;
  t.origin_px = {20, 380};
  t.json = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunDisctrack(t, out, err).tracks, 3) << out.str() << err.str();
  const auto tracks = ReadTracks(dir / "tracks");
  ASSERT_EQ(tracks.size(), 3u);
  std::set<int> seeds_seen;
  for (const TrackTable& tt : tracks) {
    const std::size_t c_frame = tt.Column("frame"), c_x = tt.Column("x_px"),
                      c_y = tt.Column("y_px"), c_q = tt.Column("quality"),
                      c_s = tt.Column("sigma_px");
    // The seed of this track: the nearest at its last row.
    const auto& last = tt.rows.back();
    int seed = 0;
    double best = 1e9;
    for (int s = 1; s <= 3; ++s) {
      const auto tr = ReadTruth(dir / "burst.truth.csv", s).at(std::lround(last[c_frame]));
      const double d = std::hypot(last[c_x] - tr.cx, last[c_y] - tr.cy);
      if (d < best) best = d, seed = s;
    }
    ASSERT_LT(best, 1.0);
    seeds_seen.insert(seed);
    const long first = std::lround(tt.rows.front()[c_frame]);
    std::vector<double> clean, merged;
    for (const auto& row : tt.rows) {
      const int q = static_cast<int>(row[c_q]);
      if (q & 2) {
        merged.push_back(row[c_s]);
      } else if (q == 0) {
        clean.push_back(row[c_s]);
      }
    }
    ASSERT_FALSE(merged.empty()) << "seed " << seed;
    ASSERT_FALSE(clean.empty()) << "seed " << seed;
    const double clean_max = *std::max_element(clean.begin(), clean.end());
    const double merged_min = *std::min_element(merged.begin(), merged.end());
    std::printf(
        "burst seed %d: track starts at frame %ld (truth %ld), %zu merged rows with sigma_px >= "
        "%.3f, %zu clean rows with sigma_px <= %.3f\n",
        seed, first, first_true[seed], merged.size(), merged_min, clean.size(), clean_max);
    EXPECT_LE(std::abs(first - first_true[seed]), 1) << "seed " << seed;
    // The first row is inside the joint blob: flagged.
    EXPECT_EQ(static_cast<int>(tt.rows.front()[c_q]) & 2, 2) << "seed " << seed;
    EXPECT_GT(merged_min, clean_max) << "seed " << seed;
    EXPECT_FALSE(tt.Meta("burst").empty());
    EXPECT_FALSE(tt.Meta("burst_origin_m").empty());
  }
  EXPECT_EQ(seeds_seen.size(), 3u);
  const nlohmann::json js = nlohmann::json::parse(out.str());
  ASSERT_EQ(js.at("bursts").size(), 1u);
  const nlohmann::json& b = js["bursts"][0];
  EXPECT_EQ(b.at("tracks").size(), 3u);
  std::printf("burst origin (%.5f, %.5f) m at t = %.5f s (truth (%.3f, %.3f) m at %.4f s)\n",
              b["origin_m"][0].get<double>(), b["origin_m"][1].get<double>(),
              b["launch_t_s"].get<double>(), x0, y0, t_launch);
  EXPECT_NEAR(b["origin_m"][0].get<double>(), x0, scale);  // within a pixel
  EXPECT_NEAR(b["origin_m"][1].get<double>(), y0, scale);
  EXPECT_NEAR(b["launch_t_s"].get<double>(), t_launch, 1.0 / 2000);  // within a frame

  // Without the burst handling the tracks start where the seeds separate.
  t.bursts = false;
  t.out_dir = dir / "plain";
  std::ostringstream out2, err2;
  RunDisctrack(t, out2, err2);
  const nlohmann::json js2 = nlohmann::json::parse(out2.str());
  EXPECT_TRUE(js2.at("bursts").empty());
  long latest_late = 0;
  for (const TrackTable& tt : ReadTracks(dir / "plain")) {
    const long first = std::lround(tt.rows.front()[tt.Column("frame")]);
    latest_late = std::max(latest_late, first - first_true[1]);
  }
  std::printf("without burst handling: latest track starts %ld frames after the launch\n",
              latest_late);
  EXPECT_GE(latest_late, 2);
}

}  // namespace
}  // namespace disc
