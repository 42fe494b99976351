#include "sweep_plot.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "plot_render.h"

namespace cup::daemon::pictures {

Expected<RenderedPlot> renderSweepPlot(const std::vector<SweepPlotPoint>& points,
                                       const std::optional<core::SweepFit>& fit,
                                       double theorySlopeDegPerPsPerFs) {
    if (points.empty()) {
        return Error::invalidParams("points", "at least one sweep point to plot", std::int64_t{0});
    }
    double xLo = points.front().delayFs, xHi = xLo;
    double yLo = points.front().omegaDegPerPs, yHi = yLo;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const SweepPlotPoint& p = points[i];
        if (!std::isfinite(p.delayFs)) {
            return Error::invalidParams(std::string("points[") + std::to_string(i) + "].delay_fs",
                                        "a finite delay", p.delayFs);
        }
        if (!std::isfinite(p.omegaDegPerPs)) {
            return Error::invalidParams(
                std::string("points[") + std::to_string(i) + "].omega_deg_per_ps",
                "a finite angular velocity", p.omegaDegPerPs);
        }
        const double e = std::isfinite(p.omegaStderrDegPerPs) && p.omegaStderrDegPerPs > 0
                             ? p.omegaStderrDegPerPs
                             : 0.0;
        xLo = std::min(xLo, p.delayFs);
        xHi = std::max(xHi, p.delayFs);
        yLo = std::min(yLo, p.omegaDegPerPs - e);
        yHi = std::max(yHi, p.omegaDegPerPs + e);
    }
    PlotCanvas canvas(kPlotWidth, kPlotHeight, xLo, xHi, yLo, yHi);
    canvas.title(std::string("angular velocity vs delay (") + std::to_string(points.size()) +
                 " points)");
    canvas.axes("delay (fs)", "omega (deg/ps)");
    std::vector<PlotCanvas::LegendEntry> legend{{"measured +/- 1 stderr", colors::kPoints, false}};
    if (std::isfinite(theorySlopeDegPerPsPerFs)) {
        canvas.line(0, 0, theorySlopeDegPerPsPerFs, colors::kTheory);
        legend.push_back({"theory: slope " + formatNumber(theorySlopeDegPerPsPerFs) +
                              " deg/ps per fs, time zero 0",
                          colors::kTheory});
    }
    if (fit) {
        canvas.line(fit->timeZeroFs, 0, fit->slopeDegPerPsPerFs, colors::kFit);
        legend.push_back({"fit: slope " + formatNumber(fit->slopeDegPerPsPerFs) +
                              " deg/ps per fs, time zero " + formatNumber(fit->timeZeroFs) +
                              " +/- " + formatNumber(fit->timeZeroStderrFs) + " fs",
                          colors::kFit});
    }
    for (const SweepPlotPoint& p : points) {
        canvas.errorBar(p.delayFs, p.omegaDegPerPs, p.omegaStderrDegPerPs, colors::kPoints);
        canvas.point(p.delayFs, p.omegaDegPerPs, colors::kPoints);
    }
    canvas.legend(legend);
    auto png = encodePng(canvas.image());
    if (!png) return fail(std::move(png).error());
    return RenderedPlot{std::move(*png), canvas.geometry()};
}

Expected<std::vector<std::uint8_t>> renderSweepPlotPng(const std::vector<SweepPlotPoint>& points,
                                                       const std::optional<core::SweepFit>& fit,
                                                       double theorySlopeDegPerPsPerFs) {
    auto plot = renderSweepPlot(points, fit, theorySlopeDegPerPsPerFs);
    if (!plot) return fail(std::move(plot).error());
    return std::move(plot->png);
}

}  // namespace cup::daemon::pictures
