#pragma once
// The picture of a delay sweep that an operator looks at: the measured angular velocity Ω
// against the delay δt with ±1 stderr error bars, the sweep fit's line Ω = slope·(δt − t0)
// and the theory line Ω = slope_theory·δt, with axes, ticks, labels and a legend.
// Units are the API's (fs, °/ps). Pure function; thread-safe (OpenCV drawing on a local image).

#include <cup/core/expected.h>
#include <cup/core/sweep_fit.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace cup::daemon::pictures {

struct SweepPlotPoint {
    double delayFs = 0;
    double omegaDegPerPs = 0;
    double omegaStderrDegPerPs = 0;  // 0 or NaN: no error bar
};

// PNG (8-bit BGR) of Ω vs δt. `fit` absent (e.g. fewer than 3 points yet): points and theory
// only. A non-finite theory slope leaves the theory line out. No points at all, or a point
// with a non-finite delay or Ω, is invalid_params naming the point.
Expected<std::vector<std::uint8_t>> renderSweepPlotPng(const std::vector<SweepPlotPoint>& points,
                                                       const std::optional<core::SweepFit>& fit,
                                                       double theorySlopeDegPerPsPerFs);

}  // namespace cup::daemon::pictures
