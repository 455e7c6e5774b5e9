// Bad input to the disctrack executable: a clear message, the right exit code, no output left.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "apps/render.h"
#include "test_util.h"

namespace disc {
namespace {

using testing::TempDir;
using testing::WriteTrajectory;

struct ExeRun {
  int code = -1;
  std::string err;
};

ExeRun Disctrack(const TempDir& dir, const std::string& args) {
  const std::string err_file = dir / "stderr.txt";
  const std::string cmd = std::string(DISCTRACK_EXE) + " " + args + " > /dev/null 2> " + err_file;
  const int status = std::system(cmd.c_str());
  ExeRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  std::stringstream ss;
  ss << in.rdbuf();
  r.err = ss.str();
  std::filesystem::remove(err_file);
  return r;
}

struct Case {
  const char* name;
  std::string args;  // after the input
  std::string input;
  int code;
  std::string message;  // expected in stderr
};

// A valid small video, DIR/good.mkv: one seed crossing 128x64 px at 2000 frames/s. Returns the
// options that made it, for variations.
RenderOptions RenderGoodVideo(TempDir& dir) {
  WriteTrajectory(dir / "traj.csv", 0, 0.02, 0.0005, [](double t, double* x, double* y) {
    *x = 0.004 + 0.8 * t;
    *y = 0.01;
  });
  RenderOptions o;
  o.trajectories = {dir / "traj.csv"};
  o.output = dir / "good.mkv";
  o.width = 128, o.height = 64;
  o.origin_px = {0, 60};
  o.fps = 2000;
  o.radius_m = 6e-4;
  RunRender(o);
  return o;
}

TEST(BadInput, ClearErrorExitCodeAndNoOutput) {
  TempDir dir;
  // A valid small video to pair with bad options, and a video with nothing in it.
  RenderOptions o = RenderGoodVideo(dir);
  o.output = dir / "empty_scene.mkv";
  o.origin_px = {5000, 60};  // the seed flies far outside the frame
  o.frames = 30;
  RunRender(o);
  { std::ofstream(dir / "zero.mkv"); }
  {
    std::ofstream f(dir / "corrupt.mkv", std::ios::binary);
    for (int i = 0; i < 20000; ++i) f.put(static_cast<char>((i * 7919) % 251));
  }
  std::filesystem::create_directories(dir.path() / "nothing");
  std::filesystem::create_directories(dir.path() / "sizes");
  for (int i = 0; i < 6; ++i) {
    cv::Mat m(i == 3 ? 70 : 64, 128, CV_8U, cv::Scalar(40));
    cv::imwrite(dir / ("sizes/f_" + std::to_string(i) + ".png"), m);
  }
  const std::string good = dir / "good.mkv";
  const std::vector<Case> cases = {
      {"missing file", "--fps 2000 --scale 2e-4", dir / "missing.mkv", 1,
       "missing.mkv: no such file"},
      {"corrupt video", "--fps 2000 --scale 2e-4", dir / "corrupt.mkv", 1, "corrupt.mkv: "},
      {"empty file", "--fps 2000 --scale 2e-4", dir / "zero.mkv", 1, "zero.mkv: file is empty"},
      {"empty folder", "--fps 2000 --scale 2e-4", dir / "nothing", 1, "empty sequence"},
      {"frames of different sizes", "--fps 2000 --scale 2e-4", dir / "sizes", 1,
       "frames of different sizes"},
      {"no seed", "--fps 2000 --scale 2e-4", dir / "empty_scene.mkv", 1, "no seed found"},
      {"negative scale", "--fps 2000 --scale -1", good, 2, "--scale = -1"},
      {"zero scale", "--fps 2000 --scale 0", good, 2, "--scale"},
      {"coincident points", "--fps 2000 --calib-points 10 10 10 10 --calib-distance 0.01", good, 2,
       "at least 1 pixel apart"},
      {"negative distance", "--fps 2000 --calib-points 0 0 100 0 --calib-distance -2", good, 2,
       "calibration distance = -2"},
      {"roi outside", "--fps 2000 --scale 2e-4 --roi 100 0 64 64", good, 2, "--roi"},
      {"sequence without fps", "--scale 2e-4", dir / "sizes", 2, "--fps"},
      {"bad polarity", "--fps 2000 --scale 2e-4 --polarity sideways", good, 2,
       "--polarity = sideways"},
      {"frame range", "--fps 2000 --scale 2e-4 --first-frame 10 --last-frame 5", good, 2,
       "--last-frame = 5"},
      {"range past the end", "--fps 2000 --scale 2e-4 --first-frame 5000", good, 1,
       "no frame in the range"},
      {"unknown option", "--fps 2000 --scale 2e-4 --frobnicate", good, 2, "frobnicate"},
      {"scale and points", "--fps 2000 --scale 2e-4 --calib-points 0 0 1 1 --calib-distance 1",
       good, 2, "excludes"},
      {"not a number", "--fps fast --scale 2e-4", good, 2, "fast"},
  };
  for (const Case& c : cases) {
    const std::string out = dir / "out";
    const ExeRun r = Disctrack(dir, "'" + c.input + "' --out '" + out + "' " + c.args);
    EXPECT_EQ(r.code, c.code) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.name << ": got \"" << r.err << "\"";
    // One policy in every tool: 2 for a usage error (a bad option value), 1 for a failure;
    // both print "disctrack: error: ...".
    EXPECT_EQ(r.err.rfind("disctrack: error: ", 0), 0u) << c.name << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.name << ": output left behind";
    std::filesystem::remove_all(out);
  }
  // The good video passes with the same command shape, so the table tests what it says.
  const ExeRun ok = Disctrack(
      dir, "'" + good + "' --out '" + (dir / "out").string() + "' --fps 2000 --scale 2e-4");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out/track_001.csv"));
}

// Issue 13, row 5: an FFV1 .mkv cut to half its bytes decodes to fewer frames than it announces;
// FFmpeg stops silently, disctrack says so and records the count.
TEST(BadInput, ATruncatedVideoIsSaidWithTheFrameCounts) {
  TempDir dir;
  WriteTrajectory(dir / "traj.csv", 0, 0.04, 0.0005, [](double t, double* x, double* y) {
    *x = 0.004 + 0.4 * t;
    *y = 0.01;
  });
  RenderOptions o;
  o.trajectories = {dir / "traj.csv"};
  o.output = dir / "full.mkv";
  o.width = 128, o.height = 64;
  o.origin_px = {0, 60};
  o.fps = 2000;
  o.radius_m = 6e-4;
  o.frames = 80;
  RunRender(o);
  const std::string full = dir / "full.mkv", cut = dir / "cut.mkv";
  std::filesystem::copy_file(full, cut);
  std::filesystem::resize_file(cut, std::filesystem::file_size(full) / 2);
  const std::string json_file = dir / "summary.json";
  const std::string err_file = dir / "err.txt";
  auto run = [&](const std::string& input) {
    const std::string out = dir / "out";
    std::filesystem::remove_all(out);
    const std::string cmd = std::string(DISCTRACK_EXE) + " '" + input + "' --out '" + out +
                            "' --fps 2000 --scale 2e-4 --json > '" + json_file + "' 2> '" +
                            err_file + "'";
    const int status = std::system(cmd.c_str());
    ExeRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream in(err_file);
    std::stringstream ss;
    ss << in.rdbuf();
    r.err = ss.str();
    return r;
  };
  const ExeRun whole = run(full);
  ASSERT_EQ(whole.code, 0) << whole.err;
  EXPECT_EQ(whole.err.find("truncated"), std::string::npos) << whole.err;
  const ExeRun r = run(cut);
  EXPECT_EQ(r.code, 0) << r.err;
  // FFmpeg estimates the cut file's frame count from what is left of it (41 for 80 written,
  // measured), so the warning compares the decoded frames with that estimate.
  EXPECT_NE(r.err.find("FrameSource: " + cut + ": decoded 39 of the "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" frames the container announces"), std::string::npos) << r.err;
  std::ifstream in(json_file);
  const nlohmann::json js = nlohmann::json::parse(in);
  ASSERT_TRUE(js.at("frames_expected").is_number()) << js.dump(2);
  EXPECT_GT(js.at("frames_expected").get<long>(), js.at("frames").get<long>()) << js.dump(2);
}

TEST(BadInput, AFailedRunKeepsThePreviousGoodOutput) {
  TempDir dir;
  RenderOptions o = RenderGoodVideo(dir);
  const std::string out = dir / "out";
  ASSERT_EQ(Disctrack(dir, "'" + (dir / "good.mkv").string() + "' --out '" + out +
                               "' --fps 2000 --scale 2e-4")
                .code,
            0);
  const auto before = std::filesystem::file_size(out + "/track_001.csv");
  const ExeRun bad = Disctrack(dir, "'" + (dir / "good.mkv").string() + "' --out '" + out +
                                        "' --fps 2000 --scale 2e-4 --threshold 1e6");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("no seed found"), std::string::npos) << bad.err;
  EXPECT_EQ(std::filesystem::file_size(out + "/track_001.csv"), before);
}

}  // namespace
}  // namespace disc
