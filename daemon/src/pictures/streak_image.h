#pragma once
// The raw streak image as an operator looks at it: the dark-subtracted sensor frame (sheared
// frames on top of one another), grey, contrast-stretched between its 0.5th and 99.5th
// percentiles so that neither hot pixels nor the dark floor set the scale, under a caption
// with the shot and the stretch. Pure functions; thread-safe.

#include <cup/core/cube.h>
#include <cup/core/expected.h>

#include <cstdint>
#include <string>
#include <vector>

namespace cup::daemon::pictures {

inline constexpr int kStreakCaption = 28;  // caption strip above the image, pixels

struct StreakStretch {
    double low = 0, high = 1;  // the values mapped to 0 and 255
};

// The percentiles of the finite values (high > low always: a flat image gets low + 1).
StreakStretch streakStretch(const core::Image& image);

// PNG (8-bit BGR, grey values): kStreakCaption + H rows, W columns, or wider (at least 360
// and the caption's width; the image sits at the left). An empty image is invalid_params.
Expected<std::vector<std::uint8_t>> renderStreakPng(const core::Image& darkSubtracted,
                                                    const std::string& title);

}  // namespace cup::daemon::pictures
