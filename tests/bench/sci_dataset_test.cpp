#include <cup/bench/sci_dataset.h>

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <matio.h>

#include <cup/core/sci_operator.h>

#include "test_paths.h"

namespace cup::bench {
namespace {
namespace CUP_TEST_FILE_SCOPE {

namespace fs = std::filesystem;

const char* const kRunner = "data/sci-benchmark/runner40_cacti.mat";

// One variable to write with matio: MATLAB dims (column-major data, as a MAT file holds it).
struct MatVariable {
    std::string name;
    matio_classes cls = MAT_C_DOUBLE;
    std::vector<std::size_t> dims;
    std::vector<double> values;  // converted to the class's element type when written
    bool complex = false;
};

template <typename T>
std::vector<T> convertedTo(const std::vector<double>& values) {
    std::vector<T> out(values.size());
    std::transform(values.begin(), values.end(), out.begin(),
                   [](double v) { return static_cast<T>(v); });
    return out;
}

void writeMat(const fs::path& path, const std::vector<MatVariable>& variables,
              matio_compression compression = MAT_COMPRESSION_NONE) {
    mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(mat, nullptr) << path;
    for (const MatVariable& v : variables) {
        std::vector<std::size_t> dims = v.dims;
        const int rank = static_cast<int>(dims.size());
        std::vector<double> doubles = v.values;
        std::vector<double> imaginary(v.values.size(), 1.0);
        std::vector<float> singles = convertedTo<float>(v.values);
        std::vector<std::uint8_t> bytes = convertedTo<std::uint8_t>(v.values);
        std::vector<std::uint16_t> words = convertedTo<std::uint16_t>(v.values);
        std::vector<std::int32_t> ints = convertedTo<std::int32_t>(v.values);
        mat_complex_split_t split{doubles.data(), imaginary.data()};
        matvar_t* var = nullptr;
        switch (v.cls) {
            case MAT_C_DOUBLE:
                var = Mat_VarCreate(v.name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, rank, dims.data(),
                                    v.complex ? static_cast<void*>(&split) : doubles.data(),
                                    v.complex ? MAT_F_COMPLEX : 0);
                break;
            case MAT_C_SINGLE:
                var = Mat_VarCreate(v.name.c_str(), MAT_C_SINGLE, MAT_T_SINGLE, rank, dims.data(),
                                    singles.data(), 0);
                break;
            case MAT_C_UINT8:
                var = Mat_VarCreate(v.name.c_str(), MAT_C_UINT8, MAT_T_UINT8, rank, dims.data(),
                                    bytes.data(), 0);
                break;
            case MAT_C_UINT16:
                var = Mat_VarCreate(v.name.c_str(), MAT_C_UINT16, MAT_T_UINT16, rank, dims.data(),
                                    words.data(), 0);
                break;
            case MAT_C_INT32:
                var = Mat_VarCreate(v.name.c_str(), MAT_C_INT32, MAT_T_INT32, rank, dims.data(),
                                    ints.data(), 0);
                break;
            default: FAIL() << "writeMat: class not covered";
        }
        ASSERT_NE(var, nullptr) << v.name;
        EXPECT_EQ(Mat_VarWrite(mat, var, compression), 0) << v.name;
        Mat_VarFree(var);
    }
    Mat_Close(mat);
}

// Column-major values v(r, c, k) = base + r + 10·c + 100·k.
std::vector<double> ramp(std::size_t h, std::size_t w, std::size_t frames, double base) {
    std::vector<double> values(h * w * frames);
    for (std::size_t k = 0; k < frames; ++k)
        for (std::size_t c = 0; c < w; ++c)
            for (std::size_t r = 0; r < h; ++r)
                values[r + h * c + h * w * k] = base + static_cast<double>(r) +
                                                10.0 * static_cast<double>(c) +
                                                100.0 * static_cast<double>(k);
    return values;
}

// A consistent scene: H=3, W=4, B=2 masks, S=2 snapshots.
std::vector<MatVariable> validScene() {
    return {
        {"mask", MAT_C_DOUBLE, {3, 4, 2}, std::vector<double>(24, 1.0)},
        {"orig", MAT_C_DOUBLE, {3, 4, 4}, ramp(3, 4, 4, 0.0)},
        {"meas", MAT_C_DOUBLE, {3, 4, 2}, ramp(3, 4, 2, 5.0)},
    };
}

MatVariable* variable(std::vector<MatVariable>& variables, const std::string& name) {
    for (MatVariable& v : variables) {
        if (v.name == name) return &v;
    }
    return nullptr;
}

// Named for the test suite (SciDataset.*); inside this namespace it hides the struct of the
// same name, which the tests only reach through `auto`.
class SciDataset : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("cup-sci-dataset-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
        core::setAllocationLimitBytes(0);
    }

    fs::path file(const std::string& name) const { return dir_ / name; }

    // Loads `path`, expecting an error with `code` whose message names the file and has `text`.
    void expectError(const fs::path& path, ErrorCode code, const std::string& field,
                     const std::string& text) {
        auto loaded = loadSciDataset(path);
        ASSERT_FALSE(loaded) << path << " loaded, expected an error about " << field;
        const Error& error = loaded.error();
        EXPECT_EQ(error.code, code) << error.describe();
        if (!field.empty()) {
            ASSERT_TRUE(error.data.count("field")) << error.describe();
            EXPECT_EQ(toString(error.data.at("field")), field) << error.describe();
        }
        EXPECT_NE(error.message.find(path.string()), std::string::npos) << error.message;
        EXPECT_NE(error.message.find(text), std::string::npos)
            << "expected \"" << text << "\" in: " << error.message;
    }

    fs::path dir_;
};

TEST_F(SciDataset, SceneTableNamesTheBenchmarkFiles) {
    ASSERT_EQ(sciScenes().size(), 3u);
    const SciSceneInfo* traffic = findSciScene("traffic");
    const SciSceneInfo* runner = findSciScene("runner");
    const SciSceneInfo* drop = findSciScene("drop");
    ASSERT_TRUE(traffic && runner && drop);
    EXPECT_EQ(traffic->fileName, "traffic48_cacti.mat");
    EXPECT_EQ(runner->fileName, "runner40_cacti.mat");
    EXPECT_EQ(drop->fileName, "drop40_cacti.mat");
    EXPECT_EQ(traffic->defaultSnapshots, 0u);  // all
    EXPECT_EQ(runner->defaultSnapshots, 1u);
    EXPECT_EQ(drop->defaultSnapshots, 1u);
    EXPECT_EQ(findSciScene("kobe"), nullptr);
    EXPECT_EQ(sciSceneNames(), "traffic|runner|drop");
}

TEST_F(SciDataset, SmallFileIsTransposedToRowMajorAndScaled) {
    std::vector<MatVariable> scene = validScene();
    // Every accepted class once; meas is uint16 in the real files' storage.
    variable(scene, "mask")->cls = MAT_C_UINT8;
    variable(scene, "orig")->cls = MAT_C_SINGLE;
    variable(scene, "meas")->cls = MAT_C_UINT16;
    variable(scene, "mask")->values = ramp(3, 4, 2, 0.0);
    writeMat(file("small.mat"), scene, MAT_COMPRESSION_ZLIB);

    auto loaded = loadSciDataset(file("small.mat"));
    ASSERT_TRUE(loaded) << loaded.error().describe();
    EXPECT_EQ(loaded->masks.shape(), (core::CubeShape{2, 3, 4}));
    EXPECT_EQ(loaded->truth.shape(), (core::CubeShape{4, 3, 4}));
    EXPECT_EQ(loaded->measurements.shape(), (core::CubeShape{2, 3, 4}));
    EXPECT_EQ(loaded->compressionRatio(), 2u);
    EXPECT_EQ(loaded->snapshots(), 2u);
    for (std::size_t k = 0; k < 4; ++k) {
        for (std::size_t r = 0; r < 3; ++r) {
            for (std::size_t c = 0; c < 4; ++c) {
                const auto expected = static_cast<float>(r + 10 * c + 100 * k);
                EXPECT_EQ(loaded->truth.at(k, r, c), expected / 255.0f) << k << r << c;
                if (k < 2) {
                    EXPECT_EQ(loaded->masks.at(k, r, c), expected);  // masks are not scaled
                    EXPECT_EQ(loaded->measurements.at(k, r, c), (expected + 5.0f) / 255.0f);
                }
            }
        }
    }
    const core::Cube second = loaded->truthOf(1);
    EXPECT_EQ(second.shape(), (core::CubeShape{2, 3, 4}));
    EXPECT_EQ(second.at(0, 2, 3), loaded->truth.at(2, 2, 3));
    EXPECT_EQ(loaded->measurement(1).at(1, 2), loaded->measurements.at(1, 1, 2));

    auto raw = loadSciDataset(file("small.mat"), {.valueDivisor = 1.0f});
    ASSERT_TRUE(raw) << raw.error().describe();
    EXPECT_EQ(raw->truth.at(3, 2, 1), 312.0f);
}

TEST_F(SciDataset, TwoDimensionalVariablesMeanOneFrame) {
    // MATLAB stores H×W×1 as H×W.
    writeMat(file("single.mat"), {
                                     {"mask", MAT_C_DOUBLE, {3, 4}, std::vector<double>(12, 1.0)},
                                     {"orig", MAT_C_DOUBLE, {3, 4}, ramp(3, 4, 1, 0.0)},
                                     {"meas", MAT_C_DOUBLE, {3, 4, 1}, ramp(3, 4, 1, 0.0)},
                                 });
    auto loaded = loadSciDataset(file("single.mat"));
    ASSERT_TRUE(loaded) << loaded.error().describe();
    EXPECT_EQ(loaded->masks.shape(), (core::CubeShape{1, 3, 4}));
    EXPECT_EQ(loaded->snapshots(), 1u);
}

TEST_F(SciDataset, MissingFileIsNotFound) {
    expectError(file("absent.mat"), ErrorCode::kNotFound, "", "no such file");
}

TEST_F(SciDataset, TextFileIsNotAMatFile) {
    std::ofstream(file("notes.mat")) << "this is a text file, not a MATLAB file\n";
    expectError(file("notes.mat"), ErrorCode::kInvalidParams, "file", "MAT");
    expectError(dir_, ErrorCode::kInvalidParams, "file", "not a file");
}

TEST_F(SciDataset, MissingVariableIsNamed) {
    std::vector<MatVariable> scene = validScene();
    scene.pop_back();  // no meas
    writeMat(file("no_meas.mat"), scene);
    expectError(file("no_meas.mat"), ErrorCode::kInvalidParams, "meas", "'meas'");
}

TEST_F(SciDataset, ShapesThatDoNotFitAreRejected) {
    std::vector<MatVariable> scene = validScene();
    *variable(scene, "orig") = {"orig", MAT_C_DOUBLE, {3, 4, 3}, ramp(3, 4, 3, 0.0)};
    writeMat(file("frames.mat"), scene);
    expectError(file("frames.mat"), ErrorCode::kInvalidParams, "orig", "4 frames");

    scene = validScene();
    *variable(scene, "meas") = {"meas", MAT_C_DOUBLE, {4, 3, 2}, ramp(4, 3, 2, 0.0)};
    writeMat(file("transposed.mat"), scene);
    expectError(file("transposed.mat"), ErrorCode::kInvalidParams, "meas", "3×4");

    scene = validScene();
    *variable(scene, "mask") = {"mask", MAT_C_DOUBLE, {3, 4, 1, 2}, std::vector<double>(24, 1.0)};
    writeMat(file("rank4.mat"), scene);
    expectError(file("rank4.mat"), ErrorCode::kInvalidParams, "mask", "rank 4");
}

TEST_F(SciDataset, NonFiniteValuesAreRejectedWithTheirPosition) {
    std::vector<MatVariable> scene = validScene();
    variable(scene, "orig")->values[1 + 3 * 2 + 12 * 3] = std::numeric_limits<double>::quiet_NaN();
    writeMat(file("nan.mat"), scene);
    expectError(file("nan.mat"), ErrorCode::kInvalidParams, "orig",
                "NaN or Inf at (row 1, column 2, frame 3)");

    scene = validScene();
    variable(scene, "mask")->values[0] = std::numeric_limits<double>::infinity();
    writeMat(file("inf.mat"), scene);
    expectError(file("inf.mat"), ErrorCode::kInvalidParams, "mask", "NaN or Inf");
}

TEST_F(SciDataset, ComplexAndOtherClassesAreRejected) {
    std::vector<MatVariable> scene = validScene();
    variable(scene, "mask")->complex = true;
    writeMat(file("complex.mat"), scene);
    expectError(file("complex.mat"), ErrorCode::kInvalidParams, "mask", "complex");

    scene = validScene();
    variable(scene, "meas")->cls = MAT_C_INT32;
    writeMat(file("int32.mat"), scene);
    expectError(file("int32.mat"), ErrorCode::kInvalidParams, "meas", "class int32");
}

TEST_F(SciDataset, TruncatedFileIsAnErrorNotGarbage) {
    // Compressed, so that a cut lands inside a zlib stream, which matio only logs about.
    std::vector<MatVariable> scene = {
        {"mask", MAT_C_DOUBLE, {64, 64, 2}, std::vector<double>(64 * 64 * 2, 1.0)},
        {"orig", MAT_C_DOUBLE, {64, 64, 4}, ramp(64, 64, 4, 0.0)},
        {"meas", MAT_C_DOUBLE, {64, 64, 2}, ramp(64, 64, 2, 0.0)},
    };
    writeMat(file("whole.mat"), scene, MAT_COMPRESSION_ZLIB);
    ASSERT_TRUE(loadSciDataset(file("whole.mat")));
    const auto size = fs::file_size(file("whole.mat"));
    for (const double fraction : {0.9, 0.5, 0.1}) {
        fs::copy_file(file("whole.mat"), file("cut.mat"), fs::copy_options::overwrite_existing);
        fs::resize_file(file("cut.mat"),
                        static_cast<std::uintmax_t>(static_cast<double>(size) * fraction));
        auto loaded = loadSciDataset(file("cut.mat"));
        ASSERT_FALSE(loaded) << "cut at " << fraction;
        EXPECT_EQ(loaded.error().code, ErrorCode::kInvalidParams) << loaded.error().describe();
        EXPECT_NE(loaded.error().message.find("cut.mat"), std::string::npos);
    }
}

TEST_F(SciDataset, TruncatedBenchmarkFileIsRejected) {
    if (!cup::test::haveShared(kRunner)) GTEST_SKIP() << "needs shared/" << kRunner;
    const fs::path source = fs::path(cup::test::sharedDir()) / kRunner;
    fs::copy_file(source, file("runner_cut.mat"));
    fs::permissions(file("runner_cut.mat"), fs::perms::owner_write, fs::perm_options::add);
    fs::resize_file(file("runner_cut.mat"), fs::file_size(source) / 3);
    expectError(file("runner_cut.mat"), ErrorCode::kInvalidParams, "", "truncated or corrupt");
}

TEST_F(SciDataset, TooLargeForTheMemoryLimit) {
    writeMat(file("small.mat"), validScene());
    core::setAllocationLimitBytes(64);  // the 24-element mask (+ matio's copy) already exceeds it
    expectError(file("small.mat"), ErrorCode::kLimitExceeded, "", "too large");
}

TEST_F(SciDataset, RunnerHasTheDocumentedShapesAndValues) {
    if (!cup::test::haveShared(kRunner)) GTEST_SKIP() << "needs shared/" << kRunner;
    auto raw = loadSciDataset(fs::path(cup::test::sharedDir()) / kRunner, {.valueDivisor = 1.0f});
    ASSERT_TRUE(raw) << raw.error().describe();
    EXPECT_EQ(raw->masks.shape(), (core::CubeShape{8, 256, 256}));
    EXPECT_EQ(raw->truth.shape(), (core::CubeShape{40, 256, 256}));
    EXPECT_EQ(raw->measurements.shape(), (core::CubeShape{5, 256, 256}));
    // TOOLCHAIN.md §2: orig(0..2,0,0) = 67, 66, 65; meas(0,0,0) = 266, meas(1,0,0) = 199.
    EXPECT_EQ(raw->truth.at(0, 0, 0), 67.0f);
    EXPECT_EQ(raw->truth.at(0, 1, 0), 66.0f);
    EXPECT_EQ(raw->truth.at(0, 2, 0), 65.0f);
    EXPECT_EQ(raw->measurements.at(0, 0, 0), 266.0f);
    EXPECT_EQ(raw->measurements.at(0, 1, 0), 199.0f);
    const auto [lo, hi] =
        std::minmax_element(raw->masks.data(), raw->masks.data() + raw->masks.size());
    EXPECT_EQ(*lo, 0.0f);
    EXPECT_EQ(*hi, 1.0f);

    auto scaled = loadSciDataset(fs::path(cup::test::sharedDir()) / kRunner);
    ASSERT_TRUE(scaled) << scaled.error().describe();
    EXPECT_EQ(scaled->measurements.at(0, 0, 0), 266.0f / 255.0f);
    EXPECT_EQ(scaled->masks.at(3, 100, 17), raw->masks.at(3, 100, 17));
}

TEST_F(SciDataset, RunnerMeasurementIsTheMaskedSumOfItsFrames) {
    if (!cup::test::haveShared(kRunner)) GTEST_SKIP() << "needs shared/" << kRunner;
    auto raw = loadSciDataset(fs::path(cup::test::sharedDir()) / kRunner, {.valueDivisor = 1.0f});
    ASSERT_TRUE(raw) << raw.error().describe();
    auto op = core::SciOperator::create(raw->masks);
    ASSERT_TRUE(op) << op.error().describe();
    core::Image y = op->makeMeasurement();
    for (std::size_t k = 0; k < raw->snapshots(); ++k) {
        op->forward(raw->truthOf(k), y);
        const core::Image expected = raw->measurement(k);
        float worst = 0.0f;
        for (std::size_t p = 0; p < y.size(); ++p) {
            worst = std::max(worst, std::abs(y.data()[p] - expected.data()[p]));
        }
        // Integer sums below 2^24 are exact in float; a transposed mask is off by ~1300.
        EXPECT_LE(worst, 1e-3f) << "snapshot " << k;
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::bench
