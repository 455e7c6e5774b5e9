#include "model/params.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "model/simulate.h"

namespace disc {
namespace {

void ExpectInvalid(const FlightSpec& s, const std::string& needle) {
  try {
    s.Validate();
    ADD_FAILURE() << "no error for " << needle;
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Params, BadValuesNameTheField) {
  FlightSpec s = Preset("ruellia");
  s.model.disc.mass_kg = -1;
  ExpectInvalid(s, "DiscParams.mass_kg = -1: must be");
  s = Preset("ruellia");
  s.model.disc.radius_m = 0;
  ExpectInvalid(s, "radius_m");
  s = Preset("ruellia");
  s.model.disc.thickness_m = std::nan("");
  ExpectInvalid(s, "thickness_m");
  s = Preset("ruellia");
  s.model.disc.spin_hz = 0;
  ExpectInvalid(s, "spin_hz");
  s = Preset("ruellia");
  s.model.coef.e = 1.5;
  ExpectInvalid(s, "Coefficients.e");
  s = Preset("ruellia");
  s.launch.height_m = -0.1;
  ExpectInvalid(s, "height_m");
}

TEST(Params, PresetsAndNames) {
  EXPECT_THROW(Preset("frisbee"), InvalidArgument);
  EXPECT_THROW(ParseFormulation("thesis2"), InvalidArgument);
  EXPECT_EQ(FormulationName(ParseFormulation("thesis-atan2")), "thesis-atan2");
  const FlightSpec c = Preset("coaster");
  EXPECT_EQ(c.model.coef.c_d, 0.301);
  EXPECT_EQ(c.model.coef.c_m, 0.0351);
  EXPECT_EQ(c.model.coef.e, 0.5);
  EXPECT_EQ(c.model.disc.spin_hz, 7.0);
  EXPECT_EQ(Preset("ruellia-notebook").model.disc.thickness_m, 0.00025);
}

TEST(Params, AnglesRoundTripAndMatchThesisAtPlanarVelocity) {
  const Eigen::Vector3d v(3, 4, 0);
  const double alpha = 0.3, phi = 4.0;
  const Eigen::Vector3d n = NormalFromAngles(v, alpha, phi);
  EXPECT_NEAR(n.norm(), 1, 1e-15);
  double a2, p2;
  AnglesFromNormal(v, n, &a2, &p2);
  EXPECT_NEAR(a2, alpha, 1e-14);
  EXPECT_NEAR(p2, phi, 1e-14);
  // Backspin (phi = 270°) moving along +x: n is close to +z (MODEL.md §2).
  const Eigen::Vector3d b = NormalFromAngles(Eigen::Vector3d(1, 0, 0), 0.0, 270 * kDegToRad);
  EXPECT_NEAR(b.z(), 1.0, 1e-15);
}

}  // namespace
}  // namespace disc
