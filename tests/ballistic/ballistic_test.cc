// The ballistic estimator (thesis §3.1): whole-track point-mass fit of k_D and k_M. Data come
// from this file's own integrator of the point-mass model (RK4 on the 6-D state at 20 substeps
// per frame), not from the estimator's.
#include "ballistic/ballistic.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/error.h"

namespace disc {
namespace {

constexpr double kG = 9.81;

struct Flight {
  Eigen::Vector3d r0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d v0 = Eigen::Vector3d(12 * std::cos(0.7), 12 * std::sin(0.7), 0);
  double k_d = 0.125, k_m = 0.035;
  // Magnus push k_M |v| (axis x v); in 2-D the push to the left of the velocity is written
  // directly as the velocity turned by +90 degrees (no cross product).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  bool planar = true;
  double fps = 2000, duration_s = 0.25;
};

struct Data {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> r;
};

Data Simulate(const Flight& f) {
  using State = Eigen::Matrix<double, 6, 1>;
  auto rhs = [&](const State& x) {
    const Eigen::Vector3d v = x.tail<3>();
    const double speed = v.norm();
    Eigen::Vector3d push;
    if (f.planar) {
      push = Eigen::Vector3d(-v.y(), v.x(), 0);
    } else {
      push = f.axis.normalized().cross(v);
    }
    State dx;
    dx.head<3>() = v;
    dx.tail<3>() = Eigen::Vector3d(0, -kG, 0) - f.k_d * speed * v + f.k_m * speed * push;
    return dx;
  };
  State x;
  x << f.r0, f.v0;
  Data d;
  const int n = static_cast<int>(std::lround(f.duration_s * f.fps)) + 1;
  const double dt = 1.0 / f.fps;
  constexpr int kSub = 20;
  const double h = dt / kSub;
  for (int i = 0; i < n; ++i) {
    d.t.push_back(1.5 + i * dt);  // the track need not start at t = 0
    d.r.push_back(x.head<3>());
    for (int k = 0; k < kSub; ++k) {
      const State k1 = rhs(x), k2 = rhs(x + 0.5 * h * k1), k3 = rhs(x + 0.5 * h * k2),
                  k4 = rhs(x + h * k3);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
  return d;
}

Data AddNoise(Data d, double sigma, unsigned seed, bool has_z) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (auto& r : d.r) {
    r.x() += noise(rng);
    r.y() += noise(rng);
    if (has_z) r.z() += noise(rng);
  }
  return d;
}

TEST(Ballistic, VacuumParabolaGivesZeroCoefficients) {
  Data d;
  const Eigen::Vector3d r0(0.1, 1.2, 0), v0(9, 7, 0);
  for (int i = 0; i <= 400; ++i) {
    const double t = i / 2000.0;
    d.t.push_back(t);
    d.r.push_back(r0 + v0 * t + 0.5 * t * t * Eigen::Vector3d(0, -kG, 0));  // exact parabola
  }
  const BallisticEstimate b = EstimateBallistic(d.t, d.r, false);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_NEAR(b.k_d_per_m, 0.0, 1e-7);
  EXPECT_NEAR(b.k_m_per_m, 0.0, 1e-7);
  EXPECT_LT((b.r0 - r0).norm(), 1e-9);
  EXPECT_LT((b.v0 - v0).norm(), 1e-7);
  EXPECT_NEAR(b.launch_speed_m_s, v0.norm(), 1e-7);
  EXPECT_NEAR(b.launch_angle_deg, std::atan2(7.0, 9.0) * 180 / 3.14159265358979, 1e-6);
  EXPECT_EQ(b.points, d.t.size());
  EXPECT_EQ(b.outliers, 0u);
  EXPECT_LT(b.rms_residual_m, 1e-10);
}

TEST(Ballistic, RecoversConstantCoefficientsOfANoiseFreeTrack) {
  const Flight f;
  const Data d = Simulate(f);
  const BallisticEstimate b = EstimateBallistic(d.t, d.r, false);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_NEAR(b.k_d_per_m, f.k_d, 1e-6 * f.k_d);
  EXPECT_NEAR(b.k_m_per_m, f.k_m, 1e-5 * f.k_m);
  EXPECT_LT((b.v0 - f.v0).norm(), 1e-7);
  EXPECT_LT(b.r0.norm(), 1e-9);
  EXPECT_LT(b.rms_residual_m, 1e-9);
  EXPECT_TRUE(b.model_follows);
  EXPECT_EQ(b.magnus_axis, Eigen::Vector3d::UnitZ());
  // Speed falls along the flight: the mean is below the launch speed.
  EXPECT_LT(b.mean_speed_m_s, b.launch_speed_m_s);
  EXPECT_GT(b.mean_speed_m_s, 0.7 * b.launch_speed_m_s);
}

TEST(Ballistic, LowFrameRateStillIntegratesAccurately) {
  // 60 fps: the integrator substeps between frames.
  Flight f;
  f.fps = 60;
  f.duration_s = 0.8;
  const Data d = Simulate(f);
  const BallisticEstimate b = EstimateBallistic(d.t, d.r, false);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_NEAR(b.k_d_per_m, f.k_d, 1e-6 * f.k_d);
  EXPECT_NEAR(b.k_m_per_m, f.k_m, 1e-5 * f.k_m);
}

TEST(Ballistic, PositiveMagnusPushesLeftOfTheVelocityAndTheSpinSignFlipsIt) {
  for (double vx : {12.0, -12.0}) {  // flights to +x and to -x
    Flight f;
    f.v0 = Eigen::Vector3d(vx, 3, 0);
    f.k_m = 0.05;
    const Data d = Simulate(f);
    const BallisticEstimate back = EstimateBallistic(d.t, d.r, false);
    ASSERT_TRUE(back.valid) << back.note;
    EXPECT_NEAR(back.k_m_per_m, 0.05, 1e-6) << "vx " << vx;
    BallisticOptions top;
    top.spin_axis_sign = -1;
    const BallisticEstimate b_top = EstimateBallistic(d.t, d.r, false, top);
    EXPECT_NEAR(b_top.k_m_per_m, -0.05, 1e-6) << "vx " << vx;
    EXPECT_NEAR(b_top.k_d_per_m, back.k_d_per_m, 1e-9);
  }
  // A push to the right is a negative k_M (counted for backspin).
  Flight f;
  f.k_m = -0.05;
  const Data d = Simulate(f);
  EXPECT_NEAR(EstimateBallistic(d.t, d.r, false).k_m_per_m, -0.05, 1e-6);
}

// The k_M and Magnus axis the estimator reports for a flight (ballistic/ballistic.h): only the
// part of k_M m across the launch velocity pushes, signed to the side of v0 x y_hat.
struct PerpMagnus {
  double k_m;
  Eigen::Vector3d axis;
};
PerpMagnus ExpectedMagnus(const Flight& f) {
  const Eigen::Vector3d u = f.v0.normalized(), m = f.axis.normalized();
  const Eigen::Vector3d w = f.k_m * (m - m.dot(u) * u);
  const double sign = w.dot(f.v0.cross(Eigen::Vector3d::UnitY())) < 0 ? -1.0 : 1.0;
  return {sign * w.norm(), w / (sign * w.norm())};
}

TEST(Ballistic, RecoversCoefficientsAndMagnusAxisIn3D) {
  Flight f;
  f.planar = false;
  f.v0 = Eigen::Vector3d(10, 7, 2.5);
  f.axis = Eigen::Vector3d(0.3, 0.2, 1).normalized();
  f.k_m = 0.06;
  const Data d = Simulate(f);
  const BallisticEstimate b = EstimateBallistic(d.t, d.r, true);
  ASSERT_TRUE(b.valid) << b.note;
  const PerpMagnus truth = ExpectedMagnus(f);  // the axis is 58 degrees from v0
  EXPECT_NEAR(truth.k_m, f.k_m * std::sin(std::acos(f.axis.dot(f.v0.normalized()))), 1e-12);
  EXPECT_NEAR(b.k_d_per_m, f.k_d, 1e-5 * f.k_d);
  EXPECT_NEAR(b.k_m_per_m, truth.k_m, 1e-4 * truth.k_m);
  EXPECT_LT((b.magnus_axis - truth.axis).norm(), 1e-4);
  EXPECT_NEAR(b.magnus_axis.norm(), 1.0, 1e-12);
  EXPECT_LT((b.v0 - f.v0).norm(), 1e-6);
  // (-m, -k_M) is the same push: the estimate keeps m on the side of v0 x y_hat.
  Flight g = f;
  g.axis = -f.axis;
  g.k_m = -f.k_m;
  const Data dg = Simulate(g);
  const BallisticEstimate bg = EstimateBallistic(dg.t, dg.r, true);
  EXPECT_NEAR(bg.k_m_per_m, truth.k_m, 1e-4 * truth.k_m);
  EXPECT_LT((bg.magnus_axis - truth.axis).norm(), 1e-4);
  // A planar flight read as 3-D gives the 2-D answer (axis z, same sign).
  const Data planar = Simulate(Flight{});
  const BallisticEstimate bp = EstimateBallistic(planar.t, planar.r, true);
  EXPECT_NEAR(bp.k_m_per_m, 0.035, 1e-5);
  EXPECT_LT((bp.magnus_axis - Eigen::Vector3d::UnitZ()).norm(), 1e-4);
}

TEST(Ballistic, GrossOutlierDoesNotMoveTheEstimates) {
  const Flight f;
  const Data clean = AddNoise(Simulate(f), 5e-5, 11, false);
  Data dirty = clean;
  dirty.r[180].y() += 0.023;  // one point 23 mm off
  const BallisticEstimate a = EstimateBallistic(clean.t, clean.r, false);
  const BallisticEstimate b = EstimateBallistic(dirty.t, dirty.r, false);
  ASSERT_TRUE(a.valid && b.valid) << b.note;
  EXPECT_EQ(b.outliers, 1u);
  EXPECT_EQ(b.points, dirty.t.size() - 1);
  EXPECT_NE(b.note.find("outlying"), std::string::npos) << b.note;
  // Within a tenth of a standard error of the clean estimate.
  EXPECT_NEAR(b.k_d_per_m, a.k_d_per_m, 0.1 * a.k_d_stderr_per_m);
  EXPECT_NEAR(b.k_m_per_m, a.k_m_per_m, 0.1 * a.k_m_stderr_per_m);
  // Without rejection the outlier pulls the fit and inflates the residuals.
  BallisticOptions keep_all;
  keep_all.reject_outliers = false;
  const BallisticEstimate c = EstimateBallistic(dirty.t, dirty.r, false, keep_all);
  EXPECT_EQ(c.outliers, 0u);
  EXPECT_GT(c.rms_residual_m, 5 * a.rms_residual_m);
}

TEST(Ballistic, NoiseEstimateAndResidualsMatchTheJitter) {
  const Data d = AddNoise(Simulate(Flight{}), 5e-5, 5, false);
  const BallisticEstimate b = EstimateBallistic(d.t, d.r, false);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_NEAR(b.noise_m, 5e-5, 0.5e-5);
  EXPECT_NEAR(b.rms_residual_m, 5e-5, 0.3e-5);
  EXPECT_TRUE(b.model_follows);
}

TEST(Ballistic, FlagsATrackThePointMassCannotFollow) {
  // Drag that doubles along the flight (as lift and induced drag do when the angle of attack
  // grows): the residuals stand far above the noise.
  Flight f;
  f.duration_s = 0.5;
  const Data base = Simulate(f);
  f.k_d = 0.5;
  const Data late = Simulate(f);
  Data d = base;
  for (std::size_t i = 0; i < d.r.size(); ++i) {
    const double w = static_cast<double>(i) / (d.r.size() - 1);
    d.r[i] = (1 - w * w) * base.r[i] + w * w * late.r[i];
  }
  d = AddNoise(d, 5e-5, 9, false);
  const BallisticEstimate b = EstimateBallistic(d.t, d.r, false);
  ASSERT_TRUE(b.valid) << b.note;
  EXPECT_FALSE(b.model_follows);
  EXPECT_GT(b.rms_residual_m, 2 * b.noise_m);
  EXPECT_NE(b.note.find("does not follow"), std::string::npos) << b.note;
}

// Replicas of one flight with fresh noise: the 95 % intervals k +- 1.96 SE cover the truth in
// about 95 % of them (binomial spread for 200 replicas: +-0.015; blocks of 3-D replicas with
// other seeds gave 0.89-0.97 for k_D, z-score rms 1.00-1.13), and the standard errors are the size
// the noise allows (not inflated).
void CheckCoverage(const Flight& f, bool has_z, int replicas, double max_rel_se_d,
                   double max_rel_se_m) {
  const Data clean = Simulate(f);
  const double k_m_true = has_z ? ExpectedMagnus(f).k_m : f.k_m;
  int cover_d = 0, cover_m = 0;
  double se_d = 0, se_m = 0, z_mean = 0, z2 = 0;
  for (int k = 0; k < replicas; ++k) {
    const Data d = AddNoise(clean, 5e-5, (has_z ? 7000 : 1000) + k, has_z);
    const BallisticEstimate b = EstimateBallistic(d.t, d.r, has_z);
    ASSERT_TRUE(b.valid) << b.note;
    ASSERT_GT(b.k_d_stderr_per_m, 0);
    ASSERT_GT(b.k_m_stderr_per_m, 0);
    cover_d += std::abs(b.k_d_per_m - f.k_d) <= 1.96 * b.k_d_stderr_per_m;
    cover_m += std::abs(b.k_m_per_m - k_m_true) <= 1.96 * b.k_m_stderr_per_m;
    const double z = (b.k_d_per_m - f.k_d) / b.k_d_stderr_per_m;
    z_mean += z / replicas;
    z2 += z * z / replicas;
    se_d += b.k_d_stderr_per_m / replicas;
    se_m += b.k_m_stderr_per_m / replicas;
  }
  std::printf("k_D z-score mean %.3f rms %.3f\n", z_mean, std::sqrt(z2));
  const double frac_d = double(cover_d) / replicas, frac_m = double(cover_m) / replicas;
  std::printf(
      "coverage (%s, %d replicas): k_D %.3f (mean SE %.3g, %.2f %%), k_M %.3f (mean SE "
      "%.3g, %.2f %%)\n",
      has_z ? "3-D" : "2-D", replicas, frac_d, se_d, 100 * se_d / f.k_d, frac_m, se_m,
      100 * se_m / std::abs(k_m_true));
  EXPECT_GE(frac_d, 0.90);
  EXPECT_LE(frac_d, 0.985);
  EXPECT_GE(frac_m, 0.90);
  EXPECT_LE(frac_m, 0.985);
  EXPECT_LT(se_d / f.k_d, max_rel_se_d);
  EXPECT_LT(se_m / std::abs(k_m_true), max_rel_se_m);
}

TEST(Ballistic, IntervalsCoverTheTruthIn2D) {
  const auto start = std::chrono::steady_clock::now();
  // Measured mean SEs: k_D 0.0083 %, k_M 0.030 % of the truth; bounds 1.5 times that.
  CheckCoverage(Flight{}, false, 200, 1.25e-4, 4.5e-4);
  std::printf("%.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

TEST(Ballistic, IntervalsCoverTheTruthIn3D) {
  Flight f;
  f.planar = false;
  f.v0 = Eigen::Vector3d(10, 7, 2.5);
  f.axis = Eigen::Vector3d(0.3, 0.2, 1).normalized();
  f.k_m = 0.06;
  // Measured mean SEs: k_D 0.0096 %, k_M 0.04 % (k_M counts only the push across v0); bounds
  // 1.5 times that.
  CheckCoverage(f, true, 200, 1.5e-4, 6e-4);
}

TEST(Ballistic, BadInput) {
  BallisticOptions o;
  o.g_m_s2 = -1;
  try {
    o.Validate();
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "BallisticOptions.g_m_s2 = -1: must be finite and >= 0");
  }
  o = BallisticOptions();
  o.spin_axis_sign = 0.5;
  EXPECT_THROW(o.Validate(), InvalidArgument);
  o = BallisticOptions();
  o.max_iterations = 0;
  EXPECT_THROW(o.Validate(), InvalidArgument);
  EXPECT_THROW(EstimateBallistic({0, 1}, {Eigen::Vector3d::Zero()}, false), InvalidArgument);
  // Too short, and non-increasing times: not valid, with the reason, not an error.
  const BallisticEstimate s =
      EstimateBallistic({0, 1e-3, 2e-3}, {{0, 0, 0}, {1, 1, 0}, {2, 2, 0}}, false);
  EXPECT_FALSE(s.valid);
  EXPECT_NE(s.note.find("too few"), std::string::npos) << s.note;
  Data d = Simulate(Flight{});
  d.t[5] = d.t[4];
  const BallisticEstimate u = EstimateBallistic(d.t, d.r, false);
  EXPECT_FALSE(u.valid);
  EXPECT_FALSE(u.note.empty());
}

TEST(Ballistic, CoefficientConversion) {
  // Ruellia (thesis Table 4.1): m = 1.7 mg, R = 1.25 mm, d = 0.46 mm; C_D 0.301.
  const double area = EdgeOnArea(0.00125, 0.00046);
  EXPECT_DOUBLE_EQ(area, 2 * 0.00125 * 0.00046);
  const double k_d = 1.225 * 0.301 * area / (2 * 1.7e-6);
  EXPECT_NEAR(CoefficientFromBallistic(k_d, 1.7e-6, area, 1.225), 0.301, 1e-12);
  EXPECT_NEAR(CoefficientFromBallistic(-k_d, 1.7e-6, area, 1.225), -0.301, 1e-12);
}

}  // namespace
}  // namespace disc
