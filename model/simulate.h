// One flight of the disc model: integration to the landing (first downward crossing of y = 0,
// MODEL.md §8), summary quantities and an optional sampled trajectory with every force.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "model/params.h"

namespace disc {

enum class IntegratorKind {
  kRungeKutta,  // embedded Dormand-Prince 5(4) with dense output (model/rk.h)
  kCvode,       // SUNDIALS CVODE (Adams, Newton), the reference
};
IntegratorKind ParseIntegrator(const std::string& name);  // "rk45" or "cvode"
std::string IntegratorName(IntegratorKind k);

struct IntegratorOptions {
  IntegratorKind kind = IntegratorKind::kRungeKutta;
  double rtol = 1e-8;
  double atol = 1e-10;
  double t_max_s = 10.0;    // MODEL.md §8: functional_solver integrates over [0, 10] s
  long max_steps = 200000;  // step budget of one flight
  void Validate() const;
};

// One trajectory sample, lab frame. Forces in newtons.
struct Sample {
  double t_s = 0;
  Eigen::Vector3d r, v;
  Eigen::Vector3d n;     // spin-axis direction (thesis forms: their L direction for the lift)
  double alpha_rad = 0;  // thesis forms: the state alpha; vector: geometric (MODEL.md §14.1)
  double phi_rad = 0;    // thesis forms: the state phi; vector: geometric azimuth in [0, 2π)
  Eigen::Vector3d lift, drag, magnus, gravity;
};

struct FlightResult {
  bool landed = false;
  std::string status = "ok";  // "ok", "no landing within t_max", or the integration error
  double flight_time_s = 0;   // landing time (or the last time reached when not landed)
  double range_m = 0;         // sqrt(x^2 + z^2) at landing (MODEL.md §8)
  double downrange_m = 0;     // along the launch azimuth
  double lateral_m = 0;       // perpendicular to it (z for azimuth 0)
  double apex_height_m = 0;
  double apex_time_s = 0;
  Eigen::Vector3d landing_velocity = Eigen::Vector3d::Zero();
  double landing_alpha_rad = 0, landing_phi_rad = 0;
  long steps = 0, rhs_evals = 0;
  std::vector<Sample> trajectory;  // filled only when sample times were requested
};

// Sampling request: explicit times (ascending), or every dt_s from 0 (dt_s > 0); the landing
// point is appended when the flight lands.
struct SampleRequest {
  std::vector<double> times_s;
  double dt_s = 0;
  bool include_landing = true;
};

// Simulates one flight. Invalid parameters throw InvalidArgument; an integration that fails
// (frame singularity of a thesis form, step budget) returns landed = false with `status` set when
// `throw_on_failure` is false, otherwise throws IntegrationError.
FlightResult Simulate(const FlightSpec& spec, const IntegratorOptions& opt,
                      const SampleRequest* samples = nullptr, bool throw_on_failure = false);

// Initial state in the layout of the formulation (model/dynamics.h), in the launch frame
// (launch azimuth 0); `normal` may be given only for the vector form.
Eigen::VectorXd InitialState(const FlightSpec& spec);

}  // namespace disc
