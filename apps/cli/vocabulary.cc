#include "apps/cli/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <thread>

#include "apps/cli/option_message.h"
#include "core/format.h"
#include "core/version.h"

namespace disc::cli {
namespace {

constexpr double kRadToDeg = 57.29577951308232;

struct Quantity {
  const char* key;      // canonical long name without "--"
  const char* aliases;  // further names, CLI11 style (",--c-d"), or ""
  const char* grid_alias;
  const char* help;
  bool degrees;                     // the option takes degrees, the library radians
  std::vector<const char*> fields;  // library fields (Struct.field) the value ends up in
};

const std::vector<Quantity>& Quantities() {
  static const std::vector<Quantity> q = {
      {"phi-deg",
       ",--phi0-deg",
       ",--phi",
       "Azimuth phi0 of the spin axis about v at launch (deg; 270 backspin, 90 topspin)",
       true,
       {"LaunchParams.phi0_rad", "FitOptions.phi0_rad"}},
      {"beta-deg", "", ",--beta", "Launch elevation beta0 (deg)", true, {"LaunchParams.beta_rad"}},
      {"alpha-deg",
       ",--alpha0-deg",
       "",
       "Angle of attack alpha0 at launch (deg)",
       true,
       {"LaunchParams.alpha0_rad", "FitOptions.alpha0_rad"}},
      {"azimuth-deg",
       "",
       "",
       "Launch azimuth about +y (deg); outputs are rotated by it",
       true,
       {"LaunchParams.azimuth_rad"}},
      {"speed", "", ",--speeds", "Launch speed (m/s)", false, {"LaunchParams.speed_m_s"}},
      {"height", "", ",--heights", "Launch height (m)", false, {"LaunchParams.height_m"}},
      {"spin-hz", "", ",--spin", "Spin rate (Hz)", false, {"DiscParams.spin_hz"}},
      {"mass", "", "", "Disc mass (kg)", false, {"DiscParams.mass_kg"}},
      {"radius", "", "", "Disc radius r (m)", false, {"DiscParams.radius_m"}},
      {"thickness", "", "", "Disc thickness d (m)", false, {"DiscParams.thickness_m"}},
      {"cd",
       ",--c-d",
       "",
       "Base drag coefficient C_D",
       false,
       {"Coefficients.c_d", "FitOptions.start.c_d"}},
      {"cm",
       ",--c-m",
       "",
       "Magnus coefficient C_M",
       false,
       {"Coefficients.c_m", "FitOptions.start.c_m"}},
      {"e",
       "",
       "",
       "Induced-drag efficiency e, 0 < e <= 1",
       false,
       {"Coefficients.e", "FitOptions.start.e"}},
      {"rho", "", "", "Air density (kg/m^3)", false, {"AirParams.rho_kg_m3"}},
      {"g", "", "", "Gravity (m/s^2)", false, {"AirParams.g_m_s2"}},
  };
  return q;
}

const Quantity& Find(const std::string& key) {
  for (const Quantity& q : Quantities()) {
    if (key == q.key) return q;
  }
  throw std::logic_error("vocabulary: no quantity '" + key + "'");
}

// Every app of the tree (the root and all subcommands, recursively).
void Apps(CLI::App* app, std::vector<CLI::App*>* out) {
  out->push_back(app);
  for (CLI::App* sub : app->get_subcommands([](CLI::App*) { return true; })) Apps(sub, out);
}

// The name under which `opt` appears on the command line, or "" when it does not.
std::string TypedName(const CLI::Option* opt, int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.size() < 2 || a[0] != '-' || a == "--") continue;
    const std::string name = a.substr(0, a.find('='));
    if (name.size() > 2 && name[1] != '-') continue;  // combined short flags such as -qj4
    if (opt->check_name(name)) return name;
  }
  return "";
}

// Replaces whole-word occurrences of `from` (an option name) by `to`.
void ReplaceOption(std::string* s, const std::string& from, const std::string& to) {
  auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-'; };
  for (std::string::size_type p = 0; (p = s->find(from, p)) != std::string::npos;) {
    const auto end = p + from.size();
    if ((p > 0 && word((*s)[p - 1])) || (end < s->size() && word((*s)[end]))) {
      p = end;
      continue;
    }
    s->replace(p, from.size(), to);
    p += to.size();
  }
}

// Options whose value came from a --config file: the file and the key as written there, so that
// a rule message names them (NameOptionsAsTyped).
std::map<const CLI::Option*, std::pair<std::string, std::string>>& ConfigSources() {
  static std::map<const CLI::Option*, std::pair<std::string, std::string>> m;
  return m;
}

// An empty value ("--cd ''", `cd = ""`) is not 0.
std::string RejectEmpty(std::string& value) {
  return value.empty() ? std::string("an empty value is not a number") : std::string();
}

}  // namespace

void AddVersionFlag(CLI::App& app) { app.set_version_flag("--version", disc::Version()); }

CLI::Option* AddConfigOption(CLI::App* app, std::string* path) {
  return app->add_option("--config", *path,
                         "TOML file; keys are the long option names (the command line wins)");
}

CLI::Option* AddOutOption(CLI::App* app, std::string* out, const std::string& help,
                          const std::string& aliases) {
  CLI::Option* o = app->add_option("-o,--out" + aliases, *out, help);
  if (!out->empty()) o->capture_default_str();
  return o;
}

CLI::Option* AddThreadsOption(CLI::App* app, int* threads) {
  return app->add_option("-j,--threads", *threads, "Worker threads (0: every core)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

CLI::Option* AddQuantity(CLI::App* app, const std::string& key, double* value,
                         const std::string& note) {
  const Quantity& q = Find(key);
  CLI::Option* o =
      app->add_option(std::string("--") + q.key + q.aliases, *value, std::string(q.help) + note)
          ->check(CLI::Validator(RejectEmpty, ""));
  if (!std::isnan(*value)) o->capture_default_str();
  return o;
}

CLI::Option* AddQuantityGrid(CLI::App* app, const std::string& key, std::string* spec) {
  const Quantity& q = Find(key);
  return app->add_option(std::string("--") + q.key + q.aliases + q.grid_alias, *spec,
                         std::string(q.help) + ": a grid start:stop:step, a,b,c or one value");
}

bool QuantityOfField(const std::string& field, std::string* key, bool* degrees) {
  for (const Quantity& q : Quantities()) {
    for (const char* f : q.fields) {
      if (field == f) {
        *key = q.key;
        *degrees = q.degrees;
        return true;
      }
    }
  }
  return false;
}

std::map<std::string, double> QuantityOptions::Given() const {
  std::map<std::string, double> given;
  for (const auto& [key, opt] : options) {
    if (opt->count() == 0) continue;
    // CLI11 turns an empty value ("--cd ''") into 0 without running the validator.
    for (const std::string& r : opt->results()) {
      if (r.empty()) throw InvalidArgument("--" + key + " '': an empty value is not a number");
    }
    given[key] = values.at(key);
  }
  return given;
}

void AddQuantities(CLI::App* app, const std::vector<std::string>& keys, QuantityOptions* q) {
  for (const std::string& k : keys) {
    q->values[k] = std::nan("");
    q->options[k] = AddQuantity(app, k, &q->values[k]);
  }
}

void ApplyConfigFile(CLI::App* app, const std::string& path) {
  ApplyConfigFile(app, path, "--config", {});
}

void ApplyConfigFile(CLI::App* app, const std::string& path, const std::string& option,
                     const std::vector<std::string>& keys) {
  std::ifstream in(path);
  if (!in) throw InvalidArgument(option + " " + path + ": cannot open the file");
  std::vector<CLI::ConfigItem> items;
  try {
    items = CLI::ConfigTOML().from_config(in);
  } catch (const CLI::Error& e) {
    throw InvalidArgument(option + " " + path + ": not a valid TOML file: " + e.what());
  }
  for (const CLI::ConfigItem& item : items) {
    if (item.name == "++" || item.name == "--") continue;  // section markers
    if (!item.parents.empty()) {
      throw InvalidArgument(option + " " + path + ": sections are not supported: key '" +
                            item.fullname() + "'");
    }
    if (!keys.empty() && std::find(keys.begin(), keys.end(), item.name) == keys.end()) {
      std::string list;
      for (const std::string& k : keys) list += (list.empty() ? "" : ", ") + k;
      throw InvalidArgument(option + " " + path + ": unknown key '" + item.name +
                            "' (the keys are " + list + ")");
    }
    CLI::Option* opt = app->get_option_no_throw("--" + item.name);
    if (opt == nullptr || item.name == "config" || item.name == "help" || item.name == "version") {
      const std::string of = app->get_parent() ? " of " + app->get_name() : "";
      throw InvalidArgument(option + " " + path + ": unknown key '" + item.name +
                            "' (keys are the long option names" + of + ")");
    }
    if (opt->count() > 0) continue;  // the command line wins
    const bool empty = item.inputs.empty() || (item.inputs.size() == 1 && item.inputs[0].empty());
    if (opt->get_expected_min() != 0 && empty) {
      throw InvalidArgument("--config " + path + ": key '" + item.name +
                            "': empty value (give a value or drop the key)");
    }
    try {
      if (opt->get_expected_min() == 0) {  // flag
        opt->add_result(item.inputs.empty() ? std::string("true") : item.inputs.front());
      } else {
        for (const std::string& v : item.inputs) opt->add_result(v);
      }
      opt->run_callback();
      ConfigSources()[opt] = {path, item.name};
    } catch (const CLI::Error& e) {
      throw InvalidArgument(option + " " + path + ": key '" + item.name + "': " + e.what());
    }
  }
}

std::string JoinArgs(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    const std::string a = argv[i];
    s += a.find_first_of(" \t'\"") == std::string::npos ? a : "'" + a + "'";
  }
  return s;
}

std::string NameOptionsAsTyped(const std::string& message, CLI::App& app, int argc, char** argv) {
  std::vector<CLI::App*> apps;
  Apps(&app, &apps);
  std::string msg = message;
  // A library field whose value came from an option: restate it for that option.
  std::string field, rule;
  double value = 0;
  if (SplitFieldMessage(message, &field, &value, &rule)) {
    for (const Quantity& q : Quantities()) {
      bool match = false;
      for (const char* f : q.fields) match = match || field == f;
      if (!match) continue;
      for (CLI::App* a : apps) {
        const CLI::Option* opt = a->get_option_no_throw(std::string("--") + q.key);
        if (opt == nullptr || opt->count() == 0) continue;
        const std::string typed_value = opt->results().size() == 1
                                            ? opt->results().front()
                                            : FormatSig(q.degrees ? value * kRadToDeg : value, 10);
        const auto source = ConfigSources().find(opt);
        if (source != ConfigSources().end() && TypedName(opt, argc, argv).empty()) {
          // From a --config file: name the file and its key.
          msg = "--config " + source->second.first + ": key '" + source->second.second +
                "' = " + typed_value + ": " + (q.degrees ? RuleInDegrees(rule) : rule);
        } else {
          msg = OptionMessage(std::string("--") + q.key, typed_value, rule, q.degrees);
        }
        break;
      }
    }
  }
  // Canonical names -> the names typed.
  for (CLI::App* a : apps) {
    for (const CLI::Option* opt : a->get_options()) {
      if (opt->count() == 0 || opt->get_lnames().empty()) continue;
      const std::string typed = TypedName(opt, argc, argv);
      const std::string canonical = "--" + opt->get_lnames().front();
      if (!typed.empty() && typed != canonical) ReplaceOption(&msg, canonical, typed);
    }
  }
  return msg;
}

int ReportParseError(const char* tool, CLI::App& app, const CLI::ParseError& e, int argc,
                     char** argv) {
  if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
    return app.exit(e);  // --help, --version
  }
  std::cerr << tool << ": error: " << NameOptionsAsTyped(e.what(), app, argc, argv) << "\n"
            << "Run with --help for more information.\n";
  return 2;
}

}  // namespace disc::cli
