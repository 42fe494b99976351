#pragma once
// The emulator's expander for TI's enhanced run-length encoding (codes and pixel byte orders
// in cup/sim/protocol/dlpc900_manual.h), written apart from the driver's encoder so that a
// round trip tests one against the other. Strict where the controller's behaviour is unknown:
// a code that crosses a line end, a copy on the first line, data after the last line or an
// image that ends early are errors (invalid_params, naming the byte offset). End-of-line codes
// are accepted (the rest of the line stays 0). Pure function; thread-safe.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <cup/core/expected.h>
#include <cup/sim/protocol/dlpc900_manual.h>

namespace cup::sim {

// 24-bit pixel values, row-major, width × height; each pixel's three bytes in `order`.
Expected<std::vector<std::uint32_t>> decodeErle(
    std::span<const std::uint8_t> data, std::size_t width, std::size_t height,
    dlpc900::PixelByteOrder order = dlpc900::kDefaultPixelByteOrder);

}  // namespace cup::sim
