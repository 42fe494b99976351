#pragma once
// The pictures' PNG encoding (storage's one encoder), a PNG's shape for shot.data, and the drawn
// plot that tests inspect beside its bytes. Pure functions; thread-safe.

#include <cup/core/expected.h>

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "../storage/png_encoder.h"
#include "plot_canvas.h"

namespace cup::daemon::pictures {

using storage::encodePng;

// {height, width, channels} from a PNG's header (IHDR); empty if the bytes are no PNG.
std::vector<std::size_t> pngShape(const std::vector<std::uint8_t>& png);

struct RenderedPlot {
    std::vector<std::uint8_t> png;
    PlotGeometry geometry;  // where the data lie on the image
};

}  // namespace cup::daemon::pictures
