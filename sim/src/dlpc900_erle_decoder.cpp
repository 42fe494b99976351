// The emulator's ERLE expander (dmd_erle_decoder.h).

#include <cup/sim/dmd_erle_decoder.h>

#include <algorithm>
#include <array>
#include <string>

namespace cup::sim {
namespace {

class ErleReader {
public:
    ErleReader(std::span<const std::uint8_t> data, std::size_t width, std::size_t height,
               dlpc900::PixelByteOrder order)
        : data_(data),
          width_(width),
          height_(height),
          shifts_(dlpc900::pixelByteShifts(order)),
          pixels_(width * height, 0) {}

    Expected<std::vector<std::uint32_t>> run() {
        while (true) {
            if (pos_ >= data_.size()) return bad("the data ends without the end-of-image code");
            const std::size_t codeAt = pos_;
            const std::uint8_t first = data_[pos_++];
            if (first != dlpc900::kErleEscape) {
                std::size_t n = 0;
                std::uint32_t pixel = 0;
                if (!count(first, n) || !pixelAt(pixel)) return bad("a repeat code is cut off");
                if (!startPixels(n, codeAt)) return fail(error_);
                std::fill_n(pixels_.data() + y_ * width_ + x_, n, pixel);
                x_ += n;
                continue;
            }
            if (pos_ >= data_.size()) return bad("an escape code is cut off");
            const std::uint8_t second = data_[pos_++];
            if (second == dlpc900::kErleEndOfLine) {  // whatever the line lacks stays 0
                if (y_ >= height_) return badAt(codeAt, "an end of line after the last line");
                ++y_;
                x_ = 0;
                continue;
            }
            if (second == dlpc900::kErleCopy) {
                std::size_t n = 0;
                if (pos_ >= data_.size() || !count(data_[pos_++], n)) {
                    return bad("a copy code is cut off");
                }
                if (n == 0) return finish(codeAt);
                if (!startPixels(n, codeAt)) return fail(error_);
                if (y_ == 0) return badAt(codeAt, "a copy from the line above on the first line");
                std::copy_n(pixels_.data() + (y_ - 1) * width_ + x_, n,
                            pixels_.data() + y_ * width_ + x_);
                x_ += n;
                continue;
            }
            std::size_t n = 0;
            if (!count(second, n)) return bad("a literal code is cut off");
            if (!startPixels(n, codeAt)) return fail(error_);
            for (std::size_t k = 0; k < n; ++k) {
                std::uint32_t pixel = 0;
                if (!pixelAt(pixel)) return bad("literal pixels are cut off");
                pixels_[y_ * width_ + x_ + k] = pixel;
            }
            x_ += n;
        }
    }

private:
    bool count(std::uint8_t first, std::size_t& n) {
        if ((first & dlpc900::kErleLongCount) == 0) {
            n = first;
            return true;
        }
        if (pos_ >= data_.size()) return false;
        n = static_cast<std::size_t>(first & 0x7F) |
            (static_cast<std::size_t>(data_[pos_++]) << 7);
        return true;
    }

    bool pixelAt(std::uint32_t& pixel) {
        if (pos_ + dlpc900::kPixelBytes > data_.size()) return false;
        pixel = 0;
        for (const unsigned shift : shifts_) {
            pixel |= static_cast<std::uint32_t>(data_[pos_++]) << shift;
        }
        return true;
    }

    // A full line is left at x == width until more pixels come, so that an end-of-line code
    // after it ends that line rather than skipping the next.
    bool startPixels(std::size_t n, std::size_t codeAt) {
        if (x_ == width_) {
            ++y_;
            x_ = 0;
        }
        if (y_ >= height_) {
            error_ = badAt(codeAt, "pixels after the last line");
            return false;
        }
        if (n == 0 || x_ + n > width_) {
            error_ = badAt(codeAt, "a code of " + std::to_string(n) + " pixels at column " +
                                       std::to_string(x_) + " crosses the end of line " +
                                       std::to_string(y_));
            return false;
        }
        return true;
    }

    Expected<std::vector<std::uint32_t>> finish(std::size_t codeAt) {
        const bool complete =
            (y_ + 1 == height_ && x_ == width_) || (y_ == height_ && x_ == 0);
        if (!complete) {
            const std::size_t done = std::min(y_ * width_ + x_, width_ * height_);
            return badAt(codeAt, "the image ends after " + std::to_string(done) + " of " +
                                     std::to_string(width_ * height_) + " pixels");
        }
        for (std::size_t k = pos_; k < data_.size(); ++k) {
            if (data_[k] != 0) return badAt(k, "data after the end-of-image code");
        }
        return std::move(pixels_);
    }

    Error bad(const std::string& why) const { return badAt(pos_, why); }
    Error badAt(std::size_t offset, const std::string& why) const {
        Error e = Error::invalidParams("erle_data", "a well-formed enhanced-RLE image",
                                       static_cast<std::int64_t>(offset),
                                       "ERLE data, byte " + std::to_string(offset) + ": " + why);
        e.data["offset"] = static_cast<std::int64_t>(offset);
        return e;
    }

    std::span<const std::uint8_t> data_;
    std::size_t width_;
    std::size_t height_;
    std::array<unsigned, dlpc900::kPixelBytes> shifts_;
    std::vector<std::uint32_t> pixels_;
    std::size_t pos_ = 0;
    std::size_t x_ = 0;
    std::size_t y_ = 0;
    Error error_;
};

}  // namespace

Expected<std::vector<std::uint32_t>> decodeErle(std::span<const std::uint8_t> data,
                                                std::size_t width, std::size_t height,
                                                dlpc900::PixelByteOrder order) {
    if (width == 0 || height == 0) {
        return Error::invalidParams("size", "an image of at least 1×1 pixels",
                                    static_cast<std::int64_t>(width * height));
    }
    return ErleReader(data, width, height, order).run();
}

}  // namespace cup::sim
