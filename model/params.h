// Parameters of the disc flight model (MODEL.md §3). SI units and radians unless a name says so.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/units.h"

namespace disc {

// The three formulations of MODEL.md §1 and §14.
enum class Formulation {
  kThesis,  // saved notebook code: L direction of eqs. 2.17-2.19 (batch sweeps, Figs 4.31-4.34)
  kThesisAtan2,  // earlier revision: lift L direction from atan2 angles (Table 4.2)
  kVector,       // frame-free form of MODEL.md §14 (state r, v, n); the default
};
Formulation ParseFormulation(const std::string& name);  // throws InvalidArgument
std::string FormulationName(Formulation f);

struct DiscParams {
  double mass_kg = 1.7e-6;
  double radius_m = 0.00125;
  double thickness_m = 0.00046;
  double spin_hz = 1040.0;  // constant spin rate f; ω = 2πf
  void Validate() const;    // throws InvalidArgument naming field, value and rule
};

struct Coefficients {
  double c_d = 0.301;  // base drag coefficient
  double c_m = 0.035;  // Magnus coefficient
  double e = 0.5;      // induced-drag efficiency, 0 < e <= 1
  void Validate() const;
};

struct AirParams {
  double rho_kg_m3 = 1.225;
  double g_m_s2 = 9.81;
  void Validate() const;
};

// Launch state (MODEL.md §7). The disc starts at (0, height, 0) moving at elevation beta in the
// vertical plane at azimuth `azimuth_rad` (rotation about +y from +x towards -z, right-handed).
// Orientation: (alpha0, phi0) in the V-aligned axes of MODEL.md §14.1, or an explicit spin axis.
struct LaunchParams {
  double speed_m_s = 10.0;
  double beta_rad = 40.0 * kDegToRad;
  double azimuth_rad = 0.0;
  double height_m = 1.0;
  double alpha0_rad = 0.1 * kDegToRad;
  double phi0_rad = 270.0 * kDegToRad;
  bool use_normal = false;  // when true, `normal` (lab frame) gives n(0)
  Eigen::Vector3d normal = Eigen::Vector3d(0, 0, 1);
  void Validate() const;
};

struct ModelParams {
  DiscParams disc;
  Coefficients coef;
  AirParams air;
  void Validate() const {
    disc.Validate();
    coef.Validate();
    air.Validate();
  }
};

struct FlightSpec {
  ModelParams model;
  LaunchParams launch;
  Formulation formulation = Formulation::kVector;
  void Validate() const;
};

// Presets of the issue: "coaster" (Table 4.1 as the code ran it), "ruellia" (Table 4.3 means),
// "ruellia-notebook" (constants the thesis's seed results used). Throws InvalidArgument if unknown.
FlightSpec Preset(const std::string& name);
std::vector<std::string> PresetNames();

// Spin axis n(0) from (alpha, phi) in the V-aligned axes of MODEL.md §14.1 at velocity v:
// e1 = v/|v|, e3 = unit(y × e1) (e3 = y × heading when v is vertical), e2 = e3 × e1,
// n = sin(alpha) e1 + cos(alpha) (cos(phi) e2 + sin(phi) e3).
Eigen::Vector3d NormalFromAngles(const Eigen::Vector3d& v, double alpha, double phi,
                                 const Eigen::Vector3d& heading = Eigen::Vector3d::UnitX());
// Inverse of NormalFromAngles: geometric (alpha, phi) of n at velocity v, phi in [0, 2π).
void AnglesFromNormal(const Eigen::Vector3d& v, const Eigen::Vector3d& n, double* alpha,
                      double* phi, const Eigen::Vector3d& heading = Eigen::Vector3d::UnitX());

}  // namespace disc
