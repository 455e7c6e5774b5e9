// The point-mass least-squares problem inside EstimateBallistic (ballistic/ballistic.h), declared
// so that tests can check its Jacobian. Private to the ballistic module: not part of its
// interface.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "ballistic/ballistic.h"

namespace disc {
namespace ballistic_internal {

// The point-mass model of ballistic.h, integrated with fixed-step RK4 between the observation
// times. Parameters: r0 (dims), v0 (dims), k_D and the Magnus vector w = k_M m (in 2-D its z
// component, k_M itself). The push s |v| (w x v) is linear in w, where k_M and two angles of m
// would make a curved valley (k_M against the tilt of m towards v) that stalls Gauss-Newton;
// k_M = |w| and m = w / |w| are read off after the fit. Holds references to t and r.
class PointMassProblem {
 public:
  PointMassProblem(const std::vector<double>& t, const std::vector<Eigen::Vector3d>& r, int dims,
                   const BallisticOptions& o);

  int NumParams() const { return dims_ == 3 ? 10 : 6; }
  int KdIndex() const { return 2 * dims_; }
  int WIndex() const { return 2 * dims_ + 1; }  // w (3-D) or k_M (2-D)
  // One flag per observation: 0 drops the point from the residuals and the Jacobian rows.
  std::vector<char>& keep() { return keep_; }
  std::size_t NumKept() const;

  Eigen::Vector3d MagnusVector(const Eigen::VectorXd& p) const;
  void Unpack(const Eigen::VectorXd& p, Eigen::Vector3d* r0, Eigen::Vector3d* v0) const;

  // Positions and speeds at every observation time (kept or not); speed may be null.
  void Predict(const Eigen::VectorXd& p, std::vector<Eigen::Vector3d>* pos,
               std::vector<double>* speed) const;
  // Residuals (model - data) of the kept points, dims per point.
  Eigen::VectorXd Residuals(const Eigen::VectorXd& p) const;
  // d Residuals / d p (rows as in Residuals, NumParams() columns): the exact derivative of the
  // RK4 map Residuals computes, not of the ODE.
  Eigen::MatrixXd Jacobian(const Eigen::VectorXd& p) const;

 private:
  // kCols: 0, or the sensitivity columns carried (ballistic.cc).
  template <int kCols>
  void Integrate(const Eigen::VectorXd& p, std::vector<Eigen::Vector3d>* pos,
                 std::vector<double>* speed, Eigen::MatrixXd* jac) const;

  const std::vector<double>& t_;
  const std::vector<Eigen::Vector3d>& r_;
  int dims_;
  double g_, s_;
  std::vector<char> keep_;
};

}  // namespace ballistic_internal
}  // namespace disc
