// discsim's figures (issue 4): a flight (thesis Figs 4.1-4.8) and a sweep (Figs 4.26-4.34).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "apps/common/plot.h"
#include "model/simulate.h"

namespace disc {

// What a flight's figures draw besides the flight: the replay of a fitted track (discsim fly
// --track K) adds the track's observed points, in the flight's coordinates.
struct FlightOverlay {
  struct Point {
    double t_s, x_m, y_m, z_m;
  };
  std::vector<Point> observed;  // empty: no observed points (see `note`)
  std::string observed_label = "observed";
  std::string note;       // one more title line, e.g. why the observed points are missing
  double ground_y_m = 0;  // the ground plane (y) drawn in the side view
};

// Side view, top view, 3-D path (equal axis scales), aerodynamic accelerations by force and
// component, alpha and phi over time. `flight.trajectory` must be sampled. The data file holds
// the trajectory (gnuplot index 0) and, with observed points, those (index 1). Returns the
// pictures drawn (none without gnuplot; the .dat and .gp files are written either way).
std::vector<std::string> PlotFlight(const FlightResult& flight, double mass_kg,
                                    const std::string& title, const std::string& prefix,
                                    const PlotOptions& opt, std::ostream& log,
                                    const FlightOverlay& overlay = {});

// Range maps over (phi0, beta0) at fixed spin and height, the range-maximising phi0 over
// (beta0, spin), range against phi0; from a finished or merged sweep file.
std::vector<std::string> PlotSweep(const std::string& sweep_csv, const std::string& prefix,
                                   const PlotOptions& opt, std::ostream& log);

}  // namespace disc
