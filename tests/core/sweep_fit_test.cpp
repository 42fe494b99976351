#include <cup/core/lightspring.h>
#include <cup/core/sweep_fit.h>
#include <cup/core/units.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace cup::core {
namespace {
namespace CUP_TEST_FILE_SCOPE {

std::vector<double> delaysAcross(double from, double to, int count) {
    std::vector<double> d;
    for (int i = 0; i < count; ++i) d.push_back(from + (to - from) * i / (count - 1));
    return d;
}

// Ω = slope (δt − t0) at each delay, every point with the same stated stderr.
SweepFitInput exactLine(double slope, double t0, double stderrDegPerPs,
                        const std::vector<double>& delays) {
    SweepFitInput in;
    for (double d : delays) in.points.push_back({d, slope * (d - t0), stderrDegPerPs});
    return in;
}

// The textbook closed form of a weighted straight line y = a + b x (Numerical Recipes §15.2),
// written from sums rather than matrices: the second implementation the fit is held against.
struct ClosedForm {
    double a, b, varA, varB, covAB;
};
ClosedForm closedForm(const SweepFitInput& in) {
    double s = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const SweepPoint& p : in.points) {
        const double w = 1 / (p.omegaStderrDegPerPs * p.omegaStderrDegPerPs);
        s += w;
        sx += w * p.delayFs;
        sy += w * p.omegaDegPerPs;
        sxx += w * p.delayFs * p.delayFs;
        sxy += w * p.delayFs * p.omegaDegPerPs;
    }
    const double delta = s * sxx - sx * sx;
    return {(sxx * sy - sx * sxy) / delta, (s * sxy - sx * sy) / delta, sxx / delta, s / delta,
            -sx / delta};
}

std::string fieldOf(const Expected<SweepFit>& r) {
    if (r) return "(no error)";
    const auto it = r.error().data.find("field");
    return it == r.error().data.end() ? "(no field)" : cup::toString(it->second);
}

TEST(SweepFit, ExactLineGivesExactValues) {
    const double slope = 0.0414, t0 = 12.5;
    auto fit = fitSweep(exactLine(slope, t0, 0.02, delaysAcross(-100, 100, 11)));
    ASSERT_TRUE(fit) << fit.error().describe();
    EXPECT_NEAR(fit->slopeDegPerPsPerFs, slope, 1e-14);
    EXPECT_NEAR(fit->timeZeroFs, t0, 1e-10);
    EXPECT_EQ(fit->points, 11u);
    ASSERT_EQ(fit->residualsDegPerPs.size(), 11u);
    for (double r : fit->residualsDegPerPs) EXPECT_NEAR(r, 0, 1e-12);
    EXPECT_NEAR(fit->reducedChi2, 0, 1e-18);
    // Weighted: the stated stderrs set the errors, not the (zero) scatter. Equal σ over 11
    // points: σ_b = σ / √Σ(x − x̄)² with Σ(x − x̄)² = 2·(20² + 40² + … + 100²) = 44000 fs².
    EXPECT_NEAR(fit->slopeStderr, 0.02 / std::sqrt(44000.0), 1e-15);
    // C = slope · 2 (°/ps per fs): 0.0828 °/ps/fs = 0.0828 · π/180 rad/ps / 1e-3 ps.
    EXPECT_NEAR(fit->chirpRadPerPs2, 0.0828 * std::numbers::pi / 180 * 1000, 1e-12);
}

TEST(SweepFit, UnknownStderrsFitUnweightedWithScatterErrors) {
    // Exact data with no stderr: the same line, and no scatter means zero errors.
    auto exact = fitSweep(exactLine(-0.03, -40, 0.0, delaysAcross(-100, 60, 5)));
    ASSERT_TRUE(exact) << exact.error().describe();
    EXPECT_NEAR(exact->slopeDegPerPsPerFs, -0.03, 1e-14);
    EXPECT_NEAR(exact->timeZeroFs, -40, 1e-10);
    EXPECT_NEAR(exact->slopeStderr, 0, 1e-14);

    // Three points, one off the line by +h in the middle: the unweighted residuals are
    // (−h/3, 2h/3, −h/3) and s² = Σr²/(n−2) = 2h²/3; σ_b = s / √Σ(x − x̄)² (Σ = 2 · 50²).
    const double h = 0.3;
    SweepFitInput in;
    in.points = {{-50, -1.0, 0}, {0, 0.0 + h, std::nan("")}, {50, 1.0, 0}};
    auto fit = fitSweep(in);
    ASSERT_TRUE(fit) << fit.error().describe();
    EXPECT_NEAR(fit->slopeDegPerPsPerFs, 0.02, 1e-15);
    EXPECT_NEAR(fit->residualsDegPerPs[0], -h / 3, 1e-14);
    EXPECT_NEAR(fit->residualsDegPerPs[1], 2 * h / 3, 1e-14);
    EXPECT_NEAR(fit->residualsDegPerPs[2], -h / 3, 1e-14);
    EXPECT_NEAR(fit->reducedChi2, 2 * h * h / 3, 1e-14);
    EXPECT_NEAR(fit->slopeStderr, std::sqrt(2 * h * h / 3) / std::sqrt(5000.0), 1e-15);
    // Intercept h/3 → t0 = −(h/3)/0.02.
    EXPECT_NEAR(fit->timeZeroFs, -(h / 3) / 0.02, 1e-11);

    // One point with a stderr and others without: all unweighted (the known one does not
    // get an infinite weight over the others).
    in.points[0].omegaStderrDegPerPs = 0.001;
    auto mixed = fitSweep(in);
    ASSERT_TRUE(mixed);
    EXPECT_NEAR(mixed->slopeDegPerPsPerFs, fit->slopeDegPerPsPerFs, 1e-15);
    EXPECT_NEAR(mixed->timeZeroFs, fit->timeZeroFs, 1e-11);
    EXPECT_NEAR(mixed->slopeStderr, fit->slopeStderr, 1e-15);
}

TEST(SweepFit, AgreesWithTheClosedFormWeightedLine) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> sigma(0.01, 0.2), noise(-0.3, 0.3);
    for (int trial = 0; trial < 20; ++trial) {
        SweepFitInput in;
        // Far from zero on purpose: a sweep centred at +900 fs still gives t0 to rounding.
        for (double d : delaysAcross(800, 1000, 7 + trial % 5)) {
            in.points.push_back({d, 0.05 * (d - 870) + noise(rng), sigma(rng)});
        }
        auto fit = fitSweep(in);
        ASSERT_TRUE(fit) << fit.error().describe();
        const ClosedForm cf = closedForm(in);
        EXPECT_NEAR(fit->slopeDegPerPsPerFs, cf.b, 1e-10 * std::abs(cf.b));
        EXPECT_NEAR(fit->slopeStderr, std::sqrt(cf.varB), 1e-9 * std::sqrt(cf.varB));
        const double t0 = -cf.a / cf.b;
        // Delta method about δt = 0: ∇t0 = (−1/b, a/b²).
        const double g0 = -1 / cf.b, g1 = cf.a / (cf.b * cf.b);
        const double varT0 = g0 * g0 * cf.varA + 2 * g0 * g1 * cf.covAB + g1 * g1 * cf.varB;
        // The closed form loses digits to cancellation here (a ≈ −44 °/ps, Δ large).
        EXPECT_NEAR(fit->timeZeroFs, t0, 1e-7);
        EXPECT_NEAR(fit->timeZeroStderrFs, std::sqrt(varT0), 1e-6 * std::sqrt(varT0));
        double chi2 = 0;
        for (std::size_t i = 0; i < in.points.size(); ++i) {
            const SweepPoint& p = in.points[i];
            const double r = p.omegaDegPerPs - (cf.a + cf.b * p.delayFs);
            EXPECT_NEAR(fit->residualsDegPerPs[i], r, 1e-8);
            chi2 += r * r / (p.omegaStderrDegPerPs * p.omegaStderrDegPerPs);
        }
        EXPECT_NEAR(fit->reducedChi2, chi2 / static_cast<double>(in.points.size() - 2),
                    1e-6 * chi2);
    }
}

// Over many noise draws with known σ, (estimate − truth)/stderr must have unit variance and
// zero mean; the unweighted fit's scatter-based stderr gives Student's t with n − 2 degrees of
// freedom, whose variance is (n − 2)/(n − 4).
struct Pulls {
    double mean = 0, meanSquare = 0;
};

TEST(SweepFit, NoisyDataPullsHaveUnitWidth) {
    const double slope = 0.0414, t0 = 6.3;
    const auto delays = delaysAcross(-100, 100, 11);
    const int seeds = 3000;
    Pulls tz, sl, tau0Pull, unweightedTz;
    std::mt19937_64 rng(2024);
    std::normal_distribution<double> unit(0.0, 1.0);
    // The world's τ0 for this slope at τ = 40 ps (from eq. 5, computed independently here).
    const double c = slope * 2 * std::numbers::pi / 180 * 1000;  // rad/ps²
    const double u = c * 1600 / (4 * std::numbers::ln2);
    const double tau0True = 40.0 / std::sqrt(1 + u * u) * 1000;  // fs
    for (int s = 0; s < seeds; ++s) {
        SweepFitInput in;
        SweepFitInput unweighted;
        for (std::size_t i = 0; i < delays.size(); ++i) {
            const double sigma = 0.03 + 0.01 * static_cast<double>(i % 4);
            const double omega = slope * (delays[i] - t0) + sigma * unit(rng);
            in.points.push_back({delays[i], omega, sigma});
            unweighted.points.push_back(
                {delays[i], slope * (delays[i] - t0) + 0.05 * unit(rng), 0.0});
        }
        auto fit = fitSweep(in);
        auto fitU = fitSweep(unweighted);
        ASSERT_TRUE(fit && fitU);
        const double pT = (fit->timeZeroFs - t0) / fit->timeZeroStderrFs;
        const double pS = (fit->slopeDegPerPsPerFs - slope) / fit->slopeStderr;
        const double pTau = (fit->tau0FsEstimate - tau0True) / fit->tau0StderrFs;
        const double pU = (fitU->timeZeroFs - t0) / fitU->timeZeroStderrFs;
        tz.mean += pT / seeds;
        tz.meanSquare += pT * pT / seeds;
        sl.mean += pS / seeds;
        sl.meanSquare += pS * pS / seeds;
        tau0Pull.mean += pTau / seeds;
        tau0Pull.meanSquare += pTau * pTau / seeds;
        unweightedTz.mean += pU / seeds;
        unweightedTz.meanSquare += pU * pU / seeds;
    }
    // 3000 draws: the mean of a unit normal has σ ≈ 0.018, the mean square σ ≈ 0.026.
    EXPECT_NEAR(tz.mean, 0, 0.07);
    EXPECT_NEAR(tz.meanSquare, 1, 0.1);
    EXPECT_NEAR(sl.mean, 0, 0.07);
    EXPECT_NEAR(sl.meanSquare, 1, 0.1);
    EXPECT_NEAR(tau0Pull.mean, 0, 0.07);
    EXPECT_NEAR(tau0Pull.meanSquare, 1, 0.1);
    EXPECT_NEAR(unweightedTz.mean, 0, 0.07);
    // t with 9 degrees of freedom: variance 9/7; its mean square scatters more (σ ≈ 0.05).
    EXPECT_NEAR(unweightedTz.meanSquare, 9.0 / 7.0, 0.15);
}

double theoryOmegaDegPerPs(const LightSpringSource& source, double delayFs) {
    auto t = rotationTheory(source, units::fsToSeconds(delayFs), units::psToSeconds(2));
    EXPECT_TRUE(t) << t.error().describe();
    return units::radPerSecondToDegPerPs(t->omega);
}

TEST(SweepFit, RoundTripThroughLightSpringTheory) {
    struct Case {
        int l1, l2;
        double tauPs, tau0Fs, offsetFs;
    };
    for (const Case& k : {Case{1, -1, 40, 48, 17.0}, Case{2, -1, 40, 48, -3.5},
                          Case{-2, 2, 25, 80, 0.0}, Case{3, 0, 60, 30, 55.0}}) {
        SCOPED_TRACE(std::to_string(k.l1) + "," + std::to_string(k.l2));
        const LightSpringSource source{k.l1, k.l2, units::psToSeconds(k.tauPs),
                                       units::fsToSeconds(k.tau0Fs)};
        SweepFitInput in;
        in.l1 = k.l1;
        in.l2 = k.l2;
        in.tauPs = k.tauPs;
        for (double d : delaysAcross(-100, 100, 9)) {
            // The stage's zero is off by offsetFs: a nominal δt d is a true δt d − offset.
            in.points.push_back({d, theoryOmegaDegPerPs(source, d - k.offsetFs), 0.01});
        }
        auto fit = fitSweep(in);
        ASSERT_TRUE(fit) << fit.error().describe();
        const double chirp = units::radPerS2ToRadPerPs2(core::chirp(source.tau, source.tau0));
        EXPECT_NEAR(fit->chirpRadPerPs2, chirp, 1e-12 * std::abs(chirp));
        EXPECT_NEAR(fit->tau0FsEstimate, k.tau0Fs, 1e-9 * k.tau0Fs);
        EXPECT_NEAR(fit->timeZeroFs, k.offsetFs, 1e-9);
        EXPECT_GT(fit->tau0StderrFs, 0);
    }
}

TEST(SweepFit, Tau0StderrIsTheChirpStderrThroughEq5) {
    // A second way to the derivative: central differences of eq. 5's inverse via chirp().
    SweepFitInput in = exactLine(0.0414, 0, 0.05, delaysAcross(-100, 100, 11));
    auto fit = fitSweep(in);
    ASSERT_TRUE(fit);
    // τ0 such that chirp(τ, τ0) = C, by bisection on chirp() (decreasing in τ0).
    auto tau0For = [](double cRadPerPs2) {
        double lo = 1e-3, hi = 39.999;  // ps
        for (int i = 0; i < 200; ++i) {
            const double mid = (lo + hi) / 2;
            (chirp(40, mid) > cRadPerPs2 ? lo : hi) = mid;
        }
        return (lo + hi) / 2 * 1000;  // fs
    };
    const double c = fit->chirpRadPerPs2, h = 1e-4 * c;
    const double derivative = (tau0For(c + h) - tau0For(c - h)) / (2 * h);
    EXPECT_NEAR(fit->tau0FsEstimate, tau0For(c), 1e-6);
    EXPECT_NEAR(fit->tau0StderrFs, std::abs(derivative) * fit->chirpStderr,
                1e-5 * fit->tau0StderrFs);
}

// A point the daemon did not trust (the reconstruction route, tens of per cent off) must not
// pull the line: the fit with it marked untrusted is the fit of the others alone, and it is
// named, with its residual against that line.
TEST(SweepFit, UntrustedPointsAreLeftOutAndNamed) {
    const double slope = 0.0414, t0 = 12.5;
    SweepFitInput in;
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 0.01);
    for (double d : delaysAcross(-100, 100, 9)) {
        in.points.push_back({d, slope * (d - t0) + noise(rng), 0.01});
    }
    SweepFitInput others = in;
    others.points.erase(others.points.begin() + 6);
    others.points.erase(others.points.begin() + 2);
    const double offBy2 = in.points[2].omegaDegPerPs * 0.4;  // a biased fallback point
    in.points[2].omegaDegPerPs += offBy2;
    in.points[2].omegaStderrDegPerPs = std::abs(offBy2);
    in.points[2].trusted = false;
    in.points[6].omegaDegPerPs *= 0.6;
    in.points[6].trusted = false;

    auto fit = fitSweep(in);
    auto reference = fitSweep(others);
    ASSERT_TRUE(fit) << fit.error().describe();
    ASSERT_TRUE(reference) << reference.error().describe();
    EXPECT_EQ(fit->leftOut, (std::vector<std::size_t>{2, 6}));
    EXPECT_TRUE(reference->leftOut.empty());
    EXPECT_EQ(fit->points, 7u);
    EXPECT_DOUBLE_EQ(fit->slopeDegPerPsPerFs, reference->slopeDegPerPsPerFs);
    EXPECT_DOUBLE_EQ(fit->slopeStderr, reference->slopeStderr);
    EXPECT_DOUBLE_EQ(fit->timeZeroFs, reference->timeZeroFs);
    EXPECT_DOUBLE_EQ(fit->reducedChi2, reference->reducedChi2);
    // Every input point has its residual; the left-out ones against the others' line.
    ASSERT_EQ(fit->residualsDegPerPs.size(), 9u);
    for (std::size_t i : {std::size_t{2}, std::size_t{6}}) {
        const SweepPoint& p = in.points[i];
        const double line = fit->slopeDegPerPsPerFs * (p.delayFs - fit->timeZeroFs);
        EXPECT_NEAR(fit->residualsDegPerPs[i], p.omegaDegPerPs - line, 1e-12);
    }
    EXPECT_NEAR(fit->residualsDegPerPs[0], reference->residualsDegPerPs[0], 1e-12);
    // And what it would have been with them in: visibly pulled.
    SweepFitInput all = in;
    for (auto& p : all.points) p.trusted = true;
    auto pulled = fitSweep(all);
    ASSERT_TRUE(pulled);
    EXPECT_GT(std::abs(pulled->slopeDegPerPsPerFs - slope), 3 * fit->slopeStderr);
    EXPECT_LT(std::abs(fit->slopeDegPerPsPerFs - slope), 3 * fit->slopeStderr);
}

TEST(SweepFit, FewerThanThreeTrustedPointsIsAnErrorThatSaysSo) {
    auto in = exactLine(0.04, 0, 0.01, delaysAcross(-50, 50, 5));
    in.points[0].trusted = in.points[1].trusted = in.points[4].trusted = false;
    auto r = fitSweep(in);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(fieldOf(r), "points");
    EXPECT_NE(r.error().describe().find("2 of 5 points are trusted"), std::string::npos)
        << r.error().describe();

    // Three trusted points, all at one delay: no line through them.
    in = exactLine(0.04, 0, 0.01, {-50, 20, 20, 20, 50});
    in.points[0].trusted = in.points[4].trusted = false;
    r = fitSweep(in);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().describe().find("different delays"), std::string::npos);
}

TEST(SweepFit, BadInputNamesTheField) {
    const auto good = exactLine(0.04, 0, 0.01, delaysAcross(-50, 50, 5));

    SweepFitInput twoPoints = good;
    twoPoints.points.resize(2);
    auto r = fitSweep(twoPoints);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(fieldOf(r), "points");

    SweepFitInput sameDelay = good;
    for (auto& p : sameDelay.points) p.delayFs = 20;
    r = fitSweep(sameDelay);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "points");
    EXPECT_NE(r.error().describe().find("different delays"), std::string::npos);

    SweepFitInput equalCharges = good;
    equalCharges.l2 = equalCharges.l1;
    r = fitSweep(equalCharges);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "l2");

    SweepFitInput nanDelay = good;
    nanDelay.points[3].delayFs = std::nan("");
    r = fitSweep(nanDelay);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "points[3].delay_fs");

    SweepFitInput infOmega = good;
    infOmega.points[1].omegaDegPerPs = INFINITY;
    r = fitSweep(infOmega);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "points[1].omega_deg_per_ps");

    SweepFitInput negativeStderr = good;
    negativeStderr.points[4].omegaStderrDegPerPs = -0.1;
    r = fitSweep(negativeStderr);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "points[4].omega_stderr_deg_per_ps");

    SweepFitInput badTau = good;
    badTau.tauPs = 0;
    r = fitSweep(badTau);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "tau_ps");

    // Constant Ω (a still pattern at every delay, or a stuck analysis): no time zero.
    SweepFitInput flat = good;
    for (auto& p : flat.points) p.omegaDegPerPs = 0.7;
    r = fitSweep(flat);
    ASSERT_FALSE(r);
    EXPECT_EQ(fieldOf(r), "points");
    EXPECT_NE(r.error().describe().find("change with the delay"), std::string::npos);

    EXPECT_TRUE(fitSweep(good));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::core
