#pragma once
// The operator's montage of a reconstruction: every k-th frame (k chosen so that about 8–16
// tiles show), false colour (the jet map of the paper's figures) on one scale common to all
// shown frames, each tile labelled with its frame number and mid time, a colour bar with the
// scale below. Distinct from storage's plain montage (every frame, 16-bit grey, for analysis).
// Pure functions; thread-safe.

#include <cup/core/cube.h>
#include <cup/core/expected.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cup::daemon::pictures {

struct MontageLayout {
    std::size_t step = 1;     // k: frames 0, k, 2k, … are shown
    std::size_t tiles = 0;    // ⌈B / k⌉
    std::size_t columns = 0;  // near-square grid, row-major
    std::size_t rows = 0;
    int tileWidth = 0, tileHeight = 0;  // a frame's size on the picture (scaled to 128–320 px)
    int gap = 4;                        // background between tiles and around them
    int header = 30;                    // title strip above the tiles
    int footer = 46;                    // colour bar strip below them
    int width = 0, height = 0;          // the whole picture
};

// Frames are B × H × W; B = 0 or an empty frame gives tiles = 0.
MontageLayout montageLayout(std::size_t frames, std::size_t height, std::size_t width);

// Background of the gaps and of unused cells (BGR), a colour the jet map never gives.
inline constexpr std::uint8_t kMontageBackground[3] = {48, 48, 48};

// PNG (8-bit BGR). frameIntervalPs gives the tiles' times (frame mid times, the pulse peak
// mid-window as in lightspring.h). An empty cube or a non-positive interval is invalid_params.
Expected<std::vector<std::uint8_t>> renderMontagePng(const core::Cube& cube, double frameIntervalPs,
                                                     const std::string& title);

}  // namespace cup::daemon::pictures
