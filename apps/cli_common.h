// CLI pieces shared by the three mains (kept out of the libraries: CLI11 is slow to compile).
#pragma once

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <string>

#include "model/error.h"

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

// Runs `body` with the project's one top-level catch: exit 0 success, 1 failure, 2 usage.
template <typename Body>
int GuardedMain(const char* tool, CLI::App& app, int argc, char** argv, Body body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help/version (rc 0) or the usage error
    return rc == 0 ? 0 : 2;
  }
  try {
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
