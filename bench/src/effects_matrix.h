#pragma once
// What real instruments add beyond the fit's model (PHYSICS.md, "Beyond the default world"),
// each at two realistic magnitudes, through the simulated lab and cupd's whole measurement
// chain on the paper's four cases: the trust policy's table. A shot must be within 1 % of
// theory or reported untrusted with a warning; a trusted shot more than 1 % off is a failure.
// Single-threaded use (each shot's fit uses its own threads inside).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <cup/core/expected.h>

#include "lightspring_matrix.h"
#include "lightspring_shot.h"

namespace cup::bench {

struct EffectLevel {
    std::string effect;     // the world key (or "none": the default world)
    std::string magnitude;  // as printed
    std::function<void(sim::WorldConfig&)> apply;
    bool sech2InConfig = false;  // the analysis is told the envelope is sech²
};

// The default run's effects × magnitudes, in print order ("none" first).
const std::vector<EffectLevel>& effectLevels();

struct EffectShot {
    std::string caseName;
    std::uint64_t seed = 0;
    LightSpringOutcome outcome;
    double fitRelativeError = 0;  // fit Ω vs theory, trusted or not (NaN: no fit)
    bool trusted = false;         // method model-fit
};

struct EffectRow {
    const EffectLevel* level = nullptr;
    std::vector<EffectShot> shots;
    double errorAbsMean = 0;  // over every shot's fit Ω
    double errorAbsMax = 0;
    double trustedErrorAbsMax = 0;  // over the trusted shots only (0 when none)
    int trusted = 0;
    bool violation = false;  // a trusted shot more than 1 % off
};

struct EffectOptions {
    int seeds = 1;
    std::uint64_t firstSeed = 1;
    std::vector<std::string> cases{"paper-1", "paper-2", "paper-3", "paper-4"};
    std::vector<std::string> effects;  // world keys; empty: all
    bool strongestOnly = false;        // only each effect's larger magnitude
    LightSpringOptions base;
};

Expected<std::vector<EffectRow>> runEffects(
    const EffectOptions& options,
    const std::function<void(const EffectRow&, const EffectShot&)>& progress = {});

// The most frequent warning among the row's untrusted shots (empty when all are trusted).
std::string commonUntrustedWarning(const EffectRow& row);

}  // namespace cup::bench
