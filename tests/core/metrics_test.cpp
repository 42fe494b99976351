#include <cup/core/metrics.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "test_paths.h"

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// A deterministic textured frame in [0, 1].
std::vector<float> texture(std::size_t height, std::size_t width, double phase) {
    std::vector<float> image(height * width);
    for (std::size_t r = 0; r < height; ++r) {
        for (std::size_t c = 0; c < width; ++c) {
            const double v = 0.5 +
                             0.3 * std::sin(0.37 * static_cast<double>(r) + phase) *
                                 std::cos(0.23 * static_cast<double>(c)) +
                             0.1 * static_cast<double>((r * 7 + c * 3) % 5) / 5.0;
            image[r * width + c] = static_cast<float>(v);
        }
    }
    return image;
}

Cube cubeOf(const std::vector<std::vector<float>>& frames, std::size_t height, std::size_t width) {
    Cube cube(frames.size(), height, width);
    for (std::size_t b = 0; b < frames.size(); ++b) {
        std::copy(frames[b].begin(), frames[b].end(), cube.frame(b));
    }
    return cube;
}

TEST(Metrics, PsnrOfConstantOffsetIsExact) {
    // 0.125 is exact in float, so the MSE is exactly 1/64: PSNR = 20·log10(8).
    const std::vector<float> reference(300, 0.25f), estimate(300, 0.375f);
    auto value = psnr(reference.data(), estimate.data(), reference.size(), 1.0);
    ASSERT_TRUE(value) << value.error().describe();
    EXPECT_NEAR(*value, 20.0 * std::log10(8.0), 1e-12);

    // The peak enters squared: peak 255 adds 20·log10(255).
    auto scaled = psnr(reference.data(), estimate.data(), reference.size(), 255.0);
    ASSERT_TRUE(scaled);
    EXPECT_NEAR(*scaled, 20.0 * std::log10(8.0 * 255.0), 1e-12);
}

TEST(Metrics, PsnrAveragesSquaredErrorOverAllElements) {
    // Half the elements off by 0.5, half exact: MSE = 0.125, PSNR = 10·log10(8).
    std::vector<float> reference(64, 0.0f), estimate(64, 0.0f);
    for (std::size_t k = 0; k < 32; ++k) estimate[k] = 0.5f;
    auto value = psnr(reference.data(), estimate.data(), reference.size(), 1.0);
    ASSERT_TRUE(value);
    EXPECT_NEAR(*value, 10.0 * std::log10(8.0), 1e-12);
}

TEST(Metrics, PsnrOfIdenticalImagesIsInfinite) {
    const std::vector<float> image = texture(16, 16, 0.0);
    auto value = psnr(image.data(), image.data(), image.size(), 1.0);
    ASSERT_TRUE(value);
    EXPECT_TRUE(std::isinf(*value) && *value > 0.0);
}

TEST(Metrics, MeanFramePsnrAveragesPerFrameDecibels) {
    const std::size_t h = 8, w = 9;
    const Cube reference =
        cubeOf({std::vector<float>(h * w, 0.25f), std::vector<float>(h * w, 0.25f)}, h, w);
    const Cube estimate =
        cubeOf({std::vector<float>(h * w, 0.375f), std::vector<float>(h * w, 0.5f)}, h, w);
    auto value = meanFramePsnr(reference, estimate, 1.0);
    ASSERT_TRUE(value) << value.error().describe();
    EXPECT_NEAR(*value, (20.0 * std::log10(8.0) + 20.0 * std::log10(4.0)) / 2.0, 1e-12);
}

TEST(Metrics, PsnrRejectsBadInput) {
    const std::vector<float> a(10, 0.5f), b(10, 0.25f);
    std::vector<float> withNan = b;
    withNan[3] = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> withInf = b;
    withInf[9] = std::numeric_limits<float>::infinity();

    const auto expectInvalid = [](const Expected<double>& result, const std::string& field) {
        ASSERT_FALSE(result);
        EXPECT_EQ(result.error().code, ErrorCode::kInvalidParams);
        EXPECT_EQ(cup::toString(result.error().data.at("field")), field) << result.error().describe();
    };
    expectInvalid(psnr(a.data(), b.data(), 0, 1.0), "count");
    expectInvalid(psnr(a.data(), b.data(), a.size(), 0.0), "peak");
    expectInvalid(psnr(a.data(), b.data(), a.size(), -1.0), "peak");
    expectInvalid(psnr(a.data(), b.data(), a.size(), std::nan("")), "peak");
    expectInvalid(psnr(a.data(), withNan.data(), a.size(), 1.0), "estimate");
    expectInvalid(psnr(withInf.data(), b.data(), a.size(), 1.0), "reference");
    expectInvalid(psnr(nullptr, b.data(), a.size(), 1.0), "reference");

    expectInvalid(meanFramePsnr(Cube(2, 4, 4), Cube(2, 4, 5), 1.0), "estimate");
    expectInvalid(meanFramePsnr(Cube(), Cube(), 1.0), "reference");
}

TEST(Metrics, SsimOfIdenticalImagesIsOne) {
    const std::vector<float> image = texture(32, 27, 0.3);
    auto value = ssim(image.data(), image.data(), 32, 27, 1.0);
    ASSERT_TRUE(value) << value.error().describe();
    EXPECT_NEAR(*value, 1.0, 1e-12);
}

TEST(Metrics, SsimIsSymmetric) {
    const std::vector<float> a = texture(20, 24, 0.0), b = texture(20, 24, 0.6);
    auto ab = ssim(a.data(), b.data(), 20, 24, 1.0);
    auto ba = ssim(b.data(), a.data(), 20, 24, 1.0);
    ASSERT_TRUE(ab && ba);
    EXPECT_LT(*ab, 0.99);
    EXPECT_NEAR(*ab, *ba, 1e-12);
}

// Figures from scikit-image 0.19.3 (tests/core/fixtures/make_ssim_fixture.py).
TEST(Metrics, SsimAndPsnrMatchScikitImage) {
    const std::string path = cup::test::sourceDir() + "/tests/core/fixtures/ssim_fixture.txt";
    std::ifstream in(path);
    ASSERT_TRUE(in) << "cannot open " << path;
    int cases = 0;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream header(line);
        std::string tag, name;
        std::size_t height = 0, width = 0;
        double range = 0.0, expectedSsim = 0.0, expectedPsnr = 0.0;
        header >> tag >> name >> height >> width >> range >> expectedSsim >> expectedPsnr;
        ASSERT_EQ(tag, "case") << line.substr(0, 80);
        ASSERT_TRUE(header) << line.substr(0, 80);

        std::vector<std::vector<float>> images;
        for (const char* label : {"reference", "estimate"}) {
            ASSERT_TRUE(std::getline(in, line)) << name;
            std::istringstream values(line);
            std::string got;
            values >> got;
            ASSERT_EQ(got, label) << name;
            std::vector<float> image;
            double v = 0.0;
            while (values >> v) image.push_back(static_cast<float>(v));
            ASSERT_EQ(image.size(), height * width) << name << " " << label;
            images.push_back(std::move(image));
        }
        auto s = ssim(images[0].data(), images[1].data(), height, width, range);
        ASSERT_TRUE(s) << name << ": " << s.error().describe();
        EXPECT_NEAR(*s, expectedSsim, 1e-6) << name;
        auto p = psnr(images[0].data(), images[1].data(), height * width, range);
        ASSERT_TRUE(p) << name << ": " << p.error().describe();
        EXPECT_NEAR(*p, expectedPsnr, 1e-6) << name;
        ++cases;
    }
    EXPECT_EQ(cases, 4);
}

TEST(Metrics, MeanFrameSsimAveragesFrames) {
    const std::size_t h = 19, w = 23;
    const std::vector<float> a = texture(h, w, 0.0), b = texture(h, w, 0.5), c = texture(h, w, 1.5);
    auto ab = ssim(a.data(), b.data(), h, w, 1.0);
    auto ac = ssim(a.data(), c.data(), h, w, 1.0);
    ASSERT_TRUE(ab && ac);
    auto mean = meanFrameSsim(cubeOf({a, a, a}, h, w), cubeOf({b, c, a}, h, w), 1.0);
    ASSERT_TRUE(mean) << mean.error().describe();
    EXPECT_NEAR(*mean, (*ab + *ac + 1.0) / 3.0, 1e-12);
}

TEST(Metrics, SsimRejectsBadInput) {
    const std::vector<float> a = texture(10, 10, 0.0), b = texture(10, 10, 0.4);
    std::vector<float> withNan = b;
    withNan[55] = std::numeric_limits<float>::quiet_NaN();
    const auto expectInvalid = [](const Expected<double>& result, const std::string& field) {
        ASSERT_FALSE(result);
        EXPECT_EQ(result.error().code, ErrorCode::kInvalidParams);
        EXPECT_EQ(cup::toString(result.error().data.at("field")), field) << result.error().describe();
    };
    expectInvalid(ssim(a.data(), b.data(), 6, 10, 1.0), "height");  // smaller than the window
    expectInvalid(ssim(a.data(), b.data(), 10, 6, 1.0), "width");
    expectInvalid(ssim(a.data(), b.data(), 10, 10, 0.0), "data_range");
    expectInvalid(ssim(a.data(), withNan.data(), 10, 10, 1.0), "estimate");
    expectInvalid(meanFrameSsim(Cube(1, 10, 10), Cube(2, 10, 10), 1.0), "estimate");
    expectInvalid(meanFrameSsim(Cube(1, 5, 10), Cube(1, 5, 10), 1.0), "height");
    expectInvalid(meanFrameSsim(Cube(), Cube(), 1.0), "reference");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
