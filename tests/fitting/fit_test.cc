// Recovery of known coefficients from simulated tracks, interval coverage, joint fits, robust
// loss, identifiability and the real measured seed track.
#include "fitting/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "../common/test_util.h"
#include "core/error.h"
#include "fitting/synthetic.h"
#include "model/params.h"

namespace disc {
namespace {

constexpr double kTrueCd = 0.301, kTrueCm = 0.035, kTrueE = 0.5;  // preset ruellia
// Every truth-within-3-stderr check also bounds the standard error (tests/common/test_util.h),
// so an estimate cannot pass by an inflated interval: 1.5 times the largest standard error
// measured in these tests (C_D 0.0096, C_M 0.0096, e 0.043: the 1 mm noise and outlier cases).
constexpr double kMaxSeCd = 0.015, kMaxSeCm = 0.015, kMaxSeE = 0.065;

FlightSpec SeedSpec(double speed, double beta_deg, double alpha0_deg = 0.0,
                    double phi0_deg = 270.0) {
  FlightSpec s = Preset("ruellia");
  s.launch.speed_m_s = speed;
  s.launch.beta_rad = beta_deg * kDegToRad;
  s.launch.alpha0_rad = alpha0_deg * kDegToRad;
  s.launch.phi0_rad = phi0_deg * kDegToRad;
  return s;
}

// Fit options with the preset's morphology, but start values away from the truth so that a
// test cannot pass by never moving.
FitOptions SeedOptions() {
  FitOptions o;
  const FlightSpec p = Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  o.start = {0.6, 0.01, 0.8};
  return o;
}

Track Synthetic(const FlightSpec& spec, std::uint64_t seed, bool has_z = false,
                double noise_m = 3e-4, double duration_s = 0.06) {
  SyntheticTrackOptions so;
  so.seed = seed;
  so.has_z = has_z;
  so.noise_m = noise_m;
  so.duration_s = duration_s;
  return MakeSyntheticTrack(spec, so, "synthetic-" + std::to_string(seed));
}

TEST(Fit, RecoversPlanarSeedWithinThreeSigma) {
  const Track t = Synthetic(SeedSpec(12.0, 42.0), 7);
  const FitResult r = FitTracks({t}, SeedOptions());
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_TRUE(r.c_d.identifiable);
  EXPECT_TRUE(r.c_m.identifiable);
  EXPECT_TRUE(testing::WithinStderr(r.c_d.value, kTrueCd, r.c_d.std_error, kMaxSeCd));
  EXPECT_TRUE(testing::WithinStderr(r.c_m.value, kTrueCm, r.c_m.std_error, kMaxSeCm));
  // Precision expected for 121 points at 0.3 mm over 60 ms: about 1 % on C_D.
  EXPECT_LT(r.c_d.std_error, 0.01);
  EXPECT_GT(r.c_d.std_error, 0.001);
  // The residuals are the noise: per-coordinate scale 0.3 mm.
  EXPECT_NEAR(r.residual_sigma_m, 3e-4, 0.4e-4);
  EXPECT_EQ(r.tracks.size(), 1u);
  EXPECT_EQ(r.tracks[0].dims, 2);
  EXPECT_NEAR(r.tracks[0].v0.norm(), 12.0, 0.05);
  // The ballistic route is reported beside the fit and lands in the right region.
  EXPECT_TRUE(r.ballistic.valid);
  const FitOptions o = SeedOptions();
  EXPECT_NEAR(
      CoefficientFromBallistic(r.ballistic.k_d_per_m, o.disc.mass_kg,
                               EdgeOnArea(o.disc.radius_m, o.disc.thickness_m), o.air.rho_kg_m3),
      kTrueCd, 0.1);
}

TEST(Fit, EIsNotIdentifiableAtZeroAngleOfAttack) {
  const Track t = Synthetic(SeedSpec(12.0, 42.0), 8);
  const FitResult r = FitTracks({t}, SeedOptions());
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(r.e.fitted);
  EXPECT_FALSE(r.e.identifiable);
  EXPECT_LT(r.e.std_error, 0);
  EXPECT_NE(r.e.note.find("angle of attack"), std::string::npos) << r.e.note;
  EXPECT_EQ(r.e.value, 0.8);  // held at the start value, not reported as a fitted number
  EXPECT_EQ(r.cov_names, (std::vector<std::string>{"C_D", "C_M"}));
}

TEST(Fit, CmNotIdentifiableOnAShortTrack) {
  // 8 ms of flight: the Magnus displacement is ~0.07 mm against 0.3 mm noise.
  const Track t = Synthetic(SeedSpec(12.0, 42.0), 9, false, 3e-4, 0.008);
  FitOptions o = SeedOptions();
  o.fit_e = false;
  const FitResult r = FitTracks({t}, o);
  ASSERT_TRUE(r.converged);
  std::printf("short track: C_M note: %s\n", r.c_m.note.c_str());
  EXPECT_FALSE(r.c_m.identifiable);
  EXPECT_NE(r.c_m.note.find("relative standard error"), std::string::npos) << r.c_m.note;
  EXPECT_EQ(r.c_m.value, 0.01);
}

// How often the reported 95 % intervals of C_D and C_M contain the truth over n noisy replicas
// (e fixed). 2-D: backspin launches in the camera plane; 3-D: tilted launches with the
// orientation fitted (two more nonlinear parameters per track).
struct Coverage {
  int cd = 0, cm = 0, converged = 0;
};
Coverage CoverageOverReplicas(int n, bool three_d) {
  Coverage c;
  for (int i = 0; i < n; ++i) {
    const FlightSpec spec =
        three_d ? SeedSpec(10.0 + (i % 5), 30.0 + 3 * (i % 7), 1.0 + (i % 4), 255.0 + 2 * (i % 6))
                : SeedSpec(10.0 + (i % 5), 30.0 + 3 * (i % 7));
    const Track t = three_d ? Synthetic(spec, 5000 + i, true) : Synthetic(spec, 1000 + i);
    FitOptions o = SeedOptions();
    o.fit_e = false;
    const FitResult r = FitTracks({t}, o);
    c.converged += r.converged;
    c.cd += r.c_d.ci95_low <= kTrueCd && kTrueCd <= r.c_d.ci95_high;
    c.cm += r.c_m.ci95_low <= kTrueCm && kTrueCm <= r.c_m.ci95_high;
  }
  std::printf("%s coverage of 95%% intervals over %d replicas: C_D %.3f, C_M %.3f\n",
              three_d ? "3-D" : "2-D", n, c.cd / double(n), c.cm / double(n));
  return c;
}

// The intervals must mean what they say: over a batch of noisy replicas the truth lies inside
// the reported 95 % interval in about 95 % of them.
TEST(Fit, NinetyFivePercentIntervalsCoverTheTruth) {
  const int n = 200;
  const Coverage c = CoverageOverReplicas(n, false);
  EXPECT_EQ(c.converged, n);
  // Binomial(200, 0.95): standard deviation 1.5 %; [0.90, 0.99] is about ±3.3 sd.
  EXPECT_GE(c.cd, 180);
  EXPECT_LE(c.cd, 198);
  EXPECT_GE(c.cm, 180);
  EXPECT_LE(c.cm, 198);
}

// The same for 3-D tracks with the orientation fitted.
TEST(Fit, NinetyFivePercentIntervalsCoverTheTruthIn3D) {
  const int n = 100;
  const Coverage c = CoverageOverReplicas(n, true);
  EXPECT_EQ(c.converged, n);
  // Binomial(100, 0.95): standard deviation 2.2 %; [0.88, 1.00) is about -3.2 sd to +2.3 sd.
  EXPECT_GE(c.cd, 88);
  EXPECT_LE(c.cd, 99);
  EXPECT_GE(c.cm, 88);
  EXPECT_LE(c.cm, 99);
}

TEST(Fit, SpinRateFittedFromPrecession) {
  // The spin enters only through the precession rate (~ 1/spin). Over 60 ms it is not
  // determined (about ±5000 Hz at 10° angle of attack); over 0.3 s of flight at 10° it is.
  FlightSpec spec = SeedSpec(12.0, 42.0, 10.0, 260.0);
  spec.model.disc.spin_hz = 800;
  SyntheticTrackOptions so;
  so.seed = 71;
  so.has_z = true;
  so.duration_s = 0.3;
  so.fps = 500;
  Track t = MakeSyntheticTrack(spec, so, "spin800");
  t.spin_hz = 0;  // unknown: start from the preset's 1040 Hz
  FitOptions o = SeedOptions();
  o.fit_e = false;
  o.fit_spin = true;
  const FitResult r = FitTracks({t}, o);
  ASSERT_TRUE(r.converged);
  const TrackFit& tf = r.tracks[0];
  ASSERT_GT(tf.spin_stderr_hz, 0);
  std::printf("spin fitted: %.1f +- %.1f Hz (truth 800)\n", tf.spin_hz, tf.spin_stderr_hz);
  EXPECT_NEAR(tf.spin_hz, 800.0, 3 * tf.spin_stderr_hz);
  EXPECT_LT(tf.spin_stderr_hz, 250.0);  // measured 131 Hz
  EXPECT_EQ(tf.spin_source, "fitted");
}

// A sidespin-like launch (phi0 = 200°) far from the backspin default start, over a whole
// second of flight. With the windowed ballistic start the default start ended in a local minimum
// (alpha0 39°, C_M -0.10, residuals 14x the noise) and only the multi-start found the truth; from
// the whole-track ballistic start (ballistic/ballistic.h: r0, v0 and the Magnus azimuth) the fit
// reaches the truth even from alpha0 starts of -40°, 39° and 60° (measured), so no multi-start is
// needed.
TEST(Fit, FarOrientationReachesTheTruthFromTheDefaultStart) {
  FlightSpec spec = SeedSpec(10.0, 40.0, 0.1, 200.0);
  SyntheticTrackOptions so;
  so.seed = 5;
  so.has_z = true;
  so.duration_s = 1.0;  // a whole flight, as discsim fly --trajectory writes it, plus noise
  so.fps = 500;
  so.noise_m = 1e-3;
  const Track t = MakeSyntheticTrack(spec, so, "sidespin");
  for (double alpha0_deg : {0.0, 39.0}) {
    FitOptions fo = SeedOptions();
    fo.alpha0_rad = alpha0_deg * kDegToRad;
    const FitResult r = FitTracks({t}, fo);
    ASSERT_TRUE(r.converged);
    std::printf("alpha0 start %g deg: start note '%s'\n", alpha0_deg,
                r.tracks[0].start_note.c_str());
    EXPECT_TRUE(testing::WithinStderr(r.c_d.value, kTrueCd, r.c_d.std_error, kMaxSeCd));
    EXPECT_TRUE(testing::WithinStderr(r.c_m.value, kTrueCm, r.c_m.std_error, kMaxSeCm));
    EXPECT_NEAR(r.residual_sigma_m, 1e-3, 0.15e-3);
    // A whole second at up to 40° angle of attack determines e as well.
    ASSERT_TRUE(r.e.identifiable) << r.e.note;
    EXPECT_TRUE(testing::WithinStderr(r.e.value, kTrueE, r.e.std_error, kMaxSeE));
    EXPECT_NEAR(std::remainder(r.tracks[0].phi0_rad / kDegToRad - 200.0, 360.0), 0.0, 5.0);
  }
}

TEST(Fit, ThreeDTrackFitsOrientation) {
  const Track t = Synthetic(SeedSpec(12.0, 42.0, 3.0, 260.0), 11, true);
  const FitResult r = FitTracks({t}, SeedOptions());
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.tracks[0].dims, 3);
  EXPECT_TRUE(r.tracks[0].orientation_fitted);
  EXPECT_TRUE(testing::WithinStderr(r.c_d.value, kTrueCd, r.c_d.std_error, kMaxSeCd));
  EXPECT_TRUE(testing::WithinStderr(r.c_m.value, kTrueCm, r.c_m.std_error, kMaxSeCm));
  EXPECT_NEAR(r.tracks[0].alpha0_rad / kDegToRad, 3.0, 0.5);
  EXPECT_NEAR(r.tracks[0].phi0_rad / kDegToRad, 260.0, 5.0);
  EXPECT_NEAR(r.residual_sigma_m, 3e-4, 0.4e-4);
}

std::vector<Track> TenTracks(std::uint64_t seed0, bool has_z) {
  std::vector<Track> tracks;
  for (int i = 0; i < 10; ++i) {
    const FlightSpec spec = SeedSpec(9.0 + 0.6 * i, 25.0 + 4.0 * i, has_z ? 2.0 + 1.5 * i : 0.0,
                                     has_z ? 250.0 + 3.0 * i : 270.0);
    tracks.push_back(Synthetic(spec, seed0 + i, has_z));
  }
  return tracks;
}

TEST(Fit, JointFitOfTenTracksWithDifferentLaunches) {
  const std::vector<Track> tracks = TenTracks(500, true);
  const FitResult joint = FitTracks(tracks, SeedOptions());
  ASSERT_TRUE(joint.converged) << joint.termination;
  ASSERT_EQ(joint.tracks.size(), 10u);
  EXPECT_TRUE(testing::WithinStderr(joint.c_d.value, kTrueCd, joint.c_d.std_error, kMaxSeCd))
      << joint.c_d.value << " +- " << joint.c_d.std_error;
  EXPECT_TRUE(testing::WithinStderr(joint.c_m.value, kTrueCm, joint.c_m.std_error, kMaxSeCm))
      << joint.c_m.value << " +- " << joint.c_m.std_error << " e " << joint.e.value << " "
      << joint.e.note;
  for (const TrackFit& t : joint.tracks) {
    EXPECT_TRUE(t.model_follows) << t.name << ": " << t.misfit_note << " | " << t.start_note
                                 << " | " << t.spin_sense_note;
  }
  // Ten tracks of up to 15° angle of attack determine e too.
  EXPECT_TRUE(joint.e.identifiable) << joint.e.note;
  if (joint.e.identifiable) {
    EXPECT_TRUE(testing::WithinStderr(joint.e.value, kTrueE, joint.e.std_error, kMaxSeE));
  }
  // The joint estimate is sharper than a single track's (about 1/sqrt(10)).
  const FitResult single = FitTracks({tracks[0]}, SeedOptions());
  EXPECT_LT(joint.c_d.std_error, 0.6 * single.c_d.std_error);
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    EXPECT_NEAR(joint.tracks[i].v0.norm(), 9.0 + 0.6 * i, 0.05);
    EXPECT_LT(joint.tracks[i].rms_residual_m, 6e-4);  // 3-D noise norm: sqrt(3) * 0.3 mm
  }
  std::printf("joint 10 tracks: C_D %.4f +- %.4f, C_M %.4f +- %.4f, e %.3f +- %.3f, %.3f s\n",
              joint.c_d.value, joint.c_d.std_error, joint.c_m.value, joint.c_m.std_error,
              joint.e.value, joint.e.std_error, joint.solve_time_s);
}

TEST(Fit, RobustLossResistsOutliers) {
  SyntheticTrackOptions so;
  so.seed = 77;
  so.outlier_fraction = 0.08;
  so.outlier_m = 0.02;
  const Track t = MakeSyntheticTrack(SeedSpec(12.0, 42.0), so, "outliers");
  FitOptions o = SeedOptions();
  o.fit_e = false;
  o.loss = LossKind::kNone;  // plain least squares (the default is the automatic robust loss)
  const FitResult plain = FitTracks({t}, o);
  o.loss = LossKind::kAuto;
  const FitResult automatic = FitTracks({t}, o);
  ASSERT_TRUE(automatic.converged);
  // The automatic loss resists them too, and names the points it down-weighted.
  EXPECT_TRUE(
      testing::WithinStderr(automatic.c_d.value, kTrueCd, automatic.c_d.std_error, kMaxSeCd))
      << automatic.c_d.value << " +- " << automatic.c_d.std_error;
  EXPECT_GE(automatic.tracks[0].n_downweighted, 5u);
  o.loss = LossKind::kHuber;
  o.loss_scale_m = 1e-3;
  const FitResult huber = FitTracks({t}, o);
  o.loss = LossKind::kCauchy;
  const FitResult cauchy = FitTracks({t}, o);
  ASSERT_TRUE(huber.converged);
  ASSERT_TRUE(cauchy.converged);
  std::printf(
      "outliers: plain C_D %.4f C_M %.4f; huber %.4f +- %.4f, %.4f +- %.4f; cauchy %.4f %.4f\n",
      plain.c_d.value, plain.c_m.value, huber.c_d.value, huber.c_d.std_error, huber.c_m.value,
      huber.c_m.std_error, cauchy.c_d.value, cauchy.c_m.value);
  // Plain least squares is pulled far off; the robust fits are not.
  const double plain_err =
      std::abs(plain.c_d.value - kTrueCd) + std::abs(plain.c_m.value - kTrueCm);
  EXPECT_TRUE(testing::WithinStderr(huber.c_d.value, kTrueCd, huber.c_d.std_error, kMaxSeCd));
  EXPECT_TRUE(testing::WithinStderr(huber.c_m.value, kTrueCm, huber.c_m.std_error, kMaxSeCm));
  EXPECT_TRUE(testing::WithinStderr(cauchy.c_d.value, kTrueCd, cauchy.c_d.std_error, kMaxSeCd));
  EXPECT_TRUE(testing::WithinStderr(cauchy.c_m.value, kTrueCm, cauchy.c_m.std_error, kMaxSeCm));
  EXPECT_GT(plain_err, 5 * (huber.c_d.std_error + huber.c_m.std_error));
  EXPECT_GT(huber.tracks[0].n_downweighted, 3u);
  EXPECT_LT(huber.tracks[0].rms_inlier_residual_m, 5e-4);
}

TEST(Fit, SpinSenseTriedBothWaysPicksTopspin) {
  const Track t = Synthetic(SeedSpec(12.0, 42.0, 3.0, 95.0), 21, true);  // topspin launch
  FitOptions o = SeedOptions();
  o.spin_sense = SpinSense::kBoth;
  o.fit_e = false;
  const FitResult r = FitTracks({t}, o);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.tracks[0].spin_sense, SpinSense::kTopspin) << r.tracks[0].spin_sense_note;
  EXPECT_TRUE(testing::WithinStderr(r.c_m.value, kTrueCm, r.c_m.std_error, kMaxSeCm));
  EXPECT_NE(r.tracks[0].spin_sense_note.find("tried both"), std::string::npos);
}

TEST(Fit, NumericJacobianAgreesWithAutodiff) {
  const Track t = Synthetic(SeedSpec(11.0, 40.0), 31);
  FitOptions o = SeedOptions();
  o.fit_e = false;
  const FitResult ad = FitTracks({t}, o);
  o.numeric_jacobian = true;
  const FitResult fd = FitTracks({t}, o);
  ASSERT_TRUE(ad.converged);
  EXPECT_EQ(fd.jacobian, "central differences");
  // Same minimum to well within its standard error.
  EXPECT_NEAR(fd.c_d.value, ad.c_d.value, 0.01 * ad.c_d.std_error);
  EXPECT_NEAR(fd.c_m.value, ad.c_m.value, 0.01 * ad.c_m.std_error);
}

TEST(Fit, ThesisFormulationAlsoFits) {
  FlightSpec spec = SeedSpec(12.0, 42.0);
  spec.formulation = Formulation::kThesis;
  const Track t = Synthetic(spec, 41);
  FitOptions o = SeedOptions();
  o.formulation = Formulation::kThesis;
  o.fit_e = false;
  const FitResult r = FitTracks({t}, o);
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(testing::WithinStderr(r.c_d.value, kTrueCd, r.c_d.std_error, kMaxSeCd));
}

TEST(Fit, UnconvergedFitIsReported) {
  const Track t = Synthetic(SeedSpec(12.0, 42.0), 51);
  FitOptions o = SeedOptions();
  o.max_iterations = 1;
  // Start C_D, C_M from the far preset values (0.6, 0.01): the whole-track ballistic start is
  // exact at alpha 0, so the fit would converge in its one iteration and there would be
  // nothing to report.
  o.ballistic_start = false;
  // Plain least squares: the robust loss's reweighting rounds would each run another iteration.
  o.loss = LossKind::kNone;
  const FitResult r = FitTracks({t}, o);
  EXPECT_FALSE(r.converged);
  bool said = false;
  for (const std::string& n : r.notes) said = said || n.find("NOT CONVERGED") != std::string::npos;
  EXPECT_TRUE(said);
  // Not converged: no fitted coefficient is reported reliable.
  EXPECT_FALSE(r.c_d.reliable);
}

TEST(Fit, BadOptionsAndTracksThrow) {
  const Track t = Synthetic(SeedSpec(12.0, 42.0), 61);
  FitOptions o = SeedOptions();
  o.disc.mass_kg = -1;
  EXPECT_THROW(FitTracks({t}, o), InvalidArgument);
  o = SeedOptions();
  o.start.e = 1.5;
  EXPECT_THROW(FitTracks({t}, o), InvalidArgument);
  EXPECT_THROW(FitTracks({}, SeedOptions()), InvalidArgument);
  Track bad = t;
  bad.t_s[5] = bad.t_s[4];
  EXPECT_THROW(FitTracks({bad}, SeedOptions()), InvalidArgument);
  bad = t;
  bad.r_m[3].x() = NAN;
  EXPECT_THROW(FitTracks({bad}, SeedOptions()), InvalidArgument);
  bad = t;
  bad.t_s.resize(5);
  bad.r_m.resize(5);
  EXPECT_THROW(FitTracks({bad}, SeedOptions()), InvalidArgument);
}

// ------------------------------------------------------------------ the real measured track

const std::string kRealTrack =
    std::string(DISC_SHARED_DATA_DIR) + "/ruellia_seed_track_2000fps.csv";

Track ReadRealTrack() {
  const std::string& path = kRealTrack;
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  Track t;
  t.name = path;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::istringstream s(line);
    double tt, x, y;
    char c1, c2;
    s >> tt >> c1 >> x >> c2 >> y;
    t.t_s.push_back(tt);
    t.r_m.emplace_back(x, y, 0.0);
  }
  return t;
}

// The real seed has no recorded spin, mass or size: Ruellia morphology (Table 4.3) and 1040 Hz.
// Its first samples are noisy (the seed leaving the fruit; the t = 0 point is 23 mm off any
// smooth flight), so the fit uses the Huber loss at 0.5 mm.
TEST(FitRealTrack, ConvergesFromAutomaticStartWithResidualsAtTrackingNoise) {
  if (!std::ifstream(kRealTrack)) GTEST_SKIP() << "shared measured data not found: " << kRealTrack;
  const Track t = ReadRealTrack();
  ASSERT_EQ(t.t_s.size(), 119u);
  FitOptions o;
  const FlightSpec p = Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  o.start = p.model.coef;
  o.loss = LossKind::kHuber;
  o.loss_scale_m = 5e-4;
  const FitResult r = FitTracks({t}, o);
  ASSERT_TRUE(r.converged) << r.termination;
  const TrackFit& tf = r.tracks[0];
  std::printf(
      "real track: C_D %.4f +- %.4f, C_M %.4f +- %.4f, rms %.3g m, inlier rms %.3g m "
      "(%zu down-weighted), noise estimate %.3g m/coord, ballistic C_D %.4f C_M %.4f\n",
      r.c_d.value, r.c_d.std_error, r.c_m.value, r.c_m.std_error, tf.rms_residual_m,
      tf.rms_inlier_residual_m, tf.n_downweighted, tf.ballistic.noise_m,
      CoefficientFromBallistic(r.ballistic.k_d_per_m, o.disc.mass_kg,
                               EdgeOnArea(o.disc.radius_m, o.disc.thickness_m), o.air.rho_kg_m3),
      CoefficientFromBallistic(r.ballistic.k_m_per_m, o.disc.mass_kg,
                               EdgeOnArea(o.disc.radius_m, o.disc.thickness_m), o.air.rho_kg_m3));
  EXPECT_TRUE(r.c_d.identifiable);
  EXPECT_GT(r.c_d.value, 0.3);
  EXPECT_LT(r.c_d.value, 0.6);
  // Tracking noise from the robust local polynomial fits: 0.16 mm per coordinate, i.e. about
  // 0.23 mm for the 2-D norm. Measured inlier RMS: 0.30 mm; bound 0.4 mm (1.7 x noise).
  EXPECT_LT(tf.ballistic.noise_m, 2.5e-4);
  EXPECT_LT(tf.rms_inlier_residual_m, 4e-4);
  EXPECT_LT(tf.rms_inlier_residual_m, 2.5 * std::sqrt(2.0) * tf.ballistic.noise_m);
  EXPECT_LE(tf.n_downweighted, 6u);      // the noisy launch samples only
  EXPECT_NEAR(tf.v0.norm(), 12.0, 1.0);  // README: roughly 12 m/s at roughly 42°
  EXPECT_NEAR(std::atan2(tf.v0.y(), tf.v0.x()) / kDegToRad, 42.0, 3.0);
}

}  // namespace
}  // namespace disc
