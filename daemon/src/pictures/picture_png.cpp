#include "picture_png.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <string>

namespace cup::daemon::pictures {

Expected<std::vector<std::uint8_t>> encodePng(const cv::Mat& image) {
    if (image.empty()) return Error::internal("cannot encode an empty picture as PNG");
    std::vector<std::uint8_t> out;
    try {
        // Level 1 as shot.data's other PNGs: a few per cent larger, several times faster.
        if (!cv::imencode(".png", image, out, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
            return Error::internal("PNG encoding of a picture failed");
        }
    } catch (const cv::Exception& e) {
        return Error::internal(std::string("PNG encoding of a picture failed: ") + e.what());
    }
    return out;
}

std::vector<std::size_t> pngShape(const std::vector<std::uint8_t>& png) {
    // 8-byte signature, then the IHDR chunk: length (4), "IHDR", width (4), height (4), bit
    // depth, colour type, all big-endian.
    static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (png.size() < 26 || !std::equal(kSignature, kSignature + 8, png.begin())) return {};
    auto be32 = [&](std::size_t at) {
        return (std::size_t{png[at]} << 24) | (std::size_t{png[at + 1]} << 16) |
               (std::size_t{png[at + 2]} << 8) | std::size_t{png[at + 3]};
    };
    std::size_t channels = 1;
    switch (png[25]) {
        case 2:
            channels = 3;
            break;  // truecolour
        case 4:
            channels = 2;
            break;  // grey + alpha
        case 6:
            channels = 4;
            break;  // truecolour + alpha
        default:
            channels = 1;
            break;  // grey, palette
    }
    return {be32(20), be32(16), channels};
}

}  // namespace cup::daemon::pictures
