#pragma once
// The issue-17 pull check: many shots of one light-spring case (or a few, taken in turn) on the
// simulated lab's default world, each with its own world seed (shot noise, read noise, trigger
// jitter, petal phase) and its own DMD pattern, and how the model fit's Ω errors compare with
// the standard errors it reported. Honest errors give pulls (error / stderr) of rms ≈ 1 and an
// error mean well inside the stderr. Single-threaded use (each shot's fit has its own threads).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <cup/core/expected.h>

#include "lightspring_shot.h"

namespace cup::bench {

struct PullsOptions {
    int seeds = 100;
    std::uint64_t firstSeed = 1;
    // Mask seed of shot k: maskSeedOffset + world seed, so that no two shots share a pattern
    // (nor the pattern the other benchmarks use, seed 1).
    std::uint64_t maskSeedOffset = 1000;
    std::vector<std::string> cases{"paper-1"};  // matrix case names or groups; taken in turn
    LightSpringOptions base;
};

struct PullShot {
    std::string caseName;
    std::uint64_t seed = 0;
    std::uint64_t maskSeed = 0;
    double trueOmegaDegPerPs = 0;
    double fitOmegaDegPerPs = 0;  // NaN: the fit failed
    double fitStderrDegPerPs = 0;
    double errorDegPerPs = 0;     // fit − true
    double pull = 0;              // error / stderr; NaN without both
    bool fitTrusted = false;
    double reducedChi2Roi = 0;
    double seconds = 0;  // this shot's wall time, world to analysis
};

// The limits of issue 17 §3.
inline constexpr double kPullRmsLow = 0.85;
inline constexpr double kPullRmsHigh = 1.2;
inline constexpr double kErrorMeanOfStderr = 1.0 / 3.0;

struct PullSummary {
    int shots = 0;
    int pulls = 0;        // shots with a finite fit Ω and stderr
    int untrusted = 0;    // of those, fits the fit itself did not trust (still counted)
    double pullRms = 0;
    double pullMean = 0;
    double errorMeanDegPerPs = 0;
    double errorMeanStderrDegPerPs = 0;  // the error mean's own standard error, rms/√N
    double errorRmsDegPerPs = 0;
    double stderrMeanDegPerPs = 0;
    double errorMeanOverStderr = 0;  // |error mean| / mean stderr
    double relativeErrorMean = 0;    // (fit − true) / |true|, mean
    bool pullRmsWithin = false;
    bool errorMeanWithin = false;
    bool pass = false;  // both, and every shot gave a pull
};

// Statistics over the shots with a finite pull; a shot without one fails the check.
PullSummary summarizePulls(const std::vector<PullShot>& shots);

Expected<std::vector<PullShot>> runPulls(const PullsOptions& options,
                                         const std::function<void(const PullShot&)>& progress = {});

}  // namespace cup::bench
