#include "fitting/fit.h"

#include <gtest/gtest.h>

#include <cmath>

#include "fitting/synthetic.h"
#include "model/params.h"

namespace disc {
namespace {

FlightSpec SeedSpec(double speed, double beta_deg) {
  FlightSpec s = Preset("ruellia");
  s.launch.speed_m_s = speed;
  s.launch.beta_rad = beta_deg * kDegToRad;
  s.launch.alpha0_rad = 0.0;
  s.launch.phi0_rad = 270.0 * kDegToRad;
  return s;
}

FitOptions SeedOptions() {
  FitOptions o;
  const FlightSpec p = Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  o.start = p.model.coef;
  return o;
}

TEST(Fit, RecoversPlanarSeed) {
  const FlightSpec spec = SeedSpec(12.0, 42.0);
  SyntheticTrackOptions so;
  so.seed = 7;
  const Track t = MakeSyntheticTrack(spec, so, "synthetic");
  FitOptions o = SeedOptions();
  const FitResult r = FitTracks({t}, o);
  EXPECT_TRUE(r.converged) << r.termination;
  EXPECT_NEAR(r.c_d.value, 0.301, 4 * r.c_d.std_error);
  EXPECT_NEAR(r.c_m.value, 0.035, 4 * r.c_m.std_error);
  EXPECT_FALSE(r.e.identifiable);
  std::printf("C_D %g +- %g  C_M %g +- %g  e %s  rms %g  ball %g %g  iters %d time %g\n",
              r.c_d.value, r.c_d.std_error, r.c_m.value, r.c_m.std_error, r.e.note.c_str(),
              r.rms_residual_m, r.ballistic.c_d, r.ballistic.c_m, r.iterations, r.solve_time_s);
}

}  // namespace
}  // namespace disc
