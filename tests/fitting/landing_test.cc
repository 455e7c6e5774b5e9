// Where a fitted seed lands (issue 9, part 5): the landing flight against a direct simulation,
// the range interval against the truth, and the delta method against Monte Carlo.
#include "fitting/landing.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

#include "../common/test_util.h"
#include "fitting/fit.h"
#include "fitting/synthetic.h"
#include "model/simulate.h"

namespace disc {
namespace {

FlightSpec Truth(double speed, double beta_deg) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = speed;
  spec.launch.beta_rad = beta_deg * kDegToRad;
  spec.launch.alpha0_rad = 0;
  spec.launch.height_m = 1.0;  // MakeSyntheticTrack: positions relative to this launch point
  return spec;
}

FitOptions OptionsFor(const FlightSpec& spec) {
  FitOptions fo;
  fo.disc = spec.model.disc;
  fo.air = spec.model.air;
  fo.start = spec.model.coef;
  return fo;
}

// The landing flight of exactly known parameters reproduces disc::Simulate (its own root finding
// at y = 0), for the vector and the thesis formulation.
TEST(Landing, MatchesDirectSimulation) {
  for (Formulation form : {Formulation::kVector, Formulation::kThesis}) {
    FlightSpec spec = Truth(12, 42);
    spec.formulation = form;
    spec.launch.alpha0_rad = 5 * kDegToRad;
    spec.launch.phi0_rad = 260 * kDegToRad;
    spec.launch.height_m = 1.3;
    IntegratorOptions io;
    io.rtol = 1e-10;
    io.atol = 1e-12;
    const FlightResult sim = Simulate(spec, io);
    ASSERT_TRUE(sim.landed);
    FitOptions fo = OptionsFor(spec);
    fo.formulation = form;
    fo.rtol = 1e-10;
    fo.atol = 1e-12;
    LaunchVector p;
    const double b = spec.launch.beta_rad;
    p << spec.model.coef.c_d, spec.model.coef.c_m, spec.model.coef.e, 0, 1.3, 0, 12 * std::cos(b),
        12 * std::sin(b), 0, spec.launch.alpha0_rad, spec.launch.phi0_rad, spec.model.disc.spin_hz;
    // The ground: the plane y = 0 of the simulation, 1.3 m below the launch point.
    const LandingEstimate l = PredictLanding(fo, p, 0.0, nullptr);
    ASSERT_TRUE(l.landed) << l.note;
    EXPECT_NEAR(l.range_m, sim.range_m, 1e-6) << FormulationName(form);
    EXPECT_NEAR(l.flight_time_s, sim.flight_time_s, 1e-7);
    EXPECT_NEAR(l.point_m.x(), sim.downrange_m, 1e-6);
    EXPECT_NEAR(l.point_m.z(), sim.lateral_m, 1e-6);
    // The gradient against central differences. The differences carry the adaptive-step noise
    // of two separately integrated flights (~1e-8 m over a 6 m flight at rtol 1e-10, i.e. ~1e-4
    // in the quotient at h = 1e-4), hence 2e-3 relative. The landing-time term (implicit
    // function theorem) is part of what is checked.
    for (int k : {0, 1, 4, 6, 7, 9, 10, 11}) {
      const double h = 1e-4 * std::max(1.0, std::abs(p[k]));
      LaunchVector a = p, c = p;
      a[k] += h;
      c[k] -= h;
      const double fd = (PredictLanding(fo, a, 0.0, nullptr).range_m -
                         PredictLanding(fo, c, 0.0, nullptr).range_m) /
                        (2 * h);
      EXPECT_NEAR(l.range_gradient[k], fd, 2e-3 * std::max(1.0, std::abs(fd)))
          << FormulationName(form) << " parameter " << kLaunchParameterNames[k];
    }
  }
}

TEST(Landing, NoGroundCrossingOrLaunchBelowGround) {
  const FlightSpec spec = Truth(12, 42);
  const FitOptions fo = OptionsFor(spec);
  LaunchVector p;
  p << 0.301, 0.035, 0.5, 0, 0, 0, 9, 8, 0, 0, 270 * kDegToRad, 1040;
  const LandingEstimate below = PredictLanding(fo, p, 0.5, nullptr);
  EXPECT_FALSE(below.landed);
  EXPECT_NE(below.note.find("below the ground"), std::string::npos);
  const LandingEstimate never = PredictLanding(fo, p, -1000.0, nullptr, 0.5);
  EXPECT_FALSE(never.landed);
  EXPECT_NE(never.note.find("no landing"), std::string::npos);
}

// Synthetic tracks (60 ms filmed of a flight from 1 m): the true range, simulated directly from
// the truth, lies inside the reported 95 % interval of each seed's range, and the interval is
// informative (not wider than 20 % of the range).
TEST(Landing, TrueRangeInsideTheIntervalOfSyntheticTracks) {
  const std::pair<double, double> launches[] = {{12, 42}, {10, 30}, {13, 50}, {11, 38}};
  int seed = 1;
  for (const auto& [speed, beta] : launches) {
    const FlightSpec spec = Truth(speed, beta);
    SyntheticTrackOptions so;
    so.seed = seed++;
    const Track t = MakeSyntheticTrack(spec, so, "seed");
    const FitOptions fo = OptionsFor(spec);
    const FitResult r = FitTracks({t}, fo);
    ASSERT_TRUE(r.converged);
    const TrackFit& tf = r.tracks[0];
    ASSERT_EQ(tf.launch_covariance.rows(), kNumLaunchParameters);
    const LandingEstimate l =
        PredictLanding(fo, LaunchVectorOf({r.c_d.value, r.c_m.value, r.e.value}, tf),
                       t.r_m.front().y() - 1.0, &tf.launch_covariance);
    ASSERT_TRUE(l.landed) << l.note;
    const FlightResult truth = Simulate(spec, IntegratorOptions{});
    ASSERT_TRUE(truth.landed);
    EXPECT_TRUE(testing::WithinStderr(l.range_m, truth.range_m, l.range_stderr_m,
                                      0.1 * truth.range_m, 1.96))
        << "launch " << speed << " m/s at " << beta << " deg";
  }
}

// The delta-method standard error of the range agrees with Monte Carlo: parameters drawn from
// the fit's covariance, each flown to the ground.
TEST(Landing, DeltaMethodAgreesWithMonteCarlo) {
  const FlightSpec spec = Truth(12, 42);
  SyntheticTrackOptions so;
  so.seed = 7;
  const Track t = MakeSyntheticTrack(spec, so, "seed");
  const FitOptions fo = OptionsFor(spec);
  const FitResult r = FitTracks({t}, fo);
  ASSERT_TRUE(r.converged);
  const TrackFit& tf = r.tracks[0];
  const LaunchVector p = LaunchVectorOf({r.c_d.value, r.c_m.value, r.e.value}, tf);
  const double ground = t.r_m.front().y() - 1.0;
  const LandingEstimate l = PredictLanding(fo, p, ground, &tf.launch_covariance);
  ASSERT_TRUE(l.landed);
  ASSERT_GT(l.range_stderr_m, 0);
  // Draw p + V sqrt(lambda) z, z ~ N(0, I).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(tf.launch_covariance);
  const Eigen::MatrixXd root =
      eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n01;
  std::vector<double> ranges;
  const int kDraws = 400;
  for (int k = 0; k < kDraws; ++k) {
    Eigen::VectorXd z(kNumLaunchParameters);
    for (int i = 0; i < z.size(); ++i) z[i] = n01(rng);
    const LaunchVector q = p + root * z;
    const LandingEstimate d = PredictLanding(fo, q, ground, nullptr);
    ASSERT_TRUE(d.landed) << d.note;
    ranges.push_back(d.range_m);
  }
  double mean = 0;
  for (double x : ranges) mean += x / kDraws;
  double var = 0;
  for (double x : ranges) var += (x - mean) * (x - mean) / (kDraws - 1);
  const double mc_sd = std::sqrt(var);
  // 400 draws: the SD itself scatters by ~1/sqrt(2 * 400) = 3.5 %; allow 15 %.
  EXPECT_NEAR(l.range_stderr_m / mc_sd, 1.0, 0.15)
      << "delta " << l.range_stderr_m << " m, Monte Carlo " << mc_sd << " m";
  std::sort(ranges.begin(), ranges.end());
  const double lo = ranges[static_cast<int>(0.025 * kDraws)];
  const double hi = ranges[static_cast<int>(0.975 * kDraws)];
  EXPECT_NEAR((l.range_ci95_high_m - l.range_ci95_low_m) / (hi - lo), 1.0, 0.15);
  EXPECT_NEAR(mean, l.range_m, 0.2 * l.range_stderr_m);
}

}  // namespace
}  // namespace disc
