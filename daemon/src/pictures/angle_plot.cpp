#include "angle_plot.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "plot_render.h"

namespace cup::daemon::pictures {
namespace {

Status validate(const AnglePlotInput& in) {
    if (in.timesPs.size() != in.anglesDeg.size()) {
        return Error::invalidParams(
            "angles_deg",
            std::string("one angle per time (") + std::to_string(in.timesPs.size()) + ")",
            static_cast<std::int64_t>(in.anglesDeg.size()));
    }
    if (in.timesPs.size() < 2) {
        return Error::invalidParams("times_ps", "at least 2 measured angles to plot",
                                    static_cast<std::int64_t>(in.timesPs.size()));
    }
    for (std::size_t i = 0; i < in.timesPs.size(); ++i) {
        if (!std::isfinite(in.timesPs[i])) {
            return Error::invalidParams(std::string("times_ps[") + std::to_string(i) + "]",
                                        "a finite time", in.timesPs[i]);
        }
        if (!std::isfinite(in.anglesDeg[i])) {
            return Error::invalidParams(std::string("angles_deg[") + std::to_string(i) + "]",
                                        "a finite angle", in.anglesDeg[i]);
        }
    }
    return ok();
}

// The offset of a line of given slope through the points in the least-squares sense.
double bestOffset(const AnglePlotInput& in, double slope) {
    double sum = 0;
    for (std::size_t i = 0; i < in.timesPs.size(); ++i) {
        sum += in.anglesDeg[i] - slope * in.timesPs[i];
    }
    return sum / static_cast<double>(in.timesPs.size());
}

std::string omegaText(double omega, double stderrValue) {
    std::string s = formatNumber(omega);
    if (std::isfinite(stderrValue) && stderrValue > 0) s += " +/- " + formatNumber(stderrValue);
    return s + " deg/ps";
}

}  // namespace

Expected<RenderedPlot> renderAnglePlot(const AnglePlotInput& in) {
    CUP_TRY(validate(in));
    const auto [tLo, tHi] = std::minmax_element(in.timesPs.begin(), in.timesPs.end());
    const auto [aLo, aHi] = std::minmax_element(in.anglesDeg.begin(), in.anglesDeg.end());
    PlotCanvas canvas(kPlotWidth, kPlotHeight, *tLo, *tHi, *aLo, *aHi);
    canvas.title(in.title.empty() ? "petal angle vs time" : in.title);
    canvas.axes("frame time (ps)", "petal angle (deg), CCW");
    std::vector<PlotCanvas::LegendEntry> legend{
        {"measured (reconstructed frames)", colors::kPoints, false}};
    if (std::isfinite(in.theoryOmegaDegPerPs)) {
        canvas.line(0, bestOffset(in, in.theoryOmegaDegPerPs), in.theoryOmegaDegPerPs,
                    colors::kTheory);
        legend.push_back({"theory: " + omegaText(in.theoryOmegaDegPerPs, 0), colors::kTheory});
    }
    if (std::isfinite(in.omegaDegPerPs)) {
        canvas.line(0, bestOffset(in, in.omegaDegPerPs), in.omegaDegPerPs, colors::kFit);
        legend.push_back({(in.method.empty() ? std::string("fit") : in.method) + ": " +
                              omegaText(in.omegaDegPerPs, in.omegaStderrDegPerPs),
                          colors::kFit});
    }
    for (std::size_t i = 0; i < in.timesPs.size(); ++i) {
        canvas.point(in.timesPs[i], in.anglesDeg[i], colors::kPoints);
    }
    canvas.legend(legend);
    auto png = encodePng(canvas.image());
    if (!png) return fail(std::move(png).error());
    return RenderedPlot{std::move(*png), canvas.geometry()};
}

Expected<std::vector<std::uint8_t>> renderAnglePlotPng(const AnglePlotInput& input) {
    auto plot = renderAnglePlot(input);
    if (!plot) return fail(std::move(plot).error());
    return std::move(plot->png);
}

}  // namespace cup::daemon::pictures
