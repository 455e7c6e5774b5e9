// The one CLI vocabulary of discsim, disctrack and discfit (STYLE.md, "One CLI vocabulary"), in
// the manner of COLMAP's OptionManager::Add*Options(): every option for a shared quantity is
// declared here once, with one spelling, unit suffix, help text and default, and added to each
// tool that takes it. Also the shared --config, --version, -o/--out and -j/--threads, and the one
// top-level catch with the exit-code policy: 0 success, 1 failure, 2 usage error (a bad option
// value, an unknown config key, a bad TOML value), messages naming the option as it was typed.
// Kept out of the libraries: CLI11 is slow to compile.
#pragma once

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"

namespace disc::cli {

// --version: prints disc::Version() (core/version.h): the project version and git describe.
void AddVersionFlag(CLI::App& app);
// --config FILE.toml (applied by ApplyConfigFile after parsing).
CLI::Option* AddConfigOption(CLI::App* app, std::string* path);
// -o,--out PATH: every output of every tool. `help` says what is written there.
CLI::Option* AddOutOption(CLI::App* app, std::string* out, const std::string& help,
                          const std::string& aliases = "");  // e.g. ",--output"
// -j,--threads N: worker threads, 0 = every core (default 0).
CLI::Option* AddThreadsOption(CLI::App* app, int* threads);
int ResolveThreads(int threads);  // 0 -> the number of cores

// Shared physical quantities, by key: phi-deg, beta-deg, alpha-deg, azimuth-deg, speed, height,
// spin-hz, mass, radius, thickness, cd, cm, e, rho, g. The option is --KEY (plus the aliases the
// vocabulary keeps, e.g. --c-d for --cd, --phi0-deg for --phi-deg). `note` is appended to the
// common help text for what the quantity means to this tool. The value's current content is
// shown as the default unless it is NaN (NaN: "not given", the tool's preset decides).
CLI::Option* AddQuantity(CLI::App* app, const std::string& key, double* value,
                         const std::string& note = "");
// The same quantity as a grid (discsim sweep): start:stop:step, a,b,c or one value. Keeps the
// old sweep spellings as aliases (--phi, --beta, --spin, --heights, --speeds).
CLI::Option* AddQuantityGrid(CLI::App* app, const std::string& key, std::string* spec);

// The quantity whose value a library field holds ("DiscParams.mass_kg" -> "mass", degrees
// false); false when no quantity names that field. For messages outside CLI11 (the Python
// module's keyword arguments).
bool QuantityOfField(const std::string& field, std::string* key, bool* degrees);

// Quantities bound to NaN ("not given"); Given() lists those given on the command line or in
// --config, by key, in the units of the option.
struct QuantityOptions {
  std::map<std::string, double> values;
  std::map<std::string, CLI::Option*> options;
  std::map<std::string, double> Given() const;
};
void AddQuantities(CLI::App* app, const std::vector<std::string>& keys, QuantityOptions* q);

// --config FILE.toml: keys equal the long option names (without "--", aliases too). Values fill
// only options not given on the command line; an unknown key, a section or a bad value is a
// usage error (InvalidArgument naming the file and the key). CLI11 2.1 does not process config
// files of subcommands itself, hence this one implementation for every tool and subcommand.
void ApplyConfigFile(CLI::App* app, const std::string& path);
// The same for a file restricted to some keys (e.g. disctrack --calibration FILE: the camera
// setup): `option` names the file's option in messages; a key outside `keys` is a usage error.
void ApplyConfigFile(CLI::App* app, const std::string& path, const std::string& option,
                     const std::vector<std::string>& keys);

// The command line as one string, for provenance in output files.
std::string JoinArgs(int argc, char** argv);

// A message about options restated as the user wrote them: a library rule message for a field
// whose value came from an option ("DiscParams.mass_kg = -1: ...") becomes "--mass -1: ..." (in
// the option's units), and every canonical option name is replaced by the alias typed.
std::string NameOptionsAsTyped(const std::string& message, CLI::App& app, int argc, char** argv);

// Runs `body` after parsing, with the one top-level catch of every tool (see above).
int ReportParseError(const char* tool, CLI::App& app, const CLI::ParseError& e, int argc,
                     char** argv);
template <typename Body>
int GuardedMain(const char* tool, CLI::App& app, int argc, char** argv, Body body) {
  try {
    try {
      app.parse(argc, argv);  // subcommand callbacks (e.g. discsim render) run in here
    } catch (const CLI::ParseError& e) {
      return ReportParseError(tool, app, e, argc, argv);
    }
    return body();
  } catch (const InvalidArgument& e) {
    std::cerr << tool << ": error: " << NameOptionsAsTyped(e.what(), app, argc, argv) << "\n";
    return 2;
  } catch (const CLI::Error& e) {
    std::cerr << tool << ": error: " << NameOptionsAsTyped(e.what(), app, argc, argv) << "\n";
    return 2;
  } catch (const Error& e) {
    std::cerr << tool << ": error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << tool << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace disc::cli
