// The one CLI vocabulary of discsim, disctrack and discfit: --version everywhere, exit 2 for a
// usage error (bad option value, unknown config key, bad TOML value) naming the option as typed,
// `TOOL: warning:` on stderr, the old spellings still accepted.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "core/version.h"
#include "test_util.h"

namespace disc {
namespace {

const std::string kSim = DISCSIM_EXE;

std::vector<std::string> Exes() {
  std::vector<std::string> e = {kSim};
#ifdef DISCTRACK_EXE
  e.push_back(DISCTRACK_EXE);
#endif
#ifdef DISCFIT_EXE
  e.push_back(DISCFIT_EXE);
#endif
  return e;
}

bool Has(const std::string& s, const std::string& needle) {
  return s.find(needle) != std::string::npos;
}

TEST(CliVocabulary, EveryToolPrintsTheBuildVersion) {
  const auto dir = testing::TempDir();
  for (const std::string& exe : Exes()) {
    const auto r = testing::Run(exe + " --version", dir);
    EXPECT_EQ(r.exit_code, 0) << exe << ": " << r.err;
    EXPECT_TRUE(Has(r.out, disc::Version())) << exe << ": " << r.out;
  }
}

// A small valid track for discfit and a trajectory for everything else.
void WriteTrack(const std::filesystem::path& dir) {
  const auto r = testing::Run(
      kSim + " fly --t-max 0.02 --dt 5e-4 --trajectory " + (dir / "track.csv").string(), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

struct Case {
  std::string command;
  std::string message;  // expected in stderr
};

TEST(CliVocabulary, UsageErrorsExitTwoAndNameTheOptionAsTyped) {
  const auto dir = testing::TempDir();
  WriteTrack(dir);
  const std::string track = (dir / "track.csv").string();
  std::ofstream(dir / "unknown.toml") << "bogus = 1\n";
  std::ofstream(dir / "badvalue.toml") << "speed = \"fast\"\n";
  std::ofstream(dir / "badvalue_fit.toml") << "mass = \"heavy\"\n";
  const std::string unknown = (dir / "unknown.toml").string();
  std::vector<Case> cases = {
      {kSim + " fly --mass abc", "--mass"},
      {kSim + " fly --mass -1", "--mass -1: must be a finite number > 0"},
      {kSim + " fly --c-d -1", "--c-d -1: must be finite and >= 0"},
      {kSim + " fly --beta-deg 95", "--beta-deg 95: must lie in [-90, 90] degrees"},
      {kSim + " sweep -o s.csv --beta 95", "--beta 95: must lie in [-90, 90] degrees"},
      {kSim + " sweep -o s.csv --beta-deg 0,95", "--beta-deg 95: must lie in [-90, 90] degrees"},
      {kSim + " sweep -o s.csv --heights 1,x", "--heights '1,x'"},
      {kSim + " sweep -o s.csv -j -1", "-j"},
      {kSim + " fly --config " + unknown, "unknown key 'bogus'"},
      {kSim + " fly --config " + (dir / "badvalue.toml").string(), "key 'speed'"},
      {kSim + " fly --config " + (dir / "missing.toml").string(), "missing.toml"},
#ifdef DISCSIM_HAS_RENDER
      {kSim + " render " + track + " -o v.mkv --height 64", "--frame-height"},
      {kSim + " render " + track + " -o v.mkv --frame-width x", "--frame-width"},
#endif
#ifdef DISCTRACK_EXE
      {std::string(DISCTRACK_EXE) + " v.mkv --fps fast", "fast"},
      {std::string(DISCTRACK_EXE) + " v.mkv --config " + unknown, "unknown key 'bogus'"},
#endif
#ifdef DISCFIT_EXE
      {std::string(DISCFIT_EXE) + " " + track + " -o f.json --e 2", "--e 2: must be in (0, 1]"},
      {std::string(DISCFIT_EXE) + " " + track + " -o f.json --mass -1", "--mass -1"},
      {std::string(DISCFIT_EXE) + " " + track + " -o f.json --threads -1", "--threads"},
      {std::string(DISCFIT_EXE) + " " + track + " -o f.json --phi0-deg x", "--phi0-deg"},
      {std::string(DISCFIT_EXE) + " " + track + " -o f.json --config " + unknown,
       "unknown key 'bogus'"},
      {std::string(DISCFIT_EXE) + " " + track + " -o f.json --config " +
           (dir / "badvalue_fit.toml").string(),
       "key 'mass'"},
#endif
  };
  for (const Case& c : cases) {
    const auto r = testing::Run("cd '" + dir.string() + "' && " + c.command, dir);
    EXPECT_EQ(r.exit_code, 2) << c.command << "\n" << r.err;
    EXPECT_TRUE(Has(r.err, c.message)) << c.command << "\nstderr: " << r.err;
    EXPECT_TRUE(std::regex_search(r.err, std::regex("^(discsim|disctrack|discfit): error: ")))
        << c.command << "\nstderr: " << r.err;
  }
}

TEST(CliVocabulary, WarningsGoToStderrWithTheToolName) {
  const auto dir = testing::TempDir();
  const auto r = testing::Run(kSim + " fly --t-max 0.01", dir);  // lands later than that
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(Has(r.err, "discsim: warning: ")) << r.err;
  EXPECT_FALSE(Has(r.out, "warning")) << r.out;
  // Every warning the three tools print carries the tool's name.
  const std::regex warning(R"re("([^"]*)warning: )re");
  for (const auto& f : std::filesystem::directory_iterator(DISC_APPS_DIR)) {
    if (f.path().extension() != ".cc") continue;
    const std::string text = testing::Slurp(f.path());
    for (auto it = std::sregex_iterator(text.begin(), text.end(), warning);
         it != std::sregex_iterator(); ++it) {
      const std::string prefix = (*it)[1].str();
      EXPECT_TRUE(prefix == "discsim: " || prefix == "disctrack: " || prefix == "discfit: ")
          << f.path() << ": warning printed as \"" << prefix << "warning: \"";
    }
  }
}

TEST(CliVocabulary, OldSpellingsStillWork) {
  const auto dir = testing::TempDir();
  auto range = [&](const std::string& args) {
    const auto r = testing::Run(kSim + " fly --json --preset coaster " + args, dir);
    EXPECT_EQ(r.exit_code, 0) << args << ": " << r.err;
    return nlohmann::json::parse(r.out)["range_m"].get<double>();
  };
  EXPECT_EQ(range("--cd 0.4 --cm 0.02"), range("--c-d 0.4 --c-m 0.02"));
  EXPECT_EQ(range("--phi-deg 100"), range("--phi0-deg 100"));
  // Sweep grids under the new and the old names give the same rows.
  const std::string a = (dir / "a.csv").string(), b = (dir / "b.csv").string();
  ASSERT_EQ(testing::Run(kSim +
                             " sweep -q --phi-deg 90:270:90 --beta-deg 10,40 --spin-hz 500 "
                             "--height 1,0.5 --speed 8,10 -o " +
                             a,
                         dir)
                .exit_code,
            0);
  ASSERT_EQ(testing::Run(kSim +
                             " sweep -q --phi 90:270:90 --beta 10,40 --spin 500 --heights "
                             "1,0.5 --speeds 8,10 --out " +
                             b,
                         dir)
                .exit_code,
            0);
  auto rows = [](const std::string& p) {
    const std::string t = testing::Slurp(p);
    return t.substr(t.find("\nindex,"));
  };
  EXPECT_EQ(rows(a), rows(b));
  EXPECT_TRUE(Has(testing::Slurp(a),
                  "\nindex,phi0_deg,beta0_deg,spin_hz,height_m,"
                  "launch_speed_m_s,"));
}

TEST(CliVocabulary, FlyJsonParametersAreNumbersUnderTheSharedKeys) {
  const auto dir = testing::TempDir();
  const auto r = testing::Run(kSim + " fly --json --cd 0.3", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto p = nlohmann::json::parse(r.out)["parameters"];
  for (const char* k : {"c_d", "c_m", "e", "launch_speed_m_s", "beta0_deg", "phi0_deg",
                        "alpha0_deg", "spin_hz", "mass_kg", "height_m", "rtol"}) {
    ASSERT_TRUE(p.contains(k)) << k << " in " << p.dump();
    EXPECT_TRUE(p[k].is_number()) << k << " = " << p[k].dump();
  }
  EXPECT_EQ(p["c_d"].get<double>(), 0.3);
  EXPECT_FALSE(p.contains("C_D"));
  EXPECT_FALSE(p.contains("speed_m_s"));
}

}  // namespace
}  // namespace disc
