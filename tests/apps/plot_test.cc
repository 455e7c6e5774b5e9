// Figures (issue 4): every file exists, each picture is a valid PNG of the requested size, and
// the data behind it holds what the picture claims.
#include "apps/common/plot.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "apps/common/track_csv.h"
#include "test_util.h"

namespace disc {
namespace {

const std::string kExe = DISCSIM_EXE;

// Width and height from a PNG's IHDR chunk; false if the file is not a PNG.
bool PngSize(const std::filesystem::path& p, unsigned* w, unsigned* h) {
  std::ifstream in(p, std::ios::binary);
  unsigned char b[24];
  if (!in.read(reinterpret_cast<char*>(b), 24)) return false;
  const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(sig, sig + 8, b) || std::string(reinterpret_cast<char*>(b + 12), 4) != "IHDR") {
    return false;
  }
  *w = (b[16] << 24) | (b[17] << 16) | (b[18] << 8) | b[19];
  *h = (b[20] << 24) | (b[21] << 16) | (b[22] << 8) | b[23];
  return std::filesystem::file_size(p) > 2000;  // more than an empty canvas header
}

std::vector<std::vector<double>> ReadDat(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::vector<double> r;
    std::string tok;
    while (ss >> tok) r.push_back(tok == "NaN" ? std::nan("") : std::stod(tok));
    rows.push_back(r);
  }
  return rows;
}

TEST(Figures, FlyDrawsEveryFigureOfTheRequestedSize) {
  if (!GnuplotAvailable())
    GTEST_SKIP() << "gnuplot not installed (scripts/install-deps.sh installs it)";
  const auto dir = testing::TempDir();
  const auto r = testing::Run(kExe + " fly --json --preset ruellia --phi-deg 230 --plot " +
                                  (dir / "f").string() + " --plot-width 800 --plot-height 600",
                              dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* name : {"side", "top", "3d", "accel", "angles"}) {
    unsigned w = 0, h = 0;
    const auto png = dir / (std::string("f_") + name + ".png");
    ASSERT_TRUE(PngSize(png, &w, &h)) << png;
    EXPECT_EQ(w, 800u) << name;
    EXPECT_EQ(h, 600u) << name;
    EXPECT_TRUE(std::filesystem::exists(dir / (std::string("f_") + name + ".gp")));
  }
  // The side view's data: starts at the launch point, ends on the ground at the reported range.
  const auto d = ReadDat(dir / "f_side.dat");
  ASSERT_GT(d.size(), 100u);
  EXPECT_EQ(d.front()[2], 1.0);
  EXPECT_NEAR(d.back()[2], 0.0, 1e-9);
  EXPECT_NEAR(d.back()[0], j["flight_time_s"].get<double>(), 1e-12);
  EXPECT_NEAR(std::hypot(d.back()[1], d.back()[3]), j["range_m"].get<double>(), 1e-9);
  // The accelerations: total = lift + drag + Magnus, component by component.
  for (const auto& row : d) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(row[13 + c], row[4 + c] + row[7 + c] + row[10 + c],
                  1e-9 * (1 + std::abs(row[13 + c])));
    }
  }
  // The script names its data file and output, so a user can rerun it.
  const std::string gp = testing::Slurp(dir / "f_side.gp");
  EXPECT_NE(gp.find("'f_side.dat'"), std::string::npos);
  EXPECT_NE(gp.find("set output 'f_side.png'"), std::string::npos);
}

TEST(Figures, SweepMapsHoldTheSweepRanges) {
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed";
  const auto dir = testing::TempDir();
  const std::string csv = (dir / "s.csv").string();
  auto r = testing::Run(kExe +
                            " sweep -q --preset ruellia-notebook --model thesis --phi 90:270:10 "
                            "--beta 0:60:10 --spin 500,1000,1500 -o " +
                            csv + " --plot " + (dir / "p").string(),
                        dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"range_map_spin500_h1", "range_map_spin1000_h1", "range_map_spin1500_h1",
                           "best_phi", "range_vs_phi"}) {
    unsigned w = 0, h = 0;
    ASSERT_TRUE(PngSize(dir / (std::string("p_") + name + ".png"), &w, &h)) << name;
    EXPECT_EQ(w, 1200u);
    EXPECT_EQ(h, 800u);
  }
  const TrackTable t = ReadTrackCsv(csv);
  const auto map = ReadDat(dir / "p_range_map_spin1000_h1.dat");
  ASSERT_EQ(map.size(), 19u * 7u);
  int checked = 0;
  for (const auto& row : t.rows) {
    if (row[t.Column("spin_hz")] != 1000) continue;
    const double phi = row[t.Column("phi0_deg")], beta = row[t.Column("beta0_deg")];
    for (const auto& m : map) {
      if (m[0] == phi && m[1] == beta) {
        EXPECT_EQ(m[2], row[t.Column("range_m")]);
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 19 * 7);
  // The best-phi figure agrees with the best-phi table of the sweep.
  const TrackTable best = ReadTrackCsv((dir / "s_best_phi.csv").string());
  const auto bd = ReadDat(dir / "p_best_phi.dat");
  ASSERT_EQ(bd.size(), best.rows.size());
  for (const auto& b : best.rows) {
    bool found = false;
    for (const auto& row : bd) {
      if (row[0] == b[0] && row[1] == b[1]) {
        EXPECT_EQ(row[2], b[best.Column("best_phi0_deg")]);
        found = true;
      }
    }
    EXPECT_TRUE(found);
  }
  // The same figures from the finished file with `discsim plot`.
  r = testing::Run(kExe + " plot " + csv + " --plot " + (dir / "again").string(), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(testing::Slurp(dir / "again_best_phi.dat"), testing::Slurp(dir / "p_best_phi.dat"));
}

TEST(Figures, SvgAndPdfOnRequest) {
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed";
  const auto dir = testing::TempDir();
  for (const char* fmt : {"svg", "pdf"}) {
    const auto r = testing::Run(
        kExe + " fly --preset coaster --plot " + (dir / fmt).string() + " --plot-format " + fmt,
        dir);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string pic = testing::Slurp(dir / (std::string(fmt) + "_side." + fmt));
    if (std::string(fmt) == "svg") {
      EXPECT_NE(pic.find("<svg"), std::string::npos);
      EXPECT_NE(pic.find("width=\"1200\""), std::string::npos);
    } else {
      EXPECT_EQ(pic.substr(0, 5), "%PDF-");
    }
  }
}

TEST(Figures, BadPlotOptionsAreRefused) {
  const auto dir = testing::TempDir();
  auto r = testing::Run(kExe + " fly --plot " + (dir / "x").string() + " --plot-format jpg", dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--plot-format 'jpg'"), std::string::npos) << r.err;
  EXPECT_EQ(testing::CountFiles(dir), 0);
}

}  // namespace
}  // namespace disc
