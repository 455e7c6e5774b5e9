#include "apps/disctrack.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <ostream>
#include <regex>
#include <sstream>

#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "core/atomic_output.h"
#include "core/error.h"
#include "core/format.h"
#include "core/units.h"
#include "core/version.h"
#include "tracking/frame_source.h"
#include "tracking/track_video.h"

namespace disc {
namespace {

namespace fs = std::filesystem;

double NiceLength(double approx) {
  const double p = std::pow(10.0, std::floor(std::log10(approx)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= approx * 0.7) return m * p;
  }
  return 10 * p;
}

// Text with a dark outline, readable on any background.
void Label(cv::Mat& img, const std::string& s, cv::Point at, double size, const cv::Scalar& c) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, {0, 0, 0}, 3, cv::LINE_AA);
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, c, 1, cv::LINE_AA);
}

std::string LengthText(double m) {
  const double a = std::abs(m);
  if (a == 0) return "0";
  if (a < 1) return FormatSig(m * 1000, 4) + " mm";
  return FormatSig(m, 4) + " m";
}

// The background with every track, its number and frame numbers along it; calibrated, a lab-metre
// grid with labelled lines (else a pixel grid). Small videos are enlarged so the text is legible.
std::vector<unsigned char> QaPicture(const Background& bg, double full_scale,
                                     const std::vector<VideoTrack>& tracks,
                                     const std::vector<cv::Point2d>& stray, const Calibration& cal,
                                     bool calibrated, const cv::Rect& roi) {
  // The background at its true brightness, compressed into 30..200 so the drawings stand out.
  cv::Mat grey, img;
  bg.image.convertTo(grey, CV_8U, 170.0 / full_scale, 30.0);
  const int zoom = std::clamp(static_cast<int>(std::ceil(800.0 / std::max(1, grey.cols))), 1, 4);
  if (zoom > 1) cv::resize(grey, grey, {}, zoom, zoom, cv::INTER_NEAREST);
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
  // Pixel (OpenCV coordinates of the video) -> picture point.
  const auto P = [&](double x, double y) {
    return cv::Point(static_cast<int>(std::lround((x + 0.5) * zoom - 0.5)),
                     static_cast<int>(std::lround((y + 0.5) * zoom - 0.5)));
  };
  const double w_px = bg.image.cols, h_px = bg.image.rows;

  // Grid: lines of constant lab x and y (metres), or of image x and y (pixels), every "nice" step;
  // x lines labelled near the bottom edge, y lines near the left edge.
  {
    const cv::Scalar grid_c{110, 110, 110}, text_c{230, 230, 230};
    const double unit = calibrated ? cal.scale_m_per_px : 1.0;  // metres (or px) per pixel
    const double step = NiceLength(0.2 * std::max(w_px, h_px) * unit);
    // Lab coordinates of the corners bound the grid.
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (const cv::Point2d c :
         {cv::Point2d(0, 0), cv::Point2d(w_px, 0), cv::Point2d(0, h_px), cv::Point2d(w_px, h_px)}) {
      const cv::Point2d m = calibrated ? cal.ToMetres(c) : c;
      lo[0] = std::min(lo[0], m.x), hi[0] = std::max(hi[0], m.x);
      lo[1] = std::min(lo[1], m.y), hi[1] = std::max(hi[1], m.y);
    }
    const auto to_px = [&](double a, double b) {
      return calibrated ? cal.ToPixels({a, b}) : cv::Point2d(a, b);
    };
    for (int axis = 0; axis < 2; ++axis) {
      for (double v = std::ceil(lo[axis] / step) * step; v <= hi[axis]; v += step) {
        const cv::Point2d a = axis == 0 ? to_px(v, lo[1]) : to_px(lo[0], v);
        const cv::Point2d b = axis == 0 ? to_px(v, hi[1]) : to_px(hi[0], v);
        cv::line(img, P(a.x, a.y), P(b.x, b.y), grid_c, 1, cv::LINE_AA);
        // Where the line meets the bottom (x lines) or left (y lines) edge of the picture.
        const cv::Point2d d = b - a;
        double s = -1;
        if (axis == 0 && std::abs(d.y) > 1e-9) s = (h_px - 1 - a.y) / d.y;
        if (axis == 1 && std::abs(d.x) > 1e-9) s = (0 - a.x) / d.x;
        if (s < 0 || s > 1) continue;
        const cv::Point2d q = a + s * d;
        const std::string t =
            calibrated ? LengthText(std::abs(v) < step * 1e-9 ? 0 : v) : FormatSig(v, 5) + " px";
        const cv::Point at =
            axis == 0 ? P(q.x, q.y) + cv::Point(3, -4) : P(q.x, q.y) + cv::Point(3, -3);
        Label(img, (axis == 0 ? "x " : "y ") + t, at, 0.4, text_c);
      }
    }
    Label(img,
          calibrated ? "lab metres (y up), " + FormatSig(cal.scale_m_per_px, 4) + " m/px"
                     : "uncalibrated: image pixels (y down)",
          {6, 16}, 0.45, text_c);
  }

  cv::rectangle(img, P(roi.x, roi.y), P(roi.x + roi.width - 1, roi.y + roi.height - 1),
                {90, 90, 90}, 1);
  for (const cv::Point2d& p : stray)
    cv::drawMarker(img, P(p.x, p.y), {140, 140, 140}, cv::MARKER_CROSS, 5, 1);
  const cv::Scalar colors[] = {{0, 0, 255},   {0, 200, 0},   {255, 80, 0},  {0, 200, 255},
                               {255, 0, 255}, {255, 255, 0}, {0, 128, 255}, {128, 0, 255}};
  for (const VideoTrack& t : tracks) {
    const cv::Scalar c = colors[(t.id - 1) % 8];
    std::vector<cv::Point> line;
    for (const PixelTrackPoint& p : t.points) {
      line.push_back(P(p.det.x_px, p.det.y_px));
      cv::circle(img, line.back(), 1, c, -1);
    }
    cv::polylines(img, line, false, c, 1, cv::LINE_AA);
    // Frame numbers at about five places along the track (first and last included).
    const std::size_t every = std::max<std::size_t>(1, (t.points.size() + 3) / 4);
    for (std::size_t i = 0; i < t.points.size(); i += every) {
      cv::circle(img, line[i], 3, c, 1, cv::LINE_AA);
      Label(img, "f" + std::to_string(t.points[i].frame), line[i] + cv::Point(5, 12), 0.35, c);
    }
    cv::circle(img, line.back(), 3, c, 1, cv::LINE_AA);
    Label(img, "f" + std::to_string(t.points.back().frame), line.back() + cv::Point(5, 12), 0.35,
          c);
    Label(img, "track " + std::to_string(t.id), line.front() + cv::Point(6, -8), 0.55, c);
  }
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw Error("cannot encode the QA picture");
  return png;
}

// Second pass over the range: each frame with every track's trail and current point, to
// `tmp_path` (the temporary name of an AtomicPath, committed by the caller).
void WriteQaVideo(FrameSource& src, const std::vector<VideoTrack>& tracks, long first, long frames,
                  double full_scale, double fps, const std::string& tmp_path) {
  cv::VideoWriter w;
  if (!w.open(tmp_path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'),
              std::min(fps, 1000.0), src.info().size, true)) {
    throw Error(tmp_path + ": cannot open an FFV1 video writer for --qa-video");
  }
  const cv::Scalar colors[] = {{0, 0, 255},   {0, 200, 0},   {255, 80, 0},  {0, 200, 255},
                               {255, 0, 255}, {255, 255, 0}, {0, 128, 255}, {128, 0, 255}};
  src.Rewind();
  for (long i = 0; i < first; ++i) src.Skip();
  cv::Mat frame, grey8, img;
  std::vector<std::size_t> next(tracks.size(), 0);
  for (long f = first; f < first + frames && src.Read(&frame); ++f) {
    frame.convertTo(grey8, CV_8U, 255.0 / full_scale);
    if (grey8.channels() == 1) {
      cv::cvtColor(grey8, img, cv::COLOR_GRAY2BGR);
    } else {
      img = grey8;
    }
    for (std::size_t k = 0; k < tracks.size(); ++k) {
      const auto& pts = tracks[k].points;
      while (next[k] < pts.size() && pts[next[k]].frame <= f) ++next[k];
      if (next[k] == 0 || pts.front().frame > f) continue;
      const cv::Scalar c = colors[(tracks[k].id - 1) % 8];
      std::vector<cv::Point> trail;
      for (std::size_t i = 0; i < next[k]; ++i) {
        trail.emplace_back(static_cast<int>(std::lround(pts[i].det.x_px)),
                           static_cast<int>(std::lround(pts[i].det.y_px)));
      }
      cv::polylines(img, trail, false, c, 1, cv::LINE_AA);
      if (pts[next[k] - 1].frame == f) {
        cv::circle(img, trail.back(),
                   static_cast<int>(std::max(3.0, pts[next[k] - 1].det.semi_major_px + 2)), c, 1,
                   cv::LINE_AA);
        cv::putText(img, std::to_string(tracks[k].id), trail.back() + cv::Point(6, -6),
                    cv::FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv::LINE_AA);
      }
    }
    cv::putText(img, "frame " + std::to_string(f), {4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                {255, 255, 255}, 1, cv::LINE_AA);
    w.write(img);
  }
  w.release();
}

nlohmann::json NumOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

void DisctrackOptions::Validate() const {
  auto bad = [](const std::string& opt, const std::string& value, const std::string& rule) {
    throw TrackingOptionError(opt + " = " + value + ": " + rule);
  };
  if (input.empty() && inputs.empty())
    bad("input", "(none)", "give a video file, an image folder or a pattern");
  // A missing input is named before any option complaint (a printf pattern is checked later).
  for (const std::string& in : inputs.empty() ? std::vector<std::string>{input} : inputs) {
    if (in.empty()) bad("input", "(empty)", "give a video file, an image folder or a pattern");
    if (in.find('%') == std::string::npos && !std::filesystem::exists(in)) {
      throw VideoError(in, "no such file or directory");
    }
  }
  if (out_dir.empty()) bad("--out", "(empty)", "give an output folder");
  if (!(std::isfinite(fps) && fps >= 0)) bad("--fps", FormatDouble(fps), "must be > 0 frames/s");
  const bool has_scale = scale_m_per_px != 0;
  const bool has_points = !calib_points_px.empty() || calib_distance_m != 0;
  if (has_scale && has_points) {
    bad("--scale", FormatDouble(scale_m_per_px),
        "give either --scale or --calib-points with --calib-distance, not both");
  }
  if (has_scale && !(std::isfinite(scale_m_per_px) && scale_m_per_px > 0)) {
    bad("--scale", FormatDouble(scale_m_per_px), "must be a finite number of metres per pixel > 0");
  }
  if (has_points) {
    if (calib_points_px.size() != 4)
      bad("--calib-points", FormatList(calib_points_px, " "), "needs four numbers X1 Y1 X2 Y2");
    for (double v : calib_points_px) {
      if (!std::isfinite(v))
        bad("--calib-points", FormatList(calib_points_px, " "), "must be finite");
    }
    ScaleFromPoints({calib_points_px[0], calib_points_px[1]},
                    {calib_points_px[2], calib_points_px[3]}, calib_distance_m);
  }
  if (!origin_px.empty() &&
      (origin_px.size() != 2 || !std::isfinite(origin_px[0]) || !std::isfinite(origin_px[1]))) {
    bad("--origin", FormatList(origin_px, " "), "needs two finite numbers X Y (pixels)");
  }
  if (!std::isfinite(rotation_deg))
    bad("--rotation-deg", FormatDouble(rotation_deg), "must be finite");
  if (first_frame < 0) bad("--first-frame", std::to_string(first_frame), "must be >= 0");
  if (last_frame >= 0 && last_frame < first_frame) {
    bad("--last-frame", std::to_string(last_frame),
        "must be >= --first-frame (" + std::to_string(first_frame) + ")");
  }
  if (!roi_px.empty() &&
      (roi_px.size() != 4 || roi_px[2] < 8 || roi_px[3] < 8 || roi_px[0] < 0 || roi_px[1] < 0)) {
    bad("--roi",
        roi_px.size() == 4 ? std::to_string(roi_px[0]) + " " + std::to_string(roi_px[1]) + " " +
                                 std::to_string(roi_px[2]) + " " + std::to_string(roi_px[3])
                           : "(wrong count)",
        "needs X Y W H with X, Y >= 0 and W, H >= 8");
  }
  if (polarity != "auto" && polarity != "bright" && polarity != "dark") {
    bad("--polarity", polarity, "must be bright, dark or auto");
  }
  if (!(std::isfinite(threshold) && threshold >= 0))
    bad("--threshold", FormatDouble(threshold), "must be >= 0 (0: automatic)");
  if (!(std::isfinite(threshold_sigma) && threshold_sigma > 0))
    bad("--threshold-sigma", FormatDouble(threshold_sigma), "must be > 0");
  if (min_area_px < 1) bad("--min-area", std::to_string(min_area_px), "must be >= 1");
  if (max_area_px < min_area_px)
    bad("--max-area", std::to_string(max_area_px), "must be >= --min-area");
  if (background_frames < 3)
    bad("--background-frames", std::to_string(background_frames), "must be >= 3");
  if (background_span < 0)
    bad("--background-span", std::to_string(background_span), "must be >= 0");
  if (acquire_every < 1) bad("--acquire-every", std::to_string(acquire_every), "must be >= 1");
  if (acquire_stride < 1 || acquire_stride > 16) {
    bad("--acquire-stride", std::to_string(acquire_stride), "must be in [1, 16]");
  }
  if (!(gate_px > 0)) bad("--gate", FormatDouble(gate_px), "must be > 0 pixels");
  if (!(max_step_px > 0)) bad("--max-step", FormatDouble(max_step_px), "must be > 0 pixels");
  if (max_gap < 0) bad("--max-gap", std::to_string(max_gap), "must be >= 0");
  if (min_length < 5) bad("--min-length", std::to_string(min_length), "must be >= 5");
  if (!(std::isfinite(g_m_s2) && g_m_s2 >= 0)) bad("--g", FormatDouble(g_m_s2), "must be >= 0");
  if (!(std::isfinite(rho_kg_m3) && rho_kg_m3 > 0))
    bad("--rho", FormatDouble(rho_kg_m3), "must be > 0");
  if (!qa_video.empty()) {
    const std::string ext = fs::path(qa_video).extension().string();
    if (ext != ".mkv" && ext != ".avi") bad("--qa-video", qa_video, "must end in .mkv or .avi");
  }
  if (!std::isnan(spin_hz) && !std::isfinite(spin_hz))
    bad("--spin-hz", FormatDouble(spin_hz), "must be finite");
  if (progress < 0 || progress > 2) bad("progress", std::to_string(progress), "must be 0, 1 or 2");
  const int given = (mass_kg != 0) + (radius_m != 0) + (thickness_m != 0);
  if (given != 0 && given != 3) {
    bad("--mass/--radius/--thickness",
        FormatDouble(mass_kg) + "/" + FormatDouble(radius_m) + "/" + FormatDouble(thickness_m),
        "give all three (C_D and C_M need mass and the edge-on area 2 r d) or none");
  }
  if (given == 3 && !(mass_kg > 0 && radius_m > 0 && thickness_m > 0 && std::isfinite(mass_kg) &&
                      std::isfinite(radius_m) && std::isfinite(thickness_m))) {
    bad("--mass/--radius/--thickness",
        FormatDouble(mass_kg) + "/" + FormatDouble(radius_m) + "/" + FormatDouble(thickness_m),
        "must all be > 0");
  }
}

TrackingOptions ToTrackingOptions(const DisctrackOptions& o) {
  TrackingOptions t;
  t.fps = o.fps;
  t.scale_m_per_px = o.scale_m_per_px;
  t.calib_points_px = o.calib_points_px;
  t.calib_distance_m = o.calib_distance_m;
  t.origin_px = o.origin_px;
  t.rotation_deg = o.rotation_deg;
  t.first_frame = o.first_frame;
  t.last_frame = o.last_frame;
  t.roi_px = o.roi_px;
  t.polarity = o.polarity;
  t.threshold = o.threshold;
  t.threshold_sigma = o.threshold_sigma;
  t.min_area_px = o.min_area_px;
  t.max_area_px = o.max_area_px;
  t.background_frames = o.background_frames;
  t.background_span = o.background_span;
  t.acquire_every = o.acquire_every;
  t.acquire_stride = o.acquire_stride;
  t.gate_px = o.gate_px;
  t.max_step_px = o.max_step_px;
  t.max_gap = o.max_gap;
  t.min_length = o.min_length;
  t.g_m_s2 = o.g_m_s2;
  t.bursts = o.bursts;
  return t;
}

namespace {

// What one video gave: its part of the summary (text, JSON, summary.csv rows) and its files.
struct VideoOutcome {
  std::string input, out_dir;
  int tracks = 0;
  long frames = 0;
  double fps = 0;
  std::string fps_source;
  double background_s = 0, tracking_s = 0, detect_link_s = 0;
  std::vector<std::string> files, warnings;
  std::vector<std::vector<std::string>> rows;  // summary.csv rows
  std::string text;
  nlohmann::json json;
};

// Called with the frames done and the frames expected (-1: unknown) of the current video.
using VideoProgress = std::function<void(long done, long expected)>;

const char* const kUncalibratedNote =
    "uncalibrated: positions are in pixels (x_px, y_px); metres, launch speed, k_D and k_M need "
    "--scale M_PER_PX or --calib-points X1 Y1 X2 Y2 --calib-distance M (or --calibration FILE)";

std::string Num(double v) { return std::isfinite(v) ? FormatSig(v, 6) : std::string(); }

VideoOutcome TrackOneVideo(const DisctrackOptions& o, const std::string& input,
                           const std::string& out_dir, const VideoProgress& progress,
                           std::ostream& err) {
  VideoOutcome vo;
  vo.input = input;
  vo.out_dir = out_dir;
  std::unique_ptr<FrameSource> src = FrameSource::Open(input, o.raw_fast_path);
  const FrameSourceInfo info = src->info();

  // TrackVideo checks these too, naming TrackingOptions fields; here they speak the CLI's words.
  if (o.fps == 0 && info.container_fps <= 0) {
    throw TrackingOptionError("--fps: " + input +
                              " stores no frame rate (image sequence or "
                              "bare stream); give the camera rate with --fps");
  }
  if (!o.roi_px.empty()) {
    const cv::Rect frame_rect(0, 0, info.size.width, info.size.height);
    const cv::Rect roi(o.roi_px[0], o.roi_px[1], o.roi_px[2], o.roi_px[3]);
    if ((roi & frame_rect) != roi) {
      throw TrackingOptionError("--roi = " + std::to_string(roi.x) + " " + std::to_string(roi.y) +
                                " " + std::to_string(roi.width) + " " + std::to_string(roi.height) +
                                ": must lie inside the " + std::to_string(info.size.width) + "x" +
                                std::to_string(info.size.height) + " frame");
    }
  }
  long expected = -1;
  if (info.frame_count > 0) expected = std::max(0L, info.frame_count - o.first_frame);
  if (o.last_frame >= 0) {
    const long span = o.last_frame - o.first_frame + 1;
    expected = expected < 0 ? span : std::min(expected, span);
  }
  TrackingProgress tp = nullptr;
  if (progress) tp = [&](long, long done) { progress(done, expected); };

  const TrackingResult tr = TrackVideo(*src, ToTrackingOptions(o), tp);
  for (const std::string& w : tr.warnings) {
    if (w.rfind("TrackingOptions.fps ", 0) == 0) continue;  // said below in the CLI's words
    vo.warnings.push_back(w);
  }
  const double fps = tr.fps;
  // A cine header's rate is the camera's acquisition rate, not a playback rate: no warning.
  const std::string fps_source = tr.fps_source == FpsSource::kOptions ? "--fps"
                                 : info.fps_from_camera               ? "camera header"
                                                                      : "container";
  const long frames = tr.frames;
  const bool calibrated = tr.calibrated;
  const Calibration& cal = tr.calibration;
  const Background& bg = tr.background;
  const cv::Rect& roi = tr.roi;
  const std::vector<VideoTrack>& tracks = tr.tracks;
  const double threshold = tr.threshold;
  const Polarity pol = tr.polarity;
  vo.background_s = tr.background_s;
  vo.tracking_s = tr.tracking_s;
  vo.detect_link_s = tr.detect_link_s;
  vo.frames = frames;
  vo.fps = fps;
  vo.fps_source = fps_source;
  if (frames == 0) {
    throw VideoError(
        input, "no frame in the range starting at --first-frame " + std::to_string(o.first_frame));
  }
  if (tracks.empty()) {
    throw Error(input + ": no seed found in frames " + std::to_string(o.first_frame) + ".." +
                std::to_string(o.first_frame + frames - 1) + " (threshold " +
                FormatDouble(threshold) + " grey levels, noise sigma " +
                FormatDouble(bg.noise_sigma) + ", polarity " +
                (pol == Polarity::kBright ? "bright" : "dark") + ", tracks need " +
                std::to_string(o.min_length) +
                " points); try --threshold, --polarity, --min-area or --min-length");
  }

  // Video-level warnings, in the output and not only on stderr.
  if (!calibrated) vo.warnings.push_back(kUncalibratedNote);
  if (fps_source == "container") {
    std::vector<double> speeds;
    for (const VideoTrack& t : tracks) {
      if (t.ballistic.valid) speeds.push_back(t.ballistic.launch_speed_m_s);
    }
    std::string w = "frame rate: no --fps given, so the container's " +
                    FormatDouble(info.container_fps) +
                    " frames/s was used (high-speed containers often store a wrong rate)";
    if (!speeds.empty()) {
      std::vector<double> rounded;
      for (double v : speeds) rounded.push_back(std::stod(FormatSig(v, 3)));
      w += "; it implies launch speeds of " + FormatList(rounded, ", ") +
           " m/s (speeds scale with the rate, k_D and k_M change with it)";
    }
    w += "; give the camera's rate with --fps";
    vo.warnings.push_back(w);
  }
  for (const std::string& w : vo.warnings)
    err << "disctrack: warning: " << input << ": " << w << "\n";

  // How the calibration, threshold and origin were chosen, in the CLI's words.
  std::string cal_text;
  if (!calibrated) {
    cal_text = "none (pixels only)";
  } else if (o.scale_m_per_px != 0) {
    cal_text = "--scale " + FormatDouble(o.scale_m_per_px) + " m/px";
  } else {
    cal_text = "--calib-points " + FormatList(o.calib_points_px, " ") + " --calib-distance " +
               FormatDouble(o.calib_distance_m) + " m -> " + FormatDouble(cal.scale_m_per_px) +
               " m/px";
  }
  const std::string thr_source =
      o.threshold > 0 ? "--threshold" : FormatDouble(o.threshold_sigma) + " x noise sigma";
  const std::string origin_text =
      tr.origin_from_detection
          ? "first detection (track 1, frame " + std::to_string(tracks[0].points[0].frame) + ")"
          : "--origin " + FormatList(o.origin_px, " ");

  // Tables, coefficients and summary (all in memory; written only when everything is ready).
  const bool want_c = o.mass_kg > 0 && o.radius_m > 0 && o.thickness_m > 0;
  const double area_m2 = EdgeOnArea(o.radius_m, o.thickness_m);
  nlohmann::json js;
  js["tool"] = "disctrack";
  js["version"] = disc::Version();
  js["source"] = input;
  js["frames"] = frames;
  js["frames_expected"] =
      tr.expected_frames > 0 ? nlohmann::json(tr.expected_frames) : nlohmann::json();
  js["fps"] = fps;
  js["fps_source"] = fps_source;
  js["container_fps"] = NumOrNull(info.container_fps > 0 ? info.container_fps : NAN);
  if (!info.camera.empty()) {
    nlohmann::json cam = nlohmann::json::object();
    for (const auto& [k, v] : info.camera) cam[k] = v;
    js["camera"] = cam;
  }
  js["calibrated"] = calibrated;
  js["scale_m_per_px"] = NumOrNull(calibrated ? cal.scale_m_per_px : NAN);
  js["origin_px"] = {cal.origin_px.x, cal.origin_px.y};
  js["rotation_deg"] = o.rotation_deg;
  js["threshold"] = threshold;
  js["noise_sigma"] = bg.noise_sigma;
  js["polarity"] = pol == Polarity::kBright ? "bright" : "dark";
  js["out_dir"] = out_dir;
  if (want_c) {
    js[keys::kMass] = o.mass_kg;
    js[keys::kRadius] = o.radius_m;
    js[keys::kThickness] = o.thickness_m;
  }
  if (!std::isnan(o.spin_hz)) js[keys::kSpin] = o.spin_hz;
  js["k_definition"] =
      "k_D = -(a.v_hat)/|V|^2, k_M = (a.(z_hat x v_hat))/|V|^2, a with gravity removed (thesis "
      "3.1)";
  if (want_c)
    js["c_area"] =
        "edge-on area A = 2 r d = " + FormatDouble(area_m2) + " m^2; C = 2 m k / (rho A)";
  js["tracks"] = nlohmann::json::array();

  std::vector<std::pair<std::string, TrackTable>> tables;
  std::ostringstream text;
  text << "disctrack: " << input << ": " << frames << " frames"
       << (tr.expected_frames > frames + o.first_frame + 1
               ? " (of " + std::to_string(tr.expected_frames) + " announced)"
               : "")
       << " at " << FormatDouble(fps) << " frames/s (" << fps_source << "), "
       << (calibrated ? FormatDouble(cal.scale_m_per_px) + " m/px" : std::string("uncalibrated"))
       << ", " << tracks.size() << " track(s)\n";
  // Seeds born together (tracking/burst.h): each burst's launch point, in the summary and in the
  // files of its tracks.
  const auto burst_of = [&](int id) -> const Burst* {
    for (const Burst& b : tr.bursts) {
      if (std::find(b.tracks.begin(), b.tracks.end(), id) != b.tracks.end()) return &b;
    }
    return nullptr;
  };
  const auto origin_px_text = [](const Burst& b) {
    return FormatFixed(b.origin_px.x, 3) + " " + FormatFixed(b.origin_px.y, 3);
  };
  const auto origin_m_text = [](const Burst& b) {
    return FormatSig(b.origin_m.x, 7) + " " + FormatSig(b.origin_m.y, 7);
  };
  js["bursts"] = nlohmann::json::array();
  for (const Burst& b : tr.bursts) {
    nlohmann::json jb;
    jb["id"] = b.id;
    jb["tracks"] = b.tracks;
    jb["first_frame"] = b.first_frame;
    jb["separated_frame"] = b.separated_frame;
    jb["launch_frame"] = b.launch_frame;
    jb["launch_t_s"] = b.launch_frame / fps;
    jb["origin_px"] = {b.origin_px.x, b.origin_px.y};
    jb["origin_m"] = calibrated ? nlohmann::json({b.origin_m.x, b.origin_m.y}) : nlohmann::json();
    jb["spread_px"] = b.spread_px;
    js["bursts"].push_back(jb);
  }
  for (const VideoTrack& t : tracks) {
    char name[64];
    std::snprintf(name, sizeof name, "track_%03d.csv", t.id);
    TrackTable tt;
    if (calibrated) {
      tt.columns = {"frame",     "t_s",     "x_m",       "y_m",           "x_px",
                    "y_px",      "area_px", "intensity", "semi_major_px", "semi_minor_px",
                    "angle_deg", "quality", "sigma_px",  "sigma_m"};
    } else {
      tt.columns = {"frame",     "t_s",       "x_px",          "y_px",
                    "area_px",   "intensity", "semi_major_px", "semi_minor_px",
                    "angle_deg", "quality",   "sigma_px"};
    }
    for (std::size_t i = 0; i < t.points.size(); ++i) {
      const PixelTrackPoint& p = t.points[i];
      std::vector<double> row = {static_cast<double>(p.frame), t.t_s[i]};
      if (calibrated) {
        row.push_back(t.x_m[i]);
        row.push_back(t.y_m[i]);
      }
      // A burst's merged-frame point carries the uncertainty of its disc-image fit
      // (tracking/burst.h); every other point the detector's.
      const double sigma_px = p.sigma_px > 0 ? p.sigma_px : p.det.sigma_px;
      for (double v :
           {p.det.x_px, p.det.y_px, p.det.area_px, p.det.intensity, p.det.semi_major_px,
            p.det.semi_minor_px, p.det.angle_deg, static_cast<double>(p.det.quality), sigma_px}) {
        row.push_back(v);
      }
      if (calibrated) row.push_back(sigma_px * cal.scale_m_per_px);
      tt.rows.push_back(std::move(row));
    }
    const BallisticEstimate& k = t.ballistic;
    const bool have_k = k.valid;
    tt.metadata = {
        {"format", "discflight-track 1"},
        {"tool", "disctrack"},
        {"version", disc::Version()},
        {"command", o.command_line},
        {"source", input},
        {"track", std::to_string(t.id)},
        {"frame", calibrated
                      ? "lab x-y plane of the image: y up; x_px, y_px OpenCV image coordinates "
                        "(origin at the centre of the top-left pixel, y down)"
                      : "x_px, y_px OpenCV image coordinates (origin at the centre of the top-left "
                        "pixel, y down)"},
        {"fps", FormatDouble(fps)},
        {"fps_source", fps_source},
        {"container_fps", FormatDouble(info.container_fps)},
        {"reader", !info.reader.empty() ? info.reader
                   : info.is_sequence   ? "image sequence"
                                        : std::string("FFmpeg ") + info.codec +
                                            (info.raw_packets ? " (raw packets)" : "")},
        {"t_s", "frame / fps"},
        {"calibration", cal_text}};
    // What the file states about the recording (cine: camera_fps, exposure_s, trigger time).
    tt.metadata.insert(tt.metadata.end(), info.camera.begin(), info.camera.end());
    if (calibrated) {
      tt.metadata.insert(tt.metadata.end(), {{"scale_m_per_px", FormatDouble(cal.scale_m_per_px)},
                                             {"origin_px", FormatDouble(cal.origin_px.x) + " " +
                                                               FormatDouble(cal.origin_px.y)},
                                             {"origin_source", origin_text},
                                             {"rotation_deg", FormatDouble(o.rotation_deg)}});
    } else {
      tt.metadata.emplace_back("units", kUncalibratedNote);
    }
    tt.metadata.insert(
        tt.metadata.end(),
        {{"frame_range", std::to_string(o.first_frame) + " " + std::to_string(o.last_frame)},
         {"roi_px", std::to_string(roi.x) + " " + std::to_string(roi.y) + " " +
                        std::to_string(roi.width) + " " + std::to_string(roi.height)},
         {"polarity", pol == Polarity::kBright ? "bright" : "dark"},
         {"threshold", FormatDouble(threshold)},
         {"threshold_source", thr_source},
         {"noise_sigma", FormatDouble(bg.noise_sigma)},
         {"background", "median of " + std::to_string(bg.frames_used) + " frames sampled from " +
                            std::to_string(bg.frames_in_range) + " frames"},
         {"min_area_px", std::to_string(o.min_area_px)},
         {"max_area_px", std::to_string(o.max_area_px)},
         {"gate_px", FormatDouble(o.gate_px)},
         {"max_gap", std::to_string(o.max_gap)},
         {"min_length", std::to_string(o.min_length)},
         {"quality",
          "bit mask: 1 touches the frame/ROI edge (part of the seed is cut off and the centroid is "
          "biased towards the inside, by 1.5-3 px on bench_tracking's video where sigma_px says "
          "0.01-0.05: discfit leaves these points out), 2 merged (several seeds in one blob; a "
          "seed of a burst: position from a fit of disc images to the blob), 4 no ellipse; 0 "
          "clean"},
         {"sigma_px",
          "standard deviation of x_px and of y_px from the noise, the blob's contrast and size "
          "(propagated through the centroid, first order)" +
              std::string(calibrated ? "; sigma_m = sigma_px x scale_m_per_px" : "")}});
    if (const Burst* b = burst_of(t.id)) {
      std::string members;
      for (int id : b->tracks) members += (members.empty() ? "" : " ") + std::to_string(id);
      tt.SetMeta("burst", std::to_string(b->id) + " (tracks " + members + ")");
      tt.SetMeta("burst_origin_px", origin_px_text(*b));
      if (calibrated) tt.SetMeta("burst_origin_m", origin_m_text(*b));
      tt.SetMeta("burst_launch_frame", FormatFixed(b->launch_frame, 2));
      tt.SetMeta("burst_launch_t_s", FormatSig(b->launch_frame / fps, 7));
      tt.SetMeta("burst_merged_frames",
                 std::to_string(b->first_frame) + ".." + std::to_string(b->separated_frame - 1));
    }
    // What disctrack was told about the seed, for discfit (it reads these keys).
    if (want_c) {
      tt.SetMeta(keys::kMass, FormatDouble(o.mass_kg));
      tt.SetMeta(keys::kRadius, FormatDouble(o.radius_m));
      tt.SetMeta(keys::kThickness, FormatDouble(o.thickness_m));
    }
    if (!std::isnan(o.spin_hz)) tt.SetMeta(keys::kSpin, FormatDouble(o.spin_hz));

    std::vector<std::string> flags, warnings;
    if (!calibrated) flags.push_back("uncalibrated");
    if (fps_source == "container") flags.push_back("fps_from_container");
    nlohmann::json jt;
    jt["id"] = t.id;
    const std::string file = (fs::path(out_dir) / name).string();
    jt["file"] = file;
    jt["points"] = t.points.size();
    jt["clean_points"] = t.clean_points;
    jt["first_frame"] = t.points.front().frame;
    const Burst* burst = burst_of(t.id);
    jt["burst"] = burst ? nlohmann::json(burst->id) : nlohmann::json();
    jt["last_frame"] = t.points.back().frame;
    text << "  track " << t.id << ": " << t.points.size() << " points, frames "
         << t.points.front().frame << ".." << t.points.back().frame;
    double c_d = NAN, c_d_se = NAN, c_m = NAN, c_m_se = NAN;
    double k_d = NAN, k_d_se = NAN, k_m = NAN, k_m_se = NAN, speed = NAN, angle = NAN;
    if (have_k) {
      const auto pm = [](double v, double se) {
        return FormatDouble(v) + " +- " + (se >= 0 ? FormatDouble(se) : std::string("nan"));
      };
      k_d = k.k_d_per_m;
      k_m = k.k_m_per_m;
      k_d_se = k.k_d_stderr_per_m >= 0 ? k.k_d_stderr_per_m : NAN;
      k_m_se = k.k_m_stderr_per_m >= 0 ? k.k_m_stderr_per_m : NAN;
      speed = k.launch_speed_m_s;
      angle = k.launch_angle_deg;
      jt[keys::kLaunchSpeed] = k.launch_speed_m_s;
      jt[keys::kBeta0] = k.launch_angle_deg;
      jt[keys::kKD] = NumOrNull(k_d);
      jt[keys::kKDStderr] = NumOrNull(k_d_se);
      jt[keys::kKM] = NumOrNull(k_m);
      jt[keys::kKMStderr] = NumOrNull(k_m_se);
      jt["ballistic_points"] = k.points;
      jt["ballistic_outliers"] = k.outliers;
      jt["rms_residual_m"] = k.rms_residual_m;
      jt["noise_m"] = k.noise_m;
      jt["model_follows"] = k.model_follows;
      if (!k.note.empty()) jt["note"] = k.note;
      tt.SetMeta(keys::kLaunchSpeed, FormatDouble(k.launch_speed_m_s));
      tt.SetMeta(keys::kBeta0, FormatDouble(k.launch_angle_deg));
      tt.SetMeta(keys::kKD, pm(k.k_d_per_m, k.k_d_stderr_per_m));
      tt.SetMeta(keys::kKM, pm(k.k_m_per_m, k.k_m_stderr_per_m));
      tt.SetMeta("ballistic_method",
                 "whole-track fit of a point mass with constant k_D, k_M (ballistic/ballistic.h)");
      text << ", launch " << std::setprecision(4) << k.launch_speed_m_s << " m/s at "
           << k.launch_angle_deg << " deg, k_D " << k.k_d_per_m << " +- " << k.k_d_stderr_per_m
           << " 1/m, k_M " << k.k_m_per_m << " +- " << k.k_m_stderr_per_m << " 1/m";
      if (!k.model_follows) {
        text << " (the point-mass model does not follow this track: " << k.note << ")";
        flags.push_back("model_does_not_follow");
      }
      if (want_c) {
        const auto c = [&](double kk) {
          return CoefficientFromBallistic(kk, o.mass_kg, area_m2, o.rho_kg_m3);
        };
        c_d = c(k_d);
        c_m = c(k_m);
        c_d_se = std::isfinite(k_d_se) ? c(k_d_se) : NAN;
        c_m_se = std::isfinite(k_m_se) ? c(k_m_se) : NAN;
        jt[keys::kCD] = NumOrNull(c_d);
        jt[keys::kCDStderr] = NumOrNull(c_d_se);
        jt[keys::kCM] = NumOrNull(c_m);
        jt[keys::kCMStderr] = NumOrNull(c_m_se);
        tt.SetMeta(keys::kCD, pm(c_d, std::isfinite(c_d_se) ? c_d_se : -1));
        tt.SetMeta(keys::kCM, pm(c_m, std::isfinite(c_m_se) ? c_m_se : -1));
        tt.SetMeta("c_area", "edge-on 2 r d = " + FormatDouble(area_m2) + " m^2");
        text << ", C_D " << c_d << " +- " << c_d_se << ", C_M " << c_m << " +- " << c_m_se
             << " (edge-on area 2 r d)";
      }
      // Numbers that cannot be right, flagged where they are read.
      if (k_d < 0) {
        flags.push_back("negative_k_d");
        std::string w = "track " + std::to_string(t.id) + ": negative k_D (" + FormatSig(k_d, 3) +
                        (std::isfinite(k_d_se) ? " +- " + FormatSig(k_d_se, 2) : std::string()) +
                        " 1/m): drag cannot push a seed forward";
        if (std::isfinite(k_d_se) && -k_d < 2 * k_d_se) w += " (within 2 standard errors of 0)";
        w += fps_source == "container"
                 ? "; the frame rate is the container's " + FormatDouble(fps) +
                       " frames/s: a wrong rate gives exactly this (check --fps)"
                 : "; check --fps and the calibration";
        warnings.push_back(w);
      }
      if (k.launch_speed_m_s > 100 || k.launch_speed_m_s < 0.05) {
        flags.push_back("implausible_launch_speed");
        warnings.push_back("track " + std::to_string(t.id) + ": launch speed " +
                           FormatSig(k.launch_speed_m_s, 3) +
                           " m/s is implausible for a seed; check --fps (" + FormatDouble(fps) +
                           " frames/s, " + fps_source + ") and the calibration");
      }
    } else {
      bool merged = true;
      for (const PixelTrackPoint& p : t.points) merged = merged && (p.det.quality & kQualityMerged);
      if (!calibrated) {
        text << ", pixels only";
      } else {
        text << (merged ? ", several seeds as one blob (quality 2): no coefficients"
                        : ", too few clean points for the coefficients");
        flags.push_back(merged ? "merged" : "few_clean_points");
      }
      jt["merged"] = merged;
    }
    text << "\n";
    for (const std::string& w : warnings) {
      text << "disctrack: warning: " << w << "\n";
      err << "disctrack: warning: " << input << ": " << w << "\n";
    }
    jt["flags"] = flags;
    jt["warnings"] = warnings;
    js["tracks"].push_back(jt);
    tables.emplace_back(name, std::move(tt));
    std::vector<std::string> all_warnings = vo.warnings;
    all_warnings.insert(all_warnings.end(), warnings.begin(), warnings.end());
    std::string flag_text, warning_text;
    for (const std::string& f : flags) flag_text += (flag_text.empty() ? "" : ";") + f;
    for (const std::string& w : all_warnings)
      warning_text += (warning_text.empty() ? "" : " | ") + w;
    vo.rows.push_back({input, std::to_string(t.id), file, std::to_string(t.points.size()),
                       FormatDouble(fps), fps_source, Num(speed), Num(angle), Num(k_d), Num(k_d_se),
                       Num(k_m), Num(k_m_se), Num(c_d), Num(c_d_se), Num(c_m), Num(c_m_se),
                       flag_text.empty() ? "ok" : flag_text, warning_text});
    vo.warnings.insert(vo.warnings.end(), warnings.begin(), warnings.end());
  }
  for (const Burst& b : tr.bursts) {
    std::string members;
    for (int id : b.tracks) members += (members.empty() ? "" : ", ") + std::to_string(id);
    text << "  burst " << b.id << ": tracks " << members << " born together at frame "
         << b.first_frame << ", one blob until frame " << b.separated_frame - 1
         << " (merged points flagged, quality 2); origin (" << FormatFixed(b.origin_px.x, 2) << ", "
         << FormatFixed(b.origin_px.y, 2) << ") px";
    if (calibrated) {
      text << " = (" << FormatSig(b.origin_m.x, 5) << ", " << FormatSig(b.origin_m.y, 5) << ") m";
    }
    text << " at frame " << FormatFixed(b.launch_frame, 2) << " (t "
         << FormatSig(b.launch_frame / fps, 5) << " s)\n";
  }
  // The video-level warnings close the text summary, so that they are the last thing read.
  for (const std::string& w : vo.warnings) {
    if (w.rfind("track ", 0) != 0) text << "disctrack: warning: " << w << "\n";
  }
  js["warnings"] = vo.warnings;

  std::vector<unsigned char> png;
  if (o.qa) png = QaPicture(bg, tr.full_scale, tracks, tr.detections, cal, calibrated, roi);

  // The annotated video goes to a temporary file first (the slow part that can still fail).
  std::unique_ptr<AtomicPath> qa_video;
  if (!o.qa_video.empty()) {
    const fs::path vp(o.qa_video);
    if (!vp.parent_path().empty()) EnsureDirectory(vp.parent_path().string());
    qa_video = std::make_unique<AtomicPath>(o.qa_video);
    WriteQaVideo(*src, tracks, o.first_frame, frames, tr.full_scale, fps, qa_video->tmp());
  }

  // Write: every track file atomically, then remove stale tracks of an earlier run.
  EnsureDirectory(out_dir);
  for (const auto& [name, tt] : tables) {
    const std::string path = (fs::path(out_dir) / name).string();
    WriteTrackCsv(path, tt);
    vo.files.push_back(path);
  }
  if (o.qa) {
    const std::string qa_path = (fs::path(out_dir) / "qa.png").string();
    WriteFileAtomically(qa_path, std::string(png.begin(), png.end()));
    vo.files.push_back(qa_path);
  }
  if (qa_video) {
    qa_video->Commit();
    vo.files.push_back(o.qa_video);
  }
  const std::regex track_re("track_[0-9]{3,}\\.csv");
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out_dir, ec)) {
    const std::string fname = e.path().filename().string();
    if (!std::regex_match(fname, track_re)) continue;
    bool ours = false;
    for (const auto& tbl : tables) ours = ours || tbl.first == fname;
    if (!ours) fs::remove(e.path(), ec);
  }
  vo.tracks = static_cast<int>(tracks.size());
  vo.text = text.str();
  vo.json = std::move(js);
  return vo;
}

bool IsVideoFile(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* v : {".avi", ".mov", ".mp4", ".mkv", ".cine", ".m4v", ".mpg", ".webm"}) {
    if (ext == v) return true;
  }
  return false;
}

// The videos of the run, and whether they form a batch (one folder per video).
std::vector<std::string> ExpandInputs(const DisctrackOptions& o, bool* batch) {
  const std::vector<std::string> given =
      o.inputs.empty() ? std::vector<std::string>{o.input} : o.inputs;
  std::vector<std::string> videos;
  *batch = given.size() > 1;
  for (const std::string& in : given) {
    std::error_code ec;
    if (in.find('%') == std::string::npos && fs::is_directory(in, ec)) {
      std::vector<std::string> inside;
      for (const auto& e : fs::directory_iterator(in, ec)) {
        if (e.is_regular_file() && IsVideoFile(e.path())) inside.push_back(e.path().string());
      }
      if (!inside.empty()) {  // a folder of videos; otherwise a folder of images (one video)
        std::sort(inside.begin(), inside.end());
        videos.insert(videos.end(), inside.begin(), inside.end());
        *batch = true;
        continue;
      }
    }
    videos.push_back(in);
  }
  return videos;
}

// Folder names under --out for a batch: the video's name without its extension, made unique.
std::vector<std::string> BatchFolders(const std::vector<std::string>& videos) {
  std::vector<std::string> names;
  for (const std::string& v : videos) {
    fs::path p(v);
    while (!p.empty() && p.filename().empty()) p = p.parent_path();  // "frames/" -> "frames"
    std::string n = p.stem().string();
    if (n.empty() || n == "." || n == "..") n = "video";
    for (char& c : n) {
      if (c == '%') c = '_';
    }
    std::string unique = n;
    for (int k = 2; std::find(names.begin(), names.end(), unique) != names.end(); ++k) {
      unique = n + "_" + std::to_string(k);
    }
    names.push_back(unique);
  }
  return names;
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

void WriteSummaryCsv(const std::string& path, const DisctrackOptions& o,
                     const std::vector<std::vector<std::string>>& rows) {
  std::ostringstream s;
  s << "# format: " << kSummaryFormat << "\n# tool: disctrack\n# version: " << disc::Version()
    << "\n# command: " << o.command_line
    << "\n# flags: ok, or ;-separated: uncalibrated, fps_from_container, negative_k_d, "
       "implausible_launch_speed, model_does_not_follow, merged, few_clean_points, failed\n";
  const auto& cols = SummaryCsvColumns();
  for (std::size_t j = 0; j < cols.size(); ++j) s << (j ? "," : "") << cols[j];
  s << "\n";
  for (const auto& r : rows) {
    for (std::size_t j = 0; j < r.size(); ++j) s << (j ? "," : "") << CsvCell(r[j]);
    s << "\n";
  }
  WriteFileAtomically(path, s.str());
}

}  // namespace

const std::vector<std::string>& SummaryCsvColumns() {
  static const std::vector<std::string> c = {
      "source",           "track",         "file",    "points",        "fps",     "fps_source",
      keys::kLaunchSpeed, keys::kBeta0,    keys::kKD, keys::kKDStderr, keys::kKM, keys::kKMStderr,
      keys::kCD,          keys::kCDStderr, keys::kCM, keys::kCMStderr, "flags",   "warnings"};
  return c;
}

DisctrackResult RunDisctrack(const DisctrackOptions& o, std::ostream& out, std::ostream& err) {
  o.Validate();
  DisctrackResult result;
  const std::vector<std::string> videos = ExpandInputs(o, &result.batch);
  const std::vector<std::string> folders = BatchFolders(videos);
  const int n = static_cast<int>(videos.size());
  result.videos = n;

  using Clock = std::chrono::steady_clock;
  const auto t_start = Clock::now();
  double seconds_done = 0;  // wall time of the finished videos
  std::vector<std::vector<std::string>> rows;
  nlohmann::json batch_js;
  std::ostringstream text;
  for (int i = 0; i < n; ++i) {
    const std::string& video = videos[i];
    const std::string dir = result.batch ? (fs::path(o.out_dir) / folders[i]).string() : o.out_dir;
    const auto t_video = Clock::now();
    auto last_print = t_video;
    const std::string label = "disctrack: video " + std::to_string(i + 1) + " of " +
                              std::to_string(n) + " (" + fs::path(video).filename().string() + ")";
    VideoProgress progress = nullptr;
    if (o.progress > 0) {
      progress = [&, first_call = Clock::time_point(), first_done = 0L](long done,
                                                                        long expected) mutable {
        const auto now = Clock::now();
        if (first_done == 0) {  // tracking starts after the background scan: rate from here
          first_call = now;
          first_done = done;
          last_print = now;
          return;
        }
        const double since = std::chrono::duration<double>(now - last_print).count();
        if (since < (o.progress == 2 ? 0.25 : 5.0)) return;
        last_print = now;
        const double t = std::chrono::duration<double>(now - first_call).count();
        const double rate = t > 0 ? (done - first_done) / t : 0;
        // The container's frame count is an estimate (duration x stored rate); past it, unknown.
        if (expected > 0 && done > expected) expected = -1;
        std::string line = label + ": frame " + std::to_string(done) +
                           (expected > 0 ? " of " + std::to_string(expected) : std::string()) +
                           ", " + FormatSig(rate, 3) + " frames/s";
        if (expected > 0 && rate > 0) {
          const double elapsed = std::chrono::duration<double>(now - t_video).count();
          const double this_total = elapsed + (expected - done) / rate;
          const double per_video = (seconds_done + this_total) / (i + 1);
          const double eta = (expected - done) / rate + per_video * (n - i - 1);
          line += ", ETA " + FormatDuration(eta);
        }
        err << line << (o.progress == 2 ? "\r" : "\n") << std::flush;
      };
    }
    VideoOutcome vo;
    try {
      vo = TrackOneVideo(o, video, dir, progress, err);
    } catch (const Error& e) {
      if (!result.batch) throw;
      ++result.failed;
      err << (o.progress == 2 ? "\n" : "") << "disctrack: error: " << video << ": " << e.what()
          << "\n";
      std::vector<std::string> row(SummaryCsvColumns().size());
      row[0] = video;
      row[row.size() - 2] = "failed";
      row[row.size() - 1] = e.what();
      rows.push_back(row);
      text << "disctrack: " << video << ": failed: " << e.what() << "\n";
      batch_js["videos"].push_back({{"source", video}, {"error", e.what()}});
      seconds_done += std::chrono::duration<double>(Clock::now() - t_video).count();
      continue;
    }
    const double t = std::chrono::duration<double>(Clock::now() - t_video).count();
    seconds_done += t;
    if (o.progress > 0) {
      err << label << ": " << vo.frames << " frames in " << FormatDuration(t) << " ("
          << FormatSig(vo.frames / std::max(t, 1e-9), 3) << " frames/s), " << vo.tracks
          << " track(s)" << (o.progress == 2 ? "\033[K" : "") << "\n";
    }
    result.tracks += vo.tracks;
    result.frames += vo.frames;
    result.fps = vo.fps;
    result.fps_source = vo.fps_source;
    result.background_s += vo.background_s;
    result.tracking_s += vo.tracking_s;
    result.detect_link_s += vo.detect_link_s;
    result.files.insert(result.files.end(), vo.files.begin(), vo.files.end());
    for (const std::string& w : vo.warnings) {
      result.warnings.push_back(result.batch ? video + ": " + w : w);
    }
    rows.insert(rows.end(), vo.rows.begin(), vo.rows.end());
    text << vo.text;
    if (result.batch) {
      batch_js["videos"].push_back(vo.json);
    } else {
      batch_js = std::move(vo.json);
    }
    // Stream: summary.csv holds every finished video, so an interrupted batch keeps them.
    if (result.batch) WriteSummaryCsv((fs::path(o.out_dir) / "summary.csv").string(), o, rows);
  }
  result.summary_csv = (fs::path(o.out_dir) / "summary.csv").string();
  EnsureDirectory(o.out_dir);
  WriteSummaryCsv(result.summary_csv, o, rows);
  result.files.push_back(result.summary_csv);
  if (result.batch) {
    batch_js["tool"] = "disctrack";
    batch_js["version"] = disc::Version();
    batch_js["videos_total"] = n;
    batch_js["videos_failed"] = result.failed;
    batch_js["tracks"] = result.tracks;
    batch_js["wall_s"] = std::chrono::duration<double>(Clock::now() - t_start).count();
    text << "disctrack: " << n << " video(s), " << result.tracks << " track(s)";
    if (result.failed) text << ", " << result.failed << " failed";
    text << "; one folder per video in " << o.out_dir << "\n";
  }
  batch_js["summary_csv"] = result.summary_csv;
  text << "disctrack: summary of every track in " << result.summary_csv << "\n";
  result.summary_json = batch_js.dump(2);
  if (o.json) {
    out << result.summary_json << "\n";
  } else {
    out << text.str();
  }
  return result;
}

}  // namespace disc
