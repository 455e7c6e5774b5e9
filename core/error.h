// The one error hierarchy of discflight (every module throws these). Libraries throw; only the
// mains print and exit: InvalidArgument (and its leaves) is a usage error (exit 2), every other
// Error a failure (exit 1).
#pragma once

#include <stdexcept>
#include <string>

namespace disc {

// Base of every error discflight throws on purpose.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// A parameter or option value breaks a rule (message names the option or the struct field, the
// value and the rule).
class InvalidArgument : public Error {
 public:
  explicit InvalidArgument(const std::string& what) : Error(what) {}
};

// A file could not be read or written, or holds bad content; what() starts with "path:line: "
// (or "path: " when no line applies).
class InputError : public Error {
 public:
  InputError(const std::string& path, long line, const std::string& message)
      : Error(Format(path, line, message)), path_(path), line_(line) {}
  const std::string& path() const { return path_; }
  long line() const { return line_; }

 private:
  static std::string Format(const std::string& path, long line, const std::string& message) {
    return line > 0 ? path + ":" + std::to_string(line) + ": " + message : path + ": " + message;
  }
  std::string path_;
  long line_;
};

// The model cannot be evaluated or the integrator failed (frame singularity, step budget...).
class IntegrationError : public Error {
 public:
  explicit IntegrationError(const std::string& what) : Error(what) {}
};

// A coefficient fit failed or could not start.
class FitError : public Error {
 public:
  explicit FitError(const std::string& what) : Error(what) {}
};

// A video or image sequence is missing, unreadable, empty or inconsistent; what() starts with
// the path.
class VideoError : public InputError {
 public:
  VideoError(const std::string& path, const std::string& message) : InputError(path, 0, message) {}
};

// An option of the tracking library breaks a rule (names the option, the value and the rule).
class TrackingOptionError : public InvalidArgument {
 public:
  explicit TrackingOptionError(const std::string& what) : InvalidArgument(what) {}
};

}  // namespace disc
