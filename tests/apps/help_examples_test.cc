// Every example a tool's --help prints runs as printed. The examples form one chain (fly writes
// seed.csv, render films it, disctrack tracks it, discfit fits the track, ...), so they run in
// that order in one folder. An example marked "Example (long)" is the full thing (e.g. thesis
// Table 4.4); it runs as printed plus `--shard 1/400`, which computes one slice of it.
#include <gtest/gtest.h>

#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace disc {
namespace {

struct Tool {
  std::string name;  // as the examples spell it
  std::string exe;
};

std::vector<Tool> Tools() {
  std::vector<Tool> t = {{"discsim", DISCSIM_EXE}};
#ifdef DISCTRACK_EXE
  t.push_back({"disctrack", DISCTRACK_EXE});
#endif
#ifdef DISCFIT_EXE
  t.push_back({"discfit", DISCFIT_EXE});
#endif
  return t;
}

struct Example {
  std::string help;     // whose --help printed it
  std::string command;  // as printed
  bool long_run;
};

std::vector<Example> ExamplesOf(const std::string& help_args, const std::string& help_text) {
  static const std::regex kLine(R"(^\s*Example( \(long\))?: (.+)$)");
  std::vector<Example> out;
  std::istringstream in(help_text);
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_match(line, m, kLine)) out.push_back({help_args, m[2].str(), m[1].matched});
  }
  return out;
}

TEST(HelpExamples, EveryExampleRunsAsPrinted) {
  const auto dir = testing::TempDir();
  // Chain order: producers before consumers.
  std::vector<std::string> helps = {"discsim fly"};
#ifdef DISCSIM_HAS_RENDER
  helps.push_back("discsim render");
#endif
#ifdef DISCTRACK_EXE
  helps.push_back("disctrack");
#endif
#ifdef DISCFIT_EXE
  helps.push_back("discfit");
#endif
  for (const char* h : {"discsim sweep", "discsim merge", "discsim plot", "discsim"}) {
    helps.push_back(h);
  }
  std::vector<Example> examples;
  for (const std::string& h : helps) {
    const std::string tool = h.substr(0, h.find(' '));
    std::string exe;
    for (const Tool& t : Tools()) {
      if (t.name == tool) exe = t.exe;
    }
    const std::string sub = h.find(' ') == std::string::npos ? "" : h.substr(h.find(' '));
    const auto r = testing::Run(exe + sub + " --help", dir);
    ASSERT_EQ(r.exit_code, 0) << h << " --help: " << r.err;
    const auto found = ExamplesOf(h, r.out);
    if (h != "discsim") {
      EXPECT_FALSE(found.empty()) << h << " --help prints no example";
    }
    examples.insert(examples.end(), found.begin(), found.end());
  }
  for (const Example& e : examples) {
    std::string cmd = e.command;
    bool known = false;
    for (const Tool& t : Tools()) {
      if (cmd.rfind(t.name + " ", 0) == 0) {
        cmd = t.exe + cmd.substr(t.name.size());
        known = true;
      }
    }
    ASSERT_TRUE(known) << e.help << ": example of an unknown tool: " << e.command;
    if (e.long_run) cmd += " --shard 1/400";
    const auto r = testing::Run("cd '" + dir.string() + "' && " + cmd, dir);
    EXPECT_EQ(r.exit_code, 0) << e.help << " --help example fails as printed:\n  " << e.command
                              << "\n"
                              << r.err;
  }
}

}  // namespace
}  // namespace disc
