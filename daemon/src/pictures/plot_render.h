#pragma once
// The plots with their geometry (where the data lie on the image), for the tests and for
// callers that annotate further; sweep_plot.h and angle_plot.h give the PNG bytes alone.
// Pure functions; thread-safe.

#include <cup/core/expected.h>
#include <cup/core/sweep_fit.h>

#include <optional>
#include <string>
#include <vector>

#include "angle_plot.h"
#include "picture_png.h"
#include "sweep_plot.h"

namespace cup::daemon::pictures {

inline constexpr int kPlotWidth = 900;
inline constexpr int kPlotHeight = 560;

Expected<RenderedPlot> renderSweepPlot(const std::vector<SweepPlotPoint>& points,
                                       const std::optional<core::SweepFit>& fit,
                                       double theorySlopeDegPerPsPerFs);

Expected<RenderedPlot> renderAnglePlot(const AnglePlotInput& input);

}  // namespace cup::daemon::pictures
