#include "tracking/track_video.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/format.h"
#include "core/units.h"

namespace disc {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

[[noreturn]] void Bad(const std::string& field, const std::string& value, const std::string& rule) {
  throw TrackingOptionError("TrackingOptions." + field + " = " + value + ": " + rule);
}

std::string RectText(const cv::Rect& r) {
  return std::to_string(r.x) + " " + std::to_string(r.y) + " " + std::to_string(r.width) + " " +
         std::to_string(r.height);
}

// Decides bright or dark from the excess signal beyond the threshold on a pixel grid: the sign
// holding more of it wins. The background's sample frames are tried first (no extra decoding);
// if they show no seed, frames are read from the start of the range until one shows.
Polarity DetectPolarity(FrameSource& src, const Background& bg, const cv::Rect& roi,
                        double threshold, long first, long last) {
  double pos = 0, neg = 0;
  const int step = 2;
  auto accumulate = [&](const cv::Mat& grey) {
    for (int y = roi.y; y < roi.y + roi.height; y += step) {
      const float* b = bg.image.ptr<float>(y);
      for (int x = roi.x; x < roi.x + roi.width; x += step) {
        const double v =
            grey.depth() == CV_16U ? grey.ptr<unsigned short>(y)[x] : grey.ptr<unsigned char>(y)[x];
        const double d = v - b[x];
        if (d > threshold) pos += d - threshold;
        if (d < -threshold) neg += -d - threshold;
      }
    }
  };
  for (const cv::Mat& s : bg.samples) accumulate(s);
  if (pos + neg > 10 * threshold) return neg > pos ? Polarity::kDark : Polarity::kBright;
  src.Rewind();
  for (long i = 0; i < first; ++i) src.Skip();
  cv::Mat frame, grey;
  for (long f = first; last < 0 || f <= last; ++f) {
    if (!src.Read(&frame)) break;
    if (frame.channels() == 3) {
      cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    } else {
      grey = frame;
    }
    accumulate(grey);
    if (pos + neg > 10 * threshold) break;
  }
  src.Rewind();
  return neg > pos ? Polarity::kDark : Polarity::kBright;
}

}  // namespace

void TrackingOptions::Validate() const {
  if (!(std::isfinite(fps) && fps >= 0)) Bad("fps", FormatDouble(fps), "must be > 0 frames/s");
  const bool has_scale = scale_m_per_px != 0;
  const bool has_points = !calib_points_px.empty() || calib_distance_m != 0;
  if (has_scale && has_points) {
    Bad("scale_m_per_px", FormatDouble(scale_m_per_px),
        "give either scale_m_per_px or calib_points_px with calib_distance_m, not both");
  }
  if (has_scale && !(std::isfinite(scale_m_per_px) && scale_m_per_px > 0)) {
    Bad("scale_m_per_px", FormatDouble(scale_m_per_px),
        "must be a finite number of metres per pixel > 0");
  }
  if (has_points) {
    if (calib_points_px.size() != 4)
      Bad("calib_points_px", FormatList(calib_points_px, " "), "needs four numbers x1 y1 x2 y2");
    for (double v : calib_points_px) {
      if (!std::isfinite(v))
        Bad("calib_points_px", FormatList(calib_points_px, " "), "must be finite");
    }
    ScaleFromPoints({calib_points_px[0], calib_points_px[1]},
                    {calib_points_px[2], calib_points_px[3]}, calib_distance_m);
  }
  if (!origin_px.empty() &&
      (origin_px.size() != 2 || !std::isfinite(origin_px[0]) || !std::isfinite(origin_px[1]))) {
    Bad("origin_px", FormatList(origin_px, " "), "needs two finite numbers x y (pixels)");
  }
  if (!std::isfinite(rotation_deg))
    Bad("rotation_deg", FormatDouble(rotation_deg), "must be finite");
  if (first_frame < 0) Bad("first_frame", std::to_string(first_frame), "must be >= 0");
  if (last_frame >= 0 && last_frame < first_frame) {
    Bad("last_frame", std::to_string(last_frame),
        "must be >= first_frame (" + std::to_string(first_frame) + ") or -1");
  }
  if (!roi_px.empty() &&
      (roi_px.size() != 4 || roi_px[2] < 8 || roi_px[3] < 8 || roi_px[0] < 0 || roi_px[1] < 0)) {
    Bad("roi_px",
        roi_px.size() == 4 ? RectText({roi_px[0], roi_px[1], roi_px[2], roi_px[3]})
                           : "(" + std::to_string(roi_px.size()) + " numbers)",
        "needs x y w h with x, y >= 0 and w, h >= 8");
  }
  if (polarity != "auto" && polarity != "bright" && polarity != "dark") {
    Bad("polarity", polarity, "must be bright, dark or auto");
  }
  if (!(std::isfinite(threshold) && threshold >= 0))
    Bad("threshold", FormatDouble(threshold), "must be >= 0 (0: automatic)");
  if (!(std::isfinite(threshold_sigma) && threshold_sigma > 0))
    Bad("threshold_sigma", FormatDouble(threshold_sigma), "must be > 0");
  if (min_area_px < 1) Bad("min_area_px", std::to_string(min_area_px), "must be >= 1");
  if (max_area_px < min_area_px)
    Bad("max_area_px", std::to_string(max_area_px), "must be >= min_area_px");
  if (background_frames < 3)
    Bad("background_frames", std::to_string(background_frames), "must be >= 3");
  if (background_span < 0) Bad("background_span", std::to_string(background_span), "must be >= 0");
  if (acquire_every < 1) Bad("acquire_every", std::to_string(acquire_every), "must be >= 1");
  if (read_ahead < 0 || read_ahead > 64)
    Bad("read_ahead", std::to_string(read_ahead), "must be in [0, 64] frames");
  if (acquire_stride < 1 || acquire_stride > 16)
    Bad("acquire_stride", std::to_string(acquire_stride), "must be in [1, 16]");
  if (!(gate_px > 0)) Bad("gate_px", FormatDouble(gate_px), "must be > 0 pixels");
  if (!(max_step_px > 0)) Bad("max_step_px", FormatDouble(max_step_px), "must be > 0 pixels");
  if (max_gap < 0) Bad("max_gap", std::to_string(max_gap), "must be >= 0");
  if (min_length < 5) Bad("min_length", std::to_string(min_length), "must be >= 5");
  if (!(std::isfinite(g_m_s2) && g_m_s2 >= 0)) Bad("g_m_s2", FormatDouble(g_m_s2), "must be >= 0");
}

void EstimateTrackBallistic(const TrackingOptions& options, VideoTrack* track) {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> r;
  for (std::size_t i = 0; i < track->points.size(); ++i) {
    if (track->points[i].det.quality != 0) continue;
    t.push_back(track->t_s[i]);
    r.emplace_back(track->x_m[i], track->y_m[i], 0.0);
  }
  track->clean_points = static_cast<int>(t.size());
  BallisticOptions bo;
  bo.g_m_s2 = options.g_m_s2;
  track->ballistic = EstimateBallistic(t, r, /*has_z=*/false, bo);
}

TrackingResult TrackVideo(FrameSource& source, const TrackingOptions& o,
                          const TrackingProgress& progress) {
  o.Validate();
  TrackingResult result;
  const FrameSourceInfo info = source.info();
  result.container_fps = info.container_fps;

  // Frame rate and its origin.
  result.fps = o.fps;
  if (o.fps == 0) {
    if (info.container_fps <= 0) {
      throw TrackingOptionError("TrackingOptions.fps = 0: " + info.path +
                                " stores no frame rate (image sequence or bare stream); give "
                                "the camera rate");
    }
    result.fps = info.container_fps;
    result.fps_source = FpsSource::kContainer;
    result.warnings.push_back("TrackingOptions.fps = 0: using the container's " +
                              FormatDouble(result.fps) +
                              " frames/s (high-speed containers often store a wrong rate)");
  }
  const double fps = result.fps;

  // Calibration (the origin may wait for the first detection).
  Calibration& cal = result.calibration;
  result.calibrated = o.Calibrated();
  if (!result.calibrated) {
    cal.scale_m_per_px = 0;  // pixels only: no metres, no ballistic estimate
  } else if (o.scale_m_per_px != 0) {
    cal.scale_m_per_px = o.scale_m_per_px;
  } else {
    cal.scale_m_per_px =
        ScaleFromPoints({o.calib_points_px[0], o.calib_points_px[1]},
                        {o.calib_points_px[2], o.calib_points_px[3]}, o.calib_distance_m);
  }
  cal.rotation_rad = o.rotation_deg * kPi / 180.0;

  const cv::Rect frame_rect(0, 0, info.size.width, info.size.height);
  cv::Rect roi = frame_rect;
  if (!o.roi_px.empty()) {
    roi = cv::Rect(o.roi_px[0], o.roi_px[1], o.roi_px[2], o.roi_px[3]);
    if ((roi & frame_rect) != roi) {
      Bad("roi_px", RectText(roi),
          "must lie inside the " + std::to_string(info.size.width) + "x" +
              std::to_string(info.size.height) + " frame");
    }
  }
  result.roi = roi;

  // Background and threshold.
  const auto t_bg0 = Clock::now();
  BackgroundOptions bo;
  bo.frames = o.background_frames;
  bo.first_frame = o.first_frame;
  bo.last_frame = o.last_frame;
  bo.span = o.background_span;
  result.background = EstimateBackground(source, bo);
  const Background& bg = result.background;
  result.full_scale = info.depth == CV_16U ? 65535.0 : 255.0;
  // A floor keeps a noise-free (synthetic) video from giving a zero threshold.
  const double floor_thr = 2.0 * result.full_scale / 255.0;
  const double threshold =
      o.threshold > 0 ? o.threshold : std::max(floor_thr, o.threshold_sigma * bg.noise_sigma);
  result.threshold = threshold;
  Polarity pol = o.polarity == "dark" ? Polarity::kDark : Polarity::kBright;
  if (o.polarity == "auto")
    pol = DetectPolarity(source, bg, roi, threshold, o.first_frame, o.last_frame);
  result.polarity = pol;
  result.background.samples.clear();  // only the polarity needs them
  result.background_s = Seconds(t_bg0, Clock::now());

  DetectorOptions dop;
  dop.polarity = pol;
  dop.threshold = threshold;
  dop.min_area_px = o.min_area_px;
  dop.max_area_px = o.max_area_px;
  dop.acquire_stride = o.acquire_stride;
  dop.grey_bgr = info.grey_bgr;
  dop.noise_sigma = bg.noise_sigma;
  dop.background_frames = bg.frames_used;
  dop.scalar_acquisition = o.scalar_acquisition;
  const Detector detector(bg.image, dop, roi);
  LinkerOptions lop;
  lop.gate_px = o.gate_px;
  lop.max_step_px = o.max_step_px;
  lop.max_gap = o.max_gap;
  lop.min_length = o.min_length;
  Linker linker(lop, roi);
  LinkerOptions back_lop = lop;  // the look-back keeps every fragment of two or more points
  back_lop.min_length = 2;

  // One pass: search windows around the predictions on every frame; the full-frame acquisition
  // for new seeds every acquire_every frames, each seed it finds followed back through the frames
  // kept since the previous acquisition (a ring of them: the decoded frames themselves, no copy).
  const auto t0 = Clock::now();
  double t_detect = 0;
  source.Rewind();
  for (long i = 0; i < o.first_frame; ++i) {
    if (!source.Skip()) break;
  }
  const long every = o.acquire_every;
  std::vector<cv::Mat> ring(static_cast<std::size_t>(every));
  std::vector<std::vector<Detection>> ring_dets(ring.size());  // what the linker was given
  auto slot = [&](long f) { return static_cast<std::size_t>((f - o.first_frame) % every); };
  auto record = [&](const std::vector<Detection>& dets) {
    for (const Detection& d : dets) {
      if (result.detections.size() < 200000) result.detections.emplace_back(d.x_px, d.y_px);
    }
  };
  std::vector<cv::Rect> windows;  // of the last frame read
  long last_acquired = o.first_frame - 1;
  // Acquisition on frame f (its windows' detections already linked), and the look-back.
  auto acquire = [&](long f) {
    const std::vector<Detection> found =
        detector.AcquireNew(ring[slot(f)], windows, ring_dets[slot(f)]);
    record(found);
    const long back_to = last_acquired + 1;
    last_acquired = f;
    if (found.empty()) return;
    // Backwards in time the same linker follows each new seed (time index f - g for frame g);
    // blobs the forward pass had already been given belong to its tracks and are left out.
    Linker back(back_lop, roi);
    back.Update(0, found);
    for (long g = f - 1; g >= back_to && back.live_tracks() > 0; --g) {
      std::vector<Detection> hints;  // per window, its track's last detection (the fit's start)
      const std::vector<cv::Rect> w = back.SearchWindows(f - g, &hints);
      const std::vector<Detection> d =
          Unknown(detector.DetectFrame(ring[slot(g)], w, false, hints), ring_dets[slot(g)]);
      record(d);
      back.Update(f - g, d);
    }
    std::vector<bool> extended(found.size(), false);
    for (const PixelTrack& t : back.Finish()) {
      if (t.points.front().frame != 0) continue;  // a fragment of another blob
      std::size_t j = 0;
      while (j < found.size() && !(found[j].x_px == t.points.front().det.x_px &&
                                   found[j].y_px == t.points.front().det.y_px))
        ++j;
      if (j == found.size() || extended[j]) continue;
      extended[j] = true;
      std::vector<PixelTrackPoint> pts;
      for (auto it = t.points.rbegin(); it != t.points.rend(); ++it)
        pts.push_back({f - it->frame, it->det});
      linker.AddTrack(std::move(pts));
    }
    for (std::size_t j = 0; j < found.size(); ++j) {
      if (!extended[j]) linker.AddTrack({{f, found[j]}});
    }
  };
  long frames = 0, last_read = -1;
  bool ran_out = false;  // the source ended before the range did
  std::unique_ptr<FrameReadAhead> ahead;
  // Raw packets cost less to read than the hand-over between threads (bench_tracking): read
  // on this thread.
  if (o.read_ahead > 0 && !info.raw_packets) {
    const long count = o.last_frame < 0 ? -1 : o.last_frame - o.first_frame + 1;
    ahead = std::make_unique<FrameReadAhead>(source, count, o.read_ahead);
  }
  for (long f = o.first_frame; o.last_frame < 0 || f <= o.last_frame; ++f) {
    cv::Mat& frame = ring[slot(f)];
    if (!(ahead ? ahead->Read(&frame) : source.Read(&frame))) {
      ran_out = true;
      break;
    }
    const auto td = Clock::now();
    ++frames;
    last_read = f;
    // Per window, its track's last detection: the centroid fit starts from its shape.
    std::vector<Detection> hints;
    windows = linker.SearchWindows(f, &hints);
    std::vector<Detection>& dets = ring_dets[slot(f)];
    dets = detector.DetectFrame(frame, windows, false, hints);
    linker.Update(f, dets);
    record(dets);
    if ((f - o.first_frame) % every == 0) acquire(f);
    t_detect += Seconds(td, Clock::now());
    if (progress) progress(f, frames);
  }
  if (frames > 0 && last_acquired != last_read) {  // a seed of the last frames
    const auto td = Clock::now();
    acquire(last_read);
    t_detect += Seconds(td, Clock::now());
  }
  ahead.reset();  // joins the reader before the source is touched again
  result.tracking_s = Seconds(t0, Clock::now());
  result.detect_link_s = t_detect;
  result.frames = frames;
  result.expected_frames = std::max(0L, info.frame_count);
  // A video that ends early is truncated or corrupt: FFmpeg stops at the first frame it cannot
  // decode and says nothing. One frame of slack for the rounding of duration x rate.
  const long decoded_end = o.first_frame + frames;
  if (ran_out && frames > 0 && info.frame_count > 0 && decoded_end + 1 < info.frame_count) {
    result.warnings.push_back("FrameSource: " + info.path + ": decoded " +
                              std::to_string(decoded_end) + " of the " +
                              std::to_string(info.frame_count) +
                              " frames the container announces; the video is truncated or "
                              "corrupt after frame " +
                              std::to_string(decoded_end - 1));
  }
  std::vector<PixelTrack> tracks = linker.Finish();
  if (o.bursts) {
    const auto tb = Clock::now();
    result.bursts = ResolveBursts(source, detector, bg.image, bg.noise_sigma, o.first_frame,
                                  BurstOptions(), &tracks);
    result.bursts_s = Seconds(tb, Clock::now());
  }

  if (!o.origin_px.empty()) {
    cal.origin_px = {o.origin_px[0], o.origin_px[1]};
  } else if (!tracks.empty()) {
    cal.origin_px = {tracks[0].points[0].det.x_px, tracks[0].points[0].det.y_px};
    result.origin_from_detection = true;
  }
  if (result.calibrated) cal.Validate();
  for (Burst& b : result.bursts) {
    if (result.calibrated) b.origin_m = cal.ToMetres(b.origin_px);
  }

  for (PixelTrack& t : tracks) {
    VideoTrack vt;
    vt.id = t.id;
    vt.points = std::move(t.points);
    for (const PixelTrackPoint& p : vt.points) {
      vt.t_s.push_back(static_cast<double>(p.frame) / fps);
      if (!result.calibrated) continue;
      const cv::Point2d m = cal.ToMetres({p.det.x_px, p.det.y_px});
      vt.x_m.push_back(m.x);
      vt.y_m.push_back(m.y);
    }
    if (result.calibrated) {
      EstimateTrackBallistic(o, &vt);
    } else {
      for (const PixelTrackPoint& p : vt.points) vt.clean_points += p.det.quality == 0;
      vt.ballistic.valid = false;
      vt.ballistic.note = "uncalibrated: launch speed, k_D and k_M need metres";
    }
    result.tracks.push_back(std::move(vt));
  }
  return result;
}

}  // namespace disc
