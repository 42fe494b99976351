// One shot's analysis as the daemon and cup-bench run it: both routes, the choice between them
// and what a frame that is no light spring gets. The frames are the fit's own forward model
// with sensor-like noise (model_fit_test checks that model against a brute-force one), the
// "reconstruction" the ideal scene frames: what is tested here is the plumbing and the
// decisions, not the estimators.

#include <cup/core/lightspring.h>
#include <cup/core/mask.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/units.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <tuple>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using units::fsToSeconds;
using units::psToSeconds;

constexpr std::size_t kSize = 96;
constexpr std::size_t kFrames = 24;
constexpr double kFrameInterval = 2e-12;
constexpr double kGain = 0.5;
constexpr double kExcessNoise = 1.5;
constexpr double kReadNoise = 3.0;
constexpr double kPeakElectrons = 2000;

struct Shot {
    LightSpringSource source{1, -1, psToSeconds(40), fsToSeconds(48)};
    double delay = fsToSeconds(30);
    Image mask;
    Image measurement;
    Cube scene;
};

ModelFitGeometry geometry() { return {kFrames, 1.0, kFrameInterval}; }

// var_ADU = gain·F·mean + (gain·read)², as the fit weighs it; a Gaussian of that variance is
// close enough to Poisson × MCP at these levels for the fit's χ² to sit near 1.
Image withNoise(const Image& clean, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> unit(0.0, 1.0);
    Image out(clean.height(), clean.width());
    for (std::size_t q = 0; q < clean.size(); ++q) {
        const double mean = std::max(0.0, static_cast<double>(clean.data()[q]));
        const double sd =
            std::sqrt(kGain * kExcessNoise * mean + kGain * kGain * kReadNoise * kReadNoise);
        out.data()[q] = static_cast<float>(mean + sd * unit(rng));
    }
    return out;
}

Shot makeShot(int l1, int l2, double delayFs, std::uint32_t seed = 3) {
    Shot s;
    s.source.l1 = l1;
    s.source.l2 = l2;
    s.delay = fsToSeconds(delayFs);
    auto mask = randomBinaryMask(kSize, kSize, 11, 0.5);
    EXPECT_TRUE(mask);
    s.mask = std::move(mask).value();

    const double w = defaultBeamRadius(kSize, l1, l2);
    const double middle = (static_cast<double>(kSize) - 1) / 2;
    LightSpringModelParameters p;
    p.deltaOmega = chirp(s.source.tau, s.source.tau0) * s.delay;
    p.phase = 0.4;
    p.envelopeCentre = psToSeconds(1.0);
    p.pulseWidth = s.source.tau;
    p.beamRadius1 = w;
    p.amplitude2 = 0.85;
    p.beamRadius2 = 1.08 * w;
    p.centreX = middle + 2.2;
    p.centreY = middle - 1.3;
    p.blurSigma = 0.6;
    auto clean = predictLightSpringMeasurement(p, s.mask, geometry(), s.source);
    EXPECT_TRUE(clean);
    const float peak = *std::max_element(clean->data(), clean->data() + clean->size());
    const double k = std::sqrt(kPeakElectrons * kGain / peak);
    p.amplitude1 *= k;
    p.amplitude2 *= k;
    clean = predictLightSpringMeasurement(p, s.mask, geometry(), s.source);
    EXPECT_TRUE(clean);
    s.measurement = withNoise(*clean, seed);

    SceneGeometry scene;
    scene.height = scene.width = kSize;
    scene.frames = kFrames;
    scene.frameInterval = kFrameInterval;
    scene.centreX = p.centreX;
    scene.centreY = p.centreY;
    scene.beamRadius = w;
    scene.phase = p.phase;
    auto cube = renderLightSpring(s.source, s.delay, scene);
    EXPECT_TRUE(cube);
    s.scene = std::move(cube).value();
    return s;
}

ShotAnalysisInput inputFor(const Shot& s, bool withReconstruction = true) {
    ShotAnalysisInput in;
    in.measurement = &s.measurement;
    in.mask = &s.mask;
    in.reconstruction = withReconstruction ? &s.scene : nullptr;
    in.source = s.source;
    in.commandedDelay = s.delay;
    in.frames = kFrames;
    in.frameInterval = kFrameInterval;
    in.noise = {kGain, kExcessNoise, kReadNoise};
    in.psfSigmaPx = 0.6;
    return in;
}

std::string describe(const ShotAnalysis& a) {
    std::string s = "method=" + a.method + " Ω=" + std::to_string(a.omegaDegPerPs) + "±" +
                    std::to_string(a.omegaStderrDegPerPs) + " theory=" +
                    std::to_string(a.theoryOmegaDegPerPs) + " petals=" +
                    std::to_string(a.petals) + " direction=" + a.direction +
                    " χ²=" + std::to_string(a.reducedChi2Roi);
    for (const auto& w : a.warnings) s += "\n  warning: " + w;
    return s;
}

bool mentions(const ShotAnalysis& a, const std::string& word) {
    return std::any_of(a.warnings.begin(), a.warnings.end(),
                       [&](const std::string& w) { return w.find(word) != std::string::npos; });
}

TEST(ShotAnalysis, IdealFrameReportsTheModelFit) {
    const Shot shot = makeShot(1, -1, 30);
    auto a = analyzeShot(inputFor(shot));
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    EXPECT_EQ(a->method, "model-fit");
    EXPECT_TRUE(a->fitTrusted);
    EXPECT_TRUE(a->trusted);
    EXPECT_NEAR(a->theoryOmegaDegPerPs, 1.2411, 1e-3);  // PHYSICS.md's default source at 30 fs
    EXPECT_LT(std::abs(a->relativeError), 0.01);
    EXPECT_GT(a->omegaStderrDegPerPs, 0);
    EXPECT_LT(std::abs(a->omegaDegPerPs - a->theoryOmegaDegPerPs), 5 * a->omegaStderrDegPerPs);
    ASSERT_TRUE(a->fitOmegaDegPerPs);
    EXPECT_EQ(*a->fitOmegaDegPerPs, a->omegaDegPerPs);
    EXPECT_EQ(a->petals, 2);
    EXPECT_EQ(a->direction, "ccw");
    EXPECT_LT(a->reducedChi2Roi, 1.1);
    EXPECT_GT(a->fitIterations, 0);
    EXPECT_GT(a->fitSeconds, 0);
    EXPECT_FALSE(a->parameters.empty());
    // The reconstruction route ran on the ideal frames: close, and its trace comes along.
    ASSERT_TRUE(a->reconOmegaDegPerPs);
    ASSERT_TRUE(a->reconRelativeError);
    EXPECT_LT(std::abs(*a->reconRelativeError), 0.05);
    ASSERT_GE(a->timesPs.size(), 3u);
    EXPECT_EQ(a->timesPs.size(), a->anglesDeg.size());
    EXPECT_LT(a->timesPs.front(), 0);  // ps about the window centre
    EXPECT_GT(a->timesPs.back(), 0);
    EXPECT_GT(a->anglesDeg.back(), a->anglesDeg.front());  // ccw: the angle grows
}

TEST(ShotAnalysis, BothSensesAndOddPetals) {
    for (const auto& [l1, l2, delayFs, petals, direction] :
         {std::tuple{2, -2, -40.0, 4, "cw"}, std::tuple{-1, 2, 60.0, 3, "cw"},
          std::tuple{3, 0, 50.0, 3, "ccw"}}) {
        SCOPED_TRACE("l1=" + std::to_string(l1) + " l2=" + std::to_string(l2));
        const Shot shot = makeShot(l1, l2, delayFs);
        auto a = analyzeShot(inputFor(shot));
        ASSERT_TRUE(a) << a.error().describe();
        SCOPED_TRACE(describe(*a));
        EXPECT_EQ(a->method, "model-fit");
        EXPECT_LT(std::abs(a->relativeError), 0.01);
        EXPECT_EQ(a->petals, petals);
        EXPECT_EQ(a->direction, direction);
    }
}

TEST(ShotAnalysis, ATrustedFitOverrulesAReconstructionThatMiscountsThePetals) {
    const Shot shot = makeShot(1, -1, 30);
    // Frames that show three petals where the raw frame holds a two-petal light spring.
    SceneGeometry scene;
    scene.height = scene.width = kSize;
    scene.frames = kFrames;
    scene.frameInterval = kFrameInterval;
    auto other = renderLightSpring({2, -1, psToSeconds(40), fsToSeconds(48)}, fsToSeconds(30),
                                   scene);
    ASSERT_TRUE(other);
    ShotAnalysisInput in = inputFor(shot);
    in.reconstruction = &*other;
    auto a = analyzeShot(in);
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    EXPECT_EQ(a->method, "model-fit");
    EXPECT_EQ(a->reconPetals, 3);
    EXPECT_EQ(a->petals, 2);
    EXPECT_TRUE(mentions(*a, "dominant harmonic is 3"));
    EXPECT_LT(std::abs(a->relativeError), 0.01);
}

TEST(ShotAnalysis, WithoutReconstructionTheFitStillMeasures) {
    const Shot shot = makeShot(1, -1, 30);
    auto a = analyzeShot(inputFor(shot, /*withReconstruction=*/false));
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    EXPECT_EQ(a->method, "model-fit");
    EXPECT_LT(std::abs(a->relativeError), 0.01);
    EXPECT_EQ(a->petals, 2);
    EXPECT_EQ(a->direction, "ccw");
    EXPECT_FALSE(a->reconOmegaDegPerPs);
    EXPECT_TRUE(a->timesPs.empty());
}

TEST(ShotAnalysis, ZeroDelayIsStill) {
    const Shot shot = makeShot(1, -1, 0);
    auto a = analyzeShot(inputFor(shot));
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    EXPECT_EQ(a->method, "model-fit");
    EXPECT_EQ(a->theoryOmegaDegPerPs, 0);
    EXPECT_LT(std::abs(a->omegaDegPerPs), 0.02);
    EXPECT_EQ(a->direction, "still");
}

TEST(ShotAnalysis, WithoutTheFitTheReconstructionRouteIsReportedAndSaysItIsBiased) {
    const Shot shot = makeShot(1, -1, 30);
    ShotAnalysisInput in = inputFor(shot);
    in.fit = false;
    auto a = analyzeShot(in);
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    EXPECT_EQ(a->method, "reconstruction");
    EXPECT_FALSE(a->trusted);
    EXPECT_FALSE(a->fitOmegaDegPerPs);
    EXPECT_EQ(a->omegaDegPerPs, *a->reconOmegaDegPerPs);
    EXPECT_TRUE(mentions(*a, "biased"));
    EXPECT_EQ(a->fitSeconds, 0);
    // Nothing measures the route's bias here: its stderr is unknown, not the line's scatter.
    EXPECT_FALSE(a->reconBiasDegPerPs);
    EXPECT_TRUE(std::isnan(a->omegaStderrDegPerPs));
    ASSERT_TRUE(a->reconStderrDegPerPs);
    EXPECT_GT(*a->reconStderrDegPerPs, 0);
    EXPECT_TRUE(mentions(*a, "cannot be estimated"));
}

// The fallback as it happens in a lab: the fit is untrusted (here its noise model understates
// the frame's noise fourfold, so χ² ≈ 4 while its Ω stays unbiased) and the reconstructed
// frames turn too slowly, as leakage between frames makes them (here: frames rendered at 70 %
// of the delay, so the route's bias is −30 % of theory while its line is perfectly straight).
// The reported stderr must cover the route's true error; the line's scatter alone does not.
TEST(ShotAnalysis, TheFallbackRoutesStderrCoversItsBias) {
    Shot shot = makeShot(1, -1, 30);
    const Shot slow = makeShot(1, -1, 0.7 * 30);
    shot.scene = slow.scene;
    ShotAnalysisInput in = inputFor(shot);
    in.noise = {kGain, kExcessNoise / 4, kReadNoise / 2};
    auto a = analyzeShot(in);
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    ASSERT_FALSE(a->fitTrusted);
    EXPECT_GT(a->reducedChi2Roi, 2);
    EXPECT_EQ(a->method, "reconstruction");
    EXPECT_FALSE(a->trusted);
    ASSERT_TRUE(a->reconOmegaDegPerPs && a->fitOmegaDegPerPs && a->reconStderrDegPerPs);
    ASSERT_TRUE(a->reconBiasDegPerPs);
    EXPECT_DOUBLE_EQ(*a->reconBiasDegPerPs, *a->reconOmegaDegPerPs - *a->fitOmegaDegPerPs);
    EXPECT_DOUBLE_EQ(a->omegaStderrDegPerPs,
                     std::hypot(*a->reconStderrDegPerPs, *a->reconBiasDegPerPs));
    // Against theory (the truth of this synthetic frame): the route is 30 % slow …
    const double error = a->omegaDegPerPs - a->theoryOmegaDegPerPs;
    EXPECT_NEAR(error / a->theoryOmegaDegPerPs, -0.3, 0.03);
    // … which the scatter alone would call hundreds of standard errors, the new stderr about one.
    EXPECT_GT(std::abs(error) / *a->reconStderrDegPerPs, 20);
    EXPECT_GT(std::abs(error) / a->omegaStderrDegPerPs, 0.8);
    EXPECT_LT(std::abs(error) / a->omegaStderrDegPerPs, 1.25);
    EXPECT_TRUE(mentions(*a, "estimated bias"));
}

// A frame with no light spring in it: whatever either route makes of it, no Ω is reported as
// measured.
void expectNoConfidentOmega(const ShotAnalysis& a) {
    EXPECT_NE(a.method, "model-fit");
    EXPECT_FALSE(a.fitTrusted);
    EXPECT_FALSE(a.warnings.empty());
    if (a.method == "none") {
        EXPECT_TRUE(std::isnan(a.omegaDegPerPs));
        EXPECT_TRUE(std::isnan(a.relativeError));
        EXPECT_TRUE(a.direction.empty());
        EXPECT_TRUE(mentions(a, "no reliable"));
    } else {
        EXPECT_EQ(a.method, "reconstruction");
        EXPECT_TRUE(mentions(a, "not trusted"));
    }
}

TEST(ShotAnalysis, BlankFrameGivesNoOmega) {
    Shot shot = makeShot(1, -1, 30);
    shot.measurement = withNoise(Image(shot.measurement.height(), shot.measurement.width()), 5);
    shot.scene.fill(0.0f);
    for (bool withReconstruction : {true, false}) {
        SCOPED_TRACE(withReconstruction ? "blank reconstruction" : "no reconstruction");
        auto a = analyzeShot(inputFor(shot, withReconstruction));
        ASSERT_TRUE(a) << a.error().describe();
        SCOPED_TRACE(describe(*a));
        expectNoConfidentOmega(*a);
        EXPECT_EQ(a->method, "none");
        if (withReconstruction) {
            EXPECT_TRUE(mentions(*a, "reconstruction route failed"));
        }
    }
}

TEST(ShotAnalysis, UniformLightGivesNoOmega) {
    Shot shot = makeShot(1, -1, 30);
    Image flat(shot.measurement.height(), shot.measurement.width());
    // A uniform lamp seen through the mask and the sweep.
    for (std::size_t i = 0; i < flat.height(); ++i) {
        for (std::size_t j = 0; j < flat.width(); ++j) {
            double sum = 0;
            for (std::size_t t = 0; t < kFrames; ++t) {
                if (i >= t && i - t < kSize) sum += shot.mask.at(i - t, j);
            }
            flat.at(i, j) = static_cast<float>(40 * sum);
        }
    }
    shot.measurement = withNoise(flat, 6);
    shot.scene.fill(1.0f);
    auto a = analyzeShot(inputFor(shot));
    ASSERT_TRUE(a) << a.error().describe();
    SCOPED_TRACE(describe(*a));
    expectNoConfidentOmega(*a);
}

TEST(ShotAnalysis, BadInputIsAnErrorThatNamesTheValue) {
    const Shot shot = makeShot(1, -1, 30);
    auto field = [](const Expected<ShotAnalysis>& r) {
        if (r) return std::string("(no error)");
        auto it = r.error().data.find("field");
        return it == r.error().data.end() ? std::string("(no field)") : cup::toString(it->second);
    };
    ShotAnalysisInput in = inputFor(shot);
    in.measurement = nullptr;
    EXPECT_EQ(field(analyzeShot(in)), "measurement");
    in = inputFor(shot);
    in.mask = nullptr;
    EXPECT_EQ(field(analyzeShot(in)), "mask");
    in = inputFor(shot);
    in.source.l2 = in.source.l1;
    EXPECT_EQ(field(analyzeShot(in)), "l2");
    const Cube wrong(kFrames - 1, kSize, kSize);
    in = inputFor(shot);
    in.reconstruction = &wrong;
    EXPECT_EQ(field(analyzeShot(in)), "reconstruction");
    in = inputFor(shot);
    in.frameInterval = 0;
    EXPECT_EQ(field(analyzeShot(in)), "frame_interval");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
