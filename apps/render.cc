#include "apps/render.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <sstream>

#include "apps/common/track_csv.h"
#include "core/atomic_output.h"
#include "core/error.h"
#include "core/format.h"
#include "core/units.h"

namespace disc {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

enum class OutKind { kVideo, kSequence };

OutKind KindOf(const std::string& output) {
  const std::string ext = Lower(fs::path(output).extension().string());
  if (output.find('%') != std::string::npos) {
    if (ext != ".png" && ext != ".tif" && ext != ".tiff") {
      throw InvalidArgument("RenderOptions.output = '" + output +
                            "': an image-sequence pattern must end in .png, .tif or .tiff");
    }
    return OutKind::kSequence;
  }
  if (ext != ".mkv" && ext != ".avi") {
    throw InvalidArgument("RenderOptions.output = '" + output +
                          "': must end in .mkv or .avi (video) or be a printf pattern such as "
                          "frames/f_%05d.png");
  }
  return OutKind::kVideo;
}

// One seed's trajectory with interpolation.
struct Seed {
  std::string source;
  std::vector<double> t, x, y, vx, vy, nx, ny, nz;
  bool has_v = false, has_n = false;
  double radius_m = 0, thickness_m = 0;

  bool Covers(double ts) const { return ts >= t.front() && ts <= t.back(); }

  // Position (Hermite with the velocity columns, else Catmull-Rom tangents) and unit n at ts.
  void At(double ts, double* px, double* py, double n[3]) const {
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
    *px = h00 * x[i] + h10 * h * slope(x, vx, i) + h01 * x[i + 1] + h11 * h * slope(x, vx, i + 1);
    *py = h00 * y[i] + h10 * h * slope(y, vy, i) + h01 * y[i + 1] + h11 * h * slope(y, vy, i + 1);
    if (!has_n) {
      n[0] = 0, n[1] = 0, n[2] = 1;
      return;
    }
    double a[3] = {nx[i] + s * (nx[i + 1] - nx[i]), ny[i] + s * (ny[i + 1] - ny[i]),
                   nz[i] + s * (nz[i + 1] - nz[i])};
    const double len = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    for (int k = 0; k < 3; ++k) n[k] = len > 0 ? a[k] / len : (k == 2 ? 1.0 : 0.0);
  }
};

Seed LoadSeed(const std::string& path, const RenderOptions& o) {
  TrackTable tt = ReadTrackCsv(path);
  ValidateTrack(tt, 2);
  Seed s;
  s.source = path;
  s.t = tt.Values("t_s");
  s.x = tt.Values("x_m");
  s.y = tt.Values("y_m");
  s.has_v = tt.HasColumn("vx_m_s") && tt.HasColumn("vy_m_s");
  if (s.has_v) {
    s.vx = tt.Values("vx_m_s");
    s.vy = tt.Values("vy_m_s");
  }
  s.has_n = tt.HasColumn("nx") && tt.HasColumn("ny") && tt.HasColumn("nz");
  if (s.has_n) {
    s.nx = tt.Values("nx");
    s.ny = tt.Values("ny");
    s.nz = tt.Values("nz");
  }
  auto meta_number = [&](const std::string& key, double fallback) {
    const std::string text = tt.Meta(key);
    double v;
    if (text.empty()) return fallback;
    if (!ParseFiniteDouble(text, &v)) {
      throw InputError(path, 0, "metadata " + key + ": expected a number, got \"" + text + "\"");
    }
    return v;
  };
  s.radius_m = o.radius_m > 0 ? o.radius_m : meta_number("radius_m", 0.00125);
  s.thickness_m = o.thickness_m >= 0 ? o.thickness_m : meta_number("thickness_m", 0.00046);
  if (!(s.radius_m > 0) || !(s.thickness_m >= 0)) {
    throw InputError(path, 0, "disc radius must be > 0 and thickness >= 0");
  }
  return s;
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

Outline MakeOutline(double cx, double cy, const double n[3], const Seed& s, double scale) {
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

cv::Mat MakeBackground(const RenderOptions& o) {
  cv::Mat bg(o.height, o.width, CV_32F, cv::Scalar(o.background));
  const double gx = o.gradient.size() == 2 ? o.gradient[0] : 0.0;
  const double gy = o.gradient.size() == 2 ? o.gradient[1] : 0.0;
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

std::string TempSibling(const std::string& path, const std::string& tag) {
  fs::path p(path);
  const std::string name =
      "." + p.stem().string() + "." + tag + "-" + std::to_string(getpid()) + p.extension().string();
  return (p.parent_path() / name).string();
}

void CheckFraction(const char* field, double v, double lo, double hi) {
  if (!(std::isfinite(v) && v >= lo && v <= hi)) {
    throw InvalidArgument(std::string("RenderOptions.") + field + " = " + FormatDouble(v) +
                          ": must be in [" + FormatDouble(lo) + ", " + FormatDouble(hi) + "]");
  }
}

}  // namespace

std::string DefaultTruthPath(const std::string& output) {
  fs::path p(output);
  if (output.find('%') != std::string::npos) return (p.parent_path() / "truth.csv").string();
  return (p.parent_path() / (p.stem().string() + ".truth.csv")).string();
}

void RenderOptions::Validate() const {
  if (trajectories.empty())
    throw InvalidArgument("RenderOptions.trajectories: give at least one CSV");
  if (output.empty()) throw InvalidArgument("RenderOptions.output: required");
  const OutKind kind = KindOf(output);
  if (codec != "ffv1" && codec != "raw") {
    throw InvalidArgument("RenderOptions.codec = '" + codec + "': must be ffv1 or raw");
  }
  if (width < 8 || height < 8 || width > 16384 || height > 16384) {
    throw InvalidArgument("RenderOptions.width x height = " + std::to_string(width) + "x" +
                          std::to_string(height) + ": each must be in [8, 16384]");
  }
  if (!(std::isfinite(scale_m_per_px) && scale_m_per_px > 0)) {
    throw InvalidArgument("RenderOptions.scale_m_per_px = " + FormatDouble(scale_m_per_px) +
                          ": must be > 0");
  }
  if (!origin_px.empty() &&
      (origin_px.size() != 2 || !std::isfinite(origin_px[0]) || !std::isfinite(origin_px[1]))) {
    throw InvalidArgument("RenderOptions.origin_px: must be two finite numbers x y");
  }
  if (!(std::isfinite(fps) && fps > 0))
    throw InvalidArgument("RenderOptions.fps = " + FormatDouble(fps) + ": must be > 0");
  if (!(std::isfinite(container_fps) && container_fps >= 0)) {
    throw InvalidArgument("RenderOptions.container_fps = " + FormatDouble(container_fps) +
                          ": must be >= 0");
  }
  const double stored = container_fps > 0 ? container_fps : fps;
  if (kind == OutKind::kVideo && Lower(fs::path(output).extension().string()) == ".avi" &&
      stored > 1000) {
    throw InvalidArgument("RenderOptions.container_fps = " + FormatDouble(stored) +
                          ": an AVI cannot store more than 1000 frames/s; use .mkv, an image "
                          "sequence, or a lower container rate");
  }
  if (!std::isfinite(t0_s)) throw InvalidArgument("RenderOptions.t0_s: must be finite");
  if (frames < 0)
    throw InvalidArgument("RenderOptions.frames = " + std::to_string(frames) + ": must be >= 0");
  if (!(std::isfinite(exposure_s) && exposure_s >= 0 && exposure_s <= 1.0 / fps)) {
    throw InvalidArgument("RenderOptions.exposure_s = " + FormatDouble(exposure_s) +
                          ": must be in [0, 1/fps = " + FormatDouble(1.0 / fps) + "]");
  }
  if (blur_samples < 1 || blur_samples > 256) {
    throw InvalidArgument("RenderOptions.blur_samples = " + std::to_string(blur_samples) +
                          ": must be in [1, 256]");
  }
  if (supersample < 1 || supersample > 64) {
    throw InvalidArgument("RenderOptions.supersample = " + std::to_string(supersample) +
                          ": must be in [1, 64]");
  }
  if (!std::isfinite(radius_m) || radius_m < 0) {
    throw InvalidArgument("RenderOptions.radius_m = " + FormatDouble(radius_m) +
                          ": must be >= 0 (0: from the trajectory)");
  }
  if (!std::isfinite(thickness_m))
    throw InvalidArgument("RenderOptions.thickness_m: must be finite");
  CheckFraction("background", background, 0, 1);
  CheckFraction("disc_level", disc_level, 0, 1);
  CheckFraction("noise_sigma", noise_sigma, 0, 1);
  CheckFraction("texture", texture, 0, 1);
  if (!gradient.empty() &&
      (gradient.size() != 2 || !std::isfinite(gradient[0]) || !std::isfinite(gradient[1]))) {
    throw InvalidArgument("RenderOptions.gradient: must be two finite numbers gx gy");
  }
  if (bit_depth != 8 && bit_depth != 16) {
    throw InvalidArgument("RenderOptions.bit_depth = " + std::to_string(bit_depth) +
                          ": must be 8 or 16");
  }
  if (bit_depth == 16 && kind == OutKind::kVideo) {
    throw InvalidArgument(
        "RenderOptions.bit_depth = 16: only image sequences (PNG/TIFF) carry 16 bit");
  }
}

RenderSummary RunRender(const RenderOptions& o) {
  o.Validate();
  const OutKind kind = KindOf(o.output);
  std::vector<Seed> seeds;
  for (const std::string& p : o.trajectories) seeds.push_back(LoadSeed(p, o));
  const double s = o.scale_m_per_px;
  const double ox = o.origin_px.empty() ? 32.0 : o.origin_px[0];
  const double oy = o.origin_px.empty() ? o.height - 32.0 : o.origin_px[1];
  long frames = o.frames;
  if (frames == 0) {
    double t_end = o.t0_s;
    for (const Seed& sd : seeds) t_end = std::max(t_end, sd.t.back());
    frames = static_cast<long>(std::floor((t_end - o.t0_s) * o.fps + 1e-9)) + 1;
  }
  if (frames > 1000000)
    throw InvalidArgument("RenderOptions.frames: " + std::to_string(frames) +
                          " frames is more than 1e6");
  const std::set<long> dropped(o.drop_frames.begin(), o.drop_frames.end());
  const double full = o.bit_depth == 16 ? 65535.0 : 255.0;
  const double stored_fps = o.container_fps > 0 ? o.container_fps : o.fps;
  const std::string truth_path = o.truth.empty() ? DefaultTruthPath(o.output) : o.truth;

  const fs::path out_dir = fs::path(o.output).parent_path();
  if (!out_dir.empty()) EnsureDirectory(out_dir.string());
  if (!fs::path(truth_path).parent_path().empty())
    EnsureDirectory(fs::path(truth_path).parent_path().string());

  // Outputs go to temporary names and are renamed when every frame is written.
  std::string tmp_video, tmp_dir;
  cv::VideoWriter writer;
  struct Cleanup {
    std::string file, dir;
    bool armed = true;
    ~Cleanup() {
      if (!armed) return;
      std::error_code ec;
      if (!file.empty()) fs::remove(file, ec);
      if (!dir.empty()) fs::remove_all(dir, ec);
    }
  } cleanup;
  if (kind == OutKind::kVideo) {
    tmp_video = TempSibling(o.output, "render");
    cleanup.file = tmp_video;
    const int fourcc = o.codec == "raw" ? 0 : cv::VideoWriter::fourcc('F', 'F', 'V', '1');
    if (!writer.open(tmp_video, cv::CAP_FFMPEG, fourcc, stored_fps, cv::Size(o.width, o.height),
                     false)) {
      throw InputError(o.output, 0, "cannot open a " + o.codec + " video writer (FFmpeg backend)");
    }
  } else {
    tmp_dir =
        ((out_dir.empty() ? fs::path(".") : out_dir) / (".render-" + std::to_string(getpid())))
            .string();
    cleanup.dir = tmp_dir;
    std::error_code ec;
    fs::remove_all(tmp_dir, ec);
    EnsureDirectory(tmp_dir);
  }

  TrackTable truth;
  truth.columns = {"frame",         "t_s",       "seed",          "x_m",           "y_m",
                   "x_px",          "y_px",      "centroid_x_px", "centroid_y_px", "semi_major_px",
                   "semi_minor_px", "angle_deg", "visible"};
  truth.metadata = {{"format", "discflight-render-truth 1"},
                    {"tool", "discsim render"},
                    {"version", DISC_VERSION},
                    {"output", o.output},
                    {"fps", FormatDouble(o.fps)},
                    {"container_fps", FormatDouble(stored_fps)},
                    {"t0_s", FormatDouble(o.t0_s)},
                    {"frames", std::to_string(frames)},
                    {"scale_m_per_px", FormatDouble(s)},
                    {"origin_px", FormatDouble(ox) + " " + FormatDouble(oy)},
                    {"camera", "orthographic along -z; image x = lab x, image y = -lab y"},
                    {"exposure_s", FormatDouble(o.exposure_s)},
                    {"blur_samples", std::to_string(o.blur_samples)},
                    {"supersample", std::to_string(o.supersample)},
                    {"background", FormatDouble(o.background)},
                    {"disc_level", FormatDouble(o.disc_level)},
                    {"noise_sigma", FormatDouble(o.noise_sigma)},
                    {"texture", FormatDouble(o.texture)},
                    {"bit_depth", std::to_string(o.bit_depth)},
                    {"full_scale", FormatDouble(full)}};
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    truth.metadata.emplace_back("seed_" + std::to_string(k + 1),
                                seeds[k].source + " radius_m " + FormatDouble(seeds[k].radius_m) +
                                    " thickness_m " + FormatDouble(seeds[k].thickness_m));
  }

  const cv::Mat bg = MakeBackground(o);
  cv::RNG rng(o.noise_seed);
  const cv::Rect frame_rect(0, 0, o.width, o.height);
  cv::Mat img, noise(o.height, o.width, CV_32F), out;
  const int nb = o.exposure_s > 0 ? o.blur_samples : 1;
  char name[4096];
  for (long f = 0; f < frames; ++f) {
    const double tf = o.t0_s + static_cast<double>(f) / o.fps;
    bg.copyTo(img);
    const bool drop = dropped.count(f) > 0;
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      const Seed& sd = seeds[k];
      if (!sd.Covers(tf)) continue;
      // Sub-frame outlines over the exposure, and the pixels they can touch.
      std::vector<Outline> subs;
      cv::Rect box;
      double wsum = 0, wx = 0, wy = 0;
      for (int b = 0; b < nb; ++b) {
        const double tb = nb == 1 ? tf : tf + o.exposure_s * ((b + 0.5) / nb - 0.5);
        if (!sd.Covers(tb)) continue;
        double x, y, n[3];
        sd.At(tb, &x, &y, n);
        subs.push_back(MakeOutline(ox + x / s, oy - y / s, n, sd, s));
        const Outline& ol = subs.back();
        box |= Reach(ol, frame_rect);
        wsum += ol.area_px2;
        wx += ol.area_px2 * ol.cx;
        wy += ol.area_px2 * ol.cy;
      }
      double x, y, n[3];
      sd.At(tf, &x, &y, n);
      const Outline ol = MakeOutline(ox + x / s, oy - y / s, n, sd, s);
      const double cx = wsum > 0 ? wx / wsum : ol.cx, cy = wsum > 0 ? wy / wsum : ol.cy;
      const bool inside = cx >= -0.5 && cy >= -0.5 && cx <= o.width - 0.5 && cy <= o.height - 0.5;
      double ang = std::atan2(ol.uy, ol.ux) * 180.0 / kPi;
      if (ang < 0) ang += 180.0;
      if (ang >= 180.0) ang -= 180.0;
      truth.rows.push_back({static_cast<double>(f), tf, static_cast<double>(k + 1), x, y, ol.cx,
                            ol.cy, cx, cy, ol.r, ol.half_band + ol.r * ol.face, ang,
                            (!drop && inside) ? 1.0 : 0.0});
      if (drop || box.area() <= 0) continue;
      cv::Mat cov = cv::Mat::zeros(box.size(), CV_32F);
      for (const Outline& sub : subs) AddCoverage(sub, o.supersample, 1.0 / nb, box, &cov);
      // Opaque disc over the background: img = img (1 - c) + level c.
      cv::min(cov, 1.0, cov);
      const cv::Mat part = img(box);
      const cv::Mat blended = part.mul(1.0 - cov) + o.disc_level * cov;
      blended.copyTo(img(box));
    }
    if (o.noise_sigma > 0) {
      rng.fill(noise, cv::RNG::NORMAL, 0.0, o.noise_sigma);
      img += noise;
    }
    img.convertTo(out, o.bit_depth == 16 ? CV_16U : CV_8U, full);  // rounds and saturates
    if (kind == OutKind::kVideo) {
      writer.write(out);
    } else {
      std::snprintf(name, sizeof name, fs::path(o.output).filename().string().c_str(),
                    static_cast<int>(f));
      const std::string file = (fs::path(tmp_dir) / name).string();
      if (!cv::imwrite(file, out)) throw InputError(file, 0, "cannot write image");
    }
  }
  // Truth first to a temporary file, committed after the frames are in place.
  AtomicFile truth_file(truth_path);
  WriteTrackCsv(truth_file.stream(), truth);
  if (kind == OutKind::kVideo) {
    writer.release();
    std::error_code ec;
    fs::rename(tmp_video, o.output, ec);
    if (ec) throw InputError(o.output, 0, "cannot rename the finished video: " + ec.message());
  } else {
    for (const auto& e : fs::directory_iterator(tmp_dir)) {
      std::error_code ec;
      fs::rename(e.path(), (out_dir.empty() ? fs::path(".") : out_dir) / e.path().filename(), ec);
      if (ec) throw InputError(o.output, 0, "cannot move a finished frame: " + ec.message());
    }
  }
  truth_file.Commit();
  cleanup.armed = true;  // removes the (now empty) temporary folder, or nothing for a video
  RenderSummary sum;
  sum.frames = frames;
  sum.seeds = static_cast<int>(seeds.size());
  sum.output = o.output;
  sum.truth = truth_path;
  sum.container_fps = stored_fps;
  return sum;
}

}  // namespace disc
