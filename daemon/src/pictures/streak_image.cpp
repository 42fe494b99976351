#include "streak_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "picture_png.h"

namespace cup::daemon::pictures {
namespace {

constexpr double kLowFraction = 0.005;
constexpr double kHighFraction = 0.995;
constexpr int kMinWidth = 360;

double quantile(std::vector<float>& values, double fraction) {
    const auto k =
        static_cast<std::size_t>(std::lround(fraction * static_cast<double>(values.size() - 1)));
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
    return values[k];
}

}  // namespace

StreakStretch streakStretch(const core::Image& image) {
    std::vector<float> values;
    values.reserve(image.size());
    for (std::size_t i = 0; i < image.size(); ++i) {
        if (std::isfinite(image.data()[i])) values.push_back(image.data()[i]);
    }
    StreakStretch s;
    if (values.empty()) return s;
    s.low = quantile(values, kLowFraction);
    s.high = quantile(values, kHighFraction);
    if (!(s.high > s.low)) s.high = s.low + 1;
    return s;
}

Expected<std::vector<std::uint8_t>> renderStreakPng(const core::Image& image,
                                                    const std::string& title) {
    if (image.size() == 0) {
        return Error::invalidParams("streak", "a non-empty sensor frame", std::string("0 pixels"));
    }
    const StreakStretch s = streakStretch(image);
    const double scale = 255.0 / (s.high - s.low);
    const auto h = static_cast<int>(image.height()), w = static_cast<int>(image.width());
    char stretch[96];
    std::snprintf(stretch, sizeof stretch, "  dark-subtracted, %.4g..%.4g ADU", s.low, s.high);
    const std::string caption = title + stretch;
    int baseline = 0;
    const int captionWidth =
        cv::getTextSize(caption, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &baseline).width + 8;
    cv::Mat picture(kStreakCaption + h, std::max({w, kMinWidth, captionWidth}), CV_8UC3,
                    cv::Scalar(0, 0, 0));
    for (int i = 0; i < h; ++i) {
        const float* row = image.row(static_cast<std::size_t>(i));
        auto* out = picture.ptr<cv::Vec3b>(kStreakCaption + i);
        for (int j = 0; j < w; ++j) {
            const double v = std::isfinite(row[j]) ? (row[j] - s.low) * scale : 0.0;
            const auto g = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
            out[j] = {g, g, g};
        }
    }
    cv::putText(picture, caption, {4, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    return encodePng(picture);
}

}  // namespace cup::daemon::pictures
