#include <cup/daemon/array_encoding.h>

#include <cstring>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace cup::daemon {
namespace {
namespace CUP_TEST_FILE_SCOPE {

std::vector<std::uint8_t> bytesOf(const std::string& s) { return {s.begin(), s.end()}; }

// RFC 4648 section 10.
TEST(Base64, EncodesTheRfc4648Vectors) {
    EXPECT_EQ(base64Encode(bytesOf("")), "");
    EXPECT_EQ(base64Encode(bytesOf("f")), "Zg==");
    EXPECT_EQ(base64Encode(bytesOf("fo")), "Zm8=");
    EXPECT_EQ(base64Encode(bytesOf("foo")), "Zm9v");
    EXPECT_EQ(base64Encode(bytesOf("foob")), "Zm9vYg==");
    EXPECT_EQ(base64Encode(bytesOf("fooba")), "Zm9vYmE=");
    EXPECT_EQ(base64Encode(bytesOf("foobar")), "Zm9vYmFy");
}

TEST(Base64, DecodesTheRfc4648Vectors) {
    for (const std::string plain : {"", "f", "fo", "foo", "foob", "fooba", "foobar"}) {
        auto decoded = base64Decode(base64Encode(bytesOf(plain)));
        ASSERT_TRUE(decoded) << decoded.error().message;
        EXPECT_EQ(*decoded, bytesOf(plain));
    }
}

TEST(Base64, UsesTheStandardAlphabetForHighBytes) {
    EXPECT_EQ(base64Encode(std::vector<std::uint8_t>{0xFB, 0xFF, 0xBF}), "+/+/");
    EXPECT_EQ(base64Encode(std::vector<std::uint8_t>{0xFF}), "/w==");
}

TEST(Base64, RoundTripsEveryByteValueAndLength) {
    std::vector<std::uint8_t> all;
    for (int v = 0; v < 256; ++v) all.push_back(static_cast<std::uint8_t>(v));
    for (std::size_t n = 0; n <= all.size(); n += 17) {
        const std::vector<std::uint8_t> part(all.begin(), all.begin() + static_cast<long>(n));
        auto decoded = base64Decode(base64Encode(part));
        ASSERT_TRUE(decoded);
        EXPECT_EQ(*decoded, part) << n;
    }
}

TEST(Base64, RejectsMalformedText) {
    for (const std::string bad :
         {"Zg=", "Zg", "Z===", "Zm9v!A==", "Zg==Zg==", "Zm 9v", "Zh==", "Zm9=", "=Zm9"}) {
        auto decoded = base64Decode(bad);
        ASSERT_FALSE(decoded) << bad;
        EXPECT_EQ(decoded.error().code, ErrorCode::kInvalidParams) << bad;
        EXPECT_NE(decoded.error().message.find("base64"), std::string::npos);
    }
}

// What numpy.lib.format.read_array_header_1_0 needs; numpy itself reads them in
// read_shot_files.py.
TEST(Npy, WritesVersion1HeaderAlignedTo64) {
    const std::vector<std::uint16_t> values = {1, 2, 3, 4, 5, 65535};
    const auto bytes = npyBytes({2, 3}, values);
    ASSERT_GE(bytes.size(), 64u);
    EXPECT_EQ(std::memcmp(bytes.data(), "\x93NUMPY\x01\x00", 8), 0);
    const std::size_t headerLength = bytes[8] | (std::size_t{bytes[9]} << 8);
    EXPECT_EQ((10 + headerLength) % 64, 0u);
    const std::string header(bytes.begin() + 10,
                             bytes.begin() + 10 + static_cast<long>(headerLength));
    EXPECT_EQ(header.rfind("{'descr': '<u2', 'fortran_order': False, 'shape': (2, 3), }", 0), 0u)
        << header;
    EXPECT_EQ(header.back(), '\n');
    ASSERT_EQ(bytes.size(), 10 + headerLength + values.size() * 2);
    std::vector<std::uint16_t> back(values.size());
    std::memcpy(back.data(), bytes.data() + 10 + headerLength, back.size() * 2);
    EXPECT_EQ(back, values);
}

TEST(Npy, ShapesOfEveryRankAndDtype) {
    auto headerOf = [](const std::vector<std::uint8_t>& b) {
        const std::size_t n = b[8] | (std::size_t{b[9]} << 8);
        return std::string(b.begin() + 10, b.begin() + 10 + static_cast<long>(n));
    };
    EXPECT_NE(headerOf(npyBytes({5}, std::vector<float>(5))).find("'<f4'"), std::string::npos);
    EXPECT_NE(headerOf(npyBytes({5}, std::vector<float>(5))).find("(5,)"), std::string::npos);
    EXPECT_NE(headerOf(npyBytes({}, std::vector<float>(1))).find("'shape': ()"), std::string::npos);
    EXPECT_NE(headerOf(npyBytes({2, 3, 4}, std::vector<std::uint8_t>(24))).find("'|u1'"),
              std::string::npos);
    EXPECT_NE(headerOf(npyBytes({2, 3, 4}, std::vector<std::uint8_t>(24))).find("(2, 3, 4)"),
              std::string::npos);
    EXPECT_NE(headerOf(npyBytes({0, 4}, std::vector<float>())).find("(0, 4)"), std::string::npos);
}

TEST(Npy, ShapeThatDisagreesWithTheValuesGivesNothing) {
    EXPECT_TRUE(npyBytes({2, 3}, std::vector<float>(5)).empty());
    EXPECT_TRUE(npyBytes({}, std::vector<std::uint8_t>()).empty());
}

TEST(Png, SixteenBitFrameDecodesToTheSamePixels) {
    core::RawFrame frame;
    frame.height = 31;
    frame.width = 17;
    std::mt19937 rng(3);
    for (std::size_t i = 0; i < frame.height * frame.width; ++i) {
        frame.pixels.push_back(static_cast<std::uint16_t>(rng()));
    }
    frame.pixels[0] = 0;
    frame.pixels[1] = 65535;
    auto png = pngBytes(frame);
    ASSERT_TRUE(png) << png.error().message;
    EXPECT_EQ(std::memcmp(png->data(), "\x89PNG", 4), 0);
    const cv::Mat decoded = cv::imdecode(*png, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(decoded.type(), CV_16UC1);
    ASSERT_EQ(decoded.rows, 31);
    ASSERT_EQ(decoded.cols, 17);
    for (int i = 0; i < decoded.rows; ++i) {
        for (int j = 0; j < decoded.cols; ++j) {
            ASSERT_EQ(decoded.at<std::uint16_t>(i, j),
                      frame.at(static_cast<std::size_t>(i), static_cast<std::size_t>(j)));
        }
    }
}

TEST(Png, MaskDecodesTo0And255) {
    const std::vector<std::uint8_t> mask = {0, 1, 1, 0, 1, 0};
    auto png = pngBytesMask(mask, 2, 3);
    ASSERT_TRUE(png);
    const cv::Mat decoded = cv::imdecode(*png, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(decoded.type(), CV_8UC1);
    ASSERT_EQ(decoded.rows, 2);
    ASSERT_EQ(decoded.cols, 3);
    for (int k = 0; k < 6; ++k) {
        EXPECT_EQ(decoded.at<std::uint8_t>(k / 3, k % 3), mask[static_cast<std::size_t>(k)] * 255);
    }
}

TEST(Png, FloatImageIsScaledMinToMax) {
    core::Image image(2, 2);
    image.at(0, 0) = -1.0f;
    image.at(0, 1) = 0.0f;
    image.at(1, 0) = 1.0f;
    image.at(1, 1) = std::numeric_limits<float>::quiet_NaN();
    auto png = pngBytes(image);
    ASSERT_TRUE(png);
    const cv::Mat decoded = cv::imdecode(*png, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(decoded.type(), CV_16UC1);
    EXPECT_EQ(decoded.at<std::uint16_t>(0, 0), 0);
    EXPECT_EQ(decoded.at<std::uint16_t>(0, 1), 32768);
    EXPECT_EQ(decoded.at<std::uint16_t>(1, 0), 65535);
    EXPECT_EQ(decoded.at<std::uint16_t>(1, 1), 0);
}

TEST(Png, EmptyImagesAreInvalidParams) {
    EXPECT_EQ(pngBytes(core::RawFrame{}).error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(pngBytes(core::Image{}).error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(pngBytesMask({}, 0, 0).error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(pngBytesMask({1, 0}, 2, 2).error().code, ErrorCode::kInvalidParams);
}

TEST(Montage, TilesFramesInANearSquareGridScaledTogether) {
    core::Cube cube(5, 2, 3);
    for (std::size_t b = 0; b < 5; ++b) {
        for (std::size_t k = 0; k < 6; ++k) cube.frame(b)[k] = static_cast<float>(b * 10);
    }
    const core::Image m = montage(cube);
    // 5 frames: 3 columns, 2 rows, 1-pixel gaps.
    ASSERT_EQ(m.height(), 2u * 2 + 1);
    ASSERT_EQ(m.width(), 3u * 3 + 2);
    EXPECT_FLOAT_EQ(m.at(0, 0), 0.0f);   // frame 0: the cube's minimum
    EXPECT_FLOAT_EQ(m.at(0, 4), 0.25f);  // frame 1
    EXPECT_FLOAT_EQ(m.at(3, 4), 1.0f);   // frame 4: the maximum
    EXPECT_FLOAT_EQ(m.at(0, 3), 1.0f);   // gap column
    EXPECT_FLOAT_EQ(m.at(2, 0), 1.0f);   // gap row
    EXPECT_FLOAT_EQ(m.at(3, 8), 0.0f);   // unused cell
    EXPECT_EQ(montage(core::Cube{}).size(), 0u);
}

TEST(EncodedArray, HasTheApiFields) {
    const auto j = encodedArray({2, 3}, "uint16", "npy", bytesOf("foobar"));
    EXPECT_EQ(j["shape"], nlohmann::json::array({2, 3}));
    EXPECT_EQ(j["dtype"], "uint16");
    EXPECT_EQ(j["encoding"], "base64");
    EXPECT_EQ(j["format"], "npy");
    EXPECT_EQ(j["data"], "Zm9vYmFy");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon
