#pragma once
// A small x–y plot on an OpenCV image: a white canvas, a plot area whose axis ranges end on
// "nice" tick values that cover the data, ticks with labels, axis titles, a title, lines
// clipped to the plot area, points with error bars and a legend. What the angle and sweep
// plots share; neither thread-safe nor thread-bound (one canvas per drawing).
//
// Colours are BGR. Lines are drawn anti-aliased and 3 px wide, so that the pixel on a line's
// centre has the line's own colour (what the tests look for).

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace cup::daemon::pictures {

// Where the data sit on the image: the plot area in pixels (left..right, top..bottom, y down)
// and the data ranges mapped onto it.
struct PlotGeometry {
    int left = 0, top = 0, right = 0, bottom = 0;
    double xMin = 0, xMax = 1, yMin = 0, yMax = 1;
    cv::Rect legend;  // the legend's box (it hides what lies under it); empty: no legend
    double pixelX(double x) const;
    double pixelY(double y) const;
};

// Tick values from `lo` to `hi` at a step of 1, 2 or 5 × 10^k, about `target` of them; the
// first at or below lo, the last at or above hi.
std::vector<double> niceTicks(double lo, double hi, int target = 6);

namespace colors {
inline const cv::Scalar kPoints{170, 80, 20};  // blue: measurements
inline const cv::Scalar kFit{30, 30, 220};     // red: the fitted line
inline const cv::Scalar kTheory{40, 150, 40};  // green: theory
inline const cv::Scalar kAxes{0, 0, 0};
inline const cv::Scalar kGrid{225, 225, 225};
}  // namespace colors

class PlotCanvas {
public:
    // An image of width × height; the data ranges get a 5 % margin, then widen to nice ticks.
    PlotCanvas(int width, int height, double xMin, double xMax, double yMin, double yMax);

    void title(const std::string& text);
    void axes(const std::string& xLabel, const std::string& yLabel);
    // The segment of the line y = y0 + slope (x − x0) across the whole x range, clipped.
    void line(double x0, double y0, double slope, const cv::Scalar& color);
    void point(double x, double y, const cv::Scalar& color);
    void errorBar(double x, double y, double halfHeight, const cv::Scalar& color);
    struct LegendEntry {
        std::string text;
        cv::Scalar color;
        bool line = true;  // false: a point marker
    };
    // Drawn last: in the corner of the plot area where it hides the least.
    void legend(const std::vector<LegendEntry>& entries);

    const PlotGeometry& geometry() const { return geometry_; }
    const cv::Mat& image() const { return image_; }

private:
    cv::Point toPixel(double x, double y) const;

    cv::Mat image_;
    PlotGeometry geometry_;
    std::vector<double> xTicks_, yTicks_;
};

// A number for a tick or a legend: as few digits as make it exact to 4 significant ones.
std::string formatNumber(double v);

}  // namespace cup::daemon::pictures
