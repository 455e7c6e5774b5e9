#include "apps/common/coefficients_json.h"

#include <cmath>
#include <fstream>

#include "apps/common/json_keys.h"
#include "core/atomic_output.h"
#include "core/error.h"

namespace disc {
namespace {

using nlohmann::json;

json EntryToJson(const CoefficientEntry& c) {
  json j;
  j["value"] = c.value;
  j["stderr"] = c.std_error >= 0 ? json(c.std_error) : json(nullptr);
  j["fitted"] = c.fitted;
  j["identifiable"] = c.identifiable;
  if (c.std_error >= 0 && c.identifiable) {
    j["ci95"] = {c.value - 1.959963984540054 * c.std_error,
                 c.value + 1.959963984540054 * c.std_error};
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
  if (c.contains("note") && c.at("note").is_string()) e.note = c.at("note").get<std::string>();
  return e;
}

}  // namespace

nlohmann::json ToJson(const CoefficientFile& f) {
  json j = f.extra.is_object() ? f.extra : json::object();
  j["format"] = "discflight-coefficients";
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
  if (j.contains("model") && j.at("model").is_string()) f.model = j.at("model").get<std::string>();
  if (j.contains("converged") && j.at("converged").is_boolean()) {
    f.converged = j.at("converged").get<bool>();
  }
  f.extra = j;
  for (const char* k :
       {"format", "format_version", "coefficients", "disc", "air", "model", "converged"}) {
    f.extra.erase(k);
  }
  return f;
}

CoefficientFile ReadCoefficientFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open coefficient file");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw InputError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  return FromJson(j, path);
}

void WriteCoefficientFile(const std::string& path, const CoefficientFile& f) {
  WriteFileAtomically(path, ToJson(f).dump(2) + "\n");
}

}  // namespace disc
