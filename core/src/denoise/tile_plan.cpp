#include "tile_plan.h"

namespace cup::core::detail {

std::vector<TileSpan> planTiles(std::size_t length, std::size_t tile, std::size_t overlap) {
    std::vector<TileSpan> spans;
    if (length <= tile) {
        spans.push_back({0, 0, length});
        return spans;
    }
    const std::size_t step = tile - overlap;
    const std::size_t count = (length - overlap + step - 1) / step;  // ceil((L − o) / (T − o))
    const std::size_t last = length - tile;
    for (std::size_t i = 0; i < count; ++i) {
        // Evenly spread from 0 to L − T, rounded down to even (L − T itself is even).
        std::size_t origin = count == 1 ? 0 : (last * i / (count - 1)) & ~std::size_t{1};
        spans.push_back({origin, 0, 0});
    }
    for (std::size_t i = 0; i < count; ++i) {
        spans[i].keepBegin = i == 0 ? 0 : spans[i - 1].keepEnd;
        spans[i].keepEnd =
            i + 1 == count ? length : (spans[i + 1].origin + spans[i].origin + tile) / 2;
    }
    return spans;
}

}  // namespace cup::core::detail
