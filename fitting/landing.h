// Where a fitted seed lands (issue 9, part 5): the fitted model flown from a track's own fitted
// launch state (r0, v0, spin axis n0 from alpha0/phi0, spin) to the ground, with a 95 % interval
// of the range from the covariance of the shared coefficients and that track's launch parameters
// (TrackFit::launch_covariance) by the delta method.
//
// Coordinates are the track's own (y up, gravity along -y); the ground is the plane y = ground_y.
// The landing is the first downward crossing of the ground after the first observation; the range
// is the horizontal distance from the launch point r0 to it, sqrt(dx² + dz²) as in the thesis
// (MODEL.md §8). Derivatives come from automatic differentiation (Ceres Jets) through the
// Dormand-Prince integrator of model/rk.h; the derivative of the landing time follows from the
// implicit function theorem at the crossing, dt*/dp = -(dy/dp) / vy.
#pragma once

#include <Eigen/Core>
#include <string>

#include "fitting/fit.h"

namespace disc {

// The launch-parameter vector of TrackFit::launch_covariance (kLaunchParameterNames order).
using LaunchVector = Eigen::Matrix<double, kNumLaunchParameters, 1>;
LaunchVector LaunchVectorOf(const Coefficients& coef, const TrackFit& track);

struct LandingEstimate {
  bool landed = false;
  std::string note;          // why there is no landing or no interval
  double ground_y_m = 0;     // the ground plane, track coordinates
  double flight_time_s = 0;  // from the first observation (t0) to the landing
  double range_m = 0;        // sqrt(dx² + dz²) from r0 to the landing point
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();   // landing point, track coordinates
  double range_stderr_m = -1;                          // < 0: no covariance given
  double range_ci95_low_m = 0, range_ci95_high_m = 0;  // range ± 1.96 stderr
  LaunchVector range_gradient = LaunchVector::Zero();  // d range / d parameter
};

// Flies the launch vector `p` with the options' formulation, morphology, air and integrator
// tolerances until the first downward crossing of y = ground_y_m, at most t_max_s after launch.
// With `covariance` (12 x 12, may be null or empty) the delta-method interval of the range is
// added. Does not throw on an integration failure or no landing: landed = false with a note.
LandingEstimate PredictLanding(const FitOptions& options, const LaunchVector& p, double ground_y_m,
                               const Eigen::MatrixXd* covariance, double t_max_s = 30.0);

}  // namespace disc
