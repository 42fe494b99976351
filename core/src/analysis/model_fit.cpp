#include <cup/core/model_fit.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "analysis/model_fit_covariance.h"
#include "analysis/model_fit_forward.h"
#include "analysis/model_fit_input.h"
#include "analysis/model_fit_parameters.h"
#include "analysis/model_fit_report.h"
#include "analysis/model_fit_solver.h"
#include "analysis/model_fit_spatial.h"
#include "analysis/model_fit_stages.h"
#include "analysis/model_fit_start.h"
#include "analysis/model_fit_structure.h"
#include "analysis/model_fit_temporal.h"

namespace cup::core {

namespace {

constexpr std::size_t kScanCandidates = 3;
// How far the solve may move the beam from the scan's start (px, frames) before the scan is
// repeated about the solved position. The reconstruction route's centre is usually 1–3 px
// off (its centroid follows the petals) and its envelope within ~1.5 frames, which the scan
// tolerates; a reconstruction that traded rows for time (4–20 px, 4–17 frames seen) is what
// leaves a fast pattern's δω unfound. A rescan costs a scan and four probes.
constexpr double kRescanShiftPx = 4.0;
constexpr double kRescanShiftFrames = 2.0;
// Frames the model does not describe this badly (no light spring) are not worth a second look.
constexpr double kRescanChi2 = 3.0;

// The measurement-sized picture of a model known over `region`: the background elsewhere.
Image fullFrame(std::size_t rows, std::size_t cols, const fit::Region& region,
                const std::vector<double>& values, double background) {
    Image out(rows, cols);
    out.fill(static_cast<float>(background));
    for (std::size_t rr = 0; rr < region.rows; ++rr) {
        float* row = out.row(region.row0 + rr) + region.col0;
        for (std::size_t cc = 0; cc < region.cols; ++cc) {
            row[cc] = static_cast<float>(values[rr * region.cols + cc]);
        }
    }
    return out;
}

}  // namespace

const FittedParameter* ModelFitResult::parameter(std::string_view name) const {
    for (const FittedParameter& p : parameters) {
        if (p.name == name) return &p;
    }
    return nullptr;
}

Expected<ModelFitResult> fitLightSpring(const ModelFitInput& in) {
    const auto began = std::chrono::steady_clock::now();
    CUP_TRY(fit::validateInput(in));
    fit::ModelContext context =
        fit::makeContext(in.source, in.geometry, in.mask.height(), in.mask.width(), in.timeAxis);
    context.sech2Envelope = in.envelope == PulseEnvelopeShape::kSech2;
    const fit::NoiseModel noise = fit::makeNoiseModel(in.noise);

    const fit::StartGuess start = fit::initialGuess(in, context, noise);
    const fit::ParameterLimits limits = fit::makeLimits(start.params, context, in.options);
    fit::ParamVector shape = start.params;
    fit::clampInto(limits, shape);

    // Candidate starts for δω: the scan's best minima and the caller's value.
    std::vector<double> extra;
    if (in.start.omega) extra.push_back(start.params[fit::kBeat]);
    const fit::Setup scan =
        fit::makeSetup(in, context, noise, fit::beamBox(shape, context, fit::kBoxMargin),
                       fit::blurRadiusWithRoom(shape[fit::kBlur]), nullptr);
    const std::vector<fit::BeatCandidate> candidates =
        fit::scanBeat(shape, context, in.mask, *scan.model, scan.residuals->data(),
                      scan.residuals->weights(), extra, kScanCandidates, in.options.threads);

    fit::Solution best = fit::solveCandidates(candidates, shape, !start.lightFound, in, context,
                                              noise, limits, scan.model);

    // The scan holds the start's beam where the start put it. A fast-turning pattern shows in
    // the raw frame only through the mask's code, which decorrelates within a pixel: a start
    // centre a few pixels off (a reconstruction can trade rows for time) leaves the true δω
    // no dip to find, while the solve still moves the beam into place. Then scan again there.
    if (start.lightFound && best.usable &&
        best.reducedCost <= kRescanChi2 * in.options.chi2Threshold) {
        const double moved = std::hypot(best.params[fit::kCentreX] - shape[fit::kCentreX],
                                        best.params[fit::kCentreY] - shape[fit::kCentreY]);
        const double shifted = std::abs(best.params[fit::kCentreT] - shape[fit::kCentreT]);
        if (moved > kRescanShiftPx || shifted > kRescanShiftFrames) {
            fit::ParamVector placed = shape;
            for (int p : {fit::kCentreX, fit::kCentreY, fit::kCentreT, fit::kWidth, fit::kBlur}) {
                placed[static_cast<std::size_t>(p)] = best.params[static_cast<std::size_t>(p)];
            }
            fit::clampInto(limits, placed);
            std::vector<double> beats = extra;
            beats.push_back(best.params[fit::kBeat]);
            const fit::Setup rescan =
                fit::makeSetup(in, context, noise, fit::beamBox(placed, context, fit::kBoxMargin),
                               fit::blurRadiusWithRoom(placed[fit::kBlur]), nullptr);
            const std::vector<fit::BeatCandidate> again = fit::scanBeat(
                placed, context, in.mask, *rescan.model, rescan.residuals->data(),
                rescan.residuals->weights(), beats, kScanCandidates, in.options.threads);
            fit::Solution second = fit::solveCandidates(again, placed, false, in, context, noise,
                                                        limits, rescan.model, true);
            second.iterations += best.iterations;
            if (second.usable && second.reducedCost < best.reducedCost) {
                best = std::move(second);
            } else {
                best.iterations = second.iterations;
            }
        }
    }

    // The figures and the covariance, with weights from the final model.
    const fit::Setup final =
        fit::makeSetup(in, context, noise, best.box, best.blurRadius, &best.params, best.model);
    const int free = fit::freeCount(limits);
    std::vector<double> model, weighted;
    const fit::FitFigures figures =
        fit::measureFit(in, *final.residuals, best.params, noise, free, model, weighted);
    double chi2 = 0;
    for (double r : weighted) chi2 += r * r;
    // TOOLCHAIN.md §1: (JᵀJ)⁻¹ becomes a covariance only when scaled by σ² = χ²/(N − p).
    const double scale = chi2 / std::max(1.0, static_cast<double>(final.usedPixels) - free);
    const fit::CovarianceOutcome covariance =
        fit::parameterCovariance(*final.residuals, limits, best.params, scale);

    ModelFitResult result;
    result.iterations = best.iterations;
    result.converged = best.usable && best.last.converged;
    result.termination = best.last.termination;
    fit::describeFit(best.params, limits, covariance, context, figures, in.options, result);
    if (!start.lightFound) {
        result.warnings.insert(result.warnings.begin(),
                               "no light stands out of the noise in this frame");
        result.trusted = false;
    } else if (in.options.removeBackgroundGradient) {
        // Stray light: a gradient where no light spring is, which the constant background
        // cannot follow under the petals either. Taken out, the frame is fitted again.
        const fit::BackgroundPlane plane = fit::outsidePlane(in, final.model->region());
        if (plane.significant()) {
            ModelFitInput flattened = in;
            flattened.measurement = fit::withoutGradient(in.measurement, plane);
            flattened.options.removeBackgroundGradient = false;
            auto again = fitLightSpring(flattened);
            if (again) {
                again->iterations += result.iterations;
                again->warnings.insert(
                    again->warnings.begin(),
                    "a background gradient of " + fit::formatNumber(plane.riseAcrossFrame) +
                        " ADU across the frame (stray light?) was measured where no light "
                        "spring is, taken out, and the frame fitted again");
                again->seconds = std::chrono::duration<double>(
                                     std::chrono::steady_clock::now() - began)
                                     .count();
                return again;
            }
        }
    }
    fit::judgeStructure(fit::residualStructure(final.model->region(), weighted, model,
                                               best.params[fit::kBackground], figures.signalPeak,
                                               noise),
                        result);
    if (in.options.predictMeasurement) {
        result.model = fullFrame(in.measurement.height(), in.measurement.width(),
                                 final.model->region(), model, best.params[fit::kBackground]);
    }
    result.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
    return result;
}

Expected<Image> predictLightSpringMeasurement(const LightSpringModelParameters& parameters,
                                              const Image& mask, const ModelFitGeometry& geometry,
                                              const LightSpringSource& source,
                                              const std::optional<TimeAxis>& timeAxis) {
    CUP_TRY(fit::validateGeometry(geometry, timeAxis));
    CUP_TRY(fit::validateSource(source));
    CUP_TRY(fit::validateMask(mask));
    const LightSpringModelParameters& p = parameters;
    for (double v : {p.deltaOmega, p.phase, p.envelopeCentre, p.pulseWidth, p.amplitude1,
                     p.beamRadius1, p.amplitude2, p.beamRadius2, p.centreX, p.centreY, p.armOffsetX,
                     p.armOffsetY, p.ellipticity, p.ellipticityAxis, p.background, p.blurSigma}) {
        if (!std::isfinite(v)) {
            return Error::invalidParams("parameters", "finite model parameters", v);
        }
    }
    if (p.pulseWidth <= 0 || p.beamRadius1 <= 0 || p.beamRadius2 <= 0 || p.blurSigma < 0 ||
        std::abs(p.ellipticity) >= 1) {
        return Error::invalidParams("parameters",
                                    "positive pulse width and beam radii, σ ≥ 0 and |ε| < 1",
                                    std::string("a width, radius, σ or ε out of range"));
    }
    const fit::ModelContext context =
        fit::makeContext(source, geometry, mask.height(), mask.width(), timeAxis);
    CUP_TRY(checkFloatAllocation(context.measurementHeight * mask.width(), "measurement"));
    const fit::ParamVector v = fit::toInternal(p, context);
    const fit::ForwardModel model(context, mask, fit::beamBox(v, context, fit::kBoxMargin),
                                  fit::blurRadiusFor(p.blurSigma), 1);
    std::vector<double> values(model.region().size());
    model.compute(v, values.data(), {});
    return fullFrame(context.measurementHeight, mask.width(), model.region(), values, p.background);
}

}  // namespace cup::core
