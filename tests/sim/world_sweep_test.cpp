// The continuous sweep: a still point smears evenly over s·B rows, fractional sub-pixel shifts
// keep every photoelectron, and Focus mode leaves the image at the sweep's start.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <cup/core/units.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::quietConfig;
using test::renderShot;
using test::total;

constexpr std::size_t kRow = 10, kColumn = 20;

Shot pointShot(WorldConfig config, StreakMode mode = StreakMode::kOperate) {
    World world = makeWorld(config);
    EXPECT_TRUE(world.setIllumination(
        Illumination::point(static_cast<double>(kColumn), static_cast<double>(kRow))));
    StreakSettings streak = world.streak();
    streak.mode = mode;
    EXPECT_TRUE(world.setStreak(streak));
    return renderShot(world);
}

TEST(World, ContinuousSweepSmearsStillPointEvenlyOverShearTimesFramesRows) {
    WorldConfig config = quietConfig(48, 40, 16);
    config.sweep.substepsPerFrame = 64;
    const Shot shot = pointShot(config);
    const core::Image& e = shot.expectedElectrons;
    const double rows = 16;  // s · B with s = 1
    const double perRow = config.sensor.pointPhotoelectrons / rows;
    // Linear interpolation of a one-pixel row moving across the first and last half pixel:
    // 1/8 spills past each end of the s·B rows, 1/8 is missing from each end row.
    EXPECT_NEAR(e.at(kRow - 1, kColumn), perRow / 8, 1e-5 * perRow);
    EXPECT_NEAR(e.at(kRow, kColumn), perRow * 7 / 8, 1e-5 * perRow);
    for (std::size_t i = kRow + 1; i + 1 < kRow + 16; ++i) {
        EXPECT_NEAR(e.at(i, kColumn), perRow, 1e-5 * perRow) << "row " << i;
    }
    EXPECT_NEAR(e.at(kRow + 15, kColumn), perRow * 7 / 8, 1e-5 * perRow);
    EXPECT_NEAR(e.at(kRow + 16, kColumn), perRow / 8, 1e-5 * perRow);
    double column = 0;
    for (std::size_t i = 0; i < e.height(); ++i) column += e.at(i, kColumn);
    EXPECT_NEAR(column, rows * perRow, 1e-5 * column) << "the smear holds exactly s·B rows";
    EXPECT_NEAR(total(e), column, 1e-6 * column) << "nothing outside the point's column";
}

TEST(World, SweepWithShearTwoCoversTwiceTheRows) {
    WorldConfig config = quietConfig(48, 40, 8);
    config.geometry.shearPixelsPerFrame = 2;
    config.sweep.substepsPerFrame = 64;
    const Shot shot = pointShot(config);
    const core::Image& e = shot.expectedElectrons;
    const double perRow = config.sensor.pointPhotoelectrons / 16;
    for (std::size_t i = kRow + 1; i + 1 < kRow + 16; ++i) {
        EXPECT_NEAR(e.at(i, kColumn), perRow, 1e-4 * perRow) << "row " << i;
    }
    for (std::size_t i = 0; i < e.height(); ++i) {
        if (i + 1 < kRow || i > kRow + 16) {
            EXPECT_EQ(e.at(i, kColumn), 0.0f) << "row " << i;
        }
    }
    EXPECT_NEAR(total(e), config.sensor.pointPhotoelectrons, 1e-5 * total(e));
}

struct FractionalCase {
    double shear;
    int substeps;
};

class WorldFractionalSweep : public ::testing::TestWithParam<FractionalCase> {};

TEST_P(WorldFractionalSweep, ConservesSignalAndCentresTheSmear) {
    const FractionalCase c = GetParam();
    WorldConfig config = quietConfig(40, 40, 16);
    config.geometry.shearPixelsPerFrame = c.shear;
    config.sweep.substepsPerFrame = c.substeps;
    const Shot shot = pointShot(config);
    const core::Image& e = shot.expectedElectrons;
    const double sum = total(e);
    EXPECT_NEAR(sum, config.sensor.pointPhotoelectrons, 1e-5 * sum);
    double rowMoment = 0;
    for (std::size_t i = 0; i < e.height(); ++i)
        rowMoment += static_cast<double>(i) * e.at(i, kColumn);
    // The sweep's mean offset is s (B − 1) / 2.
    EXPECT_NEAR(rowMoment / sum, static_cast<double>(kRow) + c.shear * 15 / 2, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(World, WorldFractionalSweep,
                         ::testing::Values(FractionalCase{1, 8}, FractionalCase{1, 13},
                                           FractionalCase{1.5, 10}, FractionalCase{0.75, 9},
                                           FractionalCase{2.25, 8}));

TEST(World, SensorKeepsExactlyItsRowsAndClipsTheSweepTails) {
    // A flat field touches both ends: the half-pixel tails beyond the sensor are lost.
    WorldConfig config = quietConfig(16, 8, 4);
    config.sweep.substepsPerFrame = 8;
    World world = makeWorld(config);
    ASSERT_TRUE(world.setIllumination(Illumination::uniform()));
    const Shot shot = renderShot(world);
    EXPECT_EQ(world.sensorHeight(), 16u + 3u);
    EXPECT_EQ(shot.frame.height, 19u);
    const double perPixel = config.sensor.uniformPhotoelectrons;
    // Sub-step offsets of the first frame: −7/16 … +7/16; what lands above row 0 is lost.
    const double lostFraction = (1.0 / 8) / 4;  // 1/8 of a row per end, over 4 frames
    for (std::size_t j = 0; j < 8; ++j) {
        double column = 0;
        for (std::size_t i = 0; i < 19; ++i) column += shot.expectedElectrons.at(i, j);
        EXPECT_NEAR(column, perPixel * (16 - 2 * lostFraction), 1e-4 * column);
    }
}

TEST(World, FocusModeImagesAtTheSweepStartOverTheWholeExposure) {
    WorldConfig config;  // the default world: blur and mask optics on
    config.geometry.height = 64;
    config.geometry.width = 48;
    config.geometry.frames = 16;
    World world = makeWorld(config);
    ASSERT_TRUE(world.setIllumination(Illumination::uniform()));
    StreakSettings streak = world.streak();
    streak.mode = StreakMode::kFocus;
    ASSERT_TRUE(world.setStreak(streak));
    const Shot shot = renderShot(world);
    const core::Image& e = shot.expectedElectrons;
    for (std::size_t i = 5; i < 59; ++i) {
        for (std::size_t j = 5; j < 43; ++j) {
            ASSERT_NEAR(e.at(i, j), config.sensor.uniformPhotoelectrons, 0.05) << i << "," << j;
        }
    }
    for (std::size_t i = 64 + 3; i < e.height(); ++i) {
        for (std::size_t j = 0; j < 48; ++j) ASSERT_EQ(e.at(i, j), 0.0f) << i << "," << j;
    }
}

TEST(World, FocusModeLightSpringCarriesTheWholePulse) {
    // Focus mode puts all the light on H rows: far brighter than the budget set for the sweep,
    // and (with no rotation at δt = 0) the sum of the Operate frames' light and more.
    WorldConfig config = quietConfig(48, 48, 16);
    World world = makeWorld(config);
    const Shot operate = renderShot(world);
    StreakSettings streak = world.streak();
    streak.mode = StreakMode::kFocus;
    ASSERT_TRUE(world.setStreak(streak));
    const Shot focus = renderShot(world);
    EXPECT_DOUBLE_EQ(focus.truth.photonScale, operate.truth.photonScale);
    EXPECT_GT(total(focus.expectedElectrons), total(operate.expectedElectrons));
    // The pulse's full integral is √(π/(4 ln 2)) τ; the 32 ps window holds part of it.
    const double fullPulse = std::sqrt(std::numbers::pi / (4 * std::numbers::ln2)) * 40;
    double window = 0;
    for (int k = 0; k < 16; ++k) {
        const double t = (k - 7.5) * 2;
        window += 2 * std::exp(-4 * std::numbers::ln2 * t * t / (40 * 40));
    }
    EXPECT_NEAR(total(focus.expectedElectrons) / total(operate.expectedElectrons),
                fullPulse / window, 1e-3);
    for (std::size_t i = 48; i < focus.expectedElectrons.height(); ++i) {
        ASSERT_EQ(focus.expectedElectrons.at(i, 20), 0.0f);
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
