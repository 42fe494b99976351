// TI's enhanced RLE: a hand-made example, the two-byte counts, the driver's encoder against the
// emulator's independent decoder on random, all-on, striped and real mask images, and the
// decoder's strictness.

#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include <cup/core/mask.h>
#include <cup/drivers/dmd_erle.h>
#include <cup/drivers/dmd_image.h>
#include <cup/sim/dmd_erle_decoder.h>

namespace cup::drivers::dlpc900 {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Bytes = std::vector<std::uint8_t>;

PackedImage imageOf(std::size_t height, std::size_t width, std::vector<std::uint32_t> pixels) {
    return PackedImage{height, width, std::move(pixels)};
}

PackedImage singlePlane(const BitPattern& plane) {
    const BitPattern planes[] = {plane};
    return *packBitPlanes(planes);
}

void expectRoundTrip(const PackedImage& image, const char* what) {
    const auto encoded = encodeErle(image);
    auto decoded = sim::decodeErle(encoded, image.width, image.height);
    ASSERT_TRUE(decoded) << what << ": " << decoded.error().message;
    EXPECT_EQ(*decoded, image.pixels) << what;
    std::printf("[ erle ] %-34s %5zu×%-5zu %9zu bytes (%.3f bytes/pixel)\n", what, image.width,
                image.height, encoded.size(),
                static_cast<double>(encoded.size()) / static_cast<double>(image.pixels.size()));
}

TEST(Erle, HandMadeExample) {
    // Line 0: A A A B; line 1: A A A C. Pixels go out as bits 8–15, 16–23, 0–7.
    const std::uint32_t a = 0x000001, b = 0x000000, c = 0x800002;
    const auto image = imageOf(2, 4, {a, a, a, b, a, a, a, c});
    const Bytes expected = {
        0x03, 0x00, 0x00, 0x01,  // repeat A × 3
        0x01, 0x00, 0x00, 0x00,  // repeat B × 1
        0x00, 0x01, 0x03,        // copy 3 pixels from the line above
        0x01, 0x00, 0x80, 0x02,  // repeat C × 1
        0x00, 0x01, 0x00,        // end of image
    };
    EXPECT_EQ(encodeErle(image), expected);
    auto decoded = sim::decodeErle(expected, 4, 2);
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(*decoded, image.pixels);
}

TEST(Erle, LiteralsAndTwoByteCounts) {
    // TI's rule for n ≥ 128: (n & 0x7F) | 0x80, then n >> 7 — so "82 01" is 130.
    Bytes count;
    appendErleCount(count, 130);
    EXPECT_EQ(count, (Bytes{0x82, 0x01}));
    count.clear();
    appendErleCount(count, 127);
    EXPECT_EQ(count, (Bytes{0x7F}));
    count.clear();
    appendErleCount(count, 1920);
    EXPECT_EQ(count, (Bytes{0x80, 0x0F}));

    const Bytes repeat130 = {0x82, 0x01, 0x78, 0x9A, 0xBC, 0x00, 0x01, 0x00};
    auto decoded = sim::decodeErle(repeat130, 130, 1);
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(decoded->front(), (0x78u << 8) | (0x9Au << 16) | 0xBCu);
    EXPECT_EQ(decoded->back(), decoded->front());

    // Three different pixels: one literal code (TI's "00 03 040506 070809 0A0B0C").
    const auto literal = imageOf(1, 3, {0x050406, 0x080709, 0x0B0A0C});
    EXPECT_EQ(encodeErle(literal), (Bytes{0x00, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0A,
                                          0x0B, 0x0C, 0x00, 0x01, 0x00}));
}

TEST(Erle, EndOfLineCodesAreAccepted) {
    // 2 × 2: "01 A" then end of line (the rest of line 0 stays 0), "02 B", end of image.
    const Bytes data = {0x01, 0x00, 0x00, 0x07, 0x00, 0x00, 0x02, 0x00, 0x00, 0x09, 0x00, 0x01, 0x00};
    auto decoded = sim::decodeErle(data, 2, 2);
    ASSERT_TRUE(decoded) << decoded.error().message;
    EXPECT_EQ(*decoded, (std::vector<std::uint32_t>{7, 0, 9, 9}));
}

TEST(Erle, RoundTripRandom24BitPixels) {
    std::mt19937 random(11);
    std::vector<std::uint32_t> pixels(97 * 61);
    for (auto& p : pixels) p = random() & 0xFFFFFF;
    expectRoundTrip(imageOf(61, 97, pixels), "random 24-bit pixels");
    // Few distinct values: runs, copies and literals all mixed.
    for (auto& p : pixels) p = (random() % 3 == 0) ? 0x123456 : (random() & 0x3);
    expectRoundTrip(imageOf(61, 97, pixels), "random few-valued pixels");
    // 24 random bit planes.
    std::vector<BitPattern> planes;
    for (int n = 0; n < 24; ++n) {
        BitPattern plane(40, 300);
        for (auto& bit : plane.bits) bit = static_cast<std::uint8_t>(random() & 1);
        planes.push_back(std::move(plane));
    }
    auto packed = packBitPlanes(planes);
    ASSERT_TRUE(packed);
    for (std::size_t n = 0; n < 24; ++n) {
        EXPECT_EQ((packed->at(7, 123) >> n) & 1u, planes[n].at(7, 123)) << "bit-plane " << n;
    }
    expectRoundTrip(*packed, "24 random bit planes");
}

// Each pixel byte order of the driver's encoder against the emulator's decoder told the same
// order (by its config spelling): 24 random bit planes come back whole; told another order,
// they do not. The pixel 0x0B0A0C shows where each byte goes, against the orders' definitions.
TEST(Erle, EveryPixelByteOrderRoundTripsWithTheEmulatorToldTheSame) {
    struct Case {
        PixelByteOrder order;
        Bytes wire;  // of the pixel 0x0B0A0C: bits 16–23 = 0B, 8–15 = 0A, 0–7 = 0C
    };
    const Case cases[] = {{PixelByteOrder::kTiReference, {0x0A, 0x0B, 0x0C}},
                          {PixelByteOrder::kBigEndian, {0x0B, 0x0A, 0x0C}},
                          {PixelByteOrder::kLittleEndian, {0x0C, 0x0A, 0x0B}}};
    std::mt19937 random(5);
    std::vector<std::uint32_t> pixels(53 * 31);
    for (auto& p : pixels) p = random() & 0xFFFFFF;
    const auto image = imageOf(31, 53, pixels);
    for (const Case& c : cases) {
        const auto order = std::string(toString(c.order));
        SCOPED_TRACE(order);
        const auto simOrder = sim::dlpc900::parsePixelByteOrder(order);
        ASSERT_TRUE(simOrder) << "the emulator has no order '" << order << "'";
        const auto one = encodeErle(imageOf(1, 1, {0x0B0A0C}), c.order);
        EXPECT_EQ(one, (Bytes{0x01, c.wire[0], c.wire[1], c.wire[2], 0x00, 0x01, 0x00}));
        const auto encoded = encodeErle(image, c.order);
        auto decoded = sim::decodeErle(encoded, image.width, image.height, *simOrder);
        ASSERT_TRUE(decoded) << decoded.error().message;
        EXPECT_EQ(*decoded, image.pixels);
        for (const Case& other : cases) {
            if (other.order == c.order) continue;
            const auto otherOrder = sim::dlpc900::parsePixelByteOrder(toString(other.order));
            ASSERT_TRUE(otherOrder);
            auto misread = sim::decodeErle(encoded, image.width, image.height, *otherOrder);
            ASSERT_TRUE(misread);
            EXPECT_NE(*misread, image.pixels) << "read as " << toString(other.order);
        }
    }
    EXPECT_EQ(encodeErle(image), encodeErle(image, PixelByteOrder::kTiReference))
        << "TI's reference order is the default";
}

TEST(Erle, RoundTripAllOnAndStripesAtDmdSize) {
    const DmdGeometry dmd;
    BitPattern on(dmd.height, dmd.width);
    std::fill(on.bits.begin(), on.bits.end(), 1);
    const auto allOn = singlePlane(on);
    expectRoundTrip(allOn, "all on 1920×1080");
    EXPECT_LT(encodeErle(allOn).size(), 10000u) << "a uniform image must collapse";

    BitPattern vertical(dmd.height, dmd.width);
    BitPattern horizontal(dmd.height, dmd.width);
    for (std::size_t i = 0; i < dmd.height; ++i) {
        for (std::size_t j = 0; j < dmd.width; ++j) {
            vertical.at(i, j) = static_cast<std::uint8_t>((j / 3) % 2);
            horizontal.at(i, j) = static_cast<std::uint8_t>((i / 5) % 2);
        }
    }
    expectRoundTrip(singlePlane(vertical), "vertical stripes (3 px) 1920×1080");
    expectRoundTrip(singlePlane(horizontal), "horizontal stripes (5 px) 1920×1080");
}

TEST(Erle, RoundTripRealMaskPlacedOnTheDmd) {
    const DmdGeometry dmd;
    auto mask = core::randomBinaryMask(256, 256, 7, 0.5);
    ASSERT_TRUE(mask);
    auto bits = toBitPattern(*mask);
    ASSERT_TRUE(bits);
    auto frame = placeOnDmd(*bits, dmd, centredOrigin(dmd, 256, 256));
    ASSERT_TRUE(frame);
    expectRoundTrip(singlePlane(*frame), "50 % mask 256×256 centred");

    auto full = core::randomBinaryMask(dmd.height, dmd.width, 8, 0.5);
    ASSERT_TRUE(full);
    expectRoundTrip(singlePlane(*toBitPattern(*full)), "50 % random 1920×1080");
}

// The exact shortest encoding of a line by these codes, every length tried (quadratic).
std::int64_t shortestLine(const std::uint32_t* line, const std::uint32_t* above, std::size_t w) {
    auto countBytes = [](std::size_t n) -> std::int64_t { return n < 128 ? 1 : 2; };
    std::vector<std::int64_t> best(w + 1, std::numeric_limits<std::int64_t>::max());
    best[w] = 0;
    for (std::size_t x = w; x-- > 0;) {
        for (std::size_t n = 1; x + n <= w && line[x + n - 1] == line[x]; ++n) {
            best[x] = std::min(best[x], countBytes(n) + 3 + best[x + n]);
        }
        for (std::size_t n = 1; above != nullptr && x + n <= w && line[x + n - 1] == above[x + n - 1]; ++n) {
            best[x] = std::min(best[x], 2 + countBytes(n) + best[x + n]);
        }
        for (std::size_t n = 2; x + n <= w; ++n) {
            best[x] = std::min(best[x], 1 + countBytes(n) + 3 * static_cast<std::int64_t>(n) + best[x + n]);
        }
    }
    return best[0];
}

TEST(Erle, EncoderIsWithinAPercentOfTheShortestEncoding) {
    std::mt19937 random(5);
    for (const int kind : {0, 1, 2}) {
        const std::size_t w = 300, h = 12;
        std::vector<std::uint32_t> pixels(w * h);
        for (auto& p : pixels) {
            p = kind == 0 ? (random() & 1) : kind == 1 ? (random() % 7 == 0) : (random() % 4);
        }
        const auto image = imageOf(h, w, pixels);
        std::int64_t shortest = 3;  // end of image
        for (std::size_t i = 0; i < h; ++i) {
            shortest += shortestLine(&pixels[i * w], i > 0 ? &pixels[(i - 1) * w] : nullptr, w);
        }
        const auto size = static_cast<std::int64_t>(encodeErle(image).size());
        EXPECT_GE(size, shortest);
        EXPECT_LE(static_cast<double>(size), 1.01 * static_cast<double>(shortest)) << "kind " << kind;
    }
}

TEST(Erle, DecoderRefusesMalformedData) {
    auto expectBad = [](const Bytes& data, std::size_t w, std::size_t h, const char* why) {
        auto decoded = sim::decodeErle(data, w, h);
        ASSERT_FALSE(decoded) << why;
        EXPECT_EQ(decoded.error().code, cup::ErrorCode::kInvalidParams);
        EXPECT_NE(decoded.error().message.find(why), std::string::npos) << decoded.error().message;
    };
    expectBad({0x00, 0x01, 0x02, 0x00, 0x01, 0x00}, 2, 1, "first line");
    expectBad({0x03, 0, 0, 1, 0x00, 0x01, 0x00}, 2, 1, "crosses the end of line");
    expectBad({0x02, 0, 0, 1, 0x00, 0x01, 0x00}, 2, 2, "ends after 2 of 4 pixels");
    expectBad({0x02, 0, 0, 1}, 2, 1, "without the end-of-image code");
    expectBad({0x02, 0, 0, 1, 0x00, 0x01, 0x00, 0x05}, 2, 1, "after the end-of-image");
    expectBad({0x02, 0, 0, 1, 0x01, 0, 0, 1, 0x00, 0x01, 0x00}, 2, 1, "after the last line");
}

TEST(Erle, ImageHeaderLayout) {
    auto bytes = encodeImage(imageOf(2, 4, std::vector<std::uint32_t>(8, 0)));
    ASSERT_TRUE(bytes);
    const Bytes header(bytes->begin(), bytes->begin() + 48);
    const std::size_t dataBytes = bytes->size() - 48;
    Bytes expected = {'S', 'p', 'l', 'd', 4, 0, 2, 0, static_cast<std::uint8_t>(dataBytes), 0, 0, 0};
    expected.insert(expected.end(), 8, 0xFF);
    expected.insert(expected.end(), {0, 0, 0, 0, 0x00, 0x02, 0x01});
    expected.insert(expected.end(), 21, 0x00);
    EXPECT_EQ(header, expected);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::drivers::dlpc900
