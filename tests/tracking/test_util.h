// Helpers of the tracking tests: analytic trajectories, truth and track tables; temporary folders
// and commands come from the project's one set of test helpers (tests/common/test_util.h).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "../common/test_util.h"
#include "apps/common/track_csv.h"
#include "tracking/frame_source.h"

namespace disc::testing {

// Frames held in memory (what a camera SDK or the Python module would hand over).
class MemorySource : public FrameSource {
 public:
  MemorySource(std::vector<cv::Mat> frames, double container_fps) : frames_(std::move(frames)) {
    info_.path = "memory";
    info_.size = frames_.at(0).size();
    info_.depth = frames_[0].depth();
    info_.channels = frames_[0].channels();
    info_.container_fps = container_fps;
  }
  bool Read(cv::Mat* frame) override {
    if (position_ >= static_cast<long>(frames_.size())) return false;
    *frame = frames_[position_++];
    return true;
  }
  bool Skip() override {
    if (position_ >= static_cast<long>(frames_.size())) return false;
    ++position_;
    return true;
  }
  void Rewind() override { position_ = 0; }

 private:
  std::vector<cv::Mat> frames_;
};

// Writes a trajectory CSV sampled every dt from `f(t) -> {x, y}` with velocities by central
// differences of f and an optional constant spin axis.
inline void WriteTrajectory(const std::string& path, double t0, double t1, double dt,
                            const std::function<void(double, double*, double*)>& f,
                            const std::vector<double>& n = {}) {
  TrackTable t;
  t.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s"};
  if (!n.empty()) t.columns.insert(t.columns.end(), {"nx", "ny", "nz"});
  const long count = std::lround((t1 - t0) / dt);
  for (long i = 0; i <= count; ++i) {
    const double ts = t0 + i * dt, h = 1e-6;
    double x, y, xa, ya, xb, yb;
    f(ts, &x, &y);
    f(ts + h, &xa, &ya);
    f(ts - h, &xb, &yb);
    std::vector<double> row = {ts, x, y, (xa - xb) / (2 * h), (ya - yb) / (2 * h)};
    if (!n.empty()) row.insert(row.end(), n.begin(), n.end());
    t.rows.push_back(row);
  }
  WriteTrackCsv(path, t);
}

// Truth rows of one seed keyed by frame.
struct TruthRow {
  double t_s, x_m, y_m, x_px, y_px, cx, cy, major, minor, angle;
  bool visible;
};
inline std::map<long, TruthRow> ReadTruth(const std::string& path, int seed) {
  const TrackTable t = ReadTrackCsv(path);
  std::map<long, TruthRow> out;
  auto col = [&](const char* c) { return t.Column(c); };
  for (const auto& r : t.rows) {
    if (std::lround(r[col("seed")]) != seed) continue;
    out[std::lround(r[col("frame")])] = {
        r[col("t_s")],           r[col("x_m")],           r[col("y_m")],
        r[col("x_px")],          r[col("y_px")],          r[col("centroid_x_px")],
        r[col("centroid_y_px")], r[col("semi_major_px")], r[col("semi_minor_px")],
        r[col("angle_deg")],     r[col("visible")] > 0.5};
  }
  return out;
}

// RMS distance between track points and the truth centroid of `seed`, over frames present in
// both; *matched receives the number of frames compared.
inline double CentroidRms(const TrackTable& track, const std::map<long, TruthRow>& truth,
                          int* matched, int quality_mask = -1) {
  const int cf = track.Column("frame"), cx = track.Column("x_px"), cy = track.Column("y_px");
  const int cq = track.Column("quality");
  double s = 0;
  int n = 0;
  for (const auto& r : track.rows) {
    if (quality_mask >= 0 && (static_cast<int>(r[cq]) & quality_mask)) continue;
    auto it = truth.find(std::lround(r[cf]));
    if (it == truth.end()) continue;
    const double dx = r[cx] - it->second.cx, dy = r[cy] - it->second.cy;
    s += dx * dx + dy * dy;
    ++n;
  }
  *matched = n;
  return n ? std::sqrt(s / n) : INFINITY;
}

}  // namespace disc::testing
