// calibrateMask's affine registration: synthetic Focus images of masks turned and scaled by a
// known map (rendered here by point-sampling each pixel's back-projection onto the mirrors, not
// by the estimator's resampling) give back the map, and the calibrated mask matches the truth.
#include <cup/core/calibration.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr std::size_t kSize = 128;
constexpr std::size_t kFrames = 16;
constexpr double kOnLevel = 1000.0;
constexpr double kSensorSigma = 0.6;
constexpr double kMaskSigma = 0.3;
constexpr int kSamples = 8;  // per pixel and axis

struct Map {
    double rotationDeg = 0, scaleRows = 1, scaleColumns = 1, shiftRows = 0, shiftColumns = 0;
};

Image randomMask(unsigned seed) {
    std::mt19937 rng(seed);
    std::bernoulli_distribution on(0.5);
    Image mask(kSize, kSize);
    for (std::size_t p = 0; p < mask.size(); ++p) mask.data()[p] = on(rng) ? 1.0f : 0.0f;
    return mask;
}

Image blurred(const Image& in, double sigma);

// The mask on the scene: on a grid 8× finer than the pixels, each point on-mirror or not by its
// back-projection q = c + S⁻¹R(−θ)(p − c − t) (mirror (k, l) spans l ± 1/2, k ± 1/2; the turn
// counter-clockwise as displayed, +x towards −row); the DMD blur applied on that grid; then
// each pixel the mean of its 8 × 8 points.
Image onScene(const Image& nominal, const Map& m, double blurPx) {
    const double c = 0.5 * (kSize - 1);
    const double th = m.rotationDeg * std::numbers::pi / 180.0;
    const std::size_t fine = kSize * kSamples;
    Image points(fine, fine);
    for (std::size_t a = 0; a < fine; ++a) {
        for (std::size_t b = 0; b < fine; ++b) {
            const double x = (static_cast<double>(b) + 0.5) / kSamples - 0.5;
            const double y = (static_cast<double>(a) + 0.5) / kSamples - 0.5;
            const double dx = x - c - m.shiftColumns, dy = y - c - m.shiftRows;
            const double qx = c + (std::cos(th) * dx - std::sin(th) * dy) / m.scaleColumns;
            const double qy = c + (std::sin(th) * dx + std::cos(th) * dy) / m.scaleRows;
            const long l = std::lround(qx), k = std::lround(qy);
            if (k >= 0 && l >= 0 && k < static_cast<long>(kSize) && l < static_cast<long>(kSize)) {
                points.at(a, b) =
                    nominal.at(static_cast<std::size_t>(k), static_cast<std::size_t>(l));
            }
        }
    }
    const Image smooth = blurred(points, blurPx * kSamples);
    Image out(kSize, kSize);
    for (std::size_t a = 0; a < fine; ++a) {
        for (std::size_t b = 0; b < fine; ++b) {
            const auto n = static_cast<std::size_t>(kSamples);
            out.at(a / n, b / n) += smooth.at(a, b) / static_cast<float>(kSamples * kSamples);
        }
    }
    return out;
}

// A sampled, normalised Gaussian applied separably, zero outside.
Image blurred(const Image& in, double sigma) {
    const int r = static_cast<int>(std::ceil(4 * sigma));
    std::vector<double> taps(static_cast<std::size_t>(2 * r + 1));
    double total = 0;
    for (int n = -r; n <= r; ++n) {
        total += taps[static_cast<std::size_t>(n + r)] = std::exp(-n * n / (2 * sigma * sigma));
    }
    for (double& t : taps) t /= total;
    const auto h = static_cast<int>(in.height()), w = static_cast<int>(in.width());
    Image across(in.height(), in.width()), out(in.height(), in.width());
    for (int i = 0; i < h; ++i) {
        for (int j = 0; j < w; ++j) {
            double s = 0;
            for (int n = -r; n <= r; ++n) {
                if (j - n >= 0 && j - n < w)
                    s += taps[static_cast<std::size_t>(n + r)] * in.at(i, j - n);
            }
            across.at(i, j) = static_cast<float>(s);
        }
    }
    for (int i = 0; i < h; ++i) {
        for (int j = 0; j < w; ++j) {
            double s = 0;
            for (int n = -r; n <= r; ++n) {
                if (i - n >= 0 && i - n < h)
                    s += taps[static_cast<std::size_t>(n + r)] * across.at(i - n, j);
            }
            out.at(i, j) = static_cast<float>(s);
        }
    }
    return out;
}

double pearson(const Image& a, const Image& b) {
    double ma = 0, mb = 0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        ma += a.data()[p];
        mb += b.data()[p];
    }
    ma /= static_cast<double>(a.size());
    mb /= static_cast<double>(b.size());
    double ab = 0, aa = 0, bb = 0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        const double x = a.data()[p] - ma, y = b.data()[p] - mb;
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    return ab / std::sqrt(aa * bb);
}

Psf sensorPsf() {
    Image spot(48, 48);
    std::mt19937 rng(99);
    std::normal_distribution<double> noise(0.0, 3.0);
    for (std::size_t i = 0; i < 48; ++i) {
        for (std::size_t j = 0; j < 48; ++j) {
            const double dx = static_cast<double>(j) - 23.3, dy = static_cast<double>(i) - 24.1;
            spot.at(i, j) = static_cast<float>(
                2000 * std::exp(-(dx * dx + dy * dy) / (2 * kSensorSigma * kSensorSigma)) + 4 +
                noise(rng));
        }
    }
    auto psf = estimatePsf(spot);
    EXPECT_TRUE(psf) << psf.error().describe();
    return std::move(psf).value();
}

struct Scene {
    Image nominal, truth, focus;
};

// The truth: the warped mask with the DMD blur. The Focus image: it in the sensor's top rows,
// the sensor blur, Gaussian noise of `noise` × the on-level.
Scene scene(const Map& m, double noise, unsigned seed) {
    Scene s;
    s.nominal = randomMask(seed);
    s.truth = onScene(s.nominal, m, kMaskSigma);
    Image sensor(kSize + kFrames - 1, kSize);
    for (std::size_t i = 0; i < kSize; ++i) {
        for (std::size_t j = 0; j < kSize; ++j)
            sensor.at(i, j) = static_cast<float>(kOnLevel * s.truth.at(i, j));
    }
    s.focus = blurred(sensor, kSensorSigma);
    std::mt19937 rng(seed + 7);
    std::normal_distribution<double> n(0.0, noise * kOnLevel);
    for (std::size_t p = 0; p < s.focus.size(); ++p) {
        s.focus.data()[p] = static_cast<float>(s.focus.data()[p] + n(rng));
    }
    return s;
}

bool hasWarning(const MaskCalibration& c, const std::string& part) {
    return std::any_of(c.warnings.begin(), c.warnings.end(),
                       [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

TEST(MaskAffineCalibration, RecoversRotationScaleAndShift) {
    const Psf psf = sensorPsf();
    unsigned seed = 60;
    for (const Map m : {Map{0.5, 1.01, 1.01, 0.2, -0.15}, Map{-2.0, 0.985, 1.025, -0.6, 0.9},
                        Map{0.0, 1.0, 1.0, 0.375, 0.125}}) {
        // (The truth is rendered on a 1/8 px grid: edges parallel to it sit on it, so a shift
        // without a turn is a multiple of 1/8 px.)
        SCOPED_TRACE("rotation " + std::to_string(m.rotationDeg));
        const Scene s = scene(m, 0.005, ++seed);
        const auto cal = calibrateMask(s.focus, nullptr, psf, s.nominal);
        ASSERT_TRUE(cal) << cal.error().describe();
        ASSERT_TRUE(cal->affineRegistered);
        std::printf(
            "true θ %.3f° s (%.4f, %.4f) t (%.3f, %.3f); fitted θ %.4f ± %.4f° s (%.5f ± "
            "%.5f, %.5f ± %.5f) t (%.4f ± %.4f, %.4f ± %.4f) DMD blur %.3f px; residual "
            "%.4f; corr with registered %.4f\n",
            m.rotationDeg, m.scaleRows, m.scaleColumns, m.shiftRows, m.shiftColumns,
            cal->rotationDeg, cal->rotationStderrDeg, cal->scaleRows, cal->scaleStderrRows,
            cal->scaleColumns, cal->scaleStderrColumns, cal->shiftRowsPx, cal->shiftStderrRowsPx,
            cal->shiftColumnsPx, cal->shiftStderrColumnsPx, cal->dmdBlurPx,
            cal->registrationResidual, cal->correlationWithRegistered);
        EXPECT_NEAR(cal->rotationDeg, m.rotationDeg, 0.02);
        EXPECT_NEAR(cal->scaleRows, m.scaleRows, 1e-3);
        EXPECT_NEAR(cal->scaleColumns, m.scaleColumns, 1e-3);
        EXPECT_NEAR(cal->shiftRowsPx, m.shiftRows, 0.03);
        EXPECT_NEAR(cal->shiftColumnsPx, m.shiftColumns, 0.03);
        EXPECT_NEAR(cal->dmdBlurPx, kMaskSigma, 0.1);
        EXPECT_GT(cal->rotationStderrDeg, 0.0);
        EXPECT_GT(cal->correlationWithRegistered, 0.98);
        EXPECT_GT(pearson(cal->mask, s.truth), 0.985);
        // Only the 2° turn and the 2 % scale are large enough to warn.
        EXPECT_EQ(hasWarning(*cal, "turned"), std::abs(m.rotationDeg) > 1.0);
        EXPECT_FALSE(hasWarning(*cal, "right mask")) << "the turn is no sign of another mask";
        EXPECT_EQ(hasWarning(*cal, "scaled"), std::abs(m.scaleColumns - 1) > 0.02);
    }
}

TEST(MaskAffineCalibration, ComparesTheDeconvolvedAndTheRegisteredNominalMask) {
    // Which mask to hand the fit: both against the truth at the noise of a Focus average.
    const Psf psf = sensorPsf();
    for (const double noise : {0.003, 0.01}) {
        const Scene s = scene(Map{0.5, 1.01, 1.01, 0.2, -0.15}, noise, 77);
        const auto deconvolved = calibrateMask(s.focus, nullptr, psf, s.nominal);
        MaskCalibrationOptions options;
        options.source = MaskSource::kRegisteredNominal;
        const auto registered = calibrateMask(s.focus, nullptr, psf, s.nominal, options);
        ASSERT_TRUE(deconvolved && registered);
        EXPECT_EQ(deconvolved->source, MaskSource::kDeconvolved);
        EXPECT_EQ(registered->source, MaskSource::kRegisteredNominal);
        const double a = pearson(deconvolved->mask, s.truth);
        const double b = pearson(registered->mask, s.truth);
        std::printf(
            "noise %.3f: correlation with the truth: deconvolved %.5f, registered nominal "
            "%.5f; nominal as it is %.5f\n",
            noise, a, b, pearson(s.nominal, s.truth));
        EXPECT_GT(a, 0.98);
        EXPECT_GT(b, 0.98);
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
