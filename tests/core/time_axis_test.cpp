// The time axis: its estimate from synthetic calibration frames (spots drawn here from the
// Gaussian's pixel integrals, not by the estimator's code), and its use in the fit's forward
// model (the predicted streak's centroid against a quadrature of the axis written out here).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <cup/core/model_fit.h>
#include <cup/core/time_axis.h>
#include <cup/core/time_axis_calibration.h>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr std::size_t kFrames = 32;
constexpr double kDt = 2e-12;
constexpr double kWindow = kFrames * kDt;
constexpr std::size_t kHeight = 120, kWidth = 48;
constexpr double kSpotColumn = 20.3, kSpotRow = 40.2;
constexpr double kSigma = 0.75;
constexpr double kSpacing = 12e-12;

// The true axis: PHYSICS.md's r(t) with e, η and the Focus offset d, written out.
struct Truth {
    double e = 0.03, eta = 0.02, d = 2;
    double speed() const { return (1 + e) / kDt; }  // s = 1
    double row(double t) const {
        const double span = speed() * kWindow;
        const double edge = 2 * t / kWindow;
        return (kFrames - 1) / 2.0 + d + speed() * t + eta * span / 2 * edge * edge;
    }
};

double boxOfGaussian(double centre, double pixel) {
    const double s = kSigma * std::numbers::sqrt2;
    return 0.5 * (std::erf((pixel + 0.5 - centre) / s) - std::erf((pixel - 0.5 - centre) / s));
}

void addSpot(Image& image, double row, double count) {
    for (std::size_t i = 0; i < image.height(); ++i) {
        const double wy = boxOfGaussian(row, static_cast<double>(i));
        if (wy < 1e-12) continue;
        for (std::size_t j = 0; j < image.width(); ++j) {
            image.at(i, j) += static_cast<float>(count * wy * boxOfGaussian(kSpotColumn, static_cast<double>(j)));
        }
    }
}

// Photon-like noise: Gaussian with variance = gain·signal + read².
void addNoise(Image& image, std::uint32_t seed) {
    std::mt19937 random(seed);
    std::normal_distribution<double> normal;
    for (std::size_t k = 0; k < image.size(); ++k) {
        const double v = image.data()[k];
        image.data()[k] = static_cast<float>(v + std::sqrt(0.75 * std::max(v, 0.0) + 4) * normal(random));
    }
}

// `speedJitter[s]` adds to e for pulse-train frame s (the tube's shot-to-shot jitter).
TimeAxisCalibrationInput calibrationFrames(const Truth& truth, std::size_t shots, bool noise,
                                           const std::vector<double>& speedJitter = {}) {
    TimeAxisCalibrationInput in;
    in.pulseSpacing = kSpacing;
    in.frames = kFrames;
    in.frameInterval = kDt;
    for (std::size_t s = 0; s < shots; ++s) {
        const auto seed = static_cast<std::uint32_t>(3 * s + 1);
        Image focus(kHeight, kWidth);
        addSpot(focus, kSpotRow, 40000);
        if (noise) addNoise(focus, seed);
        in.focus.push_back(focus);
        Image streak(kHeight, kWidth);
        constexpr int kSteps = 2000;
        for (int q = 0; q < kSteps; ++q) {
            const double t = ((q + 0.5) / kSteps - 0.5) * kWindow;
            addSpot(streak, kSpotRow + truth.row(t), 100000.0 / kSteps);
        }
        if (noise) addNoise(streak, seed + 1);
        in.window.push_back(streak);
        Image train(kHeight, kWidth);
        const double t0 = -2.7e-12 + 1.9e-12 * static_cast<double>(s);  // the trigger's jitter
        Truth shot = truth;
        if (s < speedJitter.size()) shot.e += speedJitter[s];
        for (int k = -6; k <= 6; ++k) {
            const double t = t0 + k * kSpacing;
            if (std::abs(t) < kWindow / 2) addSpot(train, kSpotRow + shot.row(t), 20000);
        }
        if (noise) addNoise(train, seed + 2);
        in.pulseTrains.push_back(train);
    }
    return in;
}

TEST(TimeAxisCalibration, RecoversSpeedNonlinearityAndOffsetFromCleanFrames) {
    const Truth truth;
    auto cal = calibrateTimeAxis(calibrationFrames(truth, 1, false));
    ASSERT_TRUE(cal) << cal.error().describe();
    EXPECT_NEAR(cal->spotColumn, kSpotColumn, 1e-3);
    EXPECT_NEAR(cal->focusRow, kSpotRow, 1e-3);
    EXPECT_NEAR(cal->axis.rowsPerSecond / truth.speed(), 1, 2e-4);
    EXPECT_NEAR(cal->nonlinearity, truth.eta, 5e-4);
    EXPECT_NEAR(cal->axis.centreRow, truth.row(0), 0.01);
    ASSERT_EQ(cal->pulseOffsets.size(), 1u);
    // The first pulse in the window: t0 + k·Δ for the smallest k inside.
    double first = -2.7e-12;
    while (first - kSpacing > -kWindow / 2) first -= kSpacing;
    EXPECT_NEAR(cal->pulseOffsets[0], first, 0.02e-12);
    EXPECT_LT(cal->residualRmsRows, 0.01);
}

TEST(TimeAxisCalibration, NoisyShotsGiveTheAxisWithinItsStandardErrors) {
    const Truth truth{-0.04, -0.03, -1.5};
    auto cal = calibrateTimeAxis(calibrationFrames(truth, 4, true));
    ASSERT_TRUE(cal) << cal.error().describe();
    const TimeAxis& a = cal->axis;
    EXPECT_GT(a.rowsPerSecondStderr, 0);
    EXPECT_LT(a.relativeSpeedStderr(), 1e-3) << "good enough for Ω to 0.1 %";
    EXPECT_NEAR(a.rowsPerSecond, truth.speed(), 4 * a.rowsPerSecondStderr + 2e-4 * truth.speed());
    EXPECT_NEAR(cal->nonlinearity, truth.eta, 4 * cal->nonlinearityStderr + 5e-4);
    EXPECT_NEAR(a.centreRow, truth.row(0), 4 * a.centreRowStderr + 0.01);
    // Over the window the fitted axis stays within a tenth of a frame (0.1 row at s = 1).
    for (double t = -kWindow / 2; t <= kWindow / 2; t += kDt / 4) {
        EXPECT_NEAR(a.row(t), truth.row(t), 0.05) << "t = " << t * 1e12 << " ps";
    }
}

// Frames whose speed differs (sweep jitter): the mean speed, the scatter as the per-shot rms,
// and a stderr that covers the mean's spread.
TEST(TimeAxisCalibration, SweepJitterShowsAsTheShotRmsAndWidensTheStderr) {
    const Truth truth;
    const std::vector<double> jitter{0.004, -0.002, -0.004, 0.002};  // mean 0, sample sd 0.00365
    auto cal = calibrateTimeAxis(calibrationFrames(truth, 4, false, jitter));
    ASSERT_TRUE(cal) << cal.error().describe();
    const TimeAxis& a = cal->axis;
    const double v = 1 / kDt;  // nominal rows per second
    EXPECT_NEAR(a.rowsPerSecond, truth.speed(), 2e-4 * truth.speed());
    EXPECT_NEAR(a.rowsPerSecondShotRms / v, std::sqrt(40e-6 / 3), 2e-4);
    EXPECT_NEAR(a.rowsPerSecondStderr / v, std::sqrt(40e-6 / 3) / 2, 2e-4);
    EXPECT_NEAR(a.relativeShotSpeedUncertainty(),
                std::hypot(a.rowsPerSecondStderr, a.rowsPerSecondShotRms) / a.rowsPerSecond, 1e-12);
}

TEST(TimeAxisCalibration, RejectsInputItCannotUseNamingIt) {
    auto field = [](const TimeAxisCalibrationInput& in) {
        auto r = calibrateTimeAxis(in);
        if (r) return std::string("accepted");
        auto it = r.error().data.find("field");
        return it == r.error().data.end() ? std::string() : cup::toString(it->second);
    };
    TimeAxisCalibrationInput in = calibrationFrames(Truth{}, 1, false);
    TimeAxisCalibrationInput c = in;
    c.focus.clear();
    EXPECT_EQ(field(c), "focus");
    c = in;
    c.pulseSpacing = 4e-12;  // 2 rows apart
    EXPECT_EQ(field(c), "etalon_spacing_ps");
    c = in;
    c.pulseSpacing = 0;
    EXPECT_EQ(field(c), "etalon_spacing_ps");
    c = in;
    c.pulseTrains = {Image(kHeight, kWidth)};
    addSpot(c.pulseTrains[0], 50, 1000);
    addSpot(c.pulseTrains[0], 56, 1000);
    EXPECT_EQ(field(c), "pulse_trains") << "two pulses cannot give a quadratic";
    c = in;
    c.focus = {Image(kHeight, kWidth)};
    EXPECT_EQ(field(c), "focus") << "a dark Focus frame has no spot";
}

TEST(TimeAxis, NominalAxisIsTheFixedSweepAndValidationNamesBadAxes) {
    const TimeAxis a = TimeAxis::nominal(32, 1.5, 2e-12);
    EXPECT_DOUBLE_EQ(a.row(-16 * 2e-12), -0.75);  // frame 0's start: −s/2
    EXPECT_DOUBLE_EQ(a.row(0), 1.5 * 31 / 2);
    EXPECT_EQ(a.nonlinearity(64e-12), 0);
    EXPECT_TRUE(validate(a, 64e-12));
    TimeAxis folding = a;
    folding.curvature = a.rowsPerSecond / 64e-12 * 1.01;  // slope < 0 at the window's start
    EXPECT_FALSE(validate(folding, 64e-12));
    TimeAxis backwards = a;
    backwards.rowsPerSecond = -1;
    EXPECT_FALSE(validate(backwards, 64e-12));
}

LightSpringModelParameters stillSpring() {
    LightSpringModelParameters p;
    p.deltaOmega = 0;
    p.envelopeCentre = 3e-12;
    p.pulseWidth = 30e-12;
    p.beamRadius1 = p.beamRadius2 = 8;
    p.centreX = 24;
    p.centreY = 30;
    p.blurSigma = 0.6;
    return p;
}

ModelFitGeometry geometry() {
    ModelFitGeometry g;
    g.frames = kFrames;
    g.shearPixelsPerFrame = 1;
    g.frameInterval = kDt;
    return g;
}

TEST(TimeAxis, ForwardModelWithTheNominalAxisIsTheFixedSweep) {
    Image mask(64, 48);
    mask.fill(1.0f);
    const LightSpringSource source;
    LightSpringModelParameters p = stillSpring();
    p.deltaOmega = 2e11;
    auto fixed = predictLightSpringMeasurement(p, mask, geometry(), source);
    auto axis = predictLightSpringMeasurement(p, mask, geometry(), source,
                                              TimeAxis::nominal(kFrames, 1, kDt));
    ASSERT_TRUE(fixed && axis);
    double peak = 0, worst = 0;
    for (std::size_t k = 0; k < fixed->size(); ++k) {
        peak = std::max(peak, std::abs(double(fixed->data()[k])));
        worst = std::max(worst, std::abs(double(fixed->data()[k]) - axis->data()[k]));
    }
    EXPECT_LE(worst, 1e-6 * peak);
}

// With δω = 0 and an open mask, each column's rows are the beam's profile shifted by row(t)
// and weighted by the envelope: the predicted frame's row centroid is the beam's plus the
// envelope-weighted mean of row(t) over the window.
TEST(TimeAxis, ForwardModelPutsLightWhereTheAxisSays) {
    Image mask(64, 48);
    mask.fill(1.0f);
    const LightSpringSource source;
    const LightSpringModelParameters p = stillSpring();
    TimeAxis axis;
    axis.rowsPerSecond = 1.04 / kDt;
    axis.curvature = 0.03 * axis.rowsPerSecond * 2 / kWindow;  // η = 0.03
    axis.centreRow = (kFrames - 1) / 2.0 + 2.5;
    auto predicted = predictLightSpringMeasurement(p, mask, geometry(), source, axis);
    ASSERT_TRUE(predicted) << predicted.error().describe();
    double m0 = 0, m1 = 0;
    for (std::size_t i = 0; i < predicted->height(); ++i) {
        for (std::size_t j = 0; j < predicted->width(); ++j) {
            m0 += predicted->at(i, j);
            m1 += predicted->at(i, j) * static_cast<double>(i);
        }
    }
    double w0 = 0, w1 = 0;
    constexpr int kSteps = 20000;
    for (int q = 0; q < kSteps; ++q) {
        const double t = ((q + 0.5) / kSteps - 0.5) * kWindow;
        const double u = (t - p.envelopeCentre) / p.pulseWidth;
        const double w = std::exp(-4 * std::numbers::ln2 * u * u);  // intensity envelope
        w0 += w;
        w1 += w * axis.row(t);
    }
    EXPECT_NEAR(m1 / m0, p.centreY + w1 / w0, 0.01);
    // The nominal axis would put it elsewhere by about the Focus offset and the speed error.
    const TimeAxis nominal = TimeAxis::nominal(kFrames, 1, kDt);
    double n1 = 0;
    for (int q = 0; q < kSteps; ++q) {
        const double t = ((q + 0.5) / kSteps - 0.5) * kWindow;
        const double u = (t - p.envelopeCentre) / p.pulseWidth;
        n1 += std::exp(-4 * std::numbers::ln2 * u * u) * nominal.row(t);
    }
    EXPECT_GT(std::abs(m1 / m0 - (p.centreY + n1 / w0)), 1.0);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
