// The stages of FitTracks (fitting/fit_stages.h), each on its own, on small synthetic problems:
// ballistic starts, spin-sense decision, the e probe, the identifiability rounds and the
// column-scaled Jacobian analysis they share.
#include "fitting/fit_stages.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "fitting/synthetic.h"
#include "model/params.h"

namespace disc {
namespace fit_internal {
namespace {

constexpr double kTrueCd = 0.301;  // preset ruellia

FlightSpec Launch(double alpha0_deg, double phi0_deg) {
  FlightSpec s = Preset("ruellia");
  s.launch.speed_m_s = 12.0;
  s.launch.beta_rad = 42.0 * kDegToRad;
  s.launch.alpha0_rad = alpha0_deg * kDegToRad;
  s.launch.phi0_rad = phi0_deg * kDegToRad;
  return s;
}

Track Synthetic(const FlightSpec& spec, std::uint64_t seed, bool has_z) {
  SyntheticTrackOptions so;
  so.seed = seed;
  so.has_z = has_z;
  so.duration_s = 0.04;  // short: these tests run single stages, not whole fits
  return MakeSyntheticTrack(spec, so, "synthetic-" + std::to_string(seed));
}

// The preset's morphology, start values away from the truth.
FitOptions Options() {
  FitOptions o;
  const FlightSpec p = Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  o.start = {0.6, 0.01, 0.8};
  return o;
}

TEST(FitStages, BallisticStartsGiveTheLaunchStateAndCoefficientStarts) {
  const Track t = Synthetic(Launch(0, 270), 3, false);
  const FitOptions o = Options();
  const FitState s = BallisticStarts({t}, o);
  ASSERT_EQ(s.p.x0.size(), 1u);
  const Eigen::Vector3d r0(s.p.x0[0][0], s.p.x0[0][1], s.p.x0[0][2]);
  const Eigen::Vector3d v0(s.p.x0[0][3], s.p.x0[0][4], s.p.x0[0][5]);
  // Positions are relative to the launch point; the polynomial start is within a few noise
  // levels (0.3 mm) of it and of the launch velocity.
  EXPECT_LT(r0.norm(), 2e-3);
  EXPECT_EQ(r0.z(), 0.0);  // 2-D: in the camera plane
  EXPECT_EQ(v0.z(), 0.0);
  EXPECT_NEAR(v0.norm(), 12.0, 0.2);
  EXPECT_NEAR(std::atan2(v0.y(), v0.x()) / kDegToRad, 42.0, 1.0);
  // Fitted C_D starts from the ballistic route, not from o.start; e keeps its start value.
  ASSERT_TRUE(s.ballistic.valid);
  EXPECT_EQ(s.start.c_d, BallisticCoefficient(s.ballistic.k_d_per_m, o));
  EXPECT_NEAR(s.start.c_d, kTrueCd, 0.1);
  EXPECT_EQ(s.start.e, 0.8);
  EXPECT_EQ(s.p.c_d, s.start.c_d);
  // 2-D with OrientationMode::kAuto: orientation fixed at alpha0 = 0, backspin phi0 = 270°.
  EXPECT_FALSE(s.setup[0].orientation_fitted);
  EXPECT_EQ(s.setup[0].sense, SpinSense::kBackspin);
  EXPECT_EQ(s.p.orient[0][0], 0.0);
  EXPECT_NEAR(s.p.orient[0][1], 270.0 * kDegToRad, 1e-12);
  EXPECT_EQ(s.p.spin[0], t.spin_hz);
  EXPECT_TRUE(s.first_solve);
  EXPECT_EQ(s.iterations, 0);
}

TEST(FitStages, BallisticStartsWithoutBallisticStartKeepTheGivenValues) {
  const Track t = Synthetic(Launch(0, 270), 3, false);
  FitOptions o = Options();
  o.ballistic_start = false;
  const FitState s = BallisticStarts({t}, o);
  EXPECT_EQ(s.start.c_d, 0.6);
  EXPECT_EQ(s.start.c_m, 0.01);
  EXPECT_TRUE(s.ballistic.valid);  // still estimated and reported
}

TEST(FitStages, MultiStartLeavesFixedOrientationTracksAlone) {
  const Track t = Synthetic(Launch(0, 270), 3, false);
  FitOptions o = Options();
  o.orientation = OrientationMode::kFixed;
  FitState s = BallisticStarts({t}, o);
  const Params before = s.p;
  OrientationMultiStart({t}, o, &s);
  EXPECT_TRUE(s.start_notes[0].empty());
  EXPECT_TRUE(std::isnan(s.phi_override[0]));
  EXPECT_EQ(s.p.orient[0], before.orient[0]);
  EXPECT_EQ(s.p.x0[0], before.x0[0]);
}

// Issue 10: a camera-plane track in OrientationMode::kAuto keeps the in-plane orientation when
// fitting it gains nothing, and fits it when the seed flew tilted.
TEST(FitStages, AutoOrientationOfACameraPlaneTrackIsDecidedByTheData) {
  FitOptions o = Options();
  ASSERT_EQ(o.orientation, OrientationMode::kAuto);
  const Track flat = Synthetic(Launch(0, 270), 3, false);
  FitState s = BallisticStarts({flat}, o);
  OrientationMultiStart({flat}, o, &s);
  EXPECT_FALSE(s.setup[0].orientation_fitted) << s.start_notes[0];
  EXPECT_NE(s.start_notes[0].find("held in the camera plane"), std::string::npos)
      << s.start_notes[0];
  const Track tilted = Synthetic(Launch(12.0, 270.0), 5, false);
  FitState s2 = BallisticStarts({tilted}, o);
  OrientationMultiStart({tilted}, o, &s2);
  EXPECT_TRUE(s2.setup[0].orientation_fitted) << s2.start_notes[0];
  EXPECT_NE(s2.start_notes[0].find("orientation fitted"), std::string::npos) << s2.start_notes[0];
}

TEST(FitStages, SpinSenseStagePicksBackspinForABackspinTrack) {
  const Track t = Synthetic(Launch(3.0, 265.0), 21, true);
  FitOptions o = Options();
  o.spin_sense = SpinSense::kBoth;
  o.fit_e = false;
  FitState s = BallisticStarts({t}, o);
  DecideSpinSense({t}, o, &s);
  EXPECT_EQ(s.setup[0].sense, SpinSense::kBackspin)
      << s.sense_notes[0] << " alpha " << s.p.orient[0][0] / kDegToRad << " phi "
      << s.p.orient[0][1] / kDegToRad;
  EXPECT_NE(s.sense_notes[0].find("tried both"), std::string::npos) << s.sense_notes[0];
  // The pre-fits are not counted in the solve statistics.
  EXPECT_TRUE(s.first_solve);
  EXPECT_EQ(s.iterations, 0);
}

// With C_M >= 0 along the sense, n and -n differ only by the direction of the small Magnus push:
// a single 60 ms 3-D track of a topspin seed tilted 3 degrees fits both senses almost equally
// (measured delta chi^2 3.4 at 10 degrees), so the stage must either pick topspin or say that
// the data cannot tell (and keep backspin); never pick backspin as if decided.
TEST(FitStages, SpinSenseStageOnATopspinTrackPicksTopspinOrSaysItCannotTell) {
  const Track t = Synthetic(Launch(3.0, 95.0), 21, true);
  FitOptions o = Options();
  o.spin_sense = SpinSense::kBoth;
  o.fit_e = false;
  FitState s = BallisticStarts({t}, o);
  DecideSpinSense({t}, o, &s);
  const std::string& note = s.sense_notes[0];
  EXPECT_NE(note.find("tried both"), std::string::npos) << note;
  if (s.setup[0].sense == SpinSense::kBackspin) {
    EXPECT_NE(note.find("cannot tell"), std::string::npos) << note;
    EXPECT_EQ(note.find("decided by this track"), std::string::npos) << note;
  }
  // The pooled ballistic k_M is this track's (re-estimated along its sense).
  EXPECT_EQ(s.ballistic.k_m_per_m, s.ball[0].k_m_per_m);
  // One track: the next stage starts from the track's fit alone along the chosen sense (the same
  // problem as ProbeE's stage 1), with C_M inside its bound.
  const FitState::AloneFit& a = s.alone[0][s.setup[0].sense == SpinSense::kBackspin ? 0 : 1];
  ASSERT_TRUE(a.valid);
  EXPECT_EQ(s.p.c_m, a.q.c_m);
  EXPECT_EQ(s.p.c_d, a.q.c_d);
  EXPECT_EQ(s.p.x0[0], a.q.x0[0]);
  EXPECT_GE(s.p.c_m, 0.0);
}

TEST(FitStages, SpinSenseStageDoesNothingForAGivenSense) {
  const Track t = Synthetic(Launch(0, 270), 3, false);
  FitOptions o = Options();
  o.spin_sense = SpinSense::kBackspin;
  FitState s = BallisticStarts({t}, o);
  const Params before = s.p;
  DecideSpinSense({t}, o, &s);
  EXPECT_EQ(s.setup[0].sense, SpinSense::kBackspin);
  EXPECT_TRUE(s.sense_notes[0].empty());
  EXPECT_EQ(s.p.x0[0], before.x0[0]);
}

TEST(FitStages, EProbeReportsENotDeterminedAtZeroAngleOfAttack) {
  const Track t = Synthetic(Launch(0, 270), 8, false);
  const FitOptions o = Options();
  FitState s = BallisticStarts({t}, o);
  ProbeE({t}, o, &s);
  EXPECT_FALSE(s.free[2]);
  EXPECT_NE(s.fix_reason[2].find("no effect"), std::string::npos) << s.fix_reason[2];
  EXPECT_NE(s.fix_reason[2].find("angle of attack"), std::string::npos) << s.fix_reason[2];
  EXPECT_TRUE(s.free[0]);
  EXPECT_TRUE(s.free[1]);
  // Stage 1 ran and counts: it moved C_D from its start towards the truth.
  EXPECT_FALSE(s.first_solve);
  EXPECT_GT(s.iterations, 0);
  EXPECT_NEAR(s.p.c_d, kTrueCd, 0.03);
}

TEST(FitStages, EProbeDoesNothingWhenEIsNotFitted) {
  const Track t = Synthetic(Launch(0, 270), 8, false);
  FitOptions o = Options();
  o.fit_e = false;
  FitState s = BallisticStarts({t}, o);
  ProbeE({t}, o, &s);
  EXPECT_TRUE(s.first_solve);
  EXPECT_EQ(s.iterations, 0);
  EXPECT_TRUE(s.fix_reason[2].empty());
}

// Without the e probe, the identifiability rounds themselves find that e has no effect at
// alpha0 = 0, hold it at its given value and refit the rest.
TEST(FitStages, IdentifiabilityStageDropsEAtZeroAngleOfAttack) {
  const Track t = Synthetic(Launch(0, 270), 8, false);
  const FitOptions o = Options();
  FitState s = BallisticStarts({t}, o);
  ASSERT_TRUE(s.free[2]);
  const FinalFit f = SolveIdentifiable({t}, o, &s);
  EXPECT_TRUE(f.converged) << f.termination;
  EXPECT_FALSE(s.free[2]);
  EXPECT_NE(s.fix_reason[2].find("no effect"), std::string::npos) << s.fix_reason[2];
  EXPECT_EQ(s.p.e, 0.8);  // held at the given value
  EXPECT_TRUE(s.free[0]);
  EXPECT_TRUE(s.free[1]);
  EXPECT_EQ(f.cov_coefs, (std::vector<int>{0, 1}));
  ASSERT_EQ(f.cov.rows(), 2);
  EXPECT_GT(f.cov(0, 0), 0.0);
  // C_D, C_M and x0, y0, vx0, vy0 of the one 2-D track.
  EXPECT_EQ(f.num_parameters, 6u);
  EXPECT_EQ(f.num_residuals, 2 * t.t_s.size());
  EXPECT_NEAR(std::sqrt(f.sigma2), 3e-4, 0.6e-4);

  const FitResult r = AssembleResult({t}, o, s, f);
  EXPECT_TRUE(r.converged);
  EXPECT_FALSE(r.e.identifiable);
  EXPECT_NE(r.e.note.find("not identifiable"), std::string::npos) << r.e.note;
  EXPECT_NEAR(r.c_d.value, kTrueCd, 4 * r.c_d.std_error);
  EXPECT_EQ(r.cov_names, (std::vector<std::string>{"C_D", "C_M"}));
  ASSERT_EQ(r.tracks.size(), 1u);
  EXPECT_EQ(r.tracks[0].predicted.size(), t.t_s.size());
  EXPECT_NEAR(r.correlation(0, 0), 1.0, 1e-12);
}

// A random m x n Jacobian (full rank), seeded.
Eigen::MatrixXd RandomJ(int m, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  Eigen::MatrixXd j(m, n);
  for (int r = 0; r < m; ++r) {
    for (int c = 0; c < n; ++c) j(r, c) = g(rng);
  }
  return j;
}

TEST(FitStages, JacobianAnalysisFlagsTheColumnWithoutEffect) {
  Eigen::MatrixXd j = RandomJ(30, 4, 1);
  j.col(0) *= 1e4;  // very different column scales do not matter after the scaling
  j.col(2).setZero();
  const JacobianAnalysis a = AnalyzeScaledJacobian(j.transpose() * j, 1e-7);
  EXPECT_EQ(a.norms[2], 0.0);
  EXPECT_EQ(a.inv_norms[2], 0.0);
  EXPECT_NEAR(a.norms[0], j.col(0).norm(), 1e-9 * j.col(0).norm());
  int n_null = 0;
  for (int q = 0; q < 4; ++q) {
    if (!a.null[q]) {
      EXPECT_GT(a.Ratio(q), 1e-3);
      continue;
    }
    ++n_null;
    EXPECT_LT(a.Ratio(q), 1e-7);
    EXPECT_NEAR(std::abs(a.eigenvectors(2, q)), 1.0, 1e-12);
  }
  EXPECT_EQ(n_null, 1);
}

TEST(FitStages, JacobianAnalysisFlagsTwoCollinearColumns) {
  Eigen::MatrixXd j = RandomJ(30, 4, 2);
  j.col(3) = -3.0 * j.col(1);  // two coefficients with one combined effect
  const JacobianAnalysis a = AnalyzeScaledJacobian(j.transpose() * j, 1e-7);
  int n_null = 0;
  for (int q = 0; q < 4; ++q) {
    if (!a.null[q]) continue;
    ++n_null;
    EXPECT_NEAR(std::abs(a.eigenvectors(1, q)), std::sqrt(0.5), 1e-6);
    EXPECT_NEAR(std::abs(a.eigenvectors(3, q)), std::sqrt(0.5), 1e-6);
    EXPECT_LT(std::abs(a.eigenvectors(0, q)), 1e-6);
  }
  EXPECT_EQ(n_null, 1);
  // The pseudo-inverse drops the null direction: it maps J^T J's range back onto itself.
  const Eigen::MatrixXd jtj = j.transpose() * j;
  const Eigen::MatrixXd pinv = a.PseudoInverse();
  EXPECT_LT((jtj * pinv * jtj - jtj).norm(), 1e-8 * jtj.norm());
  EXPECT_TRUE(pinv.allFinite());
}

TEST(FitStages, JacobianAnalysisPseudoInverseIsTheInverseAtFullRank) {
  const Eigen::MatrixXd j = RandomJ(30, 5, 3);
  const Eigen::MatrixXd jtj = j.transpose() * j;
  const JacobianAnalysis a = AnalyzeScaledJacobian(jtj, 1e-7);
  for (int q = 0; q < 5; ++q) EXPECT_FALSE(a.null[q]);
  EXPECT_NEAR(a.max_eigenvalue, a.eigenvalues.maxCoeff(), 0.0);
  const Eigen::MatrixXd inv = jtj.inverse();
  EXPECT_LT((a.PseudoInverse() - inv).norm(), 1e-10 * inv.norm());
}

// A joint fit's Jacobian: 3 coefficient columns, then `tracks` blocks of `per` columns, each
// track's rows depending on the coefficients and its own columns only.
Eigen::MatrixXd ArrowJ(int tracks, int per, unsigned seed, std::vector<int>* column_track) {
  const int rows = 3 * per + 6, n = 3 + tracks * per;
  const Eigen::MatrixXd dense = RandomJ(rows * tracks, n, seed);
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(rows * tracks, n);
  column_track->assign(3, -1);
  for (int t = 0; t < tracks; ++t) {
    j.block(t * rows, 0, rows, 3) = dense.block(t * rows, 0, rows, 3);
    j.block(t * rows, 3 + t * per, rows, per) = dense.block(t * rows, 3 + t * per, rows, per);
    column_track->insert(column_track->end(), per, t);
  }
  return j;
}

TEST(FitStages, JacobianAnalysisArrowFastPathIsTheInverse) {
  std::vector<int> tracks;
  Eigen::MatrixXd j = ArrowJ(6, 4, 4, &tracks);
  j.col(0) *= 1e5;  // column scales do not matter
  j.col(9) *= 1e-3;
  const Eigen::MatrixXd jtj = j.transpose() * j;
  const JacobianAnalysis a = AnalyzeScaledJacobian(jtj, 1e-7, tracks);
  ASSERT_TRUE(a.certified);
  EXPECT_TRUE(a.WellConditioned());
  EXPECT_EQ(a.eigenvalues.size(), 0);
  const Eigen::MatrixXd inv = jtj.inverse();
  EXPECT_LT((a.PseudoInverse() - inv).norm(), 1e-10 * inv.norm());
  const JacobianAnalysis full = AnalyzeScaledJacobian(jtj, 1e-7);  // no blocks: eigen path
  ASSERT_FALSE(full.certified);
  EXPECT_TRUE(full.WellConditioned());
  for (int c = 0; c < jtj.cols(); ++c) {
    bool in_null = true;
    EXPECT_NEAR(a.PseudoInverseDiagonal(c, &in_null), inv(c, c), 1e-10 * inv(c, c));
    EXPECT_FALSE(in_null);
    EXPECT_NEAR(full.PseudoInverseDiagonal(c), inv(c, c), 1e-10 * inv(c, c));
  }
}

TEST(FitStages, JacobianAnalysisArrowFastPathFallsBack) {
  std::vector<int> tracks;
  const Eigen::MatrixXd j = ArrowJ(4, 3, 5, &tracks);
  // Two tracks coupled: not an arrow.
  Eigen::MatrixXd coupled = j.transpose() * j;
  coupled(4, 8) = coupled(8, 4) = 0.1 * std::sqrt(coupled(4, 4) * coupled(8, 8));
  EXPECT_FALSE(AnalyzeScaledJacobian(coupled, 1e-7, tracks).certified);
  // Two collinear columns in one track: singular, so the eigen path, which finds the null
  // direction.
  Eigen::MatrixXd jc = j;
  jc.col(7) = 2.0 * jc.col(6);
  const JacobianAnalysis singular = AnalyzeScaledJacobian(jc.transpose() * jc, 1e-7, tracks);
  EXPECT_FALSE(singular.certified);
  EXPECT_FALSE(singular.WellConditioned());
  bool in_null = false;
  singular.PseudoInverseDiagonal(6, &in_null);
  EXPECT_TRUE(in_null);
  // Nearly collinear, condition ~1e12: positive definite, yet not certified, and not well
  // conditioned.
  jc.col(7) = 2.0 * j.col(6) + 1e-6 * j.col(7);
  const JacobianAnalysis ill = AnalyzeScaledJacobian(jc.transpose() * jc, 1e-7, tracks);
  EXPECT_FALSE(ill.certified);
  EXPECT_FALSE(ill.WellConditioned());
  // A rank tolerance above 1/sqrt(kCertifiedCondition) could call a certified direction null.
  EXPECT_FALSE(AnalyzeScaledJacobian(j.transpose() * j, 1e-3, tracks).certified);
  EXPECT_TRUE(AnalyzeScaledJacobian(j.transpose() * j, 1e-5, tracks).certified);
}

}  // namespace
}  // namespace fit_internal
}  // namespace disc
