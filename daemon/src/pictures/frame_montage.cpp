#include "frame_montage.h"

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "picture_png.h"

namespace cup::daemon::pictures {
namespace {

constexpr std::size_t kMaxTiles = 16;
constexpr int kMinTile = 128;
constexpr int kMaxTile = 320;

const cv::Scalar kBackground(kMontageBackground[0], kMontageBackground[1], kMontageBackground[2]);

// White text with a dark outline: readable on any colour of the map.
void label(cv::Mat& image, const std::string& s, cv::Point at, double scale) {
    cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
}

std::string fixed(double v, int digits) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
    return buffer;
}

// 2 → "2nd", 3 → "3rd", 11 → "11th".
std::string ordinal(std::size_t n) {
    const std::size_t tens = n % 100, units = n % 10;
    const char* suffix = (tens >= 11 && tens <= 13) ? "th"
                         : units == 1               ? "st"
                         : units == 2               ? "nd"
                         : units == 3               ? "rd"
                                                    : "th";
    return std::to_string(n) + suffix;
}

std::string scaleText(double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.3g", v);
    return buffer;
}

}  // namespace

MontageLayout montageLayout(std::size_t frames, std::size_t height, std::size_t width) {
    MontageLayout l;
    if (frames == 0 || height == 0 || width == 0) return l;
    l.step = (frames + kMaxTiles - 1) / kMaxTiles;
    l.tiles = (frames + l.step - 1) / l.step;
    l.columns = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(l.tiles))));
    l.rows = (l.tiles + l.columns - 1) / l.columns;
    // Integer scales only: up by repetition for small frames, down by area for large ones.
    const auto w = static_cast<int>(width), h = static_cast<int>(height);
    const int smaller = std::min(w, h), larger = std::max(w, h);
    if (smaller < kMinTile) {
        const int up = (kMinTile + smaller - 1) / smaller;
        l.tileWidth = w * up;
        l.tileHeight = h * up;
    } else if (larger > kMaxTile) {
        const int down = (larger + 255) / 256;
        l.tileWidth = std::max(1, w / down);
        l.tileHeight = std::max(1, h / down);
    } else {
        l.tileWidth = w;
        l.tileHeight = h;
    }
    const auto c = static_cast<int>(l.columns), r = static_cast<int>(l.rows);
    l.width = std::max(c * l.tileWidth + (c + 1) * l.gap, 360);
    l.height = l.header + r * l.tileHeight + (r + 1) * l.gap + l.footer;
    return l;
}

Expected<std::vector<std::uint8_t>> renderMontagePng(const core::Cube& cube, double frameIntervalPs,
                                                     const std::string& title) {
    const MontageLayout l = montageLayout(cube.frames(), cube.height(), cube.width());
    if (l.tiles == 0) {
        return Error::invalidParams("cube", "a reconstruction with at least one frame",
                                    std::string("an empty cube"));
    }
    if (!std::isfinite(frameIntervalPs) || frameIntervalPs <= 0) {
        return Error::invalidParams("frame_interval_ps", "a positive, finite frame interval",
                                    frameIntervalPs);
    }
    const auto h = static_cast<int>(cube.height()), w = static_cast<int>(cube.width());
    // One scale over the shown frames, so that brightness compares from tile to tile; negative
    // values of a reconstruction (ringing) map to the bottom of the scale.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t t = 0; t < l.tiles; ++t) {
        const float* f = cube.frame(t * l.step);
        for (std::size_t i = 0; i < cube.height() * cube.width(); ++i) {
            if (!std::isfinite(f[i])) continue;
            lo = std::min(lo, static_cast<double>(f[i]));
            hi = std::max(hi, static_cast<double>(f[i]));
        }
    }
    if (!std::isfinite(lo)) lo = hi = 0;  // nothing finite: every tile at the bottom
    lo = std::max(lo, 0.0);
    if (hi <= lo) hi = lo + 1;
    const double scale = 255.0 / (hi - lo);

    cv::Mat picture(l.height, l.width, CV_8UC3, kBackground);
    cv::Mat grey(h, w, CV_8UC1), coloured, sized;
    for (std::size_t t = 0; t < l.tiles; ++t) {
        const std::size_t k = t * l.step;
        const float* f = cube.frame(k);
        for (int i = 0; i < h; ++i) {
            auto* out = grey.ptr<std::uint8_t>(i);
            for (int j = 0; j < w; ++j) {
                const float v = f[static_cast<std::size_t>(i) * cube.width() + j];
                const double s = std::isfinite(v) ? (v - lo) * scale : 0.0;
                out[j] = static_cast<std::uint8_t>(std::lround(std::clamp(s, 0.0, 255.0)));
            }
        }
        cv::applyColorMap(grey, coloured, cv::COLORMAP_JET);
        if (l.tileWidth == w && l.tileHeight == h) {
            sized = coloured;
        } else {
            cv::resize(coloured, sized, {l.tileWidth, l.tileHeight}, 0, 0,
                       l.tileWidth > w ? cv::INTER_NEAREST : cv::INTER_AREA);
        }
        const int col = static_cast<int>(t % l.columns), row = static_cast<int>(t / l.columns);
        const int x = l.gap + col * (l.tileWidth + l.gap);
        const int y = l.header + l.gap + row * (l.tileHeight + l.gap);
        sized.copyTo(picture(cv::Rect(x, y, l.tileWidth, l.tileHeight)));
        const double timePs = units::secondsToPs(
            core::frameTime(k, cube.frames(), units::psToSeconds(frameIntervalPs)));
        label(picture, std::string("#") + std::to_string(k) + "  " + fixed(timePs, 1) + " ps",
              {x + 5, y + 18}, 0.5);
    }
    label(picture,
          title + (title.empty() ? "" : "  ") + "every " +
              (l.step == 1 ? std::string("frame") : ordinal(l.step) + " frame") + " of " +
              std::to_string(cube.frames()),
          {l.gap + 2, 21}, 0.55);

    // Colour bar: the map from lo to hi with its ends labelled.
    const int barTop = l.height - l.footer + 8, barHeight = 14;
    const int barLeft = l.gap + 80, barWidth = std::max(40, l.width - 2 * barLeft);
    cv::Mat ramp(1, barWidth, CV_8UC1);
    for (int j = 0; j < barWidth; ++j) {
        ramp.at<std::uint8_t>(0, j) =
            static_cast<std::uint8_t>(j * 255 / std::max(1, barWidth - 1));
    }
    cv::Mat rampColour;
    cv::applyColorMap(ramp, rampColour, cv::COLORMAP_JET);
    cv::resize(rampColour, rampColour, {barWidth, barHeight}, 0, 0, cv::INTER_NEAREST);
    rampColour.copyTo(picture(cv::Rect(barLeft, barTop, barWidth, barHeight)));
    label(picture, scaleText(lo), {l.gap + 2, barTop + 12}, 0.45);
    label(picture, scaleText(hi), {barLeft + barWidth + 6, barTop + 12}, 0.45);
    label(picture, "intensity, one scale for all tiles", {barLeft, barTop + barHeight + 16}, 0.45);
    return encodePng(picture);
}

}  // namespace cup::daemon::pictures
