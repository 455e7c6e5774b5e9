// CLI pieces shared by the three mains (kept out of the libraries: CLI11 is slow to compile).
#pragma once

#include <CLI/CLI.hpp>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "core/error.h"

namespace disc {

// The command line as one string, for provenance in output files.
inline std::string JoinArgs(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    const std::string a = argv[i];
    s += a.find_first_of(" \t'\"") == std::string::npos ? a : "'" + a + "'";
  }
  return s;
}

// --config FILE.toml for a subcommand: keys equal the long option names (without "--"). Values
// fill only options not given on the command line; an unknown key is an error. CLI11 2.1 does
// not process config files of subcommands itself, hence this.
inline void ApplyConfigFile(CLI::App* sub, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open config file");
  std::vector<CLI::ConfigItem> items;
  try {
    items = CLI::ConfigTOML().from_config(in);
  } catch (const CLI::Error& e) {
    throw InputError(path, 0, std::string("not a valid TOML config: ") + e.what());
  }
  for (const CLI::ConfigItem& item : items) {
    if (item.name == "++" || item.name == "--") continue;  // section markers
    if (!item.parents.empty()) {
      throw InputError(path, 0, "sections are not supported: key '" + item.fullname() + "'");
    }
    CLI::Option* opt = sub->get_option_no_throw("--" + item.name);
    if (opt == nullptr || item.name == "config") {
      throw InputError(
          path, 0,
          "unknown key '" + item.name + "' (keys are the long options of " + sub->get_name() + ")");
    }
    if (opt->count() > 0) continue;  // the command line wins
    try {
      if (opt->get_expected_min() == 0) {  // flag
        opt->add_result(item.inputs.empty() ? std::string("true") : item.inputs.front());
      } else {
        for (const std::string& v : item.inputs) opt->add_result(v);
      }
      opt->run_callback();
    } catch (const CLI::Error& e) {
      throw InputError(path, 0, "key '" + item.name + "': " + e.what());
    }
  }
}

// Runs `body` with the project's one top-level catch: exit 0 success, 1 failure, 2 usage.
template <typename Body>
int GuardedMain(const char* tool, CLI::App& app, int argc, char** argv, Body body) {
  try {
    try {
      app.parse(argc, argv);  // subcommand callbacks (e.g. discsim render) run in here
    } catch (const CLI::ParseError& e) {
      const int rc = app.exit(e);  // prints help/version (rc 0) or the usage error
      return rc == 0 ? 0 : 2;
    }
    return body();
  } catch (const InvalidArgument& e) {
    std::cerr << tool << ": error: " << e.what() << "\n";
    return 2;
  } catch (const Error& e) {
    std::cerr << tool << ": error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << tool << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace disc
