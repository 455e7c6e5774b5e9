// The ballistic route (thesis §3.1) and its robust polynomial fits.
#include "fitting/ballistic.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "fitting/synthetic.h"

namespace disc {
namespace {

TEST(Ballistic, RecoversCoefficientsOfANoiseFreeFlightAtZeroAngleOfAttack) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  spec.launch.beta_rad = 42 * kDegToRad;
  spec.launch.alpha0_rad = 0;
  SyntheticTrackOptions so;
  so.noise_m = 0;
  const Track t = MakeSyntheticTrack(spec, so, "clean");
  const BallisticEstimate b =
      EstimateBallistic(t.t_s, t.r_m, false, spec.model.disc, spec.model.air, 1.0);
  ASSERT_TRUE(b.valid) << b.note;
  // At alpha 0 the vector model's drag is exactly ½ rho C_D (2 d R) V^2 and Magnus
  // ½ C_M rho (2 d R) V^2: the route is exact up to the local polynomial error.
  EXPECT_NEAR(b.c_d, 0.301, 0.003);
  EXPECT_NEAR(b.c_m, 0.035, 0.002);
  const double k_d = 1.225 * 0.301 * 2 * 0.00125 * 0.00046 / (2 * 1.7e-6);  // rho C_D A / 2m
  EXPECT_NEAR(b.k_d_per_m, k_d, 0.01 * k_d);
  EXPECT_NEAR(b.v0.norm(), 12.0, 1e-3);
  EXPECT_NEAR(b.r0.norm(), 0.0, 5e-6);  // cubic over 50 ms: higher-order terms leave ~1 µm
  // The opposite spin sense counts the same Magnus force negative.
  const BallisticEstimate top =
      EstimateBallistic(t.t_s, t.r_m, false, spec.model.disc, spec.model.air, -1.0);
  EXPECT_NEAR(top.c_m, -b.c_m, 1e-12);
}

TEST(Ballistic, NoiseEstimateMatchesTheJitter) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  SyntheticTrackOptions so;
  so.noise_m = 3e-4;
  so.seed = 3;
  const Track t = MakeSyntheticTrack(spec, so, "noisy");
  const BallisticEstimate b =
      EstimateBallistic(t.t_s, t.r_m, false, spec.model.disc, spec.model.air, 1.0);
  ASSERT_TRUE(b.valid);
  EXPECT_NEAR(b.noise_m, 3e-4, 0.6e-4);
}

TEST(Ballistic, TooShortTrackIsInvalidNotAnError) {
  const BallisticEstimate b = EstimateBallistic({0, 1e-3, 2e-3}, {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}},
                                                false, DiscParams{}, AirParams{}, 1.0);
  EXPECT_FALSE(b.valid);
  EXPECT_FALSE(b.note.empty());
}

}  // namespace
}  // namespace disc
