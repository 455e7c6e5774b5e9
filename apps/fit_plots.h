// discfit's figures (issue 4): observed against fitted path per track, residuals over time, and
// the correlation of the fitted coefficients.
#pragma once

#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/common/plot.h"
#include "apps/common/track_csv.h"

namespace disc {

// `fit`: the coefficient JSON as discfit writes it (uses coefficients, tracks[].file and
// correlation); `residuals`: one table per track with t_s, x_obs_m, y_obs_m[, z_obs_m],
// x_pred_m, ..., x_res_m, ... (the residual CSV columns). Returns the pictures drawn (none without
// gnuplot; the .dat and .gp files are written either way).
std::vector<std::string> PlotFit(const nlohmann::json& fit,
                                 const std::vector<TrackTable>& residuals,
                                 const std::string& prefix, const PlotOptions& opt,
                                 std::ostream& log);

}  // namespace disc
