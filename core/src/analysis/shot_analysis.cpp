#include <cup/core/shot_analysis.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <utility>

#include <cup/core/units.h>

namespace cup::core {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The model fit's Ω reads as still below this many standard errors, or below the stillness
// target of PHYSICS.md, whichever is larger: a speed the frame cannot tell from zero is no
// direction.
constexpr double kStillStandardErrors = 3;
constexpr double kStillDegPerPs = 0.02;

// Below this σ (px) a sampled Gaussian's side taps are < 0.2 % of its centre.
constexpr double kUnresolvedBlurPx = 0.25;

std::string formatDegPerPs(double value) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.4g", value);
    return buffer;
}

double relative(double value, double reference) {
    return reference != 0 ? (value - reference) / std::abs(reference) : value;
}

Status validateShotInput(const ShotAnalysisInput& in) {
    if (in.measurement == nullptr) {
        return Error::invalidParams("measurement", "a dark-subtracted raw frame", "none");
    }
    if (in.mask == nullptr) return Error::invalidParams("mask", "the DMD mask", "none");
    CUP_TRY(validate(in.source));
    if (in.frames < 3) {
        return Error::invalidParams("frames", "3 frames or more",
                                    static_cast<std::int64_t>(in.frames));
    }
    if (!std::isfinite(in.shearPixelsPerFrame) || in.shearPixelsPerFrame <= 0) {
        return Error::invalidParams("shear_px_per_frame", "a finite shear > 0",
                                    in.shearPixelsPerFrame);
    }
    if (!std::isfinite(in.frameInterval) || in.frameInterval <= 0) {
        return Error::invalidParams("frame_interval", "a finite interval > 0 s",
                                    in.frameInterval);
    }
    if (!std::isfinite(in.commandedDelay)) {
        return Error::invalidParams("delay", "a finite delay", in.commandedDelay);
    }
    const Cube* r = in.reconstruction;
    if (r != nullptr && (r->frames() != in.frames || r->height() != in.mask->height() ||
                         r->width() != in.mask->width())) {
        return Error::invalidParams(
            "reconstruction", "frames × mask height × mask width",
            std::to_string(r->frames()) + "×" + std::to_string(r->height()) + "×" +
                std::to_string(r->width()));
    }
    if (in.fitThreads < 1) {
        return Error::invalidParams("fit_threads", "1 or more",
                                    static_cast<std::int64_t>(in.fitThreads));
    }
    return ok();
}

}  // namespace

Expected<ShotAnalysis> analyzeShot(const ShotAnalysisInput& in) {
    CUP_TRY(validateShotInput(in));
    auto theory = rotationTheory(in.source, in.commandedDelay, in.frameInterval);
    if (!theory) return fail(std::move(theory).error());

    ShotAnalysis out;
    out.theoryOmegaDegPerPs = units::radPerSecondToDegPerPs(theory->omega);
    out.warnings = theory->warnings;
    const int expectedPetals = std::abs(in.source.l1 - in.source.l2);

    // Route 1: angles on the reconstructed frames. Its Ω is biased (PHYSICS.md), but it counts
    // the petals, gives the direction and starts the fit.
    std::optional<RotationMeasurement> rotation;
    if (in.reconstruction != nullptr) {
        RotationAnalysisOptions options;
        options.frameInterval = in.frameInterval;
        options.expectedPetals = expectedPetals;
        auto measured = analyzeRotation(*in.reconstruction, options);
        if (measured) {
            rotation = std::move(*measured);
            out.reconOmegaDegPerPs = units::radPerSecondToDegPerPs(rotation->omega);
            out.reconRelativeError = relative(*out.reconOmegaDegPerPs, out.theoryOmegaDegPerPs);
            out.reconStderrDegPerPs = units::radPerSecondToDegPerPs(rotation->omegaStderr);
            out.petals = out.reconPetals = rotation->petals;
            out.direction = std::string(directionName(rotation->direction));
            for (std::size_t k = 0; k < rotation->times.size(); ++k) {
                if (rotation->weights[k] <= 0) continue;
                out.timesPs.push_back(units::secondsToPs(rotation->times[k]));
                out.anglesDeg.push_back(units::radToDeg(rotation->angles[k]));
            }
            for (const auto& w : rotation->warnings) out.warnings.push_back("reconstruction: " + w);
        } else {
            out.warnings.push_back("reconstruction route failed: " + measured.error().message);
        }
    }

    // Route 2: the light-spring model fitted to the raw frame.
    std::optional<ModelFitResult> fitted;
    if (in.fit) {
        ModelFitInput fit;
        fit.measurement = *in.measurement;
        fit.mask = *in.mask;
        fit.geometry = {in.frames, in.shearPixelsPerFrame, in.frameInterval};
        fit.timeAxis = in.timeAxis;
        fit.source = in.source;
        fit.noise = in.noise;
        fit.envelope = in.envelope;
        if (rotation) {
            fit.start.omega = rotation->omega;
            // One petal pulls the reconstruction's centroid toward itself (several pixels);
            // started there the fit settles with the arms pulled apart and a wrong Ω, while
            // the frame's own moments, over a petal that turns during the pulse, do not.
            if (expectedPetals > 1) {
                fit.start.centreX = rotation->centre.x;
                fit.start.centreY = rotation->centre.y;
            }
        }
        if (in.psfSigmaPx) {
            fit.start.blurSigma = std::max(*in.psfSigmaPx, 0.0);
            // A sampled Gaussian this narrow is a single tap: the frame says nothing about σ
            // there, and a fit left free to look for it crawls toward 0 until it runs out of
            // iterations (the ideal world). Held, it is exact.
            if (*in.psfSigmaPx < kUnresolvedBlurPx) fit.options.fitBlur = false;
        }
        fit.options.saturationAdu = in.saturationAdu;
        fit.options.threads = in.fitThreads;
        fit.options.deadline = in.deadline;
        fit.options.predictMeasurement = false;
        auto result = fitLightSpring(fit);
        if (result) {
            fitted = std::move(*result);
            out.fitOmegaDegPerPs = units::radPerSecondToDegPerPs(fitted->omega);
            out.fitStderrDegPerPs = units::radPerSecondToDegPerPs(fitted->omegaStandardError);
            out.fitTrusted = fitted->trusted;
            if (out.reconOmegaDegPerPs && std::isfinite(*out.fitOmegaDegPerPs)) {
                out.reconBiasDegPerPs = *out.reconOmegaDegPerPs - *out.fitOmegaDegPerPs;
            }
            out.reducedChi2Roi = fitted->reducedChi2Roi;
            out.reducedChi2All = fitted->reducedChi2All;
            out.fitIterations = fitted->iterations;
            out.fitSeconds = fitted->seconds;
            out.parameters = fitted->parameters;
            for (const auto& w : fitted->warnings) out.warnings.push_back("model fit: " + w);
        } else {
            out.warnings.push_back("model fit failed: " + result.error().message);
        }
    }

    if (fitted && fitted->trusted) {
        out.method = "model-fit";
        out.trusted = true;
        out.omegaDegPerPs = *out.fitOmegaDegPerPs;
        out.omegaStderrDegPerPs = *out.fitStderrDegPerPs;
        const double stillBelow =
            std::max(kStillStandardErrors * out.omegaStderrDegPerPs, kStillDegPerPs);
        out.direction = std::abs(out.omegaDegPerPs) < stillBelow
                            ? "still"
                            : (out.omegaDegPerPs > 0 ? "ccw" : "cw");
        // The model has |l1 − l2| petals by construction, and a trusted fit (χ² ≈ 1, a
        // significant interference term) shows the frame has them too: a better count than the
        // dominant harmonic of reconstructed frames, which a dim shot's noise can tip over.
        if (rotation && rotation->petals != expectedPetals) {
            out.warnings.push_back("the reconstructed frames' dominant harmonic is " +
                                   std::to_string(rotation->petals) + ", but the " +
                                   std::to_string(expectedPetals) +
                                   "-petal model describes the raw frame: " +
                                   std::to_string(expectedPetals) + " petals reported");
        }
        out.petals = expectedPetals;
        if (rotation && rotation->direction != RotationDirection::kStill &&
            out.direction != "still" && out.direction != directionName(rotation->direction)) {
            out.warnings.push_back(
                "the reconstructed frames turn the other way than the model fit: the rotation "
                "per frame may be near the aliasing limit");
        }
    } else if (rotation && rotation->confident) {
        out.method = "reconstruction";
        out.omegaDegPerPs = *out.reconOmegaDegPerPs;
        out.warnings.push_back(
            in.fit ? "the model fit is not trusted: Ω comes from the reconstructed frames, "
                     "which are biased (by tens of per cent at slow rotation); the shot is "
                     "untrusted"
                   : "no model fit asked for: Ω comes from the reconstructed frames, which are "
                     "biased (by tens of per cent at slow rotation); the shot is untrusted");
        // The line's scatter says nothing of the bias that reconstruction leakage puts into
        // every frame alike (PHYSICS.md "Two routes"): a stderr without it would be confident
        // and wrong. The raw-frame fit has no leakage, so where it gave an Ω, however
        // untrusted, the two routes' disagreement measures that bias (and a fit thrown far off
        // only makes the stderr larger).
        if (out.reconBiasDegPerPs) {
            out.omegaStderrDegPerPs = std::hypot(*out.reconStderrDegPerPs, *out.reconBiasDegPerPs);
            std::string w = "the reconstruction route's stderr includes its estimated bias, ";
            w += formatDegPerPs(*out.reconBiasDegPerPs);
            w += " °/ps (reconstruction Ω − model-fit Ω)";
            out.warnings.push_back(std::move(w));
        } else {
            out.omegaStderrDegPerPs = kNaN;
            std::string w =
                "the reconstruction route's bias cannot be estimated without a model-fit Ω: its "
                "standard error is unknown (the line fit's scatter alone, ";
            w += formatDegPerPs(*out.reconStderrDegPerPs);
            w += " °/ps, would understate it)";
            out.warnings.push_back(std::move(w));
        }
    } else {
        // Neither route can be believed: say so rather than hand over a number that looks
        // measured. The routes' own values stay in recon/fit for whoever wants to look.
        out.method = "none";
        out.omegaDegPerPs = kNaN;
        out.omegaStderrDegPerPs = kNaN;
        out.direction.clear();
        out.petals = rotation ? rotation->petals : 0;
        out.warnings.push_back("no reliable Ω in this shot: " +
                               std::string(in.fit ? "the model fit is not trusted"
                                                  : "no model fit asked for") +
                               (rotation ? " and the reconstruction route is not confident"
                                         : (in.reconstruction != nullptr
                                                ? " and the reconstruction route failed"
                                                : " and there is no reconstruction")));
    }
    out.relativeError = std::isfinite(out.omegaDegPerPs)
                            ? relative(out.omegaDegPerPs, out.theoryOmegaDegPerPs)
                            : kNaN;
    // Ω is an angle per time: the speed's relative error is Ω's, one to one.
    if (in.timeAxis && std::isfinite(out.omegaDegPerPs)) {
        out.omegaSystDegPerPs = std::abs(out.omegaDegPerPs) * in.timeAxis->relativeShotSpeedUncertainty();
    }
    return out;
}

}  // namespace cup::core
