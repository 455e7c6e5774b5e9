// The coefficient file: the hand-off from discfit to discsim (--coefficients). One JSON object:
//
// {
//   "format": "discflight-coefficients", "format_version": 1,
//   "coefficients": {
//     "c_d": {"value": 0.30, "stderr": 0.01, "fitted": true, "identifiable": true,
//             "reliable": true, "ci95": [0.28, 0.32], "note": ""},
//     "c_m": {...}, "e": {...}
//   },
//   "disc": {"mass_kg": ..., "radius_m": ..., "thickness_m": ..., "spin_hz": ...},
//   "air":  {"rho_kg_m3": ..., "g_m_s2": ...},
//   "model": "vector",
//   "converged": true,
//   ...any further members (tracks, covariance, options, provenance) are kept as they are
// }
//
// "stderr" is null for a fixed or not-identifiable coefficient. Keys: apps/common/json_keys.h;
// the reader also accepts the "C_D" and "C_M" that earlier versions wrote.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "model/params.h"

namespace disc {

struct CoefficientEntry {
  double value = 0;
  double std_error = -1;  // < 0: not available (fixed, or not identifiable)
  bool fitted = false;
  bool identifiable = true;
  bool reliable = true;  // false: the model did not follow the data (see note)
  // The 95 % interval as the fit reported it (it respects the coefficient's bounds); without
  // it, value +- 1.96 stderr.
  bool has_ci95 = false;
  double ci95_low = 0, ci95_high = 0;
  std::string note;  // why not identifiable or not reliable, or where a fixed value came from
};

struct CoefficientFile {
  CoefficientEntry c_d, c_m, e;
  bool has_disc = false;
  DiscParams disc;
  bool has_air = false;
  AirParams air;
  std::string model = "vector";
  bool converged = true;
  nlohmann::json extra = nlohmann::json::object();  // tracks, covariance, provenance, ...

  Coefficients Values() const { return {c_d.value, c_m.value, e.value}; }
};

nlohmann::json ToJson(const CoefficientFile& f);
// Throws InputError(path, 0, ...) naming the member that is missing or wrong.
CoefficientFile FromJson(const nlohmann::json& j, const std::string& path);

// The text of a coefficient file; `path` names it in messages. Every fault is an InputError.
CoefficientFile ParseCoefficientFile(const std::string& text, const std::string& path);
CoefficientFile ReadCoefficientFile(const std::string& path);
void WriteCoefficientFile(const std::string& path, const CoefficientFile& f);  // atomic

}  // namespace disc
