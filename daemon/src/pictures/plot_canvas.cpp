#include "plot_canvas.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace cup::daemon::pictures {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickScale = 0.45;
constexpr double kLabelScale = 0.55;
constexpr int kLineWidth = 3;

// Liang–Barsky clipping of the segment (x0, y0)–(x1, y1) to the box; false if nothing is left.
bool clip(double& x0, double& y0, double& x1, double& y1, double left, double right, double top,
          double bottom) {
    double t0 = 0, t1 = 1;
    const double dx = x1 - x0, dy = y1 - y0;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {x0 - left, right - x0, y0 - top, bottom - y0};
    for (int k = 0; k < 4; ++k) {
        if (p[k] == 0) {
            if (q[k] < 0) return false;
            continue;
        }
        const double t = q[k] / p[k];
        if (p[k] < 0) {
            t0 = std::max(t0, t);
        } else {
            t1 = std::min(t1, t);
        }
        if (t0 > t1) return false;
    }
    const double ax = x0, ay = y0;
    x0 = ax + t0 * dx;
    y0 = ay + t0 * dy;
    x1 = ax + t1 * dx;
    y1 = ay + t1 * dy;
    return true;
}

void text(cv::Mat& image, const std::string& s, cv::Point at, double scale, int thickness = 1) {
    cv::putText(image, s, at, kFont, scale, colors::kAxes, thickness, cv::LINE_AA);
}

cv::Size textSize(const std::string& s, double scale, int thickness = 1) {
    int baseline = 0;
    return cv::getTextSize(s, kFont, scale, thickness, &baseline);
}

}  // namespace

double PlotGeometry::pixelX(double x) const {
    return left + (x - xMin) / (xMax - xMin) * (right - left);
}

double PlotGeometry::pixelY(double y) const {
    return bottom - (y - yMin) / (yMax - yMin) * (bottom - top);
}

std::vector<double> niceTicks(double lo, double hi, int target) {
    if (!(hi > lo)) {
        // A single value: a unit-wide range about it (or about 0).
        const double half = lo == 0 ? 1.0 : std::abs(lo) * 0.5;
        lo -= half;
        hi += half;
    }
    const double raw = (hi - lo) / std::max(target - 1, 1);
    const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
    double step = magnitude;
    for (double m : {1.0, 2.0, 5.0, 10.0}) {
        step = m * magnitude;
        if (step >= raw) break;
    }
    std::vector<double> ticks;
    const double first = std::floor(lo / step) * step;
    for (double v = first; v < hi + step * 0.999; v += step) {
        ticks.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);  // no "-0"
        if (ticks.size() > 100) break;
    }
    if (ticks.size() < 2) ticks.push_back(first + step);
    return ticks;
}

std::string formatNumber(double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.4g", v);
    return buffer;
}

PlotCanvas::PlotCanvas(int width, int height, double xMin, double xMax, double yMin, double yMax)
    : image_(height, width, CV_8UC3, cv::Scalar(255, 255, 255)) {
    const double mx = (xMax - xMin) * 0.05, my = (yMax - yMin) * 0.05;
    xTicks_ = niceTicks(xMin - mx, xMax + mx);
    yTicks_ = niceTicks(yMin - my, yMax + my);
    geometry_.xMin = xTicks_.front();
    geometry_.xMax = xTicks_.back();
    geometry_.yMin = yTicks_.front();
    geometry_.yMax = yTicks_.back();
    // Room for the y tick labels on the left, the x labels below, the title above.
    int widest = 0;
    for (double t : yTicks_) widest = std::max(widest, textSize(formatNumber(t), kTickScale).width);
    geometry_.left = 40 + widest;
    geometry_.right = width - 20;
    geometry_.top = 58;  // the title, then the y axis label above the plot area
    geometry_.bottom = height - 55;
}

cv::Point PlotCanvas::toPixel(double x, double y) const {
    return {static_cast<int>(std::lround(geometry_.pixelX(x))),
            static_cast<int>(std::lround(geometry_.pixelY(y)))};
}

void PlotCanvas::title(const std::string& s) {
    const cv::Size size = textSize(s, kLabelScale, 1);
    text(image_, s, {std::max(4, (image_.cols - size.width) / 2), 22}, kLabelScale, 1);
}

void PlotCanvas::axes(const std::string& xLabel, const std::string& yLabel) {
    const PlotGeometry& g = geometry_;
    for (double t : xTicks_) {
        const int x = toPixel(t, 0).x;
        cv::line(image_, {x, g.top}, {x, g.bottom}, colors::kGrid, 1);
        cv::line(image_, {x, g.bottom}, {x, g.bottom + 5}, colors::kAxes, 1);
        const std::string s = formatNumber(t);
        text(image_, s, {x - textSize(s, kTickScale).width / 2, g.bottom + 20}, kTickScale);
    }
    for (double t : yTicks_) {
        const int y = toPixel(0, t).y;
        cv::line(image_, {g.left, y}, {g.right, y}, colors::kGrid, 1);
        cv::line(image_, {g.left - 5, y}, {g.left, y}, colors::kAxes, 1);
        const std::string s = formatNumber(t);
        const cv::Size size = textSize(s, kTickScale);
        text(image_, s, {g.left - 8 - size.width, y + size.height / 2}, kTickScale);
    }
    cv::rectangle(image_, {g.left, g.top}, {g.right, g.bottom}, colors::kAxes, 1);
    const cv::Size xs = textSize(xLabel, kLabelScale);
    text(image_, xLabel, {(g.left + g.right - xs.width) / 2, image_.rows - 12}, kLabelScale);
    // The y label across the top-left corner: Hershey text cannot be rotated in place.
    text(image_, yLabel, {8, g.top - 10}, kLabelScale);
}

void PlotCanvas::line(double x0, double y0, double slope, const cv::Scalar& color) {
    const PlotGeometry& g = geometry_;
    double ax = g.pixelX(g.xMin), ay = g.pixelY(y0 + slope * (g.xMin - x0));
    double bx = g.pixelX(g.xMax), by = g.pixelY(y0 + slope * (g.xMax - x0));
    if (!std::isfinite(ay) || !std::isfinite(by)) return;
    // Clip in pixels (a steep line's far ends would overflow int).
    if (!clip(ax, ay, bx, by, g.left, g.right, g.top, g.bottom)) return;
    // Sub-pixel endpoints (shift 4) so that the drawn line is the line, not a rounded one.
    constexpr int kShift = 4;
    auto fixed = [](double v) { return static_cast<int>(std::lround(v * (1 << kShift))); };
    cv::line(image_, {fixed(ax), fixed(ay)}, {fixed(bx), fixed(by)}, color, kLineWidth, cv::LINE_AA,
             kShift);
}

void PlotCanvas::point(double x, double y, const cv::Scalar& color) {
    cv::circle(image_, toPixel(x, y), 4, color, cv::FILLED, cv::LINE_AA);
}

void PlotCanvas::errorBar(double x, double y, double halfHeight, const cv::Scalar& color) {
    if (!(halfHeight > 0) || !std::isfinite(halfHeight)) return;
    const PlotGeometry& g = geometry_;
    const int px = toPixel(x, y).x;
    const int lo = std::clamp(toPixel(x, y - halfHeight).y, g.top, g.bottom);
    const int hi = std::clamp(toPixel(x, y + halfHeight).y, g.top, g.bottom);
    cv::line(image_, {px, lo}, {px, hi}, color, 1, cv::LINE_8);
    cv::line(image_, {px - 4, lo}, {px + 4, lo}, color, 1, cv::LINE_8);
    cv::line(image_, {px - 4, hi}, {px + 4, hi}, color, 1, cv::LINE_8);
}

void PlotCanvas::legend(const std::vector<LegendEntry>& entries) {
    if (entries.empty()) return;
    int width = 0;
    for (const auto& e : entries) width = std::max(width, textSize(e.text, kTickScale).width);
    const int rowHeight = 20;
    const int boxW = width + 50, boxH = rowHeight * static_cast<int>(entries.size()) + 8;
    // The corner of the plot area where the box hides the least of what is drawn already.
    const PlotGeometry& g = geometry_;
    const cv::Point corners[4] = {{g.left + 8, g.top + 8},
                                  {g.right - 8 - boxW, g.top + 8},
                                  {g.left + 8, g.bottom - 8 - boxH},
                                  {g.right - 8 - boxW, g.bottom - 8 - boxH}};
    cv::Point corner = corners[0];
    long fewest = -1;
    for (const cv::Point& c : corners) {
        const cv::Rect box =
            cv::Rect(c, cv::Size(boxW, boxH)) & cv::Rect(0, 0, image_.cols, image_.rows);
        long covered = 0;
        for (int y = box.y; y < box.y + box.height; ++y) {
            const auto* row = image_.ptr<cv::Vec3b>(y);
            for (int x = box.x; x < box.x + box.width; ++x) {
                const cv::Vec3b& v = row[x];
                covered += v[0] < 200 || v[1] < 200 || v[2] < 200 ? 1 : 0;  // not white or grid
            }
        }
        if (fewest < 0 || covered < fewest) {
            fewest = covered;
            corner = c;
        }
    }
    geometry_.legend = {corner.x, corner.y, boxW + 1, boxH + 1};
    cv::rectangle(image_, corner, corner + cv::Point(boxW, boxH), cv::Scalar(255, 255, 255),
                  cv::FILLED);
    cv::rectangle(image_, corner, corner + cv::Point(boxW, boxH), cv::Scalar(160, 160, 160), 1);
    for (std::size_t k = 0; k < entries.size(); ++k) {
        const int y = corner.y + 4 + rowHeight * static_cast<int>(k) + rowHeight / 2;
        const auto& e = entries[k];
        if (e.line) {
            cv::line(image_, {corner.x + 8, y}, {corner.x + 36, y}, e.color, kLineWidth,
                     cv::LINE_AA);
        } else {
            cv::circle(image_, {corner.x + 22, y}, 4, e.color, cv::FILLED, cv::LINE_AA);
        }
        text(image_, e.text, {corner.x + 44, y + 5}, kTickScale);
    }
}

}  // namespace cup::daemon::pictures
