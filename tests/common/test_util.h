// The one set of test helpers of every module's tests: a clean temporary folder per test, running
// a command with its output captured, reading files, and checking an estimate against the truth
// with its standard error.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace disc::testing {

// A fresh folder named after the running test (and the process, so parallel runs do not meet),
// removed when the object goes out of scope unless DISC_KEEP_TEST_DIRS is set.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::temp_directory_path() / "discflight_tests" /
            (name + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    if (std::getenv("DISC_KEEP_TEST_DIRS") != nullptr) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  const std::filesystem::path& path() const { return path_; }
  std::string string() const { return path_.string(); }
  operator const std::filesystem::path&() const { return path_; }  // NOLINT: used as a path

 private:
  std::filesystem::path path_;
};

inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct CommandResult {
  int exit_code = -1;  // -1: killed by a signal
  std::string out, err;
};

// Runs a shell command in `dir`'s parent shell, capturing stdout and stderr through files in
// `dir` (removed afterwards).
inline CommandResult Run(const std::string& cmd, const std::filesystem::path& dir) {
  const std::string o = (dir / "_stdout").string(), e = (dir / "_stderr").string();
  const int status = std::system((cmd + " >'" + o + "' 2>'" + e + "'").c_str());
  CommandResult r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(o), Slurp(e)};
  std::filesystem::remove(o);
  std::filesystem::remove(e);
  return r;
}

// Entries in `dir` other than the capture files of Run.
inline int CountFiles(const std::filesystem::path& dir) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string f = entry.path().filename().string();
    if (f != "_stdout" && f != "_stderr") ++n;
  }
  return n;
}

// An estimate agrees with the truth within `k` standard errors, and the standard error is real
// (positive) and no larger than `max_stderr`: a test of an interval must also bound it, or an
// estimate with a huge error bar passes.
inline ::testing::AssertionResult WithinStderr(double value, double truth, double stderr_value,
                                               double max_stderr, double k = 3.0) {
  if (!(stderr_value > 0) || !std::isfinite(stderr_value)) {
    return ::testing::AssertionFailure() << "standard error " << stderr_value << " is not > 0";
  }
  if (stderr_value > max_stderr) {
    return ::testing::AssertionFailure()
           << "standard error " << stderr_value << " exceeds the bound " << max_stderr;
  }
  if (!(std::abs(value - truth) <= k * stderr_value)) {
    return ::testing::AssertionFailure()
           << value << " is " << std::abs(value - truth) / stderr_value << " standard errors ("
           << stderr_value << ") from the truth " << truth << " (allowed " << k << ")";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace disc::testing
