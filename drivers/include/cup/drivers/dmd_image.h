#pragma once
// The images the DLPC900 takes in pattern-on-the-fly mode (DLPU018 "Pattern image" and
// "Initialize pattern BMP load"): 24-bit pixels, each bit a separate 1-bit pattern, preceded by
// a 48-byte header.
//
// Header layout (little-endian):
//   0–3   signature "Spld" (53 70 6C 64)      20–23 background colour (BB GG RR 00), 0
//   4–5   width in pixels                     24    reserved, 00
//   6–7   height in pixels                    25    compression: 0 none, 1 RLE, 2 enhanced RLE
//   8–11  bytes of image data after header    26    reserved, 01
//   12–19 reserved, FF × 8                    27–47 reserved, 00 × 21
//
// Bit-plane n of a packed image is bit n of each 24-bit pixel value; the LUT's "bit position"
// names it. On the wire a pixel is three bytes, by default in the order TI's reference
// compressor writes them: bits 8–15, then 16–23, then 0–7 (TI's G0–G7 = bits 0–7 go last). A
// single pattern at bit 0 is therefore the third byte — which TI's and the community's encoders
// agree on; the order of the other two bytes is taken from TI's code and has not been checked
// on hardware, so it is a setting (PixelByteOrder, devices.dmd.pixel_byte_order).
// Value types and pure functions; thread-safe.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <cup/core/expected.h>
#include <cup/drivers/dmd_pattern.h>

namespace cup::drivers::dlpc900 {

inline constexpr std::size_t kImageHeaderBytes = 48;
inline constexpr std::size_t kBitPlanesPerImage = 24;
inline constexpr std::array<std::uint8_t, 4> kImageSignature = {0x53, 0x70, 0x6C, 0x64};
// The order of a pixel's three bytes on the wire.
enum class PixelByteOrder {
    kTiReference,   // bits 8–15, 16–23, 0–7: TI's reference compressor (the default)
    kBigEndian,     // bits 16–23, 8–15, 0–7
    kLittleEndian,  // bits 0–7, 8–15, 16–23
};
// Shift of each wire byte of a pixel within its 24-bit value, in wire order.
std::array<unsigned, 3> wireByteShifts(PixelByteOrder order);
// The config spellings: ti_reference, big_endian, little_endian.
std::string_view toString(PixelByteOrder order);
Expected<PixelByteOrder> parsePixelByteOrder(std::string_view text);

enum class Compression : std::uint8_t { kNone = 0, kRle = 1, kEnhancedRle = 2 };

struct ImageHeader {
    std::uint16_t width = 0;
    std::uint16_t height = 0;
    std::uint32_t dataBytes = 0;  // after the header
    Compression compression = Compression::kEnhancedRle;
};
std::array<std::uint8_t, kImageHeaderBytes> encodeImageHeader(const ImageHeader& header);

struct PackedImage {
    std::size_t height = 0;
    std::size_t width = 0;
    std::vector<std::uint32_t> pixels;  // 24-bit values, row-major
    std::uint32_t at(std::size_t i, std::size_t j) const { return pixels[i * width + j]; }
};

// Up to 24 patterns of one size into one image, pattern n at bit n.
Expected<PackedImage> packBitPlanes(std::span<const BitPattern> planes);

// Header + enhanced-RLE data: exactly the bytes the BMP-load commands carry.
Expected<std::vector<std::uint8_t>> encodeImage(
    const PackedImage& image, PixelByteOrder order = PixelByteOrder::kTiReference);

}  // namespace cup::drivers::dlpc900
