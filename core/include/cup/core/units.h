#pragma once
// Conversions between cupd's SI internals and the units at its edges (PHYSICS.md: fs, ps,
// degrees, °/ps, µm). The only place these factors are written.

#include <numbers>

namespace cup::units {

inline constexpr double kFemtosecond = 1e-15;
inline constexpr double kPicosecond = 1e-12;
inline constexpr double kMicrometre = 1e-6;
inline constexpr double kSpeedOfLight = 299792458.0;  // m/s

constexpr double fsToSeconds(double fs) { return fs * kFemtosecond; }
constexpr double psToSeconds(double ps) { return ps * kPicosecond; }
constexpr double secondsToFs(double s) { return s / kFemtosecond; }
constexpr double secondsToPs(double s) { return s / kPicosecond; }
inline constexpr double kMicrosecond = 1e-6;
constexpr double usToSeconds(double us) { return us * kMicrosecond; }
constexpr double secondsToUs(double s) { return s / kMicrosecond; }
constexpr double radToDeg(double rad) { return rad * 180.0 / std::numbers::pi; }
constexpr double degToRad(double deg) { return deg * std::numbers::pi / 180.0; }
// rad/s → °/ps
constexpr double radPerSecondToDegPerPs(double w) { return radToDeg(w) * kPicosecond; }
constexpr double degPerPsToRadPerSecond(double w) { return degToRad(w) / kPicosecond; }
// rad/s² → rad/ps²
constexpr double radPerS2ToRadPerPs2(double c) { return c * kPicosecond * kPicosecond; }

}  // namespace cup::units
