#include "tracking/linker.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

#include "core/error.h"
#include "core/robust.h"

namespace disc {
namespace {

// Least-squares polynomials (degree 1 or 2) through (s_i, x_i) and (s_i, y_i), their values at
// `at`; a degenerate set (too few distinct s) predicts the last point. Up to kMaxFit points: the
// plain fit of core/robust.h FitPolynomial (rounds 0) step for step, with the same scaling of s,
// column-pivoted QR, scaling back and Horner evaluation, so the same bits (checked against it on
// every prediction of bench_tracking's raw video and of the tracking tests); but one
// factorisation for both coordinates, on the stack, and no residuals or their median (which the
// prediction does not use). The linker predicts every live track on every frame (bench_tracking,
// issue 12).
constexpr int kMaxFit = 16;

cv::Point2d PolyPredict(const std::vector<double>& s, const std::vector<double>& x,
                        const std::vector<double>& y, int degree, double at) {
  const int n = static_cast<int>(s.size());
  if (n > kMaxFit) {  // a long history (LinkerOptions.history): the general fit
    try {
      return {FitPolynomial(s, x, degree, 0.0, {0, 4}).Value(at),
              FitPolynomial(s, y, degree, 0.0, {0, 4}).Value(at)};
    } catch (const InvalidArgument&) {
      return {x.back(), y.back()};
    }
  }
  if (n < degree + 1) return {x.back(), y.back()};
  double span = 0;
  for (double si : s) span = std::max(span, std::abs(si));
  if (!(span > 0)) span = 1;
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxFit, 3>;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxFit, 1>;
  Mat a(n, degree + 1);
  Vec bx(n), by(n);
  for (int i = 0; i < n; ++i) {
    const double si = s[static_cast<std::size_t>(i)] / span;
    double p = 1;
    for (int k = 0; k <= degree; ++k, p *= si) a(i, k) = p;
    bx[i] = x[static_cast<std::size_t>(i)];
    by[i] = y[static_cast<std::size_t>(i)];
  }
  const Eigen::ColPivHouseholderQR<Mat> qr(a);
  if (qr.rank() < degree + 1) return {x.back(), y.back()};
  auto value = [&](const Vec& b) {
    const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> cs = qr.solve(b);
    double sum = 0;
    for (int k = degree; k >= 0; --k) sum = sum * at + cs[k] / std::pow(span, k);
    return sum;
  };
  return {value(bx), value(by)};
}

}  // namespace

void LinkerOptions::Validate() const {
  if (!(gate_px > 0)) {
    throw TrackingOptionError("LinkerOptions.gate_px = " + std::to_string(gate_px) +
                              ": must be > 0");
  }
  if (!(max_step_px > 0)) {
    throw TrackingOptionError("LinkerOptions.max_step_px = " + std::to_string(max_step_px) +
                              ": must be > 0");
  }
  if (max_gap < 0) {
    throw TrackingOptionError("LinkerOptions.max_gap = " + std::to_string(max_gap) +
                              ": must be >= 0");
  }
  if (min_length < 2) {
    throw TrackingOptionError("LinkerOptions.min_length = " + std::to_string(min_length) +
                              ": must be >= 2");
  }
  if (history < 3) {
    throw TrackingOptionError("LinkerOptions.history = " + std::to_string(history) +
                              ": must be >= 3");
  }
}

Linker::Linker(const LinkerOptions& options, const cv::Rect& region)
    : options_(options), region_(region) {
  options_.Validate();
}

bool Linker::Predict(const Live& t, long frame, cv::Point2d* p, double* gate) const {
  const auto& pts = t.track.points;
  if (pts.empty()) return false;
  if (t.pred_frame == frame && t.pred_points == pts.size()) {
    *p = t.pred_p;
    *gate = t.pred_gate;
    return true;
  }
  t.pred_frame = frame;
  t.pred_points = pts.size();
  const long gap = frame - t.last_frame;  // >= 1
  const std::size_t n =
      std::min<std::size_t>(pts.size(), static_cast<std::size_t>(options_.history));
  if (n == 1) {  // unknown velocity: anywhere within the largest step
    *p = t.pred_p = {pts.back().det.x_px, pts.back().det.y_px};
    *gate = t.pred_gate = options_.max_step_px * static_cast<double>(gap);
    return true;
  }
  std::vector<double> s, x, y;
  s.reserve(n), x.reserve(n), y.reserve(n);
  for (std::size_t i = pts.size() - n; i < pts.size(); ++i) {
    s.push_back(static_cast<double>(pts[i].frame - t.last_frame));
    x.push_back(pts[i].det.x_px);
    y.push_back(pts[i].det.y_px);
  }
  const int degree = n >= 3 ? 2 : 1;  // constant acceleration once three points are known
  const double at = static_cast<double>(gap);
  *p = PolyPredict(s, x, y, degree, at);
  // The gate grows with the extrapolation distance; with two points the acceleration is unknown.
  const double g = options_.gate_px * (degree == 1 ? 2.0 : 1.0);
  *gate = g * (1.0 + 0.5 * static_cast<double>(gap - 1)) +
          (degree == 1 ? 0.1 * options_.max_step_px * at : 0.0);
  *gate = std::min(*gate, 2.0 * options_.max_step_px);
  t.pred_p = *p;
  t.pred_gate = *gate;
  return true;
}

double Linker::BlobRadius(const Live& t) const {
  const auto& pts = t.track.points;
  return pts.empty() ? 2.0 : std::max(2.0, pts.back().det.semi_major_px);
}

std::vector<cv::Rect> Linker::SearchWindows(long frame, std::vector<Detection>* last) const {
  std::vector<cv::Rect> out;
  if (last) last->clear();
  for (const Live& t : live_) {
    cv::Point2d p;
    double gate;
    if (!Predict(t, frame, &p, &gate)) continue;
    const double half = gate + 2.0 * BlobRadius(t) + 3.0;
    const int x0 = static_cast<int>(std::floor(p.x - half)),
              y0 = static_cast<int>(std::floor(p.y - half));
    const int x1 = static_cast<int>(std::ceil(p.x + half)),
              y1 = static_cast<int>(std::ceil(p.y + half));
    cv::Rect r(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
    r &= region_;
    if (r.area() > 0) {
      out.push_back(r);
      if (last) last->push_back(t.track.points.back().det);
    }
  }
  return out;
}

void Linker::Update(long frame, const std::vector<Detection>& dets) {
  const std::size_t nt = live_.size(), nd = dets.size();
  std::vector<cv::Point2d> pred(nt);
  std::vector<double> gate(nt, 0);
  for (std::size_t i = 0; i < nt; ++i) Predict(live_[i], frame, &pred[i], &gate[i]);
  // Candidate pairs inside the gate.
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
  std::vector<int> claims(nd, 0);
  for (std::size_t i = 0; i < nt; ++i) {
    for (std::size_t j = 0; j < nd; ++j) {
      const double dist = std::hypot(dets[j].x_px - pred[i].x, dets[j].y_px - pred[i].y);
      if (dist <= gate[i]) {
        pairs.emplace_back(dist, i, j);
        ++claims[j];
      }
    }
  }
  // A blob claimed by two tracks whose predictions overlap, with no other blob in either gate, is
  // the two seeds merged while crossing: it is given to neither (both bridge the gap), so
  // neither centroid is corrupted. Two separate blobs near each other are assigned normally.
  std::vector<int> options_of(nt, 0);
  for (const auto& pr : pairs) ++options_of[std::get<1>(pr)];
  std::vector<bool> merged(nd, false);
  for (std::size_t j = 0; j < nd; ++j) {
    if (claims[j] < 2) continue;
    std::vector<std::size_t> who;
    for (const auto& pr : pairs) {
      if (std::get<2>(pr) == j) who.push_back(std::get<1>(pr));
    }
    for (std::size_t a = 0; a < who.size() && !merged[j]; ++a) {
      for (std::size_t b = a + 1; b < who.size(); ++b) {
        if (options_of[who[a]] > 1 || options_of[who[b]] > 1) continue;
        const double sep =
            std::hypot(pred[who[a]].x - pred[who[b]].x, pred[who[a]].y - pred[who[b]].y);
        const double reach = BlobRadius(live_[who[a]]) + BlobRadius(live_[who[b]]) + 2.0;
        if (sep < reach) {
          merged[j] = true;
          break;
        }
      }
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> track_used(nt, false), det_used(nd, false);
  for (const auto& [dist, i, j] : pairs) {
    if (track_used[i] || det_used[j] || merged[j]) continue;
    track_used[i] = true;
    det_used[j] = true;
    PixelTrackPoint tp{frame, dets[j]};
    live_[i].track.points.push_back(tp);
    live_[i].last_frame = frame;
  }
  // A split: free detections next to a track that saw one blob until the last frame (two or more
  // when the track found none now, one when it found one): the track followed several seeds as
  // one blob, as when seeds leave a fruit together. Walking back from the split, its points with
  // more than 1.2 times a single seed's area are flagged merged; the free detections start tracks
  // of their own below. (Seeds that overlap exactly look like one seed and are not flagged; their
  // common centroid is then each seed's position.)
  for (std::size_t i = 0; i < nt; ++i) {
    auto& pts = live_[i].track.points;
    const bool got = track_used[i];
    const std::size_t before = got ? pts.size() - 1 : pts.size();  // points up to frame - 1
    if (before == 0 || pts[before - 1].frame != frame - 1) continue;
    const double reach = gate[i] + 2.0 * BlobRadius(live_[i]) + 2.0;
    std::vector<double> areas;
    if (got) areas.push_back(pts.back().det.area_px);
    std::size_t free_near = 0;
    for (std::size_t j = 0; j < nd; ++j) {
      if (det_used[j] || merged[j] || claims[j] > 0) continue;
      if (std::hypot(dets[j].x_px - pred[i].x, dets[j].y_px - pred[i].y) <= reach) {
        areas.push_back(dets[j].area_px);
        ++free_near;
      }
    }
    if (free_near == 0 || areas.size() < 2) continue;
    double child = 0;
    for (double a : areas) child += a;
    child /= static_cast<double>(areas.size());
    // The last frames before a split may already show one seed alone (the other below the area
    // limit): look back past up to three of them.
    std::size_t k = before, skipped = 0;
    while (k > 0 && skipped < 3 && !(pts[k - 1].det.area_px > 1.2 * child)) --k, ++skipped;
    for (; k > 0 && pts[k - 1].det.area_px > 1.2 * child; --k)
      pts[k - 1].det.quality |= kQualityMerged;
  }
  // New tracks from detections that no track gates.
  for (std::size_t j = 0; j < nd; ++j) {
    if (det_used[j] || merged[j] || claims[j] > 0) continue;
    Live t;
    t.track.id = next_id_++;
    t.track.points.push_back({frame, dets[j]});
    t.last_frame = frame;
    live_.push_back(t);
  }
  // End tracks that missed too many frames or whose prediction left the frame.
  std::vector<Live> keep;
  for (Live& t : live_) {
    cv::Point2d p;
    double g;
    // A tentative track (fewer than three points: no acceleration yet) may miss one frame only;
    // its wide gate would otherwise sweep up other seeds' blobs.
    const long allowed =
        t.track.points.size() < 3 ? std::min(1, options_.max_gap) : options_.max_gap;
    bool end = frame - t.last_frame > allowed;
    if (!end && t.track.points.size() >= 2 && Predict(t, frame + 1, &p, &g)) {
      const double r = BlobRadius(t);
      end = p.x < region_.x - r || p.y < region_.y - r || p.x > region_.x + region_.width - 1 + r ||
            p.y > region_.y + region_.height - 1 + r;
    }
    if (end) {
      done_.push_back(std::move(t.track));
    } else {
      keep.push_back(std::move(t));
    }
  }
  live_.swap(keep);
}

void Linker::AddTrack(std::vector<PixelTrackPoint> points) {
  if (points.empty()) throw InvalidArgument("Linker::AddTrack: no point");
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (points[i].frame <= points[i - 1].frame)
      throw InvalidArgument("Linker::AddTrack: frames must increase");
  }
  Live t;
  t.track.id = next_id_++;
  t.last_frame = points.back().frame;
  t.track.points = std::move(points);
  live_.push_back(std::move(t));
}

std::vector<PixelTrack> Linker::Finish() {
  for (Live& t : live_) done_.push_back(std::move(t.track));
  live_.clear();
  std::vector<PixelTrack> out;
  for (PixelTrack& t : done_) {
    if (static_cast<int>(t.points.size()) >= options_.min_length) out.push_back(std::move(t));
  }
  done_.clear();
  std::sort(out.begin(), out.end(), [](const PixelTrack& a, const PixelTrack& b) {
    return a.points.front().frame != b.points.front().frame
               ? a.points.front().frame < b.points.front().frame
               : a.points.front().det.x_px < b.points.front().det.x_px;
  });
  for (std::size_t i = 0; i < out.size(); ++i) out[i].id = static_cast<int>(i + 1);
  return out;
}

}  // namespace disc
