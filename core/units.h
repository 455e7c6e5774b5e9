// Mathematical constants and angle conversions shared by every module.
#pragma once

namespace disc {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = 2.0 * kPi / 360.0;  // MODEL.md §2: degrees times 2π/360
inline constexpr double kRadToDeg = 360.0 / (2.0 * kPi);

}  // namespace disc
