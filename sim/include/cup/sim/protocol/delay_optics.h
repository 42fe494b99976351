#pragma once
// The simulated delay line's optics, written from PHYSICS.md and DEVICES.md apart from the
// driver's conversion: arm 2's beam goes to a retro-reflector on the stage carriage and back,
// so a carriage move of Δx lengthens its path twice — δt = 2·Δx/c (1 µm ↔ 6.6713 fs). The
// simulated lab delays the light by this; the stage driver converts delays to positions with
// its own numbers, and a sweep through the lab shows whether the two agree.
// tests/sim/protocol_manual_test.cpp holds it against known moves (15 µm → 100.07 fs).
// Constants and pure functions only: thread-safe.

namespace cup::sim::optics {

// The speed of light in vacuum, exact by the SI's definition of the metre (m/s).
inline constexpr double kSpeedOfLightMPerS = 299'792'458.0;
// The beam passes the carriage's travel twice (out to the retro-reflector and back).
inline constexpr int kPassesOverTravel = 2;

// The delay (s) that a carriage displacement of `metres` adds: δt = 2·Δx/c.
constexpr double delaySecondsForTravel(double metres) {
    return kPassesOverTravel * metres / kSpeedOfLightMPerS;
}

// The commanded delay (fs) with the carriage at `positionUm`, δt = 0 at `zeroPositionUm`.
constexpr double delayFsAtCarriage(double positionUm, double zeroPositionUm) {
    return delaySecondsForTravel((positionUm - zeroPositionUm) * 1e-6) * 1e15;
}

}  // namespace cup::sim::optics
