#pragma once
// shot.data's payloads: arrays as .npy (format 1.0, little-endian, C order: numpy.load reads
// them) or PNG (8- or 16-bit grey), base64-encoded for JSON. Pure functions; thread-safe.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/raw_frame.h>

namespace cup::daemon {

// RFC 4648 base64 with padding. Decoding is strict: no whitespace, no missing padding, nothing
// outside the alphabet (invalid_params naming the offset).
std::string base64Encode(const std::vector<std::uint8_t>& bytes);
std::string base64Encode(std::span<const std::uint8_t> bytes);
Expected<std::vector<std::uint8_t>> base64Decode(const std::string& text);

// .npy bytes for `shape` (row-major) of dtype "<u2", "|u1" or "<f4". The product of `shape`
// must equal the number of values; where it does not (a caller's bug) the result is empty.
std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   const std::vector<std::uint16_t>& values);
std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   const std::vector<std::uint8_t>& values);
std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   const std::vector<float>& values);
// The same without a copy into a vector first (a cube's or image's own buffer).
std::vector<std::uint8_t> npyBytes(const std::vector<std::size_t>& shape,
                                   std::span<const float> values);

// PNG of a 2-D image: uint16 as 16-bit grey as is; float scaled min..max (of its finite
// values; others become 0) to 16-bit grey; the 0/1 mask as 8-bit grey 0/255 so that it shows.
// An empty image is invalid_params.
Expected<std::vector<std::uint8_t>> pngBytes(const core::RawFrame& frame);
Expected<std::vector<std::uint8_t>> pngBytes(const core::Image& image);
Expected<std::vector<std::uint8_t>> pngBytesMask(const std::vector<std::uint8_t>& mask,
                                                 std::size_t height, std::size_t width);
// The B frames of a cube tiled in a near-square grid (row-major, 1-pixel gaps), scaled
// together so that frames compare: values mapped min..max of the whole cube to 0..1, gaps 1
// (a white grid), unused cells 0. An empty cube gives an empty image.
core::Image montage(const core::Cube& cube);

// {shape, dtype, encoding: "base64", format, data}
nlohmann::json encodedArray(const std::vector<std::size_t>& shape, const std::string& dtype,
                            const std::string& format, const std::vector<std::uint8_t>& bytes);

}  // namespace cup::daemon
