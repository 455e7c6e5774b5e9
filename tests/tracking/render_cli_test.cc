// `discsim render` as the lead's main will see it: AddRenderCommand on a CLI::App.
#include "apps/render_cli.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "test_util.h"

namespace disc {
namespace {

using testing::TempDir;
using testing::WriteTrajectory;

// CLI11's vector overload of parse() consumes its argument from the back.
std::vector<std::string> Args(std::vector<std::string> in) {
  std::reverse(in.begin(), in.end());
  return in;
}

TEST(RenderCli, ParsesOptionsAndRendersInItsCallback) {
  TempDir dir;
  WriteTrajectory(dir / "t.csv", 0, 0.01, 0.001, [](double t, double* x, double* y) {
    *x = 0.004 + t;
    *y = 0.004;
  });
  CLI::App app{"discsim"};
  CLI::App* sub = AddRenderCommand(app);
  const std::string seq = dir / "f_%03d.png";
  app.parse(Args({"render",   dir / "t.csv",
                  "-o",       seq,
                  "--origin", "0",
                  "30",       "--scale",
                  "2e-4",     "--fps",
                  "1000",     "--frame-height",
                  "32",       "--frame-width",
                  "64",       "--noise",
                  "0",        "--bits",
                  "16",       "--seed",
                  "5",        "--drop-frames",
                  "2,3"}));
  EXPECT_TRUE(sub->parsed());
  EXPECT_TRUE(std::filesystem::exists(dir / "f_010.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "f_011.png"));
  const TrackTable truth = ReadTrackCsv(dir / "truth.csv");
  EXPECT_EQ(truth.rows.size(), 11u);
  EXPECT_EQ(truth.rows[2][truth.Column("visible")], 0);
  EXPECT_EQ(truth.rows[4][truth.Column("visible")], 1);
  EXPECT_EQ(truth.Meta("bit_depth"), "16");
}

TEST(RenderCli, ErrorsPropagateOutOfParse) {
  TempDir dir;
  WriteTrajectory(dir / "t.csv", 0, 0.01, 0.001, [](double t, double* x, double* y) {
    *x = t;
    *y = 0;
  });
  CLI::App app{"discsim"};
  AddRenderCommand(app);
  // The callback runs inside app.parse(): the main's catch must surround it.
  EXPECT_THROW(app.parse(Args({"render", dir / "t.csv", "-o", dir / "v.avi", "--fps", "5000"})),
               InvalidArgument);
  CLI::App app2{"discsim"};
  AddRenderCommand(app2);
  EXPECT_THROW(app2.parse(Args({"render", dir / "nope.csv", "-o", dir / "v.mkv"})), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "v.mkv"));
}

}  // namespace
}  // namespace disc
