// Figures that survive real use (issue 9, part 8): no per-track legend from 10 tracks on (colour
// by track, a few labelled), short numbers in titles, a perceptual colour map with labelled
// contours, equal axis scales in 3-D, and the replay of a fitted track over its observed points.
// The gnuplot scripts are read back and, with gnuplot installed, the pictures must exist.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <sstream>
#include <vector>

#include "apps/common/plot.h"
#include "apps/common/track_csv.h"
#include "apps/fit_plots.h"
#include "test_util.h"

namespace disc {
namespace {

const std::string kExe = DISCSIM_EXE;

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// The `set title` / `multiplot ... title` strings of a gnuplot script.
std::vector<std::string> Titles(const std::string& gp) {
  std::vector<std::string> t;
  const std::regex re("title \"((?:[^\"\\\\]|\\\\.)*)\"");
  for (auto it = std::sregex_iterator(gp.begin(), gp.end(), re); it != std::sregex_iterator();
       ++it) {
    t.push_back((*it)[1]);
  }
  return t;
}

// The largest number of significant digits of any number in `text` (digits of "0.0301" : 3).
int MaxSignificantDigits(const std::string& text, std::string* worst) {
  int most = 0;
  const std::regex num("[0-9]+(\\.[0-9]+)?");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), num); it != std::sregex_iterator();
       ++it) {
    std::string digits;
    for (char c : it->str()) {
      if (c != '.') digits += c;
    }
    const std::size_t first = digits.find_first_not_of('0');
    const int n = first == std::string::npos ? 1 : static_cast<int>(digits.size() - first);
    if (n > most) {
      most = n;
      *worst = it->str();
    }
  }
  return most;
}

bool PictureExists(const std::filesystem::path& p) {
  return std::filesystem::exists(p) && std::filesystem::file_size(p) > 2000;
}

// A residual table of track i as discfit writes it (2-D).
TrackTable ResidualTable(const std::string& source, int i) {
  TrackTable t;
  t.SetMeta("source", source);
  t.columns = {"t_s", "x_obs_m", "y_obs_m", "x_pred_m", "y_pred_m", "x_res_m", "y_res_m"};
  for (int k = 0; k < 40; ++k) {
    const double s = 1e-3 * k, x = (8 + 0.3 * i) * s, y = 0.05 * i + 7 * s - 4.9 * s * s;
    const double e = 1e-4 * ((k * 7 + i) % 5 - 2);
    t.rows.push_back({s, x + e, y - e, x, y, -e, e});
  }
  return t;
}

nlohmann::json PerTrackFit(int n) {
  nlohmann::json c = {{"c_d", {{"value", 0.30123456789}, {"stderr", nullptr}, {"fitted", true}}},
                      {"c_m", {{"value", 0.0351234567}, {"stderr", nullptr}, {"fitted", true}}},
                      {"e", {{"value", 0.5}, {"stderr", nullptr}, {"fitted", false}}}};
  return {{"model", "vector"},
          {"mode", "per-track"},
          {"coefficients", c},
          {"summary",
           {{"c_d", {{"n", n}, {"mean", 0.30123456789}, {"sd", 0.0123456789}}},
            {"c_m", {{"n", n}, {"mean", 0.0351234567}, {"sd", 0.00312345}}}}}};
}

std::vector<std::string> RunPlotFit(const testing::TempDir& dir, int n, bool same_names) {
  std::vector<TrackTable> res;
  for (int i = 0; i < n; ++i) {
    const std::string src = same_names ? "tracks/seed" + std::to_string(i + 1) + "/track_1.csv"
                                       : "tracks/track_" + std::to_string(i + 1) + ".csv";
    res.push_back(ResidualTable(src, i));
  }
  std::ostringstream log;
  return PlotFit(PerTrackFit(n), res, (dir / "f").string(), PlotOptions(), log);
}

TEST(FigureStyle, FewTracksHaveALegend) {
  const testing::TempDir dir;
  RunPlotFit(dir, 3, false);
  const std::string gp = testing::Slurp(dir / "f_paths.gp");
  EXPECT_NE(gp.find("title 'track_2.csv observed'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("title 'track_2.csv fitted'"), std::string::npos);
  EXPECT_EQ(gp.find("unset key"), std::string::npos);
  EXPECT_EQ(Count(gp, "set label"), 0);
  if (GnuplotAvailable()) {
    EXPECT_TRUE(PictureExists(dir / "f_paths.png"));
  }
}

TEST(FigureStyle, ManyTracksAreColouredByNumberAndAFewLabelled) {
  const testing::TempDir dir;
  const int n = 40;
  RunPlotFit(dir, n, true);
  for (const char* name : {"f_paths.gp", "f_residuals.gp"}) {
    const std::string gp = testing::Slurp(dir / name);
    // No legend entry per track: every track's plot element is `notitle`.
    EXPECT_NE(gp.find("unset key"), std::string::npos) << name;
    EXPECT_EQ(gp.find("observed'"), std::string::npos) << name;
    EXPECT_EQ(Count(gp, " title '"), 0) << name;
    // Coloured along the viridis palette by track number, with a colour box 1..n.
    EXPECT_NE(gp.find("'#440154'"), std::string::npos) << name;
    EXPECT_NE(gp.find("set cbrange [1:40]"), std::string::npos) << name;
    EXPECT_NE(gp.find("set cblabel 'track number'"), std::string::npos) << name;
    for (int i : {1, 17, 40}) {
      EXPECT_NE(gp.find("lc palette cb " + std::to_string(i) + " "), std::string::npos) << i;
    }
  }
  // A few labels, numbered, with the folder when file names repeat (every track_1.csv).
  const std::string gp = testing::Slurp(dir / "f_paths.gp");
  const int labels = Count(gp, "set label");
  EXPECT_GE(labels, 3);
  EXPECT_LE(labels, 9);
  EXPECT_NE(gp.find("set label '1 seed1/track_1.csv'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("set label '40 seed40/track_1.csv'"), std::string::npos);
  // The title: per-track means rounded to 4 digits, not the stored 0.30123456789.
  std::string worst;
  for (const std::string& t : Titles(gp)) {
    EXPECT_LE(MaxSignificantDigits(t, &worst), 4) << worst << " in " << t;
  }
  EXPECT_NE(gp.find("per-track fits, means: C_D 0.3012 (sd 0.012, n 40)"), std::string::npos) << gp;
  if (GnuplotAvailable()) {
    EXPECT_TRUE(PictureExists(dir / "f_paths.png"));
    EXPECT_TRUE(PictureExists(dir / "f_residuals.png"));
  }
}

TEST(FigureStyle, FlightTitlesAreRoundedAndThe3DViewHasEqualScales) {
  const testing::TempDir dir;
  const auto r = testing::Run(kExe +
                                  " fly --preset ruellia --speed 10.123456789 --beta-deg "
                                  "33.3333333333 --phi-deg 247.77777777 --height 0.987654321 "
                                  "--plot " +
                                  (dir / "f").string(),
                              dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string worst;
  for (const char* name : {"side", "top", "3d", "accel", "angles"}) {
    const std::string gp = testing::Slurp(dir / (std::string("f_") + name + ".gp"));
    const auto titles = Titles(gp);
    ASSERT_FALSE(titles.empty()) << name;
    for (const std::string& t : titles) {
      EXPECT_LE(MaxSignificantDigits(t, &worst), 4) << worst << " in " << t;
    }
  }
  const std::string gp = testing::Slurp(dir / "f_side.gp");
  EXPECT_NE(gp.find("V0 10.12 m/s"), std::string::npos) << gp;
  EXPECT_NE(gp.find("beta0 33.33 deg"), std::string::npos);
  const std::string gp3 = testing::Slurp(dir / "f_3d.gp");
  EXPECT_NE(gp3.find("set view equal xyz"), std::string::npos) << gp3;
  if (GnuplotAvailable()) {
    EXPECT_TRUE(PictureExists(dir / "f_3d.png"));
  }
}

TEST(FigureStyle, SweepMapsUseViridisAndLabelledContours) {
  const testing::TempDir dir;
  const std::string csv = (dir / "s.csv").string();
  auto r = testing::Run(kExe +
                            " sweep -q --preset ruellia --cd 0.30123456789 --cm 0.0351234567 "
                            "--phi 90:270:20 --beta 0:60:15 --spin 333.333333333,1000 -o " +
                            csv,
                        dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::Run(kExe + " plot " + csv + " --plot " + (dir / "p").string(), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int maps = 0;
  std::string worst;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    const std::string f = e.path().filename().string();
    if (e.path().extension() != ".gp") continue;
    const std::string gp = testing::Slurp(e.path());
    for (const std::string& t : Titles(gp)) {
      EXPECT_LE(MaxSignificantDigits(t, &worst), 4) << worst << " in " << f << ": " << t;
    }
    if (f.find("range_map") == std::string::npos && f.find("best_phi") == std::string::npos) {
      continue;
    }
    ++maps;
    EXPECT_EQ(gp.find("set palette rgb"), std::string::npos) << f;  // no rainbow
    EXPECT_NE(gp.find("set palette defined (0 '#440154'"), std::string::npos) << f;
    EXPECT_NE(gp.find("'#fde725')"), std::string::npos) << f;
    EXPECT_NE(gp.find("set cntrlabel onecolor format"), std::string::npos) << f;
    EXPECT_NE(gp.find("with labels boxed nosurface"), std::string::npos) << f;
    if (GnuplotAvailable()) {
      EXPECT_TRUE(PictureExists(dir / (e.path().stem().string() + ".png"))) << f;
    }
  }
  EXPECT_EQ(maps, 3);  // two spins' range maps and the best-phi map
  const std::string gp = testing::Slurp(dir / "p_range_map_spin1000_h1.gp");
  EXPECT_NE(gp.find("C_D 0.3012, C_M 0.03512"), std::string::npos) << gp;
}

#ifdef DISCFIT_EXE
// discsim fly --coefficients fit.json --track 1 --plot P: the observed points are drawn with the
// replayed flight; when the track file is gone the figures are drawn without them, with a note.
TEST(FigureStyle, ReplayPlotShowsTheObservedPointsOrSaysWhyNot) {
  const testing::TempDir dir;
  auto r = testing::Run(kExe +
                            " fly --preset ruellia --phi-deg 270 --alpha-deg 0 --speed 11 "
                            "--beta-deg 35 --t-max 0.05 --dt 5e-4 --trajectory " +
                            (dir / "truth.csv").string(),
                        dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The observed track: the flight with 0.2 mm of tracking noise.
  const TrackTable truth = ReadTrackCsv((dir / "truth.csv").string());
  TrackTable obs;
  obs.SetMeta("spin_hz", "1040");
  obs.columns = {"t_s", "x_m", "y_m"};
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 2e-4);
  for (const auto& row : truth.rows) {
    obs.rows.push_back({row[truth.Column("t_s")], row[truth.Column("x_m")] + noise(rng),
                        row[truth.Column("y_m")] + noise(rng)});
  }
  WriteTrackCsv((dir / "seed.csv").string(), obs);
  const std::string cd = "cd '" + dir.string() + "' && ";
  r = testing::Run(cd + DISCFIT_EXE +
                       " seed.csv --preset ruellia --fit C_D,C_M --ground-height 1 -q -o fit.json",
                   dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto ReadObserved = [](const std::filesystem::path& dat) {
    // Index 1 of the side view's data: rows after the second blank-line pair.
    std::ifstream in(dat);
    std::string line;
    int blank = 0;
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line)) {
      if (line.empty()) {
        ++blank;
        continue;
      }
      if (line[0] == '#' || blank < 2) continue;
      std::istringstream ss(line);
      std::vector<double> v(4);
      ss >> v[0] >> v[1] >> v[2] >> v[3];
      rows.push_back(v);
    }
    return rows;
  };
  // From the fit's folder, and from another folder (the recorded relative path is then found
  // beside the coefficient file).
  ASSERT_TRUE(std::filesystem::create_directories(dir / "elsewhere"));
  for (const std::string& where : {std::string("."), std::string("elsewhere")}) {
    const std::string coef = where == "." ? "fit.json" : "../fit.json";
    r = testing::Run(
        cd + "cd " + where + " && " + kExe + " fly --coefficients " + coef + " --track 1 --plot r",
        dir);
    ASSERT_EQ(r.exit_code, 0) << where << ": " << r.err;
    EXPECT_EQ(r.err.find("observed points not drawn"), std::string::npos) << r.err;
    const auto side = dir / where / "r_side.dat";
    const auto observed = ReadObserved(side);
    ASSERT_EQ(observed.size(), obs.rows.size()) << where;
    for (std::size_t k = 0; k < observed.size(); ++k) {
      EXPECT_EQ(observed[k][0], obs.rows[k][0]);
      EXPECT_EQ(observed[k][1], obs.rows[k][1]);
      EXPECT_EQ(observed[k][2], obs.rows[k][2]);
    }
    for (const char* name : {"side", "top", "3d"}) {
      const std::string gp = testing::Slurp(dir / where / (std::string("r_") + name + ".gp"));
      EXPECT_NE(gp.find("index 1 using"), std::string::npos) << name;
      EXPECT_NE(
          gp.find("title 'observed (seed.csv, " + std::to_string(obs.rows.size()) + " points)'"),
          std::string::npos)
          << gp;
      if (GnuplotAvailable()) {
        EXPECT_TRUE(PictureExists(dir / where / (std::string("r_") + name + ".png"))) << name;
      }
    }
    // The ground drawn is the track's (1 m below its first observed point).
    EXPECT_NE(testing::Slurp(dir / where / "r_side.gp")
                  .find(FormatDouble(obs.rows[0][2] - 1) + " with lines lc rgb 'gray40'"),
              std::string::npos);
  }
  // Without the track file: still drawn, without observed points, with a note.
  std::filesystem::rename(dir / "seed.csv", dir / "moved.csv");
  r = testing::Run(cd + kExe + " fly --coefficients fit.json --track 1 --plot gone", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("discsim: note: observed points not drawn: track file seed.csv not found"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(ReadObserved(dir / "gone_side.dat").empty());
  const std::string gp = testing::Slurp(dir / "gone_side.gp");
  EXPECT_EQ(gp.find("index 1"), std::string::npos);
  EXPECT_NE(gp.find("observed points not drawn: track file seed.csv not found"), std::string::npos)
      << gp;
  if (GnuplotAvailable()) {
    EXPECT_TRUE(PictureExists(dir / "gone_side.png"));
  }
}
#endif

}  // namespace
}  // namespace disc
