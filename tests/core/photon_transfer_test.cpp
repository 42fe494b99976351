#include <cup/core/photon_transfer.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// The sensor the frames are drawn from: the noise chain PHYSICS.md describes, written here
// with the standard library's distributions so that the estimator is held against the values
// the frames were drawn with, not against another copy of itself.
struct Sensor {
    double gain = 0.5;  // ADU/e⁻
    double excess = 1.5;
    double readNoise = 3;   // e⁻
    double offset = 100;    // ADU
    double patternRms = 2;  // ADU, fixed per pixel
};

class Bench {
public:
    Bench(Sensor sensor, std::size_t rows, std::size_t columns, std::uint64_t seed)
        : sensor_(sensor), pattern_(rows, columns), random_(seed) {
        std::normal_distribution<double> normal;
        for (std::size_t k = 0; k < pattern_.size(); ++k) {
            pattern_.data()[k] = static_cast<float>(sensor_.patternRms * normal(random_));
        }
        // The dark frame a lab subtracts: an average of lamp-off frames, noise and all.
        constexpr int kDarkFrames = 8;
        dark_ = Image(rows, columns);
        for (int f = 0; f < kDarkFrames; ++f) {
            const Image frame = draw(0);
            for (std::size_t k = 0; k < dark_.size(); ++k) {
                dark_.data()[k] += frame.data()[k] / kDarkFrames;
            }
        }
    }

    // A lamp level of λ e⁻ per pixel, shaded ±5 % across the columns (a whole period, so its
    // mean over full rows is λ), dark-subtracted.
    Image flat(double level) {
        Image frame = draw(level);
        for (std::size_t k = 0; k < frame.size(); ++k) frame.data()[k] -= dark_.data()[k];
        return frame;
    }

    PhotonTransferLevel level(double photoelectrons, std::size_t frames) {
        PhotonTransferLevel l{photoelectrons, {}};
        for (std::size_t f = 0; f < frames; ++f) l.frames.push_back(flat(photoelectrons));
        return l;
    }

private:
    Image draw(double level) {
        Image frame(pattern_.height(), pattern_.width());
        std::normal_distribution<double> normal;
        const double pi = std::acos(-1.0);
        for (std::size_t i = 0; i < frame.height(); ++i) {
            for (std::size_t j = 0; j < frame.width(); ++j) {
                const double shade = 1 + 0.05 * std::cos(2 * pi * static_cast<double>(j) /
                                                         static_cast<double>(frame.width()));
                const double lambda = level * shade;
                double electrons = 0;
                if (lambda > 0) {
                    const auto counted =
                        static_cast<double>(std::poisson_distribution<long>(lambda)(random_));
                    electrons = counted;
                    if (sensor_.excess > 1 && counted > 0) {
                        const double e = sensor_.excess - 1;
                        electrons = std::gamma_distribution<double>(counted / e, e)(random_);
                    }
                }
                electrons += sensor_.readNoise * normal(random_);
                const double adu = sensor_.gain * electrons + sensor_.offset + pattern_.at(i, j);
                frame.at(i, j) = static_cast<float>(std::clamp(std::nearbyint(adu), 0.0, 65535.0));
            }
        }
        return frame;
    }

    Sensor sensor_;
    Image pattern_;
    Image dark_;
    std::mt19937_64 random_;
};

const std::vector<double> kLevels{0, 200, 800, 2000, 5000};

std::vector<PhotonTransferLevel> series(Bench& bench, std::size_t frames) {
    std::vector<PhotonTransferLevel> levels;
    for (double l : kLevels) levels.push_back(bench.level(l, frames));
    return levels;
}

void expectRecovered(const Sensor& s, const PhotonTransfer& r) {
    // Within 4 standard errors of what was drawn, and those errors small enough (< 1 %) that
    // the check means something.
    EXPECT_NEAR(r.gainAduPerE, s.gain, 4 * r.gainStderr);
    EXPECT_NEAR(r.excessNoiseFactor, s.excess, 4 * r.excessNoiseStderr);
    EXPECT_NEAR(r.readNoiseE, s.readNoise, 4 * r.readNoiseStderrE);
    EXPECT_NEAR(r.shotNoiseAduPerAdu, s.gain * s.excess, 4 * r.shotNoiseStderr);
    EXPECT_LT(r.gainStderr, 0.01 * s.gain);
    EXPECT_LT(r.excessNoiseStderr, 0.01 * s.excess);
    EXPECT_LT(r.readNoiseStderrE, 0.01 * s.readNoise);
    EXPECT_NEAR(r.offsetAdu, 0.0, 0.2);  // the dark frame's own noise, averaged
    EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
}

TEST(PhotonTransfer, RecoversTheSensorTheFramesWereDrawnFrom) {
    const Sensor s;
    Bench bench(s, 128, 128, 1);
    auto r = measurePhotonTransfer(series(bench, 4));
    ASSERT_TRUE(r) << r.error().describe();
    expectRecovered(s, *r);
    EXPECT_EQ(r->points.size(), kLevels.size());
    EXPECT_EQ(r->pixels, 128u * 128u);
}

TEST(PhotonTransfer, RecoversAnotherSensor) {
    const Sensor s{1.7, 2.2, 6, 300, 5};
    Bench bench(s, 128, 128, 2);
    auto r = measurePhotonTransfer(series(bench, 4));
    ASSERT_TRUE(r) << r.error().describe();
    expectRecovered(s, *r);
}

TEST(PhotonTransfer, PairsOfFramesAreEnough) {
    const Sensor s{0.8, 1.0, 4, 100, 2};  // F = 1: no MCP excess noise
    Bench bench(s, 160, 160, 3);
    auto r = measurePhotonTransfer(series(bench, 2));
    ASSERT_TRUE(r) << r.error().describe();
    expectRecovered(s, *r);
}

TEST(PhotonTransfer, ARegionUsesOnlyItsPixels) {
    const Sensor s;
    Bench bench(s, 64, 96, 4);
    PhotonTransferOptions options;
    options.region = {8, 40, 0, 96};  // whole rows keep the shading's mean at the level
    auto r = measurePhotonTransfer(series(bench, 4), options);
    ASSERT_TRUE(r) << r.error().describe();
    EXPECT_EQ(r->pixels, 40u * 96u);
    EXPECT_NEAR(r->gainAduPerE, s.gain, 4 * r->gainStderr);
}

// The lamp's absolute calibration sets g, and F and σ_read through it, but not g·F or g·σ_read:
// the weights the fit uses do not depend on it.
TEST(PhotonTransfer, ALampMiscalibrationMovesGainButNotTheNoiseProducts) {
    const Sensor s;
    Bench bench(s, 96, 96, 5);
    auto levels = series(bench, 3);
    auto right = measurePhotonTransfer(levels);
    for (auto& l : levels) l.photoelectrons *= 1.1;
    auto wrong = measurePhotonTransfer(levels);
    ASSERT_TRUE(right && wrong);
    EXPECT_NEAR(wrong->gainAduPerE, right->gainAduPerE / 1.1, 1e-9 * right->gainAduPerE);
    EXPECT_NEAR(wrong->excessNoiseFactor, right->excessNoiseFactor * 1.1, 1e-9);
    EXPECT_DOUBLE_EQ(wrong->shotNoiseAduPerAdu, right->shotNoiseAduPerAdu);
    EXPECT_NEAR(wrong->readNoiseE * wrong->gainAduPerE, right->readNoiseE * right->gainAduPerE,
                1e-9);
}

// The standard errors are honest: over many independent benches the errors divided by them
// (pulls) have mean ≈ 0 and spread ≈ 1. Small benches keep it quick and make the errors large.
TEST(PhotonTransfer, StandardErrorsMatchTheScatterOverSeeds) {
    const Sensor s;
    constexpr int kSeeds = 64;
    std::vector<double> gainPulls, excessPulls, readPulls;
    for (int seed = 0; seed < kSeeds; ++seed) {
        Bench bench(s, 40, 40, 100 + static_cast<std::uint64_t>(seed));
        auto r = measurePhotonTransfer(series(bench, 3));
        ASSERT_TRUE(r) << r.error().describe();
        gainPulls.push_back((r->gainAduPerE - s.gain) / r->gainStderr);
        excessPulls.push_back((r->excessNoiseFactor - s.excess) / r->excessNoiseStderr);
        readPulls.push_back((r->readNoiseE - s.readNoise) / r->readNoiseStderrE);
    }
    for (const auto* pulls : {&gainPulls, &excessPulls, &readPulls}) {
        double mean = 0, square = 0;
        for (double p : *pulls) mean += p / kSeeds;
        for (double p : *pulls) square += (p - mean) * (p - mean) / (kSeeds - 1);
        // Three standard errors of each over 64 seeds: 3/√64 for the mean, ≈ 3/√128 for the
        // spread.
        EXPECT_NEAR(mean, 0.0, 0.375) << "pulls' mean";
        EXPECT_NEAR(std::sqrt(square), 1.0, 0.27) << "pulls' spread";
    }
}

TEST(PhotonTransfer, RefusesWhatItCannotMeasure) {
    Bench bench(Sensor{}, 16, 16, 6);
    std::vector<PhotonTransferLevel> two{bench.level(0, 2), bench.level(500, 2)};
    auto tooFew = measurePhotonTransfer(two);
    ASSERT_FALSE(tooFew);
    EXPECT_EQ(tooFew.error().code, ErrorCode::kInvalidParams);

    std::vector<PhotonTransferLevel> oneLit{bench.level(0, 2), bench.level(0, 2),
                                            bench.level(500, 2)};
    EXPECT_FALSE(measurePhotonTransfer(oneLit));

    std::vector<PhotonTransferLevel> oneFrame{bench.level(0, 2), bench.level(200, 1),
                                              bench.level(500, 2)};
    EXPECT_FALSE(measurePhotonTransfer(oneFrame));

    std::vector<PhotonTransferLevel> mixed{bench.level(0, 2), bench.level(200, 2),
                                           bench.level(500, 2)};
    mixed[1].frames[1] = Image(8, 16);
    EXPECT_FALSE(measurePhotonTransfer(mixed));

    std::vector<PhotonTransferLevel> good{bench.level(0, 2), bench.level(200, 2),
                                          bench.level(500, 2)};
    PhotonTransferOptions outside;
    outside.region = {10, 10, 0, 0};
    EXPECT_FALSE(measurePhotonTransfer(good, outside));
    PhotonTransferOptions tiny;
    tiny.region = {0, 3, 0, 3};
    EXPECT_FALSE(measurePhotonTransfer(good, tiny));
    EXPECT_TRUE(measurePhotonTransfer(good));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
