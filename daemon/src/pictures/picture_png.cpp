#include "picture_png.h"

#include <algorithm>
#include <string>

namespace cup::daemon::pictures {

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
