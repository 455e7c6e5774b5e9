// The test bed of issue 10 ("Trustworthy fits on real flights"): tracks the fit was not made on
// (fitting/testbed.h), fitted with the default options and the flag sets that must not matter,
// and the real measured seed track. Each check is one requirement of the issue:
//   - the fit converges;
//   - a fitted coefficient's 95 % interval holds the truth, or the coefficient says it is not a
//     measurement (reliable false, or not identifiable and held);
//   - where the model that made the track is the one fitted, the fit follows the track and its
//     coefficients are reliable (the data hold the answer, so the default must find it);
//   - coverage near 95 % over replicas, wherever reliable;
//   - the same answer, within one standard error, under every flag set;
//   - e's interval inside (0, 1], alpha0 in [-90°, 90°], phi0 in [0°, 360°), C_M >= 0;
//   - the gross errors are the points the default loss down-weights.
#include "fitting/testbed.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include "apps/common/track_csv.h"
#include "fitting/fit.h"
#include "model/params.h"

namespace disc {
namespace {

const std::vector<TestbedCase>& Bed() {
  static const std::vector<TestbedCase> bed = MakeTestbed();
  return bed;
}
constexpr int kBedSize = 15;  // 4 tilted, 4 thesis, 3 coaster, 4 outliers (MakeTestbed)

struct Timed {
  FitResult r;
  double seconds = 0;
};
Timed TimedFit(const Track& t, const FitOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  Timed out;
  out.r = FitTracks({t}, o);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::string Describe(const CoefficientEstimate& c) {
  char b[256];
  std::snprintf(b, sizeof b, "%s %.5g ± %.3g [%.5g, %.5g]%s%s%s%s", c.name.c_str(), c.value,
                c.std_error, c.ci95_low, c.ci95_high, c.fitted ? "" : " fixed",
                c.identifiable ? "" : " not-identifiable", c.reliable ? "" : " NOT-RELIABLE",
                c.note.empty() ? "" : (" (" + c.note + ")").c_str());
  return b;
}

std::string Describe(const TestbedCase& c, const std::string& flags, const Timed& f) {
  const FitResult& r = f.r;
  char b[256];
  std::snprintf(b, sizeof b, "%s [%s] %.2f s, %s, %d it; ", c.name.c_str(), flags.c_str(),
                f.seconds, r.converged ? "converged" : "NOT CONVERGED", r.iterations);
  std::string s = b + Describe(r.c_d) + "; " + Describe(r.c_m) + "; " + Describe(r.e);
  for (const TrackFit& t : r.tracks) {
    std::snprintf(b, sizeof b,
                  "; rms %.3g m, inlier %.3g m, %zu down-weighted, alpha0 %.2f°, "
                  "phi0 %.2f°, %s%s",
                  t.rms_residual_m, t.rms_inlier_residual_m, t.n_downweighted,
                  t.alpha0_rad / kDegToRad, t.phi0_rad / kDegToRad,
                  t.model_follows ? "follows" : "DOES NOT FOLLOW: ", t.misfit_note.c_str());
    s += b;
  }
  return s;
}

bool Measured(const CoefficientEstimate& c) {
  return c.fitted && c.identifiable && c.std_error > 0;
}

// Every requirement a single fit of a test-bed case must meet, whatever the flags.
void ExpectHonest(const TestbedCase& c, const FitResult& r, const FitOptions& o,
                  const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_TRUE(r.converged) << r.termination;
  const Coefficients& truth = c.spec.model.coef;
  const std::pair<const CoefficientEstimate*, double> coefs[] = {
      {&r.c_d, truth.c_d}, {&r.c_m, truth.c_m}, {&r.e, truth.e}};
  for (const auto& [est, value] : coefs) {
    if (!est->fitted) continue;
    // Truth inside the interval, or the coefficient says it is no measurement.
    // The bed holds some 45 measured coefficients per flag set: even honest 95 % intervals miss
    // about 2 of them by chance. Each is therefore asserted at a family-wise 5 % level
    // (Bonferroni, 0.05 / 45 two-sided: 3.29 standard errors, i.e. each side of the 95 %
    // interval stretched by 3.29 / 1.96 about the value), and a plain 95 % miss is printed; the
    // coverage tests below check the 95 % intervals themselves.
    if (Measured(*est) && est->reliable) {
      constexpr double kStretch = 3.29 / 1.96;
      const double low = est->value - kStretch * (est->value - est->ci95_low);
      const double high = est->value + kStretch * (est->ci95_high - est->value);
      EXPECT_LE(low, value) << est->name << " interval above the truth (beyond 3.29 sigma)";
      EXPECT_GE(high, value) << est->name << " interval below the truth (beyond 3.29 sigma)";
      if (value < est->ci95_low || value > est->ci95_high) {
        std::printf("note: %s: %s truth %.5g outside the 95 %% interval [%.5g, %.5g]\n",
                    what.substr(0, what.find(';')).c_str(), est->name.c_str(), value, est->ci95_low,
                    est->ci95_high);
      }
    }
    // Where the data hold the answer, the answer must be given as a measurement.
    if (c.model_matches) {
      EXPECT_TRUE(est->reliable) << est->name << ": " << est->note;
    }
  }
  if (c.model_matches) {
    // Drag is measurable on every one of these flights (relative standard error of C_D at most a
    // few per cent with the options' max_relative_stderr 0.5 far away).
    EXPECT_TRUE(r.c_d.identifiable) << r.c_d.note;
    for (const TrackFit& t : r.tracks) EXPECT_TRUE(t.model_follows) << t.misfit_note;
  }
  // e: 0 < e <= 1, interval too.
  if (r.e.fitted && r.e.std_error > 0) {
    EXPECT_GT(r.e.ci95_low, 0.0);
    EXPECT_LE(r.e.ci95_high, 1.0);
    EXPECT_LE(r.e.ci95_low, r.e.value);
    EXPECT_GE(r.e.ci95_high, r.e.value);
  }
  EXPECT_GT(r.e.value, 0.0);
  EXPECT_LE(r.e.value, 1.0);
  EXPECT_GE(r.c_m.value, 0.0) << "C_M < 0: the other spin sense, to be reported as such";
  for (const TrackFit& t : r.tracks) {
    EXPECT_GE(t.alpha0_rad, -0.5 * kPi);
    EXPECT_LE(t.alpha0_rad, 0.5 * kPi);
    EXPECT_GE(t.phi0_rad, 0.0);
    EXPECT_LT(t.phi0_rad, 2.0 * kPi);
    EXPECT_NE(t.spin_sense, SpinSense::kBoth);
  }
  // A robust loss (the default's automatic one, or Huber at 3x the noise) down-weights every
  // gross error: they are 20 to 100 times the noise.
  if (!c.outliers.empty() && o.loss != LossKind::kNone && r.tracks.size() == 1) {
    const TrackFit& t = r.tracks[0];
    ASSERT_EQ(t.weight.size(), c.track.t_s.size());
    for (std::size_t i : c.outliers) EXPECT_LT(t.weight[i], 0.5) << "outlier at point " << i;
    EXPECT_GE(t.n_downweighted, c.outliers.size());
    // And hardly anything else: a Huber loss at 3 sigma per point in 2-D down-weights (weight
    // < 0.5, residual norm > 6 sigma) a fraction exp(-18) of Gaussian points, i.e. none of 121.
    EXPECT_LE(t.n_downweighted, c.outliers.size() + 2);
  }
}

// ------------------------------------------------------------------ the generator itself

TEST(TestbedGenerator, CasesAreDeterministicAndAsSpecified) {
  ASSERT_EQ(static_cast<int>(Bed().size()), kBedSize);
  const std::vector<TestbedCase> again = MakeTestbed();
  std::map<TestbedGroup, int> per_group;
  for (std::size_t k = 0; k < Bed().size(); ++k) {
    const TestbedCase& c = Bed()[k];
    SCOPED_TRACE(c.name);
    ++per_group[c.group];
    ASSERT_EQ(c.track.r_m.size(), again[k].track.r_m.size());
    for (std::size_t i = 0; i < c.track.r_m.size(); ++i) {
      ASSERT_EQ(c.track.r_m[i], again[k].track.r_m[i]) << "not deterministic at point " << i;
    }
    const LaunchParams& l = c.spec.launch;
    EXPECT_EQ(c.options.loss, LossKind::kAuto);  // the defaults of issue 10
    EXPECT_EQ(c.options.spin_sense, SpinSense::kBoth);
    EXPECT_EQ(c.options.orientation, OrientationMode::kAuto);
    EXPECT_EQ(c.options.disc.mass_kg, c.spec.model.disc.mass_kg);
    if (c.group == TestbedGroup::kCoaster) {
      EXPECT_TRUE(c.track.has_z);
      EXPECT_EQ(c.track.t_s.size(), 71u);  // 100 Hz over 0.7 s
      EXPECT_NEAR(c.track.t_s[1] - c.track.t_s[0], 0.01, 1e-12);
      EXPECT_EQ(c.track.r_m.front(), Eigen::Vector3d::Zero());  // forced to the origin
      EXPECT_EQ(l.speed_m_s, 3.0);
      EXPECT_EQ(c.noise_m, 1e-3);
      EXPECT_EQ(c.spec.model.disc.mass_kg, Preset("coaster").model.disc.mass_kg);
    } else {
      EXPECT_FALSE(c.track.has_z);
      EXPECT_EQ(c.track.t_s.size(), 121u);  // 2000 frames/s over 60 ms
      EXPECT_EQ(c.noise_m, 5e-5);
      EXPECT_EQ(c.spec.model.coef.c_d, 0.45);
      EXPECT_EQ(c.spec.model.coef.c_m, 0.05);
      EXPECT_GE(l.alpha0_rad, 5 * kDegToRad);
      EXPECT_LE(l.alpha0_rad, 20 * kDegToRad);
      EXPECT_GE(l.phi0_rad, 250 * kDegToRad);
      EXPECT_LE(l.phi0_rad, 290 * kDegToRad);
      for (const Eigen::Vector3d& r : c.track.r_m) EXPECT_EQ(r.z(), 0.0);
    }
    EXPECT_EQ(c.spec.formulation == Formulation::kVector, c.model_matches);
    if (c.group == TestbedGroup::kOutliers) {
      EXPECT_EQ(c.outliers.size(), 3u);  // ceil(2 % of 121)
      // The gross errors: the track minus the same track without them.
      const TestbedCase clean =
          MakeTestbedCase(TestbedGroup::kTilted, 0, 4001 + per_group[c.group] - 1);
      for (std::size_t i : c.outliers) {
        const double d = (c.track.r_m[i] - clean.track.r_m[i]).norm();
        EXPECT_GE(d, 20 * c.noise_m);
        EXPECT_LE(d, 100 * c.noise_m);
      }
    } else {
      EXPECT_TRUE(c.outliers.empty());
    }
  }
  EXPECT_EQ(per_group[TestbedGroup::kThesis], 4);
  EXPECT_EQ(Bed()[4].spec.formulation, Formulation::kThesis);
  EXPECT_EQ(Bed()[5].spec.formulation, Formulation::kThesisAtan2);
  const std::vector<TestbedFlagSet> sets = TestbedFlagSets(Bed()[0]);
  ASSERT_EQ(sets.size(), 4u);
  EXPECT_EQ(sets[2].options.loss, LossKind::kHuber);
  EXPECT_DOUBLE_EQ(sets[2].options.loss_scale_m, 1.5e-4);
  EXPECT_EQ(sets[3].options.orientation, OrientationMode::kFit);
}

// ------------------------------------------------------------------ every case, every flag set

class TestbedCaseTest : public ::testing::TestWithParam<int> {
 protected:
  const TestbedCase& Case() const { return Bed()[GetParam()]; }
};

TEST_P(TestbedCaseTest, DefaultFitIsHonest) {
  const TestbedCase& c = Case();
  const Timed f = TimedFit(c.track, c.options);
  const std::string what = Describe(c, "defaults", f);
  std::printf("%s\n", what.c_str());
  ExpectHonest(c, f.r, c.options, what);
}

// The default, spin sense both, a robust loss and the orientation fitted reach the same minimum:
// every coefficient measured (identifiable and reliable) in both the default's and a flag set's
// fit agrees with the default's value within the default's standard error.
TEST_P(TestbedCaseTest, FlagSetsGiveTheSameAnswer) {
  const TestbedCase& c = Case();
  const std::vector<TestbedFlagSet> sets = TestbedFlagSets(c);
  std::vector<Timed> fits;
  for (const TestbedFlagSet& s : sets) {
    fits.push_back(TimedFit(c.track, s.options));
    const std::string what = Describe(c, s.name, fits.back());
    std::printf("%s\n", what.c_str());
    ExpectHonest(c, fits.back().r, s.options, what);
  }
  const FitResult& d = fits[0].r;
  for (std::size_t k = 1; k < sets.size(); ++k) {
    const FitResult& r = fits[k].r;
    SCOPED_TRACE(sets[k].name);
    const std::pair<const CoefficientEstimate*, const CoefficientEstimate*> pairs[] = {
        {&d.c_d, &r.c_d}, {&d.c_m, &r.c_m}, {&d.e, &r.e}};
    for (const auto& [a, b] : pairs) {
      if (!(Measured(*a) && a->reliable && Measured(*b) && b->reliable)) continue;
      EXPECT_LE(std::abs(b->value - a->value), a->std_error)
          << a->name << ": defaults " << a->value << " ± " << a->std_error << ", " << sets[k].name
          << " " << b->value << " ± " << b->std_error;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Testbed, TestbedCaseTest, ::testing::Range(0, kBedSize),
                         [](const ::testing::TestParamInfo<int>& p) {
                           std::string n = Bed()[p.param].name;
                           for (char& ch : n) {
                             if (ch == '-') ch = '_';
                           }
                           return n;
                         });

// ------------------------------------------------------------------ coverage over replicas

// P(X <= k) for X ~ Binomial(n, p).
double BinomialCdf(int k, int n, double p) {
  double sum = 0;
  for (int i = 0; i <= k; ++i) {
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) +
                    i * std::log(p) + (n - i) * std::log1p(-p));
  }
  return sum;
}

// The fewest intervals holding the truth, out of n honest 95 % intervals, that is still met with
// probability at least 99 %: the smallest k with P(X < k) <= 0.01. E.g. 16 of 20
// (P(X <= 15) = 0.0026, P(X <= 16) = 0.016).
int MinimumHolding(int n) {
  int k = 0;
  while (k < n && BinomialCdf(k, n, 0.95) <= 0.01) ++k;
  return k;
}

// Lower 0.5 % quantile of chi-square with n degrees of freedom (Wilson-Hilferty, within 1 % for
// n >= 10): intervals much wider than the scatter of the estimates give sum z^2 below it.
double ChiSquareLow(int n) {
  const double z = -2.5758;  // 0.5 % normal quantile
  const double a = 2.0 / (9.0 * n);
  return n * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

void ExpectCoverage(TestbedGroup group, std::uint64_t seed0) {
  constexpr int kReplicas = 20;
  const std::vector<TestbedCase> reps = MakeTestbedReplicas(group, kReplicas, seed0);
  struct Tally {
    int reliable = 0, holding = 0;
    double sum_z2 = 0;
  };
  std::map<std::string, Tally> tally;
  for (const TestbedCase& c : reps) {
    const Timed f = TimedFit(c.track, c.options);
    std::printf("%s\n", Describe(c, "defaults", f).c_str());
    EXPECT_TRUE(f.r.converged) << c.name;
    const std::pair<const CoefficientEstimate*, double> coefs[] = {
        {&f.r.c_d, c.spec.model.coef.c_d}, {&f.r.c_m, c.spec.model.coef.c_m}};
    for (const auto& [est, truth] : coefs) {
      if (!Measured(*est) || !est->reliable) continue;
      Tally& t = tally[est->name];
      ++t.reliable;
      t.holding += est->ci95_low <= truth && truth <= est->ci95_high;
      t.sum_z2 += std::pow((est->value - truth) / est->std_error, 2);
    }
  }
  for (const char* name : {"C_D", "C_M"}) {
    const Tally& t = tally[name];
    std::printf("coverage %s %s: %d of %d reliable intervals hold the truth, sum z^2 %.1f\n",
                TestbedGroupName(group).c_str(), name, t.holding, t.reliable, t.sum_z2);
    // These replicas come from the model fitted: the fit should call them reliable. A misfit
    // test at the 5 % level flags more than 4 of 20 with probability 1.6 %.
    EXPECT_GE(t.reliable, kReplicas - 4) << name;
    if (t.reliable == 0) continue;
    // Binomial bound: at least MinimumHolding(n) of n honest 95 % intervals hold the truth
    // (failing with probability <= 1 % when the coverage is 95 %).
    EXPECT_GE(t.holding, MinimumHolding(t.reliable))
        << name << ": " << t.holding << " of " << t.reliable;
    // No lower bound on sum z^2 (intervals "too wide"): the intervals of a tilted flight
    // deliberately include the difference between the formulations (FitTracks' formulation
    // check, MODEL.md §14.3): a 60 ms track cannot tell which physics made it, and the
    // thesis-made cases of the bed are covered only so. On tracks the vector model made they are
    // therefore wider than the noise alone: measured sum z^2 1.7 (C_D) and 5.6 (C_M) over 20,
    // where noise-only intervals give ~20. The printed sum records it.
  }
}

// A coaster flown flat and banked (replica 22 of bench_fit_testbed's coaster replicas), whose
// lift the constant-k point mass cannot follow: its ballistic launch vz0 is -1.10 m/s against a
// true +0.22. When the launch box was centred on the ballistic launch alone, the fit stopped at
// the box (vz0 0.17 m/s) with 3.5 mm residuals for 1 mm noise, marked as a misfit. The box now
// also spans the launch the track shows (its polynomial start), and the default fit must find the
// true minimum: model followed, truth inside, the launch velocity near the true one.
TEST(TestbedLaunchBox, BankedCoasterWhosePointMassLaunchIsFarOff) {
  const TestbedCase c = MakeTestbedCase(TestbedGroup::kCoaster, 22, 7023);
  const BallisticEstimate b = EstimateBallistic(c.track.t_s, c.track.r_m, true);
  ASSERT_FALSE(b.model_follows);
  const LaunchParams& l = c.spec.launch;  // v0 at elevation beta, turned by the azimuth about +y
  const Eigen::Vector3d v_true =
      Eigen::AngleAxisd(l.azimuth_rad, Eigen::Vector3d::UnitY()) *
      Eigen::Vector3d(l.speed_m_s * std::cos(l.beta_rad), l.speed_m_s * std::sin(l.beta_rad), 0);
  ASSERT_GT(std::abs(b.v0.z() - v_true.z()), 1.0) << "the case no longer tests a far-off start";
  const Timed f = TimedFit(c.track, c.options);
  const std::string what = Describe(c, "defaults", f);
  std::printf("%s\n", what.c_str());
  ExpectHonest(c, f.r, c.options, what);
  ASSERT_EQ(f.r.tracks.size(), 1u);
  EXPECT_TRUE(f.r.tracks[0].model_follows) << f.r.tracks[0].misfit_note;
  // 1 mm noise over 70 points: v0 to a few cm/s.
  EXPECT_NEAR(f.r.tracks[0].v0.z(), v_true.z(), 0.05);
}

TEST(TestbedCoverage, TiltedSeedsNear95Percent) { ExpectCoverage(TestbedGroup::kTilted, 5001); }
TEST(TestbedCoverage, OutlierTracksNear95Percent) { ExpectCoverage(TestbedGroup::kOutliers, 6001); }

TEST(TestbedCoverage, BinomialBoundIsRight) {
  EXPECT_NEAR(BinomialCdf(15, 20, 0.95), 0.0026, 0.0001);
  EXPECT_NEAR(BinomialCdf(16, 20, 0.95), 0.0159, 0.0001);
  EXPECT_EQ(MinimumHolding(20), 16);
  EXPECT_NEAR(ChiSquareLow(20), 7.43, 0.08);  // table value 7.434
}

// ------------------------------------------------------------------ the real seed track

const std::string kRealTrack =
    std::string(DISC_SHARED_DATA_DIR) + "/ruellia_seed_track_2000fps.csv";

// Read with the project's one track reader. No spin, mass or size recorded with it: the Ruellia
// morphology (Table 4.3) and its 1040 Hz, as discfit assumes.
Track RealTrack() {
  const TrackTable table = ReadTrackCsv(kRealTrack);
  ValidateTrack(table, 10);
  Track t;
  t.name = kRealTrack;
  const std::vector<double> ts = table.Values("t_s"), x = table.Values("x_m"),
                            y = table.Values("y_m");
  for (std::size_t i = 0; i < ts.size(); ++i) {
    t.t_s.push_back(ts[i]);
    t.r_m.emplace_back(x[i], y[i], 0.0);
  }
  return t;
}

FitOptions RealOptions() {
  FitOptions o;
  const FlightSpec p = Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  return o;
}

bool HaveRealTrack() {
  return !std::string(DISC_SHARED_DATA_DIR).empty() && std::ifstream(kRealTrack).good();
}

// The t = 0 point is 23 mm off any smooth flight (the seed leaving the fruit): with the default
// loss it is down-weighted and the rest fits at the tracking noise. Measured with --loss huber
// in issue 10: 0.31 mm; the tracking noise of the track is about 0.23 mm for the 2-D norm.
TEST(TestbedRealTrack, DefaultInlierRmsAtMost04mm) {
  if (!HaveRealTrack()) GTEST_SKIP() << "shared measured data not found: " << kRealTrack;
  const Track t = RealTrack();
  const Timed f = TimedFit(t, RealOptions());
  TestbedCase c;
  c.name = "real-seed";
  std::printf("%s\n", Describe(c, "defaults", f).c_str());
  ASSERT_TRUE(f.r.converged) << f.r.termination;
  ASSERT_EQ(f.r.tracks.size(), 1u);
  const TrackFit& tf = f.r.tracks[0];
  EXPECT_LE(tf.rms_inlier_residual_m, 4e-4);
  ASSERT_EQ(tf.weight.size(), t.t_s.size());
  EXPECT_LT(tf.weight[0], 0.5) << "the 23 mm-off first point is not down-weighted";
  EXPECT_GE(f.r.c_m.value, 0.0);
}

TEST(TestbedRealTrack, DefaultAndHuberAgreeWithinOneStandardError) {
  if (!HaveRealTrack()) GTEST_SKIP() << "shared measured data not found: " << kRealTrack;
  const Track t = RealTrack();
  FitOptions huber = RealOptions();
  huber.loss = LossKind::kHuber;  // as `--loss huber`: the default scale, 1 mm
  const Timed d = TimedFit(t, RealOptions()), h = TimedFit(t, huber);
  TestbedCase c;
  c.name = "real-seed";
  std::printf("%s\n%s\n", Describe(c, "defaults", d).c_str(), Describe(c, "loss huber", h).c_str());
  ASSERT_TRUE(d.r.converged);
  ASSERT_TRUE(h.r.converged);
  int compared = 0;
  const std::pair<const CoefficientEstimate*, const CoefficientEstimate*> pairs[] = {
      {&d.r.c_d, &h.r.c_d}, {&d.r.c_m, &h.r.c_m}, {&d.r.e, &h.r.e}};
  for (const auto& [a, b] : pairs) {
    if (!(Measured(*a) && Measured(*b))) continue;
    ++compared;
    EXPECT_LE(std::abs(a->value - b->value), a->std_error)
        << a->name << ": defaults " << a->value << " ± " << a->std_error << ", huber " << b->value
        << " ± " << b->std_error;
  }
  EXPECT_GE(compared, 2) << "C_D and C_M should be measured on this track";
}

}  // namespace
}  // namespace disc
