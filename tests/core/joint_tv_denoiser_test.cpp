// The frame-wise denoiser followed by 3-D TV: its composition (against the two steps run one
// after the other by hand) and the temporal prior it adds (flicker that a frame-wise denoiser
// cannot see).
#include <cup/core/joint_tv_denoiser.h>
#include <cup/core/mask.h>
#include <cup/core/tv_denoiser.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// Adds `strength` to every pixel and records each call and each solve start.
class ShiftingDenoiser final : public Denoiser {
public:
    std::string name() const override { return "shift"; }
    void startSolve() override { ++starts; }
    Status denoise(Cube& x, float strength) override {
        strengths.push_back(strength);
        for (std::size_t k = 0; k < x.size(); ++k) x.data()[k] += strength;
        return ok();
    }
    std::vector<float> strengths;
    int starts = 0;
};

Cube noisyCube(std::size_t frames, std::size_t h, std::size_t w, std::uint64_t seed) {
    SplitMix64 random(seed);
    Cube x(frames, h, w);
    for (std::size_t k = 0; k < x.size(); ++k) x.data()[k] = static_cast<float>(random.uniform());
    return x;
}

TvDenoiser volumeTv(int iterations) {
    TvOptions options;
    options.iterations = iterations;
    options.mode = TvMode::kVolume3D;
    return TvDenoiser(options);
}

// Frame b of the cube: one value everywhere, alternating 0.5 ± 0.05 over the frames.
Cube flickeringCube(std::size_t frames, std::size_t size) {
    Cube x(frames, size, size);
    for (std::size_t b = 0; b < frames; ++b) {
        const float value = (b % 2 == 0) ? 0.55f : 0.45f;
        for (std::size_t i = 0; i < size; ++i) {
            for (std::size_t j = 0; j < size; ++j) x.at(b, i, j) = value;
        }
    }
    return x;
}

double largestFrameToFrameStep(const Cube& x) {
    double largest = 0;
    for (std::size_t b = 1; b < x.frames(); ++b) {
        largest = std::max(largest, double(std::fabs(x.at(b, 5, 7) - x.at(b - 1, 5, 7))));
    }
    return largest;
}

TEST(JointTvDenoiser, IsTheInnerDenoiserThenVolumeTvAtRatioTimesSigma) {
    auto inner = std::make_unique<ShiftingDenoiser>();
    ShiftingDenoiser* seen = inner.get();
    JointTvDenoiser joint(std::move(inner), 0.3, 7);
    Cube x = noisyCube(4, 12, 10, 5);

    Cube expected = x;
    for (std::size_t k = 0; k < expected.size(); ++k) expected.data()[k] += 0.2f;
    TvDenoiser byHand = volumeTv(7);
    ASSERT_TRUE(byHand.denoise(expected, 0.3f * 0.2f).hasValue());

    ASSERT_TRUE(joint.denoise(x, 0.2f).hasValue());
    ASSERT_EQ(seen->strengths, std::vector<float>{0.2f});  // the inner one gets σ as it is
    for (std::size_t k = 0; k < x.size(); ++k) ASSERT_EQ(x.data()[k], expected.data()[k]) << k;
}

// Constant frames are fixed points of a frame-wise TV, so it keeps the flicker whole; the
// 3-D step pulls the frames towards each other.
TEST(JointTvDenoiser, RemovesFlickerThatAFrameWiseDenoiserLeaves) {
    const Cube flicker = flickeringCube(8, 16);
    Cube frameWise = flicker;
    TvDenoiser perFrame;
    ASSERT_TRUE(perFrame.denoise(frameWise, 0.1f).hasValue());
    EXPECT_NEAR(largestFrameToFrameStep(frameWise), 0.1, 1e-6);

    Cube joint = flicker;
    JointTvDenoiser denoiser(std::make_unique<TvDenoiser>(), 1.0, 5);
    ASSERT_TRUE(denoiser.denoise(joint, 0.1f).hasValue());
    EXPECT_LT(largestFrameToFrameStep(joint), 0.05);
}

TEST(JointTvDenoiser, PassesSolveStartsOnAndNamesBothSteps) {
    auto inner = std::make_unique<ShiftingDenoiser>();
    ShiftingDenoiser* seen = inner.get();
    JointTvDenoiser joint(std::move(inner), 0.1, 5);
    joint.startSolve();
    joint.startSolve();
    EXPECT_EQ(seen->starts, 2);
    EXPECT_EQ(joint.name(), "shift+tv3d");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
