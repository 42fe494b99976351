#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using units::fsToSeconds;
using units::psToSeconds;

double omegaDegPerPs(int l1, int l2, double delayFs, double tauPs = 40, double tau0Fs = 48) {
    auto t = rotationTheory({l1, l2, psToSeconds(tauPs), fsToSeconds(tau0Fs)},
                            fsToSeconds(delayFs), psToSeconds(2));
    EXPECT_TRUE(t);
    return units::radPerSecondToDegPerPs(t->omega);
}

double roundTo(double v, int digits) {
    const double f = std::pow(10.0, digits);
    return std::round(v * f) / f;
}

TEST(LightSpring, PaperTablesTheoryColumn) {
    // Tables 1 and 2 of the paper, τ = 40 ps, τ0 = 48 fs, to the printed digits.
    EXPECT_DOUBLE_EQ(roundTo(omegaDegPerPs(1, -1, 30), 2), 1.24);
    EXPECT_DOUBLE_EQ(roundTo(omegaDegPerPs(1, -1, 100), 2), 4.14);
    EXPECT_DOUBLE_EQ(roundTo(omegaDegPerPs(2, -2, -40), 2), -0.83);
    EXPECT_DOUBLE_EQ(roundTo(omegaDegPerPs(2, -2, -80), 2), -1.65);
}

TEST(LightSpring, HandCalculatedCases) {
    // l1=4, l2=0, δt=120 fs, τ=60 ps, τ0=100 fs, by hand:
    //   τ/τ0 = 600, √(600² − 1) = 599.999167; 4 ln2 / 60² = 7.701635e-4 ps⁻²
    //   C = 0.4620975 rad/ps², δω = C·0.120 ps = 0.05545170 rad/ps, Ω = δω/4 = 0.01386292 rad/ps
    //   = 0.7942871 °/ps, T = 2π/Ω = 453.2366 ps, per 2 ps frame 1.588574°.
    auto t = rotationTheory({4, 0, psToSeconds(60), fsToSeconds(100)}, fsToSeconds(120),
                            psToSeconds(2));
    ASSERT_TRUE(t);
    EXPECT_NEAR(units::radPerS2ToRadPerPs2(t->chirp), 0.4620975, 1e-6);
    EXPECT_NEAR(t->beat * 1e-12, 0.05545170, 1e-7);
    EXPECT_NEAR(units::radPerSecondToDegPerPs(t->omega), 0.7942871, 1e-6);
    EXPECT_NEAR(units::secondsToPs(t->period), 453.2366, 1e-3);
    EXPECT_NEAR(units::radToDeg(t->anglePerFrame), 1.588574, 1e-5);
    EXPECT_EQ(t->petals, 4);
    EXPECT_DOUBLE_EQ(units::radToDeg(t->symmetryAngle), 90.0);
    EXPECT_NEAR(t->framesPerTurn, 453.2366 / 2, 1e-3);
    EXPECT_FALSE(t->aliasingWarning);

    // l1=1, l2=−2 (odd petal count, l1 − l2 = 3), δt=−70 fs, τ=25 ps, τ0=35 fs:
    //   C = (2.7725887/625)·√((25000/35)² − 1) = 4.436142e-3 · 714.2850 = 3.168670 rad/ps²
    //   Ω = 3.168670 · (−0.070) / 3 = −0.07393563 rad/ps = −4.236199 °/ps (clockwise)
    EXPECT_NEAR(omegaDegPerPs(1, -2, -70, 25, 35), -4.236199, 1e-5);
    // The same pair with the arms swapped turns the other way.
    EXPECT_NEAR(omegaDegPerPs(-2, 1, -70, 25, 35), 4.236199, 1e-5);
    // |l1| ≠ |l2|: l1=3, l2=1, δt=50 fs, τ=25 ps, τ0=35 fs → 3.168670·0.050/2 rad/ps = 4.538785 °/ps
    EXPECT_NEAR(omegaDegPerPs(3, 1, 50, 25, 35), 4.538785, 1e-5);
}

TEST(LightSpring, StillAtZeroDelay) {
    auto t = rotationTheory({1, -1}, 0.0, psToSeconds(2));
    ASSERT_TRUE(t);
    EXPECT_EQ(t->omega, 0.0);
    EXPECT_TRUE(std::isinf(t->period));
}

TEST(LightSpring, AliasingWarningAboveAQuarterOfTheSymmetryAngle) {
    // Two petals: symmetry 180°, warning above 45°/frame. Ω = 1.2411 °/ps per 30 fs, 2 ps frames:
    // 45°/frame ↔ 22.5 °/ps ↔ δt ≈ 543.9 fs.
    auto below = rotationTheory({1, -1}, fsToSeconds(540), psToSeconds(2));
    auto above = rotationTheory({1, -1}, fsToSeconds(548), psToSeconds(2));
    ASSERT_TRUE(below && above);
    EXPECT_FALSE(below->aliasingWarning);
    EXPECT_TRUE(above->aliasingWarning);
    ASSERT_EQ(above->warnings.size(), 1u);
    EXPECT_NE(above->warnings[0].find("per frame"), std::string::npos);
    auto aliased = rotationTheory({1, -1}, fsToSeconds(1200), psToSeconds(2));
    ASSERT_TRUE(aliased);
    EXPECT_NE(aliased->warnings.at(0).find("aliased"), std::string::npos);
}

TEST(LightSpring, BadInputNamesTheValue) {
    auto same = rotationTheory({2, 2}, fsToSeconds(30), psToSeconds(2));
    ASSERT_FALSE(same);
    EXPECT_EQ(std::get<std::string>(same.error().data.at("field")), "l2");
    auto longTau0 = rotationTheory({1, -1, psToSeconds(1), fsToSeconds(2000)}, 0, psToSeconds(2));
    ASSERT_FALSE(longTau0);
    EXPECT_EQ(std::get<std::string>(longTau0.error().data.at("field")), "tau0_fs");
    auto nanDelay = rotationTheory({1, -1}, std::nan(""), psToSeconds(2));
    ASSERT_FALSE(nanDelay);
    EXPECT_EQ(std::get<std::string>(nanDelay.error().data.at("field")), "delay_fs");
    EXPECT_FALSE(rotationTheory({1, -1}, 0, 0.0));
    EXPECT_FALSE(rotationTheory({99, -1}, 0, psToSeconds(2)));
}

TEST(LightSpring, LgAmplitudeIsNormalised) {
    // ∫ |E_l|² r dr dθ = 1 for every l (eq. 2).
    for (int l : {0, 1, 2, 3}) {
        const double w = 1.7;
        double sum = 0;
        const double dr = 1e-3;
        for (double r = dr / 2; r < 10 * w; r += dr) {
            const double e = lgAmplitude(r, l, w);
            sum += e * e * r * dr;
        }
        EXPECT_NEAR(2 * std::numbers::pi * sum, 1.0, 1e-6) << "l=" << l;
    }
}

// The angle of the petals in a rendered frame, from the phase of its n-th angular harmonic
// around the known centre, with y up (rows grow downward).
double petalAngle(const Cube& c, std::size_t frame, int n) {
    const double cx = (static_cast<double>(c.width()) - 1) / 2;
    const double cy = (static_cast<double>(c.height()) - 1) / 2;
    double re = 0, im = 0;
    for (std::size_t i = 0; i < c.height(); ++i) {
        for (std::size_t j = 0; j < c.width(); ++j) {
            const double th = std::atan2(-(static_cast<double>(i) - cy), static_cast<double>(j) - cx);
            re += c.at(frame, i, j) * std::cos(n * th);
            im -= c.at(frame, i, j) * std::sin(n * th);
        }
    }
    return -std::atan2(im, re) / n;
}

TEST(LightSpring, RenderedPetalsTurnAtOmegaCounterClockwise) {
    SceneGeometry g;
    g.height = g.width = 64;
    g.frames = 9;
    g.frameInterval = psToSeconds(2);
    const double delay = fsToSeconds(100);
    auto cube = renderLightSpring({1, -1}, delay, g);
    ASSERT_TRUE(cube);
    auto theory = rotationTheory({1, -1}, delay, g.frameInterval);
    const double turn = petalAngle(*cube, 8, 2) - petalAngle(*cube, 0, 2);
    EXPECT_NEAR(turn, theory->omega * 8 * g.frameInterval, 1e-3);  // 8 frames, ≈ 66°
    EXPECT_GT(turn, 0);                                           // CCW with y up

    auto cw = renderLightSpring({2, -2}, fsToSeconds(-40), g);
    ASSERT_TRUE(cw);
    auto theoryCw = rotationTheory({2, -2}, fsToSeconds(-40), g.frameInterval);
    EXPECT_NEAR(petalAngle(*cw, 8, 4) - petalAngle(*cw, 0, 4),
                theoryCw->omega * 8 * g.frameInterval, 1e-3);
}

TEST(LightSpring, EnvelopeHasFwhmTau) {
    SceneGeometry g;
    g.height = g.width = 16;
    g.frames = 3;
    g.frameInterval = psToSeconds(20);  // frames at −20, 0, +20 ps: the half-maximum points
    auto cube = renderLightSpring({1, -1}, 0.0, g);
    ASSERT_TRUE(cube);
    double e[3] = {0, 0, 0};
    for (std::size_t k = 0; k < 3; ++k) {
        for (std::size_t p = 0; p < cube->frameSize(); ++p) e[k] += cube->frame(k)[p];
    }
    EXPECT_NEAR(e[0] / e[1], 0.5, 1e-6);
    EXPECT_NEAR(e[2] / e[1], 0.5, 1e-6);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
