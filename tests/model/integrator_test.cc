// Analytic cases, CVODE against Runge-Kutta, convergence, failure reporting.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "model/simulate.h"

namespace disc {
namespace {

IntegratorOptions Tight(IntegratorKind kind) {
  IntegratorOptions o;
  o.kind = kind;
  o.rtol = 1e-11;
  o.atol = 1e-13;
  return o;
}

class BothIntegrators : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(BothIntegrators, VacuumParabola) {
  for (Formulation f : {Formulation::kThesis, Formulation::kVector}) {
    FlightSpec s = Preset("coaster");
    s.formulation = f;
    s.model.air.rho_kg_m3 = 0;  // no air: every aerodynamic force vanishes
    const double g = s.model.air.g_m_s2, v0 = 10, b = 40 * kDegToRad, h = 1;
    const FlightResult r = Simulate(s, Tight(GetParam()));
    const double vy = v0 * std::sin(b);
    const double t = (vy + std::sqrt(vy * vy + 2 * g * h)) / g;
    ASSERT_TRUE(r.landed) << r.status;
    EXPECT_NEAR(r.flight_time_s, t, 1e-8);
    EXPECT_NEAR(r.range_m, v0 * std::cos(b) * t, 1e-7);
    EXPECT_NEAR(r.apex_height_m, h + vy * vy / (2 * g), 1e-8);
    EXPECT_NEAR(r.apex_time_s, vy / g, 1e-7);
    EXPECT_NEAR(r.lateral_m, 0.0, 1e-12);
  }
}

TEST_P(BothIntegrators, VerticalFallApproachesTerminalSpeed) {
  // Edge-on disc falling from rest: no lift, no precession, drag area 2dR, so
  // v(t) = vt tanh(g t / vt) and y(t) = h - (vt^2/g) ln cosh(g t / vt).
  FlightSpec s = Preset("ruellia");
  s.launch.speed_m_s = 0;
  s.launch.use_normal = true;
  s.launch.normal = Eigen::Vector3d(1, 0, 0);
  s.launch.height_m = 100;
  s.model.coef.c_m = 0;  // the Magnus force of an edge-on spinning disc would push it sideways
  const DiscParams& d = s.model.disc;
  const double g = s.model.air.g_m_s2, rho = s.model.air.rho_kg_m3, cd = s.model.coef.c_d;
  const double vt = std::sqrt(2 * d.mass_kg * g / (rho * cd * 2 * d.thickness_m * d.radius_m));
  SampleRequest req;
  req.times_s = {0.5, 1.0, 2.0, 4.0};
  IntegratorOptions o = Tight(GetParam());
  o.t_max_s = 20;
  const FlightResult r = Simulate(s, o, &req);
  ASSERT_GE(r.trajectory.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    const double t = req.times_s[i];
    const Sample& smp = r.trajectory[i];
    EXPECT_NEAR(smp.t_s, t, 1e-12);
    EXPECT_NEAR(-smp.v.y(), vt * std::tanh(g * t / vt), 1e-7 * vt) << t;
    EXPECT_NEAR(smp.r.y(), 100 - vt * vt / g * std::log(std::cosh(g * t / vt)), 1e-7) << t;
    EXPECT_NEAR(smp.r.x(), 0.0, 1e-12);
  }
  EXPECT_TRUE(r.landed);
  EXPECT_NEAR(std::abs(r.landing_velocity.y()), vt, 1e-3 * vt);  // terminal by then
}

INSTANTIATE_TEST_SUITE_P(Kinds, BothIntegrators,
                         ::testing::Values(IntegratorKind::kRungeKutta, IntegratorKind::kCvode),
                         [](const auto& p) { return IntegratorName(p.param); });

TEST(Integrators, CvodeAgreesWithRungeKuttaAtTightTolerance) {
  for (const char* preset : {"coaster", "ruellia", "ruellia-notebook"}) {
    for (Formulation f : {Formulation::kThesis, Formulation::kThesisAtan2, Formulation::kVector}) {
      for (double phi : {120.0, 200.0, 270.0}) {
        FlightSpec s = Preset(preset);
        s.formulation = f;
        s.launch.phi0_rad = phi * kDegToRad;
        const FlightResult a = Simulate(s, Tight(IntegratorKind::kRungeKutta));
        const FlightResult b = Simulate(s, Tight(IntegratorKind::kCvode));
        ASSERT_TRUE(a.landed && b.landed) << a.status << " / " << b.status;
        EXPECT_NEAR(a.range_m, b.range_m, 1e-6)
            << preset << " " << FormulationName(f) << " " << phi;
        EXPECT_NEAR(a.flight_time_s, b.flight_time_s, 1e-6);
      }
    }
  }
}

TEST(Integrators, ConvergesAsToleranceTightens) {
  FlightSpec s = Preset("ruellia-notebook");
  s.launch.phi0_rad = 200 * kDegToRad;
  const double ref = Simulate(s, Tight(IntegratorKind::kRungeKutta)).range_m;
  double prev = 1e9;
  for (double rtol : {1e-4, 1e-6, 1e-8}) {
    IntegratorOptions o;
    o.rtol = rtol;
    o.atol = rtol * 1e-2;
    const double err = std::abs(Simulate(s, o).range_m - ref);
    EXPECT_LT(err, prev) << rtol;
    EXPECT_LT(err, 1e3 * rtol) << rtol;  // error follows the requested tolerance
    prev = err;
  }
  EXPECT_LT(prev, 1e-5);
}

TEST(Integrators, VerticalLaunchVectorFormIndependentOfPhiLabel) {
  double t0 = -1, r0 = -1;
  for (double phi : {0.0, 90.0, 180.0, 270.0}) {
    FlightSpec s = Preset("coaster");
    s.launch.beta_rad = 90 * kDegToRad;
    s.launch.phi0_rad = phi * kDegToRad;
    const FlightResult r = Simulate(s, Tight(IntegratorKind::kRungeKutta));
    ASSERT_TRUE(r.landed) << r.status;
    if (t0 < 0) {
      t0 = r.flight_time_s;
      r0 = r.range_m;
    }
    EXPECT_NEAR(r.flight_time_s, t0, 1e-8);
    EXPECT_NEAR(r.range_m, r0, 1e-7);
  }
  // MODEL.md §14.5: coaster straight up, vector form: 2.1084 s / 0.0316 m.
  EXPECT_NEAR(t0, 2.1084, 1e-4);
  EXPECT_NEAR(r0, 0.0316, 1e-4);
  FlightSpec s = Preset("ruellia-notebook");  // seed: 1.9023 s / 0.2078 m
  s.launch.beta_rad = 90 * kDegToRad;
  const FlightResult r = Simulate(s, Tight(IntegratorKind::kRungeKutta));
  EXPECT_NEAR(r.flight_time_s, 1.9023, 1e-4);
  EXPECT_NEAR(r.range_m, 0.2078, 1e-4);
}

TEST(Integrators, ThesisFormsReportTheirFrameBreakingAtVerticalLaunch) {
  FlightSpec s = Preset("coaster");
  s.formulation = Formulation::kThesis;
  s.launch.beta_rad = 90 * kDegToRad;
  const FlightResult r = Simulate(s, IntegratorOptions{});
  EXPECT_FALSE(r.landed);
  EXPECT_NE(r.status.find("vertical velocity"), std::string::npos) << r.status;
  EXPECT_THROW(Simulate(s, IntegratorOptions{}, nullptr, true), IntegrationError);
}

TEST(Integrators, SpinAxisAlongVelocityIsWellDefinedInVectorForm) {
  // MODEL.md §14.5: n ∥ v at launch: every phi0 gives the same flight. Its figures are for the
  // coaster with e = 0.8 (0.6169 s / 0.906 m) and the ruellia-notebook seed (0.6185 s / 0.795 m).
  struct Case {
    const char* preset;
    double e, t, range;
  } cases[] = {{"coaster", 0.8, 0.6169, 0.906}, {"ruellia-notebook", 0.5, 0.6185, 0.795}};
  for (const Case& c : cases) {
    for (double phi : {0.0, 90.0, 180.0, 270.0}) {
      FlightSpec s = Preset(c.preset);
      s.model.coef.e = c.e;
      s.launch.alpha0_rad = 90 * kDegToRad;
      s.launch.phi0_rad = phi * kDegToRad;
      const FlightResult r = Simulate(s, Tight(IntegratorKind::kRungeKutta));
      ASSERT_TRUE(r.landed) << r.status;
      EXPECT_NEAR(r.flight_time_s, c.t, 1e-4) << c.preset << " " << phi;
      EXPECT_NEAR(r.range_m, c.range, 1e-3) << c.preset << " " << phi;
    }
  }
}

TEST(Integrators, NoLandingAndStepBudgetAreReported) {
  FlightSpec s = Preset("ruellia");
  for (IntegratorKind kind : {IntegratorKind::kRungeKutta, IntegratorKind::kCvode}) {
    IntegratorOptions o;
    o.kind = kind;
    o.t_max_s = 0.2;
    FlightResult r = Simulate(s, o);
    EXPECT_FALSE(r.landed);
    EXPECT_NE(r.status.find("no landing"), std::string::npos) << r.status;
    EXPECT_NEAR(r.flight_time_s, 0.2, 1e-12);
    o.t_max_s = 10;
    o.max_steps = 10;
    r = Simulate(s, o);
    EXPECT_FALSE(r.landed);
    EXPECT_NE(r.status.find("step budget"), std::string::npos) << r.status;
  }
}

TEST(Integrators, TrajectorySamplesAreOnTheFlight) {
  FlightSpec s = Preset("ruellia");
  SampleRequest req;
  req.dt_s = 0.01;
  const FlightResult r = Simulate(s, IntegratorOptions{}, &req);
  ASSERT_TRUE(r.landed);
  ASSERT_GT(r.trajectory.size(), 100u);
  EXPECT_EQ(r.trajectory.front().t_s, 0.0);
  EXPECT_NEAR(r.trajectory.back().t_s, r.flight_time_s, 1e-12);
  EXPECT_NEAR(r.trajectory.back().r.y(), 0.0, 1e-9);
  for (const Sample& smp : r.trajectory) {
    EXPECT_NEAR(smp.n.norm(), 1.0, 1e-9);
    EXPECT_NEAR(smp.gravity.y(), -s.model.disc.mass_kg * 9.81, 1e-15);
    EXPECT_NEAR(smp.drag.normalized().dot(smp.v.normalized()), -1.0, 1e-9);
  }
}

TEST(Integrators, AzimuthRotatesTheFlight) {
  FlightSpec s = Preset("ruellia");
  s.launch.phi0_rad = 220 * kDegToRad;
  const FlightResult a = Simulate(s, IntegratorOptions{});
  s.launch.azimuth_rad = 90 * kDegToRad;
  SampleRequest req;
  req.times_s = {0.5};
  const FlightResult b = Simulate(s, IntegratorOptions{}, &req);
  EXPECT_NEAR(a.range_m, b.range_m, 1e-9);
  EXPECT_NEAR(a.downrange_m, b.downrange_m, 1e-9);
  // Rotated by +90° about y, +x maps to -z.
  EXPECT_LT(b.trajectory[0].r.z(), -1.0);
}

}  // namespace
}  // namespace disc
