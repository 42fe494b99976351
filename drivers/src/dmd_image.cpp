// DLPC900 pattern images: header and bit-plane packing (dmd_image.h).

#include <cup/drivers/dmd_erle.h>
#include <cup/drivers/dmd_image.h>

namespace cup::drivers::dlpc900 {

std::array<unsigned, 3> wireByteShifts(PixelByteOrder order) {
    switch (order) {
        case PixelByteOrder::kBigEndian: return {16, 8, 0};
        case PixelByteOrder::kLittleEndian: return {0, 8, 16};
        case PixelByteOrder::kTiReference: break;
    }
    return {8, 16, 0};
}

std::string_view toString(PixelByteOrder order) {
    switch (order) {
        case PixelByteOrder::kBigEndian: return "big_endian";
        case PixelByteOrder::kLittleEndian: return "little_endian";
        case PixelByteOrder::kTiReference: break;
    }
    return "ti_reference";
}

Expected<PixelByteOrder> parsePixelByteOrder(std::string_view text) {
    for (const auto order : {PixelByteOrder::kTiReference, PixelByteOrder::kBigEndian,
                             PixelByteOrder::kLittleEndian}) {
        if (text == toString(order)) return order;
    }
    return Error::invalidParams("pixel_byte_order", "ti_reference, big_endian or little_endian",
                                std::string(text));
}

std::array<std::uint8_t, kImageHeaderBytes> encodeImageHeader(const ImageHeader& header) {
    std::array<std::uint8_t, kImageHeaderBytes> out{};
    std::copy(kImageSignature.begin(), kImageSignature.end(), out.begin());
    out[4] = static_cast<std::uint8_t>(header.width & 0xFF);
    out[5] = static_cast<std::uint8_t>(header.width >> 8);
    out[6] = static_cast<std::uint8_t>(header.height & 0xFF);
    out[7] = static_cast<std::uint8_t>(header.height >> 8);
    for (int k = 0; k < 4; ++k) out[8 + k] = static_cast<std::uint8_t>(header.dataBytes >> (8 * k));
    for (std::size_t k = 12; k < 20; ++k) out[k] = 0xFF;
    // 20–23 background colour and 24 stay 0.
    out[25] = static_cast<std::uint8_t>(header.compression);
    out[26] = 0x01;
    return out;
}

Expected<PackedImage> packBitPlanes(std::span<const BitPattern> planes) {
    if (planes.empty() || planes.size() > kBitPlanesPerImage) {
        return Error::invalidParams("planes", "1 to 24 bit planes per 24-bit image",
                                    static_cast<std::int64_t>(planes.size()));
    }
    PackedImage image;
    image.height = planes.front().height;
    image.width = planes.front().width;
    image.pixels.assign(image.height * image.width, 0);
    for (std::size_t n = 0; n < planes.size(); ++n) {
        const auto& plane = planes[n];
        if (plane.height != image.height || plane.width != image.width) {
            return Error::invalidParams(
                "planes", "bit planes of one size",
                std::to_string(plane.width) + "×" + std::to_string(plane.height) + " for plane " +
                    std::to_string(n));
        }
        const std::uint32_t bit = 1u << n;
        const std::uint8_t* in = plane.bits.data();
        std::uint32_t* out = image.pixels.data();
        for (std::size_t k = 0; k < image.pixels.size(); ++k) {
            if (in[k] != 0) out[k] |= bit;
        }
    }
    return image;
}

Expected<std::vector<std::uint8_t>> encodeImage(const PackedImage& image, PixelByteOrder order) {
    if (image.width == 0 || image.height == 0 || image.width > kMaxErleCount ||
        image.height > 0xFFFF) {
        return Error::invalidParams("image", "1 to 32767 pixels wide and 1 to 65535 high",
                                    std::to_string(image.width) + "×" +
                                        std::to_string(image.height));
    }
    const auto data = encodeErle(image, order);
    if (data.size() > 0xFFFFFFFFu - kImageHeaderBytes) {
        return Error::limitExceeded("image_bytes", 4294967295.0, static_cast<double>(data.size()));
    }
    ImageHeader header{static_cast<std::uint16_t>(image.width),
                       static_cast<std::uint16_t>(image.height),
                       static_cast<std::uint32_t>(data.size()), Compression::kEnhancedRle};
    const auto head = encodeImageHeader(header);
    std::vector<std::uint8_t> bytes;
    bytes.reserve(head.size() + data.size());
    bytes.insert(bytes.end(), head.begin(), head.end());
    bytes.insert(bytes.end(), data.begin(), data.end());
    return bytes;
}

}  // namespace cup::drivers::dlpc900
