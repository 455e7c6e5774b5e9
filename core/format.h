// Number formatting, one place for every module: locale-independent, and NaN/inf spelled the
// same way everywhere.
#pragma once

#include <string>
#include <vector>

namespace disc {

// Shortest text that reads back to exactly `v` (std::to_chars); "nan", "inf", "-inf" otherwise.
// For files that are read again.
std::string FormatDouble(double v);
// `digits` significant digits (%g style), for messages and tables.
std::string FormatSig(double v, int digits = 6);
// `decimals` digits after the point (%f style), for tables.
std::string FormatFixed(double v, int decimals);
// Values joined with `sep` by FormatDouble.
std::string FormatList(const std::vector<double>& v, const std::string& sep = ",");
// h:mm:ss for a duration in seconds; "--:--" when negative or not finite.
std::string FormatDuration(double seconds);

}  // namespace disc
