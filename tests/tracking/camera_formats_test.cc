// The cameras' formats (issue 14, part 4). Phantom .cine: round trips through the test suite's
// writer at 8 and 16 bit, the recording settings in the track metadata, disctrack on a cine equal
// to disctrack on the same frames as a PNG sequence, and bad headers that name the file and the
// fault. 16-bit grey video (FFV1 gray16le, raw gray16le in MKV and AVI, made by the ffmpeg CLI of
// scripts/install-deps.sh) read through libavcodec with every bit kept.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "apps/common/track_csv.h"
#include "apps/disctrack.h"
#include "apps/render.h"
#include "cine_writer.h"
#include "core/error.h"
#include "test_util.h"
#include "tracking/cine_source.h"
#include "tracking/frame_source.h"

namespace disc {
namespace {

namespace fs = std::filesystem;
using testing::CineWriteOptions;
using testing::PatchFile;
using testing::TempDir;
using testing::WriteCine;

std::vector<cv::Mat> RandomFrames(int n, int type, cv::Size size, unsigned seed) {
  cv::RNG rng(seed);
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) {
    cv::Mat m(size, type);
    rng.fill(m, cv::RNG::UNIFORM, 0, type == CV_16UC1 ? 65536 : 256);
    out.push_back(m);
  }
  return out;
}

std::string Camera(const FrameSourceInfo& info, const std::string& key) {
  for (const auto& [k, v] : info.camera) {
    if (k == key) return v;
  }
  return "(missing " + key + ")";
}

void ExpectSameFrames(FrameSource& src, const std::vector<cv::Mat>& frames) {
  cv::Mat f;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_TRUE(src.Read(&f)) << "frame " << i;
    ASSERT_EQ(f.type(), frames[i].type()) << "frame " << i;
    ASSERT_EQ(f.size(), frames[i].size()) << "frame " << i;
    EXPECT_EQ(cv::norm(f, frames[i], cv::NORM_INF), 0.0) << "frame " << i;
  }
  EXPECT_FALSE(src.Read(&f));
}

TEST(Cine, EightBitRoundTripWithRateExposureAndTrigger) {
  TempDir dir;
  // An odd size, so a row-order or stride mistake cannot hide.
  const auto frames = RandomFrames(5, CV_8UC1, cv::Size(37, 23), 1);
  CineWriteOptions o;
  o.frame_rate = 2000;
  o.shutter_ns = 123456;
  o.trigger_seconds = 1700000000;    // 2023-11-14T22:13:20Z
  o.trigger_fractions = 1073741824;  // 0.25 s
  o.first_image_no = -3;
  const std::string path = (dir / "a.cine").string();
  WriteCine(path, frames, o);
  auto src = FrameSource::Open(path);
  const FrameSourceInfo& info = src->info();
  EXPECT_EQ(info.size, cv::Size(37, 23));
  EXPECT_EQ(info.depth, CV_8U);
  EXPECT_EQ(info.channels, 1);
  EXPECT_EQ(info.frame_count, 5);
  EXPECT_EQ(info.container_fps, 2000.0);
  EXPECT_TRUE(info.fps_from_camera);
  EXPECT_EQ(info.reader, "Phantom cine, 8-bit grey (8 bits used)");
  EXPECT_EQ(Camera(info, "camera_fps"), "2000");
  EXPECT_EQ(Camera(info, "exposure_s"), "0.000123456");
  EXPECT_EQ(Camera(info, "exposure_source"), "SETUP.ShutterNs");
  EXPECT_EQ(Camera(info, "trigger_time_utc"), "2023-11-14T22:13:20.250000Z");
  EXPECT_EQ(Camera(info, "first_image_no"), "-3");
  EXPECT_EQ(Camera(info, "trigger_t_s"), "0.0015");
  EXPECT_EQ(Camera(info, "camera_serial"), "12345");
  ExpectSameFrames(*src, frames);
  // Rewind and Skip land on the right images.
  src->Rewind();
  ASSERT_TRUE(src->Skip());
  ASSERT_TRUE(src->Skip());
  cv::Mat f;
  ASSERT_TRUE(src->Read(&f));
  EXPECT_EQ(cv::norm(f, frames[2], cv::NORM_INF), 0.0);
  EXPECT_EQ(src->position(), 3);
}

TEST(Cine, SixteenBitRoundTripBothRowOrders) {
  TempDir dir;
  const auto frames = RandomFrames(4, CV_16UC1, cv::Size(31, 17), 2);
  for (bool bottom_up : {true, false}) {
    CineWriteOptions o;
    o.bottom_up = bottom_up;
    o.annotation_size = 8;  // the smallest annotation block: sizes only
    const std::string path = (dir / (bottom_up ? "up.cine" : "down.cine")).string();
    WriteCine(path, frames, o);
    auto src = FrameSource::Open(path);
    EXPECT_EQ(src->info().depth, CV_16U);
    EXPECT_EQ(Camera(src->info(), "bit_depth"), "16");
    ExpectSameFrames(*src, frames);
  }
  // A 12-bit camera stores 0..4095 in 16-bit words; the values come back as stored.
  std::vector<cv::Mat> twelve;
  for (const cv::Mat& f : frames) twelve.push_back(f / 16);
  CineWriteOptions o;
  o.real_bpp = 12;
  WriteCine((dir / "twelve.cine").string(), twelve, o);
  auto src = FrameSource::Open((dir / "twelve.cine").string());
  EXPECT_EQ(src->info().reader, "Phantom cine, 16-bit grey (12 bits used)");
  EXPECT_EQ(Camera(src->info(), "bit_depth"), "12");
  ExpectSameFrames(*src, twelve);
}

TEST(Cine, OlderSetupWithoutShutterNsGivesTheMicrosecondShutter) {
  TempDir dir;
  CineWriteOptions o;
  o.setup_length = 1000;  // ends before ShutterNs (offset 1568): software before release 631
  o.shutter_us = 250;
  o.frame_rate = 5000;
  WriteCine((dir / "old.cine").string(), RandomFrames(2, CV_8UC1, cv::Size(8, 8), 3), o);
  auto src = FrameSource::Open((dir / "old.cine").string());
  EXPECT_EQ(src->info().container_fps, 5000.0);
  EXPECT_EQ(Camera(src->info(), "exposure_s"), "0.00025");
  EXPECT_EQ(Camera(src->info(), "exposure_source"), "SETUP.Shutter (microseconds)");
}

// Each corruption of a good file, and the words its error must contain.
TEST(Cine, BadHeadersNameTheFileAndTheFault) {
  TempDir dir;
  const auto frames = RandomFrames(3, CV_8UC1, cv::Size(16, 10), 4);
  struct Case {
    const char* name;
    std::function<void(const std::string&)> corrupt;
    const char* message;
  };
  const std::uintmax_t size = 84 + 7240 + 3 * 8 + 3 * (24 + 160);
  const std::vector<Case> cases = {
      {"magic", [](const std::string& p) { PatchFile(p, 0, 'X' | ('Y' << 8), 2); },
       "not a Phantom cine file (magic \"XY\", expected \"CI\")"},
      {"truncated_header", [](const std::string& p) { fs::resize_file(p, 30); },
       "CINEFILEHEADER (44 bytes at offset 0) lies beyond the end of the 30-byte file"},
      {"truncated_setup", [](const std::string& p) { fs::resize_file(p, 500); },
       "SETUP (7240 bytes at offset 84) lies beyond the end of the 500-byte file"},
      {"offsets_table_beyond",
       [](const std::string& p) { PatchFile(p, testing::kCineOffImageOffsets, 1u << 30, 4); },
       "image offsets table (24 bytes at offset 1073741824) lies beyond the end"},
      {"image_offset_beyond",
       [](const std::string& p) { PatchFile(p, 84 + 7240 + 8, 99999999, 8); },
       "image 1 of 3 (at offset 99999999, at least 168 bytes with its annotation) lies beyond "
       "the end of the"},
      {"truncated_images", [size](const std::string& p) { fs::resize_file(p, size - 200); },
       "image 2 of 3 (at offset"},
      // Found when image 2 is read: its 24-byte annotation leaves too few bytes for the pixels.
      {"truncated_last_image", [size](const std::string& p) { fs::resize_file(p, size - 10); },
       "image 2 pixels (160 bytes at offset"},
      {"jpeg", [](const std::string& p) { PatchFile(p, testing::kCineCompression, 1, 2); },
       "JPEG-compressed cine (Compression = 1) is not supported"},
      {"raw_colour", [](const std::string& p) { PatchFile(p, testing::kCineCompression, 2, 2); },
       "raw colour cine (Compression = 2"},
      {"bit_depth_12", [](const std::string& p) { PatchFile(p, testing::kCineBiBitCount, 12, 2); },
       "BITMAPINFOHEADER.biBitCount = 12: unsupported (grey 8 or 16 bits per pixel)"},
      {"colour_24", [](const std::string& p) { PatchFile(p, testing::kCineBiBitCount, 24, 2); },
       "colour cine (24 bits per pixel) is not supported"},
      {"packed", [](const std::string& p) { PatchFile(p, testing::kCineBiCompression, 256, 4); },
       "packed pixels (BITMAPINFOHEADER.biCompression = 256, 10/12-bit packed) are not supported"},
      {"no_images", [](const std::string& p) { PatchFile(p, testing::kCineImageCount, 0, 4); },
       "cine holds no image (CINEFILEHEADER.ImageCount = 0)"},
      {"image_size",
       [](const std::string& p) { PatchFile(p, 84 + 7240 + 24 + 20, 999, 4); },  // image 0
       "image 0: ImageSize = 999 bytes, but 16 x 10 pixels need 160"},
      {"annotation_size", [](const std::string& p) { PatchFile(p, 84 + 7240 + 24, 3, 4); },
       "image 0: AnnotationSize = 3 (must be >= 8"},
  };
  WriteCine((dir / "good.cine").string(), frames);
  ASSERT_EQ(fs::file_size(dir / "good.cine"), size);
  ASSERT_NO_THROW(FrameSource::Open((dir / "good.cine").string()));
  for (const Case& c : cases) {
    const std::string path = (dir / (std::string(c.name) + ".cine")).string();
    fs::copy_file(dir / "good.cine", path);
    c.corrupt(path);
    try {
      auto src = FrameSource::Open(path);
      cv::Mat f;
      while (src->Read(&f)) {
      }
      ADD_FAILURE() << c.name << ": no error";
    } catch (const VideoError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << c.name << ": " << what;
      EXPECT_NE(what.find(c.message), std::string::npos) << c.name << ": " << what;
    }
  }
}

TEST(Cine, DisctrackSaysTheFaultExitsOneAndWritesNothing) {
  TempDir dir;
  WriteCine((dir / "bad.cine").string(), RandomFrames(2, CV_8UC1, cv::Size(8, 8), 5));
  PatchFile((dir / "bad.cine").string(), testing::kCineBiBitCount, 12, 2);
  const auto r = testing::Run(std::string(DISCTRACK_EXE) + " '" + (dir / "bad.cine").string() +
                                  "' --out '" + (dir / "out").string() + "' --scale 2e-4",
                              dir);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("disctrack: error: " + (dir / "bad.cine").string() +
                       ": BITMAPINFOHEADER.biBitCount = 12: unsupported"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// The moderate-noise flight of disctrack_test.cc as a PNG sequence, then the same frames as a cine.
void RenderSequence(const TempDir& dir, int bit_depth) {
  testing::WriteTrajectory((dir / "traj.csv").string(), -0.002, 0.032, 0.0005,
                           [](double t, double* x, double* y) {
                             *x = 0.004 + 0.8 * t;
                             *y = 0.008 + 0.3 * t - 4.9 * t * t;
                           },
                           {0.3, 0.2, std::sqrt(1 - 0.13)});
  RenderOptions o;
  o.trajectories = {(dir / "traj.csv").string()};
  o.output = (dir / "seq/f_%05d.png").string();
  o.width = 320, o.height = 160;
  o.scale_m_per_px = 2e-4;
  o.origin_px = {10, 140};
  o.fps = 2000;
  o.frames = 60;
  o.exposure_s = 2e-4;
  o.radius_m = 6e-4;
  o.thickness_m = 2e-4;
  o.gradient = {2e-4, -1e-4};
  o.bit_depth = bit_depth;
  RunRender(o);
}

std::vector<cv::Mat> LoadSequence(const fs::path& seq, long n) {
  std::vector<cv::Mat> frames;
  for (long i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "f_%05ld.png", i);
    frames.push_back(cv::imread((seq / name).string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE));
  }
  return frames;
}

TEST(Cine, DisctrackOnACineGivesTheTrackOfThePngSequence) {
  for (int bits : {8, 16}) {
    SCOPED_TRACE(std::to_string(bits) + " bit");
    TempDir dir;
    RenderSequence(dir, bits);
    const auto frames = LoadSequence(dir / "seq", 60);
    ASSERT_EQ(frames[0].depth(), bits == 16 ? CV_16U : CV_8U);
    CineWriteOptions co;
    co.frame_rate = 2000;
    co.shutter_ns = 200000;  // the render's exposure
    co.trigger_seconds = 1700000000;
    co.first_image_no = -10;
    const std::string cine = (dir / "flight.cine").string();
    WriteCine(cine, frames, co);

    DisctrackOptions t;
    t.scale_m_per_px = 2e-4;
    t.origin_px = {10, 140};
    std::ostringstream out, err;
    t.input = (dir / "seq").string();
    t.out_dir = (dir / "png_tracks").string();
    t.fps = 2000;
    ASSERT_EQ(RunDisctrack(t, out, err).tracks, 1) << out.str() << err.str();
    t.input = cine;
    t.out_dir = (dir / "cine_tracks").string();
    t.fps = 0;  // the rate comes from the cine header
    std::ostringstream cine_err;
    ASSERT_EQ(RunDisctrack(t, out, cine_err).tracks, 1) << out.str() << cine_err.str();
    EXPECT_EQ(cine_err.str().find("frame rate"), std::string::npos) << cine_err.str();

    const TrackTable png = ReadTrackCsv((dir / "png_tracks/track_001.csv").string());
    const TrackTable cin = ReadTrackCsv((dir / "cine_tracks/track_001.csv").string());
    ASSERT_EQ(png.columns, cin.columns);
    ASSERT_EQ(png.rows.size(), cin.rows.size());
    EXPECT_GE(cin.rows.size(), 55u);
    for (std::size_t i = 0; i < png.rows.size(); ++i) EXPECT_EQ(png.rows[i], cin.rows[i]) << i;
    EXPECT_EQ(cin.Meta("fps"), "2000");
    EXPECT_EQ(cin.Meta("fps_source"), "camera header");
    EXPECT_EQ(cin.Meta("camera_fps"), "2000");
    EXPECT_EQ(cin.Meta("exposure_s"), "0.0002");
    EXPECT_EQ(cin.Meta("trigger_time_utc"), "2023-11-14T22:13:20.000000Z");
    EXPECT_EQ(cin.Meta("first_image_no"), "-10");
    EXPECT_EQ(cin.Meta("trigger_t_s"), "0.005");
    EXPECT_EQ(cin.Meta("bit_depth"), std::to_string(bits));
    EXPECT_EQ(cin.Meta("reader"), "Phantom cine, " + std::to_string(bits) + "-bit grey (" +
                                      std::to_string(bits) + " bits used)");
    std::cout << bits << "-bit cine: " << cin.rows.size() << " points, rows equal to the PNG "
              << "sequence's\n";
  }
}

// The ffmpeg CLI (installed by scripts/install-deps.sh); the test fails, saying so, without it.
bool HaveFfmpeg(const TempDir& dir) {
  return testing::Run("command -v ffmpeg", dir).exit_code == 0;
}

TEST(HighDepthVideo, Ffv1AndRawSixteenBitGreyKeepEveryBit) {
  TempDir dir;
  ASSERT_TRUE(HaveFfmpeg(dir)) << "ffmpeg CLI not found (scripts/install-deps.sh installs it)";
  RenderSequence(dir, 16);
  const auto frames = LoadSequence(dir / "seq", 60);
  // The frames hold values an 8-bit reader cannot give back (low byte not 0).
  const int low = cv::countNonZero((frames[0] & 0xff) != 0);
  ASSERT_GT(low, frames[0].total() / 2);
  double lo = 0, hi = 0;
  cv::Point hi_at;
  cv::minMaxLoc(frames[0], &lo, &hi, nullptr, &hi_at);
  std::cout << "frame 0: values " << lo << " .. " << hi << " (max at " << hi_at << ")\n";
  // 500 frames/s: Matroska stores milliseconds, so 2000 frames/s cannot be written there. Raw
  // gray16le goes in NUT: FFmpeg 5.1 writes it to AVI and MKV only as unreadable rgb555 ("gray16le
  // rawvideo cannot be written to avi").
  struct Video {
    const char* file;
    const char* args;
    const char* codec;
    long frames;  // the count the container states (NUT: its duration is one frame short)
  };
  for (const Video& v : {Video{"ffv1.mkv", "-c:v ffv1", "ffv1 gray16le", 60},
                         Video{"ffv1.avi", "-c:v ffv1", "ffv1 gray16le", 60},
                         Video{"raw.nut", "-c:v rawvideo", "rawvideo gray16le", 59}}) {
    SCOPED_TRACE(v.file);
    const std::string path = (dir / v.file).string();
    const auto r =
        testing::Run("ffmpeg -v error -y -framerate 500 -i '" + (dir / "seq/f_%05d.png").string() +
                         "' -pix_fmt gray16le " + v.args + " '" + path + "'",
                     dir);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto src = FrameSource::Open(path);
    const FrameSourceInfo& info = src->info();
    EXPECT_EQ(info.depth, CV_16U);
    EXPECT_EQ(info.channels, 1);
    EXPECT_EQ(info.codec, v.codec);
    EXPECT_EQ(info.reader, std::string("FFmpeg (libavcodec) ") + v.codec + ", 16-bit grey");
    EXPECT_NEAR(info.container_fps, 500, 1e-9);
    EXPECT_EQ(info.frame_count, v.frames);
    ExpectSameFrames(*src, frames);
    src->Rewind();
    cv::Mat f;
    ASSERT_TRUE(src->Read(&f));
    EXPECT_EQ(f.at<std::uint16_t>(hi_at), static_cast<std::uint16_t>(hi));  // one value, by name
    // What OpenCV's own FFmpeg reader makes of the same file (the reason for this reader).
    cv::VideoCapture cap(path, cv::CAP_FFMPEG);
    cv::Mat g;
    if (cap.isOpened() && cap.read(g)) {
      std::cout << v.file << ": OpenCV reads depth " << (g.depth() == CV_8U ? "8" : "16")
                << " bit, " << g.channels() << " channel(s); this reader 16 bit, 1 channel\n";
    }
  }
  // 8-bit grey video still goes to the OpenCV reader.
  const std::string eight = (dir / "eight.mkv").string();
  ASSERT_EQ(
      testing::Run("ffmpeg -v error -y -framerate 500 -i '" + (dir / "seq/f_%05d.png").string() +
                       "' -pix_fmt gray -c:v ffv1 '" + eight + "'",
                   dir)
          .exit_code,
      0);
  auto src8 = FrameSource::Open(eight);
  EXPECT_EQ(src8->info().reader, "");
  EXPECT_EQ(src8->info().depth, CV_8U);

  // disctrack on the FFV1 file gives the track of the PNG sequence.
  DisctrackOptions t;
  t.scale_m_per_px = 2e-4;
  t.origin_px = {10, 140};
  t.fps = 2000;
  std::ostringstream out, err;
  t.input = (dir / "seq").string();
  t.out_dir = (dir / "png_tracks").string();
  ASSERT_EQ(RunDisctrack(t, out, err).tracks, 1) << err.str();
  t.input = (dir / "ffv1.mkv").string();
  t.out_dir = (dir / "ffv1_tracks").string();
  ASSERT_EQ(RunDisctrack(t, out, err).tracks, 1) << err.str();
  const TrackTable png = ReadTrackCsv((dir / "png_tracks/track_001.csv").string());
  const TrackTable mkv = ReadTrackCsv((dir / "ffv1_tracks/track_001.csv").string());
  ASSERT_EQ(png.rows.size(), mkv.rows.size());
  for (std::size_t i = 0; i < png.rows.size(); ++i) EXPECT_EQ(png.rows[i], mkv.rows[i]) << i;
  EXPECT_EQ(mkv.Meta("reader"), "FFmpeg (libavcodec) ffv1 gray16le, 16-bit grey");
  double thr = 0;
  ASSERT_TRUE(ParseFiniteDouble(mkv.Meta("threshold"), &thr));
  EXPECT_GT(thr, 255);  // the 16-bit scale was kept
  std::cout << "FFV1 gray16le: " << mkv.rows.size() << " points, rows equal to the PNG "
            << "sequence's, threshold " << thr << "\n";
}

}  // namespace
}  // namespace disc

namespace disc {
namespace {

// Issue 12: an image sequence is read ahead on several threads (one per core, each taking every
// n-th file); the frames still come out in order, a range starting mid-sequence ends where it
// should, and a corrupt file is reported after every frame before it was handed out.
TEST(FrameReadAhead, ImageSequenceOnSeveralThreadsKeepsTheOrderAndTheFirstError) {
  TempDir dir;
  const std::vector<cv::Mat> frames = RandomFrames(40, CV_8UC1, {64, 48}, 12);
  char name[32];
  for (std::size_t i = 0; i < frames.size(); ++i) {
    std::snprintf(name, sizeof name, "f_%05zu.png", i);
    ASSERT_TRUE(cv::imwrite((dir / name).string(), frames[i]));
  }
  const std::string pattern = (dir / "f_%05d.png").string();
  {
    auto src = FrameSource::Open(pattern);
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(src->Skip());
    FrameReadAhead ahead(*src, 10, 4);
    cv::Mat f;
    for (int i = 5; i < 15; ++i) {
      ASSERT_TRUE(ahead.Read(&f)) << i;
      EXPECT_EQ(cv::norm(f, frames[static_cast<std::size_t>(i)], cv::NORM_INF), 0) << i;
    }
    EXPECT_FALSE(ahead.Read(&f));
  }
  {
    std::FILE* bad = std::fopen((dir / "f_00023.png").string().c_str(), "wb");
    ASSERT_NE(bad, nullptr);
    std::fputs("not a png", bad);
    std::fclose(bad);
    auto src = FrameSource::Open(pattern);
    FrameReadAhead ahead(*src, -1, 4);
    cv::Mat f;
    for (int i = 0; i < 23; ++i) {
      ASSERT_TRUE(ahead.Read(&f)) << i;
      EXPECT_EQ(cv::norm(f, frames[static_cast<std::size_t>(i)], cv::NORM_INF), 0) << i;
    }
    try {
      ahead.Read(&f);
      ADD_FAILURE() << "the corrupt frame 23 was not reported";
    } catch (const VideoError& e) {
      EXPECT_NE(std::string(e.what()).find("f_00023.png"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace disc
