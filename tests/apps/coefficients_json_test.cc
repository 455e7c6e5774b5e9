#include "apps/common/coefficients_json.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "test_util.h"

namespace disc {
namespace {

TEST(CoefficientJson, RoundTrip) {
  CoefficientFile f;
  f.c_d = {0.31, 0.01, true, true, true, false, 0, 0, ""};
  f.c_m = {0.04, 0.002, true, true, true, false, 0, 0, ""};
  f.e = {0.5, -1, false, false, true, false, 0, 0, "angle of attack stays near zero"};
  f.has_disc = true;
  f.disc = {1.7e-6, 0.00125, 0.00046, 1000};
  f.extra["tracks"] = nlohmann::json::array({{{"file", "a.csv"}, {"rms_residual_m", 1e-4}}});
  const auto dir = testing::TempDir();
  const std::string p = (dir / "fit.json").string();
  WriteCoefficientFile(p, f);
  const CoefficientFile g = ReadCoefficientFile(p);
  EXPECT_EQ(g.c_d.value, 0.31);
  EXPECT_EQ(g.c_d.std_error, 0.01);
  EXPECT_TRUE(g.c_d.fitted);
  EXPECT_LT(g.e.std_error, 0);
  EXPECT_FALSE(g.e.identifiable);
  EXPECT_EQ(g.disc.spin_hz, 1000);
  EXPECT_EQ(g.extra["tracks"][0]["file"], "a.csv");
  const nlohmann::json j = nlohmann::json::parse(testing::Slurp(p));
  EXPECT_TRUE(j["coefficients"]["e"]["stderr"].is_null());
  EXPECT_NEAR(j["coefficients"]["c_d"]["ci95"][0].get<double>(), 0.31 - 1.96 * 0.01, 1e-4);
  EXPECT_FALSE(j["coefficients"].contains("C_D"));
}

TEST(CoefficientJson, ReadsFilesWithTheOldKeys) {
  const auto dir = testing::TempDir();
  const std::string p = (dir / "old.json").string();
  std::ofstream(p) << R"({"coefficients": {"C_D": {"value": 0.3, "fitted": true},
                                           "C_M": {"value": 0.04, "fitted": true},
                                           "e": {"value": 0.5, "fitted": false}}})";
  const CoefficientFile f = ReadCoefficientFile(p);
  EXPECT_EQ(f.c_d.value, 0.3);
  EXPECT_EQ(f.c_m.value, 0.04);
  EXPECT_EQ(f.e.value, 0.5);
}

TEST(CoefficientJson, BadFilesNameTheMember) {
  const auto dir = testing::TempDir();
  auto expect = [&](const std::string& text, const std::string& needle) {
    const std::string p = (dir / "bad.json").string();
    std::ofstream(p) << text;
    try {
      ReadCoefficientFile(p);
      ADD_FAILURE() << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect("{", "not valid JSON");
  expect("{}", "missing object member 'coefficients'");
  expect(R"({"coefficients": {"C_D": {"value": 1, "fitted": true}}})", "coefficients.c_m");
  expect(R"({"coefficients": {"C_D": {"value": "x", "fitted": true}, "C_M": {}, "e": {}}})",
         "coefficients.C_D.value must be a finite number");
  EXPECT_THROW(ReadCoefficientFile((dir / "none.json").string()), InputError);
  // Issue 13: a library exception escaped, unnamed (row 1); format, version and model were never
  // checked (row 6); model rules named only the struct field, as a usage error (row 7).
  const std::string ok = R"("coefficients": {"c_d": {"value": 0.3, "fitted": true},
                                            "c_m": {"value": 0.04, "fitted": true},
                                            "e": {"value": 0.5, "fitted": false}})";
  expect(R"({"coefficients": 1e400})", "bad.json: not valid JSON");
  expect("{" + ok + R"(, "format": "discflight-sweep"})", "member format \"discflight-sweep\"");
  expect("{" + ok + R"(, "format": "discflight-coefficients", "format_version": 99})",
         "format_version 99: not supported");
  expect("{" + ok + R"(, "model": "warp-drive"})", "member model \"warp-drive\": unknown model");
  expect("{" + ok + R"(, "converged": "yes"})", "member converged must be true or false");
  expect(R"({"coefficients": {"c_d": {"value": -1, "fitted": true},
                              "c_m": {"value": 0.04, "fitted": true},
                              "e": {"value": 0.5, "fitted": false}}})",
         "bad.json: member coefficients.c_d = -1: must be finite and >= 0");
  expect(R"({"coefficients": {"c_d": {"value": 0.3, "fitted": true},
                              "c_m": {"value": 0.04, "fitted": true},
                              "e": {"value": 2, "fitted": false}}})",
         "member coefficients.e = 2: must lie in (0, 1]");
  expect("{" + ok + R"(, "disc": {"mass_kg": 0, "radius_m": 1, "thickness_m": 1, "spin_hz": 1}})",
         "member disc.mass_kg = 0");
  expect("{" + ok + R"(, "disc": [1, 2]})", "missing member disc.mass_kg");
}

TEST(CoefficientJson, ReadsModelAndConvergedFlag) {
  const CoefficientFile f = ParseCoefficientFile(
      R"({"format": "discflight-coefficients", "format_version": 1, "model": "thesis",
          "converged": false,
          "coefficients": {"c_d": {"value": 0.3, "fitted": true},
                           "c_m": {"value": 0.04, "fitted": true},
                           "e": {"value": 0.5, "fitted": false}}})",
      "f.json");
  EXPECT_EQ(f.model, "thesis");
  EXPECT_FALSE(f.converged);
}

}  // namespace
}  // namespace disc
