// Launch state and ballistic coefficients of a track from local polynomial fits (thesis §3.1):
//   k_D = a_parallel / |V|^2,  k_M = a_perp / |V|^2,
// with a the acceleration with gravity removed (a + g y_hat), a_parallel = -(a . v_hat) (positive
// for drag) and a_perp = a . (z_hat x v_hat) (positive when the push is to the left of the
// velocity, counter-clockwise in the x-y plane seen with y up). Units: metres and seconds.
#pragma once

#include <vector>

namespace disc {

struct KinematicsOptions {
  int window = 0;  // points per fit window (>= 5); 0: automatic (n / 4, at least 9)
  double g_m_s2 = 9.81;
  void Validate() const;  // throws TrackingOptionError
};

struct Estimate {
  double value = 0, se = 0;  // se is NaN with fewer than two windows
  bool valid = false;
};

struct Kinematics {
  int points = 0;
  int window = 0;                                     // points per window used
  int windows = 0;                                    // independent (non-overlapping) windows
  double launch_speed_m_s = 0, launch_angle_deg = 0;  // at the first point
  double launch_vx_m_s = 0, launch_vy_m_s = 0;
  Estimate k_d_per_m, k_m_per_m;
};

// Quadratic fits in time over non-overlapping windows of the track; per window the velocity and
// acceleration at its mean time give one k_D and one k_M; the results are their means with the
// standard error of the mean. The launch state comes from a fit over the first window.
// Throws TrackingOptionError when the sizes differ or fewer than 5 points are given.
Kinematics EstimateKinematics(const std::vector<double>& t_s, const std::vector<double>& x_m,
                              const std::vector<double>& y_m, const KinematicsOptions& options);

}  // namespace disc
