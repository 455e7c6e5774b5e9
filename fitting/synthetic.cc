#include "fitting/synthetic.h"

#include <cmath>
#include <random>

#include "core/error.h"
#include "model/simulate.h"

namespace disc {

void SyntheticTrackOptions::Validate() const {
  auto need = [](bool ok, const std::string& field, double v, const std::string& rule) {
    if (!ok) {
      throw InvalidArgument("SyntheticTrackOptions." + field + " = " + std::to_string(v) + ": " +
                            rule);
    }
  };
  need(fps > 0 && std::isfinite(fps), "fps", fps, "must be > 0");
  need(duration_s > 0 && std::isfinite(duration_s), "duration_s", duration_s, "must be > 0");
  need(noise_m >= 0 && std::isfinite(noise_m), "noise_m", noise_m, "must be >= 0");
  need(outlier_fraction >= 0 && outlier_fraction < 1, "outlier_fraction", outlier_fraction,
       "must be in [0, 1)");
  need(outlier_m >= 0, "outlier_m", outlier_m, "must be >= 0");
}

Track MakeSyntheticTrack(const FlightSpec& spec, const SyntheticTrackOptions& o,
                         const std::string& name) {
  o.Validate();
  const long n = static_cast<long>(std::floor(o.duration_s * o.fps + 1e-9)) + 1;
  SampleRequest req;
  req.include_landing = false;
  for (long i = 0; i < n; ++i) req.times_s.push_back(i / o.fps);
  IntegratorOptions io;
  io.rtol = 1e-11;
  io.atol = 1e-13;
  io.t_max_s = req.times_s.back() + 1.0 / o.fps;
  const FlightResult fr = Simulate(spec, io, &req, true);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0.0, o.noise_m);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Track t;
  t.name = name;
  t.has_z = o.has_z;
  t.spin_hz = spec.model.disc.spin_hz;
  t.spin_source = "simulation";
  const Eigen::Vector3d origin = fr.trajectory.front().r;
  for (const Sample& s : fr.trajectory) {
    if (s.t_s > req.times_s.back() + 1e-12) break;  // never the landing point
    Eigen::Vector3d r = s.r - origin;
    for (int d = 0; d < 3; ++d) r[d] += noise(rng);
    if (o.outlier_fraction > 0 && unit(rng) < o.outlier_fraction) {
      for (int d = 0; d < 3; ++d) r[d] += o.outlier_m * (2.0 * unit(rng) - 1.0);
    }
    if (!o.has_z) r.z() = 0;
    t.t_s.push_back(s.t_s);
    t.r_m.push_back(r);
  }
  return t;
}

}  // namespace disc
