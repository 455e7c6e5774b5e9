#include "apps/common/coefficients_json.h"

#include <cmath>
#include <fstream>
#include <iterator>

#include "apps/common/json_keys.h"
#include "core/atomic_output.h"
#include "core/error.h"
#include "model/params.h"

namespace disc {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "discflight-coefficients";

json EntryToJson(const CoefficientEntry& c) {
  json j;
  j["value"] = c.value;
  j["stderr"] = c.std_error >= 0 ? json(c.std_error) : json(nullptr);
  j["fitted"] = c.fitted;
  j["identifiable"] = c.identifiable;
  j["reliable"] = c.reliable;
  if (c.std_error >= 0 && c.identifiable) {
    if (c.has_ci95) {
      j["ci95"] = {c.ci95_low, c.ci95_high};
    } else {
      j["ci95"] = {c.value - 1.959963984540054 * c.std_error,
                   c.value + 1.959963984540054 * c.std_error};
    }
  }
  j["note"] = c.note;
  return j;
}

double Number(const json& j, const char* key, const std::string& where, const std::string& path) {
  if (!j.contains(key)) throw InputError(path, 0, "missing member " + where + "." + key);
  const json& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    throw InputError(path, 0, "member " + where + "." + key + " must be a finite number");
  }
  return v.get<double>();
}

CoefficientEntry EntryFromJson(const json& c, const std::string& name, const std::string& path) {
  const std::string where = "coefficients." + name;
  if (!c.is_object()) throw InputError(path, 0, "member " + where + " must be an object");
  CoefficientEntry e;
  e.value = Number(c, "value", where, path);
  if (c.contains("stderr") && !c.at("stderr").is_null())
    e.std_error = Number(c, "stderr", where, path);
  if (!c.contains("fitted") || !c.at("fitted").is_boolean()) {
    throw InputError(path, 0, "member " + where + ".fitted must be true or false");
  }
  e.fitted = c.at("fitted").get<bool>();
  if (c.contains("identifiable") && c.at("identifiable").is_boolean()) {
    e.identifiable = c.at("identifiable").get<bool>();
  }
  if (c.contains("reliable") && c.at("reliable").is_boolean()) {
    e.reliable = c.at("reliable").get<bool>();
  }
  if (c.contains("ci95") && c.at("ci95").is_array() && c.at("ci95").size() == 2 &&
      c.at("ci95")[0].is_number() && c.at("ci95")[1].is_number()) {
    e.has_ci95 = true;
    e.ci95_low = c.at("ci95")[0].get<double>();
    e.ci95_high = c.at("ci95")[1].get<double>();
  }
  if (c.contains("note") && c.at("note").is_string()) e.note = c.at("note").get<std::string>();
  return e;
}

// Runs a model rule check (Validate()) on values read from the file; its message names the struct
// field ("Coefficients.c_d = -1: ..."), restated here for the member of the file.
template <typename Check>
void CheckMembers(const std::string& path, Check check) {
  try {
    check();
  } catch (const InvalidArgument& e) {
    std::string msg = e.what();
    for (const auto& [from, to] :
         {std::pair<std::string, std::string>{"Coefficients.", "coefficients."},
          {"DiscParams.", "disc."},
          {"AirParams.", "air."}}) {
      if (msg.rfind(from, 0) == 0) msg = to + msg.substr(from.size());
    }
    throw InputError(path, 0, "member " + msg);
  }
}

}  // namespace

nlohmann::json ToJson(const CoefficientFile& f) {
  json j = f.extra.is_object() ? f.extra : json::object();
  j["format"] = kFormat;
  j["format_version"] = 1;
  j["coefficients"] = {{keys::kCD, EntryToJson(f.c_d)},
                       {keys::kCM, EntryToJson(f.c_m)},
                       {keys::kE, EntryToJson(f.e)}};
  if (f.has_disc) {
    j["disc"] = {{keys::kMass, f.disc.mass_kg},
                 {keys::kRadius, f.disc.radius_m},
                 {keys::kThickness, f.disc.thickness_m},
                 {keys::kSpin, f.disc.spin_hz}};
  }
  if (f.has_air) j["air"] = {{keys::kRho, f.air.rho_kg_m3}, {keys::kG, f.air.g_m_s2}};
  j["model"] = f.model;
  j["converged"] = f.converged;
  return j;
}

CoefficientFile FromJson(const nlohmann::json& j, const std::string& path) {
  if (!j.is_object()) throw InputError(path, 0, "not a JSON object");
  if (j.contains("format") &&
      !(j.at("format").is_string() && j.at("format").get<std::string>() == kFormat)) {
    throw InputError(path, 0,
                     "member format " + j.at("format").dump() +
                         ": not a coefficient file (expected \"" + kFormat + "\")");
  }
  if (j.contains("format_version") &&
      !(j.at("format_version").is_number_integer() && j.at("format_version").get<long>() == 1)) {
    throw InputError(path, 0,
                     "member format_version " + j.at("format_version").dump() +
                         ": not supported (this version reads format_version 1)");
  }
  if (!j.contains("coefficients") || !j.at("coefficients").is_object()) {
    throw InputError(path, 0, "missing object member 'coefficients'");
  }
  CoefficientFile f;
  const json& c = j.at("coefficients");
  // Files of earlier versions name the coefficients C_D and C_M.
  auto entry = [&](const char* key, const char* legacy) {
    const char* k = c.contains(key) || legacy == nullptr || !c.contains(legacy) ? key : legacy;
    if (!c.contains(k)) throw InputError(path, 0, std::string("missing member coefficients.") + k);
    return EntryFromJson(c.at(k), k, path);
  };
  f.c_d = entry(keys::kCD, keys::kLegacyCD);
  f.c_m = entry(keys::kCM, keys::kLegacyCM);
  f.e = entry(keys::kE, nullptr);
  if (j.contains("disc")) {
    const json& d = j.at("disc");
    f.has_disc = true;
    f.disc.mass_kg = Number(d, keys::kMass, "disc", path);
    f.disc.radius_m = Number(d, keys::kRadius, "disc", path);
    f.disc.thickness_m = Number(d, keys::kThickness, "disc", path);
    f.disc.spin_hz = Number(d, keys::kSpin, "disc", path);
  }
  if (j.contains("air")) {
    f.has_air = true;
    f.air.rho_kg_m3 = Number(j.at("air"), keys::kRho, "air", path);
    f.air.g_m_s2 = Number(j.at("air"), keys::kG, "air", path);
  }
  if (j.contains("model")) {
    if (!j.at("model").is_string()) throw InputError(path, 0, "member model must be a string");
    f.model = j.at("model").get<std::string>();
    try {
      ParseFormulation(f.model);
    } catch (const InvalidArgument&) {
      throw InputError(path, 0,
                       "member model \"" + f.model +
                           "\": unknown model (expected vector, thesis or thesis-atan2)");
    }
  }
  if (j.contains("converged")) {
    if (!j.at("converged").is_boolean()) {
      throw InputError(path, 0, "member converged must be true or false");
    }
    f.converged = j.at("converged").get<bool>();
  }
  // The model's rules, named by the member of the file (exit 1: the file is wrong, not a flag).
  CheckMembers(path, [&] { f.Values().Validate(); });
  if (f.has_disc) CheckMembers(path, [&] { f.disc.Validate(); });
  if (f.has_air) CheckMembers(path, [&] { f.air.Validate(); });
  f.extra = j;
  for (const char* k :
       {"format", "format_version", "coefficients", "disc", "air", "model", "converged"}) {
    f.extra.erase(k);
  }
  return f;
}

CoefficientFile ReadCoefficientFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open coefficient file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path, 0, "read error");
  return ParseCoefficientFile(text, path);
}

CoefficientFile ParseCoefficientFile(const std::string& text, const std::string& path) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers like 1e400
    throw InputError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  try {
    return FromJson(j, path);
  } catch (const json::exception& e) {  // a member of an unexpected type the checks missed
    throw InputError(path, 0, std::string("unexpected content: ") + e.what());
  }
}

void WriteCoefficientFile(const std::string& path, const CoefficientFile& f) {
  WriteFileAtomically(path, ToJson(f).dump(2) + "\n");
}

}  // namespace disc
