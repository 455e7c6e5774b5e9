// The ballistic route of the thesis (§3.1): velocity and acceleration from local polynomial fits
// of a track, the aerodynamic acceleration (gravity removed) split into the part along the
// velocity (drag) and across it (Magnus), the ballistic parameters k_D = a_par/V² and
// k_M = a_perp/V² (units 1/m), and their conversion to dimensionless coefficients with the mass
// and the edge-on area A = 2 r d: C = 2 m k / (ρ A). This ignores lift and induced drag (it holds
// at angle of attack 0) and is used as the automatic start of the shooting fit and reported beside
// it.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/robust.h"
#include "model/params.h"

namespace disc {

struct BallisticEstimate {
  bool valid = false;
  std::string note;                                   // why not valid, or remarks
  double k_d_per_m = 0, k_m_per_m = 0;                // medians over the windows
  double k_d_spread_per_m = 0, k_m_spread_per_m = 0;  // half the interquartile range
  double c_d = 0, c_m = 0;                            // converted with m and A = 2 r d
  double speed_m_s = 0;                               // mean speed over the windows
  int windows = 0;
  double noise_m = 0;  // robust residual scale of the position fits (tracking-noise estimate)
  Eigen::Vector3d r0 = Eigen::Vector3d::Zero(), v0 = Eigen::Vector3d::Zero();  // at t_s[0]
  // Spin-axis azimuth suggested by the direction of the acceleration across the velocity, read
  // as Magnus force with C_M > 0 (n ~ v × a_perp, MODEL.md §14.2 at alpha 0), in the V-aligned
  // axes at v0 (MODEL.md §14.1). Valid when the windows agree (circular mean resultant > 0.5).
  bool phi_valid = false;
  double phi_magnus_rad = 0;
};

// `spin_axis_sign`: +1 for backspin, -1 for topspin: k_M is counted positive along n × v with n
// the (alpha 0) spin axis of that sense, so a backspin lift-up Magnus force gives k_M > 0.
BallisticEstimate EstimateBallistic(const std::vector<double>& t_s,
                                    const std::vector<Eigen::Vector3d>& r_m, bool has_z,
                                    const DiscParams& disc, const AirParams& air,
                                    double spin_axis_sign);

}  // namespace disc
