#pragma once
// The angle-vs-time picture of one shot: the reconstruction route's petal angles per frame
// (analysis.times_ps / angles_deg) as points, the reported Ω as a line (the model fit's, or the
// reconstruction route's when that is the method) and the theory line, each placed at the
// offset that fits the points best (the angles are relative to the brightest frame; only the
// slopes carry physics). Units are the API's (ps, degrees, °/ps). Pure function; thread-safe.

#include <cup/core/expected.h>

#include <cstdint>
#include <string>
#include <vector>

namespace cup::daemon::pictures {

struct AnglePlotInput {
    std::vector<double> timesPs;
    std::vector<double> anglesDeg;
    double omegaDegPerPs = 0;        // NaN: no line
    double omegaStderrDegPerPs = 0;  // NaN: not shown
    std::string method;              // "model-fit" / "reconstruction": names the line
    double theoryOmegaDegPerPs = 0;  // NaN: no theory line
    std::string title;               // e.g. the shot id and delay
};

// PNG (8-bit BGR). Fewer than 2 points, arrays of different lengths or a non-finite time or
// angle is invalid_params naming the field.
Expected<std::vector<std::uint8_t>> renderAnglePlotPng(const AnglePlotInput& input);

}  // namespace cup::daemon::pictures
