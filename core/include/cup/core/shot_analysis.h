#pragma once
// One shot's measurement of Ω, both routes, as cupd reports it (API.md shot summary
// `analysis`): the reconstruction route on the reconstructed frames (petals, direction, a start
// for the fit), then the light-spring model fitted to the dark-subtracted raw frame (the
// reported Ω unless its χ² says the model does not describe the frame), theory beside both.
// Used by the daemon's shot pipeline and by cup-bench lightspring. Pure computation; reentrant
// (the fit uses up to `fitThreads` threads inside and starts none that outlive the call).

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/lightspring.h>
#include <cup/core/model_fit.h>
#include <cup/core/rotation_analysis.h>
#include <cup/core/time_axis.h>

namespace cup::core {

struct ShotAnalysisInput {
    const Image* measurement = nullptr;  // dark-subtracted raw frame, ADU
    const Image* mask = nullptr;         // what the reconstruction used (calibrated or nominal)
    const Cube* reconstruction = nullptr;  // may be null: then no reconstruction route
    LightSpringSource source;
    double commandedDelay = 0;  // s, for theory
    std::size_t frames = 32;
    double shearPixelsPerFrame = 1;
    double frameInterval = 2e-12;  // s
    std::optional<TimeAxis> timeAxis;  // calibrate.sweep's; unset: the nominal s and Δt_f
    ModelFitNoise noise;
    PulseEnvelopeShape envelope = PulseEnvelopeShape::kGaussian;  // the source's, from config
    std::optional<double> psfSigmaPx;  // the calibrated sensor PSF
    double saturationAdu = 0;          // 0: none
    bool fit = true;                   // false: reconstruction route only
    int fitThreads = 2;
    std::optional<std::chrono::steady_clock::time_point> deadline;  // bounds the fit's solves
};

struct ShotAnalysis {
    // "model-fit": the fit is trusted; "reconstruction": it is not (or was not run) and the
    // reconstruction route is confident; "none": neither, and Ω, its stderr and the relative
    // error are NaN (the routes' own values stay in recon…/fit… with the warnings saying why).
    std::string method;
    // Whether Ω ± stderr is a measurement to build on: a trusted model fit. The reconstruction
    // route never is (its bias is estimated, not removed: see omegaStderrDegPerPs); a sweep fit
    // leaves untrusted shots out.
    bool trusted = false;
    // The reconstruction route's dominant angular harmonic; |l1 − l2| when the model fit is
    // trusted (its χ² shows the frame has the model's petals; a warning says if the
    // reconstructed frames disagreed); 0 when nothing counted them.
    int petals = 0;
    int reconPetals = 0;  // the reconstruction route's own count (0: no such route)
    std::string direction;  // ccw | cw | still; empty when method is "none"
    double omegaDegPerPs = 0;
    // For method "reconstruction": the line fit's scatter and the route's estimated bias in
    // quadrature. The bias estimate is |recon Ω − fit Ω|: the untrusted fit's Ω has no
    // reconstruction leakage, so the two differ by about the reconstruction route's bias
    // (tens of per cent) plus the fit's own (a few per cent when its model is incomplete).
    // Without a fit Ω there is no estimate and the stderr is NaN (unknown), with a warning.
    double omegaStderrDegPerPs = 0;
    double theoryOmegaDegPerPs = 0;
    double relativeError = 0;  // (Ω − theory) / |theory|; Ω itself when theory is 0
    // The calibrated time axis' share of Ω's uncertainty, beside omegaStderrDegPerPs (which is
    // the frame's own): |Ω| times the speed's relative uncertainty for one shot (the axis'
    // stderr and its shot-to-shot rms, TimeAxis::relativeShotSpeedUncertainty). Unset with the nominal axis
    // (its error is unknown) or without an Ω.
    std::optional<double> omegaSystDegPerPs;
    std::optional<double> reconOmegaDegPerPs;
    std::optional<double> reconRelativeError;  // as relativeError, for the reconstruction route
    std::optional<double> reconStderrDegPerPs;  // the route's line-fit scatter alone
    std::optional<double> reconBiasDegPerPs;    // recon Ω − fit Ω, whenever both exist
    std::optional<double> fitOmegaDegPerPs;    // whenever the fit ran, trusted or not
    std::optional<double> fitStderrDegPerPs;
    bool fitTrusted = false;
    double reducedChi2Roi = 0;
    double reducedChi2All = 0;
    int fitIterations = 0;
    double fitSeconds = 0;
    std::vector<FittedParameter> parameters;
    // The reconstruction route's frames that entered its line fit (the dim pulse edges do not):
    // mid times and unwrapped petal angles relative to the brightest frame, CCW, y up.
    std::vector<double> timesPs;
    std::vector<double> anglesDeg;
    std::vector<std::string> warnings;
};

// Bad input (a null measurement or mask, an invalid source, a reconstruction whose shape is not
// frames × mask) is an Error; a frame that is no light spring, or one either route cannot read,
// is a result whose `method` and `warnings` say so. A model-fit error on a valid input (e.g. a
// measurement of the wrong height) is reported as a warning, and the reconstruction route stands.
Expected<ShotAnalysis> analyzeShot(const ShotAnalysisInput& input);

}  // namespace cup::core
