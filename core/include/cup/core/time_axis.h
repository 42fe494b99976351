#pragma once
// The streak camera's time axis (PHYSICS.md, "Beyond the default world"): light arriving at t
// (s from the sweep window's centre) lands
//   row(t) = centreRow + rowsPerSecond·t + curvature·t²
// rows below the row the Focus-mode image puts the same scene row on, for |t| < T/2 with
// T = B·Δt_f (the streak unit's time range: the sweep lasts that long whatever its speed).
// The nominal axis is the sweep the config names: s/Δt_f rows per second, no curvature, the
// window centre s(B − 1)/2 rows down; calibrate.sweep measures the real one
// (time_axis_calibration.h). Ω is an angle per time, so a relative error of rowsPerSecond
// is the same relative error of Ω. Value type; thread-safe as a value.

#include <cstddef>

#include <cup/core/expected.h>

namespace cup::core {

struct TimeAxis {
    double rowsPerSecond = 0.5e12;  // at the window centre
    double curvature = 0;           // rows per s²
    double centreRow = 15.5;        // rows below the Focus image at t = 0
    // Standard errors; 0 for an axis taken as given (the nominal one).
    double rowsPerSecondStderr = 0;
    double curvatureStderr = 0;
    double centreRowStderr = 0;
    // How much one shot's speed scatters about rowsPerSecond (sweep jitter, as calibrate.sweep
    // saw it over its shots; 0 when unknown): one shot's Ω carries this beside the stderr.
    double rowsPerSecondShotRms = 0;

    static TimeAxis nominal(std::size_t frames, double shearPixelsPerFrame, double frameInterval);

    double row(double time) const;
    double rowsPerSecondAt(double time) const;  // d row / dt
    // η of PHYSICS.md: the deviation from the linear sweep at the window's edges over half the
    // rows the window spans, curvature·(T/2)² / (rowsPerSecond·T/2).
    double nonlinearity(double window) const;
    double nonlinearityStderr(double window) const;
    double relativeSpeedStderr() const;  // rowsPerSecondStderr / rowsPerSecond
    // One shot's relative speed uncertainty: the stderr and the shot-to-shot rms together.
    double relativeShotSpeedUncertainty() const;
};

// Finite, sweeping downward (row increasing) all through the window of `window` seconds.
Status validate(const TimeAxis& axis, double window);

}  // namespace cup::core
