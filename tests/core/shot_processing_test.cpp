// The one shot-processing path (shot_processing.h) that the daemon and cup-bench share, held
// against the chain written out by hand from its parts (operator, solver, analysis), as both
// callers ran it before: the path must add policies, not change results. The frame is the
// fit's own forward model with sensor-like noise; the estimators are tested elsewhere.

#include <cup/core/cup_operator.h>
#include <cup/core/denoiser.h>
#include <cup/core/lightspring.h>
#include <cup/core/mask.h>
#include <cup/core/model_fit.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/shot_processing.h>
#include <cup/core/solver.h>
#include <cup/core/units.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <stop_token>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using units::fsToSeconds;
using units::psToSeconds;

constexpr std::size_t kSize = 64;
constexpr std::size_t kFrames = 16;
constexpr double kFrameInterval = 2e-12;
const ModelFitNoise kNoise{0.5, 1.5, 3.0};

struct Shot {
    LightSpringSource source{1, -1, psToSeconds(40), fsToSeconds(48)};
    double delay = fsToSeconds(30);
    Image mask;
    Image measurement;
};

Shot makeShot() {
    Shot s;
    s.mask = randomBinaryMask(kSize, kSize, 5, 0.5).value();
    LightSpringModelParameters p;
    p.deltaOmega = chirp(s.source.tau, s.source.tau0) * s.delay;
    p.phase = 0.3;
    p.pulseWidth = s.source.tau;
    p.beamRadius1 = p.beamRadius2 = defaultBeamRadius(kSize, 1, -1);
    p.amplitude1 = p.amplitude2 = 12;
    p.centreX = p.centreY = (kSize - 1) / 2.0;
    p.blurSigma = 0.6;
    Image clean = predictLightSpringMeasurement(p, s.mask, {kFrames, 1.0, kFrameInterval}, s.source).value();
    std::mt19937 rng(7);
    std::normal_distribution<double> unit(0.0, 1.0);
    s.measurement = Image(clean.height(), clean.width());
    for (std::size_t q = 0; q < clean.size(); ++q) {
        const double mean = std::max(0.0, static_cast<double>(clean.data()[q]));
        const double sd = std::sqrt(kNoise.gain * kNoise.excessNoiseFactor * mean +
                                    kNoise.gain * kNoise.gain * kNoise.readNoise * kNoise.readNoise);
        s.measurement.data()[q] = static_cast<float>(mean + sd * unit(rng));
    }
    return s;
}

ShotProcessingInput inputFor(const Shot& s) {
    ShotProcessingInput in;
    in.measurement = &s.measurement;
    in.calibrations.mask = &s.mask;
    in.calibrations.noise = kNoise;
    in.calibrations.psfSigmaPx = 0.6;
    in.source = s.source;
    in.commandedDelay = s.delay;
    in.frames = kFrames;
    in.frameInterval = kFrameInterval;
    in.reconstruction.algorithm = "admm-tv";
    EXPECT_TRUE(in.reconstruction.params.set("iterations", 20));
    EXPECT_TRUE(in.reconstruction.params.set("tv_weight", 0.05));
    in.fitThreads = 1;
    return in;
}

TEST(ShotProcessing, GivesWhatTheHandWrittenChainGives) {
    const Shot s = makeShot();
    const ShotProcessingInput in = inputFor(s);
    auto processed = processShot(in, {});
    ASSERT_TRUE(processed) << processed.error().message;
    ASSERT_TRUE(processed->reconstruction);
    ASSERT_TRUE(processed->analysis);

    // The chain as the daemon wrote it before: operator, solver from the normalised adjoint,
    // then both routes with the saturation left by a zero dark frame.
    auto op = CupOperator::create(s.mask, {kFrames, 1, ShearAxis::kRows}).value();
    SolverParams params = in.reconstruction.params;
    params.init = InitialEstimate::kNormalizedAdjoint;
    auto solver = makeSolver("admm-tv", params).value();
    Cube cube;
    auto report = solver->solve(op, s.measurement, cube);
    ASSERT_TRUE(report);
    ShotAnalysisInput analysis;
    analysis.measurement = &s.measurement;
    analysis.mask = &s.mask;
    analysis.reconstruction = &cube;
    analysis.source = s.source;
    analysis.commandedDelay = s.delay;
    analysis.frames = kFrames;
    analysis.frameInterval = kFrameInterval;
    analysis.noise = kNoise;
    analysis.psfSigmaPx = 0.6;
    analysis.saturationAdu = 65534.0;
    analysis.fitThreads = 1;
    auto byHand = analyzeShot(analysis).value();

    EXPECT_EQ(processed->reconstruction->report.iterations, report->iterations);
    EXPECT_NEAR(processed->reconstruction->report.residual, report->residual, 1e-6);
    ASSERT_EQ(processed->reconstruction->cube.size(), cube.size());
    double worst = 0;
    for (std::size_t k = 0; k < cube.size(); ++k) {
        worst = std::max(worst, std::abs(double(processed->reconstruction->cube.data()[k]) - cube.data()[k]));
    }
    EXPECT_LT(worst, 1e-3);
    EXPECT_EQ(processed->analysis->method, byHand.method);
    EXPECT_NEAR(processed->analysis->omegaDegPerPs, byHand.omegaDegPerPs,
                1e-6 * std::abs(byHand.omegaDegPerPs));
    EXPECT_NEAR(processed->analysis->omegaStderrDegPerPs, byHand.omegaStderrDegPerPs,
                1e-6 * byHand.omegaStderrDegPerPs);
    // Not asked for pnp-ffdnet: no σ-scale, but the shot's brightness is reported.
    EXPECT_FALSE(processed->reconstruction->sigmaScale);
    ASSERT_TRUE(processed->reconstruction->relativeNoise);
    EXPECT_GT(*processed->reconstruction->relativeNoise, 0);
}

TEST(ShotProcessing, ACancelledSolveEndsWithoutAnalysisAndSaysWhy) {
    const Shot s = makeShot();
    ShotProcessingInput in = inputFor(s);
    bool analysed = false;
    in.analysisBegins = [&] { analysed = true; };
    std::stop_source stop;
    stop.request_stop();
    SolveControl control;
    control.stop = stop.get_token();
    auto processed = processShot(in, control);
    ASSERT_TRUE(processed) << processed.error().message;
    ASSERT_TRUE(processed->interrupted);
    EXPECT_EQ(*processed->interrupted, SolveStatus::kCancelled);
    EXPECT_FALSE(processed->reconstruction);
    EXPECT_FALSE(processed->analysis);
    EXPECT_FALSE(analysed);
}

TEST(ShotProcessing, NothingAskedNothingDoneAndAnalysisNeedsTheReconstruction) {
    const Shot s = makeShot();
    ShotProcessingInput in = inputFor(s);
    in.reconstruct = false;
    in.analyze = false;
    auto nothing = processShot(in, {});
    ASSERT_TRUE(nothing);
    EXPECT_FALSE(nothing->reconstruction);
    EXPECT_FALSE(nothing->analysis);
    in.analyze = true;
    auto refused = processShot(in, {});
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(refused.error().message.find("reconstruct"), std::string::npos);
}

// A denoiser that counts its calls: the shared one must be the one every solve uses.
class CountingDenoiser final : public Denoiser {
public:
    std::string name() const override { return "counting"; }
    Status denoise(Cube&, float) override {
        ++calls;
        return ok();
    }
    void startSolve() override { ++solves; }
    int calls = 0;
    int solves = 0;
};

TEST(ShotProcessing, TheInjectedDenoiserServesEverySolve) {
    const Shot s = makeShot();
    ShotProcessingInput in = inputFor(s);
    in.analyze = false;
    in.reconstruction.algorithm = "pnp-admm";
    auto counting = std::make_shared<CountingDenoiser>();
    in.reconstruction.denoiser = counting;
    ASSERT_TRUE(processShot(in, {}));
    const int once = counting->calls;
    EXPECT_EQ(once, 20);  // one call per iteration
    ASSERT_TRUE(processShot(in, {}));
    EXPECT_EQ(counting->calls, 2 * once);
    EXPECT_EQ(counting->solves, 2);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
