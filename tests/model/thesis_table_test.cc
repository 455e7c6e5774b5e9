// Golden numbers from the thesis (Table 4.2) and MODEL.md's recomputations (§9, §10, §14.4).
#include <gtest/gtest.h>

#include "model/simulate.h"

namespace disc {
namespace {

struct Row {
  double phi_deg, t, range, z;
};

// Thesis Table 4.2 as printed (two decimals).
const Row kTable42[] = {
    {90, 1.43, 10.66, 0.31},   {100, 2.05, 13.81, -1.51}, {110, 2.11, 12.10, -0.49},
    {120, 2.09, 10.96, 0.45},  {130, 2.05, 10.32, 1.28},  {140, 2.01, 10.04, 1.98},
    {150, 1.96, 9.98, 2.55},   {160, 1.90, 10.06, 2.96},  {170, 1.84, 10.21, 3.23},
    {180, 1.78, 10.38, 3.34},  {190, 1.73, 10.52, 3.30},  {200, 1.67, 10.62, 3.14},
    {210, 1.61, 10.68, 2.87},  {220, 1.57, 10.70, 2.51},  {230, 1.52, 10.70, 2.08},
    {240, 1.49, 10.69, 1.60},  {250, 1.46, 10.67, 1.08},  {260, 1.45, 10.67, 0.54},
    {270, 1.44, 10.69, -0.01},
};

FlightResult Fly(const std::string& preset, Formulation f, double phi_deg,
                 IntegratorKind kind = IntegratorKind::kRungeKutta, double rtol = 1e-10) {
  FlightSpec s = Preset(preset);
  s.formulation = f;
  s.launch.phi0_rad = phi_deg * kDegToRad;
  IntegratorOptions o;
  o.kind = kind;
  o.rtol = rtol;
  o.atol = 1e-12;
  return Simulate(s, o);
}

class Table42 : public ::testing::TestWithParam<Row> {};

TEST_P(Table42, CoasterThesisAtan2WithinPrintedPrecision) {
  const Row r = GetParam();
  const FlightResult res = Fly("coaster", Formulation::kThesisAtan2, r.phi_deg);
  ASSERT_TRUE(res.landed) << res.status;
  // The bound: every entry within 0.01 of the printed value (MODEL.md §9: max 0.0077).
  EXPECT_NEAR(res.flight_time_s, r.t, 0.01);
  EXPECT_NEAR(res.range_m, r.range, 0.01);
  EXPECT_NEAR(res.lateral_m, r.z, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Thesis, Table42, ::testing::ValuesIn(kTable42), [](const auto& p) {
  return "phi" + std::to_string(static_cast<int>(p.param.phi_deg));
});

// MODEL.md §9 column (A) to four decimals: pins the model well below the printed rounding.
TEST(Table42, MatchesModelMdColumnA) {
  const Row a[] = {{90, 1.4377, 10.6554, 0.3129},
                   {100, 2.0533, 13.8068, -1.5067},
                   {180, 1.7842, 10.3779, 3.3350},
                   {270, 1.4450, 10.6911, -0.0057}};
  for (const Row& r : a) {
    const FlightResult res = Fly("coaster", Formulation::kThesisAtan2, r.phi_deg);
    EXPECT_NEAR(res.flight_time_s, r.t, 6e-5) << r.phi_deg;
    EXPECT_NEAR(res.range_m, r.range, 6e-5) << r.phi_deg;
    EXPECT_NEAR(res.lateral_m, r.z, 6e-5) << r.phi_deg;
  }
}

// MODEL.md §9 column (B): saved revision with e = 0.8.
TEST(Table42, SavedRevisionColumnB) {
  FlightSpec s = Preset("coaster");
  s.formulation = Formulation::kThesis;
  s.model.coef.e = 0.8;
  IntegratorOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  s.launch.phi0_rad = 100 * kDegToRad;
  FlightResult res = Simulate(s, o);
  EXPECT_NEAR(res.range_m, 13.8207, 6e-5);
  EXPECT_NEAR(res.lateral_m, -1.5043, 6e-5);
}

// MODEL.md §10 and Tables V-B, V-C: seed flights in all three formulations.
TEST(SeedFlights, MatchModelMdTables) {
  struct Case {
    const char* preset;
    Formulation f;
    double phi, t, range, z;
  } cases[] = {
      {"ruellia", Formulation::kThesis, 270, 1.3323, 6.210, -0.008},
      {"ruellia", Formulation::kThesis, 120, 2.4762, 9.872, -4.668},
      {"ruellia", Formulation::kThesisAtan2, 120, 2.5026, 9.986, -4.104},
      {"ruellia", Formulation::kVector, 120, 1.7686, 7.399, -4.523},
      {"ruellia", Formulation::kVector, 200, 1.7336, 5.195, 2.949},
      {"ruellia-notebook", Formulation::kThesis, 270, 1.3807, 7.678, -0.011},
      {"ruellia-notebook", Formulation::kThesis, 120, 2.5995, 12.769, -7.161},
      {"ruellia-notebook", Formulation::kThesisAtan2, 120, 2.6284, 12.979, -6.500},
      {"ruellia-notebook", Formulation::kVector, 130, 2.6668, 12.075, -8.920},
  };
  for (const Case& c : cases) {
    const FlightResult r = Fly(c.preset, c.f, c.phi);
    ASSERT_TRUE(r.landed) << c.preset << " " << c.phi << ": " << r.status;
    EXPECT_NEAR(r.flight_time_s, c.t, 6e-5)
        << c.preset << " " << FormulationName(c.f) << " " << c.phi;
    EXPECT_NEAR(r.range_m, c.range, 6e-4)
        << c.preset << " " << FormulationName(c.f) << " " << c.phi;
    EXPECT_NEAR(r.lateral_m, c.z, 6e-4) << c.preset << " " << FormulationName(c.f) << " " << c.phi;
  }
}

}  // namespace
}  // namespace disc
