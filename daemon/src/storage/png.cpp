#include <cup/daemon/array_encoding.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "png_encoder.h"

namespace cup::daemon {

Expected<std::vector<std::uint8_t>> storage::encodePng(const cv::Mat& image) {
    if (image.empty()) return Error::internal("cannot encode an empty image as PNG");
    std::vector<std::uint8_t> out;
    try {
        if (!cv::imencode(".png", image, out, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
            return Error::internal("PNG encoding failed");
        }
    } catch (const cv::Exception& e) {
        return Error::internal(std::string("PNG encoding failed: ") + e.what());
    }
    return out;
}

namespace {

using storage::encodePng;

Error emptyImage(const char* what) {
    return Error::invalidParams(what, "a non-empty 2-D image", std::string("0 pixels"),
                                std::string("cannot encode an empty ") + what + " as PNG");
}

int toInt(std::size_t n) { return static_cast<int>(n); }

}  // namespace

Expected<std::vector<std::uint8_t>> pngBytes(const core::RawFrame& frame) {
    if (frame.pixels.empty() || frame.pixels.size() != frame.height * frame.width) {
        return emptyImage("raw");
    }
    // imencode only reads; cv::Mat has no const view, hence the cast.
    const cv::Mat view(toInt(frame.height), toInt(frame.width), CV_16UC1,
                       const_cast<std::uint16_t*>(frame.pixels.data()));
    return encodePng(view);
}

Expected<std::vector<std::uint8_t>> pngBytes(const core::Image& image) {
    if (image.size() == 0) return emptyImage("image");
    float lo = std::numeric_limits<float>::infinity();
    float hi = -std::numeric_limits<float>::infinity();
    const float* data = image.data();
    for (std::size_t i = 0; i < image.size(); ++i) {
        if (!std::isfinite(data[i])) continue;
        lo = std::min(lo, data[i]);
        hi = std::max(hi, data[i]);
    }
    const double scale = hi > lo ? 65535.0 / (static_cast<double>(hi) - lo) : 0.0;
    cv::Mat grey(toInt(image.height()), toInt(image.width()), CV_16UC1);
    for (std::size_t i = 0; i < image.height(); ++i) {
        const float* row = image.row(i);
        auto* out = grey.ptr<std::uint16_t>(toInt(i));
        for (std::size_t j = 0; j < image.width(); ++j) {
            const double v = std::isfinite(row[j]) ? (row[j] - lo) * scale : 0.0;
            out[j] = static_cast<std::uint16_t>(std::lround(std::clamp(v, 0.0, 65535.0)));
        }
    }
    return encodePng(grey);
}

Expected<std::vector<std::uint8_t>> pngBytesMask(const std::vector<std::uint8_t>& mask,
                                                 std::size_t height, std::size_t width) {
    if (mask.empty() || mask.size() != height * width) return emptyImage("mask");
    cv::Mat grey(toInt(height), toInt(width), CV_8UC1);
    for (std::size_t i = 0; i < height; ++i) {
        auto* out = grey.ptr<std::uint8_t>(toInt(i));
        for (std::size_t j = 0; j < width; ++j) out[j] = mask[i * width + j] != 0 ? 255 : 0;
    }
    return encodePng(grey);
}

}  // namespace cup::daemon
