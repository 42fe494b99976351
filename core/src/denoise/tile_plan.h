#pragma once
// Where the fixed-size tiles go along one axis, and which part of each is kept. Seams sit in
// the middle of each overlap, so every kept pixel is at least overlap/2 from an inner tile
// edge: with a receptive radius below that, tiling changes nothing. Origins are even, so the
// network's 2×2 pixel-unshuffle sees the same phase as in one run over the whole frame.

#include <cstddef>
#include <vector>

namespace cup::core::detail {

struct TileSpan {
    std::size_t origin = 0;     // first input pixel of the tile
    std::size_t keepBegin = 0;  // first output pixel taken from this tile
    std::size_t keepEnd = 0;    // one past the last
};

// `length` must be even and ≥ `tile`; `tile` even; 0 ≤ overlap < tile.
std::vector<TileSpan> planTiles(std::size_t length, std::size_t tile, std::size_t overlap);

}  // namespace cup::core::detail
