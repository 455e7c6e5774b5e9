#include "apps/discsim.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "apps/common/coefficients_json.h"
#include "apps/common/track_csv.h"
#include "core/error.h"
#include "test_util.h"

namespace disc {
namespace {

TEST(ParseGrid, MathematicaRangeSemantics) {
  EXPECT_EQ(ParseGrid("0:65:2", "beta").size(), 33u);  // 0..64: stop not on the grid
  EXPECT_EQ(ParseGrid("0:64:2", "beta").size(), 33u);  // stop on the grid: included
  EXPECT_EQ(ParseGrid("90:270:2.5", "phi").size(), 73u);
  EXPECT_EQ(ParseGrid("200:4000:100", "spin").size(), 39u);
  EXPECT_EQ(ParseGrid("1,0.75,0.5", "h"), (std::vector<double>{1, 0.75, 0.5}));
  EXPECT_EQ(ParseGrid("7", "h"), (std::vector<double>{7}));
  for (const char* bad : {"1:2", "1:2:0", "2:1:1", "a:2:1", "1,,2", "1:2:3:4", "", "nan"}) {
    EXPECT_THROW(ParseGrid(bad, "phi"), InvalidArgument) << bad;
  }
  try {
    ParseGrid("1:2:-1", "phi-deg");
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("--phi-deg '1:2:-1': step must be > 0"),
              std::string::npos);
  }
}

TEST(BuildSpec, PresetThenCoefficientFileThenOptions) {
  const auto dir = testing::TempDir();
  CoefficientFile f;
  f.c_d = {0.5, 0.01, true, true, true, false, 0, 0, ""};
  f.c_m = {0.05, 0.01, true, true, true, false, 0, 0, ""};
  f.e = {0.7, 0.01, true, true, true, false, 0, 0, ""};
  f.has_disc = true;
  f.disc = {2e-6, 0.0013, 0.0003, 900};
  const std::string p = (dir / "c.json").string();
  WriteCoefficientFile(p, f);
  SimSetup s;
  s.coefficients_file = p;
  s.overrides["cm"] = 0.01;
  const FlightSpec spec = BuildSpec(s);
  EXPECT_EQ(spec.model.coef.c_d, 0.5);
  EXPECT_EQ(spec.model.coef.c_m, 0.01);
  EXPECT_EQ(spec.model.coef.e, 0.7);
  EXPECT_EQ(spec.model.disc.spin_hz, 900);
  s.overrides["mass"] = -1;
  EXPECT_THROW(BuildSpec(s), InvalidArgument);
}

TEST(RunFly, TrajectoryIsATrackFileWithItsParameters) {
  const auto dir = testing::TempDir();
  FlyOptions o;
  o.setup.preset = "coaster";
  o.setup.model = "thesis-atan2";
  o.setup.overrides["phi-deg"] = 100;
  o.trajectory_csv = (dir / "traj.csv").string();
  o.dt_s = 0.01;
  std::ostringstream out, err;
  ASSERT_EQ(RunFly(o, out, err), 0) << err.str();
  const TrackTable t = ReadTrackCsv(o.trajectory_csv);
  ValidateTrack(t, 100);
  EXPECT_EQ(t.Meta("model"), "thesis-atan2");
  EXPECT_EQ(t.Meta("spin_hz"), "7");
  EXPECT_EQ(t.Meta("c_d"), "0.301");
  EXPECT_NEAR(std::stod(t.Meta("range_m")), 13.8068, 1e-4);
  const std::vector<double> y = t.Values("y_m");
  EXPECT_EQ(y.front(), 1.0);
  EXPECT_NEAR(y.back(), 0.0, 1e-9);
  EXPECT_TRUE(t.HasColumn("magnus_y_N"));
  EXPECT_NE(out.str().find("13.8068 m"), std::string::npos) << out.str();
}

TEST(RunSweep, BestPhiFollowsTheThesisRule) {
  const auto dir = testing::TempDir();
  SweepOptions o;
  o.setup.preset = "ruellia-notebook";
  o.setup.model = "thesis";
  o.phi_deg = "90:270:10";
  o.beta_deg = "40";
  o.out = (dir / "s.csv").string();
  o.progress = false;
  std::ostringstream out, err;
  ASSERT_EQ(RunSweep(o, out, err), 0) << err.str();
  const TrackTable t = ReadTrackCsv(o.out);
  ASSERT_EQ(t.rows.size(), 19u);
  const TrackTable b = ReadTrackCsv(BestPhiPath(o.out));
  ASSERT_EQ(b.rows.size(), 1u);
  // MODEL.md §10: with the notebook constants the saved revision peaks at 120° with 12.77 m.
  EXPECT_EQ(b.rows[0][b.Column("best_phi0_deg")], 120);
  EXPECT_NEAR(b.rows[0][b.Column("max_range_m")], 12.769, 1e-3);
  EXPECT_FALSE(std::filesystem::exists(o.out + ".partial"));
}

// A resumed sweep places the partial file's rows by index among the new ones: the file equals an
// uninterrupted run's, and a row that is no flight of the sweep is refused.
TEST(RunSweep, ResumePlacesKeptRowsByIndexAndRefusesForeignOnes) {
  const auto dir = testing::TempDir();
  SweepOptions o;
  o.setup.preset = "ruellia-notebook";
  o.phi_deg = "90:250:20";  // 9 x 2 = 18 flights
  o.beta_deg = "0,30";
  o.shard = "2/3";
  o.progress = false;
  o.out = (dir / "full.csv").string();
  std::ostringstream out, err;
  ASSERT_EQ(RunSweep(o, out, err), 0) << err.str();
  std::ifstream in(o.out);
  std::vector<std::string> head, rows;
  for (std::string line; std::getline(in, line);) {
    const bool header = line[0] == '#' || line.rfind("index,", 0) == 0;
    (header ? head : rows).push_back(line);
  }
  ASSERT_EQ(rows.size(), 6u);  // indices 1, 4, ..., 16 of 18
  auto write_partial = [&](const std::string& out_path, const std::vector<std::string>& kept) {
    std::ofstream f(out_path + ".partial");
    for (const std::string& l : head) f << l << "\n";
    for (const std::string& l : kept) f << l << "\n";
  };
  SweepOptions r = o;
  r.resume = true;
  r.out = (dir / "resumed.csv").string();
  write_partial(r.out, {rows[4], rows[1]});  // out of order, as workers finish
  ASSERT_EQ(RunSweep(r, out, err), 0) << err.str();
  std::ifstream a(o.out), b(r.out);
  std::string la, lb;
  int compared = 0;
  while (std::getline(a, la) && std::getline(b, lb)) {
    if (la.rfind("# command", 0) == 0 || la.rfind("# version", 0) == 0) continue;
    EXPECT_EQ(la, lb);
    ++compared;
  }
  EXPECT_GT(compared, 6);
  // Index 2 belongs to shard 3/3, not to this one.
  r.out = (dir / "foreign.csv").string();
  std::string foreign = rows[0];
  foreign.replace(0, foreign.find(','), "2");
  write_partial(r.out, {foreign});
  try {
    RunSweep(r, out, err);
    ADD_FAILURE() << "a row of another shard was resumed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("index 2 is not a flight of this sweep"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace disc
