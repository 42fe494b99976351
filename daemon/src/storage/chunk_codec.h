#pragma once
// HDF5 chunks encoded by us, as the library's shuffle + deflate filters would decode them, so that
// they can be written with H5Dwrite_chunk outside the work the HDF5 lock serialises.
//
// Why not the library's own filter: its deflate runs zlib's default strategy, which on float
// data (32×256×256 reconstruction, 8 MiB) takes ~250 ms of CPU and gains 22 %. Here each byte
// plane after the shuffle is either deflated with Z_RLE (the exponent and high mantissa planes,
// where all the gain is) or, when its byte entropy says deflate would gain almost nothing (the
// low mantissa planes: noise), stored. The result is an ordinary zlib stream: h5py, h5dump and
// HDF5 itself read it through the standard "gzip" filter. Pure functions; thread-safe.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <cup/core/expected.h>

#include "byte_buffer.h"

namespace cup::daemon::storage {

// The deflate level recorded in the dataset's filter pipeline (informational for readers).
inline constexpr unsigned kDeflateLevel = 1;

// One chunk of `count` elements of `elementSize` bytes (little-endian in memory): shuffled when
// elementSize > 1, then deflated (zlib format).
Expected<Bytes> encodeChunk(const void* data, std::size_t count, std::size_t elementSize);

// `chunks` consecutive chunks of `chunkCount` elements each, encoded on up to `threads` threads
// (0: as many as the machine has, at most 4).
Expected<std::vector<Bytes>> encodeChunks(const void* data, std::size_t chunks,
                                          std::size_t chunkCount, std::size_t elementSize,
                                          unsigned threads = 0);

// Reverses encodeChunk (tests, and a check of the format).
Expected<std::vector<std::uint8_t>> decodeChunk(std::span<const std::uint8_t> encoded,
                                                std::size_t count, std::size_t elementSize);

}  // namespace cup::daemon::storage
