#pragma once
// The one PNG encoder of the daemon (shot.data's arrays and the operator's pictures): OpenCV at
// deflate level 1, because these images are for looking at and speed matters more than the
// last 10 %. 8- or 16-bit, grey or BGR. Pure function; thread-safe.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include <cup/core/expected.h>

namespace cup::daemon::storage {

// internal error for an empty image or a failed encoding (OpenCV's words in the message).
Expected<std::vector<std::uint8_t>> encodePng(const cv::Mat& image);

}  // namespace cup::daemon::storage
