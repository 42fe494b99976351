#pragma once
// The pictures' PNG encoding (8-bit BGR or grey, fast deflate: they are for looking at) and the
// drawn plot that tests inspect beside its bytes. Pure functions; thread-safe.

#include <cup/core/expected.h>

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "plot_canvas.h"

namespace cup::daemon::pictures {

Expected<std::vector<std::uint8_t>> encodePng(const cv::Mat& image);

// {height, width, channels} from a PNG's header (IHDR); empty if the bytes are no PNG.
std::vector<std::size_t> pngShape(const std::vector<std::uint8_t>& png);

struct RenderedPlot {
    std::vector<std::uint8_t> png;
    PlotGeometry geometry;  // where the data lie on the image
};

}  // namespace cup::daemon::pictures
