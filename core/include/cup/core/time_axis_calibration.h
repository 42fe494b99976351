#pragma once
// calibrate.sweep's measurement of the time axis (time_axis.h) from three kinds of
// dark-subtracted frames of one small spot, as a lab takes them:
// - Focus mode: the spot where the Focus image puts it, the reference row y_f;
// - Operate mode, the spot lit constantly: a streak over the whole window. Light arrives
//   evenly in time, so the streak's centroid is y_f + the axis' mean over the window,
//   centreRow + curvature·T²/12 — exact whatever the blur (interpolation and blur keep
//   centroids). This fixes the time origin at the window's centre;
// - Operate mode, an etalon's pulse train of known spacing Δ: pulse k lands at
//   y_f + row(t0 + kΔ). The common offset t0 (trigger jitter) is unknown, so each shot's
//   pulse rows are fitted by A + Bk + Ck²: C = curvature·Δ², B = (rowsPerSecond +
//   2·curvature·t0)Δ, A = row(t0) − y_f; with centreRow from the streak, t0 follows from A and
//   then rowsPerSecond from B.
// The shots are averaged; stderrs come from their scatter (and from the fits' residuals when
// there is one shot only). Pure function; reentrant.

#include <cstddef>
#include <string>
#include <vector>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/time_axis.h>

namespace cup::core {

struct TimeAxisCalibrationInput {
    std::vector<Image> focus;        // ≥ 1, Focus mode
    std::vector<Image> window;       // ≥ 1, Operate mode, the spot lit constantly
    std::vector<Image> pulseTrains;  // ≥ 1, Operate mode, the etalon's pulse train
    double pulseSpacing = 0;         // s: the etalon's round trip
    // The nominal sweep: the window T = B·Δt_f, and s/Δt_f to tell one pulse from the next.
    std::size_t frames = 32;
    double frameInterval = 2e-12;
    double shearPixelsPerFrame = 1;
};

struct TimeAxisCalibration {
    TimeAxis axis;
    double nonlinearity = 0;  // η (PHYSICS.md), and its stderr
    double nonlinearityStderr = 0;
    double spotColumn = 0;
    double focusRow = 0;            // y_f
    double windowCentroidRow = 0;   // the constant spot's streak
    std::vector<std::size_t> pulsesPerShot;
    std::vector<double> pulseOffsets;  // t0 of each shot, s: the train's first pulse k = 0
    double residualRmsRows = 0;        // pulse rows about each shot's quadratic
    std::vector<std::string> warnings;
};

// Bad input (no frames of a kind, shapes that differ, a spacing ≤ 0, no spot, fewer than four
// pulses in a shot) is an Error naming it.
Expected<TimeAxisCalibration> calibrateTimeAxis(const TimeAxisCalibrationInput& input);

}  // namespace cup::core
