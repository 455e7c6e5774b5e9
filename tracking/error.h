// Errors thrown by the tracking library. They derive from std::runtime_error only, so that
// tracking/ depends on nothing of the model (STYLE.md layout); the apps map them to exit codes.
#pragma once

#include <stdexcept>
#include <string>

namespace disc {

// Base of every error the tracking library throws on purpose.
class TrackingError : public std::runtime_error {
 public:
  explicit TrackingError(const std::string& what) : std::runtime_error(what) {}
};

// A video or image sequence is missing, unreadable, empty or inconsistent; what() starts with
// the path.
class VideoError : public TrackingError {
 public:
  VideoError(const std::string& path, const std::string& message)
      : TrackingError(path + ": " + message), path_(path) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// An option of the tracking library breaks a rule (names the option, the value and the rule).
class TrackingOptionError : public TrackingError {
 public:
  explicit TrackingOptionError(const std::string& what) : TrackingError(what) {}
};

}  // namespace disc
