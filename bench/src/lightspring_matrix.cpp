#include "lightspring_matrix.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace cup::bench {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kErrorTarget = 0.01;      // every shot
constexpr double kStillTargetDegPerPs = 0.02;

std::string expectedDirection(double theoryOmega) {
    if (theoryOmega == 0) return "still";
    return theoryOmega > 0 ? "ccw" : "cw";
}

double rms(const std::vector<double>& values) {
    double sum = 0;
    int n = 0;
    for (double v : values) {
        if (!std::isfinite(v)) continue;
        sum += v * v;
        ++n;
    }
    return n > 0 ? std::sqrt(sum / n) : kNaN;
}

double median(std::vector<double> values) {
    std::erase_if(values, [](double v) { return !std::isfinite(v); });
    if (values.empty()) return kNaN;
    std::sort(values.begin(), values.end());
    const std::size_t n = values.size();
    return n % 2 ? values[n / 2] : (values[n / 2 - 1] + values[n / 2]) / 2;
}

// A failed fit counts as the largest error seen, so that it cannot hide in a mean.
double errorOrInfinity(double e) {
    return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

MatrixShot evaluate(const MatrixCase& spec, std::uint64_t seed, LightSpringOutcome outcome,
                    const std::string& direction) {
    MatrixShot s;
    s.seed = seed;
    const double theory = outcome.theoryOmegaDegPerPs;
    const double fit = outcome.fitOmegaDegPerPs;
    s.fitRelativeError = !std::isfinite(fit) ? kNaN
                         : theory != 0       ? (fit - theory) / std::abs(theory)
                                             : fit;
    s.pull = std::isfinite(fit) && outcome.fitStderrDegPerPs > 0
                 ? (fit - outcome.trueOmegaDegPerPs) / outcome.fitStderrDegPerPs
                 : kNaN;
    s.petalsCorrect = outcome.petals == std::abs(spec.l1 - spec.l2);
    s.reconPetalsCorrect = outcome.reconPetals == std::abs(spec.l1 - spec.l2);
    s.directionCorrect = outcome.direction == direction;
    const double limit = spec.delayFs == 0 ? kStillTargetDegPerPs : kErrorTarget;
    s.withinTarget = outcome.method == "model-fit" && std::abs(s.fitRelativeError) < limit;
    s.outcome = std::move(outcome);
    return s;
}

void summarizeCase(MatrixCaseResult& r) {
    std::vector<double> pulls;
    double fitSum = 0, fitAbsSum = 0, reconSum = 0, secondsSum = 0, cpuSum = 0, chi2Sum = 0;
    int reconCount = 0;
    r.fitErrorAbsMax = 0;
    r.reconErrorAbsMax = 0;
    for (const MatrixShot& s : r.shots) {
        const double e = errorOrInfinity(s.fitRelativeError);
        fitSum += e;
        fitAbsSum += std::abs(e);
        r.fitErrorAbsMax = std::max(r.fitErrorAbsMax, std::abs(e));
        if (std::isfinite(s.outcome.reconRelativeError)) {
            reconSum += s.outcome.reconRelativeError;
            r.reconErrorAbsMax =
                std::max(r.reconErrorAbsMax, std::abs(s.outcome.reconRelativeError));
            ++reconCount;
        }
        pulls.push_back(s.pull);
        secondsSum += s.outcome.fitSeconds;
        cpuSum += s.outcome.analysisCpuSeconds;
        chi2Sum += s.outcome.reducedChi2Roi;
        r.modelFitShots += s.outcome.method == "model-fit";
        r.petalsCorrect += s.petalsCorrect;
        r.reconPetalsCorrect += s.reconPetalsCorrect;
        r.directionCorrect += s.directionCorrect;
        r.withinTarget += s.withinTarget;
    }
    const double n = static_cast<double>(r.shots.size());
    r.fitErrorMean = fitSum / n;
    r.fitErrorAbsMean = fitAbsSum / n;
    r.reconErrorMean = reconCount > 0 ? reconSum / reconCount : kNaN;
    if (reconCount == 0) r.reconErrorAbsMax = kNaN;
    r.pullRms = rms(pulls);
    r.fitSecondsMean = secondsSum / n;
    r.analysisCpuSecondsMean = cpuSum / n;
    r.chi2Mean = chi2Sum / n;
}

}  // namespace

LightSpringOptions optionsFor(const MatrixCase& spec, LightSpringOptions base) {
    base.l1 = spec.l1;
    base.l2 = spec.l2;
    base.delayFs = spec.delayFs;
    base.tauPs = spec.tauPs;
    base.tau0Fs = spec.tau0Fs;
    base.ellipticity = spec.ellipticity;
    base.peakPhotoelectrons = spec.peakPhotoelectrons;
    return base;
}

const std::vector<MatrixCase>& defaultMatrix() {
    // Delays: the beat turns δω·Δt_f = C·δt·Δt_f per frame whatever the charges, so the
    // aliasing limit (π per frame) sits at δt ≈ 1090 fs for the default source (τ 40 ps,
    // τ0 48 fs, Δt_f 2 ps); the fast cases go to ~0.8 of it.
    static const std::vector<MatrixCase> cases = {
        {"paper-1", "paper", 1, -1, 30},
        {"paper-2", "paper", 1, -1, 100},
        {"paper-3", "paper", 2, -2, -40},
        {"paper-4", "paper", 2, -2, -80},
        {"petals-3a", "odd-petals", 2, -1, 60},
        {"petals-3b", "odd-petals", 1, -2, -60},
        {"petals-3c", "odd-petals", 3, 0, 50},
        {"petals-1", "odd-petals", 1, 0, 40},
        {"petals-5", "odd-petals", 3, -2, 150},
        {"unequal-2", "unequal", 3, 1, 40},
        {"unequal-4", "unequal", 3, -1, -100},
        {"reversed-2", "reversed", -1, 1, 30},
        {"reversed-3", "reversed", -2, 1, 50},
        {"fast-500", "fast", 1, -1, 500},
        {"fast-900", "fast", 1, -1, 900},
        {"fast-3-800", "fast", 2, -1, -800},
        {"pulse-25ps", "pulse", 1, -1, 30, 25, 35},
        {"pulse-60ps", "pulse", 2, -2, -80, 60, 100},
        {"ellipse-2", "elliptical", 1, -1, 30, 40, 48, 0.05},
        {"ellipse-4", "elliptical", 2, -2, -40, 40, 48, 0.05},
        {"dim-paper-1", "dim", 1, -1, 30, 40, 48, 0, 500},
        {"dim-paper-2", "dim", 1, -1, 100, 40, 48, 0, 500},
        {"dim-paper-3", "dim", 2, -2, -40, 40, 48, 0, 500},
        {"dim-paper-4", "dim", 2, -2, -80, 40, 48, 0, 500},
        {"dim-petals-3", "dim", 2, -1, 60, 40, 48, 0, 500},
        {"dim-ellipse", "dim", 1, -1, 100, 40, 48, 0.05, 500},
        {"still-2", "still", 1, -1, 0},
        {"still-4", "still", 2, -2, 0},
        {"still-dim", "still", 2, -1, 0, 40, 48, 0, 500},
    };
    return cases;
}

Expected<std::vector<MatrixCaseResult>> runLightSpringMatrix(
    const MatrixOptions& options,
    const std::function<void(const MatrixCaseResult&, const MatrixShot&)>& progress) {
    if (options.seeds < 1 || options.seeds > 1000) {
        return Error::invalidParams("seeds", "1 to 1000", static_cast<std::int64_t>(options.seeds));
    }
    std::vector<MatrixCase> chosen;
    for (const std::string& name : options.cases) {
        const auto& all = defaultMatrix();
        auto it = std::find_if(all.begin(), all.end(), [&](const MatrixCase& c) {
            return c.name == name || c.group == name;
        });
        if (it == all.end()) {
            return Error::invalidParams("cases", "case or group names of the matrix", name);
        }
        for (const MatrixCase& c : all) {
            const bool wanted = c.name == name || c.group == name;
            const bool already = std::any_of(chosen.begin(), chosen.end(),
                                             [&](const MatrixCase& d) { return d.name == c.name; });
            if (wanted && !already) chosen.push_back(c);
        }
    }
    if (options.cases.empty()) chosen = defaultMatrix();

    std::vector<MatrixCaseResult> results;
    for (const MatrixCase& spec : chosen) {
        MatrixCaseResult r;
        r.spec = spec;
        for (int k = 0; k < options.seeds; ++k) {
            LightSpringOptions o = optionsFor(spec, options.base);
            o.seed = options.firstSeed + static_cast<std::uint64_t>(k);
            auto outcome = runLightSpringShot(o);
            if (!outcome) return fail(std::move(outcome).error());
            r.theoryOmegaDegPerPs = outcome->theoryOmegaDegPerPs;
            r.expectedDirection = expectedDirection(outcome->theoryOmegaDegPerPs);
            r.shots.push_back(evaluate(spec, o.seed, std::move(*outcome), r.expectedDirection));
            if (progress) progress(r, r.shots.back());
        }
        summarizeCase(r);
        results.push_back(std::move(r));
    }
    return results;
}

MatrixTotals summarize(const std::vector<MatrixCaseResult>& results) {
    MatrixTotals t;
    std::vector<double> pulls, seconds, cpu;
    double abs2000 = 0, recon2000 = 0;
    int moving2000 = 0, recon2000Count = 0;
    for (const MatrixCaseResult& r : results) {
        const bool still = r.spec.delayFs == 0;
        for (const MatrixShot& s : r.shots) {
            ++t.shots;
            t.withinTarget += s.withinTarget;
            t.petalsCorrect += s.petalsCorrect;
            t.reconPetalsCorrect += s.reconPetalsCorrect;
            t.directionCorrect += s.directionCorrect;
            pulls.push_back(s.pull);
            seconds.push_back(s.outcome.fitSeconds);
            cpu.push_back(s.outcome.analysisCpuSeconds);
            t.fitSecondsMax = std::max(t.fitSecondsMax, s.outcome.fitSeconds);
            const double e = std::abs(errorOrInfinity(s.fitRelativeError));
            if (still) {
                t.stillOmegaAbsMax = std::max(t.stillOmegaAbsMax, e);
                continue;
            }
            t.fitErrorAbsMax = std::max(t.fitErrorAbsMax, e);
            if (r.spec.peakPhotoelectrons == 2000) {
                abs2000 += e;
                ++moving2000;
                if (std::isfinite(s.outcome.reconRelativeError)) {
                    recon2000 += std::abs(s.outcome.reconRelativeError);
                    ++recon2000Count;
                }
            }
        }
    }
    t.fitErrorAbsMean2000 = moving2000 > 0 ? abs2000 / moving2000 : kNaN;
    t.reconErrorAbsMean2000 = recon2000Count > 0 ? recon2000 / recon2000Count : kNaN;
    t.pullRms = rms(pulls);
    t.fitSecondsMedian = median(seconds);
    t.analysisCpuSecondsMedian = median(cpu);
    return t;
}

}  // namespace cup::bench
