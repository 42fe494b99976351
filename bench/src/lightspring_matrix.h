#pragma once
// The issue-3 accuracy matrix: every kind of light-spring shot a user could set up, through the
// simulated lab's default world, several seeds each, with per-case statistics of both routes
// to Ω against the targets (model fit < 1 % every shot, mean ≤ 0.3 % at 2000 e⁻, errors
// consistent with the reported stderr, right petals and direction, δt = 0 still).
// Single-threaded use (each shot's fit uses its own threads inside).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <cup/core/expected.h>

#include "lightspring_shot.h"

namespace cup::bench {

struct MatrixCase {
    std::string name;
    // paper | odd-petals | unequal | reversed | fast | pulse | elliptical | dim | still
    std::string group;
    int l1 = 1;
    int l2 = -1;
    double delayFs = 30;
    double tauPs = 40;
    double tau0Fs = 48;
    double ellipticity = 0;
    double peakPhotoelectrons = 2000;
};

// The full matrix, in the order it is printed.
const std::vector<MatrixCase>& defaultMatrix();

// `base` with the case's source, delay, beam and photon budget (seed and the rest as given).
LightSpringOptions optionsFor(const MatrixCase& spec, LightSpringOptions base);

struct MatrixShot {
    std::uint64_t seed = 0;
    LightSpringOutcome outcome;
    double fitRelativeError = 0;  // fit Ω vs theory (NaN when the fit failed)
    double pull = 0;              // (fit Ω − true Ω) / fit stderr
    bool petalsCorrect = false;
    bool reconPetalsCorrect = false;  // the reconstruction route's own count
    bool directionCorrect = false;
    bool withinTarget = false;  // method model-fit, |error| < 1 % (|Ω| < 0.02 °/ps at δt = 0)
};

struct MatrixCaseResult {
    MatrixCase spec;
    double theoryOmegaDegPerPs = 0;
    std::string expectedDirection;
    std::vector<MatrixShot> shots;
    // Over the seeds. For δt = 0 the "errors" are |Ω| in °/ps, as ShotAnalysis reports them.
    double fitErrorMean = 0;     // signed mean
    double fitErrorAbsMean = 0;  // mean |error|
    double fitErrorAbsMax = 0;
    double reconErrorMean = 0;  // signed
    double reconErrorAbsMax = 0;
    double pullRms = 0;
    double fitSecondsMean = 0;
    double analysisCpuSecondsMean = 0;
    double chi2Mean = 0;
    int modelFitShots = 0;
    int petalsCorrect = 0;
    int reconPetalsCorrect = 0;
    int directionCorrect = 0;
    int withinTarget = 0;
};

struct MatrixTotals {
    int shots = 0;
    int withinTarget = 0;
    int petalsCorrect = 0;
    int reconPetalsCorrect = 0;
    int directionCorrect = 0;
    double fitErrorAbsMax = 0;          // over moving cases
    double fitErrorAbsMean2000 = 0;     // mean |error| over moving shots at 2000 e⁻
    double reconErrorAbsMean2000 = 0;
    double stillOmegaAbsMax = 0;        // °/ps, over δt = 0 shots
    double pullRms = 0;                 // over every shot with a fit
    double fitSecondsMedian = 0;
    double fitSecondsMax = 0;
    double analysisCpuSecondsMedian = 0;  // both routes' analysis, all threads
};

struct MatrixOptions {
    int seeds = 3;
    std::uint64_t firstSeed = 1;
    std::vector<std::string> cases;  // names; empty: every case
    LightSpringOptions base;         // size, frames, algorithm, iterations, … for every shot
};

// Runs the matrix; `progress` (may be empty) hears of each shot as it finishes.
Expected<std::vector<MatrixCaseResult>> runLightSpringMatrix(
    const MatrixOptions& options,
    const std::function<void(const MatrixCaseResult&, const MatrixShot&)>& progress = {});

MatrixTotals summarize(const std::vector<MatrixCaseResult>& results);

}  // namespace cup::bench
