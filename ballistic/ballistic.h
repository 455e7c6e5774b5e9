// The ballistic estimator of discflight (thesis §3.1), shared by tracking/ and fitting/:
//   k_D = a_parallel / |V|^2,  k_M = a_perp / |V|^2   (units 1/m),
// with a the aerodynamic acceleration (gravity removed), a_parallel = -(a . v_hat) (positive for
// drag) and a_perp the part across the velocity. It is estimated by a whole-track fit of a point
// mass with constant k_D and k_M (as PITCHf/x fits a baseball's flight):
//   dr/dt = v,  dv/dt = -g y_hat - k_D |v| v + s k_M |v| (m x v),
// where m is the unit axis of the Magnus push: z_hat (out of the camera plane) for a 2-D track,
// so that k_M > 0 is a push to the left of the velocity (counter-clockwise seen with y up, the
// lift of a backspinning seed flying to +x), and a fitted fixed unit axis for a 3-D track; s is
// `spin_axis_sign` (+1 backspin, -1 topspin). Fitted: r0, v0 (at t_s[0]), k_D, k_M (and m in
// 3-D), with outlying points rejected. Standard errors come from the Gauss-Newton covariance
// scaled by the residual variance. This ignores lift and induced drag (it holds at angle of
// attack 0). Lab frame: x downrange, y up, z lateral; metres and seconds. Eigen and core/ only.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

namespace disc {

struct BallisticOptions {
  double g_m_s2 = 9.81;
  double spin_axis_sign = 1.0;  // +1: k_M counted for backspin, -1: for topspin
  bool reject_outliers = true;  // drop points beyond 4 robust sigmas and refit
  int max_iterations = 50;
  void Validate() const;  // throws InvalidArgument naming the field
};

struct BallisticEstimate {
  bool valid = false;
  std::string note;  // why not valid, or remarks (outliers dropped, residuals above the noise)
  double k_d_per_m = 0, k_m_per_m = 0;
  double k_d_stderr_per_m = -1, k_m_stderr_per_m = -1;                         // < 0: not available
  Eigen::Vector3d r0 = Eigen::Vector3d::Zero(), v0 = Eigen::Vector3d::Zero();  // at t_s[0]
  // r0 and v0 of the robust cubic over the first 50 ms (at least 12 points) that starts the
  // point-mass fit: what the track itself shows at launch, whatever the model. They differ from
  // r0, v0 when the constant-k point mass does not follow the track (model_follows false).
  Eigen::Vector3d r0_polynomial = Eigen::Vector3d::Zero(), v0_polynomial = Eigen::Vector3d::Zero();
  double launch_speed_m_s = 0, launch_angle_deg = 0;  // |v0| and its elevation above +x
  double mean_speed_m_s = 0;                          // over the fitted points
  // Unit axis m of the Magnus push (z_hat in 2-D); the push is along m x v. In 3-D, (m, k_M)
  // and (-m, -k_M) are the same push: m is taken on the side of v0 x y_hat (the backspin lift
  // axis), so that k_M > 0 lifts, as in 2-D for a flight to +x.
  Eigen::Vector3d magnus_axis = Eigen::Vector3d::UnitZ();
  std::size_t points = 0, outliers = 0;
  double rms_residual_m = 0;  // per coordinate, over the points kept
  // Tracking-noise estimate from local polynomial fits (robust, per coordinate); the point-mass
  // model follows the data when rms_residual_m is not far above it.
  double noise_m = 0;
  bool model_follows = true;  // rms_residual_m <= 2 noise_m (or the noise is unknown)
};

// Throws InvalidArgument when the sizes differ; too few points (< 8) or a fit that fails give
// valid = false with the reason in `note`.
BallisticEstimate EstimateBallistic(const std::vector<double>& t_s,
                                    const std::vector<Eigen::Vector3d>& r_m, bool has_z,
                                    const BallisticOptions& options = {});

// Thesis eqs. 3.1-3.4: |F| = m k V², C = |F| / (½ ρ V² A), so C = 2 m k / (ρ A). The one place
// this conversion is written.
double CoefficientFromBallistic(double k_per_m, double mass_kg, double area_m2, double rho_kg_m3);
// The edge-on area A = 2 r d the ballistic route uses.
double EdgeOnArea(double radius_m, double thickness_m);

}  // namespace disc
