#include "apps/render.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "apps/common/track_csv.h"
#include "core/atomic_output.h"
#include "core/error.h"
#include "core/format.h"
#include "core/version.h"
#include "tracking/synthetic_camera.h"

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

SyntheticSeed LoadSeed(const std::string& path, const RenderOptions& o) {
  TrackTable tt = ReadTrackCsv(path);
  ValidateTrack(tt, 2);
  SyntheticSeed s;
  s.t_s = tt.Values("t_s");
  s.x_m = tt.Values("x_m");
  s.y_m = tt.Values("y_m");
  if (tt.HasColumn("vx_m_s") && tt.HasColumn("vy_m_s")) {
    s.vx_m_s = tt.Values("vx_m_s");
    s.vy_m_s = tt.Values("vy_m_s");
  }
  if (tt.HasColumn("nx") && tt.HasColumn("ny") && tt.HasColumn("nz")) {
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
  std::vector<SyntheticSeed> seeds;
  for (const std::string& p : o.trajectories) seeds.push_back(LoadSeed(p, o));
  SyntheticCameraOptions co;
  co.width = o.width;
  co.height = o.height;
  co.scale_m_per_px = o.scale_m_per_px;
  co.origin_px = o.origin_px.empty() ? cv::Point2d(32.0, o.height - 32.0)
                                     : cv::Point2d(o.origin_px[0], o.origin_px[1]);
  co.fps = o.fps;
  co.t0_s = o.t0_s;
  co.exposure_s = o.exposure_s;
  co.blur_samples = o.blur_samples;
  co.supersample = o.supersample;
  co.background = o.background;
  if (o.gradient.size() == 2) co.gradient_x = o.gradient[0], co.gradient_y = o.gradient[1];
  co.texture = o.texture;
  co.disc_level = o.disc_level;
  co.noise_sigma = o.noise_sigma;
  co.bit_depth = o.bit_depth;
  co.noise_seed = o.noise_seed;
  co.drop_frames = o.drop_frames;
  std::vector<std::string> seed_text;
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    seed_text.push_back(o.trajectories[k] + " radius_m " + FormatDouble(seeds[k].radius_m) +
                        " thickness_m " + FormatDouble(seeds[k].thickness_m));
  }
  SyntheticCamera camera(co, std::move(seeds));
  const long frames = o.frames == 0 ? camera.FramesToEnd() : o.frames;
  if (frames > 1000000)
    throw InvalidArgument("RenderOptions.frames: " + std::to_string(frames) +
                          " frames is more than 1e6");
  const double full = camera.full_scale();
  const double stored_fps = o.container_fps > 0 ? o.container_fps : o.fps;
  const std::string truth_path = o.truth.empty() ? DefaultTruthPath(o.output) : o.truth;

  const fs::path out_dir = fs::path(o.output).parent_path();
  if (!out_dir.empty()) EnsureDirectory(out_dir.string());
  if (!fs::path(truth_path).parent_path().empty())
    EnsureDirectory(fs::path(truth_path).parent_path().string());

  // Outputs go to temporary names and are committed when every frame is written: a video file,
  // or a folder of frames whose entries move into the output folder.
  const std::string target =
      kind == OutKind::kVideo ? o.output : (out_dir.empty() ? fs::path(".") : out_dir).string();
  AtomicPath output(target,
                    kind == OutKind::kVideo ? AtomicPath::Kind::kFile : AtomicPath::Kind::kFolder);
  cv::VideoWriter writer;
  if (kind == OutKind::kVideo) {
    const int fourcc = o.codec == "raw" ? 0 : cv::VideoWriter::fourcc('F', 'F', 'V', '1');
    if (!writer.open(output.tmp(), cv::CAP_FFMPEG, fourcc, stored_fps, cv::Size(o.width, o.height),
                     false)) {
      throw InputError(o.output, 0, "cannot open a " + o.codec + " video writer (FFmpeg backend)");
    }
  }

  TrackTable truth;
  truth.columns = {"frame",         "t_s",       "seed",          "x_m",           "y_m",
                   "x_px",          "y_px",      "centroid_x_px", "centroid_y_px", "semi_major_px",
                   "semi_minor_px", "angle_deg", "visible"};
  truth.metadata = {
      {"format", "discflight-render-truth 1"},
      {"tool", "discsim render"},
      {"version", disc::Version()},
      {"output", o.output},
      {"fps", FormatDouble(o.fps)},
      {"container_fps", FormatDouble(stored_fps)},
      {"t0_s", FormatDouble(o.t0_s)},
      {"frames", std::to_string(frames)},
      {"scale_m_per_px", FormatDouble(o.scale_m_per_px)},
      {"origin_px", FormatDouble(co.origin_px.x) + " " + FormatDouble(co.origin_px.y)},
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
  for (std::size_t k = 0; k < seed_text.size(); ++k)
    truth.metadata.emplace_back("seed_" + std::to_string(k + 1), seed_text[k]);

  std::vector<SeedTruth> rows;
  char name[4096];
  for (long f = 0; f < frames; ++f) {
    rows.clear();
    const cv::Mat out = camera.Render(f, &rows);
    for (const SeedTruth& r : rows) {
      truth.rows.push_back({static_cast<double>(r.frame), r.t_s, static_cast<double>(r.seed), r.x_m,
                            r.y_m, r.x_px, r.y_px, r.centroid_x_px, r.centroid_y_px,
                            r.semi_major_px, r.semi_minor_px, r.angle_deg, r.visible ? 1.0 : 0.0});
    }
    if (kind == OutKind::kVideo) {
      writer.write(out);
    } else {
      std::snprintf(name, sizeof name, fs::path(o.output).filename().string().c_str(),
                    static_cast<int>(f));
      const std::string file = (fs::path(output.tmp()) / name).string();
      if (!cv::imwrite(file, out)) throw InputError(file, 0, "cannot write image");
    }
  }
  // Truth first to a temporary file, committed after the frames are in place.
  AtomicFile truth_file(truth_path);
  WriteTrackCsv(truth_file.stream(), truth);
  if (kind == OutKind::kVideo) writer.release();
  output.Commit();
  truth_file.Commit();
  RenderSummary sum;
  sum.frames = frames;
  sum.seeds = static_cast<int>(seed_text.size());
  sum.output = o.output;
  sum.truth = truth_path;
  sum.container_fps = stored_fps;
  return sum;
}

}  // namespace disc
