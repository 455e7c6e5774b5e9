// The ballistic estimator (ballistic/, thesis §3.1) on tracks of the disc flight model: at angle
// of attack 0 the vector model's drag and Magnus force are those of the point mass, so the
// estimator recovers C_D and C_M through CoefficientFromBallistic.
#include "ballistic/ballistic.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "fitting/synthetic.h"

namespace disc {
namespace {

double Coefficient(double k, const FlightSpec& spec) {
  return CoefficientFromBallistic(k, spec.model.disc.mass_kg,
                                  EdgeOnArea(spec.model.disc.radius_m, spec.model.disc.thickness_m),
                                  spec.model.air.rho_kg_m3);
}

TEST(Ballistic, RecoversCoefficientsOfANoiseFreeModelFlightAtZeroAngleOfAttack) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  spec.launch.beta_rad = 42 * kDegToRad;
  spec.launch.alpha0_rad = 0;
  SyntheticTrackOptions so;
  so.noise_m = 0;
  const Track t = MakeSyntheticTrack(spec, so, "clean");
  BallisticOptions bo;
  bo.g_m_s2 = spec.model.air.g_m_s2;
  const BallisticEstimate b = EstimateBallistic(t.t_s, t.r_m, false, bo);
  ASSERT_TRUE(b.valid) << b.note;
  // At alpha 0 the vector model's drag is exactly ½ rho C_D (2 d R) V^2 and Magnus
  // ½ C_M rho (2 d R) V^2: the whole-track fit is exact up to the model's integration error.
  // Measured: C_D 0.301000, C_M 0.035000 to 6 digits.
  EXPECT_NEAR(Coefficient(b.k_d_per_m, spec), 0.301, 1e-4);
  EXPECT_NEAR(Coefficient(b.k_m_per_m, spec), 0.035, 1e-4);
  const double k_d = 1.225 * 0.301 * 2 * 0.00125 * 0.00046 / (2 * 1.7e-6);  // rho C_D A / 2m
  EXPECT_NEAR(b.k_d_per_m, k_d, 1e-3 * k_d);
  EXPECT_NEAR(b.v0.norm(), 12.0, 1e-5);
  EXPECT_NEAR(b.launch_angle_deg, 42.0, 1e-4);
  EXPECT_LT(b.r0.norm(), 1e-7);
  EXPECT_TRUE(b.model_follows);
  // The opposite spin sense counts the same Magnus force negative.
  bo.spin_axis_sign = -1;
  const BallisticEstimate top = EstimateBallistic(t.t_s, t.r_m, false, bo);
  EXPECT_NEAR(top.k_m_per_m, -b.k_m_per_m, 1e-9);
}

TEST(Ballistic, ModelFlightWithNoiseIsWithinItsStandardErrors) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  spec.launch.alpha0_rad = 0;
  SyntheticTrackOptions so;
  so.noise_m = 3e-4;
  so.seed = 3;
  const Track t = MakeSyntheticTrack(spec, so, "noisy");
  const BallisticEstimate b = EstimateBallistic(t.t_s, t.r_m, false);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_NEAR(b.noise_m, 3e-4, 0.6e-4);
  EXPECT_NEAR(b.rms_residual_m, 3e-4, 0.4e-4);
  EXPECT_TRUE(b.model_follows);
  const double k_d = 1.225 * 0.301 * 2 * 0.00125 * 0.00046 / (2 * 1.7e-6);
  EXPECT_NEAR(b.k_d_per_m, k_d, 3 * b.k_d_stderr_per_m);
  EXPECT_GT(b.k_d_stderr_per_m, 0);
}

TEST(Ballistic, ModelFlightIn3DRecoversTheLiftAxis) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  spec.launch.alpha0_rad = 0;
  SyntheticTrackOptions so;
  so.noise_m = 0;
  so.has_z = true;
  const Track t = MakeSyntheticTrack(spec, so, "clean3d");
  const BallisticEstimate b = EstimateBallistic(t.t_s, t.r_m, true);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_NEAR(Coefficient(b.k_d_per_m, spec), 0.301, 1e-3);
  EXPECT_NEAR(Coefficient(b.k_m_per_m, spec), 0.035, 1e-3);
}

TEST(Ballistic, TooShortTrackIsInvalidNotAnError) {
  const BallisticEstimate b =
      EstimateBallistic({0, 1e-3, 2e-3}, {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}}, false);
  EXPECT_FALSE(b.valid);
  EXPECT_FALSE(b.note.empty());
}

}  // namespace
}  // namespace disc
