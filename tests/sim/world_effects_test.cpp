// What real instruments add beyond core's model (PHYSICS.md, "Beyond the default world"), each
// held against an analytic expectation: per-arm ellipticity (second moments), wavefront
// curvature (spiral petals), the sech² envelope, stray light (a plane), the MCP's gain map
// (unit rms, correlation length W/8), and the config keys that switch them on.

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/units.h>
#include <cup/sim/lab.h>
#include <cup/sim/world.h>

#include "world_test_support.h"

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using test::makeWorld;
using test::quietConfig;
using test::renderShot;

core::Image sceneFrame(const World& world, std::size_t frame) {
    auto cube = world.sceneFrames(0);
    EXPECT_TRUE(cube) << cube.error().describe();
    core::Image image(cube->height(), cube->width());
    std::copy(cube->frame(frame), cube->frame(frame) + image.size(), image.data());
    return image;
}

struct Ellipse {
    double varianceRatio = 1;  // major / minor
    double axis = 0;           // of the major axis, rad, y up, in [0, π)
};

// The intensity's second-moment tensor about (column, row), y up.
Ellipse momentsOf(const core::Image& image, double column, double row) {
    double sxx = 0, syy = 0, sxy = 0;
    for (std::size_t i = 0; i < image.height(); ++i) {
        for (std::size_t j = 0; j < image.width(); ++j) {
            const double x = static_cast<double>(j) - column;
            const double y = -(static_cast<double>(i) - row);
            const double v = image.at(i, j);
            sxx += v * x * x;
            syy += v * y * y;
            sxy += v * x * y;
        }
    }
    const double mean = (sxx + syy) / 2, half = std::hypot((sxx - syy) / 2, sxy);
    double axis = 0.5 * std::atan2(2 * sxy, sxx - syy);
    if (axis < 0) axis += std::numbers::pi;
    return {(mean + half) / (mean - half), axis};
}

double axisDifference(double a, double b) {
    return std::abs(std::remainder(a - b, std::numbers::pi));
}

TEST(WorldEffects, EachArmHasItsOwnEllipticityAndAxis) {
    // The round beam stretched by (1 + ε) along its axis and shrunk by 1/(1 + ε) across it has
    // second moments in the ratio (1 + ε)⁴, its major axis along the axis.
    WorldConfig config = quietConfig(128, 128, 4);
    config.source.armEllipticity = {0.1, 0.2};
    config.source.randomEllipticityAxis = true;
    // One arm at a time: the other's field 10⁴ times weaker (its share of the moments ~1e-4).
    for (int arm = 0; arm < 2; ++arm) {
        config.source.arm2AmplitudeRatio = arm == 0 ? 1e-4 : 1e4;
        World world = makeWorld(config);
        const Shot shot = renderShot(world);
        const ShotTruth& t = shot.truth;
        const core::Image frame = sceneFrame(world, 1);
        const Ellipse e = arm == 0 ? momentsOf(frame, t.arm1CentreColumn, t.arm1CentreRow)
                                   : momentsOf(frame, t.arm2CentreColumn, t.arm2CentreRow);
        const double epsilon = config.source.armEllipticity[static_cast<std::size_t>(arm)];
        EXPECT_NEAR(e.varianceRatio, std::pow(1 + epsilon, 4), 2e-3 * std::pow(1 + epsilon, 4))
            << "arm " << arm + 1;
        EXPECT_LT(axisDifference(e.axis, arm == 0 ? t.ellipticityAxis : t.arm2EllipticityAxis),
                  2e-3)
            << "arm " << arm + 1;
        EXPECT_DOUBLE_EQ(arm == 0 ? t.ellipticity : t.arm2Ellipticity, epsilon);
        // Each arm's axis is its own draw, not the common one.
        EXPECT_GT(axisDifference(t.ellipticityAxis, t.arm2EllipticityAxis), 0.05);
    }
}

// The angle n·θ_max of an n-fold petal pattern cos(n(θ − θ_max)) on the ring r ± 0.75 px, y up.
double ringPhase(const core::Image& image, double column, double row, double radius, int n) {
    std::complex<double> sum;
    for (std::size_t i = 0; i < image.height(); ++i) {
        for (std::size_t j = 0; j < image.width(); ++j) {
            const double x = static_cast<double>(j) - column;
            const double y = -(static_cast<double>(i) - row);
            if (std::abs(std::hypot(x, y) - radius) > 0.75) continue;
            sum += static_cast<double>(image.at(i, j)) * std::polar(1.0, -n * std::atan2(y, x));
        }
    }
    return -std::arg(sum);
}

TEST(WorldEffects, WavefrontCurvatureWindsThePetalsIntoSpirals) {
    // Arm 2's extra phase κ(r/w)² turns the beat's phase by κ(r/w)² at radius r: between
    // r = w/2 and r = 3w/2 the petals turn by 2κ / |l1 − l2| counter-clockwise.
    for (double kappa : {0.0, 0.8, -0.5}) {
        WorldConfig config = quietConfig(256, 256, 4);
        // Three petals: the pattern's conjugate harmonic (6θ) cancels on a square grid's rings,
        // where that of two petals (4θ) would not.
        config.source.l1 = 2;
        config.source.l2 = -1;
        config.source.wavefrontCurvature = kappa;
        World world = makeWorld(config);
        const Shot shot = renderShot(world);
        const ShotTruth& t = shot.truth;
        const core::Image frame = sceneFrame(world, 1);
        const double w = t.arm2RadiusPx;
        ASSERT_LT(1.5 * w + 2, 128) << "the outer ring must lie on the frame";
        const double inner = ringPhase(frame, t.arm1CentreColumn, t.arm1CentreRow, w / 2, 3);
        const double outer = ringPhase(frame, t.arm1CentreColumn, t.arm1CentreRow, 1.5 * w, 3);
        EXPECT_NEAR(std::remainder(outer - inner, 2 * std::numbers::pi), 2 * kappa, 0.01)
            << "κ = " << kappa;
    }
}

TEST(WorldEffects, Sech2EnvelopeKeepsTheFwhmWithItsOwnShape) {
    // Frame k's energy follows the envelope's intensity at its mid time: sech²(t/T0),
    // T0 = τ / (2 ln(1 + √2)), against the Gaussian's exp(−4 ln2 t²/τ²) with the same FWHM.
    constexpr std::size_t kFrames = 16;
    const double tau = units::psToSeconds(10);
    for (PulseEnvelope envelope : {PulseEnvelope::kGaussian, PulseEnvelope::kSech2}) {
        WorldConfig config = quietConfig(64, 64, kFrames);
        config.source.tau = tau;
        config.source.envelope = envelope;
        World world = makeWorld(config);
        auto cube = world.sceneFrames(0);
        ASSERT_TRUE(cube);
        std::vector<double> energy(kFrames, 0.0);
        for (std::size_t k = 0; k < kFrames; ++k) {
            for (std::size_t p = 0; p < 64 * 64; ++p) energy[k] += cube->frame(k)[p];
        }
        const double interval = world.frameInterval();
        const auto intensity = [&](double t) {
            if (envelope == PulseEnvelope::kGaussian) {
                return std::exp(-4 * std::numbers::ln2 * t * t / (tau * tau));
            }
            const double t0 = tau / (2 * std::log(1 + std::numbers::sqrt2));
            return 1 / std::pow(std::cosh(t / t0), 2);
        };
        const std::size_t mid = kFrames / 2;
        const double tMid = (static_cast<double>(mid) - (kFrames - 1) / 2.0) * interval;
        for (std::size_t k = 0; k < kFrames; ++k) {
            const double t = (static_cast<double>(k) - (kFrames - 1) / 2.0) * interval;
            EXPECT_NEAR(energy[k] / energy[mid], intensity(t) / intensity(tMid),
                        1e-4 + 1e-3 * intensity(t) / intensity(tMid))
                << envelopeName(envelope) << " frame " << k;
        }
        if (envelope == PulseEnvelope::kSech2) {
            // At 15 ps the sech² tail holds ten times the Gaussian's light.
            EXPECT_GT(energy[kFrames - 1] / energy[mid], 0.01);
        }
    }
}

// Least-squares plane a + bx·x + by·y over an image (x columns, y up).
std::array<double, 3> planeOf(const core::Image& d) {
    double s[3][3] = {}, r[3] = {};
    for (std::size_t i = 0; i < d.height(); ++i) {
        for (std::size_t j = 0; j < d.width(); ++j) {
            const double f[3] = {1, static_cast<double>(j), -static_cast<double>(i)};
            for (int a = 0; a < 3; ++a) {
                r[a] += f[a] * d.at(i, j);
                for (int b = 0; b < 3; ++b) s[a][b] += f[a] * f[b];
            }
        }
    }
    // Cramer's rule on the 3 × 3 normal equations.
    const auto det = [](double m[3][3]) {
        return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
               m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
               m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    std::array<double, 3> out{};
    const double d0 = det(s);
    for (int c = 0; c < 3; ++c) {
        double m[3][3];
        for (int a = 0; a < 3; ++a) {
            for (int b = 0; b < 3; ++b) m[a][b] = b == c ? r[a] : s[a][b];
        }
        out[static_cast<std::size_t>(c)] = det(m) / d0;
    }
    return out;
}

TEST(WorldEffects, StrayLightIsAPlaneOfTheGradientTimesThePeak) {
    WorldConfig clean = quietConfig(96, 96, 8);
    clean.sensor.peakPhotoelectrons = 1000;
    WorldConfig stray = clean;
    stray.optics.backgroundGradient = 0.04;
    const World a = makeWorld(clean), b = makeWorld(stray);
    std::vector<double> directions;
    for (std::uint64_t shot = 0; shot < 2; ++shot) {
        const Shot sa = renderShot(a, shot), sb = renderShot(b, shot);
        core::Image d(sa.expectedElectrons.height(), sa.expectedElectrons.width());
        double low = 1e300, high = -1e300;
        for (std::size_t k = 0; k < d.size(); ++k) {
            d.data()[k] = sb.expectedElectrons.data()[k] - sa.expectedElectrons.data()[k];
            low = std::min(low, static_cast<double>(d.data()[k]));
            high = std::max(high, static_cast<double>(d.data()[k]));
        }
        // From 0 at one corner to g × peak at the opposite one.
        EXPECT_NEAR(low, 0, 1e-3);
        EXPECT_NEAR(high, 0.04 * 1000, 1e-3);
        const auto [offset, bx, by] = planeOf(d);
        EXPECT_NEAR(std::remainder(std::atan2(by, bx) - sb.truth.gradientDirection,
                                   2 * std::numbers::pi),
                    0, 1e-4);
        directions.push_back(sb.truth.gradientDirection);
        // Only the laser's light scatters: a lamp shot has none of it.
        World lamp = makeWorld(stray);
        ASSERT_TRUE(lamp.setIllumination(Illumination::uniform()));
        World cleanLamp = makeWorld(clean);
        ASSERT_TRUE(cleanLamp.setIllumination(Illumination::uniform()));
        const Shot la = renderShot(cleanLamp, shot), lb = renderShot(lamp, shot);
        for (std::size_t k = 0; k < la.expectedElectrons.size(); ++k) {
            ASSERT_EQ(la.expectedElectrons.data()[k], lb.expectedElectrons.data()[k]);
        }
    }
    EXPECT_GT(std::abs(std::remainder(directions[0] - directions[1], 2 * std::numbers::pi)),
              0.05);  // a direction per shot
}

// Normalised autocorrelation of (map − 1) at a lag along rows and along columns, averaged.
double autocorrelation(const core::Image& map, std::size_t lag) {
    double c = 0, v = 0;
    std::size_t nc = 0, nv = 0;
    for (std::size_t i = 0; i < map.height(); ++i) {
        for (std::size_t j = 0; j < map.width(); ++j) {
            const double a = map.at(i, j) - 1.0;
            v += a * a;
            ++nv;
            if (j + lag < map.width()) {
                c += a * (map.at(i, j + lag) - 1.0);
                ++nc;
            }
            if (i + lag < map.height()) {
                c += a * (map.at(i + lag, j) - 1.0);
                ++nc;
            }
        }
    }
    return (c / static_cast<double>(nc)) / (v / static_cast<double>(nv));
}

TEST(WorldEffects, McpGainMapIsSmoothUnitRmsAndFixedByTheSeed) {
    constexpr double kSigma = 0.05;
    WorldConfig clean = quietConfig(256, 256, 32);
    WorldConfig patchy = clean;
    patchy.sensor.mcpGainNonuniformity = kSigma;
    const double ell = 256.0 / 8;
    double atEll = 0, atThreeEll = 0;
    std::vector<core::Image> maps;
    for (std::uint64_t seed : {1, 2, 3}) {
        clean.seed = patchy.seed = seed;
        World a = makeWorld(clean), b = makeWorld(patchy);
        ASSERT_TRUE(a.setIllumination(Illumination::uniform()));
        ASSERT_TRUE(b.setIllumination(Illumination::uniform()));
        const Shot sa = renderShot(a), sb = renderShot(b);
        const core::Image& map = b.gainMap();
        ASSERT_EQ(map.height(), sb.expectedElectrons.height());
        // The signal is the clean one times the map, pixel by pixel.
        double mean = 0, power = 0;
        for (std::size_t k = 0; k < map.size(); ++k) {
            ASSERT_NEAR(sb.expectedElectrons.data()[k],
                        sa.expectedElectrons.data()[k] * map.data()[k],
                        1e-4 * sa.expectedElectrons.data()[k] + 1e-6);
            const double n = (map.data()[k] - 1.0) / kSigma;
            mean += n;
            power += n * n;
        }
        mean /= static_cast<double>(map.size());
        EXPECT_NEAR(mean, 0, 1e-4);
        EXPECT_NEAR(std::sqrt(power / static_cast<double>(map.size())), 1, 1e-4);
        EXPECT_NEAR(autocorrelation(map, 1), 1, 0.01);  // smooth pixel to pixel
        atEll += autocorrelation(map, static_cast<std::size_t>(ell)) / 3;
        atThreeEll += autocorrelation(map, static_cast<std::size_t>(3 * ell)) / 3;
        // The same seed gives the same plate.
        World again = makeWorld(patchy);
        for (std::size_t k = 0; k < map.size(); ++k) {
            ASSERT_EQ(again.gainMap().data()[k], map.data()[k]);
        }
        maps.push_back(map);
    }
    // exp(−d²/ℓ²): 1/e at ℓ, nothing left at 3ℓ (within the scatter of ~70 patches × 3 seeds).
    EXPECT_NEAR(atEll, std::exp(-1.0), 0.12);
    EXPECT_NEAR(atThreeEll, 0, 0.12);
    // Another seed, another plate.
    double cross = 0, self = 0;
    for (std::size_t k = 0; k < maps[0].size(); ++k) {
        cross += (maps[0].data()[k] - 1.0) * (maps[1].data()[k] - 1.0);
        self += (maps[0].data()[k] - 1.0) * (maps[0].data()[k] - 1.0);
    }
    EXPECT_LT(std::abs(cross / self), 0.3);
}

TEST(WorldEffects, ConfigKeysRoundTripAndBadValuesNameTheKey) {
    const nlohmann::json given = {{"arm_ellipticity", {0.03, 0.06}},
                                  {"wavefront_curvature_rad", 0.7},
                                  {"envelope", "sech2"},
                                  {"background_gradient", 0.02},
                                  {"mcp_gain_nonuniformity", 0.04}};
    auto parsed = parseWorldConfig(given, "sim.world");
    ASSERT_TRUE(parsed) << parsed.error().describe();
    EXPECT_EQ(parsed->source.armEllipticity[1], 0.06);
    EXPECT_EQ(parsed->source.wavefrontCurvature, 0.7);
    EXPECT_EQ(parsed->source.envelope, PulseEnvelope::kSech2);
    EXPECT_EQ(parsed->optics.backgroundGradient, 0.02);
    EXPECT_EQ(parsed->sensor.mcpGainNonuniformity, 0.04);
    auto again = parseWorldConfig(worldConfigToJson(*parsed), "sim.world");
    ASSERT_TRUE(again) << again.error().describe();
    EXPECT_EQ(worldConfigToJson(*again), worldConfigToJson(*parsed));
    // Off by default, and off under ideal.
    const WorldConfig defaults;
    EXPECT_FALSE(defaults.source.perArmEllipticity());
    EXPECT_EQ(defaults.source.envelope, PulseEnvelope::kGaussian);
    WorldConfig ideal = *parsed;
    ideal.ideal = true;
    const WorldConfig effective = effectiveConfig(ideal);
    EXPECT_EQ(effective.optics.backgroundGradient, 0);
    EXPECT_EQ(effective.sensor.mcpGainNonuniformity, 0);
    EXPECT_EQ(effective.source.wavefrontCurvature, 0);

    const auto rejected = [](const nlohmann::json& world) {
        auto r = parseWorldConfig(world, "sim.world");
        if (r) return std::string("accepted");
        return r.error().message;
    };
    EXPECT_NE(rejected({{"arm_ellipticity", {0.6, 0}}}).find("arm_ellipticity"), std::string::npos);
    EXPECT_NE(rejected({{"arm_ellipticity", {0.02, 0.03}}, {"ellipticity", 0.05}})
                  .find("arm_ellipticity"),
              std::string::npos);
    EXPECT_NE(rejected({{"envelope", "lorentzian"}}).find("envelope"), std::string::npos);
    EXPECT_NE(rejected({{"background_gradient", -0.1}}).find("background_gradient"),
              std::string::npos);
    EXPECT_NE(rejected({{"mcp_gain_nonuniformity", 0.9}}).find("mcp_gain_nonuniformity"),
              std::string::npos);
    EXPECT_NE(rejected({{"wavefront_curvature_rad", "big"}}).find("wavefront_curvature_rad"),
              std::string::npos);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
