// The sensor: photon, MCP excess and read noise, gain, dark offset with its fixed pattern,
// clipping, and the MCP gain setting.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <cup/core/mask.h>
#include <cup/core/units.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::Moments;
using test::moments;
using test::pixels;
using test::Region;
using test::renderShot;

constexpr double kQuantisation = 1.0 / 12;  // ADU², rounding to integers

World flatFieldWorld(WorldConfig config, double photoelectrons) {
    config.sensor.uniformPhotoelectrons = photoelectrons;
    World world = makeWorld(config);
    EXPECT_TRUE(world.setIllumination(Illumination::uniform()));
    StreakSettings streak = world.streak();
    streak.mode = StreakMode::kFocus;
    EXPECT_TRUE(world.setStreak(streak));
    return world;
}

void expectFlatFieldStatistics(const WorldConfig& config, double lambda) {
    const World world = flatFieldWorld(config, lambda);
    const Shot a = renderShot(world, 0), b = renderShot(world, 1);
    const Region inner{8, config.geometry.height - 8, 8, config.geometry.width - 8};
    const SensorConfig& s = config.sensor;
    // The expectation really is λ there (mask optics and blur leave a flat field flat).
    const Moments expected =
        moments(inner, pixels(a.expectedElectrons), pixels(a.expectedElectrons), 0);
    ASSERT_NEAR(expected.mean, lambda, 1e-3 * lambda);
    // The difference of two frames cancels the fixed pattern: var = 2 g² (F λ + read²).
    const Moments difference = moments(inner, pixels(a.frame), pixels(b.frame), 1.0);
    const double excess = s.photonNoise ? s.excessNoiseFactor : 0.0;
    const double predicted =
        s.gainAduPerE * s.gainAduPerE * (excess * lambda + s.readNoiseE * s.readNoiseE) +
        kQuantisation;
    const auto count =
        static_cast<double>((inner.row1 - inner.row0) * (inner.column1 - inner.column0));
    const Moments mean = moments(inner, pixels(a.frame), pixels(a.frame), 0);
    EXPECT_NEAR(mean.mean, s.gainAduPerE * lambda + s.darkOffsetAdu,
                0.002 * (s.gainAduPerE * lambda) + 5 * std::sqrt(predicted / count));
    EXPECT_NEAR(difference.variance / 2, predicted, 0.03 * predicted);
}

TEST(World, FlatExposureMeanAndVarianceMatchTheSensorModel) {
    WorldConfig config;
    config.geometry = {256, 256, 8, units::psToSeconds(2), 1};
    expectFlatFieldStatistics(config, 2000);
}

// calibrate.gain relies on this: in Operate mode the flat lamp puts its level on every sensor
// row that all frames of the sweep reach, away from the blurred edges.
TEST(World, FlatLampInOperateLightsTheSweptRowsAtItsLevel) {
    WorldConfig config;
    config.geometry = {64, 48, 8, units::psToSeconds(2), 1};
    World world = makeWorld(config);
    ASSERT_EQ(world.streak().mode, StreakMode::kOperate);
    ASSERT_TRUE(world.setIllumination(Illumination::flat(1234)));
    const Shot shot = renderShot(world, 0);
    const Region swept{7 + 4, 64 - 4, 4, 48 - 4};  // rows s·(B − 1) … H − 1, 4 px in
    const Moments m =
        moments(swept, pixels(shot.expectedElectrons), pixels(shot.expectedElectrons), 0);
    EXPECT_NEAR(m.mean, 1234, 1e-3 * 1234);
    EXPECT_LT(std::sqrt(std::max(m.variance, 0.0)), 1e-3 * 1234);  // round-off can go below 0
    EXPECT_FALSE(world.setIllumination(Illumination::flat(-1)));
}

TEST(World, FlatExposureWithoutExcessNoiseIsPoissonPlusRead) {
    WorldConfig config;
    config.geometry = {200, 200, 8, units::psToSeconds(2), 1};
    config.sensor.excessNoiseFactor = 1;
    config.sensor.readNoiseE = 10;
    config.sensor.gainAduPerE = 1.5;
    expectFlatFieldStatistics(config, 400);
}

TEST(World, FlatExposureAtLowLightKeepsItsVariance) {
    // Small means go through the product-of-uniforms Poisson draw and Gamma shapes below 1.
    WorldConfig config;
    config.geometry = {200, 200, 8, units::psToSeconds(2), 1};
    config.sensor.excessNoiseFactor = 4;
    config.sensor.readNoiseE = 0;
    config.sensor.gainAduPerE = 8;
    expectFlatFieldStatistics(config, 3);
}

TEST(World, PhotonNoiseOffLeavesOnlyReadNoise) {
    WorldConfig config;
    config.geometry = {200, 200, 8, units::psToSeconds(2), 1};
    config.sensor.photonNoise = false;
    expectFlatFieldStatistics(config, 2000);
}

TEST(World, DarkFrameIsTheOffsetWithItsFixedPattern) {
    WorldConfig config;
    config.geometry = {256, 256, 8, units::psToSeconds(2), 1};
    World world = makeWorld(config);
    ASSERT_TRUE(world.setIllumination(Illumination::dark()));
    const Shot a = renderShot(world, 0), b = renderShot(world, 1);
    const Region all{0, world.sensorHeight(), 0, world.sensorWidth()};
    const SensorConfig& s = config.sensor;
    const Moments level = moments(all, pixels(a.frame), pixels(a.frame), 0);
    EXPECT_NEAR(level.mean, s.darkOffsetAdu, 0.05);
    const Moments difference = moments(all, pixels(a.frame), pixels(b.frame), 1.0);
    const double readVariance = std::pow(s.gainAduPerE * s.readNoiseE, 2) + kQuantisation;
    EXPECT_NEAR(difference.variance / 2, readVariance, 0.03 * readVariance);
    // The frames' mean keeps the whole pattern and half the read variance.
    auto average = [&](std::size_t i, std::size_t j) {
        return (static_cast<double>(a.frame.at(i, j)) + b.frame.at(i, j)) / 2;
    };
    const Moments mean = moments(all, average, average, 0);
    const double patternRms = std::sqrt(mean.variance - difference.variance / 4);
    EXPECT_NEAR(patternRms, s.fixedPatternRmsAdu, 0.03 * s.fixedPatternRmsAdu);
    // …and it is the pattern the world reports.
    const Moments residual = moments(all, average, pixels(world.fixedPattern()), 1.0);
    EXPECT_NEAR(residual.variance, difference.variance / 4, 0.05 * difference.variance / 4);
    for (std::size_t k = 0; k < a.expectedElectrons.size(); ++k) {
        ASSERT_EQ(a.expectedElectrons.data()[k], 0.0f);
    }
}

TEST(World, ClosedShutterGivesADarkFrame) {
    WorldConfig config;
    config.geometry = {64, 64, 8, units::psToSeconds(2), 1};
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(units::fsToSeconds(30)));
    StreakSettings streak = world.streak();
    streak.shutterOpen = false;
    ASSERT_TRUE(world.setStreak(streak));
    const Shot closed = renderShot(world, 3);
    ASSERT_TRUE(world.setIllumination(Illumination::dark()));
    const Shot dark = renderShot(world, 3);
    EXPECT_EQ(closed.frame.pixels, dark.frame.pixels);
    EXPECT_FALSE(closed.truth.shutterOpen);
    EXPECT_EQ(closed.truth.peakPhotoelectrons, 0.0);
}

TEST(World, ClipsAtSixteenBits) {
    WorldConfig config;
    config.geometry = {64, 64, 8, units::psToSeconds(2), 1};
    config.sensor.peakPhotoelectrons = 1e6;
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(units::fsToSeconds(30)));
    const Shot shot = renderShot(world);
    std::size_t saturated = 0;
    for (std::size_t k = 0; k < shot.frame.pixels.size(); ++k) {
        const double expectedAdu = config.sensor.gainAduPerE * shot.expectedElectrons.data()[k] +
                                   config.sensor.darkOffsetAdu;
        if (expectedAdu > 70000) {
            ASSERT_EQ(shot.frame.pixels[k], 65535) << "a bright pixel wrapped instead of clipping";
            ++saturated;
        }
    }
    EXPECT_GT(saturated, 10u);
}

TEST(World, McpGainScalesTheSignalExponentially) {
    WorldConfig config;
    config.geometry = {32, 32, 8, units::psToSeconds(2), 1};
    World world = flatFieldWorld(config, 1000);
    auto centre = [&](int mcpGain) {
        StreakSettings streak = world.streak();
        streak.mcpGain = mcpGain;
        EXPECT_TRUE(world.setStreak(streak));
        const Shot shot = renderShot(world);
        EXPECT_DOUBLE_EQ(shot.truth.mcpMultiplier, world.mcpMultiplier());
        return static_cast<double>(shot.expectedElectrons.at(16, 16));
    };
    const double reference = centre(config.sweep.mcpGainReference);
    EXPECT_NEAR(reference, 1000, 1e-3);
    EXPECT_NEAR(centre(config.sweep.mcpGainReference + 20) / reference, 10, 1e-4);
    EXPECT_NEAR(centre(0) / reference, 0.01, 1e-7);
    StreakSettings bad = world.streak();
    bad.mcpGain = 64;
    EXPECT_FALSE(world.setStreak(bad));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
