// TI's enhanced run-length encoding (dmd_erle.h).
//
// Each line is a shortest path from its first pixel to its end: at every column the encoder
// knows the cheapest encoding of the rest of the line and picks among repeat, copy-from-above
// and literal codes starting there. Literal codes may end anywhere, so their best end comes
// from a sliding minimum (ends up to 127 pixels away need a one-byte count, farther ends two);
// repeats and copies try their whole run, the longest one-byte-count part of it, and a single
// pixel. That covers the cases that matter and keeps the encoder linear in the pixel count.

#include <cup/drivers/dmd_erle.h>

#include <algorithm>
#include <array>
#include <limits>

namespace cup::drivers::dlpc900 {
namespace {

constexpr std::size_t kOneByteCountLimit = 128;  // counts below it take one byte
constexpr std::int64_t kPixelBytes = 3;

std::int64_t countBytes(std::size_t count) { return count < kOneByteCountLimit ? 1 : 2; }

enum class Code : std::uint8_t { kRepeat, kCopy, kLiteral };

struct Step {
    Code code = Code::kRepeat;
    std::size_t count = 1;
};

using Shifts = std::array<unsigned, 3>;

void appendPixel(std::vector<std::uint8_t>& out, std::uint32_t pixel, const Shifts& shifts) {
    for (const unsigned shift : shifts) {
        out.push_back(static_cast<std::uint8_t>((pixel >> shift) & 0xFF));
    }
}

class LineEncoder {
public:
    LineEncoder(std::size_t width, PixelByteOrder order)
        : shifts_(wireByteShifts(order)),
          cost_(width + 1), step_(width), run_(width + 1), same_(width + 1), literalKey_(width + 1),
          literalKeyMin_(width + 1), literalKeyArgMin_(width + 1), window_(width + 2) {}

    void encode(const std::uint32_t* line, const std::uint32_t* above, std::size_t width,
                std::vector<std::uint8_t>& out) {
        plan(line, above, width);
        for (std::size_t x = 0; x < width;) {
            const Step s = step_[x];
            switch (s.code) {
                case Code::kRepeat:
                    appendErleCount(out, s.count);
                    appendPixel(out, line[x], shifts_);
                    break;
                case Code::kCopy:
                    out.push_back(0x00);
                    out.push_back(0x01);
                    appendErleCount(out, s.count);
                    break;
                case Code::kLiteral:
                    out.push_back(0x00);
                    appendErleCount(out, s.count);
                    for (std::size_t k = 0; k < s.count; ++k) {
                        appendPixel(out, line[x + k], shifts_);
                    }
                    break;
            }
            x += s.count;
        }
    }

private:
    // Raw pointers inside the loop: this runs once per mirror, and debug builds do not inline
    // vector indexing.
    void plan(const std::uint32_t* line, const std::uint32_t* above, std::size_t width) {
        std::int64_t* cost = cost_.data();
        Step* step = step_.data();
        std::size_t* run = run_.data();
        std::size_t* same = same_.data();
        std::int64_t* key = literalKey_.data();
        std::int64_t* keyMin = literalKeyMin_.data();
        std::size_t* keyArgMin = literalKeyArgMin_.data();
        // Literal ends x+2..x+127 with a rising key from back (oldest, farthest) to front
        // (newest, nearest); entries sit at window[front..back).
        std::size_t* window = window_.data();
        std::size_t front = width + 1;
        std::size_t back = width + 1;

        auto consider = [&](std::size_t x, Code code, std::size_t count, std::int64_t bytes) {
            const std::int64_t total = bytes + cost[x + count];
            if (total < cost[x]) {
                cost[x] = total;
                step[x] = Step{code, count};
            }
        };

        cost[width] = 0;
        run[width] = 0;
        same[width] = 0;
        key[width] = kPixelBytes * static_cast<std::int64_t>(width);
        keyMin[width] = key[width];
        keyArgMin[width] = width;
        for (std::size_t x = width; x-- > 0;) {
            run[x] = (x + 1 < width && line[x] == line[x + 1]) ? run[x + 1] + 1 : 1;
            same[x] = (above != nullptr && line[x] == above[x]) ? same[x + 1] + 1 : 0;
            cost[x] = std::numeric_limits<std::int64_t>::max();

            const std::size_t repeat = std::min(run[x], kMaxErleCount);
            consider(x, Code::kRepeat, repeat, countBytes(repeat) + kPixelBytes);
            if (repeat >= kOneByteCountLimit) {
                consider(x, Code::kRepeat, kOneByteCountLimit - 1, 1 + kPixelBytes);
            }
            if (repeat > 1) consider(x, Code::kRepeat, 1, 1 + kPixelBytes);
            const std::size_t copy = std::min(same[x], kMaxErleCount);
            if (copy > 0) {
                consider(x, Code::kCopy, copy, 2 + countBytes(copy));
                if (copy >= kOneByteCountLimit) consider(x, Code::kCopy, kOneByteCountLimit - 1, 3);
                if (copy > 1) consider(x, Code::kCopy, 1, 3);
            }

            // Literal of k ≥ 2 pixels ending at e = x + k costs 1 + countBytes(k) + 3k + cost[e]
            // = 1 + countBytes(k) − 3x + key[e], with key[e] = 3e + cost[e].
            if (x + 2 <= width) {
                const std::size_t entering = x + 2;
                while (front < back && key[window[front]] >= key[entering]) ++front;
                window[--front] = entering;
            }
            while (front < back && window[back - 1] > x + (kOneByteCountLimit - 1)) --back;
            const auto base = -kPixelBytes * static_cast<std::int64_t>(x);
            if (front < back) {
                const std::size_t end = window[back - 1];
                const std::int64_t total = 2 + base + key[end];
                if (total < cost[x]) {
                    cost[x] = total;
                    step[x] = Step{Code::kLiteral, end - x};
                }
            }
            if (x + kOneByteCountLimit <= width) {
                const std::int64_t total = 3 + base + keyMin[x + kOneByteCountLimit];
                if (total < cost[x]) {
                    cost[x] = total;
                    step[x] = Step{Code::kLiteral, keyArgMin[x + kOneByteCountLimit] - x};
                }
            }

            key[x] = kPixelBytes * static_cast<std::int64_t>(x) + cost[x];
            // Ties go to the nearer end: the same bytes with fewer literal pixels.
            if (key[x] <= keyMin[x + 1]) {
                keyMin[x] = key[x];
                keyArgMin[x] = x;
            } else {
                keyMin[x] = keyMin[x + 1];
                keyArgMin[x] = keyArgMin[x + 1];
            }
        }
    }

    Shifts shifts_;
    std::vector<std::int64_t> cost_;
    std::vector<Step> step_;
    std::vector<std::size_t> run_;
    std::vector<std::size_t> same_;
    std::vector<std::int64_t> literalKey_;
    std::vector<std::int64_t> literalKeyMin_;  // over ends ≥ the index
    std::vector<std::size_t> literalKeyArgMin_;
    std::vector<std::size_t> window_;
};

}  // namespace

void appendErleCount(std::vector<std::uint8_t>& out, std::size_t count) {
    if (count < kOneByteCountLimit) {
        out.push_back(static_cast<std::uint8_t>(count));
    } else {
        out.push_back(static_cast<std::uint8_t>((count & 0x7F) | 0x80));
        out.push_back(static_cast<std::uint8_t>(count >> 7));
    }
}

std::vector<std::uint8_t> encodeErle(const PackedImage& image, PixelByteOrder order) {
    std::vector<std::uint8_t> out;
    out.reserve(image.pixels.size() / 2 + 16);
    LineEncoder encoder(image.width, order);
    for (std::size_t i = 0; i < image.height; ++i) {
        const std::uint32_t* line = image.pixels.data() + i * image.width;
        const std::uint32_t* above = i > 0 ? line - image.width : nullptr;
        // A line equal to the one above is one copy code, which nothing beats (every line
        // needs a code of at least 3 bytes, and one-byte counts cannot cover a long line);
        // the mirrors around a mask are such lines, so this skips most of the planning.
        if (above != nullptr && std::equal(line, line + image.width, above)) {
            out.push_back(0x00);
            out.push_back(0x01);
            appendErleCount(out, image.width);
            continue;
        }
        encoder.encode(line, above, image.width, out);
    }
    out.insert(out.end(), {0x00, 0x01, 0x00});  // end of image
    return out;
}

}  // namespace cup::drivers::dlpc900
