// The DMD imaged through a rotation and magnification (dmd_rotation_deg, dmd_magnification):
// single mirrors and bars land where the map c + t + m R(θ)(q − c) puts them, checked against
// point sampling of the forward-mapped mirrors and against the bar's analytic edge line.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include <cup/core/calibration.h>
#include <cup/core/mask.h>
#include <cup/core/units.h>
#include <cup/sim/lab.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::quietConfig;

struct Map {
    double theta = 0, m = 1, tx = 0, ty = 0, cx = 0, cy = 0;
    // Mirror-plane (column, row) → scene, counter-clockwise as displayed: +x turns to −row.
    void forward(double qx, double qy, double& px, double& py) const {
        const double dx = qx - cx, dy = qy - cy;
        px = cx + tx + m * (std::cos(theta) * dx + std::sin(theta) * dy);
        py = cy + ty + m * (-std::sin(theta) * dx + std::cos(theta) * dy);
    }
};

// Whether scene point (x, y) lies in the image of mirror (k, l): inside the four forward-mapped
// edges (convex, any orientation).
bool insideMirrorImage(const Map& map, double k, double l, double x, double y) {
    double cornersX[4], cornersY[4];
    const double qx[4] = {l - 0.5, l + 0.5, l + 0.5, l - 0.5};
    const double qy[4] = {k - 0.5, k - 0.5, k + 0.5, k + 0.5};
    for (int n = 0; n < 4; ++n) map.forward(qx[n], qy[n], cornersX[n], cornersY[n]);
    int sign = 0;
    for (int n = 0; n < 4; ++n) {
        const int a = n, b = (n + 1) % 4;
        const double cross = (cornersX[b] - cornersX[a]) * (y - cornersY[a]) -
                             (cornersY[b] - cornersY[a]) * (x - cornersX[a]);
        const int s = cross > 0 ? 1 : -1;
        if (sign == 0) sign = s;
        if (s != sign) return false;
    }
    return true;
}

World worldWith(std::size_t h, std::size_t w, double rotationDeg, double magnification,
                PixelOffset shift, double blur) {
    WorldConfig config = quietConfig(h, w, 4);
    config.optics.dmdRotation = units::degToRad(rotationDeg);
    config.optics.dmdMagnification = magnification;
    config.optics.maskRegistration = shift;
    config.optics.maskBlurSigmaPx = blur;
    return makeWorld(config);
}

Map mapOf(const World& world) {
    const WorldConfig& c = world.config();
    return {c.optics.dmdRotation,
            c.optics.dmdMagnification,
            c.optics.maskRegistration.x,
            c.optics.maskRegistration.y,
            0.5 * static_cast<double>(c.geometry.width - 1),
            0.5 * static_cast<double>(c.geometry.height - 1)};
}

TEST(WorldDmdAffine, OneMirrorCoversWhatItsRotatedScaledImageCovers) {
    World world = worldWith(40, 48, 10.0, 1.3, {0.3, -0.2}, 0.0);
    core::Image pattern(40, 48);
    const std::size_t k = 12, l = 36;  // far from the centre, so the turn moves it by pixels
    pattern.at(k, l) = 1.0f;
    ASSERT_TRUE(world.setMask(pattern));
    const core::Image& imaged = world.imagedMask();
    const Map map = mapOf(world);
    // Without blur the light is the mirror's area, m², wherever it lands on the grid.
    EXPECT_NEAR(test::total(imaged), 1.3 * 1.3, 1e-5);
    // Each pixel: the fraction of its area inside the mapped square, by 64 × 64 point samples.
    constexpr int kSamples = 64;
    double worst = 0;
    for (std::size_t i = 0; i < imaged.height(); ++i) {
        for (std::size_t j = 0; j < imaged.width(); ++j) {
            int inside = 0;
            for (int a = 0; a < kSamples; ++a) {
                for (int b = 0; b < kSamples; ++b) {
                    const double x = static_cast<double>(j) - 0.5 + (b + 0.5) / kSamples;
                    const double y = static_cast<double>(i) - 0.5 + (a + 0.5) / kSamples;
                    inside +=
                        insideMirrorImage(map, static_cast<double>(k), static_cast<double>(l), x, y)
                            ? 1
                            : 0;
                }
            }
            const double expected = static_cast<double>(inside) / (kSamples * kSamples);
            worst = std::max(worst, std::abs(imaged.at(i, j) - expected));
        }
    }
    EXPECT_LT(worst, 2.0 / kSamples);  // a sampled edge is off by at most a sample row

    // With blur the centroid is the mapped mirror centre (the blur is symmetric).
    World blurred = worldWith(40, 48, 10.0, 1.3, {0.3, -0.2}, 0.6);
    ASSERT_TRUE(blurred.setMask(pattern));
    double sum = 0, sx = 0, sy = 0;
    for (std::size_t i = 0; i < 40; ++i) {
        for (std::size_t j = 0; j < 48; ++j) {
            const double v = blurred.imagedMask().at(i, j);
            sum += v;
            sx += v * static_cast<double>(j);
            sy += v * static_cast<double>(i);
        }
    }
    double px = 0, py = 0;
    map.forward(static_cast<double>(l), static_cast<double>(k), px, py);
    EXPECT_NEAR(sum, 1.3 * 1.3, 1e-3);
    EXPECT_NEAR(sx / sum, px, 0.01);
    EXPECT_NEAR(sy / sum, py, 0.01);
}

// A column of on-mirrors at offset a from the centre column images to a band whose centre in
// row r lies at x = cx + tx + m a / cos θ + tan θ (r − cy − ty): a counter-clockwise turn leans
// the top to the left.
TEST(WorldDmdAffine, AVerticalBarLeansByTheRotationAndWidensByTheMagnification) {
    const std::size_t h = 96, w = 96;
    const double thetaDeg = 4.0, m = 1.05;
    World world = worldWith(h, w, thetaDeg, m, {0.25, -0.4}, 0.5);
    core::Image bar(h, w);
    const std::size_t column = 60;
    for (std::size_t i = 0; i < h; ++i) bar.at(i, column) = 1.0f;
    ASSERT_TRUE(world.setMask(bar));
    const Map map = mapOf(world);
    const double theta = units::degToRad(thetaDeg);
    const double a = static_cast<double>(column) - map.cx;
    for (std::size_t i = 16; i < h - 16; ++i) {
        double sum = 0, sx = 0;
        for (std::size_t j = 0; j < w; ++j) {
            const double v = world.imagedMask().at(i, j);
            sum += v;
            sx += v * static_cast<double>(j);
        }
        const double expected = map.cx + map.tx + m * a / std::cos(theta) +
                                std::tan(theta) * (static_cast<double>(i) - map.cy - map.ty);
        ASSERT_NEAR(sx / sum, expected, 0.01) << "row " << i;
        // Each row crosses a band m / cos θ wide.
        ASSERT_NEAR(sum, m / std::cos(theta), 2e-3) << "row " << i;
    }
}

TEST(WorldDmdAffine, WithoutTurnOrMagnificationTheAffineOpticsAgreeWithTheSeparableOnes) {
    // A turn too small to move a mirror by 1e-6 px takes the affine path; the default takes the
    // separable, exact one. They must agree on a random mask with blur and shift.
    auto mask = core::randomBinaryMask(48, 40, 11);
    ASSERT_TRUE(mask);
    World separable = worldWith(48, 40, 0.0, 1.0, {0.2, -0.15}, 0.3);
    World affine = worldWith(48, 40, 1e-9, 1.0, {0.2, -0.15}, 0.3);
    ASSERT_TRUE(separable.setMask(*mask));
    ASSERT_TRUE(affine.setMask(*mask));
    double worst = 0;
    for (std::size_t k = 0; k < mask->size(); ++k) {
        worst = std::max(worst, std::abs(static_cast<double>(separable.imagedMask().data()[k]) -
                                         affine.imagedMask().data()[k]));
    }
    EXPECT_LT(worst, 2e-3);
}

TEST(WorldDmdAffine, ConfigKeysRoundTripAndAreValidated) {
    auto parsed = parseWorldConfig(
        nlohmann::json{{"dmd_rotation_deg", 0.5}, {"dmd_magnification", 1.01}}, "sim.world");
    ASSERT_TRUE(parsed) << parsed.error().describe();
    EXPECT_NEAR(parsed->optics.dmdRotation, units::degToRad(0.5), 1e-15);
    EXPECT_DOUBLE_EQ(parsed->optics.dmdMagnification, 1.01);
    const auto written = worldConfigToJson(*parsed);
    EXPECT_DOUBLE_EQ(written["dmd_rotation_deg"].get<double>(), 0.5);
    EXPECT_DOUBLE_EQ(written["dmd_magnification"].get<double>(), 1.01);
    // Off by default and under `ideal`.
    WorldConfig c;
    EXPECT_EQ(c.optics.dmdRotation, 0.0);
    EXPECT_EQ(c.optics.dmdMagnification, 1.0);
    c.optics.dmdRotation = 0.1;
    c.optics.dmdMagnification = 1.1;
    c.ideal = true;
    EXPECT_EQ(effectiveConfig(c).optics.dmdRotation, 0.0);
    EXPECT_EQ(effectiveConfig(c).optics.dmdMagnification, 1.0);

    for (const auto& [key, value] : {std::pair<std::string, double>{"dmd_rotation_deg", 60.0},
                                     {"dmd_magnification", 0.0},
                                     {"dmd_magnification", 3.0}}) {
        auto bad = parseWorldConfig(nlohmann::json{{key, value}}, "sim.world");
        ASSERT_FALSE(bad) << key;
        EXPECT_EQ(bad.error().code, ErrorCode::kInvalidParams);
        EXPECT_NE(bad.error().message.find(key), std::string::npos) << bad.error().message;
    }
}

// ------------------------------------------------------------------ calibrateMask on the world

// The mean of `frames` Focus-mode frames, dark-subtracted with the world's own offset and
// pattern (the dark calibration is not what this test is about).
core::Image focusAverage(const World& world, std::size_t frames, std::uint64_t firstShot) {
    core::Image mean(world.sensorHeight(), world.sensorWidth());
    for (std::size_t k = 0; k < frames; ++k) {
        const Shot shot = test::renderShot(world, firstShot + k);
        for (std::size_t i = 0; i < mean.height(); ++i) {
            for (std::size_t j = 0; j < mean.width(); ++j) {
                const double adu = shot.frame.at(i, j) - world.config().sensor.darkOffsetAdu -
                                   world.fixedPattern().at(i, j);
                mean.at(i, j) += static_cast<float>(adu / static_cast<double>(frames));
            }
        }
    }
    return mean;
}

double pearson(const core::Image& a, const core::Image& b) {
    double ma = 0, mb = 0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        ma += a.data()[p];
        mb += b.data()[p];
    }
    ma /= static_cast<double>(a.size());
    mb /= static_cast<double>(b.size());
    double ab = 0, aa = 0, bb = 0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        const double x = a.data()[p] - ma, y = b.data()[p] - mb;
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    return ab / std::sqrt(aa * bb);
}

TEST(WorldDmdAffine, SlowMaskCalibrationFindsTheWorldsTurnAndScale) {
    // The default world at the lamps of config/sim.json (Focus holds the MCP at ×0.01), 16
    // frames per average as the daemon's start-up calibration takes them.
    WorldConfig config;
    config.sensor.uniformPhotoelectrons = 2e6;
    config.sensor.pointPhotoelectrons = 1e7;
    config.optics.dmdRotation = units::degToRad(0.5);
    config.optics.dmdMagnification = 1.01;
    World world = makeWorld(config);
    StreakSettings streak = world.streak();
    streak.mode = StreakMode::kFocus;
    streak.mcpGain = 0;
    ASSERT_TRUE(world.setStreak(streak));

    ASSERT_TRUE(world.setIllumination(Illumination::point()));
    auto psf = core::estimatePsf(focusAverage(world, 16, 0));
    ASSERT_TRUE(psf) << psf.error().describe();
    ASSERT_TRUE(world.setIllumination(Illumination::uniform()));
    const core::Image flat = focusAverage(world, 16, 100);
    auto mask = core::randomBinaryMask(config.geometry.height, config.geometry.width, 5);
    ASSERT_TRUE(mask);
    ASSERT_TRUE(world.setMask(*mask));
    const core::Image focus = focusAverage(world, 16, 200);

    auto deconvolved = core::calibrateMask(focus, &flat, *psf, *mask);
    ASSERT_TRUE(deconvolved) << deconvolved.error().describe();
    core::MaskCalibrationOptions options;
    options.source = core::MaskSource::kRegisteredNominal;
    auto registered = core::calibrateMask(focus, &flat, *psf, *mask, options);
    ASSERT_TRUE(registered) << registered.error().describe();
    const core::MaskCalibration& c = *deconvolved;
    const double a = pearson(c.mask, world.imagedMask());
    const double b = pearson(registered->mask, world.imagedMask());
    std::printf(
        "rotation %.4f ± %.4f°, scale (%.5f, %.5f) ± (%.5f, %.5f), shift (%.4f, %.4f) px, "
        "DMD blur %.3f px; against the world's imaged mask: deconvolved %.5f, "
        "registered nominal %.5f, nominal %.5f\n",
        c.rotationDeg, c.rotationStderrDeg, c.scaleRows, c.scaleColumns, c.scaleStderrRows,
        c.scaleStderrColumns, c.shiftRowsPx, c.shiftColumnsPx, c.dmdBlurPx, a, b,
        pearson(*mask, world.imagedMask()));
    ASSERT_TRUE(c.affineRegistered);
    EXPECT_NEAR(c.rotationDeg, 0.5, 0.01);
    EXPECT_NEAR(c.scaleRows, 1.01, 2e-4);
    EXPECT_NEAR(c.scaleColumns, 1.01, 2e-4);
    EXPECT_NEAR(c.shiftRowsPx, -0.15, 0.02);  // mask_registration_px is [x, y]
    EXPECT_NEAR(c.shiftColumnsPx, 0.2, 0.02);
    EXPECT_NEAR(c.dmdBlurPx, 0.3, 0.1);
    EXPECT_GT(a, 0.99);
    EXPECT_GT(b, 0.99);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
