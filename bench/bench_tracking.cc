// Frames per second of disctrack on a 1024x512 8-bit noisy video with three seeds, stored raw
// (uncompressed, as high-speed cameras store it) and as FFV1: decoding alone, and decoding plus
// detection plus linking (RunDisctrack's tracking pass; the background scan is reported apart).
// Run pinned to one core for the figures:  taskset -c 0 bench_tracking [frames] [dir]
// The centroid section (issue 14) runs last; `bench_tracking --centroids` runs it alone.
//
// Measured 2026-12-13 on the shared 2-core build machine (load 3-4 from other builds, so +-40 %),
// 1000 frames, one core:
//   raw  decode only: OpenCV FFmpeg->BGR 0.60-1.15 ms/frame; raw packets 0.08-0.13 ms/frame
//   raw  disctrack pass 0.23-0.33 ms/frame (detection+linking 0.12-0.19 ms/frame); end to end
//        incl. background scan 1275-1910 frames/s; with --no-fast-raw 570-970 frames/s, detection+
//        linking 18-21 % of the BGR decode time
//   ffv1 decode only 10-18 ms/frame; detection+linking 1-2 % of it; end to end 36-50 frames/s (the
//        background scan decodes the video once more), 63-89 frames/s with --background-span 100
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <vector>

#include "apps/common/track_csv.h"
#include "apps/disctrack.h"
#include "apps/render.h"
#include "tracking/frame_source.h"
#include "tracking/synthetic_camera.h"
#include "tracking/track_video.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

void WriteSeed(const std::string& path, double x0, double y0, double vx, double vy, double t_end) {
  disc::TrackTable t;
  t.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s"};
  for (int i = 0; i <= 2000; ++i) {
    const double ts = t_end * i / 2000.0;
    t.rows.push_back({ts, x0 + vx * ts, y0 + vy * ts - 4.9 * ts * ts, vx, vy - 9.8 * ts});
  }
  disc::WriteTrackCsv(path, t);
}

double DecodeOnly(const std::string& path, long* frames) {
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  cv::Mat f;
  long n = 0;
  const auto t0 = Clock::now();
  while (cap.read(f)) ++n;
  *frames = n;
  return Seconds(t0);
}

// ---------------------------------------------------------------- centroids at the noise limit
// Issue 14 part 2: centroid error against the camera's truth and against the Cramér-Rao bound of
// each frame (tracking/synthetic_camera.h), and the estimated sigma_px against the measured
// scatter, on 120 frames of 320 x 160 px per scene, TrackVideo over the frames in memory.

class FramesInMemory : public disc::FrameSource {
 public:
  explicit FramesInMemory(std::vector<cv::Mat> frames) : frames_(std::move(frames)) {
    info_.path = "memory";
    info_.size = frames_.at(0).size();
    info_.depth = frames_[0].depth();
    info_.channels = frames_[0].channels();
  }
  bool Read(cv::Mat* frame) override {
    if (next_ >= frames_.size()) return false;
    *frame = frames_[next_++];
    return true;
  }
  bool Skip() override { return next_ < frames_.size() && ++next_ > 0; }
  void Rewind() override { next_ = 0; }

 private:
  std::vector<cv::Mat> frames_;
  std::size_t next_ = 0;
};

void CentroidScene(const std::string& name, disc::SyntheticCameraOptions cam,
                   const disc::SyntheticSeed& seed) {
  const double scale = 2e-4, fps = 2000;
  cam.width = 320, cam.height = 160;
  cam.scale_m_per_px = scale;
  cam.origin_px = {20, 130};
  cam.fps = fps;
  disc::SyntheticCamera camera(cam, {seed});
  std::vector<cv::Mat> frames;
  std::vector<disc::SeedTruth> truth;
  const long n_frames = 120;
  for (long f = 0; f < n_frames; ++f) frames.push_back(camera.Render(f, &truth));
  std::map<long, disc::SeedTruth> at;
  for (const disc::SeedTruth& t : truth) at[t.frame] = t;
  FramesInMemory src(frames);
  disc::TrackingOptions o;
  o.fps = fps;
  o.scale_m_per_px = scale;
  o.origin_px = {20, 130};
  const disc::TrackingResult r = disc::TrackVideo(src, o);
  double e2 = 0, c2 = 0, s2 = 0;
  long n = 0, nc = 0;
  for (const disc::VideoTrack& t : r.tracks) {
    for (const disc::PixelTrackPoint& p : t.points) {
      if (p.det.quality != 0) continue;
      const disc::SeedTruth& tr = at.at(p.frame);
      e2 += std::pow(p.det.x_px - tr.centroid_x_px, 2) + std::pow(p.det.y_px - tr.centroid_y_px, 2);
      s2 += p.det.sigma_px * p.det.sigma_px;
      ++n;
      if (p.frame % 3 == 0) {
        const disc::PositionBound b = disc::PositionCramerRao(cam, seed, p.frame);
        if (b.valid) c2 += b.x_px * b.x_px + b.y_px * b.y_px, ++nc;
      }
    }
  }
  if (n == 0 || nc == 0) {
    std::cout << "  " << name << ": no clean detection (" << r.tracks.size() << " tracks)\n";
    return;
  }
  const double rms = std::sqrt(e2 / n), crb = std::sqrt(c2 / nc);
  const double contrast = std::fabs(cam.disc_level - cam.background) / cam.noise_sigma;
  std::cout << "  " << name << " (contrast/noise " << contrast << "): " << n
            << " points, centroid RMS " << rms << " px (2-D), Cramer-Rao bound " << crb
            << " px, RMS/bound " << rms / crb << "; sigma_px " << std::sqrt(s2 / n)
            << " vs measured per-axis " << rms / std::sqrt(2.0) << "\n";
}

void CentroidSection() {
  std::cout << "centroids (issue 14): 2-D RMS error vs truth and vs the Cramer-Rao bound; seed "
               "at 1 m/s, exposure 0.1 ms (0.5 px blur), 8 bit\n";
  disc::SyntheticSeed seed;
  for (int i = 0; i <= 140; ++i) {
    const double t = -0.002 + i * 0.0005;
    seed.t_s.push_back(t);
    seed.x_m.push_back(0.004 + 0.5 * t);
    seed.y_m.push_back(0.004 + 0.2 * t - 4.9 * t * t);
    seed.vx_m_s.push_back(0.5);
    seed.vy_m_s.push_back(0.2 - 9.8 * t);
  }
  disc::SyntheticCameraOptions defaults;  // discsim render's defaults: bright, 0.01 noise
  defaults.exposure_s = 1e-4;
  defaults.gradient_x = 2e-4, defaults.gradient_y = -1e-4;
  CentroidScene("bright, gradient, render defaults, r 6.25 px", defaults, seed);
  disc::SyntheticCameraOptions dark = defaults;
  dark.background = 0.7, dark.disc_level = 0.12, dark.gradient_x = 8e-4;
  dark.noise_sigma = 0.015;
  CentroidScene("dark on backlit gradient", dark, seed);
  disc::SyntheticCameraOptions dim = defaults;
  dim.background = 0.1, dim.disc_level = 0.35, dim.texture = 0.03;
  CentroidScene("dim bright seed, textured", dim, seed);
  disc::SyntheticCameraOptions dimmer = dim;
  dimmer.disc_level = 0.22;
  CentroidScene("dimmer still, textured", dimmer, seed);
  disc::SyntheticSeed small = seed;
  small.radius_m = 6e-4;  // 3 px
  disc::SyntheticCameraOptions tex = dark;
  tex.background = 0.6, tex.disc_level = 0.15, tex.texture = 0.08;
  CentroidScene("dark 3 px seed, textured", tex, small);
}

// Issue 14: three seeds leaving one point together (10-12 m/s, 36-58 deg, 11 deg apart, as the
// issue's video), 1024x512 raw 8-bit with blur and noise; disctrack with and without the burst
// handling (tracking/burst.h): frames/s of the tracking pass and the tracks' first frames.
void BenchBursts(const fs::path& dir, long frames) {
  const double fps = 2000, t_end = frames / fps;
  const double speeds[3] = {10, 12, 11}, angles[3] = {36, 47, 58};
  disc::RenderOptions ro;
  for (int i = 0; i < 3; ++i) {
    const std::string p = (dir / ("burst" + std::to_string(i + 1) + ".csv")).string();
    const double a = angles[i] * 3.14159265358979 / 180;
    // Launched at t = 2 ms (frame 4) from (0.02, 0.02) m.
    disc::TrackTable t;
    t.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s"};
    for (int k = 0; k <= 2000; ++k) {
      const double ts = 0.002 + (t_end - 0.002) * k / 2000.0, u = ts - 0.002;
      const double vx = speeds[i] * std::cos(a), vy = speeds[i] * std::sin(a);
      t.rows.push_back({ts, 0.02 + vx * u, 0.02 + vy * u - 4.9 * u * u, vx, vy - 9.8 * u});
    }
    disc::WriteTrackCsv(p, t);
    ro.trajectories.push_back(p);
  }
  ro.width = 1024, ro.height = 512;
  ro.scale_m_per_px = 6e-4;
  ro.origin_px = {20, 490};
  ro.fps = fps;
  ro.frames = frames;
  ro.exposure_s = 1e-4;
  ro.noise_sigma = 0.01;
  ro.supersample = 4;
  ro.codec = "raw";
  ro.output = (dir / "burst_raw.mkv").string();
  if (!fs::exists(ro.output)) disc::RunRender(ro);
  std::cout << "  burst video (3 seeds from one point at frame 4, " << frames << " frames raw):\n";
  for (bool on : {false, true}) {
    disc::TrackingOptions o;
    o.fps = fps;
    o.scale_m_per_px = 6e-4;
    o.bursts = on;
    auto src = disc::FrameSource::Open(ro.output, true);
    const auto t0 = Clock::now();
    const disc::TrackingResult r = disc::TrackVideo(*src, o);
    const double total = Seconds(t0);
    std::string starts;
    for (const disc::VideoTrack& t : r.tracks)
      starts += (starts.empty() ? "" : ", ") + std::to_string(t.points.front().frame);
    std::cout << "    bursts " << (on ? "on " : "off") << ": decode+detect+link+bursts "
              << r.frames / (r.tracking_s + r.bursts_s) << " frames/s (burst handling "
              << 1e3 * r.bursts_s << " ms, " << r.bursts.size() << " burst(s)); end to end "
              << r.frames / total << " frames/s; " << r.tracks.size()
              << " tracks starting at frames " << starts << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  if (argc > 1 && std::string(argv[1]) == "--centroids") {  // that section only
    CentroidSection();
    return 0;
  }
  const long frames = argc > 1 ? std::stol(argv[1]) : 1000;
  const fs::path dir = argc > 2 ? fs::path(argv[2]) : fs::temp_directory_path() / "bench_tracking";
  fs::create_directories(dir);
  const double fps = 2000, t_end = frames / fps;
  // Three seeds crossing the frame at different times and speeds.
  WriteSeed((dir / "s1.csv").string(), 0.00, 0.02, 1.5, 1.2, t_end);
  WriteSeed((dir / "s2.csv").string(), 0.01, 0.05, 1.0, 0.2, t_end);
  WriteSeed((dir / "s3.csv").string(), 0.02, 0.01, 0.6, 1.6, t_end);
  disc::RenderOptions ro;
  ro.trajectories = {(dir / "s1.csv").string(), (dir / "s2.csv").string(),
                     (dir / "s3.csv").string()};
  ro.width = 1024, ro.height = 512;
  ro.scale_m_per_px = 2e-4;
  ro.origin_px = {20, 480};
  ro.fps = fps;
  ro.frames = frames;
  ro.radius_m = 8e-4;
  ro.exposure_s = 1e-4;
  ro.noise_sigma = 0.01;
  ro.supersample = 4;
  const char* names[] = {"raw", "ffv1"};
  std::cout << "bench_tracking: " << frames
            << " frames 1024x512 8-bit, noise 2.55 grey levels, 3 seeds\n";
  for (const char* codec : names) {
    ro.codec = codec;
    ro.output = (dir / (std::string(codec) + ".mkv")).string();
    if (!fs::exists(ro.output)) {
      const auto tr = Clock::now();
      disc::RunRender(ro);
      std::cout << "  rendered " << ro.output << " in " << Seconds(tr) << " s\n";
    }
    long n = 0;
    DecodeOnly(ro.output, &n);  // warm the page cache
    const double dec = DecodeOnly(ro.output, &n);
    std::cout << "  " << codec << ": decode only (OpenCV FFmpeg to BGR) " << n / dec
              << " frames/s (" << 1e3 * dec / n << " ms/frame)\n";
    double dec_packets = 0;
    {
      auto src = disc::FrameSource::Open(ro.output, true);
      if (src->info().raw_packets) {
        cv::Mat f;
        long m = 0;
        const auto t0 = Clock::now();
        while (src->Read(&f)) ++m;
        dec_packets = Seconds(t0);
        std::cout << "  " << codec << ": decode only (raw packets, disctrack's reader) "
                  << m / dec_packets << " frames/s (" << 1e3 * dec_packets / m << " ms/frame)\n";
      }
    }
    struct Variant {
      const char* name;
      bool fast;
      long span;
    };
    std::vector<Variant> variants = {{"default", true, 0}};
    if (dec_packets > 0) variants.push_back({"--no-fast-raw", false, 0});
    if (dec_packets == 0) variants.push_back({"--background-span 100", true, 100});
    for (const Variant& v : variants) {
      disc::DisctrackOptions o;
      o.input = ro.output;
      o.out_dir = (dir / (std::string(codec) + "_tracks")).string();
      o.fps = fps;
      o.scale_m_per_px = 2e-4;
      o.qa = false;
      o.raw_fast_path = v.fast;
      o.background_span = v.span;
      std::ostringstream out, err;
      const auto t0 = Clock::now();
      const disc::DisctrackResult r = disc::RunDisctrack(o, out, err);
      const double total = Seconds(t0);
      const double read = v.fast && dec_packets > 0 ? dec_packets : dec;
      std::cout << "  " << codec << " disctrack " << v.name << ": decode+detect+link "
                << r.frames / r.tracking_s << " frames/s (" << 1e3 * r.tracking_s / r.frames
                << " ms/frame; detection+linking " << 1e3 * r.detect_link_s / r.frames
                << " ms/frame = " << 100 * r.detect_link_s / read
                << " % of that reader's decode time); background scan " << r.background_s
                << " s; end to end " << r.frames / total << " frames/s; " << r.tracks
                << " tracks\n";
    }
  }
  BenchBursts(dir, frames);
  CentroidSection();
  return 0;
}
