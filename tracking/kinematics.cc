#include "tracking/kinematics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/robust.h"
#include "core/units.h"

namespace disc {

void KinematicsOptions::Validate() const {
  if (window != 0 && window < 5) {
    throw TrackingOptionError("KinematicsOptions.window = " + std::to_string(window) +
                              ": must be 0 (automatic) or >= 5");
  }
  if (!(std::isfinite(g_m_s2) && g_m_s2 >= 0)) {
    throw TrackingOptionError("KinematicsOptions.g_m_s2 = " + std::to_string(g_m_s2) +
                              ": must be finite and >= 0");
  }
}

namespace {
std::vector<double> PolyFit(const std::vector<double>& t, const std::vector<double>& v, double t0,
                            int degree) {
  const Eigen::VectorXd c = FitPolynomial(t, v, degree, t0, {0, 4}).c;
  return std::vector<double>(c.data(), c.data() + c.size());
}
}  // namespace

Kinematics EstimateKinematics(const std::vector<double>& t, const std::vector<double>& x,
                              const std::vector<double>& y, const KinematicsOptions& options) {
  options.Validate();
  if (t.size() != x.size() || t.size() != y.size()) {
    throw TrackingOptionError("EstimateKinematics: t, x and y differ in length");
  }
  const int n = static_cast<int>(t.size());
  if (n < 5) {
    throw TrackingOptionError("EstimateKinematics: " + std::to_string(n) +
                              " points; need at least 5");
  }
  Kinematics k;
  k.points = n;
  // Longer windows cut the noise of the acceleration as w^-2.5; four windows still give a spread.
  int w = options.window > 0 ? options.window : std::max(9, n / 4);
  w = std::min(w, n);
  k.window = w;
  const double g = options.g_m_s2;
  std::vector<double> kd, km;
  for (int start = 0; start + w <= n; start += w) {
    std::vector<double> tw(t.begin() + start, t.begin() + start + w);
    std::vector<double> xw(x.begin() + start, x.begin() + start + w);
    std::vector<double> yw(y.begin() + start, y.begin() + start + w);
    double t0 = 0;
    for (double v : tw) t0 += v;
    t0 /= w;
    const std::vector<double> cx = PolyFit(tw, xw, t0, 2), cy = PolyFit(tw, yw, t0, 2);
    const double vx = cx[1], vy = cy[1];
    const double ax = 2 * cx[2], ay = 2 * cy[2] + g;  // gravity removed
    const double v2 = vx * vx + vy * vy;
    if (!(v2 > 0)) continue;
    const double speed = std::sqrt(v2);
    const double ux = vx / speed, uy = vy / speed;
    kd.push_back(-(ax * ux + ay * uy) / v2);
    km.push_back((ax * -uy + ay * ux) / v2);
    if (start == 0) {
      const double dt = t.front() - t0;
      k.launch_vx_m_s = cx[1] + 2 * cx[2] * dt;
      k.launch_vy_m_s = cy[1] + 2 * cy[2] * dt;
      k.launch_speed_m_s = std::hypot(k.launch_vx_m_s, k.launch_vy_m_s);
      k.launch_angle_deg = std::atan2(k.launch_vy_m_s, k.launch_vx_m_s) * kRadToDeg;
    }
  }
  k.windows = static_cast<int>(kd.size());
  auto mean_se = [](const std::vector<double>& v) {
    Estimate e;
    if (v.empty()) return e;
    double m = 0;
    for (double a : v) m += a;
    m /= static_cast<double>(v.size());
    e.value = m;
    e.valid = true;
    if (v.size() < 2) {
      e.se = std::numeric_limits<double>::quiet_NaN();
    } else {
      double s = 0;
      for (double a : v) s += (a - m) * (a - m);
      e.se = std::sqrt(s / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
    }
    return e;
  };
  k.k_d_per_m = mean_se(kd);
  k.k_m_per_m = mean_se(km);
  return k;
}

}  // namespace disc
