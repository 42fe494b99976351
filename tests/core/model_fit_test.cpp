// The model-fit route to Ω, checked against a second, brute-force implementation of the same
// measurement written here without any of core's model code: the scene rendered at many
// instants per frame, masked, shifted by the fractional sweep offset (linear interpolation),
// summed, blurred and made noisy.

#include <cup/core/mask.h>
#include <cup/core/model_fit.h>
#include <cup/core/units.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using units::fsToSeconds;
using units::psToSeconds;

constexpr double kPi = std::numbers::pi;
constexpr double kGain = 0.5;
constexpr double kExcessNoise = 1.5;
constexpr double kReadNoise = 3.0;

// The lab of these tests: small enough to fit in milliseconds, with every effect of the default
// world (unequal arms, offset centres, ellipticity, jitter, blur after the sweep).
struct Lab {
    std::size_t size = 96;
    std::size_t frames = 16;
    double shear = 1;
    double frameInterval = psToSeconds(4);  // 16 × 4 ps spans the default world's 64 ps
    LightSpringSource source{1, -1, psToSeconds(40), fsToSeconds(48)};
    std::uint64_t maskSeed = 7;
};

double chirpOf(const LightSpringSource& s) {
    return 4 * std::numbers::ln2 / (s.tau * s.tau) *
           std::sqrt(s.tau * s.tau / (s.tau0 * s.tau0) - 1);
}

double beamRadiusFor(const Lab& lab) {
    const int lm = std::max(std::abs(lab.source.l1), std::abs(lab.source.l2));
    return 0.6 * static_cast<double>(lab.size) / 2 / (std::sqrt(lm / 2.0) + 1.2);
}

LightSpringModelParameters worldParameters(const Lab& lab, double delayFs) {
    LightSpringModelParameters p;
    p.deltaOmega = chirpOf(lab.source) * fsToSeconds(delayFs);
    p.phase = 0.7;
    p.envelopeCentre = psToSeconds(1.3);  // trigger jitter
    p.pulseWidth = lab.source.tau;
    const double w = beamRadiusFor(lab);
    p.amplitude1 = 1;
    p.beamRadius1 = w;
    p.amplitude2 = 0.85;
    p.beamRadius2 = 1.08 * w;
    const double middle = (static_cast<double>(lab.size) - 1) / 2;
    p.centreX = middle + 3.2;
    p.centreY = middle + 1.7;  // 1.7 px below the middle: y = −1.7
    p.armOffsetX = 0.2;
    p.armOffsetY = -0.22;
    p.ellipticity = 0.03;
    p.ellipticityAxis = 0.4;
    p.background = 0;
    p.blurSigma = 0.6;
    return p;
}

Image labMask(const Lab& lab) {
    auto m = randomBinaryMask(lab.size, lab.size, lab.maskSeed, 0.5);
    EXPECT_TRUE(m);
    return std::move(m).value();
}

// --- the reference forward model -------------------------------------------------------------

struct ArmSample {
    double amplitude;
    double angle;
};

// Field amplitude and phase angle of one arm at y-up position (x, y) from the beam centre.
ArmSample armAt(double x, double y, int charge, double a, double w, double cx, double cy,
                double eps, double axis) {
    const double px = x - cx, py = y - cy;
    // Into the ellipse's frame, squeeze its axes by 1 ± ε, and back.
    const double c = std::cos(axis), s = std::sin(axis);
    const double u = (c * px + s * py) / (1 + eps);
    const double v = (-s * px + c * py) / (1 - eps);
    const double sx = c * u - s * v, sy = s * u + c * v;
    const double r = std::hypot(sx, sy);
    const int n = std::abs(charge);
    return {a * std::pow(std::sqrt(2.0) * r / w, n) * std::exp(-r * r / (w * w)),
            charge * std::atan2(sy, sx)};
}

Image blurImage(const Image& in, double sigma) {
    const int radius = std::max(1, static_cast<int>(std::ceil(6 * sigma)));
    std::vector<double> g(static_cast<std::size_t>(2 * radius + 1));
    double sum = 0;
    for (int d = -radius; d <= radius; ++d) {
        g[static_cast<std::size_t>(d + radius)] = std::exp(-0.5 * d * d / (sigma * sigma));
        sum += g[static_cast<std::size_t>(d + radius)];
    }
    for (double& v : g) v /= sum;
    const long rows = static_cast<long>(in.height()), cols = static_cast<long>(in.width());
    Image tmp(in.height(), in.width()), out(in.height(), in.width());
    for (long i = 0; i < rows; ++i) {
        for (long j = 0; j < cols; ++j) {
            double acc = 0;
            for (int d = -radius; d <= radius; ++d) {
                const long jj = j - d;
                if (jj >= 0 && jj < cols) {
                    acc += g[static_cast<std::size_t>(d + radius)] *
                           in.at(static_cast<std::size_t>(i), static_cast<std::size_t>(jj));
                }
            }
            tmp.at(static_cast<std::size_t>(i), static_cast<std::size_t>(j)) =
                static_cast<float>(acc);
        }
    }
    for (long i = 0; i < rows; ++i) {
        for (long j = 0; j < cols; ++j) {
            double acc = 0;
            for (int d = -radius; d <= radius; ++d) {
                const long ii = i - d;
                if (ii >= 0 && ii < rows) {
                    acc += g[static_cast<std::size_t>(d + radius)] *
                           tmp.at(static_cast<std::size_t>(ii), static_cast<std::size_t>(j));
                }
            }
            out.at(static_cast<std::size_t>(i), static_cast<std::size_t>(j)) =
                static_cast<float>(acc);
        }
    }
    return out;
}

// Noise-free measurement by brute force: `substeps` instants per frame.
Image referenceMeasurement(const Lab& lab, const LightSpringModelParameters& p, const Image& mask,
                           int substeps) {
    const std::size_t h = lab.size, w = lab.size, b = lab.frames;
    const auto rows =
        h + static_cast<std::size_t>(std::llround(lab.shear * static_cast<double>(b - 1)));
    const int l1 = lab.source.l1, l2 = lab.source.l2;
    std::vector<double> e1(h * w), e2(h * w), phi(h * w), m(h * w);
    for (std::size_t i = 0; i < h; ++i) {
        for (std::size_t j = 0; j < w; ++j) {
            const double x = static_cast<double>(j) - p.centreX;
            const double y = p.centreY - static_cast<double>(i);
            const ArmSample a1 = armAt(x, y, l1, p.amplitude1, p.beamRadius1, -p.armOffsetX / 2,
                                       -p.armOffsetY / 2, p.ellipticity, p.ellipticityAxis);
            const ArmSample a2 = armAt(x, y, l2, p.amplitude2, p.beamRadius2, p.armOffsetX / 2,
                                       p.armOffsetY / 2, p.ellipticity, p.ellipticityAxis);
            e1[i * w + j] = a1.amplitude;
            e2[i * w + j] = a2.amplitude;
            phi[i * w + j] = a1.angle - a2.angle;
            m[i * w + j] = mask.at(i, j);
        }
    }
    const double delay = p.deltaOmega / chirpOf(lab.source);
    const double fieldRate = 2 * std::numbers::ln2 / (p.pulseWidth * p.pulseWidth);
    std::vector<double> sum(rows * w, 0.0);
    std::vector<double> scene(h * w);
    for (std::size_t k = 0; k < b; ++k) {
        for (int sub = 0; sub < substeps; ++sub) {
            const double frame = static_cast<double>(k) - (static_cast<double>(b) - 1) / 2 +
                                 (sub + 0.5) / substeps - 0.5;
            const double t = frame * lab.frameInterval;
            const double g1 = std::exp(-fieldRate * std::pow(t - p.envelopeCentre + delay / 2, 2));
            const double g2 = std::exp(-fieldRate * std::pow(t - p.envelopeCentre - delay / 2, 2));
            const double beat = p.deltaOmega * t + p.phase;
            for (std::size_t q = 0; q < h * w; ++q) {
                const double f1 = g1 * e1[q], f2 = g2 * e2[q];
                scene[q] = m[q] * (f1 * f1 + f2 * f2 + 2 * f1 * f2 * std::cos(phi[q] - beat));
            }
            const double offset = lab.shear * (frame + (static_cast<double>(b) - 1) / 2);
            const double whole = std::floor(offset);
            const double frac = offset - whole;
            for (std::size_t i = 0; i < h; ++i) {
                const long r = static_cast<long>(i) + static_cast<long>(whole);
                for (int part = 0; part < 2; ++part) {
                    const long rr = r + part;
                    if (rr < 0 || rr >= static_cast<long>(rows)) continue;
                    const double share = (part == 0 ? 1 - frac : frac) / substeps;
                    double* out = sum.data() + static_cast<std::size_t>(rr) * w;
                    const double* in = scene.data() + i * w;
                    for (std::size_t j = 0; j < w; ++j) out[j] += share * in[j];
                }
            }
        }
    }
    Image y(rows, w);
    for (std::size_t q = 0; q < rows * w; ++q) y.data()[q] = static_cast<float>(sum[q]);
    Image blurred = blurImage(y, p.blurSigma);
    for (std::size_t q = 0; q < blurred.size(); ++q) {
        blurred.data()[q] += static_cast<float>(p.background);
    }
    return blurred;
}

// Scales both arms so that the measurement peaks at `peakElectrons` above the background.
LightSpringModelParameters scaledToPeak(const Lab& lab, LightSpringModelParameters p,
                                        const Image& mask, double peakElectrons) {
    const Image y = referenceMeasurement(lab, p, mask, 4);
    const float peak = *std::max_element(y.data(), y.data() + y.size());
    const double k = std::sqrt(peakElectrons * kGain / (peak - p.background));
    p.amplitude1 *= k;
    p.amplitude2 *= k;
    return p;
}

// Photoelectrons ~ Poisson, the MCP's excess noise as a gamma gain of mean 1 and variance
// F − 1, Gaussian read noise; back to ADU.
Image addSensorNoise(const Image& clean, std::uint32_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> read(0.0, kReadNoise);
    Image out(clean.height(), clean.width());
    for (std::size_t q = 0; q < clean.size(); ++q) {
        const double mean = std::max(0.0, static_cast<double>(clean.data()[q])) / kGain;
        std::poisson_distribution<long> photons(mean);
        const long n = mean > 0 ? photons(rng) : 0;
        double electrons = 0;
        if (n > 0) {
            std::gamma_distribution<double> gain(static_cast<double>(n) / (kExcessNoise - 1),
                                                 kExcessNoise - 1);
            electrons = gain(rng);
        }
        out.data()[q] = static_cast<float>(kGain * (electrons + read(rng)));
    }
    return out;
}

ModelFitInput fitInput(const Lab& lab, Image measurement, Image mask) {
    ModelFitInput in;
    in.measurement = std::move(measurement);
    in.mask = std::move(mask);
    in.geometry = {lab.frames, lab.shear, lab.frameInterval};
    in.source = lab.source;
    in.noise = {kGain, kExcessNoise, kReadNoise};
    return in;
}

// What the reconstruction route would hand over: Ω off by 8 %, the centre by ~0.6 px.
void perturbedStart(ModelFitInput& in, const LightSpringModelParameters& truth) {
    in.start.omega = 1.08 * truth.deltaOmega / (in.source.l1 - in.source.l2);
    in.start.phase = truth.phase + 0.5;
    in.start.centreX = truth.centreX + 0.5;
    in.start.centreY = truth.centreY - 0.4;
    in.start.blurSigma = 0.55;
}

double theoryOmega(const Lab& lab, double delayFs) {
    return chirpOf(lab.source) * fsToSeconds(delayFs) / (lab.source.l1 - lab.source.l2);
}

double degPerPs(double omega) { return units::radPerSecondToDegPerPs(omega); }

std::string describe(const ModelFitResult& r) {
    std::string s = "Ω=" + std::to_string(degPerPs(r.omega)) + "±" +
                    std::to_string(degPerPs(r.omegaStandardError)) +
                    " °/ps, χ²roi=" + std::to_string(r.reducedChi2Roi) +
                    ", χ²all=" + std::to_string(r.reducedChi2All) +
                    ", iterations=" + std::to_string(r.iterations) + ", " +
                    std::to_string(r.seconds) + " s, trusted=" + (r.trusted ? "yes" : "no");
    for (const auto& w : r.warnings) s += "\n  warning: " + w;
    return s;
}

// --- tests ------------------------------------------------------------------------------------

TEST(ModelFit, FastForwardAgreesWithBruteForce) {
    for (const auto& [l1, l2, delay, shear] :
         {std::tuple{1, -1, 60.0, 1.0}, std::tuple{3, 1, -90.0, 1.0}, std::tuple{1, -2, 200.0, 1.0},
          std::tuple{2, -2, -80.0, 1.5}}) {
        Lab lab;
        lab.source.l1 = l1;
        lab.source.l2 = l2;
        lab.shear = shear;  // a fractional shear too: the sweep is continuous
        // A calibrated mask is real-valued: the nominal one blurred, as the optics image it.
        const Image mask = l1 == 1 && l2 == -1 ? labMask(lab) : blurImage(labMask(lab), 0.3);
        LightSpringModelParameters p = worldParameters(lab, delay);
        p.background = 1.5;
        const Image reference = referenceMeasurement(lab, p, mask, 64);
        auto fast = predictLightSpringMeasurement(
            p, mask, {lab.frames, lab.shear, lab.frameInterval}, lab.source);
        ASSERT_TRUE(fast) << fast.error().describe();
        ASSERT_EQ(fast->height(), reference.height());
        ASSERT_EQ(fast->width(), reference.width());
        double peak = 0, worst = 0;
        for (std::size_t q = 0; q < reference.size(); ++q) {
            peak = std::max(peak, static_cast<double>(reference.data()[q]) - p.background);
            worst = std::max(worst,
                             std::abs(static_cast<double>(fast->data()[q]) - reference.data()[q]));
        }
        std::printf("[ model fit ] forward l=(%d,%d), s=%.1f: max deviation %.2e of the peak\n", l1,
                    l2, shear, worst / peak);
        EXPECT_LT(worst / peak, 1e-4) << "l1=" << l1 << " l2=" << l2;
    }
}

TEST(ModelFit, IdealDataRecoversEveryParameter) {
    const Lab lab;
    const Image mask = labMask(lab);
    LightSpringModelParameters truth = worldParameters(lab, 60);
    truth = scaledToPeak(lab, truth, mask, 2000);
    truth.background = 0.8;
    ModelFitInput in = fitInput(lab, referenceMeasurement(lab, truth, mask, 64), mask);
    perturbedStart(in, truth);
    auto r = fitLightSpring(in);
    ASSERT_TRUE(r) << r.error().describe();
    SCOPED_TRACE(describe(*r));
    const LightSpringModelParameters& f = r->fitted;
    EXPECT_TRUE(r->converged);
    std::printf(
        "[ model fit ] ideal: Ω error %+.2e, centre error (%+.1e, %+.1e) px, σ_b error %+.1e px\n",
        r->omega / theoryOmega(lab, 60) - 1, f.centreX - truth.centreX, f.centreY - truth.centreY,
        f.blurSigma - truth.blurSigma);
    EXPECT_NEAR(r->omega / theoryOmega(lab, 60), 1.0, 1e-4);
    EXPECT_NEAR(std::remainder(f.phase - truth.phase, 2 * kPi), 0.0, 1e-3);
    EXPECT_NEAR(f.envelopeCentre, truth.envelopeCentre, psToSeconds(0.01));
    EXPECT_NEAR(f.pulseWidth / truth.pulseWidth, 1.0, 1e-3);
    EXPECT_NEAR(f.amplitude1 / truth.amplitude1, 1.0, 1e-3);
    EXPECT_NEAR(f.amplitude2 / truth.amplitude2, 1.0, 1e-3);
    EXPECT_NEAR(f.beamRadius1 / truth.beamRadius1, 1.0, 1e-3);
    EXPECT_NEAR(f.beamRadius2 / truth.beamRadius2, 1.0, 1e-3);
    EXPECT_NEAR(f.centreX, truth.centreX, 0.01);
    EXPECT_NEAR(f.centreY, truth.centreY, 0.01);
    EXPECT_NEAR(f.armOffsetX, truth.armOffsetX, 0.01);
    EXPECT_NEAR(f.armOffsetY, truth.armOffsetY, 0.01);
    EXPECT_NEAR(f.ellipticity, truth.ellipticity, 1e-3);
    EXPECT_NEAR(f.ellipticityAxis, truth.ellipticityAxis, 0.02);
    EXPECT_NEAR(f.background, truth.background, 0.01);
    EXPECT_NEAR(f.blurSigma, truth.blurSigma, 0.005);
    ASSERT_FALSE(r->model.size() == 0);
    EXPECT_EQ(r->model.height(), in.measurement.height());
    const FittedParameter* omega = r->parameter("omega");
    ASSERT_NE(omega, nullptr);
    EXPECT_DOUBLE_EQ(omega->value, r->omega);
    EXPECT_EQ(r->parameters.size(), 19u);
}

// One noisy shot of a case; returns the fit.
ModelFitResult noisyShot(const Lab& lab, double delayFs, std::uint32_t seed, bool withStart,
                         double peakElectrons = 2000) {
    const Image mask = labMask(lab);
    LightSpringModelParameters truth = worldParameters(lab, delayFs);
    truth.phase = 0.3 + 1.1 * seed;
    truth.envelopeCentre = psToSeconds(std::fmod(1.7 * seed, 6.0) - 3.0);
    truth = scaledToPeak(lab, truth, mask, peakElectrons);
    const Image clean = referenceMeasurement(lab, truth, mask, 24);
    ModelFitInput in = fitInput(lab, addSensorNoise(clean, seed), mask);
    if (withStart) perturbedStart(in, truth);
    auto r = fitLightSpring(in);
    EXPECT_TRUE(r) << r.error().describe();
    return r ? std::move(r).value() : ModelFitResult{};
}

TEST(ModelFit, NoisyShotsWithinOnePercentAndConsistentWithStandardError) {
    const Lab lab;
    const double theory = theoryOmega(lab, 60);
    double pull2 = 0;
    const int seeds = 5;
    for (int seed = 1; seed <= seeds; ++seed) {
        const ModelFitResult r = noisyShot(lab, 60, static_cast<std::uint32_t>(seed), true);
        SCOPED_TRACE("seed " + std::to_string(seed) + ": " + describe(r));
        const double error = r.omega - theory;
        EXPECT_LT(std::abs(error / theory), 0.01);
        EXPECT_TRUE(r.trusted);
        EXPECT_GT(r.omegaStandardError, 0);
        pull2 += std::pow(error / r.omegaStandardError, 2);
        std::printf(
            "[ model fit ] seed %d: Ω error %+.3f %%, stderr %.3f %%, pull %+.2f, χ²roi %.3f, %d "
            "it, %.2f s\n",
            seed, 100 * error / theory, 100 * r.omegaStandardError / std::abs(theory),
            error / r.omegaStandardError, r.reducedChi2Roi, r.iterations, r.seconds);
    }
    const double pullRms = std::sqrt(pull2 / seeds);
    std::printf("[ model fit ] pull rms over %d seeds: %.2f\n", seeds, pullRms);
    EXPECT_GT(pullRms, 0.5);
    EXPECT_LT(pullRms, 2.0);
}

TEST(ModelFit, BothSensesAndOtherPetalCounts) {
    struct Case {
        int l1, l2;
        double delayFs;
    };
    for (const Case c :
         {Case{1, -1, -60}, Case{2, -2, 40}, Case{2, -2, -80}, Case{1, -2, 70}, Case{3, 1, -50}}) {
        Lab lab;
        lab.source.l1 = c.l1;
        lab.source.l2 = c.l2;
        const ModelFitResult r = noisyShot(lab, c.delayFs, 11, false);
        const double theory = theoryOmega(lab, c.delayFs);
        SCOPED_TRACE("l=(" + std::to_string(c.l1) + "," + std::to_string(c.l2) +
                     ") δt=" + std::to_string(c.delayFs) + " fs: " + describe(r));
        std::printf(
            "[ model fit ] l=(%d,%d) %+.0f fs: Ω %+.4f °/ps, theory %+.4f, error %+.3f %%\n", c.l1,
            c.l2, c.delayFs, degPerPs(r.omega), degPerPs(theory),
            100 * (r.omega - theory) / std::abs(theory));
        EXPECT_LT(std::abs((r.omega - theory) / theory), 0.01);
        EXPECT_TRUE(r.trusted);
    }
}

TEST(ModelFit, ZeroDelayIsStill) {
    const Lab lab;
    const ModelFitResult r = noisyShot(lab, 0, 5, false);
    SCOPED_TRACE(describe(r));
    std::printf("[ model fit ] δt = 0: Ω = %+.5f ± %.5f °/ps\n", degPerPs(r.omega),
                degPerPs(r.omegaStandardError));
    EXPECT_LT(std::abs(degPerPs(r.omega)), 0.02);
    EXPECT_TRUE(r.trusted);
}

TEST(ModelFit, NearAliasingIsWarned) {
    Lab lab;
    // 0.6 of the way to the aliasing limit: q = 0.6π per frame.
    const double delayFs = units::secondsToFs(0.6 * kPi / lab.frameInterval / chirpOf(lab.source));
    const ModelFitResult r = noisyShot(lab, delayFs, 3, false);
    SCOPED_TRACE(describe(r));
    const double theory = theoryOmega(lab, delayFs);
    EXPECT_LT(std::abs((r.omega - theory) / theory), 0.01);
    const bool warned = std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
        return w.find("near aliasing") != std::string::npos;
    });
    EXPECT_TRUE(warned);
}

// A frame of other light through the same mask and sweep.
Image otherScene(const Lab& lab, const Image& mask, bool spot, std::uint32_t seed) {
    const std::size_t rows = lab.size + lab.frames - 1;
    Image clean(rows, lab.size);
    const double middle = (static_cast<double>(lab.size) - 1) / 2;
    for (std::size_t k = 0; k < lab.frames; ++k) {
        const double t = (static_cast<double>(k) - (static_cast<double>(lab.frames) - 1) / 2) *
                         lab.frameInterval;
        const double envelope =
            std::exp(-4 * std::numbers::ln2 * t * t / (lab.source.tau * lab.source.tau));
        for (std::size_t i = 0; i < lab.size; ++i) {
            for (std::size_t j = 0; j < lab.size; ++j) {
                const double dx = static_cast<double>(j) - middle,
                             dy = static_cast<double>(i) - middle;
                const double light = spot ? std::exp(-(dx * dx + dy * dy) / (2 * 8.0 * 8.0)) : 1.0;
                clean.at(i + k, j) += static_cast<float>(80 * envelope * light * mask.at(i, j));
            }
        }
    }
    return addSensorNoise(blurImage(clean, 0.6), seed);
}

TEST(ModelFit, GaussianSpotIsNotALightSpring) {
    const Lab lab;
    const Image mask = labMask(lab);
    auto r = fitLightSpring(fitInput(lab, otherScene(lab, mask, true, 3), mask));
    ASSERT_TRUE(r) << r.error().describe();
    SCOPED_TRACE(describe(*r));
    std::printf("[ model fit ] Gaussian spot: %s\n", describe(*r).c_str());
    EXPECT_GT(r->reducedChi2Roi, 1.1);
    EXPECT_FALSE(r->trusted);
    EXPECT_FALSE(r->warnings.empty());
}

TEST(ModelFit, UniformLightIsNotALightSpring) {
    const Lab lab;
    const Image mask = labMask(lab);
    auto r = fitLightSpring(fitInput(lab, otherScene(lab, mask, false, 4), mask));
    ASSERT_TRUE(r) << r.error().describe();
    SCOPED_TRACE(describe(*r));
    std::printf("[ model fit ] uniform light: %s\n", describe(*r).c_str());
    EXPECT_GT(r->reducedChi2Roi, 1.1);
    EXPECT_FALSE(r->trusted);
}

TEST(ModelFit, BlankAndNoiseOnlyFramesAreNotTrusted) {
    const Lab lab;
    const Image mask = labMask(lab);
    Image blank(lab.size + lab.frames - 1, lab.size);
    for (const Image& frame : {blank, addSensorNoise(blank, 9)}) {
        auto r = fitLightSpring(fitInput(lab, frame, mask));
        ASSERT_TRUE(r) << r.error().describe();
        SCOPED_TRACE(describe(*r));
        std::printf("[ model fit ] empty frame: %s\n", describe(*r).c_str());
        EXPECT_FALSE(r->trusted);
        EXPECT_FALSE(r->warnings.empty());
    }
}

TEST(ModelFit, PoorStartStillFindsTheSpring) {
    const Lab lab;
    const Image mask = labMask(lab);
    LightSpringModelParameters truth = worldParameters(lab, 60);
    truth = scaledToPeak(lab, truth, mask, 2000);
    ModelFitInput in =
        fitInput(lab, addSensorNoise(referenceMeasurement(lab, truth, mask, 24), 21), mask);
    // The wrong sense at half the speed, the centre 1.5 px off, the blur and envelope unknown.
    in.start.omega = -0.5 * theoryOmega(lab, 60);
    in.start.phase = truth.phase + 2.0;
    in.start.centreX = truth.centreX - 1.5;
    in.start.centreY = truth.centreY + 1.5;
    auto r = fitLightSpring(in);
    ASSERT_TRUE(r) << r.error().describe();
    SCOPED_TRACE(describe(*r));
    EXPECT_LT(std::abs(r->omega / theoryOmega(lab, 60) - 1), 0.01);
    EXPECT_NEAR(r->fitted.centreX, truth.centreX, 0.1);
    EXPECT_NEAR(r->fitted.centreY, truth.centreY, 0.1);
    EXPECT_TRUE(r->trusted);
}

TEST(ModelFit, SaturatedFrameIsNotTrusted) {
    const Lab lab;
    const Image mask = labMask(lab);
    LightSpringModelParameters truth = worldParameters(lab, 60);
    truth = scaledToPeak(lab, truth, mask, 2000);
    Image frame = addSensorNoise(referenceMeasurement(lab, truth, mask, 8), 22);
    const float level = 500;  // half the peak: a sensor that clipped
    for (std::size_t q = 0; q < frame.size(); ++q)
        frame.data()[q] = std::min(frame.data()[q], level);
    ModelFitInput in = fitInput(lab, frame, mask);
    in.options.saturationAdu = level;
    auto r = fitLightSpring(in);
    ASSERT_TRUE(r) << r.error().describe();
    SCOPED_TRACE(describe(*r));
    EXPECT_FALSE(r->trusted);
    const bool warned =
        std::any_of(r->warnings.begin(), r->warnings.end(),
                    [](const std::string& w) { return w.find("saturated") != std::string::npos; });
    EXPECT_TRUE(warned);
}

TEST(ModelFit, BadInputIsAnErrorThatNamesTheValue) {
    const Lab lab;
    const Image mask = labMask(lab);
    const Image frame(lab.size + lab.frames - 1, lab.size);
    const auto field = [](const Expected<ModelFitResult>& r) {
        EXPECT_FALSE(r);
        if (r) return std::string();
        EXPECT_EQ(r.error().code, ErrorCode::kInvalidParams);
        return cup::toString(r.error().data.at("field"));
    };
    EXPECT_EQ(field(fitLightSpring(fitInput(lab, Image(lab.size, lab.size), mask))), "measurement");
    Image nan = frame;
    nan.at(5, 7) = std::nanf("");
    EXPECT_EQ(field(fitLightSpring(fitInput(lab, nan, mask))), "measurement");
    Image inf = mask;
    inf.at(1, 1) = std::numeric_limits<float>::infinity();
    EXPECT_EQ(field(fitLightSpring(fitInput(lab, frame, inf))), "mask");
    EXPECT_EQ(field(fitLightSpring(fitInput(lab, frame, Image(lab.size, lab.size)))), "mask");
    ModelFitInput same = fitInput(lab, frame, mask);
    same.source.l2 = same.source.l1;
    EXPECT_EQ(field(fitLightSpring(same)), "l2");
    ModelFitInput shear = fitInput(lab, frame, mask);
    shear.geometry.shearPixelsPerFrame = 0;
    EXPECT_EQ(field(fitLightSpring(shear)), "shear_px_per_frame");
    ModelFitInput tau = fitInput(lab, frame, mask);
    tau.source.tau = -1;
    EXPECT_EQ(field(fitLightSpring(tau)), "tau_ps");
    ModelFitInput start = fitInput(lab, frame, mask);
    start.start.beamRadius = -3;
    EXPECT_EQ(field(fitLightSpring(start)), "start.beam_radius");
}

TEST(ModelFit, SlowFullSizeTiming) {
    Lab lab;
    lab.size = 256;
    lab.frames = 32;
    lab.frameInterval = psToSeconds(2);
    const Image mask = labMask(lab);
    LightSpringModelParameters truth = worldParameters(lab, 30);
    truth = scaledToPeak(lab, truth, mask, 2000);
    const Image clean = referenceMeasurement(lab, truth, mask, 16);
    ModelFitInput in = fitInput(lab, addSensorNoise(clean, 1), mask);
    perturbedStart(in, truth);
    auto r = fitLightSpring(in);
    ASSERT_TRUE(r) << r.error().describe();
    const double theory = theoryOmega(lab, 30);
    std::printf(
        "[ model fit ] 256×256×32: %.3f s, %d iterations, Ω error %+.3f %% (stderr %.3f %%), χ²roi "
        "%.3f\n",
        r->seconds, r->iterations, 100 * (r->omega - theory) / theory,
        100 * r->omegaStandardError / theory, r->reducedChi2Roi);
    EXPECT_LT(std::abs((r->omega - theory) / theory), 0.01);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
