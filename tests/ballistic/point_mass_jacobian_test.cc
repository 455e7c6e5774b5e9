// The point-mass problem inside EstimateBallistic (ballistic/ballistic_internal.h): its Jacobian,
// the derivative of the RK4 map carried through each stage, against central differences of its
// own residuals, in 2-D and in 3-D, with some points dropped.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "ballistic/ballistic.h"
#include "ballistic/ballistic_internal.h"

namespace disc {
namespace {

using ballistic_internal::PointMassProblem;

// Largest |analytic - central difference| of a column relative to the column's largest entry,
// over all columns.
double WorstColumnError(const PointMassProblem& prob, const Eigen::VectorXd& p) {
  const Eigen::MatrixXd jac = prob.Jacobian(p);
  EXPECT_EQ(jac.rows(), prob.Residuals(p).size());
  EXPECT_EQ(jac.cols(), prob.NumParams());
  double worst = 0;
  for (Eigen::Index j = 0; j < p.size(); ++j) {
    const double h = 1e-5 * std::max(std::abs(p[j]), 0.1);
    Eigen::VectorXd hi = p, lo = p;
    hi[j] += h;
    lo[j] -= h;
    const Eigen::VectorXd fd = (prob.Residuals(hi) - prob.Residuals(lo)) / (hi[j] - lo[j]);
    const double scale = fd.cwiseAbs().maxCoeff();
    EXPECT_GT(scale, 0) << "column " << j;
    worst = std::max(worst, (jac.col(j) - fd).cwiseAbs().maxCoeff() / scale);
  }
  return worst;
}

// Observation times at 240 fps from t = 0.7 s (several RK4 steps per interval, the step set by
// k and the speed, not the 1 ms cap) with a few points dropped, so that the Jacobian's rows must
// follow the kept points as the residuals do. The data positions do not enter the Jacobian.
struct Times {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> r;
  Times() {
    for (int i = 0; i < 90; ++i) {
      t.push_back(0.7 + i / 240.0);
      r.push_back(Eigen::Vector3d(0.3 * i, 0.01 * i, -0.02 * i));
    }
  }
  void Drop(PointMassProblem* prob) const {
    for (int i : {0, 7, 8, 50, 89}) prob->keep()[i] = 0;
  }
};

// Tolerance 1e-6: central differences at steps 1e-5 of each parameter's size carry a truncation
// error of about (1e-5)^2 = 1e-10 of the derivative and a rounding error of about 1e-14 m
// (accumulated over the integration) / 1e-5 = 1e-9; measured 1.3e-9 at most. A wrong term of the
// sensitivities shows far above: without the v v^T / |v| part of da/dv 0.7, with the sign of
// da/dw flipped 2.
constexpr double kTolerance = 1e-6;

TEST(PointMassJacobian, MatchesCentralDifferencesIn2D) {
  const Times s;
  for (double sign : {1.0, -1.0}) {
    BallisticOptions o;
    o.spin_axis_sign = sign;
    PointMassProblem prob(s.t, s.r, 2, o);
    s.Drop(&prob);
    ASSERT_EQ(prob.NumParams(), 6);
    Eigen::VectorXd p(6);
    p << 0.1, 1.5, 14.0, 9.0, 0.6, 0.25;  // r0, v0, k_D, k_M
    EXPECT_LT(WorstColumnError(prob, p), kTolerance) << "spin_axis_sign " << sign;
  }
}

TEST(PointMassJacobian, MatchesCentralDifferencesIn3D) {
  const Times s;
  PointMassProblem prob(s.t, s.r, 3, BallisticOptions{});
  s.Drop(&prob);
  ASSERT_EQ(prob.NumParams(), 10);
  Eigen::VectorXd p(10);
  p << 0.1, 1.5, -0.2, 14.0, 9.0, 2.0, 0.6, 0.05, -0.1, 0.25;  // r0, v0, k_D, w
  EXPECT_LT(WorstColumnError(prob, p), kTolerance);
}

}  // namespace
}  // namespace disc
