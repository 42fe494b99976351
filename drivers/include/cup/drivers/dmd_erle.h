#pragma once
// TI's enhanced run-length encoding (ERLE, DLPU018 "Enhanced run-length encoding"), the
// compression the DLPC900 expands as it receives pattern-on-the-fly images. Codes:
//   n p            repeat pixel p n times (n ≥ 1)
//   00 n p1…pn     n literal pixels (n ≥ 2)
//   00 01 n        copy n pixels from the same columns of the line above (n ≥ 1)
//   00 00          end of line (optional)        00 01 00   end of image (required)
// Counts below 128 are one byte; from 128 (up to 32767) two: (n & 0x7F) | 0x80, then n >> 7.
// Pixels are three bytes in a wire order of dmd_image.h (PixelByteOrder).
//
// The encoder plans each line as a shortest path over these codes (within 1 % of the exact
// optimum in the tests), copies a line equal to the one above whole, and never lets a code
// cross a line end. A 50 % random pattern still costs about 1.65 bytes per pixel; ERLE mostly
// wins on the mirrors around the mask. Images up to 32767 pixels wide. Pure functions;
// thread-safe.

#include <cstdint>
#include <vector>

#include <cup/drivers/dmd_image.h>

namespace cup::drivers::dlpc900 {

inline constexpr std::size_t kMaxErleCount = 0x7FFF;

// The compressed pixel data, ending with the end-of-image code (no header).
std::vector<std::uint8_t> encodeErle(const PackedImage& image,
                                     PixelByteOrder order = PixelByteOrder::kTiReference);

// Appends `count` as ERLE writes it (1 or 2 bytes); count ≤ kMaxErleCount.
void appendErleCount(std::vector<std::uint8_t>& out, std::size_t count);

}  // namespace cup::drivers::dlpc900
