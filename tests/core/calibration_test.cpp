#include <cup/core/calibration.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr std::size_t kMaskSize = 128;
constexpr std::size_t kFrames = 32;  // the sensor is kMaskSize + kFrames − 1 rows tall
constexpr double kOnLevel = 1000.0;  // ADU of an on mirror, dark-subtracted
constexpr double kSensorSigma = 0.6;
constexpr double kMaskSigma = 0.3;

// ------------------------------------------------------------------ a small optics model

// 1-D taps of (box ∗ box ∗ Gaussian σ)(m − shift), m = −radius..radius: a pixel-sized mirror
// imaged onto a pixel, blurred and shifted. The box pair makes a sub-pixel shift a linear
// interpolation, whose centroid is exactly `shift`.
std::vector<double> imagingTaps(double sigma, double shift, int radius) {
    constexpr int kSteps = 2000;
    std::vector<double> taps(static_cast<std::size_t>(2 * radius + 1), 0.0);
    for (int m = -radius; m <= radius; ++m) {
        double sum = 0.0;
        for (int s = 0; s < kSteps; ++s) {
            const double u = -1.0 + 2.0 * (s + 0.5) / kSteps;  // the triangle's support
            const double z = m - shift - u;
            sum += (1.0 - std::abs(u)) * std::exp(-z * z / (2 * sigma * sigma));
        }
        taps[static_cast<std::size_t>(m + radius)] =
            sum * (2.0 / kSteps) / (std::sqrt(2 * std::numbers::pi) * sigma);
    }
    return taps;
}

// A Gaussian sampled at whole pixels, normalised: the sensor blur as the PSF fit models it.
std::vector<double> sampledGaussianTaps(double sigma, int radius) {
    std::vector<double> taps(static_cast<std::size_t>(2 * radius + 1));
    double total = 0.0;
    for (int m = -radius; m <= radius; ++m) {
        total += taps[static_cast<std::size_t>(m + radius)] =
            std::exp(-m * m / (2 * sigma * sigma));
    }
    for (double& t : taps) t /= total;
    return taps;
}

// out(i, j) = Σ k_y(a) k_x(b) in(i − a, j − b), zero outside.
Image convolve(const Image& in, const std::vector<double>& rows, const std::vector<double>& cols) {
    const auto h = static_cast<int>(in.height());
    const auto w = static_cast<int>(in.width());
    const int ry = static_cast<int>(rows.size() / 2);
    const int rx = static_cast<int>(cols.size() / 2);
    Image across(in.height(), in.width());
    Image out(in.height(), in.width());
    for (int i = 0; i < h; ++i) {
        for (int j = 0; j < w; ++j) {
            double s = 0.0;
            for (int b = -rx; b <= rx; ++b) {
                if (j - b >= 0 && j - b < w)
                    s += cols[static_cast<std::size_t>(b + rx)] * in.at(i, j - b);
            }
            across.at(i, j) = static_cast<float>(s);
        }
    }
    for (int i = 0; i < h; ++i) {
        for (int j = 0; j < w; ++j) {
            double s = 0.0;
            for (int a = -ry; a <= ry; ++a) {
                if (i - a >= 0 && i - a < h)
                    s += rows[static_cast<std::size_t>(a + ry)] * across.at(i - a, j);
            }
            out.at(i, j) = static_cast<float>(s);
        }
    }
    return out;
}

Image randomMask(unsigned seed, std::size_t size = kMaskSize) {
    std::mt19937 rng(seed);
    std::bernoulli_distribution on(0.5);
    Image mask(size, size);
    for (std::size_t p = 0; p < mask.size(); ++p) mask.data()[p] = on(rng) ? 1.0f : 0.0f;
    return mask;
}

// The mask as the scene sees it: DMD imaging blur σ_m and a registration shift (rows, cols).
Image maskOnScene(const Image& nominal, double shiftRows, double shiftCols) {
    return convolve(nominal, imagingTaps(kMaskSigma, shiftRows, 4),
                    imagingTaps(kMaskSigma, shiftCols, 4));
}

void addNoise(Image& image, double sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, sigma);
    for (std::size_t p = 0; p < image.size(); ++p) {
        image.data()[p] = static_cast<float>(image.data()[p] + noise(rng));
    }
}

// Focus mode: the scene-side mask (× illumination) in rows 0..H−1 of the sensor, sensor blur.
Image focusImage(const Image& onScene, double noiseAdu, unsigned seed,
                 const Image* illumination = nullptr) {
    Image sensor(onScene.height() + kFrames - 1, onScene.width());
    for (std::size_t i = 0; i < onScene.height(); ++i) {
        for (std::size_t j = 0; j < onScene.width(); ++j) {
            const double light = illumination ? illumination->at(i, j) : 1.0;
            sensor.at(i, j) = static_cast<float>(kOnLevel * light * onScene.at(i, j));
        }
    }
    const auto blur = sampledGaussianTaps(kSensorSigma, 4);
    Image out = convolve(sensor, blur, blur);
    addNoise(out, noiseAdu, seed);
    return out;
}

double pearson(const Image& a, const Image& b) {
    double ma = 0.0;
    double mb = 0.0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        ma += a.data()[p];
        mb += b.data()[p];
    }
    ma /= static_cast<double>(a.size());
    mb /= static_cast<double>(b.size());
    double ab = 0.0;
    double aa = 0.0;
    double bb = 0.0;
    for (std::size_t p = 0; p < a.size(); ++p) {
        const double x = a.data()[p] - ma;
        const double y = b.data()[p] - mb;
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    return ab / std::sqrt(aa * bb);
}

Image maskRows(const Image& sensor, std::size_t rows) {
    Image out(rows, sensor.width());
    std::copy(sensor.data(), sensor.data() + out.size(), out.data());
    return out;
}

// A point source's Focus-mode image: the sensor blur itself, at a sub-pixel position.
Image pointImage(double sigma, double x0, double y0, double amplitude, double noise,
                 unsigned seed) {
    Image image(48, 48);
    for (std::size_t i = 0; i < image.height(); ++i) {
        for (std::size_t j = 0; j < image.width(); ++j) {
            const double dx = static_cast<double>(j) - x0;
            const double dy = static_cast<double>(i) - y0;
            image.at(i, j) = static_cast<float>(
                amplitude * std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma)) + 4.0);
        }
    }
    addNoise(image, noise, seed);
    return image;
}

Psf measuredSensorPsf() {
    auto psf = estimatePsf(pointImage(kSensorSigma, 23.0, 24.0, 2000.0, 3.0, 99));
    EXPECT_TRUE(psf) << psf.error().describe();
    return std::move(psf).value();
}

// ------------------------------------------------------------------ dark frames

RawFrame rawFrame(std::size_t h, std::size_t w, std::vector<std::uint16_t> pixels) {
    return RawFrame{h, w, std::move(pixels)};
}

TEST(Calibration, AverageFramesGivesPerPixelMeanAndStd) {
    const std::vector<RawFrame> frames = {
        rawFrame(1, 2, {100, 65535}), rawFrame(1, 2, {102, 65535}), rawFrame(1, 2, {104, 65532})};
    const auto dark = averageFrames(frames);
    ASSERT_TRUE(dark) << dark.error().describe();
    EXPECT_EQ(dark->frames, 3u);
    EXPECT_FLOAT_EQ(dark->mean.at(0, 0), 102.0f);
    EXPECT_FLOAT_EQ(dark->mean.at(0, 1), 65534.0f);
    EXPECT_FLOAT_EQ(dark->std.at(0, 0), 2.0f);  // sample std of 100, 102, 104
    EXPECT_NEAR(dark->std.at(0, 1), std::sqrt(3.0), 1e-4);
    EXPECT_DOUBLE_EQ(dark->meanAdu, (102.0 + 65534.0) / 2);
    EXPECT_NEAR(dark->stdAdu, std::sqrt((4.0 + 3.0) / 2), 1e-6);
    EXPECT_NEAR(dark->spatialStdAdu, (65534.0 - 102.0) / std::sqrt(2.0), 1e-6);
    EXPECT_EQ(dark->saturatedPixels, 1u);
}

TEST(Calibration, OneFrameAveragesToItselfWithZeroStd) {
    const auto dark = averageFrames({rawFrame(2, 1, {7, 9})});
    ASSERT_TRUE(dark);
    EXPECT_FLOAT_EQ(dark->mean.at(1, 0), 9.0f);
    EXPECT_FLOAT_EQ(dark->std.at(1, 0), 0.0f);
    EXPECT_DOUBLE_EQ(dark->stdAdu, 0.0);
}

TEST(Calibration, AverageFramesRejectsBadInput) {
    EXPECT_FALSE(averageFrames({}));
    const auto mixed = averageFrames({rawFrame(1, 2, {1, 2}), rawFrame(2, 1, {1, 2})});
    ASSERT_FALSE(mixed);
    EXPECT_EQ(mixed.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(mixed.error().message.find("frame 1"), std::string::npos);
    EXPECT_FALSE(averageFrames({rawFrame(2, 2, {1, 2, 3})}));
    EXPECT_FALSE(averageFrames({rawFrame(0, 2, {})}));
}

TEST(Calibration, SubtractDarkGivesFloatThatMayGoNegative) {
    Image dark(1, 3);
    dark.at(0, 0) = 100.5f;
    dark.at(0, 1) = 100.0f;
    dark.at(0, 2) = 99.0f;
    const auto light = subtractDark(rawFrame(1, 3, {98, 100, 65535}), dark);
    ASSERT_TRUE(light);
    EXPECT_FLOAT_EQ(light->at(0, 0), -2.5f);
    EXPECT_FLOAT_EQ(light->at(0, 1), 0.0f);
    EXPECT_FLOAT_EQ(light->at(0, 2), 65436.0f);
    const auto averaged = subtractDark(*light, dark);
    ASSERT_TRUE(averaged);
    EXPECT_FLOAT_EQ(averaged->at(0, 0), -103.0f);
    EXPECT_FALSE(subtractDark(rawFrame(1, 2, {1, 2}), dark));
    EXPECT_FALSE(subtractDark(Image(3, 1), dark));
}

// ------------------------------------------------------------------ PSF

TEST(Calibration, PsfSigmaRecoveredOnANoisySpot) {
    // Peak 1000 ADU over noise 3 ADU (SNR ≈ 330); measured |σ error| ≤ 0.004 px.
    unsigned seed = 1;
    for (const double sigma : {0.6, 1.0, 1.7}) {
        for (const auto& [x0, y0] : {std::pair{22.3, 25.8}, std::pair{24.5, 20.05}}) {
            SCOPED_TRACE("sigma=" + std::to_string(sigma) + " x0=" + std::to_string(x0));
            const auto psf = estimatePsf(pointImage(sigma, x0, y0, 1000.0, 3.0, ++seed));
            ASSERT_TRUE(psf) << psf.error().describe();
            EXPECT_NEAR(psf->sigmaPx, sigma, 0.02);
            EXPECT_LT(psf->sigmaStderrPx, 0.005);
            EXPECT_NEAR(psf->centreX, x0, 0.02);
            EXPECT_NEAR(psf->centreY, y0, 0.02);
            EXPECT_NEAR(psf->amplitude, 1000.0, 20.0);
            EXPECT_NEAR(psf->background, 4.0, 1.0);
            EXPECT_TRUE(psf->warnings.empty());

            const Image& k = psf->kernel;
            ASSERT_EQ(k.height() % 2, 1u);
            ASSERT_EQ(k.width(), k.height());
            EXPECT_GE(static_cast<double>(k.height()), 2 * 3 * sigma + 1);
            double total = 0.0;
            for (std::size_t p = 0; p < k.size(); ++p) total += k.data()[p];
            EXPECT_NEAR(total, 1.0, 1e-5);
            const std::size_t c = k.height() / 2;
            EXPECT_EQ(std::max_element(k.data(), k.data() + k.size()) - k.data(),
                      static_cast<std::ptrdiff_t>(c * k.width() + c));
            EXPECT_FLOAT_EQ(k.at(c, c + 1), k.at(c + 1, c));  // round
        }
    }
}

TEST(Calibration, PsfStandardErrorMatchesTheScatter) {
    // A faint spot (SNR ≈ 30): the σ error over seeds stays within a few stderr and 0.05 px.
    double worstPull = 0.0;
    for (unsigned seed = 0; seed < 8; ++seed) {
        const auto psf = estimatePsf(pointImage(0.6, 23.2, 22.7, 100.0, 3.0, 40 + seed));
        ASSERT_TRUE(psf) << psf.error().describe();
        EXPECT_NEAR(psf->sigmaPx, 0.6, 0.05);
        worstPull = std::max(worstPull, std::abs(psf->sigmaPx - 0.6) / psf->sigmaStderrPx);
    }
    EXPECT_LT(worstPull, 4.0);
}

TEST(Calibration, FaintPsfSpotWarns) {
    const auto psf = estimatePsf(pointImage(1.0, 23.0, 23.0, 45.0, 3.0, 5));
    ASSERT_TRUE(psf) << psf.error().describe();
    EXPECT_FALSE(psf->warnings.empty());
}

TEST(Calibration, PsfRejectsImagesWithoutAUsableSpot) {
    Image noise(48, 48);
    addNoise(noise, 3.0, 8);
    const auto none = estimatePsf(noise);
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(none.error().message.find("no spot"), std::string::npos);

    EXPECT_FALSE(estimatePsf(pointImage(0.8, 1.0, 20.0, 1000.0, 3.0, 9)));  // at the edge
    EXPECT_FALSE(estimatePsf(Image(5, 5)));
    Image bad = pointImage(0.8, 20.0, 20.0, 1000.0, 3.0, 10);
    bad.at(3, 4) = std::numeric_limits<float>::quiet_NaN();
    const auto nan = estimatePsf(bad);
    ASSERT_FALSE(nan);
    EXPECT_NE(nan.error().message.find("row 3, column 4"), std::string::npos);
}

// ------------------------------------------------------------------ mask

struct MaskScene {
    Image nominal;
    Image truth;  // the mask as the scene sees it (DMD blur and shift)
    Image focus;  // what the sensor records in Focus mode
};

MaskScene maskScene(double shiftRows, double shiftCols, double noiseFraction, unsigned seed) {
    MaskScene s;
    s.nominal = randomMask(seed);
    s.truth = maskOnScene(s.nominal, shiftRows, shiftCols);
    s.focus = focusImage(s.truth, noiseFraction * kOnLevel, seed + 1000);
    return s;
}

// The measured image as it is, normalised: what a calibration without deconvolution gives.
Image rawMeasurement(const MaskScene& s) {
    Image out = maskRows(s.focus, kMaskSize);
    for (std::size_t p = 0; p < out.size(); ++p) {
        out.data()[p] = static_cast<float>(out.data()[p] / kOnLevel);
    }
    return out;
}

TEST(Calibration, DeconvolvedMaskMatchesTheSceneMaskBetterThanTheRawImage) {
    // Measured (1 % noise): correlation with the truth 0.992 deconvolved vs 0.931 raw.
    const MaskScene s = maskScene(0.2, -0.15, 0.01, 21);
    const auto cal = calibrateMask(s.focus, nullptr, measuredSensorPsf(), s.nominal);
    ASSERT_TRUE(cal) << cal.error().describe();
    ASSERT_EQ(cal->mask.height(), kMaskSize);
    ASSERT_EQ(cal->mask.width(), kMaskSize);
    const double calibrated = pearson(cal->mask, s.truth);
    const double raw = pearson(rawMeasurement(s), s.truth);
    EXPECT_GT(calibrated, 0.985);
    EXPECT_LT(raw, 0.94);
    EXPECT_GT(calibrated - raw, 0.045);

    EXPECT_NEAR(cal->shiftRowsPx, 0.2, 0.05);
    EXPECT_NEAR(cal->shiftColumnsPx, -0.15, 0.05);
    // √(0.6² + 0.3²) plus the sub-pixel interpolation's spread; after deconvolution ≈ σ_m's.
    EXPECT_GT(cal->blurPxEstimate, 0.68);
    EXPECT_LT(cal->blurPxEstimate, 0.85);
    EXPECT_LT(cal->residualBlurPx, cal->blurPxEstimate - 0.15);
    EXPECT_GT(cal->correlationWithNominal, 0.8);
    EXPECT_NEAR(cal->noiseStd, 0.01 * kOnLevel, 0.1 * 0.01 * kOnLevel);  // from the unlit rows
    EXPECT_TRUE(cal->warnings.empty());
    const auto [low, high] =
        std::minmax_element(cal->mask.data(), cal->mask.data() + cal->mask.size());
    EXPECT_GE(*low, 0.0f);
    EXPECT_LE(*high, 1.0f);
}

TEST(Calibration, WienerIsTheDeconvolutionThatMatchesTheTruthBest) {
    // The choice of the default, measured against the truth (correlation, 1 % noise):
    // Wiener 0.992, Richardson–Lucy (20 iterations) 0.990, none 0.931.
    for (const double noise : {0.005, 0.01}) {
        SCOPED_TRACE("noise=" + std::to_string(noise));
        const MaskScene s = maskScene(0.2, -0.15, noise, 31);
        const Psf psf = measuredSensorPsf();
        const auto score = [&](Deconvolution method) {
            MaskCalibrationOptions options;
            options.method = method;
            const auto cal = calibrateMask(s.focus, nullptr, psf, s.nominal, options);
            EXPECT_TRUE(cal) << cal.error().describe();
            return cal ? pearson(cal->mask, s.truth) : 0.0;
        };
        const double wiener = score(Deconvolution::kWiener);
        EXPECT_GE(wiener, score(Deconvolution::kRichardsonLucy));
        EXPECT_GT(wiener, score(Deconvolution::kNone) + 0.04);
        EXPECT_EQ(MaskCalibrationOptions{}.method, Deconvolution::kWiener);
    }
}

TEST(Calibration, MaskShiftRecoveredToAFewHundredthsOfAPixel) {
    unsigned seed = 40;
    for (const auto& [dy, dx] : {std::pair{0.0, 0.0}, std::pair{-0.4, 0.3}, std::pair{1.3, -0.7}}) {
        SCOPED_TRACE("shift=" + std::to_string(dy) + "," + std::to_string(dx));
        const MaskScene s = maskScene(dy, dx, 0.01, ++seed);
        const auto cal = calibrateMask(s.focus, nullptr, measuredSensorPsf(), s.nominal);
        ASSERT_TRUE(cal) << cal.error().describe();
        EXPECT_NEAR(cal->shiftRowsPx, dy, 0.05);
        EXPECT_NEAR(cal->shiftColumnsPx, dx, 0.05);
        EXPECT_GT(pearson(cal->mask, s.truth), 0.985);
        EXPECT_EQ(cal->warnings.empty(), std::hypot(dy, dx) <= 1.0);  // > 1 px warns
    }
}

TEST(Calibration, FlatFieldTakesOutUnevenIllumination) {
    // Illumination falling to 40 % at the corners; the flat field is the same scene with the
    // DMD all on.
    Image illumination(kMaskSize, kMaskSize);
    Image allOn(kMaskSize, kMaskSize);
    for (std::size_t i = 0; i < kMaskSize; ++i) {
        for (std::size_t j = 0; j < kMaskSize; ++j) {
            const double u = (static_cast<double>(i) - 60.0) / 64.0;
            const double v = (static_cast<double>(j) - 70.0) / 64.0;
            illumination.at(i, j) = static_cast<float>(0.4 + 0.6 * std::exp(-(u * u + v * v)));
            allOn.at(i, j) = 1.0f;
        }
    }
    const Image nominal = randomMask(51);
    const Image truth = maskOnScene(nominal, 0.2, -0.15);
    const Image focus = focusImage(truth, 0.005 * kOnLevel, 52, &illumination);
    const Image flat = focusImage(allOn, 0.005 * kOnLevel, 53, &illumination);
    const Psf psf = measuredSensorPsf();
    const auto withFlat = calibrateMask(focus, &flat, psf, nominal);
    const auto without = calibrateMask(focus, nullptr, psf, nominal);
    ASSERT_TRUE(withFlat) << withFlat.error().describe();
    ASSERT_TRUE(without) << without.error().describe();
    EXPECT_GT(pearson(withFlat->mask, truth), 0.985);
    EXPECT_GT(pearson(withFlat->mask, truth), pearson(without->mask, truth) + 0.02);
    EXPECT_NEAR(withFlat->shiftRowsPx, 0.2, 0.05);
    EXPECT_NEAR(withFlat->shiftColumnsPx, -0.15, 0.05);
}

TEST(Calibration, MaskImageWithoutUnlitRowsAssumesTheNoise) {
    const MaskScene s = maskScene(0.2, -0.15, 0.01, 61);
    const auto cal =
        calibrateMask(maskRows(s.focus, kMaskSize), nullptr, measuredSensorPsf(), s.nominal);
    ASSERT_TRUE(cal) << cal.error().describe();
    EXPECT_FALSE(cal->warnings.empty());
    EXPECT_GT(pearson(cal->mask, s.truth), 0.98);
}

TEST(Calibration, WrongMaskOnTheDmdIsFlagged) {
    const MaskScene s = maskScene(0.2, -0.15, 0.01, 71);
    const auto cal = calibrateMask(s.focus, nullptr, measuredSensorPsf(), randomMask(72));
    if (!cal) {
        EXPECT_EQ(cal.error().code, ErrorCode::kInvalidParams);  // no mask seen: also a refusal
        return;
    }
    EXPECT_LT(cal->correlationWithNominal, 0.5);
    EXPECT_FALSE(cal->warnings.empty());
}

TEST(Calibration, MaskCalibrationRejectsBadInput) {
    const MaskScene s = maskScene(0.2, -0.15, 0.01, 81);
    const Psf psf = measuredSensorPsf();
    const auto field = [](const Expected<MaskCalibration>& c) {
        return c ? std::string("ok") : std::get<std::string>(c.error().data.at("field"));
    };
    EXPECT_EQ(field(calibrateMask(Image(kMaskSize + 31, kMaskSize - 1), nullptr, psf, s.nominal)),
              "focus_image");
    EXPECT_EQ(field(calibrateMask(maskRows(s.focus, kMaskSize - 1), nullptr, psf, s.nominal)),
              "focus_image");
    const Image smallFlat(4, 4);
    EXPECT_EQ(field(calibrateMask(s.focus, &smallFlat, psf, s.nominal)), "flat_field");
    EXPECT_EQ(field(calibrateMask(s.focus, nullptr, Psf{}, s.nominal)), "psf");
    Image flatMask(kMaskSize, kMaskSize);
    flatMask.fill(1.0f);
    EXPECT_EQ(field(calibrateMask(s.focus, nullptr, psf, flatMask)), "nominal_mask");
    Image dark(kMaskSize + kFrames - 1, kMaskSize);
    addNoise(dark, 3.0, 82);
    const auto unlit = calibrateMask(dark, nullptr, psf, s.nominal);
    EXPECT_EQ(field(unlit), "focus_image");
    Image broken = s.focus;
    broken.at(5, 6) = std::numeric_limits<float>::infinity();
    EXPECT_EQ(field(calibrateMask(broken, nullptr, psf, s.nominal)), "focus_image");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
