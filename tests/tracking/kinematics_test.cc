#include "tracking/kinematics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "model/params.h"
#include "model/simulate.h"

namespace disc {
namespace {

TEST(Kinematics, VacuumParabolaHasNoDragOrMagnus) {
  std::vector<double> t, x, y;
  for (int i = 0; i < 200; ++i) {
    const double ts = i / 1000.0;
    t.push_back(ts);
    x.push_back(0.1 + 3.0 * ts);
    y.push_back(0.2 + 4.0 * ts - 0.5 * 9.81 * ts * ts);
  }
  const Kinematics k = EstimateKinematics(t, x, y, {});
  EXPECT_NEAR(k.launch_speed_m_s, 5.0, 1e-9);
  EXPECT_NEAR(k.launch_angle_deg, std::atan2(4.0, 3.0) * 180 / std::acos(-1.0), 1e-7);
  EXPECT_NEAR(k.k_d_per_m.value, 0, 1e-9);
  EXPECT_NEAR(k.k_m_per_m.value, 0, 1e-9);
  EXPECT_EQ(k.windows, 4);
}

TEST(Kinematics, PerpendicularPushIsPositiveToTheLeft) {
  // Uniform circular motion counter-clockwise at speed V, radius R: a = V^2 / R to the left.
  std::vector<double> t, x, y;
  const double V = 2.0, R = 0.5;
  for (int i = 0; i < 120; ++i) {
    const double ts = i / 2000.0, th = V / R * ts;
    t.push_back(ts);
    x.push_back(R * std::sin(th));
    y.push_back(R * (1 - std::cos(th)));
  }
  KinematicsOptions o;
  o.g_m_s2 = 0;
  o.window = 15;  // 0.03 rad of arc: the quadratic's bias on a circle stays below 1e-5 relative
  const Kinematics k = EstimateKinematics(t, x, y, o);
  EXPECT_NEAR(k.k_m_per_m.value, 1.0 / R, 1e-4);
  EXPECT_NEAR(k.k_d_per_m.value, 0, 1e-4);
}

TEST(Kinematics, DragOfASimulatedSeedMatchesTheModelForce) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 6;
  SampleRequest req;
  for (int i = 0; i <= 400; ++i) req.times_s.push_back(i / 4000.0);
  req.include_landing = false;
  const FlightResult r = Simulate(spec, IntegratorOptions{}, &req, true);
  std::vector<double> t, x, y;
  double k_true = 0;
  for (const Sample& s : r.trajectory) {
    t.push_back(s.t_s);
    x.push_back(s.r.x());
    y.push_back(s.r.y());
    const double v2 = s.v.squaredNorm();
    k_true += -s.drag.dot(s.v.normalized()) / (spec.model.disc.mass_kg * v2);
  }
  k_true /= static_cast<double>(r.trajectory.size());
  const Kinematics k = EstimateKinematics(t, x, y, {});
  EXPECT_NEAR(k.k_d_per_m.value / k_true, 1.0, 0.01) << k.k_d_per_m.value << " vs " << k_true;
  EXPECT_NEAR(k.launch_speed_m_s, 6.0, 0.01);
}

TEST(Kinematics, RejectsTooFewPointsAndBadWindow) {
  std::vector<double> t = {0, 1, 2, 3}, x = t, y = t;
  EXPECT_THROW(EstimateKinematics(t, x, y, {}), TrackingOptionError);
  KinematicsOptions o;
  o.window = 3;
  EXPECT_THROW(o.Validate(), TrackingOptionError);
}

}  // namespace
}  // namespace disc
