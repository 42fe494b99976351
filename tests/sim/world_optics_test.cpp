// The optics: the sensor blur seen through the point source, the mask's registration error
// seen through the flat field, and the beam's ellipticity.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include <cup/core/mask.h>
#include <cup/core/units.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::quietConfig;
using test::renderShot;

void setFocus(World& world) {
    StreakSettings streak = world.streak();
    streak.mode = StreakMode::kFocus;
    streak.mcpGain = 0;  // the safe Focus-mode setting
    ASSERT_TRUE(world.setStreak(streak));
}

// σ of a Gaussian through three samples at −1, 0, +1 (exact for a sampled Gaussian).
double threePointSigma(double left, double centre, double right) {
    return std::sqrt(1.0 / (std::log(centre / left) + std::log(centre / right)));
}

TEST(World, PointSourceInFocusModeShowsTheSensorBlur) {
    WorldConfig config;  // the default world
    config.geometry = {64, 64, 8, units::psToSeconds(2), 1};
    config.sensor.pointPhotoelectrons = 1e7;  // at MCP gain 0 (×0.01): ~22000 ADU peak
    World world = makeWorld(config);
    ASSERT_TRUE(world.setIllumination(Illumination::point(30, 25)));
    setFocus(world);
    const Shot shot = renderShot(world);
    const core::Image& e = shot.expectedElectrons;
    EXPECT_NEAR(threePointSigma(e.at(25, 29), e.at(25, 30), e.at(25, 31)), 0.6, 1e-3);
    EXPECT_NEAR(threePointSigma(e.at(24, 30), e.at(25, 30), e.at(26, 30)), 0.6, 1e-3);

    // The noisy frame, dark-subtracted with the world's own offset and pattern.
    auto adu = [&](std::size_t i, std::size_t j) {
        return shot.frame.at(i, j) - config.sensor.darkOffsetAdu -
               static_cast<double>(world.fixedPattern().at(i, j));
    };
    EXPECT_NEAR(threePointSigma(adu(25, 29), adu(25, 30), adu(25, 31)), 0.6, 0.02);
    EXPECT_NEAR(threePointSigma(adu(24, 30), adu(25, 30), adu(26, 30)), 0.6, 0.02);
}

constexpr int kLags = 2;

// Σ measured(x) · (M − mean M)(x − d) over the scene's interior, for |d| ≤ kLags in each axis.
std::vector<double> crossCorrelation(const core::Image& measured, const core::Image& mask) {
    double meanMask = 0;
    for (std::size_t k = 0; k < mask.size(); ++k) meanMask += mask.data()[k];
    meanMask /= static_cast<double>(mask.size());
    const int side = 2 * kLags + 1;
    std::vector<double> c(static_cast<std::size_t>(side * side), 0.0);
    const std::size_t margin = 4;
    for (int dy = -kLags; dy <= kLags; ++dy) {
        for (int dx = -kLags; dx <= kLags; ++dx) {
            double sum = 0;
            for (std::size_t i = margin; i + margin < mask.height(); ++i) {
                for (std::size_t j = margin; j + margin < mask.width(); ++j) {
                    const auto mi = static_cast<std::size_t>(static_cast<long>(i) - dy);
                    const auto mj = static_cast<std::size_t>(static_cast<long>(j) - dx);
                    sum += measured.at(i, j) * (mask.at(mi, mj) - meanMask);
                }
            }
            c[static_cast<std::size_t>((dy + kLags) * side + dx + kLags)] = sum;
        }
    }
    return c;
}

struct Peak {
    double x, y;
};

// The peak's centroid: unbiased for any symmetric kernel wider than a pixel, unlike a
// parabola through three samples (which reads 0.17 for 0.2 on this one).
Peak centroid(const std::vector<double>& c) {
    const int side = 2 * kLags + 1;
    double sum = 0, sx = 0, sy = 0;
    for (int dy = -kLags; dy <= kLags; ++dy) {
        for (int dx = -kLags; dx <= kLags; ++dx) {
            const double v = c[static_cast<std::size_t>((dy + kLags) * side + dx + kLags)];
            sum += v;
            sx += dx * v;
            sy += dy * v;
        }
    }
    return {sx / sum, sy / sum};
}

Peak correlationPeak(const World& world, std::uint64_t maskSeed) {
    const WorldGeometry& g = world.config().geometry;
    auto mask = core::randomBinaryMask(g.height, g.width, maskSeed);
    EXPECT_TRUE(mask);
    World copy = world;
    EXPECT_TRUE(copy.setMask(*mask));
    const Shot shot = renderShot(copy);
    return centroid(crossCorrelation(shot.expectedElectrons, *mask));
}

TEST(World, MaskRegistrationErrorShowsAsASubPixelCorrelationPeak) {
    // The mask's own autocorrelation wobbles off its peak; the same masks on the same world
    // without the registration error show how much, and the difference is the shift.
    WorldConfig config;
    config.geometry = {192, 192, 8, units::psToSeconds(2), 1};
    World shifted = makeWorld(config);
    config.optics.maskRegistration = {};
    World registered = makeWorld(config);
    for (World* w : {&shifted, &registered}) {
        ASSERT_TRUE(w->setIllumination(Illumination::uniform()));
        setFocus(*w);
    }
    Peak measured{0, 0}, reference{0, 0};
    const int masks = 4;
    for (int k = 0; k < masks; ++k) {
        const Peak a = correlationPeak(shifted, 100 + static_cast<std::uint64_t>(k));
        const Peak b = correlationPeak(registered, 100 + static_cast<std::uint64_t>(k));
        measured = {measured.x + a.x / masks, measured.y + a.y / masks};
        reference = {reference.x + b.x / masks, reference.y + b.y / masks};
    }
    std::printf("correlation peak (%.4f, %.4f), reference (%.4f, %.4f)\n", measured.x, measured.y,
                reference.x, reference.y);
    EXPECT_NEAR(reference.x, 0.0, 0.01);
    EXPECT_NEAR(reference.y, 0.0, 0.01);
    EXPECT_NEAR(measured.x - reference.x, 0.2, 0.02);
    EXPECT_NEAR(measured.y - reference.y, -0.15, 0.02);
}

TEST(World, ImagedMaskIsTheNominalOneWithoutBlurOrShift) {
    WorldConfig config = quietConfig(40, 48, 4);
    World world = makeWorld(config);
    auto mask = core::randomBinaryMask(40, 48, 3);
    ASSERT_TRUE(mask);
    ASSERT_TRUE(world.setMask(*mask));
    for (std::size_t k = 0; k < mask->size(); ++k) {
        ASSERT_FLOAT_EQ(world.imagedMask().data()[k], mask->data()[k]);
    }
    // A shift alone interpolates linearly between neighbouring mirrors.
    config.optics.maskRegistration = {0.25, 0.0};
    World shifted = makeWorld(config);
    ASSERT_TRUE(shifted.setMask(*mask));
    for (std::size_t i = 0; i < 40; ++i) {
        for (std::size_t j = 1; j < 48; ++j) {
            ASSERT_NEAR(shifted.imagedMask().at(i, j),
                        0.75 * mask->at(i, j) + 0.25 * mask->at(i, j - 1), 1e-6);
        }
    }
}

// Second moments of the Focus-mode image around the beam centre (y up).
struct Spread {
    double xx, yy, xy;
};

Spread spread(const core::Image& e, std::size_t height, std::size_t width, double cx, double cy) {
    Spread s{0, 0, 0};
    double sum = 0;
    for (std::size_t i = 0; i < height; ++i) {
        for (std::size_t j = 0; j < width; ++j) {
            const double x = static_cast<double>(j) - cx, y = -(static_cast<double>(i) - cy);
            const double v = e.at(i, j);
            s.xx += v * x * x;
            s.yy += v * y * y;
            s.xy += v * x * y;
            sum += v;
        }
    }
    return {s.xx / sum, s.yy / sum, s.xy / sum};
}

TEST(World, EllipticityStretchesTheBeamAlongItsAxis) {
    // At 1 ps the petals turn many times during the pulse: the Focus image is the two rings.
    WorldConfig config = quietConfig(96, 96, 8);
    config.source.ellipticity = 0.05;
    config.source.randomEllipticityAxis = false;
    for (const double axisDeg : {0.0, 90.0, 45.0}) {
        config.source.ellipticityAxis = units::degToRad(axisDeg);
        World world = makeWorld(config);
        ASSERT_TRUE(world.setCommandedDelay(units::fsToSeconds(1000)));
        setFocus(world);
        const Shot shot = renderShot(world);
        EXPECT_DOUBLE_EQ(shot.truth.ellipticityAxis, config.source.ellipticityAxis);
        const Spread s = spread(shot.expectedElectrons, 96, 96, 47.5, 47.5);
        // Stretching by (1 + ε) along the axis and 1/(1 + ε) across it.
        const double ratio = std::pow(1.05, 4);
        const double along =
            (s.xx + s.yy) / 2 + std::sqrt(std::pow((s.xx - s.yy) / 2, 2) + s.xy * s.xy);
        const double across = (s.xx + s.yy) - along;
        EXPECT_NEAR(along / across, ratio, 0.01 * ratio) << axisDeg;
        const double axis = 0.5 * std::atan2(2 * s.xy, s.xx - s.yy);
        EXPECT_NEAR(std::remainder(units::radToDeg(axis) - axisDeg, 180.0), 0.0, 0.5) << axisDeg;
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
