// TvDenoiser against (1) a plain double-precision transcription of scikit-image 0.19.3's
// _denoise_tv_chambolle_nd written here, (2) values from scikit-image itself, in
// tests/core/fixtures/tv_fixture.txt, made from the checkout's root with
//     /usr/bin/python3 tests/core/fixtures/make_tv_fixture.py > tests/core/fixtures/tv_fixture.txt
// and (3) properties a TV denoiser must have.

#include <cup/core/tv_denoiser.h>
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "test_paths.h"

namespace {
namespace CUP_TEST_FILE_SCOPE {

using cup::ErrorCode;
using cup::core::Cube;
using cup::core::CubeShape;
using cup::core::TvDenoiser;
using cup::core::TvMode;
using cup::core::TvOptions;

struct ReferenceResult {
    std::vector<std::vector<double>> outAt;  // `out` of every iteration that ran
    int stoppedAt = -1;  // the iteration whose energy test stopped the loop, or -1

    // What skimage returns for max_num_iter = n ≤ the maxIterations of the run: the loop for n
    // is a prefix of the loop that ran.
    const std::vector<double>& resultFor(int n) const {
        const int last = stoppedAt >= 0 ? std::min(n - 1, stoppedAt) : n - 1;
        return outAt[static_cast<std::size_t>(last)];
    }
    bool stoppedEarlyFor(int n) const { return stoppedAt >= 0 && stoppedAt < n - 1; }
};

// skimage's loop, one statement at a time, over an n-D array (row-major, dims outermost first).
ReferenceResult referenceChambolle(const std::vector<double>& image,
                                   const std::vector<std::size_t>& dims, double weight,
                                   double eps, int maxIterations) {
    const std::size_t ndim = dims.size();
    const std::size_t size = image.size();
    std::vector<std::size_t> stride(ndim, 1);
    for (std::size_t ax = ndim - 1; ax > 0; --ax) stride[ax - 1] = stride[ax] * dims[ax];
    auto coord = [&](std::size_t k, std::size_t ax) { return k / stride[ax] % dims[ax]; };

    std::vector<std::vector<double>> p(ndim, std::vector<double>(size, 0.0));
    std::vector<std::vector<double>> g(ndim, std::vector<double>(size, 0.0));
    std::vector<double> d(size, 0.0);
    std::vector<double> norm(size, 0.0);
    ReferenceResult result;
    std::vector<double> out(size);
    double energyInitial = 0.0;
    double energyPrevious = 0.0;
    for (int i = 0; i < maxIterations; ++i) {
        if (i > 0) {
            for (std::size_t k = 0; k < size; ++k) {
                double sum = 0.0;
                for (std::size_t ax = 0; ax < ndim; ++ax) sum += p[ax][k];
                d[k] = -sum;
            }
            for (std::size_t ax = 0; ax < ndim; ++ax) {
                for (std::size_t k = 0; k < size; ++k) {
                    if (coord(k, ax) >= 1) d[k] += p[ax][k - stride[ax]];
                }
            }
        }
        for (std::size_t k = 0; k < size; ++k) out[k] = image[k] + d[k];
        result.outAt.push_back(out);
        double energy = 0.0;
        for (double v : d) energy += v * v;
        for (std::size_t ax = 0; ax < ndim; ++ax) {
            for (std::size_t k = 0; k < size; ++k) {
                g[ax][k] = coord(k, ax) + 1 < dims[ax]
                               ? out[k + stride[ax]] - out[k]
                               : 0.0;
            }
        }
        double normSum = 0.0;
        for (std::size_t k = 0; k < size; ++k) {
            double sq = 0.0;
            for (std::size_t ax = 0; ax < ndim; ++ax) sq += g[ax][k] * g[ax][k];
            norm[k] = std::sqrt(sq);
            normSum += norm[k];
        }
        energy += weight * normSum;
        const double tau = 1.0 / (2.0 * static_cast<double>(ndim));
        for (std::size_t ax = 0; ax < ndim; ++ax) {
            for (std::size_t k = 0; k < size; ++k) {
                p[ax][k] = (p[ax][k] - tau * g[ax][k]) / (1.0 + norm[k] * tau / weight);
            }
        }
        energy /= static_cast<double>(size);
        if (i == 0) {
            energyInitial = energy;
            energyPrevious = energy;
        } else if (std::abs(energyPrevious - energy) < eps * energyInitial) {
            result.stoppedAt = i;
            break;
        } else {
            energyPrevious = energy;
        }
    }
    return result;
}

// The reference on a cube: per frame, or the cube as one volume.
std::vector<ReferenceResult> referenceOnCube(const Cube& x, TvMode mode, double weight,
                                             double eps, int maxIterations) {
    std::vector<ReferenceResult> runs;
    auto run = [&](const float* data, const std::vector<std::size_t>& dims) {
        std::size_t count = 1;
        for (std::size_t n : dims) count *= n;
        const std::vector<double> image(data, data + count);
        runs.push_back(referenceChambolle(image, dims, weight, eps, maxIterations));
    };
    if (mode == TvMode::kPerFrame2D) {
        for (std::size_t b = 0; b < x.frames(); ++b) run(x.frame(b), {x.height(), x.width()});
    } else {
        run(x.data(), {x.frames(), x.height(), x.width()});
    }
    return runs;
}

Cube randomCube(CubeShape shape, unsigned seed) {
    Cube x(shape);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> noise(-0.3f, 0.3f);
    for (std::size_t b = 0; b < shape.frames; ++b) {
        for (std::size_t i = 0; i < shape.height; ++i) {
            for (std::size_t j = 0; j < shape.width; ++j) {
                const float step = (i + b) * 2 > shape.height ? 1.0f : 0.0f;
                x.at(b, i, j) = step + noise(rng);
            }
        }
    }
    return x;
}

double valueRange(const Cube& x) {
    const auto [lo, hi] = std::minmax_element(x.data(), x.data() + x.size());
    return static_cast<double>(*hi) - static_cast<double>(*lo);
}

template <typename Values>
double maxAbsDifference(const Cube& x, const Values& expected) {
    double worst = 0.0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        worst = std::max(worst, std::abs(static_cast<double>(x.data()[k]) -
                                         static_cast<double>(expected[k])));
    }
    return worst;
}

// Isotropic TV of each frame (forward differences), summed over frames.
double totalVariation2D(const Cube& x) {
    double tv = 0.0;
    for (std::size_t b = 0; b < x.frames(); ++b) {
        for (std::size_t i = 0; i < x.height(); ++i) {
            for (std::size_t j = 0; j < x.width(); ++j) {
                const double here = x.at(b, i, j);
                const double down = i + 1 < x.height() ? x.at(b, i + 1, j) - here : 0.0;
                const double right = j + 1 < x.width() ? x.at(b, i, j + 1) - here : 0.0;
                tv += std::sqrt(down * down + right * right);
            }
        }
    }
    return tv;
}

Cube denoised(const Cube& input, TvOptions options, float weight) {
    Cube x = input;
    TvDenoiser tv(options);
    const cup::Status status = tv.denoise(x, weight);
    EXPECT_TRUE(status.hasValue()) << (status ? "" : status.error().describe());
    return x;
}

TEST(TvDenoiser, MatchesPlainReference) {
    const std::vector<CubeShape> shapes = {{3, 17, 23}, {2, 1, 40}, {2, 9, 1}, {1, 5, 16},
                                           {4, 3, 33}};
    constexpr int kMaxIterations = 10;
    int earlyStops = 0;
    for (const CubeShape& shape : shapes) {
        const Cube input = randomCube(shape, 7u + static_cast<unsigned>(shape.width));
        const double tolerance = 1e-5 * valueRange(input);
        for (TvMode mode : {TvMode::kPerFrame2D, TvMode::kVolume3D}) {
            for (float weight : {0.05f, 0.2f, 1.0f}) {
                for (double eps : {0.0, 2e-4, 0.02}) {
                    const std::vector<ReferenceResult> runs =
                        referenceOnCube(input, mode, weight, eps, kMaxIterations);
                    for (int iterations = 1; iterations <= kMaxIterations; ++iterations) {
                        std::vector<double> expected;
                        for (const ReferenceResult& r : runs) {
                            const std::vector<double>& out = r.resultFor(iterations);
                            expected.insert(expected.end(), out.begin(), out.end());
                            if (r.stoppedEarlyFor(iterations)) ++earlyStops;
                        }
                        const Cube out = denoised(input, {iterations, eps, mode}, weight);
                        ASSERT_LE(maxAbsDifference(out, expected), tolerance)
                            << "shape " << shape.frames << "x" << shape.height << "x"
                            << shape.width << (mode == TvMode::kPerFrame2D ? " 2-D" : " 3-D")
                            << " weight " << weight << " eps " << eps << " iterations "
                            << iterations;
                    }
                }
            }
        }
    }
    EXPECT_GT(earlyStops, 0) << "no case exercised the energy-based early stop";
}

struct FixtureCase {
    std::string name;
    TvMode mode = TvMode::kPerFrame2D;
    CubeShape shape;
    float weight = 0.0f;
    int iterations = 0;
    double eps = 0.0;
    std::vector<float> input;
    std::vector<float> output;
};

std::vector<FixtureCase> readFixture(const std::string& path) {
    std::ifstream file(path);
    std::vector<FixtureCase> cases;
    std::string line;
    while (std::getline(file, line)) {
        std::istringstream words(line);
        std::string head;
        words >> head;
        if (head == "case") {
            FixtureCase c;
            std::string key;
            std::string mode;
            words >> c.name >> key >> mode >> key >> c.shape.frames >> key >> c.shape.height >>
                key >> c.shape.width >> key >> c.weight >> key >> c.iterations >> key >> c.eps;
            c.mode = mode == "3d" ? TvMode::kVolume3D : TvMode::kPerFrame2D;
            cases.push_back(c);
        } else if ((head == "input" || head == "output") && !cases.empty()) {
            std::vector<float>& values = head == "input" ? cases.back().input : cases.back().output;
            float v = 0.0f;
            while (words >> v) values.push_back(v);
        }
    }
    return cases;
}

TEST(TvDenoiser, MatchesScikitImage) {
    const std::string path = cup::test::sourceDir() + "/tests/core/fixtures/tv_fixture.txt";
    const std::vector<FixtureCase> cases = readFixture(path);
    ASSERT_EQ(cases.size(), 4u) << path;
    for (const FixtureCase& c : cases) {
        ASSERT_EQ(c.input.size(), c.shape.size()) << c.name;
        ASSERT_EQ(c.output.size(), c.shape.size()) << c.name;
        Cube x(c.shape);
        std::copy(c.input.begin(), c.input.end(), x.data());
        const double tolerance = 1e-5 * valueRange(x);
        const Cube out = denoised(x, {c.iterations, c.eps, c.mode}, c.weight);
        EXPECT_LE(maxAbsDifference(out, c.output), tolerance) << c.name;
    }
}

TEST(TvDenoiser, LeavesConstantImageUnchanged) {
    Cube x(4, 20, 37);
    x.fill(0.625f);
    for (TvMode mode : {TvMode::kPerFrame2D, TvMode::kVolume3D}) {
        const Cube out = denoised(x, {8, 0.0, mode}, 0.3f);
        EXPECT_EQ(maxAbsDifference(out, x.data()), 0.0);
    }
}

TEST(TvDenoiser, ReducesTotalVariation) {
    const Cube input = randomCube({3, 40, 48}, 11u);
    const double before = totalVariation2D(input);
    for (TvMode mode : {TvMode::kPerFrame2D, TvMode::kVolume3D}) {
        const Cube out = denoised(input, {5, 2e-4, mode}, 0.2f);
        EXPECT_LT(totalVariation2D(out), 0.8 * before);
    }
}

TEST(TvDenoiser, OneIterationReturnsTheInput) {
    const Cube input = randomCube({2, 8, 8}, 3u);
    const Cube out = denoised(input, {1, 2e-4, TvMode::kPerFrame2D}, 0.5f);
    EXPECT_EQ(maxAbsDifference(out, input.data()), 0.0);
}

// Threads take frames (2-D) or blocks of frames (3-D, with shared boundary frames); the split
// must not change a single bit.
TEST(TvDenoiser, ResultDoesNotDependOnThreadCount) {
    const Cube input = randomCube({7, 48, 150}, 5u);  // big enough for three threads
    const int saved = omp_get_max_threads();
    for (TvMode mode : {TvMode::kPerFrame2D, TvMode::kVolume3D}) {
        std::vector<Cube> results;
        for (int threads : {1, 2, 3}) {
            omp_set_num_threads(threads);
            results.push_back(denoised(input, {6, 0.0, mode}, 0.15f));
        }
        EXPECT_EQ(maxAbsDifference(results[1], results[0].data()), 0.0);
        EXPECT_EQ(maxAbsDifference(results[2], results[0].data()), 0.0);
    }
    omp_set_num_threads(saved);
}

// Scratch buffers outlive a call; a later call with another shape must not see old values.
TEST(TvDenoiser, ReusedForAnotherShapeGivesFreshResults) {
    for (TvMode mode : {TvMode::kPerFrame2D, TvMode::kVolume3D}) {
        TvDenoiser tv({5, 0.0, mode});
        Cube large = randomCube({3, 30, 41}, 1u);
        ASSERT_TRUE(tv.denoise(large, 0.4f).hasValue());
        const Cube input = randomCube({2, 11, 13}, 2u);
        Cube reused = input;
        ASSERT_TRUE(tv.denoise(reused, 0.4f).hasValue());
        const Cube fresh = denoised(input, {5, 0.0, mode}, 0.4f);
        EXPECT_EQ(maxAbsDifference(reused, fresh.data()), 0.0);
    }
}

TEST(TvDenoiser, RejectsBadWeight) {
    const Cube input = randomCube({2, 6, 6}, 4u);
    struct Bad {
        float weight;
        const char* shown;
    };
    for (const Bad& bad : {Bad{0.0f, "got 0"}, Bad{-0.5f, "got -0.5"},
                           Bad{std::numeric_limits<float>::quiet_NaN(), "got NaN"},
                           Bad{std::numeric_limits<float>::infinity(), "got Inf"}}) {
        Cube x = input;
        TvDenoiser tv;
        const cup::Status status = tv.denoise(x, bad.weight);
        ASSERT_FALSE(status.hasValue()) << bad.shown;
        EXPECT_EQ(status.error().code, ErrorCode::kInvalidParams);
        EXPECT_NE(status.error().message.find("strength"), std::string::npos);
        EXPECT_NE(status.error().message.find(bad.shown), std::string::npos)
            << status.error().message;
        EXPECT_EQ(maxAbsDifference(x, input.data()), 0.0);
    }
}

TEST(TvDenoiser, RejectsNonFiniteInput) {
    for (TvMode mode : {TvMode::kPerFrame2D, TvMode::kVolume3D}) {
        for (float bad : {std::numeric_limits<float>::quiet_NaN(),
                          -std::numeric_limits<float>::infinity()}) {
            Cube x = randomCube({3, 7, 9}, 6u);
            x.at(1, 2, 3) = bad;
            TvDenoiser tv({5, 2e-4, mode});
            const cup::Status status = tv.denoise(x, 0.2f);
            ASSERT_FALSE(status.hasValue());
            EXPECT_EQ(status.error().code, ErrorCode::kInvalidParams);
            const std::string& message = status.error().message;
            EXPECT_NE(message.find(std::isnan(bad) ? "NaN" : "-Inf"), std::string::npos)
                << message;
            EXPECT_NE(message.find("frame 1, row 2, column 3"), std::string::npos) << message;
        }
    }
}

TEST(TvDenoiser, RejectsBadOptionsAndEmptyCube) {
    Cube x = randomCube({1, 4, 4}, 8u);
    TvDenoiser noIterations({0, 2e-4, TvMode::kPerFrame2D});
    const cup::Status a = noIterations.denoise(x, 0.1f);
    ASSERT_FALSE(a.hasValue());
    EXPECT_NE(a.error().message.find("iterations"), std::string::npos);
    TvDenoiser negativeEps({5, -1.0, TvMode::kPerFrame2D});
    const cup::Status b = negativeEps.denoise(x, 0.1f);
    ASSERT_FALSE(b.hasValue());
    EXPECT_NE(b.error().message.find("eps"), std::string::npos);
    Cube empty;
    TvDenoiser tv;
    const cup::Status c = tv.denoise(empty, 0.1f);
    ASSERT_FALSE(c.hasValue());
    EXPECT_EQ(c.error().code, ErrorCode::kInvalidParams);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
