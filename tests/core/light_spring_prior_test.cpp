// The shot-noise estimate behind pnp-ffdnet's light-spring prior, and the scale it gives,
// against values worked out by hand.
#include <cup/core/light_spring_prior.h>
#include <gtest/gtest.h>

#include <cmath>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr ModelFitNoise kCamera{0.5, 1.5, 3.0};  // ADU/e⁻, F, e⁻ rms

TEST(BrightRelativeNoise, IsTheNoiseModelsRelativeSpreadAtTheBrightEnd) {
    Image flat(20, 50);
    flat.fill(400.0f);
    // var = 0.5 · 1.5 · 400 + (0.5 · 3)² = 302.25 ADU².
    EXPECT_NEAR(*brightRelativeNoise(flat, kCamera), std::sqrt(302.25) / 400.0, 1e-12);

    // A ramp 0 … 1000 over 1001 pixels: the 99th percentile is pixel 990.
    Image ramp(1, 1001);
    for (std::size_t j = 0; j < ramp.width(); ++j) ramp.at(0, j) = float(j);
    const double m = 990.0;
    EXPECT_NEAR(*brightRelativeNoise(ramp, kCamera), std::sqrt(0.75 * m + 2.25) / m, 1e-12);

    // Without read noise only the fit's floor of a tenth of an electron, (0.1 · 0.5)² ADU², is
    // left beside the shot noise, and four times the light nearly halves the relative noise.
    Image brighter(20, 50);
    brighter.fill(1600.0f);
    const ModelFitNoise noReadNoise{0.5, 1.5, 0.0};
    EXPECT_NEAR(*brightRelativeNoise(flat, noReadNoise), std::sqrt(300.0025) / 400.0, 1e-12);
    EXPECT_NEAR(*brightRelativeNoise(brighter, noReadNoise), std::sqrt(1200.0025) / 1600.0, 1e-12);
}

TEST(BrightRelativeNoise, AFrameWithoutLightOrABadNoiseModelIsAnError) {
    Image dark(10, 10);
    dark.fill(-1.0f);
    auto noLight = brightRelativeNoise(dark, kCamera);
    ASSERT_FALSE(noLight.hasValue());
    EXPECT_EQ(noLight.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(noLight.error().message.find("dark frame"), std::string::npos);

    EXPECT_FALSE(brightRelativeNoise(Image(), kCamera).hasValue());
    Image lit(4, 4);
    lit.fill(100.0f);
    EXPECT_FALSE(brightRelativeNoise(lit, {0.0, 1.5, 3.0}).hasValue());
    EXPECT_FALSE(brightRelativeNoise(lit, {0.5, std::nan(""), 3.0}).hasValue());
    EXPECT_FALSE(brightRelativeNoise(lit, {0.5, 1.5, -1.0}).hasValue());
}

TEST(LightSpringSigmaScale, RisesLogLinearlyFromTheBrightToTheDimShotScale) {
    EXPECT_EQ(lightSpringSigmaScale(0.0), kBrightShotSigmaScale);
    EXPECT_EQ(lightSpringSigmaScale(kQuietShotRelativeNoise), kBrightShotSigmaScale);
    EXPECT_EQ(lightSpringSigmaScale(kDimShotRelativeNoise), kDimShotSigmaScale);
    EXPECT_EQ(lightSpringSigmaScale(1.0), kDimShotSigmaScale);
    // At the geometric mean of the two noise levels, the geometric mean of the two scales.
    const double middle = std::sqrt(kQuietShotRelativeNoise * kDimShotRelativeNoise);
    EXPECT_NEAR(lightSpringSigmaScale(middle),
                std::sqrt(kBrightShotSigmaScale * kDimShotSigmaScale), 1e-9);
    double previous = 0;
    for (double noise = 0.01; noise < 0.2; noise *= 1.1) {
        const double scale = lightSpringSigmaScale(noise);
        EXPECT_GE(scale, previous) << noise;
        previous = scale;
    }
    // No estimate (a frame without light): the usual prior.
    EXPECT_EQ(lightSpringSigmaScale(std::nan("")), kBrightShotSigmaScale);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
