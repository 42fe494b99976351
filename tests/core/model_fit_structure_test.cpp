// What χ² alone misses (model_fit_structure.h): a stray-light gradient is measured where no
// light spring is and taken out, so Ω stays right; a smooth gain map across the sensor leaves
// a structured residual, and the fit is then within 1 % or untrusted with a warning that names
// it. Frames: the fit's own forward model at known parameters, plus the flaw, plus noise.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include <cup/core/mask.h>
#include <cup/core/model_fit.h>
#include <cup/core/units.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using units::fsToSeconds;
using units::psToSeconds;

constexpr std::size_t kSize = 96, kFrames = 16;
constexpr double kGain = 0.5, kExcessNoise = 1.5, kReadNoise = 3.0;
const LightSpringSource kSource{1, -1, psToSeconds(40), fsToSeconds(48)};
const ModelFitGeometry kGeometry{kFrames, 1, psToSeconds(4)};

double chirp() {
    return 4 * std::numbers::ln2 / (kSource.tau * kSource.tau) *
           std::sqrt(kSource.tau * kSource.tau / (kSource.tau0 * kSource.tau0) - 1);
}

LightSpringModelParameters truth(double delayFs) {
    LightSpringModelParameters p;
    p.deltaOmega = chirp() * fsToSeconds(delayFs);
    p.phase = 0.7;
    p.envelopeCentre = psToSeconds(1.3);
    p.pulseWidth = kSource.tau;
    p.beamRadius1 = 10;
    p.beamRadius2 = 10.6;
    p.amplitude1 = 1;
    p.amplitude2 = 0.85;
    p.centreX = 49.2;
    p.centreY = 46.8;
    p.blurSigma = 0.6;
    return p;
}

Image mask() {
    auto m = randomBinaryMask(kSize, kSize, 7, 0.5);
    EXPECT_TRUE(m);
    return std::move(m).value();
}

// The clean frame scaled to `peakAdu` at its brightest pixel.
Image cleanFrame(LightSpringModelParameters p, const Image& m, double peakAdu) {
    auto probe = predictLightSpringMeasurement(p, m, kGeometry, kSource);
    EXPECT_TRUE(probe);
    float peak = 0;
    for (std::size_t k = 0; k < probe->size(); ++k) peak = std::max(peak, probe->data()[k]);
    const double k = std::sqrt(peakAdu / peak);
    p.amplitude1 *= k;
    p.amplitude2 *= k;
    auto frame = predictLightSpringMeasurement(p, m, kGeometry, kSource);
    EXPECT_TRUE(frame);
    return std::move(frame).value();
}

Image noisy(const Image& clean, std::uint32_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> unit(0.0, 1.0);
    Image out(clean.height(), clean.width());
    for (std::size_t q = 0; q < clean.size(); ++q) {
        const double m = std::max(0.0, static_cast<double>(clean.data()[q]));
        const double sd = std::sqrt(kGain * kExcessNoise * m + kGain * kGain * kReadNoise * kReadNoise);
        out.data()[q] = static_cast<float>(m + sd * unit(rng));
    }
    return out;
}

ModelFitResult fit(Image measurement, const Image& m, bool removeGradient = true) {
    ModelFitInput in;
    in.measurement = std::move(measurement);
    in.mask = m;
    in.geometry = kGeometry;
    in.source = kSource;
    in.noise = {kGain, kExcessNoise, kReadNoise};
    in.options.removeBackgroundGradient = removeGradient;
    in.options.predictMeasurement = false;
    auto r = fitLightSpring(in);
    EXPECT_TRUE(r) << r.error().describe();
    return r ? std::move(r).value() : ModelFitResult{};
}

bool warns(const ModelFitResult& r, const std::string& phrase) {
    for (const std::string& w : r.warnings) {
        if (w.find(phrase) != std::string::npos) return true;
    }
    return false;
}

std::string describe(const ModelFitResult& r, double theory) {
    std::string s = "error " + std::to_string(100 * (r.omega - theory) / std::abs(theory)) +
                    " %, χ² " + std::to_string(r.reducedChi2Roi) +
                    (r.trusted ? ", trusted" : ", untrusted");
    for (const std::string& w : r.warnings) s += "\n  " + w;
    return s;
}

TEST(ModelFitStructure, NoiseAloneRaisesNoStructureWarning) {
    const Image m = mask();
    const double theory = chirp() * fsToSeconds(60) / 2;
    for (std::uint32_t seed = 1; seed <= 3; ++seed) {
        const ModelFitResult r = fit(noisy(cleanFrame(truth(60), m, 1000), seed), m);
        SCOPED_TRACE(describe(r, theory));
        EXPECT_TRUE(r.trusted);
        EXPECT_FALSE(warns(r, "structure"));
        EXPECT_FALSE(warns(r, "background gradient"));
    }
}

TEST(ModelFitStructure, StrayLightGradientIsTakenOutAndOmegaStaysRight) {
    const Image m = mask();
    const double theory = chirp() * fsToSeconds(60) / 2;
    Image frame = cleanFrame(truth(60), m, 1000);
    // 4 % of the peak across the frame, rising toward the lower right.
    const double rise = 40;
    const double span = static_cast<double>(frame.width() - 1 + frame.height() - 1);
    for (std::size_t i = 0; i < frame.height(); ++i) {
        for (std::size_t j = 0; j < frame.width(); ++j) {
            frame.at(i, j) += static_cast<float>(rise * static_cast<double>(i + j) / span);
        }
    }
    const Image measured = noisy(frame, 4);
    const ModelFitResult kept = fit(measured, m, false);
    const ModelFitResult removed = fit(measured, m);
    SCOPED_TRACE("left in: " + describe(kept, theory) + "\ntaken out: " + describe(removed, theory));
    EXPECT_TRUE(warns(removed, "background gradient of"));
    EXPECT_TRUE(removed.trusted);
    EXPECT_LT(std::abs(removed.omega - theory), 0.01 * std::abs(theory));
    // Left in, the gradient shows in the residual or in Ω: never a trusted number 1 % off.
    EXPECT_TRUE(!kept.trusted || std::abs(kept.omega - theory) < 0.01 * std::abs(theory));
}

TEST(ModelFitStructure, SmoothGainMapIsWithinOnePercentOrNamed) {
    const Image m = mask();
    const double theory = chirp() * fsToSeconds(60) / 2;
    Image frame = cleanFrame(truth(60), m, 1000);
    // 10 % rms, smooth over ~ a beam radius, fixed on the sensor.
    for (std::size_t i = 0; i < frame.height(); ++i) {
        for (std::size_t j = 0; j < frame.width(); ++j) {
            const double n = std::sqrt(2.0) * std::sin(0.21 * static_cast<double>(j) + 0.4) *
                             std::cos(0.17 * static_cast<double>(i) - 0.3) * std::sqrt(2.0);
            frame.at(i, j) *= static_cast<float>(1 + 0.10 * n);
        }
    }
    const ModelFitResult r = fit(noisy(frame, 5), m);
    SCOPED_TRACE(describe(r, theory));
    EXPECT_FALSE(r.trusted);
    EXPECT_TRUE(warns(r, "structure") || warns(r, "does not describe")) ;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
