// discfit end to end: files in, coefficient JSON and residual CSVs out; the CLI's exit codes and
// messages on bad input, with nothing written.
#include "apps/discfit.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../common/test_util.h"
#include "apps/common/coefficients_json.h"
#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "core/error.h"
#include "core/format.h"
#include "fitting/synthetic.h"

namespace disc {
namespace {

namespace fs = std::filesystem;

// A clean temporary folder per test (tests/common/test_util.h).
class DiscfitTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  testing::TempDir dir_;
};

Track SeedTrack(std::uint64_t seed, double fps = 2000, bool has_z = false) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  spec.launch.beta_rad = 42 * kDegToRad;
  spec.launch.alpha0_rad = has_z ? 2 * kDegToRad : 0;
  SyntheticTrackOptions so;
  so.seed = seed;
  so.fps = fps;
  so.has_z = has_z;
  return MakeSyntheticTrack(spec, so, "seed");
}

// Writes a track with the given column names and unit scales (value written = SI / scale).
void WriteTrack(const std::string& path, const Track& t, bool spin_meta = true,
                const std::vector<std::string>& names = {"t_s", "x_m", "y_m", "z_m"},
                double tscale = 1, double lscale = 1) {
  TrackTable tab;
  tab.SetMeta("tool", "fitting_tests");
  if (spin_meta) tab.SetMeta("spin_hz", "1040");
  const int d = t.has_z ? 3 : 2;
  for (int k = 0; k <= d; ++k) tab.columns.push_back(names[k]);
  for (std::size_t i = 0; i < t.t_s.size(); ++i) {
    std::vector<double> row = {t.t_s[i] / tscale};
    for (int k = 0; k < d; ++k) row.push_back(t.r_m[i][k] / lscale);
    tab.rows.push_back(row);
  }
  WriteTrackCsv(path, tab);
}

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST_F(DiscfitTest, WritesCoefficientJsonAndResidualCsvs) {
  WriteTrack(P("a.csv"), SeedTrack(1));
  WriteTrack(P("b.csv"), SeedTrack(2, 2000, true));
  DiscfitOptions o;
  o.tracks = {P("a.csv"), P("b.csv")};
  o.output = P("coef.json");
  o.residuals_dir = P("res");
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find("converged: yes"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("C_D"), std::string::npos);

  const nlohmann::json j = ReadJson(P("coef.json"));
  EXPECT_EQ(j["format"], "discflight-coefficients");
  EXPECT_EQ(j["converged"], true);
  EXPECT_EQ(j["model"], "vector");
  const auto& cd = j["coefficients"]["c_d"];
  // The standard error bounded too: 0.0027 measured on this track, bound about twice that.
  EXPECT_TRUE(
      testing::WithinStderr(cd["value"].get<double>(), 0.301, cd["stderr"].get<double>(), 0.006));
  EXPECT_TRUE(cd["fitted"].get<bool>());
  EXPECT_TRUE(cd["identifiable"].get<bool>());
  EXPECT_EQ(cd["ci95"].size(), 2u);
  EXPECT_TRUE(j["coefficients"]["e"]["stderr"].is_null());  // one 2°-tilted track: not identifiable
  EXPECT_FALSE(j["coefficients"]["e"]["identifiable"].get<bool>());
  ASSERT_EQ(j["tracks"].size(), 2u);
  for (const auto& t : j["tracks"]) {
    EXPECT_TRUE(t["file"].is_string());
    EXPECT_LT(t["rms_residual_m"].get<double>(), 6e-4);
    EXPECT_EQ(t["spin_source"], "metadata spin_hz");
    EXPECT_TRUE(fs::exists(t["residuals_csv"].get<std::string>()));
  }
  EXPECT_EQ(j["tracks"][1]["dims"], 3);
  EXPECT_EQ(j["covariance"]["parameters"], nlohmann::json({"C_D", "C_M"}));
  EXPECT_EQ(j["covariance"]["matrix"].size(), 2u);
  EXPECT_NEAR(j["correlation"]["matrix"][0][0].get<double>(), 1.0, 1e-12);
  EXPECT_TRUE(j.contains("ballistic"));
  EXPECT_TRUE(j.contains("options"));
  EXPECT_EQ(j["provenance"]["tool"], "discfit");
  EXPECT_NEAR(j["disc"]["thickness_m"].get<double>(), 0.00046, 1e-12);

  // The hand-off to discsim: the file reads back through the one reader of the format.
  const CoefficientFile cf = ReadCoefficientFile(P("coef.json"));
  EXPECT_NEAR(cf.c_d.value, cd["value"].get<double>(), 1e-15);

  // Residual CSV: time, observed, predicted, residual, and the robust loss's weight (the
  // default loss is the automatic one).
  const TrackTable r = ReadTrackCsv(P("res/a_residuals.csv"));
  EXPECT_EQ(r.columns,
            (std::vector<std::string>{"t_s", "x_obs_m", "y_obs_m", "x_pred_m", "y_pred_m",
                                      "x_res_m", "y_res_m", "res_m", "weight"}));
  EXPECT_EQ(r.rows.size(), 121u);
  EXPECT_NEAR(r.rows[10][5], r.rows[10][3] - r.rows[10][1], 1e-15);
  const TrackTable r3 = ReadTrackCsv(P("res/b_residuals.csv"));
  EXPECT_TRUE(r3.HasColumn("z_res_m"));
}

TEST_F(DiscfitTest, ColumnMappingAndUnitsForTrackerExports) {
  const Track t = SeedTrack(3);
  WriteTrack(P("si.csv"), t);
  WriteTrack(P("tracker.csv"), t, true, {"time", "x", "y"}, 1e-3, 1e-2);  // ms and cm
  DiscfitOptions o;
  o.tracks = {P("si.csv")};
  o.output = P("si.json");
  o.quiet = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0);
  o.tracks = {P("tracker.csv")};
  o.output = P("tracker.json");
  o.columns = "t=time,x=x,y=y";
  o.units = "cm,ms";
  ASSERT_EQ(RunDiscfit(o, out, err), 0);
  const double a = ReadJson(P("si.json"))["coefficients"]["c_d"]["value"];
  const double b = ReadJson(P("tracker.json"))["coefficients"]["c_d"]["value"];
  EXPECT_NEAR(a, b, 1e-6 * a);
}

TEST_F(DiscfitTest, MissingSpinIsAssumedAndSaidSo) {
  WriteTrack(P("nospin.csv"), SeedTrack(4), false);
  DiscfitOptions o;
  o.tracks = {P("nospin.csv")};
  o.output = P("c.json");
  o.spin_hz = 1000;
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0);
  EXPECT_NE(out.str().find("no spin_hz metadata: spin 1000 Hz assumed (option --spin-hz)"),
            std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find("from preset ruellia"), std::string::npos);
  EXPECT_EQ(ReadJson(P("c.json"))["tracks"][0]["spin_hz"], 1000.0);
}

// Morphology that disctrack wrote into the track files (its --mass, --radius, --thickness) is
// the fit's, and the output says so. A seed twice as heavy as the preset's flies as the preset
// seed would with half its C_D: fitted with the preset's mass, C_D would come out half the truth.
TEST_F(DiscfitTest, MorphologyFromTrackMetadataIsUsedAndSaidSo) {
  const auto heavy_track = [](std::uint64_t seed, double mass_kg) {
    FlightSpec spec = Preset("ruellia");
    spec.launch.speed_m_s = 12;
    spec.launch.beta_rad = 42 * kDegToRad;
    spec.model.disc.mass_kg = mass_kg;
    SyntheticTrackOptions so;
    so.seed = seed;
    return MakeSyntheticTrack(spec, so, "heavy");
  };
  const double preset_mass = Preset("ruellia").model.disc.mass_kg;
  const double true_cd = Preset("ruellia").model.coef.c_d;
  const auto write_with_mass = [&](const std::string& path, const Track& t, double mass_kg) {
    WriteTrack(path, t);
    TrackTable tab = ReadTrackCsv(path);
    tab.SetMeta(keys::kMass, FormatSig(mass_kg, 10));
    WriteTrackCsv(path, tab);
  };
  write_with_mass(P("heavy.csv"), heavy_track(21, 2 * preset_mass), 2 * preset_mass);
  DiscfitOptions o;
  o.tracks = {P("heavy.csv")};
  o.output = P("c.json");
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find(
                "from track metadata (mass_kg); preset ruellia (radius_m, thickness_m): assumed"),
            std::string::npos)
      << out.str();
  nlohmann::json j = ReadJson(P("c.json"));
  EXPECT_DOUBLE_EQ(j["disc"][keys::kMass].get<double>(), 2 * preset_mass);
  EXPECT_NE(j["disc_source"].get<std::string>().find("track metadata"), std::string::npos);
  const double cd = j["coefficients"][keys::kCD]["value"].get<double>();
  const double se = j["coefficients"][keys::kCD]["stderr"].get<double>();
  EXPECT_LT(std::abs(cd - true_cd), 3 * se) << cd << " +- " << se << ", truth " << true_cd;

  // An explicit option wins, and the difference is said.
  o.mass_kg = preset_mass;
  o.output = P("c_option.json");
  std::ostringstream out2, err2;
  ASSERT_EQ(RunDiscfit(o, out2, err2), 0) << err2.str();
  EXPECT_NE(err2.str().find("metadata mass_kg = " + FormatSig(2 * preset_mass, 10) +
                            " differs from --mass"),
            std::string::npos)
      << err2.str();
  const double cd_option =
      ReadJson(P("c_option.json"))["coefficients"][keys::kCD]["value"].get<double>();
  EXPECT_NEAR(cd_option, cd / 2, 0.1 * cd);  // the preset's mass: half the drag coefficient
  // Each quantity's source is named: the option's mass, the file's radius and thickness.
  {
    TrackTable tab = ReadTrackCsv(P("heavy.csv"));
    tab.SetMeta(keys::kRadius, "0.00125");
    tab.SetMeta(keys::kThickness, "0.00046");
    WriteTrackCsv(P("heavy_all.csv"), tab);
    DiscfitOptions oa = o;
    oa.tracks = {P("heavy_all.csv")};
    oa.output = P("c_all.json");
    std::ostringstream outa, erra;
    ASSERT_EQ(RunDiscfit(oa, outa, erra), 0) << erra.str();
    EXPECT_NE(outa.str().find("(from track metadata (radius_m, thickness_m); options (mass_kg))"),
              std::string::npos)
        << outa.str();
  }

  // Seeds of different masses in one joint fit: each track's own, one shared C_D near the truth.
  write_with_mass(P("light.csv"), heavy_track(22, preset_mass), preset_mass);
  o.mass_kg.reset();
  o.tracks = {P("heavy.csv"), P("light.csv")};
  o.output = P("c_joint.json");
  std::ostringstream out3, err3;
  ASSERT_EQ(RunDiscfit(o, out3, err3), 0) << err3.str();
  EXPECT_NE(out3.str().find("each track's own"), std::string::npos) << out3.str();
  j = ReadJson(P("c_joint.json"));
  EXPECT_DOUBLE_EQ(j["tracks"][0]["disc"][keys::kMass].get<double>(), 2 * preset_mass);
  EXPECT_DOUBLE_EQ(j["tracks"][1]["disc"][keys::kMass].get<double>(), preset_mass);
  const double cd_joint = j["coefficients"][keys::kCD]["value"].get<double>();
  const double se_joint = j["coefficients"][keys::kCD]["stderr"].get<double>();
  EXPECT_LT(std::abs(cd_joint - true_cd), 3 * se_joint) << cd_joint << " +- " << se_joint;

  // A metadata value that is no mass stops with the file named.
  TrackTable bad = ReadTrackCsv(P("light.csv"));
  bad.SetMeta(keys::kMass, "heavy");
  WriteTrackCsv(P("bad.csv"), bad);
  o.tracks = {P("bad.csv")};
  o.output = P("c_bad.json");
  std::ostringstream out4, err4;
  try {
    RunDiscfit(o, out4, err4);
    ADD_FAILURE() << "a mass_kg of 'heavy' was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("metadata mass_kg"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(P("c_bad.json")));
}

TEST_F(DiscfitTest, UnconvergedFitExitsNonZeroAndWritesNothingUnlessKept) {
  WriteTrack(P("a.csv"), SeedTrack(5));
  DiscfitOptions o;
  o.tracks = {P("a.csv")};
  o.output = P("c.json");
  o.residuals_dir = P("res");
  o.max_iterations = 1;
  o.ballistic_start = false;
  o.c_d = 1.0;
  o.loss = "none";  // each reweighting round of the robust loss would run another iteration
  std::ostringstream out, err;
  EXPECT_EQ(RunDiscfit(o, out, err), 1);
  EXPECT_NE(err.str().find("DID NOT CONVERGE"), std::string::npos) << err.str();
  EXPECT_FALSE(fs::exists(P("c.json")));
  EXPECT_FALSE(fs::exists(P("res")));
  o.keep_unconverged = true;
  EXPECT_EQ(RunDiscfit(o, out, err), 0);
  EXPECT_EQ(ReadJson(P("c.json"))["converged"], false);
}

// ------------------------------------------------------------------ the CLI: bad-input table

int RunCli(const std::string& args, const std::string& err_file) {
  const std::string cmd = std::string(DISCFIT_EXE) + " " + args + " >/dev/null 2>" + err_file;
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST_F(DiscfitTest, CliSucceedsOnTheRealTrack) {
  const std::string real = std::string(DISC_SHARED_DATA_DIR) + "/ruellia_seed_track_2000fps.csv";
  if (!std::ifstream(real)) GTEST_SKIP() << "shared measured data not found: " << real;
  const std::string cmd = std::string(DISCFIT_EXE) + " " + real + " -o " + P("real.json") +
                          " --loss huber --loss-scale 0.0005 >" + P("out.txt") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << Slurp(P("out.txt"));
  const std::string out = Slurp(P("out.txt"));
  EXPECT_NE(out.find("no spin_hz metadata: spin 1040 Hz assumed (preset ruellia)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("from preset ruellia: assumed, not measured with the tracks"),
            std::string::npos);
  EXPECT_EQ(ReadJson(P("real.json"))["converged"], true);
}

TEST_F(DiscfitTest, CliBadInputTable) {
  const Track good = SeedTrack(6);
  WriteTrack(P("good.csv"), good);
  WriteTrack(P("good1000.csv"), SeedTrack(7, 1000));
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(P(name)) << text;
  };
  std::string few = "t_s,x_m,y_m\n";
  for (int i = 0; i < 5; ++i)
    few += std::to_string(i * 5e-4) + "," + std::to_string(i * 0.004) + ",0\n";
  write("few.csv", few);
  write("nocol.csv", "t_s,x_m\n0,0\n0.0005,0.004\n");
  write("text.csv", "t_s,x_m,y_m\n0,0,0\n0.0005,0.004,nan?\n");
  write("nan.csv", "t_s,x_m,y_m\n0,0,0\n0.0005,0.004,nan\n");
  std::string back = "t_s,x_m,y_m\n";
  for (int i = 0; i < 20; ++i) {
    back += std::to_string(i == 12 ? 0.004 : i * 5e-4) + "," + std::to_string(i * 0.004) + "," +
            std::to_string(i * 0.003) + "\n";
  }
  write("backwards.csv", back);
  write("unknown_key.toml", "loss = \"huber\"\nbogus = 1\n");
  std::string huge = "t_s,x_m,y_m\n";  // issue 13, row 15
  for (int i = 0; i < 20; ++i)
    huge += std::to_string(i * 5e-4) + ",1e300," + std::to_string(i) + "e300\n";
  write("huge.csv", huge);
  struct Case {
    std::string args;
    int exit_code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {P("nocol.csv"), 1, "missing column y_m"},
      {P("text.csv"), 1, "text.csv:3"},
      {P("nan.csv"), 1, "nan.csv:3"},
      {P("few.csv"), 1, "5 samples: need at least 10"},
      {P("backwards.csv"), 1, "backwards.csv:14: column t_s: time"},
      {P("good.csv") + " " + P("good1000.csv"), 1, "different frame rates"},
      {P("good.csv") + " --mass -1", 2, "--mass -1: must be a finite number > 0"},
      {P("good.csv") + " --thickness 0.01 --radius -0.001", 2, "--radius -0.001"},
      {P("good.csv") + " --e 2", 2, "--e 2: must be in (0, 1]"},
      {P("good.csv") + " --columns t=time,x=x,y=y", 1, "missing column time"},
      {P("good.csv") + " --columns q=time", 2, "unknown name 'q'"},
      {P("good.csv") + " --units furlong", 2, "furlong"},
      {P("good.csv") + " --fit C_D,Q", 2, "unknown coefficient 'Q'"},
      {P("missing_file.csv"), 1, "missing_file.csv"},
      {P("good.csv") + " --mass 0", 2, "--mass 0"},
      {P("good.csv") + " --no-such-option", 2, "no-such-option"},
      {P("good.csv") + " --model newton", 2, "newton"},
      {P("good.csv") + " --config " + P("unknown_key.toml"), 2, "bogus"},
      // Issue 13.
      {P("good.csv") + " --config " + P("unknown_key.toml"), 2,
       "unknown_key.toml: unknown key 'bogus'"},                         // row 11
      {P("good.csv") + " " + P("good.csv"), 2, "good.csv given twice"},  // row 10
      {P("good.csv") + " " + P("./good.csv"), 2, "given twice"},         // row 10
      {P("huge.csv"), 1, "huge.csv"},                                    // row 15
      {P("good.csv") + " --thin 0", 2, "--thin"},                        // row 16
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const std::string out_json = P("out.json"), res_dir = P("res");
    const int rc = RunCli(c.args + " -o " + out_json + " --residuals-dir " + res_dir, P("err.txt"));
    const std::string msg = Slurp(P("err.txt"));
    EXPECT_EQ(rc, c.exit_code) << msg;
    EXPECT_NE(msg.find(c.message), std::string::npos) << msg;
    EXPECT_EQ(msg.rfind("discfit: error: ", 0), 0u) << msg;  // usage errors (2) too
    EXPECT_FALSE(fs::exists(out_json));
    EXPECT_FALSE(fs::exists(res_dir));
  }
}

// Issue 13, row 16: a very long track is said before the fit, and --thin takes every Nth point.
TEST_F(DiscfitTest, LongTrackIsSaidUpFrontAndCanBeThinned) {
  WriteTrack(P("long.csv"),
             SeedTrack(9, 400000));  // 0.06 s at 400,000 frames/s: 24,001 points (both ends)
  int rc = RunCli(P("long.csv") + " --fit none -q -o " + P("a.json"), P("err.txt"));
  std::string msg = Slurp(P("err.txt"));
  EXPECT_EQ(rc, 0) << msg;
  EXPECT_NE(msg.find("discfit: warning: " + P("long.csv") + ": 24001 points (more than 20000)"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("--thin N"), std::string::npos) << msg;
  rc = RunCli(P("long.csv") + " --fit none -q --thin 10 -o " + P("b.json"), P("err.txt"));
  msg = Slurp(P("err.txt"));
  EXPECT_EQ(rc, 0) << msg;
  EXPECT_EQ(msg.find("points (more than"), std::string::npos) << msg;
  EXPECT_EQ(ReadJson(P("b.json"))["tracks"][0]["n_points"].get<int>(), 2401) << Slurp(P("b.json"));
}

TEST_F(DiscfitTest, FailedRunLeavesThePreviousOutputIntact) {
  WriteTrack(P("good.csv"), SeedTrack(8));
  ASSERT_EQ(RunCli(P("good.csv") + " -o " + P("c.json"), P("err.txt")), 0);
  const std::string before = Slurp(P("c.json"));
  std::ofstream(P("bad.csv")) << "t_s,x_m,y_m\n0,0,0\n0.0005,x,0\n";
  EXPECT_EQ(RunCli(P("bad.csv") + " -o " + P("c.json"), P("err.txt")), 1);
  EXPECT_EQ(Slurp(P("c.json")), before);
}

}  // namespace
}  // namespace disc
