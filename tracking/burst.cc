#include "tracking/burst.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>

#include "core/error.h"
#include "core/robust.h"
#include "core/units.h"

namespace disc {
namespace {

// Constant-acceleration motion of one track in image pixels, as a function of the frame index.
struct Motion {
  Polynomial x, y;
  cv::Point2d At(double frame) const { return {x.Value(frame), y.Value(frame)}; }
};

// A seed's image from its separated detections: the uniform ellipse with the blob's second
// moments, and the contrast that gives the blob's summed signal over that ellipse.
struct Shape {
  double a = 2, b = 2, theta_rad = 0;  // semi-axes (px) and major-axis angle (image coordinates)
  double amplitude = 0;                // grey levels (background-subtracted, polarity-signed)
  double area_px = 0;                  // detected area of the single seed
};

// What one track tells about the frames before its first separated point.
struct Walk {
  bool valid = false;  // has a motion model
  std::size_t head = 0;
  Motion motion;
  Shape shape;
  std::map<long, Detection> blobs;  // frame -> the blob holding the extrapolated position
};

// Index after the last point the linker flagged merged (a flagged point is a joint blob's
// centroid), or 0.
std::size_t FirstSeparated(const PixelTrack& t) {
  std::size_t head = 0;
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    if (t.points[i].det.quality & kQualityMerged) head = i + 1;
  }
  return head;
}

bool FitMotion(const PixelTrack& t, std::size_t head, const BurstOptions& o, Walk* w) {
  std::vector<double> f, x, y, major, minor, s2, c2, amp, area;
  for (std::size_t i = head + 1; i < t.points.size() && f.size() < std::size_t(o.model_points);
       ++i) {
    const Detection& d = t.points[i].det;
    if (d.quality != 0) continue;
    f.push_back(static_cast<double>(t.points[i].frame));
    x.push_back(d.x_px);
    y.push_back(d.y_px);
    major.push_back(d.semi_major_px);
    minor.push_back(d.semi_minor_px);
    s2.push_back(std::sin(2 * d.angle_deg * kDegToRad));
    c2.push_back(std::cos(2 * d.angle_deg * kDegToRad));
    amp.push_back(d.intensity /
                  (kPi * std::max(0.5, d.semi_major_px) * std::max(0.5, d.semi_minor_px)));
    area.push_back(d.area_px);
  }
  if (static_cast<int>(f.size()) < o.min_model_points) return false;
  const double ref = static_cast<double>(t.points[head].frame);
  try {
    w->motion.x = FitPolynomial(f, x, 2, ref);
    w->motion.y = FitPolynomial(f, y, 2, ref);
  } catch (const InvalidArgument&) {
    return false;
  }
  w->head = head;
  w->shape.a = std::max(0.7, Median(major));
  w->shape.b = std::max(0.7, Median(minor));
  double ms = 0, mc = 0;
  for (std::size_t i = 0; i < s2.size(); ++i) ms += s2[i], mc += c2[i];
  w->shape.theta_rad = 0.5 * std::atan2(ms, mc);
  w->shape.amplitude = Median(amp);
  w->shape.area_px = Median(area);
  w->valid = true;
  return true;
}

// Frames re-read from the source on demand, kept once read.
class FrameCache {
 public:
  explicit FrameCache(FrameSource& source) : source_(source) {}
  const cv::Mat* Get(long frame) {
    auto it = frames_.find(frame);
    if (it != frames_.end()) return &it->second;
    if (frame < 0) return nullptr;
    if (source_.position() > frame) source_.Rewind();
    while (source_.position() < frame) {
      if (!source_.Skip()) return nullptr;
    }
    cv::Mat m;
    if (!source_.Read(&m)) return nullptr;
    return &(frames_[frame] = m.clone());
  }

 private:
  FrameSource& source_;
  std::map<long, cv::Mat> frames_;
};

// Background-subtracted signal (positive for the seed) of `window`, CV_32F.
cv::Mat Signal(const cv::Mat& frame, const cv::Mat& background, const cv::Rect& window,
               bool bright) {
  cv::Mat grey, f;
  if (frame.channels() == 3) {
    cv::cvtColor(frame(window), grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = frame(window);
  }
  grey.convertTo(f, CV_32F);
  return bright ? cv::Mat(f - background(window)) : cv::Mat(background(window) - f);
}

// Coverage of pixel (px, py) by the ellipse `s` centred at c, with a 1 px linear edge.
double Coverage(const Shape& s, double cos_t, double sin_t, const cv::Point2d& c, double px,
                double py) {
  const double dx = px - c.x, dy = py - c.y;
  const double u = dx * cos_t + dy * sin_t, v = -dx * sin_t + dy * cos_t;
  const double qu = u / s.a, qv = v / s.b;
  const double rho = std::sqrt(qu * qu + qv * qv);
  if (rho < 1e-9) return 1.0;
  // Signed distance to the outline, to first order: (rho - 1) / |grad rho|.
  const double gu = u / (s.a * s.a), gv = v / (s.b * s.b);
  const double grad = std::sqrt(gu * gu + gv * gv) / rho;
  const double d = (rho - 1.0) / grad;
  return std::min(1.0, std::max(0.0, 0.5 - d));
}

struct DiscFit {
  std::vector<cv::Point2d> p;
  std::vector<double> sigma_px;
};

// Fits k opaque discs to the blob around `prior` (see burst.h); prior_sigma per disc in px.
DiscFit FitDiscs(const cv::Mat& frame, const cv::Mat& background, bool bright, double noise,
                 const cv::Rect& region, const std::vector<Shape>& shapes,
                 const std::vector<cv::Point2d>& prior, const std::vector<double>& prior_sigma,
                 int iterations) {
  const std::size_t k = shapes.size();
  double reach = 0;
  cv::Rect box;
  for (std::size_t i = 0; i < k; ++i) reach = std::max(reach, shapes[i].a);
  reach += 4;
  for (std::size_t i = 0; i < k; ++i) {
    const cv::Rect r(static_cast<int>(std::floor(prior[i].x - reach)),
                     static_cast<int>(std::floor(prior[i].y - reach)),
                     static_cast<int>(2 * reach + 2), static_cast<int>(2 * reach + 2));
    box = i == 0 ? r : (box | r);
  }
  box &= region;
  DiscFit out;
  out.p = prior;
  out.sigma_px.assign(k, 0.0);
  if (box.area() <= 0) return out;
  const cv::Mat sig = Signal(frame, background, box, bright);
  std::vector<double> amps;
  for (const Shape& s : shapes) amps.push_back(s.amplitude);
  const double amp = Median(amps);
  noise = std::max(noise, 0.5);
  std::vector<double> cs(k), sn(k);
  for (std::size_t i = 0; i < k; ++i) {
    cs[i] = std::cos(shapes[i].theta_rad);
    sn[i] = std::sin(shapes[i].theta_rad);
  }
  const int npix = box.area(), n = static_cast<int>(2 * k);
  const int m = npix + n;
  auto residuals = [&](const Eigen::VectorXd& q, Eigen::VectorXd* r) {
    r->resize(m);
    int idx = 0;
    for (int j = 0; j < box.height; ++j) {
      const float* srow = sig.ptr<float>(j);
      for (int i = 0; i < box.width; ++i) {
        const double px = box.x + i, py = box.y + j;
        double clear = 1.0;
        for (std::size_t s = 0; s < k; ++s) {
          clear *= 1.0 - Coverage(shapes[s], cs[s], sn[s], {q[2 * s], q[2 * s + 1]}, px, py);
        }
        (*r)[idx++] = (srow[i] - amp * (1.0 - clear)) / noise;
      }
    }
    for (std::size_t s = 0; s < k; ++s) {
      (*r)[idx++] = (q[2 * s] - prior[s].x) / prior_sigma[s];
      (*r)[idx++] = (q[2 * s + 1] - prior[s].y) / prior_sigma[s];
    }
  };
  Eigen::VectorXd q(n), r, rt, qt;
  for (std::size_t s = 0; s < k; ++s) q[2 * s] = prior[s].x, q[2 * s + 1] = prior[s].y;
  Eigen::MatrixXd jac(m, n);
  const double h = 0.05;  // px; the soft edge makes the model smooth on this scale
  auto jacobian = [&](const Eigen::VectorXd& at) {
    for (int c = 0; c < n; ++c) {
      Eigen::VectorXd a = at, b = at;
      a[c] += h;
      b[c] -= h;
      Eigen::VectorXd ra, rb;
      residuals(a, &ra);
      residuals(b, &rb);
      jac.col(c) = (ra - rb) / (2 * h);
    }
  };
  residuals(q, &r);
  double cost = r.squaredNorm(), lambda = 1e-3;
  for (int it = 0; it < iterations; ++it) {
    jacobian(q);
    const Eigen::MatrixXd jtj = jac.transpose() * jac;
    const Eigen::VectorXd g = jac.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 6 && !improved; ++tries) {
      Eigen::MatrixXd a = jtj;
      a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-9);
      const Eigen::VectorXd step = -a.ldlt().solve(g);
      qt = q + step.cwiseMax(-2.0).cwiseMin(2.0);
      residuals(qt, &rt);
      const double c = rt.squaredNorm();
      if (c < cost) {
        improved = true;
        const bool small = step.norm() < 1e-3;
        q = qt;
        r = rt;
        cost = c;
        lambda = std::max(1e-6, lambda / 4);
        if (small) it = iterations;
      } else {
        lambda *= 8;
      }
    }
    if (!improved) break;
  }
  // Standard errors from the curvature, scaled by the pixel residuals' excess over the noise
  // (the template is an approximation of the blurred disc).
  jacobian(q);
  const Eigen::MatrixXd cov = (jac.transpose() * jac).inverse();
  const double dof = std::max(1, npix - n);
  const double chi2 = r.head(npix).squaredNorm() / dof;
  const double scale = std::max(1.0, chi2);
  for (std::size_t s = 0; s < k; ++s) {
    out.p[s] = {q[2 * s], q[2 * s + 1]};
    // The curvature knows nothing of the template's own error; the disagreement between the
    // image fit and the motion model, and half the prior width, stand for it.
    const double post = scale * 0.5 * (cov(2 * s, 2 * s) + cov(2 * s + 1, 2 * s + 1));
    const cv::Point2d moved = out.p[s] - prior[s];
    out.sigma_px[s] = std::sqrt(post + moved.dot(moved) + 0.25 * prior_sigma[s] * prior_sigma[s]);
  }
  return out;
}

// Frame -> index of the point in `t`.
std::map<long, std::size_t> FrameIndex(const PixelTrack& t) {
  std::map<long, std::size_t> m;
  for (std::size_t i = 0; i < t.points.size(); ++i) m[t.points[i].frame] = i;
  return m;
}

bool SameBlob(const Detection& a, double x, double y) {
  return std::hypot(a.x_px - x, a.y_px - y) < 0.5;
}

// Where the motion models of `members` come closest within frames [lo, hi]: the fractional frame,
// the mean position there and the RMS distance of the members' positions from it.
struct Convergence {
  double frame = 0;
  cv::Point2d origin;
  double spread_px = 1e300;
};

Convergence Converge(const std::vector<Walk>& walks, const std::vector<std::size_t>& members,
                     double lo, double hi) {
  Convergence best;
  for (double f = lo; f <= hi + 1e-9; f += 0.01) {
    cv::Point2d mean(0, 0);
    for (std::size_t i : members) mean += walks[i].motion.At(f);
    mean *= 1.0 / static_cast<double>(members.size());
    double s2 = 0;
    for (std::size_t i : members) {
      const cv::Point2d d = walks[i].motion.At(f) - mean;
      s2 += d.dot(d);
    }
    s2 /= static_cast<double>(members.size());
    if (std::sqrt(s2) < best.spread_px) best = {f, mean, std::sqrt(s2)};
  }
  return best;
}

// The frames in which a burst's members may have left their common point: up to the joint blob's
// first frame (half a frame later for an exposure that catches the launch), from a frame and a
// half before the frame before it (a birth blob below the detection limit); when the blob is
// already there in the first frame of the range, as far back as the tracks are followed.
void LaunchWindow(long first_seen, long range_first, const BurstOptions& o, double* lo,
                  double* hi) {
  *hi = static_cast<double>(first_seen) + 0.5;
  *lo = first_seen <= range_first ? static_cast<double>(first_seen - o.max_back_frames)
                                  : static_cast<double>(first_seen) - 2.5;
}

}  // namespace

void BurstOptions::Validate() const {
  auto bad = [](const std::string& f, const std::string& v, const std::string& rule) {
    throw TrackingOptionError("BurstOptions." + f + " = " + v + ": " + rule);
  };
  if (max_back_frames < 1) bad("max_back_frames", std::to_string(max_back_frames), "must be >= 1");
  if (min_model_points < 4)
    bad("min_model_points", std::to_string(min_model_points), "must be >= 4");
  if (model_points < min_model_points)
    bad("model_points", std::to_string(model_points), "must be >= min_model_points");
  if (!(prior_px > 0)) bad("prior_px", std::to_string(prior_px), "must be > 0");
  if (!(prior_growth_px >= 0))
    bad("prior_growth_px", std::to_string(prior_growth_px), "must be >= 0");
  if (fit_iterations < 1) bad("fit_iterations", std::to_string(fit_iterations), "must be >= 1");
  if (crossing_lookback_frames < 1)
    bad("crossing_lookback_frames", std::to_string(crossing_lookback_frames), "must be >= 1");
  if (!(origin_tolerance_px >= 0))
    bad("origin_tolerance_px", std::to_string(origin_tolerance_px), "must be >= 0");
}

std::vector<Burst> ResolveBursts(FrameSource& source, const Detector& detector,
                                 const cv::Mat& background, double noise_sigma, long first_frame,
                                 const BurstOptions& o, std::vector<PixelTrack>* tracks_io) {
  o.Validate();
  std::vector<PixelTrack>& tracks = *tracks_io;
  const std::size_t nt = tracks.size();
  const bool bright = detector.options().polarity == Polarity::kBright;
  std::vector<Walk> walks(nt);
  std::vector<std::map<long, std::size_t>> index(nt);
  for (std::size_t i = 0; i < nt; ++i) {
    index[i] = FrameIndex(tracks[i]);
    const std::size_t head = FirstSeparated(tracks[i]);
    if (head < tracks[i].points.size()) FitMotion(tracks[i], head, o, &walks[i]);
  }
  const std::vector<Walk> walks0 = walks;  // as the linker gave them: restored for a non-burst
  auto start_of = [&](std::size_t i) { return tracks[i].points[walks[i].head].frame; };

  // Candidates: tracks that begin with merged points, or whose extrapolation comes next to
  // another track (its points, or its extrapolation before it starts) in the max_back_frames
  // before their start: the frames are read only for these.
  std::vector<bool> follow(nt, false);
  for (std::size_t i = 0; i < nt; ++i) {
    if (!walks[i].valid) continue;
    const long s = start_of(i);
    if (walks[i].head > 0) {
      follow[i] = true;
      continue;
    }
    if (s <= first_frame) continue;
    for (std::size_t j = 0; j < nt && !follow[i]; ++j) {
      if (j == i) continue;
      for (long f = std::max(first_frame, s - o.max_back_frames); f < s && !follow[i]; ++f) {
        cv::Point2d q;
        auto it = index[j].find(f);
        if (it != index[j].end()) {
          q = {tracks[j].points[it->second].det.x_px, tracks[j].points[it->second].det.y_px};
        } else if (walks[j].valid && f < start_of(j) && f >= start_of(j) - o.max_back_frames) {
          q = walks[j].motion.At(static_cast<double>(f));
        } else {
          continue;
        }
        const cv::Point2d p = walks[i].motion.At(static_cast<double>(f));
        const double reach = walks[i].shape.a + (walks[j].valid ? walks[j].shape.a : 2.0) + 3.0;
        follow[i] = std::hypot(p.x - q.x, p.y - q.y) < reach;
      }
    }
  }
  bool any = false;
  for (std::size_t i = 0; i < nt; ++i) any = any || follow[i];
  if (!any) return {};

  FrameCache cache(source);
  auto walk_back = [&](std::size_t i) {
    Walk& w = walks[i];
    w.blobs.clear();
    const long s = start_of(i);
    for (long f = s - 1; f >= std::max(first_frame, s - o.max_back_frames); --f) {
      const cv::Mat* frame = cache.Get(f);
      if (!frame) break;
      const cv::Point2d p = w.motion.At(static_cast<double>(f));
      const double half = 2 * w.shape.a + 4 + 0.2 * static_cast<double>(s - f);
      const cv::Rect window =
          cv::Rect(static_cast<int>(std::floor(p.x - half)),
                   static_cast<int>(std::floor(p.y - half)), static_cast<int>(2 * half + 2),
                   static_cast<int>(2 * half + 2)) &
          detector.region();
      if (window.area() <= 0) break;
      const std::vector<Detection> dets = detector.DetectGrowing(*frame, window);
      int best = -1;
      double best_d = 1e300;
      for (std::size_t d = 0; d < dets.size(); ++d) {
        const double dist = std::hypot(dets[d].x_px - p.x, dets[d].y_px - p.y);
        if (dist < dets[d].semi_major_px + 1.5 && dist < best_d) {
          best = static_cast<int>(d);
          best_d = dist;
        }
      }
      if (best < 0) break;  // no blob: the seed is not born yet
      w.blobs[f] = dets[static_cast<std::size_t>(best)];
    }
  };
  // Reading order: frames ascending, so that a sequential source is read once.
  std::set<long> wanted;
  for (std::size_t i = 0; i < nt; ++i) {
    if (!follow[i]) continue;
    const long s = start_of(i);
    for (long f = std::max(first_frame, s - o.max_back_frames); f < s; ++f) wanted.insert(f);
  }
  for (long f : wanted) cache.Get(f);
  for (std::size_t i = 0; i < nt; ++i) {
    if (follow[i]) walk_back(i);
  }

  // A track whose points are the blob another track was followed into was following the joint
  // blob there: its separated part begins after the last such point (when the blob is larger
  // than one seed, or the linker flagged it).
  for (int round = 0; round < 4; ++round) {
    bool changed = false;
    for (std::size_t j = 0; j < nt; ++j) {
      std::size_t new_head = walks[j].valid ? walks[j].head : 0;
      for (std::size_t i = 0; i < nt; ++i) {
        if (i == j || !follow[i]) continue;
        for (const auto& [f, blob] : walks[i].blobs) {
          auto it = index[j].find(f);
          if (it == index[j].end()) continue;
          const Detection& d = tracks[j].points[it->second].det;
          if (!SameBlob(blob, d.x_px, d.y_px)) continue;
          const double single =
              std::max(walks[i].shape.area_px, walks[j].valid ? walks[j].shape.area_px : 0.0);
          if ((d.quality & kQualityMerged) || d.area_px > 1.25 * single)
            new_head = std::max(new_head, it->second + 1);
        }
      }
      if (walks[j].valid && new_head == walks[j].head) continue;
      if (!walks[j].valid && new_head == 0) continue;
      if (new_head >= tracks[j].points.size()) continue;
      Walk w;
      if (!FitMotion(tracks[j], new_head, o, &w)) continue;
      walks[j] = w;
      follow[j] = true;
      walk_back(j);
      changed = true;
    }
    if (!changed) break;
  }

  // The guard (burst.h): groups of followed tracks that share a blob, each checked for a birth
  // and a common launch point; the tracks of a group that fails are left as the linker gave them.
  {
    std::vector<int> comp(nt);
    std::iota(comp.begin(), comp.end(), 0);
    std::function<int(int)> find = [&](int a) {
      return comp[a] == a ? a : comp[a] = find(comp[a]);
    };
    std::map<long, std::vector<std::size_t>> at;
    for (std::size_t i = 0; i < nt; ++i) {
      if (!follow[i]) continue;
      for (const auto& fb : walks[i].blobs) at[fb.first].push_back(i);
    }
    for (const auto& [f, members] : at) {
      for (std::size_t a = 0; a < members.size(); ++a) {
        const Detection& blob = walks[members[a]].blobs.at(f);
        for (std::size_t b = a + 1; b < members.size(); ++b) {
          if (SameBlob(walks[members[b]].blobs.at(f), blob.x_px, blob.y_px))
            comp[find(static_cast<int>(members[b]))] = find(static_cast<int>(members[a]));
        }
      }
    }
    std::map<int, std::vector<std::size_t>> groups;
    for (std::size_t i = 0; i < nt; ++i) {
      if (follow[i]) groups[find(static_cast<int>(i))].push_back(i);
    }
    for (const auto& [r, members] : groups) {
      if (members.size() < 2) continue;
      std::set<std::size_t> in(members.begin(), members.end());
      long f0 = std::numeric_limits<long>::max();
      std::vector<double> sizes;
      for (std::size_t m : members) {
        f0 = std::min(f0, tracks[m].points.front().frame);
        if (!walks[m].blobs.empty()) f0 = std::min(f0, walks[m].blobs.begin()->first);
        sizes.push_back(walks[m].shape.a);
      }
      // A birth: no member's own past among the separated tracks just before f0.
      bool crossing = false;
      for (std::size_t k = 0; k < nt && !crossing; ++k) {
        if (in.count(k)) continue;
        const PixelTrackPoint* last = nullptr;
        const PixelTrackPoint* prev = nullptr;
        for (const PixelTrackPoint& p : tracks[k].points) {
          if (p.frame >= f0) break;
          if (p.det.quality & kQualityMerged) continue;
          prev = last;
          last = &p;
        }
        if (!last || !prev || last->frame < f0 - o.crossing_lookback_frames) continue;
        const double fk = static_cast<double>(last->frame);
        const double gap = static_cast<double>(last->frame - prev->frame);
        const cv::Point2d vk((last->det.x_px - prev->det.x_px) / gap,
                             (last->det.y_px - prev->det.y_px) / gap);
        for (std::size_t m : members) {
          const Walk& w = walks[m];
          const cv::Point2d pm = w.motion.At(fk);
          const cv::Point2d vm(w.motion.x.Derivative(fk, 1), w.motion.y.Derivative(fk, 1));
          // Reach: the seed's size, 2 px, and 0.1 px per frame of extrapolation of the model.
          const double reach = w.shape.a + 2.0 + 0.1 * static_cast<double>(start_of(m) - fk);
          const cv::Point2d dv = vm - vk;
          if (std::hypot(pm.x - last->det.x_px, pm.y - last->det.y_px) <= reach &&
              std::hypot(dv.x, dv.y) <= std::max(1.0, 0.3 * std::hypot(vk.x, vk.y))) {
            crossing = true;
            break;
          }
        }
      }
      // One launch point at or before f0.
      double lo, hi;
      LaunchWindow(f0, first_frame, o, &lo, &hi);
      const double tol =
          o.origin_tolerance_px > 0 ? o.origin_tolerance_px : std::max(0.75, 0.5 * Median(sizes));
      // The closest approach inside the window: at its upper end the paths still converge (they
      // cross later, inside the joint blob); at its lower end they met before the blob was seen.
      const Convergence c = Converge(walks, members, lo, hi);
      const bool one_point = c.spread_px <= tol && c.frame > lo + 0.05 && c.frame < hi - 0.05;
      if (crossing || !one_point) {
        for (std::size_t m : members) {
          follow[m] = false;
          walks[m] = walks0[m];
        }
      }
    }
  }

  // Per frame, the followed tracks that fell into one blob.
  std::map<long, std::vector<std::size_t>> at_frame;
  for (std::size_t i = 0; i < nt; ++i) {
    if (!follow[i]) continue;
    for (const auto& fb : walks[i].blobs) at_frame[fb.first].push_back(i);
  }
  std::vector<std::map<long, PixelTrackPoint>> added(nt);
  std::vector<int> parent(nt);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> root = [&](int a) {
    return parent[a] == a ? a : parent[a] = root(parent[a]);
  };
  std::vector<std::set<long>> merged_frames(nt);
  for (const auto& [f, members] : at_frame) {
    std::vector<bool> done(members.size(), false);
    for (std::size_t a = 0; a < members.size(); ++a) {
      if (done[a]) continue;
      const Detection& blob = walks[members[a]].blobs.at(f);
      std::vector<std::size_t> group;
      for (std::size_t b = a; b < members.size(); ++b) {
        if (!done[b] && SameBlob(walks[members[b]].blobs.at(f), blob.x_px, blob.y_px)) {
          group.push_back(members[b]);
          done[b] = true;
        }
      }
      if (group.size() == 1) {
        PixelTrackPoint p{f, blob};
        added[group[0]][f] = p;
        continue;
      }
      std::vector<Shape> shapes;
      std::vector<cv::Point2d> prior;
      std::vector<double> prior_sigma;
      for (std::size_t i : group) {
        shapes.push_back(walks[i].shape);
        prior.push_back(walks[i].motion.At(static_cast<double>(f)));
        prior_sigma.push_back(o.prior_px +
                              o.prior_growth_px * static_cast<double>(start_of(i) - f));
      }
      const DiscFit fit = FitDiscs(*cache.Get(f), background, bright, noise_sigma,
                                   detector.region(), shapes, prior, prior_sigma, o.fit_iterations);
      for (std::size_t g = 0; g < group.size(); ++g) {
        const std::size_t i = group[g];
        PixelTrackPoint p{f, blob};
        p.det.x_px = fit.p[g].x;
        p.det.y_px = fit.p[g].y;
        p.det.semi_major_px = shapes[g].a;
        p.det.semi_minor_px = shapes[g].b;
        double ang = shapes[g].theta_rad / kDegToRad;
        if (ang < 0) ang += 180;
        p.det.angle_deg = ang;
        p.det.quality = kQualityMerged | (blob.quality & kQualityEdge);
        p.sigma_px = fit.sigma_px[g];
        added[i][f] = p;
        merged_frames[i].insert(f);
        parent[root(static_cast<int>(i))] = root(static_cast<int>(group[0]));
      }
    }
  }

  // Rebuild the tracks: resolved points before the separated part, then the separated part.
  // A track none of whose points is separated and all of whose points are blobs another track
  // was followed into was the joint blob: it goes.
  std::vector<PixelTrack> rebuilt;
  std::vector<int> old_of;
  for (std::size_t j = 0; j < nt; ++j) {
    PixelTrack t;
    t.id = tracks[j].id;
    if (follow[j]) {
      const long s = start_of(j);
      const long first_added = added[j].empty() ? s : added[j].begin()->first;
      for (const PixelTrackPoint& p : tracks[j].points) {
        if (p.frame < first_added) t.points.push_back(p);  // earlier than the walk reached
      }
      for (const auto& fp : added[j]) t.points.push_back(fp.second);
      for (std::size_t i = walks[j].head; i < tracks[j].points.size(); ++i)
        t.points.push_back(tracks[j].points[i]);
    } else {
      bool all_shared = !walks[j].valid;
      for (const PixelTrackPoint& p : tracks[j].points) {
        if (!all_shared) break;
        bool shared = false;
        for (std::size_t i = 0; i < nt && !shared; ++i) {
          auto it = walks[i].blobs.find(p.frame);
          shared = follow[i] && it != walks[i].blobs.end() &&
                   SameBlob(it->second, p.det.x_px, p.det.y_px);
        }
        all_shared = shared;
      }
      if (all_shared) continue;
      t.points = tracks[j].points;
    }
    rebuilt.push_back(std::move(t));
    old_of.push_back(static_cast<int>(j));
  }
  std::vector<std::size_t> order(rebuilt.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const PixelTrackPoint& pa = rebuilt[a].points.front();
    const PixelTrackPoint& pb = rebuilt[b].points.front();
    return pa.frame != pb.frame ? pa.frame < pb.frame : pa.det.x_px < pb.det.x_px;
  });
  std::vector<int> new_id(nt, 0);
  std::vector<PixelTrack> out;
  for (std::size_t k = 0; k < order.size(); ++k) {
    out.push_back(std::move(rebuilt[order[k]]));
    out.back().id = static_cast<int>(k + 1);
    new_id[static_cast<std::size_t>(old_of[order[k]])] = static_cast<int>(k + 1);
  }

  // Bursts: the groups of tracks that shared a blob.
  std::map<int, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < nt; ++i) {
    if (!merged_frames[i].empty() && new_id[i] > 0) groups[root(static_cast<int>(i))].push_back(i);
  }
  std::vector<Burst> bursts;
  for (const auto& [r, members] : groups) {
    if (members.size() < 2) continue;
    Burst b;
    b.first_frame = std::numeric_limits<long>::max();
    for (std::size_t i : members) {
      b.tracks.push_back(new_id[i]);
      b.first_frame = std::min(b.first_frame, out[new_id[i] - 1].points.front().frame);
      b.separated_frame = std::max(b.separated_frame, *merged_frames[i].rbegin() + 1);
    }
    std::sort(b.tracks.begin(), b.tracks.end());
    // Launch: where the members' motion models (from their separated points) come closest.
    double lo, hi;
    LaunchWindow(b.first_frame, first_frame, o, &lo, &hi);
    const Convergence c = Converge(walks, members, lo, hi);
    b.launch_frame = c.frame;
    b.origin_px = c.origin;
    b.spread_px = c.spread_px;
    bursts.push_back(b);
  }
  std::sort(bursts.begin(), bursts.end(), [](const Burst& a, const Burst& b) {
    return a.first_frame != b.first_frame ? a.first_frame < b.first_frame
                                          : a.tracks.front() < b.tracks.front();
  });
  for (std::size_t k = 0; k < bursts.size(); ++k) bursts[k].id = static_cast<int>(k + 1);
  tracks = std::move(out);
  return bursts;
}

}  // namespace disc
