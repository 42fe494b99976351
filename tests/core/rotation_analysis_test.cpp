#include <cup/core/rotation_analysis.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr double kFrameInterval = 2e-12;
constexpr std::size_t kSize = 128;
constexpr std::size_t kFrames = 32;

LightSpringSource source(int l1, int l2) { return {l1, l2, 40e-12, 48e-15}; }

Cube renderSpring(int l1, int l2, double delayFs, std::size_t size = kSize, double phase = 0.3) {
    SceneGeometry g;
    g.height = size;
    g.width = size;
    g.frames = kFrames;
    g.frameInterval = kFrameInterval;
    g.phase = phase;
    auto cube = renderLightSpring(source(l1, l2), units::fsToSeconds(delayFs), g);
    EXPECT_TRUE(cube) << cube.error().describe();
    return std::move(cube).value();
}

double theoryDegPerPs(int l1, int l2, double delayFs) {
    auto t = rotationTheory(source(l1, l2), units::fsToSeconds(delayFs), kFrameInterval);
    EXPECT_TRUE(t);
    return units::radPerSecondToDegPerPs(t->omega);
}

double degPerPs(const RotationMeasurement& m) { return units::radPerSecondToDegPerPs(m.omega); }

RotationMeasurement measure(const Cube& frames, AngleMethod method, int petals = 0) {
    RotationAnalysisOptions options;
    options.method = method;
    options.expectedPetals = petals;
    auto m = analyzeRotation(frames, options);
    EXPECT_TRUE(m) << m.error().describe();
    return m ? std::move(m).value() : RotationMeasurement{};
}

bool hasWarning(const RotationMeasurement& m, const std::string& text) {
    return std::any_of(m.warnings.begin(), m.warnings.end(),
                       [&](const std::string& w) { return w.find(text) != std::string::npos; });
}

float cubeMax(const Cube& c) { return *std::max_element(c.data(), c.data() + c.size()); }

// Photon counts: each pixel Poisson with mean `peak` × its share of the cube's maximum.
Cube withPhotons(const Cube& c, double peak, unsigned seed) {
    std::mt19937 rng(seed);
    Cube out = c;
    const double scale = peak / cubeMax(c);
    for (std::size_t p = 0; p < out.size(); ++p) {
        std::poisson_distribution<int> photons(std::max(0.0, c.data()[p] * scale));
        out.data()[p] = static_cast<float>(photons(rng));
    }
    return out;
}

struct Case {
    int l1;
    int l2;
    double delayFs;
};
// Both signs, 2–6 petals, odd petal counts, |l1| ≠ |l2|, l1 < l2; the paper's four cases first.
const std::vector<Case> kCases = {{1, -1, 30},  {1, -1, 100}, {2, -2, -40},
                                  {2, -2, -80}, {1, -2, 50},  {-2, 1, 50},
                                  {3, -3, 60},  {3, 0, -40},  {-1, 1, 60}};

void expectMatchesTheory(AngleMethod method, double tolerance, std::size_t size) {
    for (const Case& c : kCases) {
        SCOPED_TRACE("l1=" + std::to_string(c.l1) + " l2=" + std::to_string(c.l2) +
                     " delay_fs=" + std::to_string(c.delayFs));
        const Cube frames = renderSpring(c.l1, c.l2, c.delayFs, size);
        const double theory = theoryDegPerPs(c.l1, c.l2, c.delayFs);
        const RotationMeasurement m = measure(frames, method);
        EXPECT_NEAR(degPerPs(m), theory, tolerance * std::abs(theory));
        EXPECT_EQ(m.petals, std::abs(c.l1 - c.l2));
        EXPECT_EQ(m.direction, theory > 0 ? RotationDirection::kCcw : RotationDirection::kCw);
        EXPECT_TRUE(m.confident);
        EXPECT_TRUE(m.warnings.empty()) << m.warnings.front();
        EXPECT_EQ(m.framesUsed, kFrames);
    }
}

TEST(RotationAnalysis, HarmonicMatchesTheoryOnGroundTruthFrames) {
    // The brief asks for 0.5 %; measured on 128² frames: |error| ≤ 0.004 %.
    expectMatchesTheory(AngleMethod::kHarmonic, 0.0005, 128);
}

TEST(RotationAnalysis, LogPolarMatchesTheoryOnGroundTruthFrames) {
    // The brief asks for ~2 %; measured on 96² frames: |error| ≤ 0.007 %.
    expectMatchesTheory(AngleMethod::kLogPolar, 0.002, 96);
}

TEST(RotationAnalysis, KnownPetalCountGivesTheSameAnswer) {
    const Cube frames = renderSpring(2, -2, -40);
    const double detected = degPerPs(measure(frames, AngleMethod::kHarmonic));
    const RotationMeasurement told = measure(frames, AngleMethod::kHarmonic, 4);
    EXPECT_DOUBLE_EQ(degPerPs(told), detected);
    EXPECT_EQ(told.symmetryOrder, 4);
    EXPECT_TRUE(told.confident);
}

// Two Gaussian blobs placed by hand (not by renderLightSpring), turning counter-clockwise on
// the screen: row = cy − r sin θ. A rows-up misread of the frames would report clockwise.
Cube handMadeTwoPetals(double omegaRadPerS, bool rowsUp) {
    Cube c(kFrames, 96, 96);
    const double cy = 47.5;
    const double cx = 47.5;
    for (std::size_t k = 0; k < kFrames; ++k) {
        const double angle = 0.2 + omegaRadPerS * frameTime(k, kFrames, kFrameInterval);
        for (int petal = 0; petal < 2; ++petal) {
            const double theta = angle + petal * std::numbers::pi;
            const double px = cx + 25 * std::cos(theta);
            const double py = rowsUp ? cy + 25 * std::sin(theta) : cy - 25 * std::sin(theta);
            for (std::size_t i = 0; i < 96; ++i) {
                for (std::size_t j = 0; j < 96; ++j) {
                    const double dx = static_cast<double>(j) - px;
                    const double dy = static_cast<double>(i) - py;
                    c.at(k, i, j) += static_cast<float>(std::exp(-(dx * dx + dy * dy) / 50.0));
                }
            }
        }
    }
    return c;
}

TEST(RotationAnalysis, RowsGrowDownwardSoScreenCounterClockwiseIsPositive) {
    const double omega = units::degPerPsToRadPerSecond(1.5);
    for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
        SCOPED_TRACE(std::string(angleMethodName(method)));
        const RotationMeasurement ccw = measure(handMadeTwoPetals(omega, false), method);
        EXPECT_NEAR(ccw.omega, omega, 0.01 * omega);
        EXPECT_EQ(ccw.direction, RotationDirection::kCcw);
        EXPECT_EQ(ccw.petals, 2);
        const RotationMeasurement mirrored = measure(handMadeTwoPetals(omega, true), method);
        EXPECT_NEAR(mirrored.omega, -omega, 0.01 * omega);
        EXPECT_EQ(mirrored.direction, RotationDirection::kCw);
    }
}

TEST(RotationAnalysis, ZeroDelayIsStill) {
    const Cube frames = renderSpring(2, -2, 0);
    for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
        const RotationMeasurement m = measure(frames, method);
        EXPECT_LT(std::abs(degPerPs(m)), 1e-4) << angleMethodName(method);
        EXPECT_EQ(m.direction, RotationDirection::kStill);
        EXPECT_TRUE(m.confident);
    }
}

TEST(RotationAnalysis, SlowRotationBelowTheFloorIsStill) {
    // 0.005 °/ps turns the pattern 0.3° over the window: below the 0.02 °/ps floor.
    const Cube frames = renderSpring(1, -1, 0.12);
    const RotationMeasurement m = measure(frames, AngleMethod::kHarmonic);
    EXPECT_NEAR(degPerPs(m), theoryDegPerPs(1, -1, 0.12), 1e-3);
    EXPECT_GT(m.omega, 3 * m.omegaStderr);  // measurably turning, yet below the floor
    EXPECT_EQ(m.direction, RotationDirection::kStill);
}

TEST(RotationAnalysis, WarnsWhenTheRotationPerFrameNearsAliasing) {
    // (1, −1) at 700 fs: 58° per frame against a quarter of the 180° symmetry angle (45°).
    const Cube fast = renderSpring(1, -1, 700);
    for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
        const RotationMeasurement m = measure(fast, method);
        EXPECT_TRUE(hasWarning(m, "aliased")) << angleMethodName(method);
        EXPECT_FALSE(m.confident);
    }
    // 1500 fs: 124° per frame is beyond half the symmetry angle and folds to −56°: the wrong
    // sign, but still at least a quarter, so it is flagged rather than reported.
    const RotationMeasurement folded = measure(renderSpring(1, -1, 1500), AngleMethod::kHarmonic);
    EXPECT_LT(folded.omega, 0.0);
    EXPECT_FALSE(folded.confident);
    EXPECT_TRUE(hasWarning(folded, "aliased"));
    // Four petals (quarter = 22.5°): 29° per frame (700 fs) warns, 14.5° (350 fs) does not.
    EXPECT_TRUE(hasWarning(measure(renderSpring(2, -2, 700), AngleMethod::kHarmonic), "aliased"));
    EXPECT_FALSE(hasWarning(measure(renderSpring(2, -2, 350), AngleMethod::kHarmonic), "aliased"));
}

TEST(RotationAnalysis, ReportsTimesAnglesWeightsAndTheReferenceFrame) {
    const Cube frames = renderSpring(1, -2, 50);
    const RotationMeasurement m = measure(frames, AngleMethod::kHarmonic);
    ASSERT_EQ(m.times.size(), kFrames);
    ASSERT_EQ(m.angles.size(), kFrames);
    ASSERT_EQ(m.weights.size(), kFrames);
    EXPECT_DOUBLE_EQ(m.times[0], -15.5 * kFrameInterval);
    EXPECT_DOUBLE_EQ(m.times[kFrames - 1], 15.5 * kFrameInterval);
    std::vector<double> energy(kFrames, 0.0);
    for (std::size_t k = 0; k < kFrames; ++k) {
        for (std::size_t p = 0; p < frames.frameSize(); ++p) energy[k] += frames.frame(k)[p];
    }
    const auto brightest =
        static_cast<std::size_t>(std::max_element(energy.begin(), energy.end()) - energy.begin());
    EXPECT_EQ(m.referenceFrame, brightest);
    EXPECT_DOUBLE_EQ(m.angles[m.referenceFrame], 0.0);
    const double omega = units::degPerPsToRadPerSecond(theoryDegPerPs(1, -2, 50));
    for (std::size_t k = 0; k < kFrames; ++k) {
        EXPECT_NEAR(m.weights[k], energy[k], 1e-4 * energy[k]);
        EXPECT_NEAR(m.angles[k], omega * (m.times[k] - m.times[m.referenceFrame]), 2e-3);
    }
    // The pattern is rendered about the image centre.
    EXPECT_NEAR(m.centre.x, 63.5, 0.05);
    EXPECT_NEAR(m.centre.y, 63.5, 0.05);
    EXPECT_EQ(m.method, AngleMethod::kHarmonic);
}

TEST(RotationAnalysis, EqualEnergiesPickTheLowestFrame) {
    Cube frames = renderSpring(1, -1, 30);
    // Frames 4 and 20 made the brightest, with the same energy (the same frame, turned
    // by 180°, one symmetry turn).
    for (std::size_t p = 0; p < frames.frameSize(); ++p) {
        frames.frame(4)[p] *= 3.0f;
        frames.frame(20)[p] = frames.frame(4)[frames.frameSize() - 1 - p];
    }
    EXPECT_EQ(measure(frames, AngleMethod::kHarmonic).referenceFrame, 4u);
    EXPECT_EQ(measure(frames, AngleMethod::kLogPolar).referenceFrame, 4u);
}

TEST(RotationAnalysis, StandardErrorIsHonestUnderPhotonNoise) {
    // 2 photons at the brightest pixel: each angle scatters by ≈ 1°. Over seeds the pull
    // (measured − theory) / stderr must have rms ≈ 1, neither hiding nor inflating the error.
    const Cube clean = renderSpring(1, -1, 30, 64);
    const double theory = theoryDegPerPs(1, -1, 30);
    double sumPullSquared = 0.0;
    constexpr int kSeeds = 12;
    for (int seed = 0; seed < kSeeds; ++seed) {
        const RotationMeasurement m =
            measure(withPhotons(clean, 2.0, static_cast<unsigned>(seed)), AngleMethod::kHarmonic);
        EXPECT_TRUE(m.confident);
        const double pull = (degPerPs(m) - theory) / units::radPerSecondToDegPerPs(m.omegaStderr);
        sumPullSquared += pull * pull;
    }
    const double pullRms = std::sqrt(sumPullSquared / kSeeds);
    EXPECT_GT(pullRms, 0.4);
    EXPECT_LT(pullRms, 1.8);
}

// ---------------------------------------------------------------------------- bad input

TEST(RotationAnalysis, BlankFramesAreAnError) {
    const auto m = analyzeRotation(Cube(kFrames, 64, 64));
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(m.error().message.find("blank"), std::string::npos);
}

TEST(RotationAnalysis, NonFiniteValuesAreAnErrorThatNamesThem) {
    Cube frames = renderSpring(1, -1, 30, 64);
    frames.at(3, 10, 20) = std::numeric_limits<float>::quiet_NaN();
    auto m = analyzeRotation(frames);
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(m.error().message.find("NaN at frame 3, row 10, column 20"), std::string::npos)
        << m.error().message;
    EXPECT_EQ(std::get<std::int64_t>(m.error().data.at("frame")), 3);

    frames.at(3, 10, 20) = 0.0f;
    frames.at(7, 1, 2) = std::numeric_limits<float>::infinity();
    m = analyzeRotation(frames);
    ASSERT_FALSE(m);
    EXPECT_NE(m.error().message.find("Inf at frame 7"), std::string::npos) << m.error().message;
}

TEST(RotationAnalysis, FewerThanThreeUsableFramesAreAnError) {
    Cube frames = renderSpring(1, -1, 30, 64);
    for (std::size_t k = 0; k < kFrames; ++k) {
        if (k == 15 || k == 16) continue;
        std::fill(frames.frame(k), frames.frame(k) + frames.frameSize(), 0.0f);
    }
    auto m = analyzeRotation(frames);
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(m.error().message.find("at least 3 frames"), std::string::npos);

    const auto two = analyzeRotation(Cube(2, 64, 64));
    ASSERT_FALSE(two);
    EXPECT_EQ(two.error().code, ErrorCode::kInvalidParams);
}

TEST(RotationAnalysis, UniformLightFindsNoPetals) {
    Cube frames(kFrames, 64, 64);
    frames.fill(7.0f);
    for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
        const RotationMeasurement m = measure(frames, method);
        EXPECT_FALSE(m.confident);
        EXPECT_TRUE(hasWarning(m, "no petals found"));
        EXPECT_FALSE(hasWarning(m, "saturated"));  // constant is not clipped
        EXPECT_LT(m.petalContrast, 0.01);
    }
}

TEST(RotationAnalysis, NoiseOnlyFindsNoPetals) {
    std::mt19937 rng(3);
    Cube uniform(kFrames, 64, 64);
    Cube gaussian(kFrames, 64, 64);
    std::uniform_real_distribution<float> flat(0.0f, 1.0f);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    for (std::size_t p = 0; p < uniform.size(); ++p) {
        uniform.data()[p] = flat(rng);
        gaussian.data()[p] = normal(rng);
    }
    for (const Cube* frames : {&uniform, &gaussian}) {
        for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
            const RotationMeasurement m = measure(*frames, method);
            EXPECT_FALSE(m.confident);
            EXPECT_TRUE(hasWarning(m, "no petals found"));
        }
    }
}

TEST(RotationAnalysis, SingleGaussianSpotFindsNoPetals) {
    Cube spot(kFrames, 64, 64);
    for (std::size_t k = 0; k < kFrames; ++k) {
        const double envelope = std::exp(-std::pow((static_cast<double>(k) - 15.5) / 10.0, 2));
        for (std::size_t i = 0; i < 64; ++i) {
            for (std::size_t j = 0; j < 64; ++j) {
                const double dx = static_cast<double>(j) - 30.3;
                const double dy = static_cast<double>(i) - 34.2;
                spot.at(k, i, j) =
                    static_cast<float>(envelope * std::exp(-(dx * dx + dy * dy) / 72.0));
            }
        }
    }
    for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
        const RotationMeasurement m = measure(spot, method);
        EXPECT_FALSE(m.confident);
        EXPECT_TRUE(hasWarning(m, "no petals found"));
        EXPECT_LT(m.petalContrast, 0.05);
        EXPECT_NEAR(m.centre.x, 30.3, 0.05);
        EXPECT_NEAR(m.centre.y, 34.2, 0.05);
    }
}

TEST(RotationAnalysis, SaturatedFramesAreNotConfident) {
    Cube frames = renderSpring(1, -1, 30, 64);
    const float clip = 0.5f * cubeMax(frames);
    for (std::size_t p = 0; p < frames.size(); ++p) {
        frames.data()[p] = std::min(frames.data()[p], clip);
    }
    const RotationMeasurement m = measure(frames, AngleMethod::kHarmonic);
    EXPECT_TRUE(hasWarning(m, "saturated"));
    EXPECT_FALSE(m.confident);
    // Photon counts repeat their top value in isolated pixels: that is not clipping.
    const RotationMeasurement counts =
        measure(withPhotons(renderSpring(1, -1, 30, 64), 3.0, 5), AngleMethod::kHarmonic);
    EXPECT_FALSE(hasWarning(counts, "saturated"));
}

TEST(RotationAnalysis, TooFewPhotonsIsNotConfident) {
    // 0.01 photons at the brightest pixel: ~50 photons per frame.
    const Cube frames = withPhotons(renderSpring(1, -1, 30), 0.01, 11);
    for (const AngleMethod method : {AngleMethod::kHarmonic, AngleMethod::kLogPolar}) {
        const auto m = analyzeRotation(frames, {.method = method});
        if (!m) {
            EXPECT_NE(m.error().message.find("photons"), std::string::npos);
            continue;
        }
        EXPECT_FALSE(m->confident) << angleMethodName(method);
        EXPECT_TRUE(hasWarning(*m, "too weak")) << angleMethodName(method);
    }
}

TEST(RotationAnalysis, PetalCountOtherThanExpectedIsNotConfident) {
    const RotationMeasurement m = measure(renderSpring(1, -1, 30, 64), AngleMethod::kHarmonic, 4);
    EXPECT_EQ(m.petals, 2);
    EXPECT_FALSE(m.confident);
    EXPECT_TRUE(hasWarning(m, "petal count"));
}

TEST(RotationAnalysis, OnePetalNeedsTheBeamCentre) {
    const Cube frames = renderSpring(1, 0, 30);
    const double theory = theoryDegPerPs(1, 0, 30);
    const RotationMeasurement guessed = measure(frames, AngleMethod::kHarmonic);
    EXPECT_EQ(guessed.petals, 1);
    EXPECT_FALSE(guessed.confident);
    EXPECT_TRUE(hasWarning(guessed, "one petal"));

    RotationAnalysisOptions options;
    options.centre = {63.5, 63.5};
    const auto told = analyzeRotation(frames, options);
    ASSERT_TRUE(told);
    EXPECT_TRUE(told->confident);
    EXPECT_NEAR(degPerPs(*told), theory, 0.005 * theory);
}

TEST(RotationAnalysis, BadOptionsAreErrorsThatNameTheField) {
    const Cube frames = renderSpring(1, -1, 30, 64);
    const auto field = [&](const RotationAnalysisOptions& o) {
        const auto m = analyzeRotation(frames, o);
        return m ? std::string("ok") : std::get<std::string>(m.error().data.at("field"));
    };
    EXPECT_EQ(field({.frameInterval = 0}), "frame_interval_ps");
    EXPECT_EQ(field({.expectedPetals = 41}), "petals");
    EXPECT_EQ(field({.minEnergyFraction = 1.0}), "min_energy_fraction");
    EXPECT_EQ(field({.stillOmega = -1}), "still_omega_deg_per_ps");
    EXPECT_EQ(field({.centre = {1.0, 30.0}}), "centre");
}

// ---------------------------------------------------------------------------- petal phase

TEST(RotationAnalysis, HarmonicPhaseGivesTheModelsPetalPhase) {
    // cos((l1 − l2)θ − φ0) at δt = 0: phase φ0 for l1 > l2, −φ0 otherwise.
    const double phi0 = 0.7;
    const PixelPoint centre{47.5, 47.5};
    const Cube forward = renderSpring(2, -2, 0, 96, phi0);
    auto p = harmonicPhase(forward, 10, centre, 4);
    ASSERT_TRUE(p) << p.error().describe();
    EXPECT_NEAR(p->phase, phi0, 1e-5);
    EXPECT_NEAR(p->orientation, phi0 / 4, 1e-5);
    EXPECT_NEAR(p->contrast, 0.5, 0.01);  // equal arms: the beat term is half the mean

    const Cube reversed = renderSpring(-2, 2, 0, 96, phi0);
    p = harmonicPhase(reversed, 10, centre, 4);
    ASSERT_TRUE(p);
    EXPECT_NEAR(p->phase, -phi0, 1e-5);

    EXPECT_FALSE(harmonicPhase(forward, 10, centre, 0));
    EXPECT_FALSE(harmonicPhase(forward, kFrames, centre, 4));
    EXPECT_FALSE(harmonicPhase(forward, 0, PixelPoint{200, 5}, 4));
}

TEST(RotationAnalysis, ReferenceOrientationIsTheAbsolutePetalAxis) {
    const double phi0 = -0.9;
    const RotationMeasurement m = measure(renderSpring(3, -3, 0, 96, phi0), AngleMethod::kHarmonic);
    EXPECT_NEAR(m.referenceOrientation, phi0 / 6, 1e-4);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
