#pragma once
// One simulated-lab shot through cupd's whole measurement chain (what cup-bench lightspring
// prints and its tests check). Single-threaded use.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <cup/core/expected.h>
#include <cup/core/model_fit.h>
#include <cup/sim/world.h>

namespace cup::bench {

struct LightSpringOptions {
    int l1 = 1;
    int l2 = -1;
    double delayFs = 30;
    double tauPs = 40;
    double tau0Fs = 48;
    int size = 256;
    int frames = 32;
    double peakPhotoelectrons = 2000;
    double ellipticity = 0;
    std::uint64_t seed = 1;
    std::uint64_t maskSeed = 1;  // the DMD pattern (core::randomBinaryMask)
    bool ideal = false;
    std::string maskKind = "calibrated";
    bool calibratedMask = true;
    std::string algorithm = "gap-tv";
    int iterations = 60;
    double tvWeight = 0.05;
    // pnp-ffdnet's schedule scale; unset: from the shot's noise (core::lightSpringSigmaScale).
    std::optional<double> sigmaScale;
    bool cycleViews = true;                            // pnp-ffdnet's dihedral view cycling
    double jointTv = 0.0;  // pnp-ffdnet's 3-D TV after each CNN call (× σ); 0 as in the daemon
    int calibrationFrames = 8;
    int fitThreads = 2;
    bool json = false;
    // Sets world keys the options above do not reach (cup-bench effects' instrument flaws);
    // the measurement never sees what it set.
    std::function<void(sim::WorldConfig&)> adjustWorld;
    bool sech2Envelope = false;  // the lab's config says the pulse is sech², and the fit uses it
};

struct LightSpringOutcome {
    double theoryOmegaDegPerPs = 0;
    double trueOmegaDegPerPs = 0;  // the world's, from its true delay
    double omegaDegPerPs = 0;      // reported (the trusted route)
    double omegaStderrDegPerPs = 0;
    double relativeError = 0;      // reported vs theory
    std::string method;            // model-fit | reconstruction | none (then Ω is NaN)
    double fitOmegaDegPerPs = 0;   // NaN when the fit failed
    double fitStderrDegPerPs = 0;
    bool fitTrusted = false;
    double reconOmegaDegPerPs = 0;
    double reconRelativeError = 0;
    int petals = 0;
    int reconPetals = 0;  // the reconstruction route's own count
    std::string direction;
    double psnrDb = 0;
    double reducedChi2Roi = 0;
    double reducedChi2All = 0;
    double reconstructionSeconds = 0;
    double relativeNoise = 0;  // core::brightRelativeNoise of the dark-subtracted frame
    double sigmaScale = 0;     // what pnp-ffdnet's schedule was multiplied by
    double fitSeconds = 0;
    double analysisCpuSeconds = 0;  // CPU time of both routes' analysis, all threads
    double psfSigmaPx = 0;
    double maskShiftRowsPx = 0;
    double maskShiftColumnsPx = 0;
    double maskCorrelation = 0;
    std::vector<std::string> warnings;
    std::vector<core::FittedParameter> fitParameters;
    sim::ShotTruth truth;  // what the world did, to hold the fitted parameters against
};

Expected<LightSpringOutcome> runLightSpringShot(const LightSpringOptions& options);

}  // namespace cup::bench
