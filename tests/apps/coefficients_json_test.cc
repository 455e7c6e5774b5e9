#include "apps/common/coefficients_json.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "test_util.h"

namespace disc {
namespace {

TEST(CoefficientJson, RoundTrip) {
  CoefficientFile f;
  f.c_d = {0.31, 0.01, true, true, ""};
  f.c_m = {0.04, 0.002, true, true, ""};
  f.e = {0.5, -1, false, false, "angle of attack stays near zero"};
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
}

}  // namespace
}  // namespace disc
