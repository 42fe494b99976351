// The world against core: on an ideal world the sensor image must be core's CupOperator applied
// to core's renderLightSpring cube, although the two are written independently. Also the
// ideal world's promises (no noise) and determinism.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <omp.h>

#include <cup/core/cup_operator.h>
#include <cup/core/lightspring.h>
#include <cup/core/mask.h>
#include <cup/core/units.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::renderShot;
using units::fsToSeconds;
using units::psToSeconds;

struct IdealCase {
    int l1;
    int l2;
    double delayFs;
    std::size_t height, width, frames;
    int shear;
    double frameIntervalPs;
};

class WorldIdeal : public ::testing::TestWithParam<IdealCase> {};

TEST_P(WorldIdeal, MatchesCoreOperatorOnCoreScene) {
    const IdealCase c = GetParam();
    WorldConfig config;
    config.ideal = true;
    config.geometry = {c.height, c.width, c.frames, psToSeconds(2), static_cast<double>(c.shear)};
    config.source.l1 = c.l1;
    config.source.l2 = c.l2;
    World world = makeWorld(config);
    auto mask = core::randomBinaryMask(c.height, c.width, 11);
    ASSERT_TRUE(mask);
    ASSERT_TRUE(world.setMask(*mask));
    ASSERT_TRUE(world.setCommandedDelay(fsToSeconds(c.delayFs)));
    StreakSettings streak = world.streak();
    streak.timeRange = psToSeconds(c.frameIntervalPs) * static_cast<double>(c.frames);
    ASSERT_TRUE(world.setStreak(streak));
    const Shot shot = renderShot(world);

    core::SceneGeometry scene;
    scene.height = c.height;
    scene.width = c.width;
    scene.frames = c.frames;
    scene.frameInterval = psToSeconds(c.frameIntervalPs);
    auto cube = core::renderLightSpring({c.l1, c.l2, config.source.tau, config.source.tau0},
                                        fsToSeconds(c.delayFs), scene);
    ASSERT_TRUE(cube);
    auto op = core::CupOperator::create(*mask, {c.frames, c.shear, core::ShearAxis::kRows});
    ASSERT_TRUE(op);
    core::Image y = op->makeMeasurement();
    op->forward(*cube, y);

    ASSERT_EQ(world.sensorHeight(), y.height());
    ASSERT_EQ(world.sensorWidth(), y.width());
    EXPECT_NEAR(shot.truth.frameInterval, psToSeconds(c.frameIntervalPs), 1e-20);
    const double scale = shot.truth.photonScale * shot.truth.mcpMultiplier;
    ASSERT_GT(scale, 0);
    const float* coreY = y.data();
    const double coreMax = *std::max_element(coreY, coreY + y.size());
    double worst = 0;
    for (std::size_t k = 0; k < y.size(); ++k) {
        worst = std::max(worst, std::abs(shot.expectedElectrons.data()[k] / scale - coreY[k]));
    }
    EXPECT_LT(worst, 2e-6 * coreMax) << "largest difference against core's operator";
    // Without blur the brightest pixel is the photon budget.
    EXPECT_NEAR(coreMax * scale, config.sensor.peakPhotoelectrons, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(World, WorldIdeal,
                         ::testing::Values(IdealCase{1, -1, 30, 64, 80, 12, 1, 2},
                                           IdealCase{2, -1, -45, 48, 40, 9, 2, 2},
                                           IdealCase{3, 0, 100, 40, 56, 7, 1, 3.5},
                                           IdealCase{-2, 2, 60, 33, 31, 16, 3, 1}));

TEST(World, IdealFramesAreTheRoundedExpectationWithoutNoise) {
    WorldConfig config;
    config.ideal = true;
    config.geometry = {48, 48, 8, psToSeconds(2), 1};
    config.sensor.peakPhotoelectrons = 5000;
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(fsToSeconds(40)));
    const Shot a = renderShot(world, 0);
    const Shot b = renderShot(world, 1);
    EXPECT_EQ(a.frame.pixels, b.frame.pixels) << "an ideal world has no noise";
    for (std::size_t k = 0; k < a.frame.pixels.size(); ++k) {
        ASSERT_EQ(a.frame.pixels[k], std::nearbyint(a.expectedElectrons.data()[k])) << k;
    }
    EXPECT_EQ(*std::max_element(a.frame.pixels.begin(), a.frame.pixels.end()), 5000);
    EXPECT_EQ(a.truth.pulseCentre, 0.0);
    EXPECT_EQ(a.truth.petalPhase, 0.0);
}

TEST(World, SameSeedGivesIdenticalFramesAndShotKIsReproducible) {
    WorldConfig config;
    config.geometry = {48, 40, 8, psToSeconds(2), 1};
    config.seed = 5;
    World first = makeWorld(config);
    World second = makeWorld(config);
    for (World* w : {&first, &second}) ASSERT_TRUE(w->setCommandedDelay(fsToSeconds(30)));

    for (int k = 0; k < 3; ++k) ASSERT_TRUE(first.acquire());
    auto fourth = first.acquire();
    ASSERT_TRUE(fourth);
    ASSERT_TRUE(first.lastShot());
    EXPECT_EQ(first.lastShot()->truth.shotIndex, 3u);
    const Shot direct = renderShot(second, 3);
    EXPECT_EQ(fourth->pixels, direct.frame.pixels);
    EXPECT_EQ(first.lastShot()->truth.pulseCentre, direct.truth.pulseCentre);

    const Shot other = renderShot(second, 4);
    EXPECT_NE(other.frame.pixels, direct.frame.pixels);
}

TEST(World, FramesDoNotDependOnTheThreadCount) {
    WorldConfig config;  // the default 256 × 256 × 32 world: big enough to use threads
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(fsToSeconds(30)));
    auto mask = core::randomBinaryMask(256, 256, 4);
    ASSERT_TRUE(mask);
    ASSERT_TRUE(world.setMask(*mask));
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const Shot serial = renderShot(world, 7);
    omp_set_num_threads(std::max(2, threads));
    const Shot parallel = renderShot(world, 7);
    omp_set_num_threads(threads);
    EXPECT_EQ(serial.frame.pixels, parallel.frame.pixels);
}

TEST(World, DifferentSeedsGiveDifferentNoiseAndFixedPattern) {
    WorldConfig config;
    config.geometry = {32, 32, 4, psToSeconds(2), 1};
    World a = makeWorld(config);
    config.seed = 2;
    World b = makeWorld(config);
    for (World* w : {&a, &b}) ASSERT_TRUE(w->setIllumination(Illumination::dark()));
    const Shot sa = renderShot(a), sb = renderShot(b);
    std::size_t differing = 0;
    for (std::size_t k = 0; k < sa.frame.pixels.size(); ++k) {
        differing += sa.frame.pixels[k] != sb.frame.pixels[k] ? 1 : 0;
    }
    EXPECT_GT(differing, sa.frame.pixels.size() / 2);
    std::size_t patternDiffers = 0;
    for (std::size_t k = 0; k < a.fixedPattern().size(); ++k) {
        patternDiffers += a.fixedPattern().data()[k] != b.fixedPattern().data()[k] ? 1 : 0;
    }
    EXPECT_EQ(patternDiffers, a.fixedPattern().size());
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
