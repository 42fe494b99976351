// The learned denoiser: C++ inference (OpenCV DNN, tiled) against PyTorch, tiling seams,
// model errors, and pnp-ffdnet against TV. The fixture comes from
//     /usr/bin/python3 scripts/train_denoiser/make_fixture.py
// (PyTorch with the committed model's weights over the whole 272×264 frame).
#include <cup/core/cnn_denoiser.h>
#include <cup/core/joint_tv_denoiser.h>
#include <cup/core/mask.h>
#include <cup/core/metrics.h>
#include <cup/core/sci_operator.h>
#include <cup/core/solver.h>
#include <cup/core/view_cycling_denoiser.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "test_paths.h"

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr std::size_t kFixtureHeight = 272;
constexpr std::size_t kFixtureWidth = 264;
constexpr float kFixtureSigma = 20.0f / 255.0f;
// What pnp-ffdnet must gain over the better TV solver on the small scene (measured: see below).
constexpr double kFfdnetMarginDb = 1.0;
// What joint_tv 0.1 must gain on a slowly moving scene (measured +1.25 dB: see below).
constexpr double kJointTvMarginDb = 0.75;

std::string fixturePath(const std::string& name) {
    return cup::test::sourceDir() + "/tests/core/fixtures/" + name;
}

std::vector<char> readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// An 8-bit fixture frame as values / 255.
Cube readU8Frame(const std::string& name) {
    const std::vector<char> bytes = readBytes(fixturePath(name));
    Cube cube(1, kFixtureHeight, kFixtureWidth);
    EXPECT_EQ(bytes.size(), cube.size()) << name;
    for (std::size_t k = 0; k < std::min(bytes.size(), cube.size()); ++k) {
        cube.data()[k] = static_cast<float>(static_cast<unsigned char>(bytes[k])) / 255.0f;
    }
    return cube;
}

std::unique_ptr<CnnDenoiser> loadModel(CnnDenoiserOptions options = {}) {
    auto model = CnnDenoiser::load(options);
    EXPECT_TRUE(model.hasValue()) << (model ? "" : model.error().describe());
    return model ? std::move(*model) : nullptr;
}

// A deterministic textured frame: smooth shading, edges, and per-pixel noise that is a
// function of the position (so a shifted frame holds exactly the shifted content).
float texture(long i, long j) {
    SplitMix64 hash(static_cast<std::uint64_t>(i) * 1000003u + static_cast<std::uint64_t>(j));
    const double smooth = 0.45 + 0.25 * std::sin(double(i) / 9.0) * std::cos(double(j) / 13.0);
    const double edges = ((i / 40 + j / 56) % 2 == 0) ? 0.2 : 0.0;
    return static_cast<float>(smooth + edges + 0.08 * (hash.uniform() - 0.5));
}

Cube texturedFrame(std::size_t h, std::size_t w, long di, long dj) {
    Cube x(1, h, w);
    for (std::size_t i = 0; i < h; ++i) {
        for (std::size_t j = 0; j < w; ++j) x.at(0, i, j) = texture(long(i) + di, long(j) + dj);
    }
    return x;
}

// The largest |a(i + di, j + dj) − b(i, j)| over pixels at least `border` from b's edges.
double shiftedDifference(const Cube& a, const Cube& b, std::size_t di, std::size_t dj,
                         std::size_t border) {
    double worst = 0;
    for (std::size_t i = border; i + border + di < b.height(); ++i) {
        for (std::size_t j = border; j + border + dj < b.width(); ++j) {
            worst = std::max(worst, double(std::fabs(a.at(0, i + di, j + dj) - b.at(0, i, j))));
        }
    }
    return worst;
}

TEST(CnnDenoiser, MatchesPyTorchOnAFrameLargerThanTheTile) {
    auto model = loadModel();
    ASSERT_NE(model, nullptr);
    Cube x = readU8Frame("ffdnet_input_272x264.u8");
    const std::vector<char> expected = readBytes(fixturePath("ffdnet_output_272x264.f32"));
    ASSERT_EQ(expected.size(), x.size() * sizeof(float));
    ASSERT_TRUE(model->denoise(x, kFixtureSigma).hasValue());
    double worst = 0, change = 0;
    const Cube noisy = readU8Frame("ffdnet_input_272x264.u8");
    for (std::size_t k = 0; k < x.size(); ++k) {
        float want;
        std::memcpy(&want, expected.data() + k * sizeof(float), sizeof(float));
        worst = std::max(worst, double(std::fabs(x.data()[k] - want)));
        change = std::max(change, double(std::fabs(noisy.data()[k] - want)));
    }
    EXPECT_LE(worst, 1e-4);
    // The comparison means something: the network changed the frame far more than that.
    EXPECT_GT(change, 0.05);
}

TEST(CnnDenoiser, TilingLeavesNoSeams) {
    // A 600×520 frame needs 3×3 tiles; the same content shifted by an even offset puts the
    // seams elsewhere, so seam errors show as a difference between the two results.
    auto model = loadModel();
    ASSERT_NE(model, nullptr);
    Cube a = texturedFrame(600, 520, 0, 0);
    Cube b = texturedFrame(600, 520, 34, 58);
    ASSERT_TRUE(model->denoise(a, 0.05f).hasValue());
    ASSERT_TRUE(model->denoise(b, 0.05f).hasValue());
    EXPECT_LE(shiftedDifference(a, b, 34, 58, 24), 1e-4);

    // Tiles that only abut (512 = 2 × 256, no overlap) leave seams, and the same check sees
    // them: it can fail.
    CnnDenoiserOptions seamy;
    seamy.overlap = 0;
    auto naive = loadModel(seamy);
    ASSERT_NE(naive, nullptr);
    Cube c = texturedFrame(512, 512, 0, 0);
    Cube d = texturedFrame(512, 512, 34, 58);
    ASSERT_TRUE(naive->denoise(c, 0.05f).hasValue());
    ASSERT_TRUE(naive->denoise(d, 0.05f).hasValue());
    EXPECT_GT(shiftedDifference(c, d, 34, 58, 24), 1e-3);
}

TEST(CnnDenoiser, DenoisesFramesSmallerThanTheTileAndOddSizes) {
    auto model = loadModel();
    ASSERT_NE(model, nullptr);
    const std::size_t h = 37, w = 51, frames = 3;
    Cube clean(frames, h, w), noisy(frames, h, w);
    SplitMix64 rng(11);
    for (std::size_t b = 0; b < frames; ++b) {
        for (std::size_t i = 0; i < h; ++i) {
            for (std::size_t j = 0; j < w; ++j) {
                const float v = 0.3f + 0.4f * float((i + 3 * b) / 12 % 2) +
                                0.1f * float(std::sin(double(j) / 6.0));
                clean.at(b, i, j) = v;
                // Box–Muller: Gaussian noise of σ = 0.1.
                const double u1 = std::max(rng.uniform(), 1e-12), u2 = rng.uniform();
                noisy.at(b, i, j) = v + static_cast<float>(0.1 * std::sqrt(-2 * std::log(u1)) *
                                                           std::cos(6.283185307179586 * u2));
            }
        }
    }
    Cube x = noisy;
    ASSERT_TRUE(model->denoise(x, 0.1f).hasValue());
    ASSERT_EQ(x.shape().height, h);
    const double before = *meanFramePsnr(clean, noisy, 1.0);
    const double after = *meanFramePsnr(clean, x, 1.0);
    EXPECT_GT(after, before + 4.0) << "noisy " << before << " dB, denoised " << after << " dB";
}

TEST(CnnDenoiser, RejectsABadNoiseLevel) {
    auto model = loadModel();
    ASSERT_NE(model, nullptr);
    Cube x(1, 8, 8);
    auto r = model->denoise(x, std::nanf(""));
    ASSERT_FALSE(r.hasValue());
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(r.error().describe().find("sigma"), std::string::npos);
}

TEST(CnnDenoiser, MissingModelNamesTheFileAndTheRecipe) {
    CnnDenoiserOptions options;
    options.model = "/nonexistent/cupd-models/ffdnet-gray.onnx";
    auto model = CnnDenoiser::load(options);
    ASSERT_FALSE(model.hasValue());
    EXPECT_EQ(model.error().code, ErrorCode::kNotFound);
    EXPECT_NE(model.error().message.find(options.model.string()), std::string::npos);
    EXPECT_NE(model.error().message.find("scripts/train_denoiser/train.py"), std::string::npos);
}

TEST(CnnDenoiser, UnreadableModelIsAClearError) {
    const auto path = std::filesystem::temp_directory_path() /
                      ("cup-cnn-test-" + std::to_string(::getpid()) + ".onnx");
    {
        std::ofstream out(path, std::ios::binary);
        out << "this is not an ONNX protobuf";
    }
    CnnDenoiserOptions options;
    options.model = path;
    auto model = CnnDenoiser::load(options);
    std::filesystem::remove(path);
    ASSERT_FALSE(model.hasValue());
    EXPECT_EQ(model.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(model.error().message.find(path.string()), std::string::npos);
    EXPECT_NE(model.error().message.find("train.py"), std::string::npos);
}

// Sets an environment variable for one scope.
class ScopedEnv {
public:
    ScopedEnv(const char* name, const char* value) : name_(name) {
        if (const char* old = std::getenv(name)) old_ = old;
        ::setenv(name, value, 1);
    }
    ~ScopedEnv() {
        if (old_) {
            ::setenv(name_, old_->c_str(), 1);
        } else {
            ::unsetenv(name_);
        }
    }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

private:
    const char* name_;
    std::optional<std::string> old_;
};

TEST(PnpFfdnet, WithoutTheModelTheRegistrySaysSoAndTvStillWorks) {
    ScopedEnv env("CUP_FFDNET_MODEL", "/nonexistent/elsewhere.onnx");
    EXPECT_EQ(defaultCnnModelPath(), std::filesystem::path("/nonexistent/elsewhere.onnx"));
    auto cnn = makeSolver("pnp-ffdnet", SolverParams{});
    ASSERT_FALSE(cnn.hasValue());
    EXPECT_EQ(cnn.error().code, ErrorCode::kNotFound);
    EXPECT_NE(cnn.error().message.find("/nonexistent/elsewhere.onnx"), std::string::npos);
    EXPECT_TRUE(makeSolver("gap-tv", SolverParams{}).hasValue());
    EXPECT_TRUE(makeSolver("admm-tv", SolverParams{}).hasValue());
}

// A small SCI scene: 8 frames of 128×128 cut from the camera fixture (an image the model
// never saw in training), the view moving 3 rows and 2 columns per frame, random masks.
struct SciScene {
    Cube truth;
    Cube masks;
};

SciScene movingCameraScene(std::size_t rowStep = 3, std::size_t columnStep = 2) {
    const Cube clean = readU8Frame("ffdnet_clean_272x264.u8");
    const std::size_t frames = 8, size = 128;
    SciScene s{Cube(frames, size, size), Cube(frames, size, size)};
    for (std::size_t b = 0; b < frames; ++b) {
        auto mask = randomBinaryMask(size, size, 100 + b);
        EXPECT_TRUE(mask.hasValue());
        for (std::size_t i = 0; i < size; ++i) {
            for (std::size_t j = 0; j < size; ++j) {
                s.truth.at(b, i, j) = clean.at(0, 60 + i + rowStep * b, 40 + j + columnStep * b);
                s.masks.at(b, i, j) = mask->data()[i * size + j];
            }
        }
    }
    return s;
}

// The small scene, its operator and its measurement, for tests that compare solvers on it.
struct MeasuredScene {
    Cube truth;
    SciOperator op;
    Image y;
};

MeasuredScene measuredCameraScene(std::size_t rowStep = 3, std::size_t columnStep = 2) {
    SciScene scene = movingCameraScene(rowStep, columnStep);
    auto op = SciOperator::create(scene.masks);
    EXPECT_TRUE(op.hasValue());
    Image y = op->makeMeasurement();
    op->forward(scene.truth, y);
    return {std::move(scene.truth), std::move(*op), std::move(y)};
}

double reconstructPsnr(const std::string& algorithm, const MeasuredScene& scene,
                       double jointTv = 0.0) {
    SolverParams params;  // the SCI benchmark's settings (cup-bench sci)
    params.iterations = 40;
    params.jointTv = jointTv;
    params.accelerate = true;
    params.normalize = false;
    params.nonnegative = false;
    auto solver = makeSolver(algorithm, params);
    EXPECT_TRUE(solver.hasValue()) << (solver ? "" : solver.error().describe());
    if (!solver) return 0;
    Cube x;
    auto report = (*solver)->solve(scene.op, scene.y, x);
    EXPECT_TRUE(report.hasValue());
    EXPECT_EQ(report->status, SolveStatus::kCompleted);
    return *meanFramePsnr(scene.truth, x, 1.0);
}

// The scene is the camera image, held out of training; the masks are not the benchmark's.
TEST(PnpFfdnet, BeatsTvOnASmallSciScene) {
    const MeasuredScene scene = measuredCameraScene();
    const double gapTv = reconstructPsnr("gap-tv", scene);
    const double admmTv = reconstructPsnr("admm-tv", scene);
    const double ffdnet = reconstructPsnr("pnp-ffdnet", scene);
    std::printf("gap-tv %.2f dB, admm-tv %.2f dB, pnp-ffdnet %.2f dB\n", gapTv, admmTv, ffdnet);
    EXPECT_GT(ffdnet, std::max(gapTv, admmTv) + kFfdnetMarginDb);
}

// The temporal prior where a video's frames are nearly the same: the view moving 1 row and 1
// column per frame. Measured: pnp-ffdnet 24.80 dB, with joint_tv 0.1 26.05 (gap-tv 22.72). At
// 3 rows and 2 columns per frame (the scene above) it gains nothing (26.27 → 26.08), and the
// benchmark's choice of 0.1 was made on held-out clips (README, "Learned denoiser").
TEST(PnpFfdnet, SlowJointTvGainsWhereFramesChangeSlowly) {
    const MeasuredScene scene = measuredCameraScene(1, 1);
    const double alone = reconstructPsnr("pnp-ffdnet", scene);
    const double joint = reconstructPsnr("pnp-ffdnet", scene, 0.1);
    std::printf("pnp-ffdnet %.2f dB, with joint_tv 0.1 %.2f dB\n", alone, joint);
    EXPECT_GT(joint, alone + kJointTvMarginDb);
}

Cube solveWith(const std::string& algorithm, const SolverParams& params,
                const MeasurementOperator& op, const Image& y, std::unique_ptr<Denoiser> denoiser) {
    auto solver = makeSolver(algorithm, params, std::move(denoiser));
    EXPECT_TRUE(solver.hasValue()) << (solver ? "" : solver.error().describe());
    Cube x;
    if (solver) {
        EXPECT_TRUE((*solver)->solve(op, y, x).hasValue());
    }
    return x;
}

Cube solveWithModel(const std::string& algorithm, const SolverParams& params,
                    const MeasurementOperator& op, const Image& y) {
    return solveWith(algorithm, params, op, y, loadModel());
}

std::unique_ptr<Denoiser> cyclingModel() {
    return std::make_unique<ViewCyclingDenoiser>(loadModel());
}

double maxAbsDifference(const Cube& a, const Cube& b) {
    EXPECT_EQ(a.size(), b.size());
    double worst = 0;
    for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k) {
        worst = std::max(worst, double(std::fabs(a.data()[k] - b.data()[k])));
    }
    return worst;
}

// sigma_scale multiplies the default schedule: pnp-ffdnet at scale 2 is pnp-admm with the same
// (view-cycled) model and the schedule 100, 50, 24, 12 (of 255) written out, and differs from
// scale 1.
TEST(PnpFfdnet, SigmaScaleMultipliesTheDefaultSchedule) {
    SolverParams params;
    params.iterations = 8;
    params.normalize = false;
    params.nonnegative = false;
    SolverParams scaled = params;
    ASSERT_TRUE(scaled.set("sigma_scale", 2.0).hasValue());
    SolverParams written = params;
    ASSERT_TRUE(written
                    .setSigmaSchedule({100.0 / 255, 100.0 / 255, 50.0 / 255, 50.0 / 255,
                                       24.0 / 255, 24.0 / 255, 12.0 / 255, 12.0 / 255})
                    .hasValue());
    written.averageLast = 2;  // the final stage's 2 iterations, as pnp-ffdnet averages them
    const MeasuredScene s = measuredCameraScene();
    const Cube byScale = solveWithModel("pnp-ffdnet", scaled, s.op, s.y);
    EXPECT_LE(maxAbsDifference(byScale, solveWith("pnp-admm", written, s.op, s.y, cyclingModel())),
              1e-6);
    EXPECT_GT(maxAbsDifference(byScale, solveWithModel("pnp-ffdnet", params, s.op, s.y)), 1e-3);
}

// pnp-ffdnet cycles its model through the dihedral views: it is pnp-admm with the model in a
// ViewCyclingDenoiser, averaging its final stage's estimates; each solve restarts the cycle (a
// second solve repeats the first), and cycle_views = 0 is pnp-admm with the bare model and no
// average.
TEST(PnpFfdnet, CyclesTheModelsViewsAndRestartsTheCycleEachSolve) {
    SolverParams params;
    params.iterations = 6;
    params.normalize = false;
    params.nonnegative = false;
    ASSERT_TRUE(params.setSigmaSchedule({50.0 / 255, 25.0 / 255, 12.0 / 255}).hasValue());
    const MeasuredScene s = measuredCameraScene();

    auto solver = makeSolver("pnp-ffdnet", params);
    ASSERT_TRUE(solver.hasValue()) << (solver ? "" : solver.error().describe());
    Cube first, second;
    ASSERT_TRUE((*solver)->solve(s.op, s.y, first).hasValue());
    ASSERT_TRUE((*solver)->solve(s.op, s.y, second).hasValue());
    EXPECT_EQ(maxAbsDifference(first, second), 0.0);
    SolverParams averaged = params;
    averaged.averageLast = 4;  // the final stage (σ 12/255) is 4 iterations, under one cycle
    EXPECT_LE(maxAbsDifference(first, solveWith("pnp-admm", averaged, s.op, s.y, cyclingModel())),
              1e-6);

    SolverParams fixed = params;
    ASSERT_TRUE(fixed.set("cycle_views", 0).hasValue());
    const Cube oneView = solveWithModel("pnp-ffdnet", fixed, s.op, s.y);
    EXPECT_LE(maxAbsDifference(oneView, solveWithModel("pnp-admm", params, s.op, s.y)), 1e-6);
    EXPECT_GT(maxAbsDifference(oneView, first), 1e-3);
}

// A final stage longer than a cycle of views: pnp-ffdnet averages the last 8 estimates, one
// per view, not the whole stage.
TEST(PnpFfdnet, AveragesOneCycleOfViewsOfALongFinalStage) {
    SolverParams params;
    params.iterations = 10;
    params.normalize = false;
    params.nonnegative = false;
    ASSERT_TRUE(params.setSigmaSchedule({50.0 / 255, 12.0 / 255}).hasValue());
    const MeasuredScene s = measuredCameraScene();
    const Cube ffdnet = solveWithModel("pnp-ffdnet", params, s.op, s.y);
    SolverParams oneCycle = params;
    oneCycle.averageLast = kDihedralViews;
    EXPECT_LE(maxAbsDifference(ffdnet, solveWith("pnp-admm", oneCycle, s.op, s.y, cyclingModel())),
              1e-6);
    SolverParams wholeStage = params;
    wholeStage.averageLast = 9;
    EXPECT_GT(maxAbsDifference(ffdnet, solveWith("pnp-admm", wholeStage, s.op, s.y, cyclingModel())),
              1e-4);
}

// joint_tv puts a 3-D TV step after each call of the view-cycled model: pnp-ffdnet is then
// pnp-admm with JointTvDenoiser around that model (TV iterations from tv_iterations), averaging
// as before, and joint_tv = 0 leaves the CNN alone.
TEST(PnpFfdnet, JointTvIsPnpAdmmWithTheCycledModelThenVolumeTv) {
    SolverParams params;
    params.iterations = 6;
    params.tvIterations = 3;
    params.normalize = false;
    params.nonnegative = false;
    ASSERT_TRUE(params.setSigmaSchedule({50.0 / 255, 25.0 / 255, 12.0 / 255}).hasValue());
    const MeasuredScene s = measuredCameraScene();
    SolverParams joint = params;
    ASSERT_TRUE(joint.set("joint_tv", 0.2).hasValue());
    const Cube withTv = solveWithModel("pnp-ffdnet", joint, s.op, s.y);

    SolverParams averaged = params;
    averaged.averageLast = 4;
    EXPECT_LE(maxAbsDifference(withTv, solveWith("pnp-admm", averaged, s.op, s.y,
                                                 std::make_unique<JointTvDenoiser>(
                                                     cyclingModel(), 0.2, params.tvIterations))),
              1e-6);
    EXPECT_GT(maxAbsDifference(withTv, solveWithModel("pnp-ffdnet", params, s.op, s.y)), 1e-3);
}

TEST(PnpFfdnet, JointTvMustBeARatioFromZeroToTen) {
    SolverParams params;
    for (double bad : {-0.1, std::nan(""), 10.5}) {
        auto status = params.set("joint_tv", bad);
        ASSERT_FALSE(status.hasValue()) << bad;
        EXPECT_NE(status.error().describe().find("joint_tv"), std::string::npos);
    }
    EXPECT_EQ(params.jointTv, 0.0);
    params.jointTv = -1;
    EXPECT_FALSE(params.validate().hasValue());
    EXPECT_TRUE(params.set("joint_tv", 0.0).hasValue());
}

TEST(PnpFfdnet, SigmaScaleMustBePositive) {
    SolverParams params;
    for (double bad : {0.0, -1.0, std::nan(""), 1e9}) {
        auto status = params.set("sigma_scale", bad);
        ASSERT_FALSE(status.hasValue()) << bad;
        EXPECT_NE(status.error().describe().find("sigma_scale"), std::string::npos);
    }
    EXPECT_EQ(params.sigmaScale, 1.0);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
