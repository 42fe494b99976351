// The source and the interferometer: petals turn at Ω of the TRUE delay (commanded plus the
// interferometer's own zero), per-shot draws, and the default world's photon budget and speed.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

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

// Phase c of petals R(r) cos(n θ − c) in sensor rows [row0, row0 + size) around the centre,
// y up. The projections on cos nθ and sin nθ are normalised by their own weights on this
// square grid (which differ, by Σ R cos 2nθ), so the estimate has no grid bias.
double petalPhase(const core::Image& e, std::size_t row0, std::size_t size, int n, double cx,
                  double cy, double beamRadius) {
    double pc = 0, ps = 0, scc = 0, sss = 0;
    for (std::size_t i = 0; i < size; ++i) {
        for (std::size_t j = 0; j < size; ++j) {
            const double x = static_cast<double>(j) - cx, y = -(static_cast<double>(i) - cy);
            const double theta = std::atan2(y, x);
            const double lg = core::lgAmplitude(std::hypot(x, y), n / 2, beamRadius);
            const double c = std::cos(n * theta), s = std::sin(n * theta);
            const double v = e.at(row0 + i, j);
            pc += v * c;
            ps += v * s;
            scc += lg * lg * c * c;
            sss += lg * lg * s * s;
        }
    }
    return std::atan2(ps / sss, pc / scc);
}

TEST(World, PetalsTurnAtOmegaOfTheTrueDelay) {
    // Shear one image height per frame: the frames lie side by side on the sensor.
    constexpr std::size_t kSize = 64, kFrames = 6;
    const double frameInterval = psToSeconds(5);
    WorldConfig config;
    config.ideal = true;
    config.geometry = {kSize, kSize, kFrames, frameInterval, static_cast<double>(kSize)};
    config.interferometer.delayZeroOffset = fsToSeconds(20);
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(fsToSeconds(50)));
    EXPECT_DOUBLE_EQ(world.commandedDelay(), fsToSeconds(50));
    EXPECT_NEAR(world.trueDelay(), fsToSeconds(30), 1e-24);
    const Shot shot = renderShot(world);

    const double centre = (kSize - 1) / 2.0;
    std::vector<double> angle;
    for (std::size_t k = 0; k < kFrames; ++k) {
        angle.push_back(petalPhase(shot.expectedElectrons, k * kSize, kSize, 2, centre, centre,
                                   shot.truth.arm1RadiusPx) /
                        2);
    }
    double turned = 0;
    for (std::size_t k = 1; k < kFrames; ++k) {
        turned += std::remainder(angle[k] - angle[k - 1], std::numbers::pi);
    }
    const double measured = turned / ((kFrames - 1) * frameInterval);
    auto truth = core::rotationTheory({1, -1, config.source.tau, config.source.tau0},
                                      fsToSeconds(30), frameInterval);
    ASSERT_TRUE(truth);
    EXPECT_NEAR(measured, truth->omega, 1e-4 * std::abs(truth->omega))
        << units::radPerSecondToDegPerPs(measured) << " °/ps measured";
    EXPECT_NEAR(shot.truth.omega, truth->omega, 1e-9 * std::abs(truth->omega));
    EXPECT_DOUBLE_EQ(shot.truth.trueDelay, world.trueDelay());
    EXPECT_GT(units::radPerSecondToDegPerPs(measured), 1.2) << "counter-clockwise, 1.24 °/ps";
}

// A quiet world whose frames lie side by side on the sensor (shear = one image height).
WorldConfig sideBySide(std::size_t size, std::size_t frames, double frameIntervalPs) {
    WorldConfig config = test::quietConfig(size, size, frames);
    config.geometry.frameInterval = psToSeconds(frameIntervalPs);
    config.geometry.shearPixelsPerFrame = static_cast<double>(size);
    return config;
}

double frameEnergy(const core::Image& e, std::size_t row0, std::size_t size) {
    double sum = 0;
    for (std::size_t i = row0; i < row0 + size; ++i) {
        for (std::size_t j = 0; j < size; ++j) sum += e.at(i, j);
    }
    return sum;
}

TEST(World, EnvelopePeaksAtTheJitteredPulseCentre) {
    constexpr std::size_t kSize = 24, kFrames = 16;
    WorldConfig config = sideBySide(kSize, kFrames, 2);
    config.source.triggerJitter = psToSeconds(3);
    const World world = makeWorld(config);
    for (std::uint64_t k = 0; k < 4; ++k) {
        const Shot shot = renderShot(world, k);
        // At δt = 0 a frame's energy is ∝ exp(−4 ln2 (t − t_p)² / τ²): fit the line
        // ln E + 4 ln2 t² / τ² = (8 ln2 t_p / τ²) t + const.
        const double tau = 40.0, a = 4 * std::numbers::ln2 / (tau * tau);
        double st = 0, sv = 0, stt = 0, stv = 0;
        for (std::size_t f = 0; f < kFrames; ++f) {
            const double t = (static_cast<double>(f) - (kFrames - 1) / 2.0) * 2;
            const double v =
                std::log(frameEnergy(shot.expectedElectrons, f * kSize, kSize)) + a * t * t;
            st += t;
            sv += v;
            stt += t * t;
            stv += t * v;
        }
        const double slope = (kFrames * stv - st * sv) / (kFrames * stt - st * st);
        const double peakPs = slope / (2 * a);
        EXPECT_NEAR(peakPs, units::secondsToPs(shot.truth.pulseCentre), 1e-3) << "shot " << k;
        EXPECT_GT(std::abs(shot.truth.pulseCentre), 0.0);
    }
}

TEST(World, PetalPhaseInTheImageIsTheTruthsPhaseAtThePulsePeak) {
    constexpr std::size_t kSize = 64, kFrames = 6;
    const double frameIntervalPs = 5;
    WorldConfig config = sideBySide(kSize, kFrames, frameIntervalPs);
    config.source.randomPetalPhase = true;
    config.source.triggerJitter = psToSeconds(3);
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(fsToSeconds(-30)));
    const double centre = (kSize - 1) / 2.0;
    for (std::uint64_t k = 0; k < 3; ++k) {
        const Shot shot = renderShot(world, k);
        const ShotTruth& truth = shot.truth;
        for (std::size_t f = 0; f < kFrames; ++f) {
            const double t =
                psToSeconds((static_cast<double>(f) - (kFrames - 1) / 2.0) * frameIntervalPs);
            const double predicted = truth.beat * (t - truth.pulseCentre) + truth.petalPhase;
            const double measured = petalPhase(shot.expectedElectrons, f * kSize, kSize, 2, centre,
                                               centre, truth.arm1RadiusPx);
            EXPECT_NEAR(std::remainder(measured - predicted, 2 * std::numbers::pi), 0.0, 1e-4)
                << "shot " << k << ", frame " << f;
        }
    }
}

TEST(World, EachShotDrawsItsJitterPhaseAndAxis) {
    WorldConfig config;
    config.geometry = {16, 16, 4, psToSeconds(2), 1};
    config.source.ellipticity = 0.05;
    World world = makeWorld(config);
    double minJitter = 1, maxJitter = -1, minPhase = 10, maxPhase = -10, minAxis = 10,
           maxAxis = -10;
    for (std::uint64_t k = 0; k < 200; ++k) {
        const Shot shot = renderShot(world, k);
        minJitter = std::min(minJitter, shot.truth.pulseCentre);
        maxJitter = std::max(maxJitter, shot.truth.pulseCentre);
        minPhase = std::min(minPhase, shot.truth.petalPhase);
        maxPhase = std::max(maxPhase, shot.truth.petalPhase);
        minAxis = std::min(minAxis, shot.truth.ellipticityAxis);
        maxAxis = std::max(maxAxis, shot.truth.ellipticityAxis);
    }
    EXPECT_GE(minJitter, -psToSeconds(3));
    EXPECT_LE(maxJitter, psToSeconds(3));
    EXPECT_LT(minJitter, -psToSeconds(2.5));
    EXPECT_GT(maxJitter, psToSeconds(2.5));
    EXPECT_GE(minPhase, 0);
    EXPECT_LT(maxPhase, 2 * std::numbers::pi);
    EXPECT_GT(maxPhase - minPhase, 5.5);
    EXPECT_GE(minAxis, 0);
    EXPECT_LT(maxAxis, std::numbers::pi);
    EXPECT_GT(maxAxis - minAxis, 2.5);
}

TEST(World, TruthDescribesTheDefaultSource) {
    WorldConfig config;
    World world = makeWorld(config);
    ASSERT_TRUE(world.setCommandedDelay(fsToSeconds(30)));
    auto mask = core::randomBinaryMask(256, 256, 1);
    ASSERT_TRUE(mask);
    ASSERT_TRUE(world.setMask(*mask));

    const auto start = std::chrono::steady_clock::now();
    ASSERT_TRUE(world.acquire());
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::printf("default 256x256x32 shot, 8 sub-steps: %.1f ms\n", ms);
    RecordProperty("render_ms", std::to_string(ms));

    const Shot& shot = *world.lastShot();
    EXPECT_EQ(shot.frame.height, 256u + 31u);
    EXPECT_EQ(shot.frame.width, 256u);
    EXPECT_NEAR(shot.truth.peakPhotoelectrons, 2000, 1e-2);
    EXPECT_DOUBLE_EQ(shot.truth.mcpMultiplier, 1.0);
    EXPECT_NEAR(shot.truth.frameInterval, psToSeconds(2), 1e-24);
    EXPECT_NEAR(shot.truth.arm1CentreColumn, 127.5 + 3.2, 1e-12);
    EXPECT_NEAR(shot.truth.arm1CentreRow, 127.5 - 1.7, 1e-12);
    EXPECT_NEAR(shot.truth.arm2CentreColumn - shot.truth.arm1CentreColumn, 0.3, 1e-12);
    EXPECT_NEAR(shot.truth.arm2RadiusPx / shot.truth.arm1RadiusPx, 1.08, 1e-12);
    EXPECT_DOUBLE_EQ(shot.truth.arm1RadiusPx, core::defaultBeamRadius(256, 1, -1));
    EXPECT_DOUBLE_EQ(shot.truth.arm2AmplitudeRatio, 0.85);
    EXPECT_NEAR(units::radPerSecondToDegPerPs(shot.truth.omega), 1.24, 0.005);
    // The brightest pixel sits near 2000 e⁻ · 0.5 ADU/e⁻ above the 100 ADU offset.
    const auto brightest = *std::max_element(shot.frame.pixels.begin(), shot.frame.pixels.end());
    EXPECT_GT(brightest, 1000);
    EXPECT_LT(brightest, 1300);
}

TEST(World, UnequalArmsAndOffsetCentreChangeTheImage) {
    // The default source differs from the ideal one by more than noise.
    WorldConfig config;
    config.geometry = {64, 64, 8, psToSeconds(2), 1};
    config.source.randomPetalPhase = false;
    config.source.triggerJitter = 0;
    World real = makeWorld(config);
    config.source.arm2AmplitudeRatio = 1;
    config.source.arm2RadiusRatio = 1;
    config.source.arm2Offset = {};
    config.source.beamCentreOffset = {};
    World round = makeWorld(config);
    const Shot a = renderShot(real), b = renderShot(round);
    double difference = 0;
    for (std::size_t k = 0; k < a.expectedElectrons.size(); ++k) {
        difference =
            std::max(difference, static_cast<double>(std::abs(a.expectedElectrons.data()[k] -
                                                              b.expectedElectrons.data()[k])));
    }
    EXPECT_GT(difference, 100.0);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
