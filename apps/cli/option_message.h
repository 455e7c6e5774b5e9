// Restating a library's rule message for the option the value came from (no CLI11 here, so the
// app libraries can use it too). The model and the fitter name struct fields in SI units:
// "LaunchParams.beta_rad = 1.658062789: must lie in [-90, 90] degrees" (model/params.cc,
// fitting/fit.cc); the user typed `--beta 95` and should read "--beta 95: must lie in ...".
#pragma once

#include <cstdlib>
#include <string>

namespace disc::cli {

// Splits "Struct.field = value: rule". Returns false when `what` has another shape.
inline bool SplitFieldMessage(const std::string& what, std::string* field, double* value,
                              std::string* rule) {
  const auto eq = what.find(" = ");
  if (eq == std::string::npos || eq == 0) return false;
  const auto colon = what.find(": ", eq + 3);
  if (colon == std::string::npos) return false;
  const std::string f = what.substr(0, eq);
  if (f.find(' ') != std::string::npos || f.find('.') == std::string::npos) return false;
  const std::string v = what.substr(eq + 3, colon - eq - 3);
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0') return false;
  *field = f;
  *value = d;
  *rule = what.substr(colon + 2);
  return true;
}

// The rule in degrees when the option takes degrees: "(-pi/2, pi/2)" -> "(-90, 90) degrees".
inline std::string RuleInDegrees(std::string rule) {
  if (rule.find("pi/2") == std::string::npos) return rule;
  for (std::string::size_type p; (p = rule.find("pi/2")) != std::string::npos;) {
    rule.replace(p, 4, "90");
  }
  return rule + " degrees";
}

// "--beta-deg 95: must lie in [-90, 90] degrees".
inline std::string OptionMessage(const std::string& option, const std::string& value_as_typed,
                                 const std::string& rule, bool degrees) {
  return option + " " + value_as_typed + ": " + (degrees ? RuleInDegrees(rule) : rule);
}

}  // namespace disc::cli
