#include <cup/core/time_axis.h>

#include <cmath>
#include <string>

#include <cup/core/units.h>

namespace cup::core {

TimeAxis TimeAxis::nominal(std::size_t frames, double shearPixelsPerFrame, double frameInterval) {
    TimeAxis a;
    a.rowsPerSecond = shearPixelsPerFrame / frameInterval;
    a.curvature = 0;
    a.centreRow = shearPixelsPerFrame * (static_cast<double>(frames) - 1) / 2;
    return a;
}

double TimeAxis::row(double time) const {
    return centreRow + rowsPerSecond * time + curvature * time * time;
}

double TimeAxis::rowsPerSecondAt(double time) const { return rowsPerSecond + 2 * curvature * time; }

double TimeAxis::nonlinearity(double window) const {
    return curvature * window / (2 * rowsPerSecond);
}

double TimeAxis::nonlinearityStderr(double window) const {
    return curvatureStderr * window / (2 * std::abs(rowsPerSecond));
}

double TimeAxis::relativeSpeedStderr() const {
    return rowsPerSecondStderr / std::abs(rowsPerSecond);
}

double TimeAxis::relativeShotSpeedUncertainty() const {
    return std::hypot(rowsPerSecondStderr, rowsPerSecondShotRms) / std::abs(rowsPerSecond);
}

Status validate(const TimeAxis& axis, double window) {
    const bool finite = std::isfinite(axis.rowsPerSecond) && std::isfinite(axis.curvature) &&
                        std::isfinite(axis.centreRow) && std::isfinite(window) && window > 0;
    if (!finite) {
        return Error::invalidParams("time_axis", "a finite time axis and a window > 0",
                                    std::string("non-finite values"));
    }
    // The slowest point of the sweep is at one of the window's edges.
    const double slowest = axis.rowsPerSecond - std::abs(axis.curvature) * window;
    if (!(axis.rowsPerSecond > 0) || !(slowest > 0)) {
        std::string got = "a speed of ";
        got += toString(axis.rowsPerSecond * units::kPicosecond);
        got += " rows/ps falling to ";
        got += toString(slowest * units::kPicosecond);
        got += " rows/ps at an edge";
        return Error::invalidParams("time_axis",
                                    "a sweep that runs down the sensor all through the window",
                                    got);
    }
    return ok();
}

}  // namespace cup::core
