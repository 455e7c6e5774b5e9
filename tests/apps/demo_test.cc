// The README's main job (scripts/run_demo.sh, the pipeline behind scripts/demo.sh) end to end:
// it finishes, recovers the coefficients it was made with, and draws every figure.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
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

// Rows of a CSV table with text columns: lines that are neither metadata nor the header.
int DataRows(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  int rows = -1;  // the header
  while (std::getline(in, line)) rows += !line.empty() && line[0] != '#';
  return rows;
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

// The batch of a dispersal study (scripts/run_demo_batch.sh): five rendered seed videos ->
// disctrack over all of them -> discfit --per-track --ground-height 1. Each seed's true landing
// range (its launch flown with the true coefficients to a ground 1 m below its first tracked
// point) must lie inside the 95 % interval discfit reports for it. The videos' noise is seeded,
// so the run is deterministic: with correct intervals all five hold with probability 0.95^5 =
// 0.77, and a miss here is a real finding about this data, not chance to be retried away.
TEST(Demo, BatchTrueLandingRangesLieInsideTheReportedIntervals) {
  const auto dir = testing::TempDir();
  const auto out = dir / "batch";
  const auto start = std::chrono::steady_clock::now();
  const auto r =
      testing::Run(std::string(DEMO_BATCH_SCRIPT) + " " + DEMO_BIN_DIR + " " + out.string(), dir);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(r.exit_code, 0) << r.out << "\n" << r.err;
  std::cout << r.out << "(batch took " << seconds << " s)\n";
  const auto fit = nlohmann::json::parse(testing::Slurp(out / "fit.json"));
  ASSERT_EQ(fit.at("mode"), "per-track");
  ASSERT_EQ(fit.at("tracks").size(), 5u);
  // disctrack's batch: one folder per video and one summary row per seed.
  EXPECT_EQ(DataRows(out / "tracks" / "summary.csv"), 5);
  for (int k = 1; k <= 5; ++k) {
    EXPECT_TRUE(std::filesystem::is_directory(out / "tracks" / ("seed" + std::to_string(k))));
  }
  std::ifstream firsts(out / "truth" / "first_points.txt");
  int n = 0, range_inside = 0, coef_inside = 0, coef_intervals = 0;
  std::string line;
  const std::pair<const char*, double> truth[2] = {{"c_d", 0.301}, {"c_m", 0.035}};
  while (std::getline(firsts, line)) {
    std::istringstream ss(line);
    std::string seed, path;
    double t0 = 0, y0 = 0;
    ASSERT_TRUE(ss >> seed >> path >> t0 >> y0) << line;
    ++n;
    const nlohmann::json* track = nullptr;
    for (const auto& t : fit.at("tracks")) {
      if (t.at("file") == path) track = &t;
    }
    ASSERT_NE(track, nullptr) << path;
    // The first tracked frame is the launch frame: the truth flight starts where the track does.
    EXPECT_NEAR(t0, 0.0, 1e-9) << path;
    const auto& l = track->at("landing");
    const double true_range =
        nlohmann::json::parse(testing::Slurp(out / "truth" / ("landing" + seed + ".json")))
            .at("range_m")
            .get<double>();
    const double lo = l.at("range_ci95_m")[0].get<double>(), hi = l.at("range_ci95_m")[1];
    range_inside += lo <= true_range && true_range <= hi;
    EXPECT_LE(lo, true_range) << "seed " << seed << ": range " << l.at("range_m");
    EXPECT_GE(hi, true_range) << "seed " << seed << ": range " << l.at("range_m");
    // The interval is an answer, not a shrug: measured widths 0.029-0.037 m; 0.06 m allowed.
    EXPECT_LT(hi - lo, 0.06) << "seed " << seed;
    for (const auto& [key, value] : truth) {
      const auto& c = track->at("coefficients").at(key);
      ASSERT_TRUE(c.at("ci95").is_array()) << "seed " << seed << " " << key;
      ++coef_intervals;
      coef_inside += c.at("ci95")[0].get<double>() <= value && value <= c.at("ci95")[1];
      // Measured standard errors 0.0008-0.0011 (C_D and C_M); 1.5 x the largest allowed.
      EXPECT_LT(c.at("stderr").get<double>(), 0.0017) << "seed " << seed << " " << key;
    }
  }
  EXPECT_EQ(n, 5);
  EXPECT_EQ(range_inside, 5);
  // Ten 95 % intervals: at least 8 hold the truth with probability 0.988.
  EXPECT_GE(coef_inside, 8) << coef_inside << " of " << coef_intervals;
  // The dispersal table, the summary and the map.
  EXPECT_EQ(DataRows(out / "seeds.csv"), 5);
  EXPECT_EQ(fit.at("summary").at("range_m").at("n"), 5);
  // disctrack was told the morphology; discfit was not, and used the tracks' own.
  EXPECT_EQ(fit.at("disc_source"),
            "track metadata (mass_kg, radius_m, thickness_m) of every track");
  EXPECT_NE(r.out.find("true range inside the 95 % interval: 5 of 5 seeds"), std::string::npos);
  if (GnuplotAvailable()) {
    EXPECT_TRUE(IsPng(out / "figures" / "batch_dispersal.png", 1200, 800));
    EXPECT_TRUE(IsPng(out / "figures" / "batch_paths.png", 1200, 800));
  }
}

}  // namespace
}  // namespace disc
