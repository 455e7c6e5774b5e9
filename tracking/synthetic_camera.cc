#include "tracking/synthetic_camera.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "core/format.h"
#include "core/units.h"

namespace disc {
namespace {

bool Covers(const SyntheticSeed& s, double ts) { return ts >= s.t_s.front() && ts <= s.t_s.back(); }

// Position (Hermite with the velocities, else Catmull-Rom tangents) and unit n at ts.
void At(const SyntheticSeed& sd, double ts, double* px, double* py, double n[3]) {
  const std::vector<double>& t = sd.t_s;
  const std::vector<double>& x = sd.x_m;
  const std::vector<double>& y = sd.y_m;
  const bool has_v = !sd.vx_m_s.empty();
  const std::size_t N = t.size();
  std::size_t i = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), ts) - t.begin());
  i = std::min(std::max<std::size_t>(i, 1), N - 1) - 1;  // segment i .. i+1
  const double h = t[i + 1] - t[i];
  const double s = (ts - t[i]) / h;
  auto slope = [&](const std::vector<double>& p, const std::vector<double>& v, std::size_t k) {
    if (has_v) return v[k];
    if (k == 0) return (p[1] - p[0]) / (t[1] - t[0]);
    if (k == N - 1) return (p[N - 1] - p[N - 2]) / (t[N - 1] - t[N - 2]);
    return (p[k + 1] - p[k - 1]) / (t[k + 1] - t[k - 1]);
  };
  const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
  const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
  *px = h00 * x[i] + h10 * h * slope(x, sd.vx_m_s, i) + h01 * x[i + 1] +
        h11 * h * slope(x, sd.vx_m_s, i + 1);
  *py = h00 * y[i] + h10 * h * slope(y, sd.vy_m_s, i) + h01 * y[i + 1] +
        h11 * h * slope(y, sd.vy_m_s, i + 1);
  if (sd.nx.empty()) {
    n[0] = 0, n[1] = 0, n[2] = 1;
    return;
  }
  double a[3] = {sd.nx[i] + s * (sd.nx[i + 1] - sd.nx[i]), sd.ny[i] + s * (sd.ny[i + 1] - sd.ny[i]),
                 sd.nz[i] + s * (sd.nz[i + 1] - sd.nz[i])};
  const double len = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  for (int k = 0; k < 3; ++k) n[k] = len > 0 ? a[k] / len : (k == 2 ? 1.0 : 0.0);
}

// Projected disc in pixel units around its centre (image coordinates, y down).
struct Outline {
  double cx = 0, cy = 0;  // centre, px
  double r = 0;           // R in px
  double half_band = 0;   // d/2 |n_xy| in px
  double face = 0;        // |n_z|
  double ux = 1, uy = 0;  // image-plane unit along the face ellipse's major axis (image coords)
  double wx = 0, wy = 1;  // unit along n's image-plane part (image coords)
  double area_px2 = 0;

  bool Inside(double px, double py) const {
    const double dx = px - cx, dy = py - cy;
    const double pu = dx * ux + dy * uy, pw = dx * wx + dy * wy;
    if (std::fabs(pu) > r) return false;
    const double q = 1.0 - (pu * pu) / (r * r);
    return std::fabs(pw) <= half_band + r * face * std::sqrt(std::max(0.0, q));
  }
  double Extent() const { return r + half_band + 1.0; }
};

Outline MakeOutline(double cx, double cy, const double n[3], const SyntheticSeed& s, double scale) {
  Outline o;
  o.cx = cx;
  o.cy = cy;
  o.r = s.radius_m / scale;
  const double nxy = std::hypot(n[0], n[1]);
  o.face = std::fabs(n[2]);
  o.half_band = 0.5 * s.thickness_m / scale * nxy;
  if (nxy > 1e-12) {
    o.wx = n[0] / nxy;  // lab (nx, ny) -> image (nx, -ny)
    o.wy = -n[1] / nxy;
    o.ux = -o.wy;  // perpendicular in the image plane
    o.uy = o.wx;
  }
  o.area_px2 = kPi * o.r * o.r * o.face + 2.0 * o.r * (s.thickness_m / scale) * nxy;
  return o;
}

// Pixels an outline can touch, clipped to `frame`.
cv::Rect Reach(const Outline& o, const cv::Rect& frame) {
  const double e = o.Extent();
  const int x0 = static_cast<int>(std::floor(o.cx - e)), x1 = static_cast<int>(std::ceil(o.cx + e));
  const int y0 = static_cast<int>(std::floor(o.cy - e)), y1 = static_cast<int>(std::ceil(o.cy + e));
  return cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) & frame;
}

// Adds the coverage of `o` (weight w) to cov, whose pixel (0, 0) is image pixel box.tl().
void AddCoverage(const Outline& o, int ss, double w, const cv::Rect& box, cv::Mat* cov) {
  const cv::Rect r = Reach(o, box);
  if (r.area() <= 0) return;
  const int x0 = r.x, x1 = r.x + r.width - 1, y0 = r.y, y1 = r.y + r.height - 1;
  const double inv = 1.0 / (ss * ss);
  for (int j = y0; j <= y1; ++j) {
    float* row = cov->ptr<float>(j - box.y) - box.x;
    for (int i = x0; i <= x1; ++i) {
      // The outline is convex: four corners inside means the pixel is covered.
      const bool c00 = o.Inside(i - 0.5, j - 0.5), c10 = o.Inside(i + 0.5, j - 0.5);
      const bool c01 = o.Inside(i - 0.5, j + 0.5), c11 = o.Inside(i + 0.5, j + 0.5);
      double c;
      if (c00 && c10 && c01 && c11) {
        c = 1.0;
      } else {
        int hits = 0;
        for (int b = 0; b < ss; ++b) {
          const double py = j - 0.5 + (b + 0.5) / ss;
          for (int a = 0; a < ss; ++a) hits += o.Inside(i - 0.5 + (a + 0.5) / ss, py) ? 1 : 0;
        }
        c = hits * inv;
      }
      row[i] += static_cast<float>(w * c);
    }
  }
}

cv::Mat MakeBackground(const SyntheticCameraOptions& o) {
  cv::Mat bg(o.height, o.width, CV_32F, cv::Scalar(o.background));
  const double gx = o.gradient_x, gy = o.gradient_y;
  // Texture: a fixed sum of smooth random sinusoids (deterministic, independent of noise_seed).
  struct Wave {
    double kx, ky, ph, a;
  };
  std::vector<Wave> waves;
  if (o.texture != 0) {
    cv::RNG rng(12345);
    for (int k = 0; k < 12; ++k) {
      const double len = rng.uniform(8.0, 64.0), dir = rng.uniform(0.0, 2 * kPi);
      waves.push_back({2 * kPi / len * std::cos(dir), 2 * kPi / len * std::sin(dir),
                       rng.uniform(0.0, 2 * kPi), o.texture / std::sqrt(6.0)});
    }
  }
  for (int j = 0; j < o.height; ++j) {
    float* row = bg.ptr<float>(j);
    for (int i = 0; i < o.width; ++i) {
      double v = o.background + gx * (i - 0.5 * (o.width - 1)) + gy * (j - 0.5 * (o.height - 1));
      for (const Wave& w : waves) v += w.a * std::sin(w.kx * i + w.ky * j + w.ph);
      row[i] = static_cast<float>(v);
    }
  }
  return bg;
}

[[noreturn]] void Bad(const std::string& field, const std::string& rule) {
  throw InvalidArgument(field + ": " + rule);
}

void CheckFraction(const char* field, double v, double lo, double hi) {
  if (!(std::isfinite(v) && v >= lo && v <= hi)) {
    Bad(std::string("SyntheticCameraOptions.") + field + " = " + FormatDouble(v),
        "must be in [" + FormatDouble(lo) + ", " + FormatDouble(hi) + "]");
  }
}

}  // namespace

void SyntheticSeed::Validate() const {
  const std::size_t n = t_s.size();
  if (n < 2) Bad("SyntheticSeed.t_s", std::to_string(n) + " samples: needs at least 2");
  if (x_m.size() != n || y_m.size() != n) Bad("SyntheticSeed.x_m, y_m", "one value per t_s");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(x_m[i]) || !std::isfinite(y_m[i]))
      Bad("SyntheticSeed.t_s, x_m, y_m", "must be finite");
    if (i > 0 && !(t_s[i] > t_s[i - 1])) Bad("SyntheticSeed.t_s", "must increase");
  }
  if (vx_m_s.size() != vy_m_s.size() || (!vx_m_s.empty() && vx_m_s.size() != n))
    Bad("SyntheticSeed.vx_m_s, vy_m_s", "both empty or one value per t_s");
  if (nx.size() != ny.size() || nx.size() != nz.size() || (!nx.empty() && nx.size() != n))
    Bad("SyntheticSeed.nx, ny, nz", "all empty or one value per t_s");
  if (!(std::isfinite(radius_m) && radius_m > 0))
    Bad("SyntheticSeed.radius_m = " + FormatDouble(radius_m), "must be > 0");
  if (!(std::isfinite(thickness_m) && thickness_m >= 0))
    Bad("SyntheticSeed.thickness_m = " + FormatDouble(thickness_m), "must be >= 0");
}

void SyntheticCameraOptions::Validate() const {
  if (width < 8 || height < 8 || width > 16384 || height > 16384) {
    Bad("SyntheticCameraOptions.width x height = " + std::to_string(width) + "x" +
            std::to_string(height),
        "each must be in [8, 16384]");
  }
  if (!(std::isfinite(scale_m_per_px) && scale_m_per_px > 0))
    Bad("SyntheticCameraOptions.scale_m_per_px = " + FormatDouble(scale_m_per_px), "must be > 0");
  if (!std::isfinite(origin_px.x) || !std::isfinite(origin_px.y))
    Bad("SyntheticCameraOptions.origin_px", "must be finite");
  if (!(std::isfinite(fps) && fps > 0))
    Bad("SyntheticCameraOptions.fps = " + FormatDouble(fps), "must be > 0");
  if (!std::isfinite(t0_s)) Bad("SyntheticCameraOptions.t0_s", "must be finite");
  if (!(std::isfinite(exposure_s) && exposure_s >= 0 && exposure_s <= 1.0 / fps)) {
    Bad("SyntheticCameraOptions.exposure_s = " + FormatDouble(exposure_s),
        "must be in [0, 1/fps = " + FormatDouble(1.0 / fps) + "]");
  }
  if (blur_samples < 1 || blur_samples > 256)
    Bad("SyntheticCameraOptions.blur_samples = " + std::to_string(blur_samples),
        "must be in [1, 256]");
  if (supersample < 1 || supersample > 64)
    Bad("SyntheticCameraOptions.supersample = " + std::to_string(supersample),
        "must be in [1, 64]");
  CheckFraction("background", background, 0, 1);
  CheckFraction("disc_level", disc_level, 0, 1);
  CheckFraction("noise_sigma", noise_sigma, 0, 1);
  CheckFraction("texture", texture, 0, 1);
  if (!std::isfinite(gradient_x) || !std::isfinite(gradient_y))
    Bad("SyntheticCameraOptions.gradient_x, gradient_y", "must be finite");
  if (bit_depth != 8 && bit_depth != 16)
    Bad("SyntheticCameraOptions.bit_depth = " + std::to_string(bit_depth), "must be 8 or 16");
}

SyntheticCamera::SyntheticCamera(const SyntheticCameraOptions& options,
                                 std::vector<SyntheticSeed> seeds)
    : options_(options), seeds_(std::move(seeds)), rng_(options.noise_seed) {
  options_.Validate();
  if (seeds_.empty()) Bad("SyntheticCamera seeds", "give at least one");
  for (const SyntheticSeed& s : seeds_) s.Validate();
  background_ = MakeBackground(options_);
  noise_.create(options_.height, options_.width, CV_32F);
}

long SyntheticCamera::FramesToEnd() const {
  double t_end = options_.t0_s;
  for (const SyntheticSeed& sd : seeds_) t_end = std::max(t_end, sd.t_s.back());
  return static_cast<long>(std::floor((t_end - options_.t0_s) * options_.fps + 1e-9)) + 1;
}

cv::Mat SyntheticCamera::Render(long f, std::vector<SeedTruth>* truth) {
  cv::Mat img = Draw(f, truth);
  if (options_.noise_sigma > 0) {
    rng_.fill(noise_, cv::RNG::NORMAL, 0.0, options_.noise_sigma);
    img += noise_;
  }
  cv::Mat out;
  img.convertTo(out, options_.bit_depth == 16 ? CV_16U : CV_8U, full_scale());  // rounds, saturates
  return out;
}

cv::Mat SyntheticCamera::RenderExpected(long frame) const {
  cv::Mat img = Draw(frame, nullptr);
  img *= full_scale();
  return img;
}

cv::Mat SyntheticCamera::Draw(long f, std::vector<SeedTruth>* truth) const {
  const SyntheticCameraOptions& o = options_;
  const double s = o.scale_m_per_px, ox = o.origin_px.x, oy = o.origin_px.y;
  const cv::Rect frame_rect(0, 0, o.width, o.height);
  const int nb = o.exposure_s > 0 ? o.blur_samples : 1;
  const bool drop = std::find(o.drop_frames.begin(), o.drop_frames.end(), f) != o.drop_frames.end();
  const double tf = o.t0_s + static_cast<double>(f) / o.fps;
  cv::Mat img = background_.clone();
  for (std::size_t k = 0; k < seeds_.size(); ++k) {
    const SyntheticSeed& sd = seeds_[k];
    if (!Covers(sd, tf)) continue;
    // Sub-frame outlines over the exposure, and the pixels they can touch.
    std::vector<Outline> subs;
    cv::Rect box;
    double wsum = 0, wx = 0, wy = 0;
    for (int b = 0; b < nb; ++b) {
      const double tb = nb == 1 ? tf : tf + o.exposure_s * ((b + 0.5) / nb - 0.5);
      if (!Covers(sd, tb)) continue;
      double x, y, n[3];
      At(sd, tb, &x, &y, n);
      subs.push_back(MakeOutline(ox + x / s, oy - y / s, n, sd, s));
      const Outline& ol = subs.back();
      box |= Reach(ol, frame_rect);
      wsum += ol.area_px2;
      wx += ol.area_px2 * ol.cx;
      wy += ol.area_px2 * ol.cy;
    }
    double x, y, n[3];
    At(sd, tf, &x, &y, n);
    const Outline ol = MakeOutline(ox + x / s, oy - y / s, n, sd, s);
    const double cx = wsum > 0 ? wx / wsum : ol.cx, cy = wsum > 0 ? wy / wsum : ol.cy;
    const bool inside = cx >= -0.5 && cy >= -0.5 && cx <= o.width - 0.5 && cy <= o.height - 0.5;
    double ang = std::atan2(ol.uy, ol.ux) * 180.0 / kPi;
    if (ang < 0) ang += 180.0;
    if (ang >= 180.0) ang -= 180.0;
    if (truth) {
      SeedTruth t;
      t.frame = f;
      t.t_s = tf;
      t.seed = static_cast<int>(k + 1);
      t.x_m = x;
      t.y_m = y;
      t.x_px = ol.cx;
      t.y_px = ol.cy;
      t.centroid_x_px = cx;
      t.centroid_y_px = cy;
      t.semi_major_px = ol.r;
      t.semi_minor_px = ol.half_band + ol.r * ol.face;
      t.angle_deg = ang;
      t.visible = !drop && inside;
      truth->push_back(t);
    }
    if (drop || box.area() <= 0) continue;
    cv::Mat cov = cv::Mat::zeros(box.size(), CV_32F);
    for (const Outline& sub : subs) AddCoverage(sub, o.supersample, 1.0 / nb, box, &cov);
    // Opaque disc over the background: img = img (1 - c) + level c.
    cv::min(cov, 1.0, cov);
    const cv::Mat part = img(box);
    const cv::Mat blended = part.mul(1.0 - cov) + o.disc_level * cov;
    blended.copyTo(img(box));
  }
  return img;
}

PositionBound PositionCramerRao(const SyntheticCameraOptions& options, const SyntheticSeed& seed,
                                long frame) {
  // Central differences of the noise-free image over a shift of the whole trajectory by
  // +-h px along image x and y (image y down = lab -y).
  const double h = 0.05, s = options.scale_m_per_px;
  auto shifted = [&](double dx_px, double dy_px) {
    SyntheticSeed sd = seed;
    for (double& x : sd.x_m) x += dx_px * s;
    for (double& y : sd.y_m) y -= dy_px * s;
    SyntheticCameraOptions o = options;
    o.drop_frames.clear();
    return SyntheticCamera(o, {sd}).RenderExpected(frame);
  };
  const cv::Mat gx = (shifted(h, 0) - shifted(-h, 0)) / (2 * h);
  const cv::Mat gy = (shifted(0, h) - shifted(0, -h)) / (2 * h);
  const double fs = options.bit_depth == 16 ? 65535.0 : 255.0;
  // Gaussian noise plus the rounding to integer grey levels (uniform, variance 1/12).
  const double var = std::pow(options.noise_sigma * fs, 2) + 1.0 / 12.0;
  const double jxx = gx.dot(gx) / var, jyy = gy.dot(gy) / var, jxy = gx.dot(gy) / var;
  PositionBound b;
  const double det = jxx * jyy - jxy * jxy;
  if (!(det > 0)) return b;  // the seed is not in the frame: no information
  b.x_px = std::sqrt(jyy / det);
  b.y_px = std::sqrt(jxx / det);
  b.valid = true;
  return b;
}

}  // namespace disc
