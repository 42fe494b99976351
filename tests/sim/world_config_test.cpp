// What the world refuses: each error names the config key or argument at fault.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include <cup/core/units.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;

std::string fieldOf(const Error& error) {
    auto it = error.data.find("field");
    return it == error.data.end() ? std::string() : cup::toString(it->second);
}

std::string rejectedField(const WorldConfig& config) {
    auto world = World::create(config);
    if (world) return "accepted";
    EXPECT_EQ(world.error().code, ErrorCode::kInvalidParams);
    return fieldOf(world.error());
}

TEST(World, RejectsBadConfigNamingTheKey) {
    WorldConfig c;
    c.source.l2 = c.source.l1;
    EXPECT_EQ(rejectedField(c), "l2");
    c = {};
    c.sweep.substepsPerFrame = 0;
    EXPECT_EQ(rejectedField(c), "sweep_substeps");
    c = {};
    c.geometry.frames = 0;
    EXPECT_EQ(rejectedField(c), "frames");
    c = {};
    c.geometry.shearPixelsPerFrame = -1;
    EXPECT_EQ(rejectedField(c), "shear_px_per_frame");
    c = {};
    c.sensor.excessNoiseFactor = 0.5;
    EXPECT_EQ(rejectedField(c), "excess_noise_factor");
    c = {};
    c.sensor.readNoiseE = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(rejectedField(c), "read_noise_e");
    c = {};
    c.optics.maskRegistration = {std::numeric_limits<double>::infinity(), 0};
    EXPECT_EQ(rejectedField(c), "mask_registration_px");
    c = {};
    c.source.ellipticity = 0.9;
    EXPECT_EQ(rejectedField(c), "ellipticity");
    c = {};
    c.interferometer.delayZeroOffset = 1.0;
    EXPECT_EQ(rejectedField(c), "delay_zero_offset_fs");
    c = {};
    c.sensor.gainAduPerE = 0;
    EXPECT_EQ(rejectedField(c), "gain_adu_per_e");
    // `ideal` replaces the effect knobs, so a bad one of those no longer matters.
    c = {};
    c.optics.sensorBlurSigmaPx = -1;
    EXPECT_EQ(rejectedField(c), "sensor_blur_sigma_px");
    c.ideal = true;
    EXPECT_EQ(rejectedField(c), "accepted");
}

TEST(World, RejectsMasksThatAreNotTheScenesBinaryPattern) {
    WorldConfig config;
    config.geometry = {16, 24, 4, units::psToSeconds(2), 1};
    World world = makeWorld(config);
    core::Image wrongSize(24, 16);
    auto status = world.setMask(wrongSize);
    ASSERT_FALSE(status);
    EXPECT_EQ(fieldOf(status.error()), "mask");
    core::Image grey(16, 24);
    grey.fill(0.5f);
    ASSERT_FALSE(world.setMask(grey));
    EXPECT_FLOAT_EQ(world.nominalMask().at(3, 3), 1.0f) << "a refused mask leaves the old one";
}

TEST(World, RejectsBadDelaysIlluminationAndStreakSettings) {
    WorldConfig config;
    config.geometry = {16, 24, 4, units::psToSeconds(2), 1};
    World world = makeWorld(config);
    EXPECT_FALSE(world.setCommandedDelay(std::numeric_limits<double>::quiet_NaN()));
    EXPECT_FALSE(world.setCommandedDelay(2e-9));
    EXPECT_TRUE(world.setCommandedDelay(units::fsToSeconds(-300)));
    EXPECT_FALSE(world.setIllumination(Illumination::point(24, 3)));
    EXPECT_FALSE(world.setIllumination(Illumination::point(3, -0.5)));
    EXPECT_TRUE(world.setIllumination(Illumination::point(23, 15)));
    StreakSettings streak = world.streak();
    streak.timeRange = 0;
    EXPECT_FALSE(world.setStreak(streak));
    streak.timeRange = units::psToSeconds(64);
    streak.mcpGain = -1;
    EXPECT_FALSE(world.setStreak(streak));
}

TEST(World, StartsWithTheDocumentedStreakSettings) {
    WorldConfig config;
    config.geometry.frames = 16;
    config.geometry.frameInterval = units::psToSeconds(3);
    World world = makeWorld(config);
    EXPECT_NEAR(world.streak().timeRange, units::psToSeconds(48), 1e-24);
    EXPECT_NEAR(world.frameInterval(), units::psToSeconds(3), 1e-24);
    EXPECT_EQ(world.streak().mcpGain, config.sweep.mcpGainReference);
    EXPECT_DOUBLE_EQ(world.mcpMultiplier(), 1.0);
    EXPECT_EQ(world.streak().mode, StreakMode::kOperate);
    EXPECT_TRUE(world.streak().shutterOpen);
    StreakSettings faster = world.streak();
    faster.timeRange = units::psToSeconds(96);
    ASSERT_TRUE(world.setStreak(faster));
    EXPECT_NEAR(world.frameInterval(), units::psToSeconds(6), 1e-24);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
