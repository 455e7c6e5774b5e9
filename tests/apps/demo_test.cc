// The README's main job (scripts/run_demo.sh, the pipeline behind scripts/demo.sh) end to end:
// it finishes, recovers the coefficients it was made with, and draws every figure.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "apps/common/coefficients_json.h"
#include "apps/common/plot.h"
#include "test_util.h"

namespace disc {
namespace {

bool IsPng(const std::filesystem::path& p, unsigned want_w, unsigned want_h) {
  std::ifstream in(p, std::ios::binary);
  unsigned char b[24];
  if (!in.read(reinterpret_cast<char*>(b), 24) || b[0] != 0x89 || b[1] != 'P') return false;
  const unsigned w = (b[16] << 24) | (b[17] << 16) | (b[18] << 8) | b[19];
  const unsigned h = (b[20] << 24) | (b[21] << 16) | (b[22] << 8) | b[23];
  return w == want_w && h == want_h;
}

TEST(Demo, PipelineRecoversTheCoefficientsAndDrawsEveryFigure) {
  const auto dir = testing::TempDir();
  const auto out = dir / "demo";
  const auto r =
      testing::Run(std::string(DEMO_SCRIPT) + " " + DEMO_BIN_DIR + " " + out.string(), dir);
  ASSERT_EQ(r.exit_code, 0) << r.out << "\n" << r.err;
  // The fit: C_D and C_M within their 95 % intervals of the truth (0.301, 0.035) and close.
  const CoefficientFile f = ReadCoefficientFile((out / "fit.json").string());
  ASSERT_TRUE(f.converged);
  ASSERT_TRUE(f.c_d.fitted && f.c_d.std_error > 0);
  EXPECT_NEAR(f.c_d.value, 0.301, 1.96 * f.c_d.std_error + 1e-9);
  EXPECT_NEAR(f.c_d.value, 0.301, 0.03);
  EXPECT_NEAR(f.c_m.value, 0.035, 0.01);
  EXPECT_NE(r.out.find("predicted dispersal range"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(out / "video.mkv"));
  EXPECT_TRUE(std::filesystem::exists(out / "tracks" / "qa.png"));
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed: figures not drawn";
  for (const char* name : {"fit_paths", "fit_residuals", "fit_correlation", "flight_side",
                           "flight_top", "flight_3d", "flight_accel", "flight_angles",
                           "sweep_range_map_spin500_h1", "sweep_range_map_spin1000_h1",
                           "sweep_range_map_spin1500_h1", "sweep_best_phi", "sweep_range_vs_phi"}) {
    const auto png = out / "figures" / (std::string(name) + ".png");
    EXPECT_TRUE(IsPng(png, 1200, 800)) << png;
    EXPECT_TRUE(std::filesystem::exists(out / "figures" / (std::string(name) + ".gp"))) << name;
    EXPECT_TRUE(std::filesystem::exists(out / "figures" / (std::string(name) + ".dat"))) << name;
  }
  // The fit figures' data: observed and fitted positions of every tracked point, and residuals
  // (in mm) that are their difference.
  std::ifstream in(out / "figures" / "fit_paths.dat");
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    double t, xo, yo, xp, yp, xr, yr;
    ASSERT_TRUE(ss >> t >> xo >> yo >> xp >> yp >> xr >> yr) << line;
    EXPECT_NEAR(xr, 1e3 * (xp - xo), 1e-9);
    EXPECT_NEAR(yr, 1e3 * (yp - yo), 1e-9);
    ++rows;
  }
  int tracked = 0;
  for (const auto& e : std::filesystem::directory_iterator(out / "residuals")) {
    std::ifstream rf(e.path());
    while (std::getline(rf, line)) tracked += !line.empty() && line[0] != '#' && line[0] != 't';
  }
  EXPECT_EQ(rows, tracked);
  EXPECT_GT(rows, 100);
}

}  // namespace
}  // namespace disc
