#include "model/params.h"

#include <Eigen/Geometry>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/format.h"

namespace disc {
namespace {

void Require(bool ok, const char* strct, const char* field, double value, const char* rule) {
  if (!ok) {
    throw InvalidArgument(std::string(strct) + "." + field + " = " + FormatSig(value, 10) + ": " +
                          rule);
  }
}

void Positive(const char* s, const char* f, double v) {
  Require(std::isfinite(v) && v > 0, s, f, v, "must be a finite number > 0");
}

void Finite(const char* s, const char* f, double v) {
  Require(std::isfinite(v), s, f, v, "must be a finite number");
}

}  // namespace

Formulation ParseFormulation(const std::string& name) {
  if (name == "thesis") return Formulation::kThesis;
  if (name == "thesis-atan2") return Formulation::kThesisAtan2;
  if (name == "vector") return Formulation::kVector;
  throw InvalidArgument("unknown model '" + name + "': expected thesis, thesis-atan2 or vector");
}

std::string FormulationName(Formulation f) {
  switch (f) {
    case Formulation::kThesis:
      return "thesis";
    case Formulation::kThesisAtan2:
      return "thesis-atan2";
    case Formulation::kVector:
      return "vector";
  }
  return "?";
}

void DiscParams::Validate() const {
  Positive("DiscParams", "mass_kg", mass_kg);
  Positive("DiscParams", "radius_m", radius_m);
  Positive("DiscParams", "thickness_m", thickness_m);
  // MODEL.md §14.2: f = 0 has no gyroscopic limit (dn/dt = τ/|L|), in every formulation.
  Positive("DiscParams", "spin_hz", spin_hz);
}

void Coefficients::Validate() const {
  Require(std::isfinite(c_d) && c_d >= 0, "Coefficients", "c_d", c_d, "must be finite and >= 0");
  Finite("Coefficients", "c_m", c_m);
  Require(std::isfinite(e) && e > 0 && e <= 1, "Coefficients", "e", e, "must lie in (0, 1]");
}

void AirParams::Validate() const {
  Require(std::isfinite(rho_kg_m3) && rho_kg_m3 >= 0, "AirParams", "rho_kg_m3", rho_kg_m3,
          "must be finite and >= 0");
  Finite("AirParams", "g_m_s2", g_m_s2);
}

void LaunchParams::Validate() const {
  Require(std::isfinite(speed_m_s) && speed_m_s >= 0, "LaunchParams", "speed_m_s", speed_m_s,
          "must be finite and >= 0");
  Require(std::isfinite(beta_rad) && std::abs(beta_rad) <= kPi / 2 + 1e-12, "LaunchParams",
          "beta_rad", beta_rad, "must lie in [-90, 90] degrees");
  Finite("LaunchParams", "azimuth_rad", azimuth_rad);
  Require(std::isfinite(height_m) && height_m >= 0, "LaunchParams", "height_m", height_m,
          "must be finite and >= 0 (the ground is y = 0)");
  Finite("LaunchParams", "alpha0_rad", alpha0_rad);
  Finite("LaunchParams", "phi0_rad", phi0_rad);
  if (use_normal) {
    const double n = normal.norm();
    Require(std::isfinite(n) && n > 1e-12, "LaunchParams", "normal", n,
            "norm must be finite and > 0");
  }
}

void FlightSpec::Validate() const {
  model.Validate();
  launch.Validate();
  if (formulation != Formulation::kVector && launch.use_normal) {
    throw InvalidArgument(
        "LaunchParams.normal: the thesis formulations take (alpha0, phi0), not a normal vector");
  }
}

std::vector<std::string> PresetNames() { return {"coaster", "ruellia", "ruellia-notebook"}; }

FlightSpec Preset(const std::string& name) {
  FlightSpec s;
  s.launch = LaunchParams{};  // V0 10 m/s, beta 40°, h 1 m, alpha0 0.1°, phi0 270° (MODEL.md §7)
  if (name == "coaster") {
    // MODEL.md §3 and §9 column (A): Table 4.1 as the code ran it.
    s.model.disc = {0.0059, 0.053, 0.0017, 7.0};
    s.model.coef = {0.301, 0.0351, 0.5};
  } else if (name == "ruellia") {
    // Thesis Table 4.3 means.
    s.model.disc = {1.7e-6, 0.00125, 0.00046, 1040.0};
    s.model.coef = {0.301, 0.035, 0.5};
  } else if (name == "ruellia-notebook") {
    // MODEL.md §3/§10: the constants of functional_solver.nb behind the thesis's seed results.
    s.model.disc = {1.7e-6, 0.00125, 0.00025, 1250.0};
    s.model.coef = {0.301, 0.0351, 0.5};
  } else {
    throw InvalidArgument("unknown preset '" + name +
                          "': expected coaster, ruellia or ruellia-notebook");
  }
  return s;
}

namespace {
void VAlignedAxes(const Eigen::Vector3d& v, const Eigen::Vector3d& heading, Eigen::Vector3d* e1,
                  Eigen::Vector3d* e2, Eigen::Vector3d* e3) {
  const double speed = v.norm();
  if (!(speed > 0)) throw InvalidArgument("V-aligned axes need a non-zero velocity");
  *e1 = v / speed;
  const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
  Eigen::Vector3d c = y.cross(*e1);
  const double horizontal = std::hypot(v.x(), v.z());
  if (horizontal < 1e-12 * speed) {  // MODEL.md §14.1: vertical velocity, use the heading
    Eigen::Vector3d h(heading.x(), 0.0, heading.z());
    if (h.norm() == 0) h = Eigen::Vector3d::UnitX();
    c = y.cross(h.normalized());
  }
  *e3 = c.normalized();
  *e2 = e3->cross(*e1);
}
}  // namespace

Eigen::Vector3d NormalFromAngles(const Eigen::Vector3d& v, double alpha, double phi,
                                 const Eigen::Vector3d& heading) {
  Eigen::Vector3d e1, e2, e3;
  VAlignedAxes(v, heading, &e1, &e2, &e3);
  return std::sin(alpha) * e1 + std::cos(alpha) * (std::cos(phi) * e2 + std::sin(phi) * e3);
}

void AnglesFromNormal(const Eigen::Vector3d& v, const Eigen::Vector3d& n, double* alpha,
                      double* phi, const Eigen::Vector3d& heading) {
  Eigen::Vector3d e1, e2, e3;
  VAlignedAxes(v, heading, &e1, &e2, &e3);
  const Eigen::Vector3d u = n.normalized();
  *alpha = std::atan2(u.dot(e1), std::hypot(u.dot(e2), u.dot(e3)));
  double p = std::atan2(u.dot(e3), u.dot(e2));
  if (p < 0) p += 2 * kPi;
  *phi = p;
}

}  // namespace disc
