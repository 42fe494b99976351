#include <cup/daemon/array_encoding.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace cup::daemon {

core::Image montage(const core::Cube& cube) {
    const std::size_t frames = cube.frames();
    if (cube.size() == 0) return {};
    const auto columns =
        static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(frames))));
    const std::size_t rows = (frames + columns - 1) / columns;
    const std::size_t h = cube.height();
    const std::size_t w = cube.width();

    float lo = std::numeric_limits<float>::infinity();
    float hi = -std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < cube.size(); ++i) {
        const float v = cube.data()[i];
        if (!std::isfinite(v)) continue;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    }
    const float scale = hi > lo ? 1.0f / (hi - lo) : 0.0f;

    core::Image out(rows * h + rows - 1, columns * w + columns - 1);
    out.fill(1.0f);
    for (std::size_t b = 0; b < rows * columns; ++b) {
        const std::size_t top = (b / columns) * (h + 1);
        const std::size_t left = (b % columns) * (w + 1);
        for (std::size_t i = 0; i < h; ++i) {
            float* dst = out.row(top + i) + left;
            if (b >= frames) {
                std::fill(dst, dst + w, 0.0f);
                continue;
            }
            const float* src = cube.frame(b) + i * w;
            for (std::size_t j = 0; j < w; ++j) {
                dst[j] = std::isfinite(src[j]) ? (src[j] - lo) * scale : 0.0f;
            }
        }
    }
    return out;
}

}  // namespace cup::daemon
