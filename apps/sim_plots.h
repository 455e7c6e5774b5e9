// discsim's figures (issue 4): a flight (thesis Figs 4.1-4.8) and a sweep (Figs 4.26-4.34).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "apps/common/plot.h"
#include "model/simulate.h"

namespace disc {

// Side view, top view, 3-D path, aerodynamic accelerations by force and component, alpha and
// phi over time. `flight.trajectory` must be sampled. Returns the pictures drawn (none without
// gnuplot; the .dat and .gp files are written either way).
std::vector<std::string> PlotFlight(const FlightResult& flight, double mass_kg,
                                    const std::string& title, const std::string& prefix,
                                    const PlotOptions& opt, std::ostream& log);

// Range maps over (phi0, beta0) at fixed spin and height, the range-maximising phi0 over
// (beta0, spin), range against phi0; from a finished or merged sweep file.
std::vector<std::string> PlotSweep(const std::string& sweep_csv, const std::string& prefix,
                                   const PlotOptions& opt, std::ostream& log);

}  // namespace disc
