// The tube's sweep errors and the etalon's pulse train, held against PHYSICS.md's formulas
// ("Beyond the default world"): r(t) = v(1 + e)t + η(R/2)(2t/T)² rows from the window centre's
// row, which lies focus_row_offset_px below nominal; e jitters from shot to shot.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <cup/sim/lab.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::quietConfig;
using test::renderShot;

constexpr std::size_t kRow = 12, kColumn = 20;
constexpr std::size_t kFrames = 16;
constexpr double kSpacing = 6e-12;  // s: three frames of 2 ps

WorldConfig distortedConfig(double e, double eta, double d) {
    WorldConfig c = quietConfig(64, 40, kFrames);
    c.sweep.speedError = e;
    c.sweep.nonlinearity = eta;
    c.sweep.focusRowOffsetPx = d;
    c.source.triggerJitter = 3e-12;  // the train's common offset
    return c;
}

Shot shotOf(const WorldConfig& config, const Illumination& light, StreakMode mode,
            std::uint64_t index = 0) {
    World world = makeWorld(config);
    EXPECT_TRUE(world.setIllumination(light));
    StreakSettings streak = world.streak();
    streak.mode = mode;
    EXPECT_TRUE(world.setStreak(streak));
    return renderShot(world, index);
}

// The formula itself, written out from PHYSICS.md: the sensor row light at `t` lands on for a
// scene row `row`.
double expectedRow(const WorldConfig& c, double e, double t, double row) {
    const double dt = c.geometry.frameInterval;
    const double s = c.geometry.shearPixelsPerFrame;
    const double frames = static_cast<double>(c.geometry.frames);
    const double window = frames * dt;
    const double v = s / dt;
    const double span = v * (1 + e) * window;
    const double centreRow = row + s * (frames - 1) / 2 + c.sweep.focusRowOffsetPx;
    const double edge = 2 * t / window;
    return centreRow + v * (1 + e) * t + c.sweep.nonlinearity * span / 2 * edge * edge;
}

// The column's profile around the spot.
std::vector<double> columnProfile(const core::Image& image) {
    std::vector<double> p(image.height());
    for (std::size_t i = 0; i < image.height(); ++i) p[i] = image.at(i, kColumn);
    return p;
}

double centroid(const std::vector<double>& p, std::size_t from, std::size_t to) {
    double m0 = 0, m1 = 0;
    for (std::size_t i = from; i < to && i < p.size(); ++i) {
        m0 += p[i];
        m1 += p[i] * static_cast<double>(i);
    }
    return m1 / m0;
}

void expectPulsesOnTheFormula(double e, double eta, double d) {
    const WorldConfig config = distortedConfig(e, eta, d);
    const Shot shot = shotOf(config, Illumination::pulseTrain(kSpacing, 1000, kColumn, kRow),
                             StreakMode::kOperate, 3);
    const std::vector<double> p = columnProfile(shot.expectedElectrons);
    const double half = kFrames / 2.0 * config.geometry.frameInterval;
    int seen = 0;
    for (int k = -10; k <= 10; ++k) {
        const double t = shot.truth.pulseCentre + k * kSpacing;
        if (t < -half || t >= half) continue;
        const double row = expectedRow(config, e, t, kRow);
        // The pulse's two rows (linear interpolation), ±1 row: its neighbours are 3 rows off.
        const auto from = static_cast<std::size_t>(std::floor(row)) - 1;
        EXPECT_NEAR(centroid(p, from, from + 4), row, 1e-4) << "pulse at " << t * 1e12 << " ps";
        double mass = 0;
        for (std::size_t i = from; i < from + 4; ++i) mass += p[i];
        EXPECT_NEAR(mass, 1000, 1e-2) << "each pulse carries its photoelectrons";
        ++seen;
    }
    double all = 0;
    for (double v : p) all += v;
    EXPECT_NEAR(all, 1000.0 * seen, 0.05) << "no pulse outside the window is recorded";
    EXPECT_GE(seen, 4);
}

TEST(WorldSweepErrors, PulseTrainLandsOnTheNominalSweep) { expectPulsesOnTheFormula(0, 0, 0); }

TEST(WorldSweepErrors, PulseTrainFollowsSpeedErrorNonlinearityAndFocusOffset) {
    expectPulsesOnTheFormula(0.03, 0.02, 2);
    expectPulsesOnTheFormula(-0.05, -0.04, -1.5);
}

// A lamp constant in time fills the window evenly in time: the streak's first two moments are
// the mean and variance of r(t) over t uniform in [−T/2, T/2] (plus the interpolation hat's
// 1/6 row²), whatever e, η and d are.
TEST(WorldSweepErrors, LampStreakHasTheMomentsOfTheDistortedSweep) {
    const double e = 0.04, eta = 0.03, d = 1.25;
    WorldConfig config = distortedConfig(e, eta, d);
    config.sweep.substepsPerFrame = 64;
    const Shot shot = shotOf(config, Illumination::point(kColumn, kRow), StreakMode::kOperate);
    const std::vector<double> p = columnProfile(shot.expectedElectrons);
    double m0 = 0, m1 = 0, m2 = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        m0 += p[i];
        m1 += p[i] * static_cast<double>(i);
    }
    const double mean = m1 / m0;
    for (std::size_t i = 0; i < p.size(); ++i) m2 += p[i] * std::pow(static_cast<double>(i) - mean, 2);
    const double window = kFrames * config.geometry.frameInterval;
    const double a = (1 + e) / config.geometry.frameInterval;  // rows per second (s = 1)
    const double b = eta * a * window / 2 * 4 / (window * window);  // rows per second²
    const double centre = kRow + (kFrames - 1) / 2.0 + d;
    EXPECT_NEAR(mean, centre + b * window * window / 12, 1e-3);
    const double variance = a * a * window * window / 12 + b * b * std::pow(window, 4) / 180;
    EXPECT_NEAR(m2 / m0, variance + 1.0 / 6, 2e-3 * variance);
}

TEST(WorldSweepErrors, FocusModeIgnoresTheSweep) {
    const WorldConfig config = distortedConfig(0.05, 0.05, 3);
    for (const Illumination& light : {Illumination::point(kColumn, kRow, 700),
                                      Illumination::pulseTrain(kSpacing, 500, kColumn, kRow)}) {
        const Shot shot = shotOf(config, light, StreakMode::kFocus);
        const std::vector<double> p = columnProfile(shot.expectedElectrons);
        EXPECT_NEAR(centroid(p, 0, p.size()), static_cast<double>(kRow), 1e-6);
        double all = 0;
        for (double v : p) all += v;
        EXPECT_NEAR(all, light.spotPhotoelectrons, 1e-3) << "the spot's count as asked";
    }
}

TEST(WorldSweepErrors, SpeedErrorJittersShotToShotWithTheConfiguredRms) {
    WorldConfig config = distortedConfig(0.01, 0, 0);
    config.sweep.jitterRel = 0.002;
    World world = makeWorld(config);
    double sum = 0, sum2 = 0;
    constexpr int kShots = 400;
    for (int k = 0; k < kShots; ++k) {
        const double err = renderShot(world, static_cast<std::uint64_t>(k)).truth.sweepSpeedError;
        sum += err;
        sum2 += err * err;
    }
    const double mean = sum / kShots;
    const double rms = std::sqrt(sum2 / kShots - mean * mean);
    EXPECT_NEAR(mean, 0.01, 4 * 0.002 / std::sqrt(kShots));
    EXPECT_NEAR(rms, 0.002, 0.002 * 5 / std::sqrt(2.0 * kShots));
    // The draw comes from its own stream: the jitter, phase and axis draws keep their values.
    WorldConfig still = config;
    still.sweep.jitterRel = 0;
    World steady = makeWorld(still);
    EXPECT_EQ(renderShot(steady, 7).truth.sweepSpeedError, 0.01);
    EXPECT_EQ(renderShot(steady, 7).truth.pulseCentre, renderShot(world, 7).truth.pulseCentre);
}

TEST(WorldSweepErrors, NominalSweepIsBitIdenticalWithTheKeysAtZero) {
    WorldConfig config = quietConfig(64, 40, kFrames);
    config.source.triggerJitter = 3e-12;
    const Shot plain = shotOf(config, Illumination::lightSpring(), StreakMode::kOperate, 2);
    config.sweep.jitterRel = 0;  // explicit zeros take the same path
    config.sweep.speedError = 0.0;
    const Shot again = shotOf(config, Illumination::lightSpring(), StreakMode::kOperate, 2);
    ASSERT_EQ(plain.expectedElectrons.size(), again.expectedElectrons.size());
    for (std::size_t k = 0; k < plain.expectedElectrons.size(); ++k) {
        ASSERT_EQ(plain.expectedElectrons.data()[k], again.expectedElectrons.data()[k]);
    }
}

TEST(WorldSweepErrors, RejectsOutOfRangeKeysNamingThem) {
    auto field = [](const WorldConfig& c) {
        auto w = World::create(c);
        if (w) return std::string("accepted");
        auto it = w.error().data.find("field");
        return it == w.error().data.end() ? std::string() : cup::toString(it->second);
    };
    WorldConfig c;
    c.sweep.speedError = 0.5;
    EXPECT_EQ(field(c), "sweep_speed_error");
    c = {};
    c.sweep.nonlinearity = -0.3;
    EXPECT_EQ(field(c), "sweep_nonlinearity");
    c = {};
    c.sweep.jitterRel = -0.01;
    EXPECT_EQ(field(c), "sweep_jitter_rel");
    c = {};
    c.sweep.focusRowOffsetPx = std::nan("");
    EXPECT_EQ(field(c), "focus_row_offset_px");
    World world = makeWorld(WorldConfig{});
    EXPECT_FALSE(world.setIllumination(Illumination::pulseTrain(0)));
}

TEST(WorldSweepErrors, ConfigKeysRoundTripThroughJson) {
    nlohmann::json j{{"sweep_speed_error", 0.03},
                     {"sweep_nonlinearity", 0.02},
                     {"sweep_jitter_rel", 0.001},
                     {"focus_row_offset_px", 2}};
    auto parsed = parseWorldConfig(j, "world");
    ASSERT_TRUE(parsed) << parsed.error().describe();
    EXPECT_EQ(parsed->sweep.speedError, 0.03);
    EXPECT_EQ(parsed->sweep.nonlinearity, 0.02);
    EXPECT_EQ(parsed->sweep.jitterRel, 0.001);
    EXPECT_EQ(parsed->sweep.focusRowOffsetPx, 2);
    const nlohmann::json back = worldConfigToJson(*parsed);
    EXPECT_EQ(back.at("sweep_nonlinearity"), 0.02);
    auto bad = parseWorldConfig({{"sweep_speed_error", 0.9}}, "world");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("sweep_speed_error"), std::string::npos)
        << bad.error().message;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
