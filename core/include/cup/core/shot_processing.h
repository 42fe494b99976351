#pragma once
// One shot's processing after its readout, the same for the daemon (shot.acquire, recon.run)
// and cup-bench lightspring: the dark-subtracted raw frame, the calibrations and the
// parameters → the reconstructed cube with its solver report, and the analysis of both routes.
// The policies that used to be written twice live here: the read-noise floor of the weights,
// pnp-ffdnet's σ-scale from the shot's own brightness, the saturation level left by the dark
// frame, the normalised initial estimate. Pure computation; reentrant. The learned denoiser is
// loaded once by the caller and handed in (SharedDenoiser), not read from disk per shot.

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <cup/core/cube.h>
#include <cup/core/denoiser.h>
#include <cup/core/expected.h>
#include <cup/core/lightspring.h>
#include <cup/core/model_fit.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/solver.h>
#include <cup/core/time_axis.h>

namespace cup::core {

// What the lab measured before the shot (or the nominal stand-ins the caller chose).
struct ShotCalibrations {
    const Image* mask = nullptr;  // H × W: calibrated (PSF-deconvolved) or nominal
    ModelFitNoise noise;          // photon transfer, or the config's nominal sensor
    std::optional<double> psfSigmaPx;
    double darkPeakAdu = 0;  // the dark frame's brightest pixel (0: none subtracted)
};

struct ShotReconstructionSettings {
    std::string algorithm = "admm-tv";
    SolverParams params;  // iterations, tv weight, rho, lambda, cycle views, joint TV, …
    // pnp-ffdnet: unset → lightSpringSigmaScale of the shot's bright-pixel noise.
    std::optional<double> sigmaScale;
    // pnp-ffdnet's CNN; null → loaded from disk by makeSolver (a caller that runs many shots
    // keeps one and passes it).
    std::shared_ptr<Denoiser> denoiser;
};

struct ShotProcessingInput {
    const Image* measurement = nullptr;  // dark-subtracted raw frame, ADU
    ShotCalibrations calibrations;
    LightSpringSource source;
    PulseEnvelopeShape envelope = PulseEnvelopeShape::kGaussian;  // the source's, from config
    double commandedDelay = 0;  // s
    std::size_t frames = 32;
    double shearPixelsPerFrame = 1;
    double frameInterval = 2e-12;  // s
    std::optional<TimeAxis> timeAxis;  // calibrate.sweep's; unset: the nominal s and Δt_f
    bool reconstruct = true;
    bool analyze = true;  // needs reconstruct
    ShotReconstructionSettings reconstruction;
    int fitThreads = 2;
    std::function<void()> analysisBegins;  // may be empty: a caller's progress report
};

struct ShotReconstruction {
    Cube cube;
    SolveReport report;
    std::string algorithm;
    std::optional<double> sigmaScale;  // pnp-ffdnet only: the σ-scale used
    // The shot's bright-pixel relative noise (brightRelativeNoise; NaN: not estimated), which
    // sets pnp-ffdnet's σ-scale.
    std::optional<double> relativeNoise;
};

struct ShotProcessing {
    // Empty when not asked for, or when the solve was interrupted (then `interrupted` says why
    // and nothing after the solve ran).
    std::optional<ShotReconstruction> reconstruction;
    std::optional<ShotAnalysis> analysis;
    std::optional<SolveStatus> interrupted;  // kCancelled or kTimedOut
    int interruptedAtIteration = 0;
    bool analysisTimedOut = false;  // the fit's solves reached the deadline: not a result
    std::vector<std::string> warnings;  // the processing's own (the analysis carries its own)
    double reconstructSeconds = 0;
    double analyzeSeconds = 0;
};

// `control`: stop token, progress and deadline of the reconstruction; its deadline also bounds
// the fit's solves. Errors: bad inputs or parameters, and solver or analysis failures.
Expected<ShotProcessing> processShot(const ShotProcessingInput& input, const SolveControl& control);

// A denoiser held by the caller for many solves: makeSolver takes ownership of what it is
// given, so each solve gets one of these, which forwards to the shared one. A CNN's session is
// not reentrant: one solve at a time per shared denoiser (the daemon's job runner runs one;
// a caller that solves in parallel keeps one denoiser per thread).
class SharedDenoiser final : public Denoiser {
public:
    explicit SharedDenoiser(std::shared_ptr<Denoiser> shared);
    std::string name() const override;
    Status denoise(Cube& x, float strength) override;
    void startSolve() override;

private:
    std::shared_ptr<Denoiser> shared_;
};

}  // namespace cup::core
