// The one vocabulary of quantity names in discflight's JSON output and CSV metadata (README.md,
// "JSON keys"): snake_case, unit-suffixed where the unit is not SI-without-suffix, the same key
// for the same quantity in every tool (`discsim fly --json`, `disctrack --json`, the coefficient
// file discfit writes and discsim reads). Values are always JSON numbers, never strings.
#pragma once

namespace disc::keys {

// Aerodynamic coefficients (MODEL.md §5) and their standard errors.
inline constexpr const char* kCD = "c_d";
inline constexpr const char* kCM = "c_m";
inline constexpr const char* kE = "e";
inline constexpr const char* kCDStderr = "c_d_se";
inline constexpr const char* kCMStderr = "c_m_se";
// Ballistic route (thesis §3.1): k = a / V^2 along and across v.
inline constexpr const char* kKD = "k_d_per_m";
inline constexpr const char* kKM = "k_m_per_m";
inline constexpr const char* kKDStderr = "k_d_se_per_m";
inline constexpr const char* kKMStderr = "k_m_se_per_m";
// Launch: speed |v0|, elevation beta0, angle of attack alpha0, azimuth phi0 of n about v, height.
inline constexpr const char* kLaunchSpeed = "launch_speed_m_s";
inline constexpr const char* kBeta0 = "beta0_deg";
inline constexpr const char* kAlpha0 = "alpha0_deg";
inline constexpr const char* kPhi0 = "phi0_deg";
inline constexpr const char* kAzimuth = "azimuth_deg";
inline constexpr const char* kHeight = "height_m";
// Disc and air.
inline constexpr const char* kMass = "mass_kg";
inline constexpr const char* kRadius = "radius_m";
inline constexpr const char* kThickness = "thickness_m";
inline constexpr const char* kSpin = "spin_hz";
inline constexpr const char* kRho = "rho_kg_m3";
inline constexpr const char* kG = "g_m_s2";

// Keys written by earlier versions, still accepted by the coefficient-file reader.
inline constexpr const char* kLegacyCD = "C_D";
inline constexpr const char* kLegacyCM = "C_M";

}  // namespace disc::keys
