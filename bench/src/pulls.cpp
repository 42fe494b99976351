#include "pulls.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "lightspring_matrix.h"

namespace cup::bench {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Expected<std::vector<MatrixCase>> chosenCases(const std::vector<std::string>& names) {
    std::vector<MatrixCase> chosen;
    for (const std::string& name : names) {
        bool found = false;
        for (const MatrixCase& c : defaultMatrix()) {
            if (c.name != name && c.group != name) continue;
            found = true;
            if (c.delayFs == 0) {
                return Error::invalidParams("cases", "moving cases (δt ≠ 0: a still pattern has "
                                            "no relative error)", c.name);
            }
            const bool already = std::any_of(chosen.begin(), chosen.end(),
                                             [&](const MatrixCase& d) { return d.name == c.name; });
            if (!already) chosen.push_back(c);
        }
        if (!found) return Error::invalidParams("cases", "case or group names of the matrix", name);
    }
    if (chosen.empty()) return Error::invalidParams("cases", "at least one case", "none");
    return chosen;
}

}  // namespace

PullSummary summarizePulls(const std::vector<PullShot>& shots) {
    PullSummary s;
    s.shots = static_cast<int>(shots.size());
    double pullSum = 0, pull2 = 0, errSum = 0, err2 = 0, stderrSum = 0, relSum = 0;
    for (const PullShot& p : shots) {
        if (!std::isfinite(p.pull)) continue;
        ++s.pulls;
        s.untrusted += !p.fitTrusted;
        pullSum += p.pull;
        pull2 += p.pull * p.pull;
        errSum += p.errorDegPerPs;
        err2 += p.errorDegPerPs * p.errorDegPerPs;
        stderrSum += p.fitStderrDegPerPs;
        relSum += p.errorDegPerPs / std::abs(p.trueOmegaDegPerPs);
    }
    if (s.pulls == 0) {
        s.pullRms = s.pullMean = s.errorMeanDegPerPs = s.errorMeanStderrDegPerPs = kNaN;
        s.errorRmsDegPerPs = s.stderrMeanDegPerPs = s.errorMeanOverStderr = kNaN;
        s.relativeErrorMean = kNaN;
        return s;
    }
    const double n = s.pulls;
    s.pullRms = std::sqrt(pull2 / n);
    s.pullMean = pullSum / n;
    s.errorMeanDegPerPs = errSum / n;
    s.errorRmsDegPerPs = std::sqrt(err2 / n);
    s.errorMeanStderrDegPerPs = s.errorRmsDegPerPs / std::sqrt(n);
    s.stderrMeanDegPerPs = stderrSum / n;
    s.errorMeanOverStderr = std::abs(s.errorMeanDegPerPs) / s.stderrMeanDegPerPs;
    s.relativeErrorMean = relSum / n;
    s.pullRmsWithin = s.pullRms >= kPullRmsLow && s.pullRms <= kPullRmsHigh;
    s.errorMeanWithin = s.errorMeanOverStderr < kErrorMeanOfStderr;
    s.pass = s.pullRmsWithin && s.errorMeanWithin && s.pulls == s.shots;
    return s;
}

Expected<std::vector<PullShot>> runPulls(const PullsOptions& options,
                                         const std::function<void(const PullShot&)>& progress) {
    if (options.seeds < 1 || options.seeds > 10000) {
        return Error::invalidParams("seeds", "1 to 10000", static_cast<std::int64_t>(options.seeds));
    }
    auto cases = chosenCases(options.cases);
    if (!cases) return fail(std::move(cases).error());
    std::vector<PullShot> shots;
    for (int k = 0; k < options.seeds; ++k) {
        const MatrixCase& spec = (*cases)[static_cast<std::size_t>(k) % cases->size()];
        LightSpringOptions o = optionsFor(spec, options.base);
        o.seed = options.firstSeed + static_cast<std::uint64_t>(k);
        o.maskSeed = options.maskSeedOffset + o.seed;
        const auto begun = std::chrono::steady_clock::now();
        auto outcome = runLightSpringShot(o);
        if (!outcome) return fail(std::move(outcome).error());
        PullShot p;
        p.caseName = spec.name;
        p.seed = o.seed;
        p.maskSeed = o.maskSeed;
        p.trueOmegaDegPerPs = outcome->trueOmegaDegPerPs;
        p.fitOmegaDegPerPs = outcome->fitOmegaDegPerPs;
        p.fitStderrDegPerPs = outcome->fitStderrDegPerPs;
        p.errorDegPerPs = p.fitOmegaDegPerPs - p.trueOmegaDegPerPs;
        p.pull = std::isfinite(p.errorDegPerPs) && p.fitStderrDegPerPs > 0
                     ? p.errorDegPerPs / p.fitStderrDegPerPs
                     : kNaN;
        p.fitTrusted = outcome->fitTrusted;
        p.reducedChi2Roi = outcome->reducedChi2Roi;
        p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begun).count();
        shots.push_back(p);
        if (progress) progress(shots.back());
    }
    return shots;
}

}  // namespace cup::bench
