// discsim as its users run it: exit codes, messages, files left behind, resume and merge.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "apps/common/track_csv.h"
#include "test_util.h"

namespace disc {
namespace {

const std::string kExe = DISCSIM_EXE;

TEST(DiscsimCli, FlyJsonHasTheDocumentedKeys) {
  const auto dir = testing::TempDir();
  const auto r =
      testing::Run(kExe + " fly --json --preset coaster --model thesis-atan2 --phi-deg 270", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"landed", "flight_time_s", "range_m", "downrange_m", "lateral_m"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_TRUE(j["landed"].get<bool>());
  EXPECT_NEAR(j["range_m"].get<double>(), 10.6911, 1e-4);  // Table 4.2, phi0 = 270°
}

TEST(DiscsimCli, ConfigFileUsesTheOptionNames) {
  const auto dir = testing::TempDir();
  std::ofstream(dir / "run.toml")
      << "preset = \"coaster\"\nmodel = \"thesis-atan2\"\nphi-deg = 100\n";
  auto r = testing::Run(kExe + " fly --json --config " + (dir / "run.toml").string(), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(nlohmann::json::parse(r.out)["range_m"].get<double>(), 13.8068, 1e-4);
  std::ofstream(dir / "bad.toml") << "preset = \"coaster\"\nspin = 3\n";
  r = testing::Run(kExe + " fly --config " + (dir / "bad.toml").string(), dir);
  EXPECT_EQ(r.exit_code, 2);  // a usage error, as in every tool
  EXPECT_NE(r.err.find("unknown key 'spin'"), std::string::npos) << r.err;
}

struct BadCase {
  const char* args;
  int exit_code;
  const char* message;
};

TEST(DiscsimCli, BadInputGivesAClearErrorAndLeavesNoFile) {
  const BadCase cases[] = {
      {"fly --mass -1", 2, "--mass -1: must be a finite number > 0"},
      {"fly --mass 0", 2, "--mass 0"},
      {"fly --radius 0", 2, "--radius 0"},
      {"fly --thickness -0.001", 2, "--thickness -0.001"},
      {"fly --spin-hz 0", 2, "--spin-hz 0"},
      {"fly --model thesis --spin-hz 0", 2, "--spin-hz 0"},
      {"fly --e 0", 2, "--e 0: must lie in (0, 1]"},
      {"fly --speed nan", 2, "--speed"},
      {"fly --speed 12x", 2, "--speed"},
      {"fly --preset frisbee", 2, "unknown preset 'frisbee'"},
      {"fly --model newton", 2, "unknown model 'newton'"},
      {"fly --integrator euler", 2, "unknown integrator 'euler'"},
      {"fly --rtol 0", 2, "rtol"},
      {"fly --coefficients missing.json", 1, "missing.json: cannot open"},
      {"fly --model thesis --beta-deg 90", 1, "vertical velocity"},
      {"fly --bogus 1", 2, "--bogus"},
      {"sweep --phi 90:270", 2, "--phi '90:270': a range needs exactly start:stop:step"},
      {"sweep --phi 90:270:0", 2, "step must be > 0"},
      {"sweep --beta 10,x", 2, "'x' is not a finite number"},
      {"sweep --spin 0:100:50", 2, "--spin 0: must be a finite number > 0"},
      {"sweep --shard 3/2", 2, "--shard '3/2'"},
      {"merge nothere.csv", 2, "nothere.csv"},
      // Issue 13.
      {"sweep --phi 0:65535:1 --spin 1:65536:1 --heights 0:65535:1 --speeds 1:65536:1", 2,
       "the grid has 1.845e+19 flights (65536 x 65536 x 65536 x 1 x 65536): too many"},  // row 2
      {"fly --cd ''", 2, "--cd"},                                                        // row 4
      {"sweep --phi 1,2,", 2, "--phi '1,2,': an empty value in the list"},               // row 12
      {"sweep --phi 90:270:45:", 2, "--phi '90:270:45:': a range needs exactly"},        // row 12
      {"sweep --beta 95", 2, "--beta 95: must lie in [-90, 90] degrees"},                // row 13
      {"", 2, "subcommand"},
  };
  for (const BadCase& c : cases) {
    const auto dir = testing::TempDir();
    const std::string args = c.args;
    const bool writes = args.rfind("fly", 0) == 0 || args.rfind("merge", 0) == 0;
    const std::string out = (dir / "out.csv").string();
    const std::string cmd =
        kExe + " " + args + (args.rfind("fly", 0) == 0 ? " --trajectory " + out : "") +
        (args.rfind("sweep", 0) == 0 || (writes && args.rfind("merge", 0) == 0) ? " -o " + out
                                                                                : "");
    const auto r = testing::Run("cd " + dir.string() + " && " + cmd, dir);
    EXPECT_EQ(r.exit_code, c.exit_code) << cmd << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << cmd << "\nstderr: " << r.err;
    EXPECT_EQ(testing::CountFiles(dir), 0) << cmd << ": left a file behind";
  }
}

// Issue 13: bad coefficient files (rows 1, 6, 7) and bad --config values (rows 4, 7) name the
// file and the key; nothing is written.
TEST(DiscsimCli, BadFilesNameTheFileAndTheKey) {
  const auto inputs = testing::TempDir();
  auto file = [&](const std::string& name, const std::string& text) {
    std::ofstream(inputs / name) << text;
    return (inputs / name).string();
  };
  const std::string coef = R"("coefficients": {"c_d": {"value": 0.3, "fitted": true},
      "c_m": {"value": 0.04, "fitted": true}, "e": {"value": 0.5, "fitted": false}})";
  const BadCase cases[] = {
      {"--coefficients 1e400.json", 1, "1e400.json: not valid JSON"},
      {"--coefficients warp.json", 1, "warp.json: member model \"warp-drive\": unknown model"},
      {"--coefficients unconverged.json", 1, "unconverged.json: the fit did not converge"},
      {"--coefficients format.json", 1, "format.json: member format"},
      {"--coefficients v99.json", 1, "v99.json: member format_version 99"},
      {"--coefficients neg_cd.json", 1, "neg_cd.json: member coefficients.c_d = -1"},
      {"--coefficients e2.json", 1, "e2.json: member coefficients.e = 2: must lie in (0, 1]"},
      {"--config cd_empty.toml", 2, "cd_empty.toml: key 'cd': empty value"},
      {"--config height_empty.toml", 2, "height_empty.toml: key 'height': empty value"},
      {"--config neg_speed.toml", 2, "neg_speed.toml: key 'speed' = -1: must be finite and >= 0"},
  };
  file("1e400.json", R"({"coefficients": 1e400})");
  file("warp.json", "{" + coef + R"(, "model": "warp-drive"})");
  file("unconverged.json", "{" + coef + R"(, "converged": false})");
  file("format.json", "{" + coef + R"(, "format": "something-else"})");
  file("v99.json", "{" + coef + R"(, "format": "discflight-coefficients", "format_version": 99})");
  file("neg_cd.json", R"({"coefficients": {"c_d": {"value": -1, "fitted": true},
      "c_m": {"value": 0.04, "fitted": true}, "e": {"value": 0.5, "fitted": false}}})");
  file("e2.json", R"({"coefficients": {"c_d": {"value": 0.3, "fitted": true},
      "c_m": {"value": 0.04, "fitted": true}, "e": {"value": 2, "fitted": false}}})");
  file("cd_empty.toml", "cd = \"\"\n");
  file("height_empty.toml", "height =\n");
  file("neg_speed.toml", "speed = -1\n");
  for (const BadCase& c : cases) {
    // A folder of its own for each case's output (a second TempDir() would be the same folder
    // and wipe the inputs).
    const auto dir = inputs / "out";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const std::string cmd = "cd " + inputs.string() + " && " + kExe + " fly " + c.args +
                            " --trajectory " + (dir / "out.csv").string();
    const auto r = testing::Run(cmd, dir);
    EXPECT_EQ(r.exit_code, c.exit_code) << cmd << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << cmd << "\nstderr: " << r.err;
    EXPECT_EQ(testing::CountFiles(dir), 0) << cmd << ": left a file behind";
  }
  // Asked for, the unconverged fit is used; a model other than --model is said.
  const auto dir = testing::TempDir();
  file("thesis_unconverged.json", "{" + coef + R"(, "model": "thesis", "converged": false})");
  const auto r = testing::Run(kExe + " fly --allow-unconverged --coefficients " +
                                  (inputs / "thesis_unconverged.json").string(),
                              dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("discsim: warning: " + (inputs / "thesis_unconverged.json").string() +
                       ": fitted with model thesis, simulated with model vector (--model)"),
            std::string::npos)
      << r.err;
}

TEST(DiscsimCli, FailedRunKeepsThePreviousOutput) {
  const auto dir = testing::TempDir();
  const std::string out = (dir / "traj.csv").string();
  ASSERT_EQ(testing::Run(kExe + " fly --trajectory " + out, dir).exit_code, 0);
  const std::string before = testing::Slurp(out);
  EXPECT_EQ(
      testing::Run(kExe + " fly --model thesis --beta-deg 90 --trajectory " + out, dir).exit_code,
      1);
  EXPECT_EQ(testing::Slurp(out), before);
}

std::string Rows(const std::string& path) {
  // The data rows only (metadata holds the command line, which differs between runs).
  const TrackTable t = ReadTrackCsv(path);
  std::string s;
  for (const auto& r : t.rows) {
    for (double v : r) s += FormatDouble(v) + ",";
    s += "\n";
  }
  return s;
}

const char* kGrid = " sweep -q --preset ruellia --phi 90:270:5 --beta 0:60:4 --spin 500,1500 ";

TEST(DiscsimCli, KilledSweepResumesToTheSameResult) {
  const auto dir = testing::TempDir();
  const std::string full = (dir / "full.csv").string(), part = (dir / "part.csv").string();
  // 16,833 flights: about 2 s on one core; the second run is killed as soon as its partial file
  // holds 200 rows (polled, not after a fixed time: on a loaded machine a fixed delay may end
  // before the first row or after the last), so the kill lands mid-sweep.
  const std::string kLongGrid =
      " sweep -q --preset ruellia --phi 90:270:1 --beta 0:60:2 --spin 500,1000,1500 ";
  auto r = testing::Run(kExe + kLongGrid + "-o " + full, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Kill a second run hard part way; what it finished stays in part.csv.partial.
  const std::string partial = part + ".partial";
  r = testing::Run("(" + kExe + kLongGrid + "-j 1 -o " + part + " & pid=$!; n=0; " +
                       "while kill -0 $pid 2>/dev/null && [ \"$(grep -c . '" + partial +
                       "' 2>/dev/null || echo 0)\" -lt 200 ]; do sleep 0.02; n=$((n+1)); " +
                       "[ $n -gt 3000 ] && break; done; kill -KILL $pid; wait $pid)",
                   dir);
  ASSERT_TRUE(std::filesystem::exists(part + ".partial"));
  EXPECT_FALSE(std::filesystem::exists(part));
  // Without --resume the partial file is not overwritten.
  r = testing::Run(kExe + kLongGrid + "-o " + part, dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  // A resumed run must describe the same sweep.
  r = testing::Run(kExe + kLongGrid + "--cd 0.5 --resume -o " + part, dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("'c_d' differs"), std::string::npos) << r.err;
  r = testing::Run(kExe + kLongGrid + "--resume -o " + part, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("resuming"), std::string::npos) << r.err;
  EXPECT_EQ(Rows(part), Rows(full));
  EXPECT_FALSE(std::filesystem::exists(part + ".partial"));
}

// Issue 13, row 3: two sweeps on one output. The second, with or without --resume, is refused
// while the first runs; the first finishes undisturbed.
TEST(DiscsimCli, ASecondSweepOnOneOutputIsRefused) {
  const auto dir = testing::TempDir();
  const std::string out = (dir / "s.csv").string();
  // One by one (--per-flight) the first sweep lasts about 2 s on one core, long enough for the
  // two refused runs; batched it can end before the second of them starts.
  const std::string grid =
      " sweep -q --per-flight --preset ruellia --phi 90:270:1 --beta 0:60:2 --spin 500,1000,1500 "
      "-j 1 ";
  const std::string pid_file = (dir / "pid").string();
  ASSERT_EQ(std::system(
                (kExe + grid + "-o " + out + " > /dev/null 2>&1 & echo $! > " + pid_file).c_str()),
            0);
  for (int i = 0; i < 200 && !std::filesystem::exists(out + ".lock"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(std::filesystem::exists(out + ".lock"));
  for (const std::string resume : {"", "--resume "}) {
    const auto r = testing::Run(kExe + grid + resume + "-o " + out, dir);
    EXPECT_EQ(r.exit_code, 1) << resume << r.err;
    EXPECT_NE(r.err.find("another sweep is writing " + out + " (pid "), std::string::npos) << r.err;
  }
  // The first sweep ends well: its rows once each, no lock or partial file left.
  std::string pid = testing::Slurp(pid_file);
  pid = pid.substr(0, pid.find('\n'));
  const std::string wait = "while kill -0 " + pid + " 2>/dev/null; do sleep 0.1; done";
  ASSERT_EQ(std::system(wait.c_str()), 0);
  ASSERT_TRUE(std::filesystem::exists(out));
  EXPECT_EQ(ReadTrackCsv(out).rows.size(), 16833u);
  EXPECT_FALSE(std::filesystem::exists(out + ".lock"));
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
  // A lock file left by a killed sweep is stale: the lock went with its process.
  std::ofstream(out + ".lock") << "999999\n";
  const auto r = testing::Run(kExe + kGrid + "-o " + out, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// Issue 13, row 14: killed in its first milliseconds, a sweep leaves half a header; --resume
// starts afresh instead of refusing (a plain rerun points to --resume).
TEST(DiscsimCli, ResumeOfAPartialWithoutAFlightStartsAfresh) {
  const auto dir = testing::TempDir();
  const std::string out = (dir / "s.csv").string();
  std::ofstream(out + ".partial") << "# format: discflight-sweep 1\n# tool: discsim sw";
  auto r = testing::Run(kExe + kGrid + "-o " + out, dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
  r = testing::Run(kExe + kGrid + "--resume -o " + out, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("holds no finished flight; starting afresh"), std::string::npos) << r.err;
  EXPECT_EQ(Rows(out).empty(), false);
  EXPECT_FALSE(std::filesystem::exists(out + ".partial"));
}

TEST(DiscsimCli, ShardsMergeToTheFullSweep) {
  const auto dir = testing::TempDir();
  const std::string full = (dir / "full.csv").string();
  ASSERT_EQ(testing::Run(kExe + kGrid + "-o " + full, dir).exit_code, 0);
  std::string shards;
  for (int k = 1; k <= 3; ++k) {
    const std::string s = (dir / ("s" + std::to_string(k) + ".csv")).string();
    ASSERT_EQ(
        testing::Run(kExe + kGrid + "--shard " + std::to_string(k) + "/3 -o " + s, dir).exit_code,
        0);
    shards += " " + s;
  }
  const std::string merged = (dir / "merged.csv").string();
  auto r = testing::Run(kExe + " merge" + shards + " -o " + merged, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Rows(merged), Rows(full));
  auto table_part = [](const std::string& text) { return text.substr(text.find("beta0_deg,")); };
  EXPECT_EQ(table_part(testing::Slurp(dir / "merged_best_phi.csv")),
            table_part(testing::Slurp(dir / "full_best_phi.csv")));
  // A missing shard and a doubled shard are refused, and nothing is written.
  std::filesystem::remove(merged);
  r = testing::Run(kExe + " merge " + (dir / "s1.csv").string() + " " + (dir / "s2.csv").string() +
                       " -o " + merged,
                   dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("flights missing"), std::string::npos) << r.err;
  r = testing::Run(kExe + " merge" + shards + " " + (dir / "s2.csv").string() + " -o " + merged,
                   dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("given twice"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(merged));
}

}  // namespace
}  // namespace disc
