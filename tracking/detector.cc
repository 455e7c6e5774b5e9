#include "tracking/detector.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/error.h"
#include "core/robust.h"
#include "core/units.h"
#include "tracking/background.h"
#include "tracking/centroid.h"

namespace disc {
namespace {

cv::Rect Grow(const cv::Rect& r, int by) {
  return {r.x - by, r.y - by, r.width + 2 * by, r.height + 2 * by};
}

// One 8-connected component of a window's above-threshold pixels.
struct Component {
  int area = 0;  // pixels
  cv::Rect box;  // bounding box, window coordinates
};

// The 8-connected components of the nonzero pixels of `mask` (CV_8U; `row_hit[y]` is nonzero
// where row y has any): `labels` (CV_32S, the size of `mask`, all 0 on entry) holds 0 off them
// and k on the pixels of (*comps)[k - 1]. The components are numbered in the raster order of
// their first pixels (a flood fill from each unlabelled pixel); `stack` is scratch.
void LabelComponents(const cv::Mat& mask, const std::vector<unsigned char>& row_hit,
                     cv::Mat* labels, std::vector<Component>* comps,
                     std::vector<cv::Point>* stack) {
  comps->clear();
  for (int y0 = 0; y0 < mask.rows; ++y0) {
    if (!row_hit[y0]) continue;
    const unsigned char* m0 = mask.ptr<unsigned char>(y0);
    for (int x0 = 0; x0 < mask.cols; ++x0) {
      if (!m0[x0] || labels->at<int>(y0, x0)) continue;
      const int k = static_cast<int>(comps->size()) + 1;
      int x_lo = x0, x_hi = x0, y_lo = y0, y_hi = y0, area = 0;
      labels->at<int>(y0, x0) = k;
      stack->assign(1, {x0, y0});
      while (!stack->empty()) {
        const cv::Point p = stack->back();
        stack->pop_back();
        ++area;
        x_lo = std::min(x_lo, p.x), x_hi = std::max(x_hi, p.x);
        y_lo = std::min(y_lo, p.y), y_hi = std::max(y_hi, p.y);
        for (int y = std::max(0, p.y - 1); y <= std::min(mask.rows - 1, p.y + 1); ++y) {
          const unsigned char* mr = mask.ptr<unsigned char>(y);
          int* lr = labels->ptr<int>(y);
          for (int x = std::max(0, p.x - 1); x <= std::min(mask.cols - 1, p.x + 1); ++x) {
            if (!mr[x] || lr[x]) continue;
            lr[x] = k;
            stack->emplace_back(x, y);
          }
        }
      }
      comps->push_back({area, cv::Rect(x_lo, y_lo, x_hi - x_lo + 1, y_hi - y_lo + 1)});
    }
  }
}

// The pixels of `grown` (a rectangle of `labels`) within `m` pixels of component `c` along both
// axes (its dilation by a (2m + 1)^2 square) that belong to no other component: `region` (CV_8U,
// the size of `grown`) nonzero there. `grown` holds the whole component; `near_x` (CV_8U, the
// size of `grown`) is scratch.
void ComponentRegion(const cv::Mat& labels, int c, const cv::Rect& grown, int m, cv::Mat* near_x_in,
                     cv::Mat* region) {
  // Rows first (the component within m along x), then columns.
  cv::Mat& near_x = *near_x_in;
  for (int y = 0; y < grown.height; ++y) {
    const int* lb = labels.ptr<int>(grown.y + y) + grown.x;
    unsigned char* nx = near_x.ptr<unsigned char>(y);
    int last = -m - 1;  // the last own pixel of the row at or before x
    for (int x = 0; x < grown.width; ++x) {
      if (lb[x] == c) last = x;
      nx[x] = x - last <= m;
    }
    last = grown.width + m;  // the next own pixel at or after x
    for (int x = grown.width - 1; x >= 0; --x) {
      if (lb[x] == c) last = x;
      if (last - x <= m) nx[x] = 1;
    }
  }
  for (int y = 0; y < grown.height; ++y) {
    const int* lb = labels.ptr<int>(grown.y + y) + grown.x;
    unsigned char* r = region->ptr<unsigned char>(y);
    const int y0 = std::max(0, y - m), y1 = std::min(grown.height - 1, y + m);
    for (int x = 0; x < grown.width; ++x) {
      bool near = false;
      for (int yy = y0; yy <= y1 && !near; ++yy) near = near_x.at<unsigned char>(yy, x) != 0;
      r[x] = near && (lb[x] == 0 || lb[x] == c);
    }
  }
}

// The buffers DetectIn reuses from call to call, so that a window allocates nothing once they
// have grown to the largest window and patch (the windows of a track differ in size by a pixel
// or two from frame to frame, and cv::Mat::create would allocate anew for each). One set per
// thread: a Detector is const and may be shared.
struct Scratch {
  std::vector<float> residual, g, G, dp;
  std::vector<unsigned char> mask, row_hit, near_x, region, other;
  std::vector<int> labels;
  std::vector<Component> comps;
  std::vector<cv::Point> stack;
};

Scratch& ThreadScratch() {
  thread_local Scratch s;
  return s;
}

// Asks for the cache lines of `bytes` bytes from `p` (a hint: no fault, no effect on results).
void Prefetch(const void* p, std::size_t bytes) {
  const char* c = static_cast<const char*>(p);
  for (std::size_t i = 0; i < bytes; i += 64) __builtin_prefetch(c + i);
  if (bytes > 0) __builtin_prefetch(c + bytes - 1);
}

// A continuous rows x cols Mat of `type` over `buf`, grown as needed (no copy, no ownership).
template <typename T>
cv::Mat View(std::vector<T>* buf, int rows, int cols, int type) {
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (buf->size() < n) buf->resize(n);
  return cv::Mat(rows, cols, type, buf->data());
}

// `out` (continuous rows of rect.width) = sign x (grey value of the frame - b) over `rect`, with
// `b` a CV_32F image of the frame's size; b null: sign x grey value. The grey value is the
// pixel's as float (exact for 8 and 16 bit): as ToGray32F gives it.
template <typename T>
void SignedRows(const cv::Mat& src, cv::Point at, const cv::Rect& rect, const cv::Mat* b,
                float sign, float* out) {
  const int w = rect.width;  // a local bound: the compiler then counts the iterations
  for (int y = 0; y < rect.height; ++y) {
    const T* p = src.ptr<T>(at.y + y) + at.x;
    float* o = out + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    if (b) {
      const float* bp = b->ptr<float>(rect.y + y) + rect.x;
      for (int x = 0; x < w; ++x) o[x] = sign * (static_cast<float>(p[x]) - bp[x]);
    } else {
      for (int x = 0; x < w; ++x) o[x] = sign * static_cast<float>(p[x]);
    }
  }
}

// SignedRows of `rect` of a frame of any type: grey 8 and 16 bit read directly (no conversion
// pass, no allocation), anything else through ToGray32F.
void SignedGrey(const cv::Mat& frame, const cv::Rect& rect, const cv::Mat* b, float sign,
                float* out) {
  if (frame.channels() == 1 && frame.depth() == CV_8U) {
    SignedRows<unsigned char>(frame, rect.tl(), rect, b, sign, out);
  } else if (frame.channels() == 1 && frame.depth() == CV_16U) {
    SignedRows<unsigned short>(frame, rect.tl(), rect, b, sign, out);
  } else {
    cv::Mat grey;
    ToGray32F(frame, rect, &grey);
    SignedRows<float>(grey, {0, 0}, rect, b, sign, out);
  }
}

// The blob whose centre is refined, and what the refinement needs around it.
struct Aperture {
  double a = 0, b = 0;          // semi-axes (px), a along the angle
  double cos_t = 1, sin_t = 0;  // of the major axis, image coordinates
  double ring = 3;              // width of the background ring outside the aperture (px)
  double noise_var = 0;         // variance of one pixel of the background-subtracted frame
};

// Coverage-weighted centre of a blob (see Detector::DetectIn). `d` is the signed, polarity-
// corrected residual frame - median background over `patch` (absolute pixel rectangle);
// `g` the same pixels' frame value and `G` their median background, both in that signed space;
// `other` marks pixels of other blobs (skipped). On success replaces *x, *y (absolute px) and
// sets *sx2, *sy2 (variances, px^2).
bool RefineCentre(const cv::Mat& d, const cv::Mat& G, const cv::Mat& other, const cv::Rect& patch,
                  const Aperture& ap, double* x, double* y, double* sx2, double* sy2) {
  const double ao = ap.a + ap.ring, bo = ap.b + ap.ring;
  const double sigma_n = std::sqrt(ap.noise_var);
  double cx = *x, cy = *y;
  bool ok = false;
  std::vector<double> core_g;
  for (int iter = 0; iter < 4; ++iter) {
    // Normalised elliptical radius^2 of a pixel about the current centre: <= 1 inside.
    auto q2 = [&](int i, int j, double sa, double sb) {
      const double dx = patch.x + i - cx, dy = patch.y + j - cy;
      const double u = dx * ap.cos_t + dy * ap.sin_t, v = -dx * ap.sin_t + dy * ap.cos_t;
      return (u * u) / (sa * sa) + (v * v) / (sb * sb);
    };
    // Plane b0 + b1 dx + b2 dy over the ring, least squares; the second pass clips outliers
    // (other seeds, the blob's blur tail) at 3.5 noise sigmas of the first pass's plane.
    cv::Matx31d beta(0, 0, 0);
    double ring_xx = 0, ring_yy = 0;  // second moments of the ring pixels about the centre
    for (int pass = 0; pass < 2; ++pass) {
      cv::Matx33d A = cv::Matx33d::zeros();
      cv::Matx31d r(0, 0, 0);
      int n = 0;
      ring_xx = ring_yy = 0;
      for (int j = 0; j < patch.height; ++j) {
        const float* dp = d.ptr<float>(j);
        const unsigned char* op = other.ptr<unsigned char>(j);
        for (int i = 0; i < patch.width; ++i) {
          if (op[i]) continue;
          if (q2(i, j, ap.a, ap.b) <= 1.0 || q2(i, j, ao, bo) > 1.0) continue;
          const double dx = patch.x + i - cx, dy = patch.y + j - cy;
          if (pass == 1 &&
              std::fabs(dp[i] - (beta(0) + beta(1) * dx + beta(2) * dy)) > 3.5 * sigma_n)
            continue;
          const cv::Matx31d f(1, dx, dy);
          A += f * f.t();
          r += f * static_cast<double>(dp[i]);
          ring_xx += dx * dx;
          ring_yy += dy * dy;
          ++n;
        }
      }
      if (n < 12 || !cv::solve(A, r, beta, cv::DECOMP_CHOLESKY)) {
        beta = cv::Matx31d(0, 0, 0);
        ring_xx = ring_yy = 0;
        break;
      }
    }
    // Seed level in the signed space: the median frame value of the aperture's core pixels
    // (signal >= 80 % of its maximum).
    double smax = 0;
    for (int j = 0; j < patch.height; ++j) {
      const float* dp = d.ptr<float>(j);
      for (int i = 0; i < patch.width; ++i) {
        if (other.at<unsigned char>(j, i) || q2(i, j, ap.a, ap.b) > 1.0) continue;
        const double dx = patch.x + i - cx, dy = patch.y + j - cy;
        smax = std::max(smax, dp[i] - (beta(0) + beta(1) * dx + beta(2) * dy));
      }
    }
    if (!(smax > 0)) break;
    core_g.clear();
    std::vector<double> core_bg;
    for (int j = 0; j < patch.height; ++j) {
      const float* dp = d.ptr<float>(j);
      const float* Gp = G.ptr<float>(j);
      for (int i = 0; i < patch.width; ++i) {
        if (other.at<unsigned char>(j, i) || q2(i, j, ap.a, ap.b) > 1.0) continue;
        const double dx = patch.x + i - cx, dy = patch.y + j - cy;
        const double plane = beta(0) + beta(1) * dx + beta(2) * dy;
        if (dp[i] - plane < 0.8 * smax) continue;
        core_g.push_back(Gp[i] + dp[i]);
        core_bg.push_back(Gp[i] + plane);
      }
    }
    const double level = Median(core_g);
    const double k0 = level - Median(core_bg);
    // Weighted sums: w = s / K (coverage), K = level - local background, floored at half the
    // core's contrast so that a pixel of nearly seed-coloured background is not amplified.
    // Besides the weights, sums for the variance: S_n[k] = sum of dx^k / K^n (and dy).
    double W = 0, Wx = 0, Wy = 0;
    double s2[3] = {0, 0, 0}, t2[3] = {0, 0, 0}, s1[3] = {0, 0, 0}, t1[3] = {0, 0, 0};
    for (int j = 0; j < patch.height; ++j) {
      const float* dp = d.ptr<float>(j);
      const float* Gp = G.ptr<float>(j);
      for (int i = 0; i < patch.width; ++i) {
        if (other.at<unsigned char>(j, i) || q2(i, j, ap.a, ap.b) > 1.0) continue;
        const double dx = patch.x + i - cx, dy = patch.y + j - cy;
        const double plane = beta(0) + beta(1) * dx + beta(2) * dy;
        const double k = k0 > 0 ? std::max(0.5 * k0, level - (Gp[i] + plane)) : 1.0;
        const double w = (dp[i] - plane) / k;
        W += w;
        Wx += w * dx;
        Wy += w * dy;
        const double ik = 1.0 / k, ik2 = ik * ik;
        s2[0] += ik2, s2[1] += dx * ik2, s2[2] += dx * dx * ik2;
        t2[0] += ik2, t2[1] += dy * ik2, t2[2] += dy * dy * ik2;
        s1[0] += ik, s1[1] += dx * ik, s1[2] += dx * dx * ik;
        t1[0] += ik, t1[1] += dy * ik, t1[2] += dy * dy * ik;
      }
    }
    if (!(W > 0)) break;
    const double mx = Wx / W, my = Wy / W;
    const double step = std::hypot(mx, my);
    if (!(step < ap.a)) break;  // ran off: keep the previous estimate
    // Variance at the new centre (first order): the pixel noise through the weights,
    // noise x sum (x - c)^2 / K^2 / W^2, plus the plane's slope error (variance noise / ring
    // moment), which shifts the centre by slope x sum (x - c)^2 / K / W.
    auto about = [](const double* m, double c) { return m[2] - 2 * c * m[1] + c * c * m[0]; };
    const double vx = about(s2, mx), vy = about(t2, my);
    const double ax = about(s1, mx), ay = about(t1, my);
    *sx2 = ap.noise_var * (vx + (ring_xx > 0 ? ax * ax / ring_xx : 0)) / (W * W);
    *sy2 = ap.noise_var * (vy + (ring_yy > 0 ? ay * ay / ring_yy : 0)) / (W * W);
    cx += mx, cy += my;
    ok = true;
    if (step < 1e-3) break;
  }
  *x = cx, *y = cy;
  return ok;
}

}  // namespace

void DetectorOptions::Validate() const {
  if (!(std::isfinite(threshold) && threshold > 0)) {
    throw TrackingOptionError("DetectorOptions.threshold = " + std::to_string(threshold) +
                              ": must be > 0 grey levels");
  }
  if (min_area_px < 1) {
    throw TrackingOptionError("DetectorOptions.min_area_px = " + std::to_string(min_area_px) +
                              ": must be >= 1");
  }
  if (max_area_px < min_area_px) {
    throw TrackingOptionError("DetectorOptions.max_area_px = " + std::to_string(max_area_px) +
                              ": must be >= min_area_px (" + std::to_string(min_area_px) + ")");
  }
  if (margin_px < 0 || margin_px > 20) {
    throw TrackingOptionError("DetectorOptions.margin_px = " + std::to_string(margin_px) +
                              ": must be in [0, 20]");
  }
  if (acquire_stride < 1 || acquire_stride > 16) {
    throw TrackingOptionError("DetectorOptions.acquire_stride = " + std::to_string(acquire_stride) +
                              ": must be in [1, 16]");
  }
}

Detector::Detector(const cv::Mat& background, const DetectorOptions& options,
                   const cv::Rect& region)
    : background_(background), options_(options), region_(region) {
  options_.Validate();
  if (background.empty() || background.type() != CV_32FC1) {
    throw TrackingOptionError("Detector: background must be a CV_32FC1 image");
  }
  region_ &= cv::Rect(0, 0, background.cols, background.rows);
  if (region_.area() <= 0) throw TrackingOptionError("Detector: the region lies outside the frame");
  const int s = options_.acquire_stride;
  const int gw = (region_.width + s - 1) / s, gh = (region_.height + s - 1) / s;
  grid_lo_.create(gh, gw, CV_32S);
  grid_hi_.create(gh, gw, CV_32S);
  for (int j = 0; j < gh; ++j) {
    for (int i = 0; i < gw; ++i) {
      const double b = background_.at<float>(region_.y + j * s, region_.x + i * s);
      // Integer pixel values: v > b + t  <=>  v > floor(b + t); v < b - t  <=>  v < ceil(b - t).
      grid_lo_.at<int>(j, i) = static_cast<int>(std::ceil(b - options_.threshold));
      grid_hi_.at<int>(j, i) = static_cast<int>(std::floor(b + options_.threshold));
    }
  }
  row_thr8_.create(gh, region_.width, CV_8U);
  row_thr16_.create(gh, region_.width, CV_16U);
  const bool bright = options_.polarity == Polarity::kBright;
  for (int j = 0; j < gh; ++j) {
    const float* b = background_.ptr<float>(region_.y + j * s) + region_.x;
    unsigned char* t8 = row_thr8_.ptr<unsigned char>(j);
    unsigned short* t16 = row_thr16_.ptr<unsigned short>(j);
    for (int i = 0; i < region_.width; ++i) {
      // Same integer thresholds as the grid; clamping keeps their meaning (v > 255 and v < 0
      // never hold).
      const double t =
          bright ? std::floor(b[i] + options_.threshold) : std::ceil(b[i] - options_.threshold);
      t8[i] = static_cast<unsigned char>(std::clamp(t, 0.0, 255.0));
      t16[i] = static_cast<unsigned short>(std::clamp(t, 0.0, 65535.0));
    }
  }
  const int chunks = (region_.width + kChunk - 1) / kChunk;
  chunk_thr_.create(gh, chunks, CV_32S);
  for (int j = 0; j < gh; ++j) {
    const unsigned short* t16 = row_thr16_.ptr<unsigned short>(j);
    for (int c = 0; c < chunks; ++c) {
      const int i0 = c * kChunk, i1 = std::min(region_.width, i0 + kChunk);
      int loose = t16[i0];
      for (int i = i0; i < i1; ++i)
        loose = bright ? std::min<int>(loose, t16[i]) : std::max<int>(loose, t16[i]);
      chunk_thr_.at<int>(j, c) = loose;
    }
  }
}

namespace {
// Largest (kMax) or least value of n pixels C values apart; n == kChunk is the common case, a
// loop of fixed length that the compiler turns into a few vector max/min instructions.
template <typename T, int C, bool kMax>
int ChunkExtreme(const T* p, int n) {
  T m = p[0];
  auto take = [&m](T v) { m = kMax ? (v > m ? v : m) : (v < m ? v : m); };
  if (n == Detector::kChunk) {
    for (int i = 0; i < Detector::kChunk; ++i) take(p[C * i]);
  } else {
    for (int i = 0; i < n; ++i) take(p[C * i]);
  }
  return m;
}

// Whether any of the n pixels of a grey row passes its own threshold (bright: p > t, dark:
// p < t): the test of ScanRows's last step on the whole row at once, with no reduction per
// chunk; its vectorised loop reads the row and its thresholds once (8-bit: 16 pixels a step).
template <typename T, bool kBright>
bool RowAnyHit(const T* p, const T* t, int n) {
  T any = 0;
  // max(p, t) - t is nonzero exactly when p > t (min: p < t), without a branch.
  for (int i = 0; i < n; ++i) {
    any |= kBright ? static_cast<T>(std::max(p[i], t[i]) - t[i])
                   : static_cast<T>(t[i] - std::min(p[i], t[i]));
  }
  return any != 0;
}
}  // namespace

template <typename T, int C>
void Detector::ScanRows(const cv::Mat& frame, const std::vector<cv::Rect>& exclude,
                        std::vector<cv::Point>* hits) const {
  const int s = options_.acquire_stride;
  const bool bright = options_.polarity == Polarity::kBright;
  const cv::Mat& thr = sizeof(T) == 1 ? row_thr8_ : row_thr16_;
  const int w = region_.width, chunks = chunk_thr_.cols;
  // The excluded windows crossing a grid row, as pixel ranges [x0, x1) of the region.
  std::vector<std::pair<int, int>> skip;
  for (int j = 0; j < thr.rows; ++j) {
    const int y = region_.y + j * s;
    const T* row = frame.ptr<T>(y) + C * region_.x + (C == 3 ? 1 : 0);  // grey BGR: channel 1
    const T* t = thr.ptr<T>(j);
    const int* loose = chunk_thr_.ptr<int>(j);
    // The grid row after next into the cache while this one is tested: the frame has just been
    // decoded (copied) and is mostly outside the caches, and one row of 1024 pixels is too short
    // for the hardware prefetcher to ramp up (a loop of scans over frames evicted from the
    // caches, on this machine: 90-100 -> 50-65 us per 1024x512 scan; 35 -> 18 us in the cache).
    if (j + 2 < thr.rows) {
      Prefetch(frame.ptr<T>(y + 2 * s) + C * region_.x,
               sizeof(T) * C * static_cast<std::size_t>(w));
    }
    // Most rows hold no above-threshold pixel: one pass over the whole row rules them out (the
    // chunk tests below find the same hits, so a row without one gives none; 58 -> 35 us per
    // scan in the cache before the prefetch). Grey frames only (grey BGR's pixels are 3 values
    // apart).
    if (C == 1 && !(bright ? RowAnyHit<T, true>(row, t, w) : RowAnyHit<T, false>(row, t, w)))
      continue;
    bool row_skip_known = false;
    for (int c = 0; c < chunks; ++c) {
      const int i0 = c * kChunk, i1 = std::min(w, i0 + kChunk);
      // The chunk's extreme value first: one vectorised pass, no branch per pixel.
      const int m = bright ? ChunkExtreme<T, C, true>(row + C * i0, i1 - i0)
                           : ChunkExtreme<T, C, false>(row + C * i0, i1 - i0);
      if (bright ? m <= loose[c] : m >= loose[c]) continue;
      if (!row_skip_known) {  // rare: only rows with a candidate pixel look at the windows
        row_skip_known = true;
        skip.clear();
        for (const cv::Rect& r : exclude) {
          // The grid rows the window covers, as the pre-issue-12 scan cleared them.
          const int j0 = std::max(0, (r.y - region_.y + s - 1) / s);
          const int j1 = (r.y + r.height - region_.y + s - 1) / s;
          if (j < j0 || j >= j1) continue;
          skip.emplace_back(std::max(0, r.x - region_.x), std::min(w, r.x + r.width - region_.x));
        }
      }
      for (int i = i0; i < i1; ++i) {
        const T v = row[C * i];
        if (!(bright ? v > t[i] : v < t[i])) continue;
        bool excluded = false;
        for (const auto& [x0, x1] : skip) excluded = excluded || (i >= x0 && i < x1);
        if (!excluded) hits->emplace_back(i, j);
      }
    }
  }
}

bool Detector::AcquireRows(const cv::Mat& frame, const std::vector<cv::Rect>& exclude,
                           std::vector<cv::Point>* hits) const {
  const int depth = frame.depth(), ch = frame.channels();
  if (options_.scalar_acquisition || (depth != CV_8U && depth != CV_16U)) return false;
  if (ch != 1 && !(ch == 3 && options_.grey_bgr)) return false;
  if (depth == CV_8U && ch == 1)
    ScanRows<unsigned char, 1>(frame, exclude, hits);
  else if (depth == CV_8U)
    ScanRows<unsigned char, 3>(frame, exclude, hits);
  else if (ch == 1)
    ScanRows<unsigned short, 1>(frame, exclude, hits);
  else
    ScanRows<unsigned short, 3>(frame, exclude, hits);
  return true;
}

template <typename T, int C>
void Detector::AcquireGrid(const cv::Mat& frame, cv::Mat* hits,
                           const std::vector<cv::Rect>& exclude) const {
  const int s = options_.acquire_stride;
  const bool bright = options_.polarity == Polarity::kBright;
  for (int j = 0; j < hits->rows; ++j) {
    const int y = region_.y + j * s;
    const T* row = frame.ptr<T>(y);
    const int* lo = grid_lo_.ptr<int>(j);
    const int* hi = grid_hi_.ptr<int>(j);
    unsigned char* h = hits->ptr<unsigned char>(j);
    const int n = hits->cols;
    const bool one = C == 1 || options_.grey_bgr;
    const T* p = row + C * region_.x + (one && C == 3 ? 1 : 0);
    // Integer luma for BGR (weights of cv::COLOR_BGR2GRAY in 1/256): cheap enough for every frame.
    if (bright) {
      for (int i = 0; i < n; ++i, p += C * s) {
        const int v =
            one ? static_cast<int>(p[0]) : (29 * p[0] + 150 * p[1] + 77 * p[2] + 128) >> 8;
        h[i] = v > hi[i];
      }
    } else {
      for (int i = 0; i < n; ++i, p += C * s) {
        const int v =
            one ? static_cast<int>(p[0]) : (29 * p[0] + 150 * p[1] + 77 * p[2] + 128) >> 8;
        h[i] = v < lo[i];
      }
    }
  }
  // Clear grid points inside excluded windows (after the scan: cheaper than testing each point).
  for (const cv::Rect& r : exclude) {
    const int i0 = std::max(0, (r.x - region_.x + s - 1) / s);
    const int j0 = std::max(0, (r.y - region_.y + s - 1) / s);
    const int i1 = std::min(hits->cols, (r.x + r.width - region_.x + s - 1) / s);
    const int j1 = std::min(hits->rows, (r.y + r.height - region_.y + s - 1) / s);
    if (i1 > i0 && j1 > j0) (*hits)(cv::Rect(i0, j0, i1 - i0, j1 - j0)).setTo(0);
  }
}

std::vector<cv::Rect> Detector::Acquire(const cv::Mat& frame,
                                        const std::vector<cv::Rect>& exclude) const {
  const int s = options_.acquire_stride;
  std::vector<cv::Point> pts;  // above-threshold grid points outside `exclude`, raster order
  int sx = s;  // grid step in x of the points (the row kernel tests every pixel of a row)
  if (AcquireRows(frame, exclude, &pts)) {
    sx = 1;
  } else {
    cv::Mat hits(grid_lo_.size(), CV_8U);  // every grid point is written
    const int depth = frame.depth(), ch = frame.channels();
    if (depth == CV_8U && ch == 1)
      AcquireGrid<unsigned char, 1>(frame, &hits, exclude);
    else if (depth == CV_8U && ch == 3)
      AcquireGrid<unsigned char, 3>(frame, &hits, exclude);
    else if (depth == CV_16U && ch == 1)
      AcquireGrid<unsigned short, 1>(frame, &hits, exclude);
    else if (depth == CV_16U && ch == 3)
      AcquireGrid<unsigned short, 3>(frame, &hits, exclude);
    else
      throw TrackingOptionError("Detector: unsupported frame type");
    if (cv::countNonZero(hits) > 0) cv::findNonZero(hits, pts);
  }
  std::vector<cv::Rect> windows;
  if (pts.empty()) return windows;
  // Few points in general (new seeds, noise): cluster them directly instead of labelling the grid.
  const int pad = s + options_.margin_px + 3;
  std::vector<cv::Rect> boxes;  // in grid units, grown by one grid step for the clustering
  for (const cv::Point& p : pts) {
    const cv::Rect cell(p.x - 1, p.y - 1, 3, 3);
    bool joined = false;
    for (cv::Rect& b : boxes) {
      if ((b & cell).area() > 0) {
        b |= cell;
        joined = true;
        break;
      }
    }
    if (!joined) boxes.push_back(cell);
    if (boxes.size() > 4096) break;  // a flood of hits (wrong threshold): enough to go on
  }
  for (const cv::Rect& b : boxes) {
    cv::Rect r(region_.x + (b.x + 1) * sx, region_.y + (b.y + 1) * s, (b.width - 3) * sx + 1,
               (b.height - 3) * s + 1);
    windows.push_back(Grow(r, pad) & region_);
  }
  // Merge overlapping windows so a blob is measured once.
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t a = 0; a < windows.size() && !merged; ++a) {
      for (std::size_t b = a + 1; b < windows.size(); ++b) {
        if ((windows[a] & windows[b]).area() > 0) {
          windows[a] |= windows[b];
          windows.erase(windows.begin() + static_cast<long>(b));
          merged = true;
          break;
        }
      }
    }
  }
  return windows;
}

std::vector<Detection> Detector::DetectIn(const cv::Mat& frame, const cv::Rect& window_in,
                                          const Detection* hint) const {
  std::vector<Detection> out;
  const cv::Rect window = window_in & region_;
  if (window.width < 1 || window.height < 1) return out;
  // Hand-written passes over the window instead of OpenCV's whole-image operations: a window
  // holds 1-2 thousand pixels, where a dozen OpenCV calls per blob (each dispatched and
  // allocating) cost more than the pixels (bench_tracking, issue 12).
  // The window's rows of the frame and the background into the cache at once, before the
  // first pass reads them: both are mostly outside the caches (the frame has just been decoded,
  // the background is 2 MB for a 1024x512 frame), and a row of the window is a few cache lines,
  // too short for the hardware prefetcher (3 windows of 39x39 noise pixels after evicting the
  // caches, in a loop: 8.4-9.2 -> 7.4-7.6 us).
  for (int y = window.y; y < window.y + window.height; ++y) {
    Prefetch(background_.ptr<float>(y) + window.x, sizeof(float) * window.width);
    Prefetch(frame.ptr(y) + window.x * frame.elemSize(), window.width * frame.elemSize());
  }
  Scratch& sc = ThreadScratch();
  const cv::Mat d = View(&sc.residual, window.height, window.width, CV_32F);
  cv::Mat mask = View(&sc.mask, window.height, window.width, CV_8U);
  const bool dark = options_.polarity == Polarity::kDark;
  // The residual in the signed space (x -1 is an exact negation) and the threshold in its
  // precision, as cv::compare takes it; branch-free, so that the loop is vectorised.
  const float sign = dark ? -1.0f : 1.0f, thr = static_cast<float>(options_.threshold);
  SignedGrey(frame, window, &background_, sign, sc.residual.data());
  std::vector<unsigned char>& row_hit = sc.row_hit;
  row_hit.assign(static_cast<std::size_t>(window.height), 0);
  for (int y = 0; y < window.height; ++y) {
    const float* dp = d.ptr<float>(y);
    unsigned char* mp = mask.ptr<unsigned char>(y);
    const int w = window.width;
    unsigned char any = 0;
    for (int x = 0; x < w; ++x) {
      const unsigned char hit = dp[x] > thr;
      mp[x] = hit;
      any |= hit;
    }
    row_hit[y] = any;
  }
  cv::Mat labels = View(&sc.labels, window.height, window.width, CV_32S);
  std::fill_n(sc.labels.begin(), window.area(), 0);
  std::vector<Component>& comps = sc.comps;
  LabelComponents(mask, row_hit, &labels, &comps, &sc.stack);
  const int m = options_.margin_px;
  for (int c = 1; c <= static_cast<int>(comps.size()); ++c) {
    const int area = comps[c - 1].area;
    if (area < options_.min_area_px || area > options_.max_area_px) continue;
    const cv::Rect box = comps[c - 1].box;
    const cv::Rect grown = Grow(box, m) & cv::Rect(0, 0, window.width, window.height);
    // Weighted region: the component dilated by `margin`, without pixels of other components.
    cv::Mat near_x = View(&sc.near_x, grown.height, grown.width, CV_8U);
    cv::Mat region_mask = View(&sc.region, grown.height, grown.width, CV_8U);
    ComponentRegion(labels, c, grown, m, &near_x, &region_mask);
    // Moments with the signed residual as weight: noise averages out instead of being clipped.
    double s0 = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (int y = 0; y < grown.height; ++y) {
      const unsigned char* mk = region_mask.ptr<unsigned char>(y);
      const float* w = d.ptr<float>(grown.y + y) + grown.x;
      for (int x = 0; x < grown.width; ++x) {
        if (!mk[x]) continue;
        const double wv = w[x];
        s0 += wv;
        sx += wv * x;
        sy += wv * y;
        sxx += wv * x * x;
        syy += wv * y * y;
        sxy += wv * x * y;
      }
    }
    if (!(s0 > 0)) continue;
    Detection det;
    const double cx = sx / s0, cy = sy / s0;
    det.x_px = window.x + grown.x + cx;
    det.y_px = window.y + grown.y + cy;
    det.area_px = area;
    det.intensity = s0;
    const double mxx = sxx / s0 - cx * cx, myy = syy / s0 - cy * cy, mxy = sxy / s0 - cx * cy;
    const double tr = 0.5 * (mxx + myy);
    const double disc = std::sqrt(std::max(0.0, 0.25 * (mxx - myy) * (mxx - myy) + mxy * mxy));
    const double l1 = tr + disc, l2 = tr - disc;
    // A uniform ellipse with semi-axes a, b has second moments a^2/4 and b^2/4.
    det.semi_major_px = l1 > 0 ? 2.0 * std::sqrt(l1) : 0.0;
    det.semi_minor_px = l2 > 0 ? 2.0 * std::sqrt(l2) : 0.0;
    double ang = 0.5 * std::atan2(2.0 * mxy, mxx - myy) * kRadToDeg;
    if (ang < 0) ang += 180.0;
    if (ang >= 180.0) ang -= 180.0;
    det.angle_deg = ang;
    if (!(l1 > 0) || !(l2 > 0) || area < 3) det.quality |= kQualityDegenerate;
    // The moment centroid above starts the threshold-free refinement.
    {
      Aperture ap;
      // 1 px beyond the moment ellipse reaches the anti-aliased rim; a wider aperture adds only
      // noise (measured: +0.5 px raises the RMS error by 20-30 %, +1.5 px by 50-80 %, issue 14).
      const double grow = 1.0;
      ap.a = std::max(det.semi_major_px, 1.0) + grow;
      ap.b = std::max(det.semi_minor_px, 1.0) + grow;
      ap.cos_t = std::cos(ang * kDegToRad);
      ap.sin_t = std::sin(ang * kDegToRad);
      const double sn2 = std::max(options_.noise_sigma * options_.noise_sigma, 1.0 / 12.0);
      ap.noise_var =
          sn2 *
          (1.0 + (options_.background_frames > 0 ? kPi / (2.0 * options_.background_frames) : 0.0));
      const int ext = static_cast<int>(std::ceil(ap.a + ap.ring)) + 2;
      const int px = static_cast<int>(std::lround(det.x_px)),
                py = static_cast<int>(std::lround(det.y_px));
      const cv::Rect patch = cv::Rect(px - ext, py - ext, 2 * ext + 1, 2 * ext + 1) & region_;
      // The patch in the signed space: frame g, background G, residual dp = g - G; `other`
      // marks the pixels of the window's other components.
      const cv::Mat g = View(&sc.g, patch.height, patch.width, CV_32F);
      cv::Mat G = View(&sc.G, patch.height, patch.width, CV_32F);
      cv::Mat dp = View(&sc.dp, patch.height, patch.width, CV_32F);
      cv::Mat other = View(&sc.other, patch.height, patch.width, CV_8U);
      std::fill_n(sc.other.begin(), patch.area(), 0);
      SignedGrey(frame, patch, nullptr, sign, sc.g.data());
      for (int y = 0; y < patch.height; ++y) {
        const float* gp = g.ptr<float>(y);
        float* Gp = G.ptr<float>(y);
        float* rp = dp.ptr<float>(y);
        const float* bp = background_.ptr<float>(patch.y + y) + patch.x;
        const int w = patch.width;
        for (int x = 0; x < w; ++x) {
          Gp[x] = sign * bp[x];
          rp[x] = gp[x] - Gp[x];
        }
      }
      const cv::Rect shared = patch & window;
      for (int y = shared.y; y < shared.y + shared.height; ++y) {
        const int* lb = labels.ptr<int>(y - window.y) + (shared.x - window.x);
        unsigned char* op = other.ptr<unsigned char>(y - patch.y) + (shared.x - patch.x);
        const int n = shared.width;  // local pointers and bound, no branch: a vectorised loop
        for (int x = 0; x < n; ++x) op[x] = static_cast<unsigned char>((lb[x] != 0) & (lb[x] != c));
      }
      // The model fit (centroid.h) from the moment centroid; the aperture centroid where it
      // fails (its weights leave a third to a half of the blob's position information unused,
      // issue 14: 1.7-2.5x the Cramer-Rao bound, where the fit comes within 1.03-1.11x).
      DiscStart start;
      start.x_px = det.x_px;
      start.y_px = det.y_px;
      start.semi_major_px = std::max(det.semi_major_px, 1.0);
      start.semi_minor_px = std::max(det.semi_minor_px, 1.0);
      start.angle_rad = ang * kDegToRad;
      start.reach_px = grow + ap.ring;
      start.noise_var = ap.noise_var;
      const BlobPixels blob{dp, G, other, patch};
      const double max_shift = std::max(1.0, 0.5 * start.semi_minor_px);
      DiscCentre fit;
      auto near = [](double u, double v) { return std::fabs(u - v) <= 0.25 * std::max(u, v); };
      if (patch.area() > 0 && hint && hint->shape.valid &&
          near(det.semi_major_px, hint->semi_major_px) &&
          near(det.semi_minor_px, hint->semi_minor_px)) {
        start.warm = hint->shape;
        fit = FitDiscCentre(blob, start, 20, max_shift);
        start.warm.valid = false;
      }
      if (!fit.ok && patch.area() > 0) fit = FitDiscCentre(blob, start, 20, max_shift);
      double x = det.x_px, y = det.y_px, sx2 = 0, sy2 = 0;
      if (fit.ok) {
        det.x_px = fit.x_px;
        det.y_px = fit.y_px;
        det.sigma_px = std::sqrt(0.5 * (fit.var_x + fit.var_y));
        det.shape = fit.shape;
      } else if (patch.area() > 0 && RefineCentre(dp, G, other, patch, ap, &x, &y, &sx2, &sy2)) {
        det.x_px = x;
        det.y_px = y;
        det.sigma_px = std::sqrt(0.5 * (sx2 + sy2));
      } else {
        // The moment centroid's own noise: noise x sum (x - c)^2 / S0^2 over its region.
        det.sigma_px = std::sqrt(ap.noise_var * 0.5 * (mxx + myy) * area) / s0;
      }
    }
    const cv::Rect abs_box(window.x + box.x, window.y + box.y, box.width, box.height);
    const cv::Rect abs_grown = Grow(abs_box, m);
    if (abs_grown.x < region_.x || abs_grown.y < region_.y ||
        abs_grown.x + abs_grown.width > region_.x + region_.width ||
        abs_grown.y + abs_grown.height > region_.y + region_.height) {
      det.quality |= kQualityEdge;
    }
    const bool inner_x0 = abs_grown.x < window.x && window.x > region_.x;
    const bool inner_y0 = abs_grown.y < window.y && window.y > region_.y;
    const bool inner_x1 = abs_grown.x + abs_grown.width > window.x + window.width &&
                          window.x + window.width < region_.x + region_.width;
    const bool inner_y1 = abs_grown.y + abs_grown.height > window.y + window.height &&
                          window.y + window.height < region_.y + region_.height;
    det.touches_window = inner_x0 || inner_y0 || inner_x1 || inner_y1;
    out.push_back(det);
  }
  return out;
}

namespace {
void AddUnique(const std::vector<Detection>& in, std::vector<Detection>* out) {
  for (const Detection& d : in) {
    bool dup = false;
    for (const Detection& e : *out) dup = dup || std::hypot(d.x_px - e.x_px, d.y_px - e.y_px) < 1.0;
    if (!dup) out->push_back(d);
  }
}
}  // namespace

std::vector<Detection> Unknown(const std::vector<Detection>& dets,
                               const std::vector<Detection>& known) {
  std::vector<Detection> out;
  for (const Detection& d : dets) {
    bool dup = false;
    for (const Detection& e : known)
      dup = dup || std::hypot(d.x_px - e.x_px, d.y_px - e.y_px) < 1.0;
    if (!dup) out.push_back(d);
  }
  return out;
}

std::vector<Detection> Detector::AcquireNew(const cv::Mat& frame,
                                            const std::vector<cv::Rect>& exclude,
                                            const std::vector<Detection>& known) const {
  std::vector<Detection> all = known, out;
  for (const cv::Rect& w : Acquire(frame, exclude)) {
    const std::vector<Detection> fresh = Unknown(DetectGrowing(frame, w), all);
    all.insert(all.end(), fresh.begin(), fresh.end());
    out.insert(out.end(), fresh.begin(), fresh.end());
  }
  return out;
}

std::vector<Detection> Detector::DetectFrame(const cv::Mat& frame,
                                             const std::vector<cv::Rect>& windows, bool acquire,
                                             const std::vector<Detection>& hints) const {
  std::vector<Detection> dets;
  for (std::size_t i = 0; i < windows.size(); ++i)
    AddUnique(DetectGrowing(frame, windows[i], hints.empty() ? nullptr : &hints.at(i)), &dets);
  if (acquire) {
    for (const cv::Rect& w : Acquire(frame, windows)) AddUnique(DetectGrowing(frame, w), &dets);
  }
  return dets;
}

std::vector<Detection> Detector::DetectGrowing(const cv::Mat& frame, cv::Rect window,
                                               const Detection* hint) const {
  std::vector<Detection> dets;
  for (int attempt = 0; attempt < 4; ++attempt) {
    dets = DetectIn(frame, window, hint);
    bool touching = false;
    for (const Detection& d : dets) touching = touching || d.touches_window;
    if (!touching) break;
    window = Grow(window, std::max(window.width, window.height) / 2 + 4);
  }
  return dets;
}

}  // namespace disc
