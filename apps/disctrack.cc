#include "apps/disctrack.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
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

std::vector<unsigned char> QaPicture(const Background& bg, double full_scale,
                                     const std::vector<VideoTrack>& tracks,
                                     const std::vector<cv::Point2d>& stray, const Calibration& cal,
                                     const cv::Rect& roi) {
  // The background at its true brightness, compressed into 30..200 so the drawings stand out.
  cv::Mat grey, img;
  bg.image.convertTo(grey, CV_8U, 170.0 / full_scale, 30.0);
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
  cv::rectangle(img, roi, {90, 90, 90}, 1);
  for (const cv::Point2d& p : stray)
    cv::drawMarker(img, p, {140, 140, 140}, cv::MARKER_CROSS, 5, 1);
  const cv::Scalar colors[] = {{0, 0, 255},   {0, 200, 0},   {255, 80, 0},  {0, 200, 255},
                               {255, 0, 255}, {255, 255, 0}, {0, 128, 255}, {128, 0, 255}};
  for (const VideoTrack& t : tracks) {
    const cv::Scalar c = colors[(t.id - 1) % 8];
    std::vector<cv::Point> line;
    for (const PixelTrackPoint& p : t.points) {
      line.emplace_back(static_cast<int>(std::lround(p.det.x_px)),
                        static_cast<int>(std::lround(p.det.y_px)));
      cv::circle(img, line.back(), 1, c, -1);
    }
    cv::polylines(img, line, false, c, 1, cv::LINE_AA);
    const cv::Point at = line.front() + cv::Point(6, -6);
    cv::putText(img, std::to_string(t.id), at, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 3,
                cv::LINE_AA);
    cv::putText(img, std::to_string(t.id), at, cv::FONT_HERSHEY_SIMPLEX, 0.5, c, 1, cv::LINE_AA);
  }
  // Scale bar, bottom left: a round length near a fifth of the width.
  const double len_m = NiceLength(0.2 * img.cols * cal.scale_m_per_px);
  const int len_px = static_cast<int>(std::lround(len_m / cal.scale_m_per_px));
  const cv::Point a(10, img.rows - 12), b(10 + len_px, img.rows - 12);
  cv::line(img, a, b, {255, 255, 255}, 2);
  std::ostringstream label;
  if (len_m < 1) {
    label << len_m * 1000 << " mm";
  } else {
    label << len_m << " m";
  }
  cv::putText(img, label.str(), a + cv::Point(0, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
              {255, 255, 255}, 1, cv::LINE_AA);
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
  if (input.empty()) bad("input", "(none)", "give a video file, an image folder or a pattern");
  // A missing input is named before any option complaint (a printf pattern is checked later).
  if (input.find('%') == std::string::npos && !std::filesystem::exists(input)) {
    throw VideoError(input, "no such file or directory");
  }
  if (out_dir.empty()) bad("--out", "(empty)", "give an output folder");
  if (!(std::isfinite(fps) && fps >= 0)) bad("--fps", FormatDouble(fps), "must be > 0 frames/s");
  const bool has_scale = scale_m_per_px != 0;
  const bool has_points = !calib_points_px.empty() || calib_distance_m != 0;
  if (has_scale && has_points) {
    bad("--scale", FormatDouble(scale_m_per_px),
        "give either --scale or --calib-points with --calib-distance, not both");
  }
  if (!has_scale && !has_points) {
    bad("--scale", "(none)",
        "a calibration is required: --scale M_PER_PX or --calib-points X1 Y1 X2 Y2 with "
        "--calib-distance M");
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
  return t;
}

DisctrackResult RunDisctrack(const DisctrackOptions& o, std::ostream& out, std::ostream& err) {
  o.Validate();
  DisctrackResult result;
  std::unique_ptr<FrameSource> src = FrameSource::Open(o.input, o.raw_fast_path);
  const FrameSourceInfo info = src->info();

  // TrackVideo checks these too, naming TrackingOptions fields; here they speak the CLI's words.
  if (o.fps == 0) {
    if (info.container_fps <= 0) {
      throw TrackingOptionError("--fps: " + o.input +
                                " stores no frame rate (image sequence or "
                                "bare stream); give the camera rate with --fps");
    }
    err << "disctrack: warning: no --fps given; using the container's "
        << FormatDouble(info.container_fps)
        << " frames/s (high-speed containers often store a wrong rate)\n";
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

  const TrackingResult tr = TrackVideo(*src, ToTrackingOptions(o));
  for (const std::string& w : tr.warnings) {
    if (w.rfind("TrackingOptions.fps ", 0) == 0) continue;  // said above in the CLI's words
    err << "disctrack: warning: " << w << "\n";
  }
  const double fps = tr.fps;
  const std::string fps_source = tr.fps_source == FpsSource::kContainer ? "container" : "--fps";
  const long frames = tr.frames;
  const Calibration& cal = tr.calibration;
  const Background& bg = tr.background;
  const cv::Rect& roi = tr.roi;
  const std::vector<VideoTrack>& tracks = tr.tracks;
  const double threshold = tr.threshold;
  const Polarity pol = tr.polarity;
  result.background_s = tr.background_s;
  result.tracking_s = tr.tracking_s;
  result.detect_link_s = tr.detect_link_s;
  result.frames = frames;
  if (frames == 0) {
    throw VideoError(o.input, "no frame in the range starting at --first-frame " +
                                  std::to_string(o.first_frame));
  }
  if (tracks.empty()) {
    throw Error(o.input + ": no seed found in frames " + std::to_string(o.first_frame) + ".." +
                std::to_string(o.first_frame + frames - 1) + " (threshold " +
                FormatDouble(threshold) + " grey levels, noise sigma " +
                FormatDouble(bg.noise_sigma) + ", polarity " +
                (pol == Polarity::kBright ? "bright" : "dark") + ", tracks need " +
                std::to_string(o.min_length) +
                " points); try --threshold, --polarity, --min-area or --min-length");
  }

  // How the calibration, threshold and origin were chosen, in the CLI's words.
  std::string cal_text;
  if (o.scale_m_per_px != 0) {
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
  js["version"] = DISC_VERSION;
  js["source"] = o.input;
  js["frames"] = frames;
  js["frames_expected"] =
      tr.expected_frames > 0 ? nlohmann::json(tr.expected_frames) : nlohmann::json();
  js["fps"] = fps;
  js["fps_source"] = fps_source;
  js["container_fps"] = NumOrNull(info.container_fps > 0 ? info.container_fps : NAN);
  js["scale_m_per_px"] = cal.scale_m_per_px;
  js["origin_px"] = {cal.origin_px.x, cal.origin_px.y};
  js["rotation_deg"] = o.rotation_deg;
  js["threshold"] = threshold;
  js["noise_sigma"] = bg.noise_sigma;
  js["polarity"] = pol == Polarity::kBright ? "bright" : "dark";
  js["out_dir"] = o.out_dir;
  js["k_definition"] =
      "k_D = -(a.v_hat)/|V|^2, k_M = (a.(z_hat x v_hat))/|V|^2, a with gravity removed (thesis "
      "3.1)";
  if (want_c)
    js["c_area"] =
        "edge-on area A = 2 r d = " + FormatDouble(area_m2) + " m^2; C = 2 m k / (rho A)";
  js["tracks"] = nlohmann::json::array();

  std::vector<std::pair<std::string, TrackTable>> tables;
  std::ostringstream text;
  text << "disctrack: " << o.input << ": " << frames << " frames"
       << (tr.expected_frames > frames + o.first_frame + 1
               ? " (of " + std::to_string(tr.expected_frames) + " announced)"
               : "")
       << " at " << FormatDouble(fps) << " frames/s (" << fps_source << "), "
       << FormatDouble(cal.scale_m_per_px) << " m/px, " << tracks.size() << " track(s)\n";
  for (const VideoTrack& t : tracks) {
    char name[64];
    std::snprintf(name, sizeof name, "track_%03d.csv", t.id);
    TrackTable tt;
    tt.columns = {"frame",   "t_s",       "x_m",           "y_m",           "x_px",      "y_px",
                  "area_px", "intensity", "semi_major_px", "semi_minor_px", "angle_deg", "quality"};
    for (std::size_t i = 0; i < t.points.size(); ++i) {
      const PixelTrackPoint& p = t.points[i];
      tt.rows.push_back({static_cast<double>(p.frame), t.t_s[i], t.x_m[i], t.y_m[i], p.det.x_px,
                         p.det.y_px, p.det.area_px, p.det.intensity, p.det.semi_major_px,
                         p.det.semi_minor_px, p.det.angle_deg, static_cast<double>(p.det.quality)});
    }
    const BallisticEstimate& k = t.ballistic;
    const bool have_k = k.valid;
    tt.metadata = {
        {"format", "discflight-track 1"},
        {"tool", "disctrack"},
        {"version", DISC_VERSION},
        {"command", o.command_line},
        {"source", o.input},
        {"track", std::to_string(t.id)},
        {"frame",
         "lab x-y plane of the image: y up; x_px, y_px OpenCV image coordinates "
         "(origin at the centre of the top-left pixel, y down)"},
        {"fps", FormatDouble(fps)},
        {"fps_source", fps_source},
        {"container_fps", FormatDouble(info.container_fps)},
        {"reader", info.is_sequence ? "image sequence"
                                    : std::string("FFmpeg ") + info.codec +
                                          (info.raw_packets ? " (raw packets)" : "")},
        {"t_s", "frame / fps"},
        {"calibration", cal_text},
        {"scale_m_per_px", FormatDouble(cal.scale_m_per_px)},
        {"origin_px", FormatDouble(cal.origin_px.x) + " " + FormatDouble(cal.origin_px.y)},
        {"origin_source", origin_text},
        {"rotation_deg", FormatDouble(o.rotation_deg)},
        {"frame_range", std::to_string(o.first_frame) + " " + std::to_string(o.last_frame)},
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
        {"quality", "bit mask: 1 touches the frame/ROI edge, 2 merged, 4 no ellipse; 0 clean"}};
    nlohmann::json jt;
    jt["id"] = t.id;
    jt["file"] = (fs::path(o.out_dir) / name).string();
    jt["points"] = t.points.size();
    jt["clean_points"] = t.clean_points;
    jt["first_frame"] = t.points.front().frame;
    jt["last_frame"] = t.points.back().frame;
    text << "  track " << t.id << ": " << t.points.size() << " points, frames "
         << t.points.front().frame << ".." << t.points.back().frame;
    if (have_k) {
      const auto pm = [](double v, double se) {
        return FormatDouble(v) + " +- " + (se >= 0 ? FormatDouble(se) : std::string("nan"));
      };
      const double k_d_se = k.k_d_stderr_per_m, k_m_se = k.k_m_stderr_per_m;
      jt[keys::kLaunchSpeed] = k.launch_speed_m_s;
      jt[keys::kBeta0] = k.launch_angle_deg;
      jt[keys::kKD] = NumOrNull(k.k_d_per_m);
      jt[keys::kKDStderr] = NumOrNull(k_d_se >= 0 ? k_d_se : NAN);
      jt[keys::kKM] = NumOrNull(k.k_m_per_m);
      jt[keys::kKMStderr] = NumOrNull(k_m_se >= 0 ? k_m_se : NAN);
      jt["ballistic_points"] = k.points;
      jt["ballistic_outliers"] = k.outliers;
      jt["rms_residual_m"] = k.rms_residual_m;
      jt["noise_m"] = k.noise_m;
      jt["model_follows"] = k.model_follows;
      if (!k.note.empty()) jt["note"] = k.note;
      tt.SetMeta(keys::kLaunchSpeed, FormatDouble(k.launch_speed_m_s));
      tt.SetMeta(keys::kBeta0, FormatDouble(k.launch_angle_deg));
      tt.SetMeta(keys::kKD, pm(k.k_d_per_m, k_d_se));
      tt.SetMeta(keys::kKM, pm(k.k_m_per_m, k_m_se));
      tt.SetMeta("ballistic_method",
                 "whole-track fit of a point mass with constant k_D, k_M (ballistic/ballistic.h)");
      text << ", launch " << std::setprecision(4) << k.launch_speed_m_s << " m/s at "
           << k.launch_angle_deg << " deg, k_D " << k.k_d_per_m << " +- " << k_d_se << " 1/m, k_M "
           << k.k_m_per_m << " +- " << k_m_se << " 1/m";
      if (!k.model_follows)
        text << " (the point-mass model does not follow this track: " << k.note << ")";
      if (want_c) {
        const auto c = [&](double kk) {
          return CoefficientFromBallistic(kk, o.mass_kg, area_m2, o.rho_kg_m3);
        };
        jt[keys::kCD] = NumOrNull(c(k.k_d_per_m));
        jt[keys::kCDStderr] = NumOrNull(k_d_se >= 0 ? c(k_d_se) : NAN);
        jt[keys::kCM] = NumOrNull(c(k.k_m_per_m));
        jt[keys::kCMStderr] = NumOrNull(k_m_se >= 0 ? c(k_m_se) : NAN);
        tt.SetMeta(keys::kCD, pm(c(k.k_d_per_m), k_d_se >= 0 ? c(k_d_se) : -1));
        tt.SetMeta(keys::kCM, pm(c(k.k_m_per_m), k_m_se >= 0 ? c(k_m_se) : -1));
        tt.SetMeta("c_area", "edge-on 2 r d = " + FormatDouble(area_m2) + " m^2");
        text << ", C_D " << c(k.k_d_per_m) << " +- " << c(k_d_se) << ", C_M " << c(k.k_m_per_m)
             << " +- " << c(k_m_se) << " (edge-on area 2 r d)";
      }
    } else {
      bool merged = true;
      for (const PixelTrackPoint& p : t.points) merged = merged && (p.det.quality & kQualityMerged);
      text << (merged ? ", several seeds as one blob (quality 2): no coefficients"
                      : ", too few clean points for the coefficients");
      jt["merged"] = merged;
    }
    text << "\n";
    js["tracks"].push_back(jt);
    tables.emplace_back(name, std::move(tt));
  }

  std::vector<unsigned char> png;
  if (o.qa) png = QaPicture(bg, tr.full_scale, tracks, tr.detections, cal, roi);

  // The annotated video goes to a temporary file first (the slow part that can still fail).
  std::unique_ptr<AtomicPath> qa_video;
  if (!o.qa_video.empty()) {
    const fs::path vp(o.qa_video);
    if (!vp.parent_path().empty()) EnsureDirectory(vp.parent_path().string());
    qa_video = std::make_unique<AtomicPath>(o.qa_video);
    WriteQaVideo(*src, tracks, o.first_frame, frames, tr.full_scale, fps, qa_video->tmp());
  }

  // Write: every track file atomically, then remove stale tracks of an earlier run.
  EnsureDirectory(o.out_dir);
  for (const auto& [name, tt] : tables) {
    const std::string path = (fs::path(o.out_dir) / name).string();
    WriteTrackCsv(path, tt);
    result.files.push_back(path);
  }
  if (o.qa) {
    const std::string qa_path = (fs::path(o.out_dir) / "qa.png").string();
    WriteFileAtomically(qa_path, std::string(png.begin(), png.end()));
    result.files.push_back(qa_path);
  }
  if (qa_video) {
    qa_video->Commit();
    result.files.push_back(o.qa_video);
  }
  const std::regex track_re("track_[0-9]{3,}\\.csv");
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(o.out_dir, ec)) {
    const std::string fname = e.path().filename().string();
    if (!std::regex_match(fname, track_re)) continue;
    bool ours = false;
    for (const auto& tbl : tables) ours = ours || tbl.first == fname;
    if (!ours) fs::remove(e.path(), ec);
  }

  result.tracks = static_cast<int>(tracks.size());
  result.fps = fps;
  result.fps_source = fps_source;
  result.summary_json = js.dump(2);
  if (o.json) {
    out << result.summary_json << "\n";
  } else {
    out << text.str();
  }
  return result;
}

}  // namespace disc
