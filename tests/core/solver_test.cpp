#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <cup/core/cup_operator.h>
#include <cup/core/lightspring.h>
#include <cup/core/mask.h>
#include <cup/core/metrics.h>
#include <cup/core/sci_operator.h>
#include <cup/core/solver.h>
#include <cup/core/units.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// A denoiser that changes nothing: isolates the solvers' data-consistency steps.
class IdentityDenoiser final : public Denoiser {
public:
    std::string name() const override { return "identity"; }
    Status denoise(Cube&, float strength) override {
        strengths.push_back(strength);
        return ok();
    }
    std::vector<float> strengths;
};

struct Scene {
    Cube truth;
    CupOperator op;
    Image y;
};

Scene makeScene(std::size_t size = 48, std::size_t frames = 12) {
    SceneGeometry g;
    g.height = g.width = size;
    g.frames = frames;
    g.frameInterval = units::psToSeconds(4);
    g.phase = 0.3;
    Cube truth = *renderLightSpring({1, -1}, units::fsToSeconds(60), g);
    const float peak = *std::max_element(truth.data(), truth.data() + truth.size());
    for (std::size_t k = 0; k < truth.size(); ++k) truth.data()[k] /= peak;
    auto op = CupOperator::create(*randomBinaryMask(size, size, 1), {frames, 1, ShearAxis::kRows});
    Image y = op->makeMeasurement();
    op->forward(truth, y);
    return {std::move(truth), std::move(*op), std::move(y)};
}

// A control that asks `source` to stop once `iterations` iterations are done.
SolveControl stopAfter(std::stop_source& source, int iterations) {
    SolveControl control;
    control.stop = source.get_token();
    control.progress = [&source, iterations](const Progress& pr) {
        if (pr.iteration == iterations) source.request_stop();
    };
    return control;
}

TEST(Solver, OneGapStepWithIdentityDenoiserIsTheExactProjection) {
    Scene s = makeScene(16, 5);
    SolverParams p;
    p.iterations = 1;
    p.accelerate = false;
    p.nonnegative = false;
    p.normalize = false;
    p.init = InitialEstimate::kAdjoint;
    auto solver = makeSolver("pnp-gap", p, std::make_unique<IdentityDenoiser>());
    ASSERT_TRUE(solver);
    Cube x;
    auto report = (*solver)->solve(s.op, s.y, x);
    ASSERT_TRUE(report);
    EXPECT_LT(report->residual, 1e-5);  // A x = y after one projection
    // Independently: x0 = Aᵀy, x1 = x0 + Aᵀ((y − A x0)/diag), element by element.
    const std::size_t H = 16, W = 16, B = 5;
    for (std::size_t t = 0; t < B; ++t) {
        for (std::size_t i = 0; i < H; ++i) {
            for (std::size_t j = 0; j < W; ++j) {
                const float m = s.op.mask().at(i, j);
                const std::size_t r = i + t;
                double ax0 = 0, diag = 0;
                for (std::size_t u = 0; u < B; ++u) {
                    if (r < u || r - u >= H) continue;
                    const float mu = s.op.mask().at(r - u, j);
                    ax0 += mu * mu * s.y.at(r, j);
                    diag += mu * mu;
                }
                const double expected =
                    m * s.y.at(r, j) + (diag > 0 ? m * (s.y.at(r, j) - ax0) / diag : 0.0);
                ASSERT_NEAR(x.at(t, i, j), expected, 1e-5) << t << "," << i << "," << j;
            }
        }
    }
}

TEST(Solver, TvSolversReconstructALightSpring) {
    Scene s = makeScene();
    for (const std::string name : {"gap-tv", "admm-tv"}) {
        SolverParams p;
        p.iterations = 60;
        p.tvWeight = 0.05;
        p.init = InitialEstimate::kNormalizedAdjoint;
        auto solver = makeSolver(name, p);
        ASSERT_TRUE(solver) << name;
        Cube x;
        std::vector<double> residuals;
        SolveControl control;
        control.progress = [&](const Progress& pr) { residuals.push_back(pr.residual); };
        auto report = (*solver)->solve(s.op, s.y, x, control);
        ASSERT_TRUE(report) << name;
        EXPECT_EQ(report->status, SolveStatus::kCompleted);
        EXPECT_EQ(report->iterations, 60);
        ASSERT_EQ(residuals.size(), 60u);
        // x0 = Aᵀ(y/diag) fits the data exactly (A Aᵀ is diagonal); TV then trades a small
        // residual for a plausible cube.
        EXPECT_LT(report->residual, 0.05) << name;
        EXPECT_NEAR(residuals.back(), report->residual, name == "admm-tv" ? 1e-4 : 5e-3) << name;

        Cube x0 = s.op.makeCube();
        s.op.adjoint(s.y, x0);
        const double psnr = *meanFramePsnr(s.truth, x, 1.0);
        EXPECT_GT(psnr, 25.0) << name;
        EXPECT_GT(psnr, *meanFramePsnr(s.truth, x0, 1.0) + 15.0) << name;
        EXPECT_GT(report->denoiserSeconds, 0.0);
        EXPECT_GT(report->operatorSeconds, 0.0);
        EXPECT_GE(report->seconds, report->denoiserSeconds + report->operatorSeconds);
    }
}

TEST(Solver, StopTokenCancelsWithinOneIteration) {
    Scene s = makeScene(24, 6);
    SolverParams p;
    p.iterations = 50;
    auto solver = makeSolver("gap-tv", p);
    ASSERT_TRUE(solver);
    std::stop_source source;
    Cube x;
    auto report = (*solver)->solve(s.op, s.y, x, stopAfter(source, 3));
    ASSERT_TRUE(report);
    EXPECT_EQ(report->status, SolveStatus::kCancelled);
    EXPECT_EQ(report->iterations, 3);
}

TEST(Solver, PnpFollowsTheSigmaSchedule) {
    Scene s = makeScene(16, 4);
    SolverParams p;
    p.iterations = 5;
    ASSERT_TRUE(p.setSigmaSchedule({0.5, 0.25, 0.125}));
    auto denoiser = std::make_unique<IdentityDenoiser>();
    IdentityDenoiser* seen = denoiser.get();
    auto solver = makeSolver("pnp-admm", p, std::move(denoiser));
    ASSERT_TRUE(solver);
    Cube x;
    ASSERT_TRUE((*solver)->solve(s.op, s.y, x));
    EXPECT_EQ(seen->strengths, (std::vector<float>{0.5f, 0.25f, 0.125f, 0.125f, 0.125f}));
}

// averageLast = 4 returns the mean of the estimates after iterations 7–10, each of which is
// what a solve of that many iterations returns (the schedule does not depend on the count).
TEST(Solver, AveragingTheLastEstimatesGivesTheMeanOfShorterSolves) {
    Scene s = makeScene(24, 6);
    for (const std::string name : {"pnp-gap", "pnp-admm"}) {
        SolverParams p;
        ASSERT_TRUE(p.setSigmaSchedule({0.4, 0.2, 0.1}));
        Cube expected;
        constexpr int kLast = 4;
        for (int iterations = 10 - kLast + 1; iterations <= 10; ++iterations) {
            p.iterations = iterations;
            Cube x;
            ASSERT_TRUE((*makeSolver(name, p))->solve(s.op, s.y, x));
            if (expected.size() == 0) expected = Cube(x.shape());
            for (std::size_t k = 0; k < x.size(); ++k) expected.data()[k] += x.data()[k] / kLast;
        }
        p.averageLast = kLast;
        Cube averaged;
        auto report = (*makeSolver(name, p))->solve(s.op, s.y, averaged);
        ASSERT_TRUE(report);
        double worst = 0, spread = 0;
        Cube last;
        p.averageLast = 0;
        ASSERT_TRUE((*makeSolver(name, p))->solve(s.op, s.y, last));
        for (std::size_t k = 0; k < averaged.size(); ++k) {
            worst = std::max(worst, double(std::fabs(averaged.data()[k] - expected.data()[k])));
            spread = std::max(spread, double(std::fabs(last.data()[k] - expected.data()[k])));
        }
        EXPECT_LE(worst, 1e-5) << name;
        EXPECT_GT(spread, 1e-3) << name << ": the last estimates are too alike to tell";

        // The reported residual is the returned (averaged) estimate's.
        Image ax = s.op.makeMeasurement();
        s.op.forward(averaged, ax);
        double r2 = 0, y2 = 0;
        for (std::size_t k = 0; k < ax.size(); ++k) {
            r2 += double(s.y.data()[k] - ax.data()[k]) * (s.y.data()[k] - ax.data()[k]);
            y2 += double(s.y.data()[k]) * s.y.data()[k];
        }
        EXPECT_NEAR(report->residual, std::sqrt(r2 / y2), 1e-5) << name;
    }
}

// A solve stopped inside the window keeps its last estimate: a mean of part of the window
// would be a different estimator for each stopping point.
TEST(Solver, ACancelledSolveIsNotAveraged) {
    Scene s = makeScene(24, 6);
    SolverParams p;
    p.iterations = 10;
    p.averageLast = 4;
    std::stop_source source;
    Cube stopped;
    auto report = (*makeSolver("pnp-admm", p))->solve(s.op, s.y, stopped, stopAfter(source, 8));
    ASSERT_TRUE(report);
    ASSERT_EQ(report->status, SolveStatus::kCancelled);
    ASSERT_EQ(report->iterations, 8);
    SolverParams eight = p;
    eight.iterations = 8;
    eight.averageLast = 0;
    Cube plain;
    ASSERT_TRUE((*makeSolver("pnp-admm", eight))->solve(s.op, s.y, plain));
    for (std::size_t k = 0; k < plain.size(); ++k) ASSERT_EQ(stopped.data()[k], plain.data()[k]);
}

TEST(Solver, AdmmWithIdentityDenoiserConvergesToTheData) {
    Scene s = makeScene(16, 4);
    SolverParams p;
    p.iterations = 30;
    p.rho = 1e-3;
    p.nonnegative = false;
    auto solver = makeSolver("pnp-admm", p, std::make_unique<IdentityDenoiser>());
    Cube x;
    auto report = (*solver)->solve(s.op, s.y, x);
    ASSERT_TRUE(report);
    EXPECT_LT(report->residual, 1e-3);
}

TEST(Solver, ResultDoesNotDependOnThePhotonScale) {
    // normalize: the TV weight acts on data scaled to peak 1, so 1000× the light gives 1000×
    // the same cube.
    Scene s = makeScene(24, 6);
    SolverParams p;
    p.iterations = 10;
    p.init = InitialEstimate::kNormalizedAdjoint;
    Image bright = s.y;
    for (std::size_t k = 0; k < bright.size(); ++k) bright.data()[k] *= 1000.0f;
    Cube a, b;
    ASSERT_TRUE((*makeSolver("gap-tv", p))->solve(s.op, s.y, a));
    ASSERT_TRUE((*makeSolver("gap-tv", p))->solve(s.op, bright, b));
    for (std::size_t k = 0; k < a.size(); k += 17) {
        ASSERT_NEAR(b.data()[k], 1000.0f * a.data()[k], 1e-3f * 1000.0f);
    }
}

TEST(Solver, BadInputIsAnError) {
    Scene s = makeScene(16, 4);
    SolverParams p;
    auto unknown = makeSolver("magic", p);
    ASSERT_FALSE(unknown);
    EXPECT_NE(unknown.error().message.find("gap-tv"), std::string::npos);

    Image nan = s.y;
    nan.at(3, 2) = std::numeric_limits<float>::quiet_NaN();
    Cube x;
    auto r = (*makeSolver("gap-tv", p))->solve(s.op, nan, x);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(r.error().message.find("row 3"), std::string::npos);

    Image wrong(5, 5);
    EXPECT_FALSE((*makeSolver("gap-tv", p))->solve(s.op, wrong, x));

    SolverParams bad;
    EXPECT_FALSE(bad.set("iterations", 0));
    EXPECT_FALSE(bad.set("iterations", 2.5));
    EXPECT_FALSE(bad.set("tv_weight", -1));
    EXPECT_FALSE(bad.set("rho", std::numeric_limits<double>::infinity()));
    auto unknownParam = bad.set("gamma", 1);
    ASSERT_FALSE(unknownParam);
    EXPECT_NE(unknownParam.error().message.find("gamma"), std::string::npos);
    EXPECT_FALSE(bad.setSigmaSchedule({0.1, std::nan("")}));
    SolverParams negativeWindow;
    negativeWindow.averageLast = -1;
    auto window = makeSolver("pnp-admm", negativeWindow);
    ASSERT_FALSE(window);
    EXPECT_NE(window.error().describe().find("average_last"), std::string::npos);
}

TEST(Solver, SciGeometryRunsThroughTheSameSolvers) {
    // 4 frames with their own masks, a smooth moving blob: GAP-TV must beat Aᵀy by far.
    const std::size_t B = 4, H = 32, W = 32;
    Cube truth(B, H, W), masks(B, H, W);
    for (std::size_t t = 0; t < B; ++t) {
        auto m = randomBinaryMask(H, W, 10 + t);
        std::copy_n(m->data(), m->size(), masks.frame(t));
        for (std::size_t i = 0; i < H; ++i) {
            for (std::size_t j = 0; j < W; ++j) {
                const double di = double(i) - 12 - 2.0 * double(t), dj = double(j) - 16;
                truth.at(t, i, j) = static_cast<float>(std::exp(-(di * di + dj * dj) / 40.0));
            }
        }
    }
    auto op = SciOperator::create(masks);
    ASSERT_TRUE(op);
    Image y = op->makeMeasurement();
    op->forward(truth, y);
    SolverParams p;
    p.iterations = 40;
    p.tvWeight = 0.02;
    Cube x;
    auto report = (*makeSolver("gap-tv", p))->solve(*op, y, x);
    ASSERT_TRUE(report);
    EXPECT_GT(*meanFramePsnr(truth, x, 1.0), 28.0);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
