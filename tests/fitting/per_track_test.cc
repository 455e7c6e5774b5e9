// discfit's per-seed answers (issue 9): the default output, --per-track with the population
// summary, --group-by and --table, the landing of each seed, and its replay by discsim fly.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../common/test_util.h"
#include "apps/common/track_csv.h"
#include "apps/discfit.h"
#include "apps/discsim.h"
#include "core/error.h"
#include "core/format.h"
#include "fitting/synthetic.h"

namespace disc {
namespace {

using nlohmann::json;
using testing::TempDir;

const double kTruth[3] = {0.301, 0.035, 0.5};  // preset ruellia: C_D, C_M, e

// A 2-D synthetic seed of preset ruellia launched from 1 m (positions relative to the launch).
FlightSpec Launch(double speed, double beta_deg) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = speed;
  spec.launch.beta_rad = beta_deg * kDegToRad;
  spec.launch.alpha0_rad = 0;
  spec.launch.height_m = 1.0;
  return spec;
}

void WriteSeed(const std::string& path, const FlightSpec& spec, std::uint64_t seed,
               const std::vector<std::pair<std::string, std::string>>& meta = {}) {
  SyntheticTrackOptions so;
  so.seed = seed;
  const Track t = MakeSyntheticTrack(spec, so, path);
  TrackTable tab;
  tab.SetMeta("tool", "fitting_tests");
  tab.SetMeta("spin_hz", "1040");
  for (const auto& [k, v] : meta) tab.SetMeta(k, v);
  tab.columns = {"t_s", "x_m", "y_m"};
  for (std::size_t i = 0; i < t.t_s.size(); ++i) {
    tab.rows.push_back({t.t_s[i], t.r_m[i].x(), t.r_m[i].y()});
  }
  WriteTrackCsv(path, tab);
}

json ReadJson(const std::string& path) { return json::parse(testing::Slurp(path)); }

const std::pair<double, double> kLaunches[4] = {{12, 42}, {10, 30}, {13, 50}, {11, 38}};

// Four seeds: two "spinner", two "flopper"; the last one's fruit height in its metadata.
std::vector<std::string> WriteSeeds(const TempDir& dir) {
  std::vector<std::string> paths;
  for (int i = 0; i < 4; ++i) {
    std::vector<std::pair<std::string, std::string>> meta = {
        {"group", i < 2 ? "spinner" : "flopper"}};
    if (i == 3) meta.emplace_back("launch_height_m", "1");
    paths.push_back((dir / ("seed_" + std::to_string(i + 1) + ".csv")).string());
    WriteSeed(paths.back(), Launch(kLaunches[i].first, kLaunches[i].second), i + 1, meta);
  }
  return paths;
}

TEST(PerTrack, DefaultOutputIsFitJsonAndSaysSo) {
  TempDir dir;
  WriteSeed((dir / "a.csv").string(), Launch(12, 42), 1);
  const auto r =
      testing::Run("cd '" + dir.string() + "' && '" + std::string(DISCFIT_EXE) + "' a.csv -q", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "fit.json"));
  EXPECT_NE(r.out.find("wrote fit.json"), std::string::npos) << r.out;
  EXPECT_EQ(ReadJson((dir / "fit.json").string()).at("mode"), "joint");
}

TEST(PerTrack, FitsEachSeedWithSummaryGroupsTableAndLandings) {
  TempDir dir;
  DiscfitOptions o;
  o.tracks = WriteSeeds(dir);
  o.output = (dir / "fit.json").string();
  o.table_csv = (dir / "seeds.csv").string();
  o.per_track = true;
  o.group_by = "group";
  o.threads = 2;
  o.ground_height_m = 1.0;  // the fourth seed's metadata says the same
  o.fit = "C_D,C_M";
  o.plot_prefix = (dir / "figs" / "seeds").string();
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << err.str();
  const json j = ReadJson(o.output);
  EXPECT_EQ(j.at("mode"), "per-track");
  // The dispersal map of camera-plane tracks is a range chart: one row per landed seed, its range
  // and 95 % interval (a top view would put every seed on one line).
  {
    std::istringstream dat(testing::Slurp(dir / "figs" / "seeds_dispersal.dat"));
    int points = 0;
    for (std::string line; std::getline(dat, line);) points += !line.empty() && line[0] != '#';
    EXPECT_EQ(points, 4);
    const std::string gp = testing::Slurp(dir / "figs" / "seeds_dispersal.gp");
    EXPECT_NE(gp.find("xerrorbars"), std::string::npos) << gp;
    EXPECT_NE(gp.find("seed_3.csv"), std::string::npos) << gp;  // labelled by file name
  }
  const json& tracks = j.at("tracks");
  ASSERT_EQ(tracks.size(), 4u);
  // Each seed's own coefficients, shaped like the top level, within 3 standard errors of the
  // truth (a deterministic set of seeds; 3 so that 4 x 2 independent checks do not fail by
  // chance at 5 % each).
  std::vector<double> cd;
  for (std::size_t i = 0; i < 4; ++i) {
    const json& c = tracks[i].at("coefficients");
    for (const char* k : {"c_d", "c_m", "e"}) ASSERT_TRUE(c.contains(k)) << k;
    EXPECT_TRUE(tracks[i].at("converged").get<bool>());
    const char* keys[2] = {"c_d", "c_m"};
    for (int k = 0; k < 2; ++k) {
      ASSERT_TRUE(c.at(keys[k]).at("identifiable").get<bool>()) << i << keys[k];
      EXPECT_TRUE(testing::WithinStderr(c.at(keys[k]).at("value").get<double>(), kTruth[k],
                                        c.at(keys[k]).at("stderr").get<double>(), 0.01, 3.0))
          << "track " << i + 1 << " " << keys[k];
    }
    EXPECT_FALSE(c.at("e").at("fitted").get<bool>());
    cd.push_back(c.at("c_d").at("value").get<double>());
  }
  // The population summary, by hand: mean, SD (n - 1) and mean +- t(0.975, 3) SD / 2.
  double mean = 0;
  for (double v : cd) mean += v / 4;
  double ss = 0;
  for (double v : cd) ss += (v - mean) * (v - mean);
  const double sd = std::sqrt(ss / 3);
  const json& s = j.at("summary").at("c_d");
  EXPECT_EQ(s.at("n"), 4);
  EXPECT_NEAR(s.at("mean").get<double>(), mean, 1e-12);
  EXPECT_NEAR(s.at("sd").get<double>(), sd, 1e-12);
  EXPECT_NEAR(s.at("ci95")[0].get<double>(), mean - 3.18244631 * sd / 2, 1e-8);
  EXPECT_NEAR(s.at("ci95")[1].get<double>(), mean + 3.18244631 * sd / 2, 1e-8);
  EXPECT_EQ(j.at("summary").at("e").at("n"), 0);  // held fixed: not in the summary
  EXPECT_NEAR(j.at("coefficients").at("c_d").at("value").get<double>(), mean, 1e-12);
  // Groups: two seeds each, spinner = tracks 1-2.
  const json& g = j.at("summary_by_group");
  EXPECT_EQ(g.at("key"), "group");
  EXPECT_EQ(g.at("values").at("spinner").at("c_d").at("n"), 2);
  EXPECT_NEAR(g.at("values").at("spinner").at("c_d").at("mean").get<double>(), (cd[0] + cd[1]) / 2,
              1e-12);
  EXPECT_NEAR(g.at("values").at("flopper").at("c_d").at("mean").get<double>(), (cd[2] + cd[3]) / 2,
              1e-12);
  // Landings: every seed lands; the fourth seed's ground comes from its metadata.
  for (std::size_t i = 0; i < 4; ++i) {
    const json& l = tracks[i].at("landing");
    ASSERT_TRUE(l.at("landed").get<bool>()) << l.dump();
    EXPECT_EQ(l.at("ground_height_m"), 1.0);
    EXPECT_GT(l.at("range_m").get<double>(), 0.5);
    EXPECT_LT(l.at("range_ci95_m")[0].get<double>(), l.at("range_m").get<double>());
    EXPECT_GT(l.at("range_ci95_m")[1].get<double>(), l.at("range_m").get<double>());
    EXPECT_EQ(l.at("point_m").size(), 3u);
    EXPECT_GT(l.at("flight_time_s").get<double>(), 0.1);
  }
  EXPECT_EQ(tracks[3].at("landing").at("ground_height_source"), "metadata launch_height_m");
  EXPECT_EQ(tracks[0].at("landing").at("ground_height_source"), "option --ground-height");
  // The table: a header and one row per track, with the JSON's range.
  std::vector<std::string> lines;
  {
    std::istringstream in(testing::Slurp(o.table_csv));
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line[0] != '#') lines.push_back(line);
    }
  }
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_NE(lines[0].find("range_m,range_ci95_low_m"), std::string::npos);
  const std::string table = testing::Slurp(o.table_csv);
  EXPECT_NE(table.find("seed_4.csv,flopper,yes"), std::string::npos) << table;
  EXPECT_NE(table.find(FormatDouble(tracks[2].at("landing").at("range_m").get<double>())),
            std::string::npos);
  // The printed summary names the population numbers and the landing table.
  EXPECT_NE(out.str().find("population summary"), std::string::npos);
  EXPECT_NE(out.str().find("group = spinner"), std::string::npos);
  EXPECT_NE(out.str().find("95% interval by the delta method"), std::string::npos);
}

// sample_tracks/batch (five 3-D seeds of known C_D 0.301, C_M 0.035): each seed's own C_D and
// C_M within 3 standard errors of the truth, and within their 95 % intervals at the expected
// rate: at least 8 of the 10 (P(<= 7 of 10) = 1.2 % for honest 95 % intervals).
TEST(PerTrack, SampleBatchCoefficientsWithinTheirIntervals) {
  TempDir dir;
  DiscfitOptions o;
  for (int i = 1; i <= 5; ++i) {
    o.tracks.push_back(std::string(DISC_SAMPLE_TRACKS_DIR) + "/batch/seed_batch_0" +
                       std::to_string(i) + ".csv");
  }
  o.output = (dir / "fit.json").string();
  o.per_track = true;
  o.threads = 2;
  o.ground_height_m = 1.0;
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << err.str();
  const json j = ReadJson(o.output);
  int inside = 0;
  for (const json& t : j.at("tracks")) {
    const char* keys[2] = {"c_d", "c_m"};
    for (int k = 0; k < 2; ++k) {
      const json& c = t.at("coefficients").at(keys[k]);
      ASSERT_TRUE(c.at("identifiable").get<bool>()) << t.at("file") << " " << keys[k];
      const double v = c.at("value").get<double>(), se = c.at("stderr").get<double>();
      EXPECT_TRUE(testing::WithinStderr(v, kTruth[k], se, 0.02, 3.0))
          << t.at("file") << " " << keys[k];
      inside += std::abs(v - kTruth[k]) <= 1.959963984540054 * se;
    }
    EXPECT_TRUE(t.at("landing").at("landed").get<bool>());
  }
  EXPECT_GE(inside, 8);
}

TEST(PerTrack, JointFitKeepsItsMeaningAndReportsLandings) {
  TempDir dir;
  DiscfitOptions o;
  o.tracks = WriteSeeds(dir);
  o.tracks.resize(2);
  o.output = (dir / "fit.json").string();
  o.fit = "C_D,C_M";
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << err.str();
  const json j = ReadJson(o.output);
  EXPECT_EQ(j.at("mode"), "joint");
  EXPECT_FALSE(j.contains("summary"));
  EXPECT_FALSE(j.at("tracks")[0].contains("coefficients"));
  // No ground given: no landing, said in the JSON and in the summary.
  EXPECT_TRUE(j.at("tracks")[0].at("landing").contains("note"));
  EXPECT_FALSE(j.at("tracks")[0].at("landing").contains("range_m"));
  EXPECT_NE(out.str().find("landing: not predicted"), std::string::npos);
}

// Replay: discsim fly --coefficients fit.json --track K lands where discfit said, in the track's
// own coordinates, and its samples at the observed times overlay the observed points.
TEST(PerTrack, ReplayOfATrackMatchesTheFitsLanding) {
  TempDir dir;
  DiscfitOptions o;
  o.tracks = WriteSeeds(dir);
  o.tracks.resize(2);
  // Seed 2 is twice as heavy, as its metadata says: fitted and replayed with its own mass (with
  // the shared one its replay would land metres away from the fit's landing).
  FlightSpec heavy = Launch(kLaunches[1].first, kLaunches[1].second);
  heavy.model.disc.mass_kg *= 2;
  WriteSeed(o.tracks[1], heavy, 2, {{"mass_kg", FormatSig(heavy.model.disc.mass_kg, 10)}});
  o.output = (dir / "fit.json").string();
  o.fit = "C_D,C_M";
  o.ground_height_m = 1.0;
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << err.str();
  const json fit = ReadJson(o.output);
  EXPECT_DOUBLE_EQ(fit.at("tracks")[1].at("disc").at("mass_kg").get<double>(),
                   heavy.model.disc.mass_kg);
  EXPECT_FALSE(fit.at("tracks")[0].contains("disc"));  // seed 1: the preset's, shared
  const json& l = fit.at("tracks")[1].at("landing");
  const TrackTable observed = ReadTrackCsv(o.tracks[1]);
  for (const std::string k : {"2", "seed_2.csv"}) {
    FlyOptions f;
    f.setup.coefficients_file = o.output;
    f.track = k;
    f.json = true;
    f.trajectory_csv = (dir / "replay.csv").string();
    for (int i : {0, 30, 120}) f.times_s.push_back(observed.rows[i][0]);
    std::ostringstream fo, fe;
    ASSERT_EQ(RunFly(f, fo, fe), 0) << fe.str();
    const json r = json::parse(fo.str());
    EXPECT_EQ(r.at("track").at("index"), 2);
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(r.at("track").at("landing_point_m")[a].get<double>(),
                  l.at("point_m")[a].get<double>(), 1e-5)
          << a;
    }
    EXPECT_NEAR(r.at("range_m").get<double>(), l.at("range_m").get<double>(), 1e-5);
    EXPECT_NEAR(r.at("flight_time_s").get<double>(), l.at("flight_time_s").get<double>(), 1e-6);
    EXPECT_NE(r.at("coefficients_source").get<std::string>().find("shared"), std::string::npos);
    // Fixed e: the replay warns that it was not fitted.
    EXPECT_NE(fe.str().find("e was held fixed"), std::string::npos) << fe.str();
    // The samples at observed times lie on the observed points (within the noise: 0.3 mm per
    // coordinate, 3 mm allowed).
    const TrackTable traj = ReadTrackCsv(f.trajectory_csv);
    const int it = traj.Column("t_s"), ix = traj.Column("x_m"), iy = traj.Column("y_m");
    ASSERT_GE(traj.rows.size(), 3u);
    for (int s = 0; s < 3; ++s) {
      const int i = s == 0 ? 0 : s == 1 ? 30 : 120;
      EXPECT_NEAR(traj.rows[s][it], observed.rows[i][0], 1e-12);
      EXPECT_NEAR(traj.rows[s][ix], observed.rows[i][1], 3e-3);
      EXPECT_NEAR(traj.rows[s][iy], observed.rows[i][2], 3e-3);
    }
  }
  FlyOptions bad;
  bad.setup.coefficients_file = o.output;
  bad.track = "3";
  std::ostringstream bo, be;
  EXPECT_THROW(RunFly(bad, bo, be), InvalidArgument);
}

}  // namespace
}  // namespace disc
