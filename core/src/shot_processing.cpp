#include <cup/core/shot_processing.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <cup/core/cup_operator.h>
#include <cup/core/light_spring_prior.h>

namespace cup::core {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

// An empty pixel's weight is 1 / read noise²: a floor keeps it finite when the noise model
// (the ideal world, a photon transfer that found none) says there is none.
constexpr double kReadNoiseFloorE = 0.5;

// The saturation level of a dark-subtracted frame: 16-bit full scale less the dark's peak,
// less one ADU so that a pixel clipped at 65535 over the brightest dark pixel is counted.
double saturationLevel(double darkPeakAdu) { return 65535.0 - darkPeakAdu - 1.0; }

}  // namespace

Expected<ShotProcessing> processShot(const ShotProcessingInput& in, const SolveControl& control) {
    if (in.measurement == nullptr || in.calibrations.mask == nullptr) {
        return Error::invalidParams("measurement", "a dark-subtracted frame and a mask", "none");
    }
    if (in.analyze && !in.reconstruct) {
        return Error::invalidParams("analyze", "false unless reconstruct is true", true,
                                    "the analysis measures angles on the reconstruction: "
                                    "reconstruct the shot too, or analyse it later");
    }
    ShotProcessing out;
    if (!in.reconstruct) return out;

    ModelFitNoise noise = in.calibrations.noise;
    noise.readNoise = std::max(noise.readNoise, kReadNoiseFloorE);

    auto start = Clock::now();
    auto op = CupOperator::create(
        *in.calibrations.mask,
        {in.frames, static_cast<int>(std::lround(in.shearPixelsPerFrame)), ShearAxis::kRows});
    if (!op) return fail(std::move(op).error());

    const ShotReconstructionSettings& settings = in.reconstruction;
    SolverParams params = settings.params;
    params.init = InitialEstimate::kNormalizedAdjoint;
    ShotReconstruction reconstruction;
    reconstruction.algorithm = settings.algorithm;
    // How bright the shot is, for every algorithm (a figure to report); pnp-ffdnet sets the
    // strength of its learned prior by it: the dimmer the shot, the stronger (light_spring_prior.h).
    auto relativeNoise = brightRelativeNoise(*in.measurement, noise);
    reconstruction.relativeNoise = relativeNoise ? *relativeNoise : std::nan("");
    if (settings.algorithm == "pnp-ffdnet") {
        if (settings.sigmaScale) {
            params.sigmaScale = *settings.sigmaScale;
        } else {
            params.sigmaScale = lightSpringSigmaScale(relativeNoise ? *relativeNoise : std::nan(""));
            if (!relativeNoise) {
                out.warnings.push_back("the shot's noise could not be estimated (" +
                                       relativeNoise.error().message +
                                       "): pnp-ffdnet used the bright-shot prior");
            }
        }
        reconstruction.sigmaScale = params.sigmaScale;
    }
    std::unique_ptr<Denoiser> denoiser;
    if (settings.denoiser) denoiser = std::make_unique<SharedDenoiser>(settings.denoiser);
    auto solver = makeSolver(settings.algorithm, params, std::move(denoiser));
    if (!solver) return fail(std::move(solver).error());
    auto report = (*solver)->solve(*op, *in.measurement, reconstruction.cube, control);
    if (!report) return fail(std::move(report).error());
    out.reconstructSeconds = secondsSince(start);
    if (report->status == SolveStatus::kCancelled || report->status == SolveStatus::kTimedOut) {
        out.interrupted = report->status;
        out.interruptedAtIteration = report->iterations;
        return out;
    }
    if (report->status == SolveStatus::kDiverged) {
        out.warnings.push_back("the reconstruction diverged; its frames are not reliable");
    }
    reconstruction.report = *report;
    out.reconstruction = std::move(reconstruction);
    if (!in.analyze) return out;

    if (in.analysisBegins) in.analysisBegins();
    start = Clock::now();
    ShotAnalysisInput analysis;
    analysis.measurement = in.measurement;
    analysis.mask = in.calibrations.mask;
    analysis.reconstruction = &out.reconstruction->cube;
    analysis.source = in.source;
    analysis.commandedDelay = in.commandedDelay;
    analysis.frames = in.frames;
    analysis.shearPixelsPerFrame = in.shearPixelsPerFrame;
    analysis.frameInterval = in.frameInterval;
    analysis.timeAxis = in.timeAxis;
    analysis.noise = noise;
    analysis.envelope = in.envelope;
    analysis.psfSigmaPx = in.calibrations.psfSigmaPx;
    analysis.saturationAdu = saturationLevel(in.calibrations.darkPeakAdu);
    analysis.fitThreads = in.fitThreads;
    analysis.deadline = control.deadline;
    auto analysed = analyzeShot(analysis);
    if (!analysed) return fail(std::move(analysed).error());
    out.analyzeSeconds = secondsSince(start);
    // The fit's solves stop at the deadline with whatever they reached: not a result to report.
    if (control.deadline && Clock::now() > *control.deadline) {
        out.analysisTimedOut = true;
        return out;
    }
    out.analysis = std::move(*analysed);
    return out;
}

SharedDenoiser::SharedDenoiser(std::shared_ptr<Denoiser> shared) : shared_(std::move(shared)) {}

std::string SharedDenoiser::name() const { return shared_->name(); }

Status SharedDenoiser::denoise(Cube& x, float strength) { return shared_->denoise(x, strength); }

void SharedDenoiser::startSolve() { shared_->startSolve(); }

}  // namespace cup::core
