#include "chunk_codec.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <limits>
#include <optional>
#include <string>
#include <thread>

#include <zlib.h>

namespace cup::daemon::storage {
namespace {

// Above this many bits per byte, Huffman coding a plane saves under ~6 %: not worth the time.
constexpr double kStoreAboveBitsPerByte = 7.5;

double bitsPerByte(const std::uint8_t* bytes, std::size_t count) {
    std::array<std::size_t, 256> histogram{};
    for (std::size_t i = 0; i < count; ++i) ++histogram[bytes[i]];
    double bits = 0.0;
    const double n = static_cast<double>(count);
    for (std::size_t c : histogram) {
        if (c == 0) continue;
        const double p = static_cast<double>(c) / n;
        bits -= p * std::log2(p);
    }
    return bits;
}

// Byte j of element i goes to plane j at i: HDF5's shuffle filter (H5Zshuf.c) exactly.
void shuffle(const std::uint8_t* in, std::size_t count, std::size_t elementSize,
             std::uint8_t* out) {
    if (elementSize == 2) {
        for (std::size_t i = 0; i < count; ++i) {
            out[i] = in[2 * i];
            out[count + i] = in[2 * i + 1];
        }
    } else if (elementSize == 4) {
        for (std::size_t i = 0; i < count; ++i) {
            out[i] = in[4 * i];
            out[count + i] = in[4 * i + 1];
            out[2 * count + i] = in[4 * i + 2];
            out[3 * count + i] = in[4 * i + 3];
        }
    } else {
        for (std::size_t i = 0; i < count; ++i) {
            for (std::size_t j = 0; j < elementSize; ++j)
                out[j * count + i] = in[i * elementSize + j];
        }
    }
}

void unshuffle(const std::uint8_t* in, std::size_t count, std::size_t elementSize,
               std::uint8_t* out) {
    for (std::size_t i = 0; i < count; ++i) {
        for (std::size_t j = 0; j < elementSize; ++j) out[i * elementSize + j] = in[j * count + i];
    }
}

Error zlibError(const char* what, int code) {
    return Error::internal(std::string("encoding a chunk: zlib ") + what + " failed (" +
                           std::to_string(code) + ")");
}

class Deflater {
public:
    Deflater() = default;
    Deflater(const Deflater&) = delete;
    Deflater& operator=(const Deflater&) = delete;
    ~Deflater() {
        if (open_) deflateEnd(&stream_);
    }

    Status start(std::size_t inputBytes) {
        const int rc =
            deflateInit2(&stream_, static_cast<int>(kDeflateLevel), Z_DEFLATED, 15, 8, Z_RLE);
        if (rc != Z_OK) return zlibError("deflateInit2", rc);
        open_ = true;
        // Stored blocks cost 5 bytes per 64 KiB; the bound below covers them and Z_RLE.
        out_.resize(deflateBound(&stream_, static_cast<uLong>(inputBytes)) + 1024);
        return ok();
    }

    Status plane(const std::uint8_t* bytes, std::size_t count, bool last) {
        const bool store = count >= 4096 && bitsPerByte(bytes, count) > kStoreAboveBitsPerByte;
        const int level = store ? 0 : static_cast<int>(kDeflateLevel);
        if (level != level_) {
            const int rc = paramsWithRoom(level);
            if (rc != Z_OK) return zlibError("deflateParams", rc);
            level_ = level;
        }
        stream_.next_in = const_cast<Bytef*>(bytes);  // zlib's API is not const-correct
        stream_.avail_in = static_cast<uInt>(count);
        const int flush = last ? Z_FINISH : Z_NO_FLUSH;
        for (;;) {
            grow();
            const int rc = deflate(&stream_, flush);
            if (rc == Z_STREAM_END) return ok();
            if (rc != Z_OK && rc != Z_BUF_ERROR) return zlibError("deflate", rc);
            // Without a flush, zlib may keep some input back; the next plane or Z_FINISH
            // pushes it out.
            if (!last && stream_.avail_in == 0) return ok();
        }
    }

    Bytes finish() {
        out_.resize(stream_.total_out);
        return std::move(out_);
    }

private:
    // Keeps at least 64 KiB of room at the output's end, so that a flush always fits.
    void grow() {
        const std::size_t used = stream_.total_out;
        if (out_.size() - used < (1u << 16)) out_.resize(out_.size() + (1u << 20));
        stream_.next_out = out_.data() + used;
        stream_.avail_out = static_cast<uInt>(
            std::min<std::size_t>(out_.size() - used, std::numeric_limits<uInt>::max()));
    }

    int paramsWithRoom(int level) {
        // deflateParams flushes what it holds under the old parameters; Z_BUF_ERROR means the
        // output had no room for that, so give it room and ask again.
        for (int attempt = 0; attempt < 64; ++attempt) {
            grow();
            const int rc = deflateParams(&stream_, level, Z_RLE);
            if (rc != Z_BUF_ERROR) return rc;
        }
        return Z_BUF_ERROR;
    }

    z_stream stream_{};
    bool open_ = false;
    int level_ = static_cast<int>(kDeflateLevel);
    Bytes out_;
};

}  // namespace

Expected<Bytes> encodeChunk(const void* data, std::size_t count, std::size_t elementSize) {
    const std::size_t bytes = count * elementSize;
    if (elementSize == 0 || bytes / elementSize != count ||
        bytes > std::numeric_limits<uInt>::max()) {
        return Error::internal("encoding a chunk: " + std::to_string(count) + " elements of " +
                               std::to_string(elementSize) + " bytes is over 4 GiB");
    }
    const auto* in = static_cast<const std::uint8_t*>(data);
    Bytes shuffled;
    if (elementSize > 1) {
        shuffled.resize(bytes);
        shuffle(in, count, elementSize, shuffled.data());
        in = shuffled.data();
    }
    Deflater deflater;
    CUP_TRY(deflater.start(bytes));
    const std::size_t planes = elementSize > 1 ? elementSize : 1;
    const std::size_t planeBytes = bytes / planes;
    for (std::size_t p = 0; p < planes; ++p) {
        CUP_TRY(deflater.plane(in + p * planeBytes, planeBytes, p + 1 == planes));
    }
    return deflater.finish();
}

Expected<std::vector<Bytes>> encodeChunks(const void* data, std::size_t chunks,
                                          std::size_t chunkCount, std::size_t elementSize,
                                          unsigned threads) {
    std::vector<Bytes> out(chunks);
    if (threads == 0) threads = std::clamp(std::thread::hardware_concurrency(), 1u, 4u);
    const std::size_t workers = std::min<std::size_t>(threads, chunks);
    const auto* base = static_cast<const std::uint8_t*>(data);
    const std::size_t chunkBytes = chunkCount * elementSize;
    std::vector<std::optional<Error>> errors(std::max<std::size_t>(workers, 1));

    auto work = [&](std::size_t worker) {
        try {
            for (std::size_t c = worker; c < chunks; c += workers) {
                auto encoded = encodeChunk(base + c * chunkBytes, chunkCount, elementSize);
                if (!encoded) {
                    errors[worker] = encoded.error();
                    return;
                }
                out[c] = std::move(*encoded);
            }
        } catch (const std::exception& e) {  // bad_alloc: never across the thread's edge
            errors[worker] = Error::internal(std::string("encoding chunks: ") + e.what());
        }
    };
    if (workers <= 1) {
        work(0);
    } else {
        std::vector<std::thread> pool;
        pool.reserve(workers - 1);
        for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work, w);
        work(0);
        for (auto& t : pool) t.join();
    }
    for (auto& e : errors) {
        if (e) return fail(std::move(*e));
    }
    return out;
}

Expected<std::vector<std::uint8_t>> decodeChunk(std::span<const std::uint8_t> encoded,
                                                std::size_t count, std::size_t elementSize) {
    const std::size_t bytes = count * elementSize;
    std::vector<std::uint8_t> plain(bytes);
    uLongf length = static_cast<uLongf>(bytes);
    const int rc =
        uncompress(plain.data(), &length, encoded.data(), static_cast<uLong>(encoded.size()));
    if (rc != Z_OK || length != bytes) return zlibError("uncompress", rc);
    if (elementSize <= 1) return plain;
    std::vector<std::uint8_t> out(bytes);
    unshuffle(plain.data(), count, elementSize, out.data());
    return out;
}

}  // namespace cup::daemon::storage
