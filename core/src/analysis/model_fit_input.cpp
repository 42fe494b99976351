#include "analysis/model_fit_input.h"

#include <cup/core/units.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "analysis/model_fit_start.h"

namespace cup::core::fit {

namespace {

constexpr double kDefaultBlurSigma = 0.6;   // px: the lab's sensor
constexpr double kMinimumStartBlur = 0.05;  // px: σ = 0 would start the fit where ∂/∂σ = 0

bool finite(double v) { return std::isfinite(v); }

Status checkOptional(const std::optional<double>& v, const char* field, bool positive) {
    if (!v) return ok();
    if (!finite(*v) || (positive && *v <= 0)) {
        return Error::invalidParams(field, positive ? "a positive, finite value" : "a finite value",
                                    *v);
    }
    return ok();
}

Status checkFinite(const Image& image, const char* field) {
    std::size_t bad = 0;
    if (!allFinite(image.data(), image.size(), &bad)) {
        return Error::invalidParams(
            field, "finite pixel values", static_cast<double>(image.data()[bad]),
            std::string("invalid ") + field + ": pixel (" + std::to_string(bad / image.width()) +
                ", " + std::to_string(bad % image.width()) + ") is not finite");
    }
    return ok();
}

}  // namespace

Status validateGeometry(const ModelFitGeometry& g, const std::optional<TimeAxis>& timeAxis) {
    if (g.frames < 2 || g.frames > 4096) {
        return Error::invalidParams("frames", "between 2 and 4096 frames",
                                    static_cast<std::int64_t>(g.frames));
    }
    if (!finite(g.shearPixelsPerFrame) || g.shearPixelsPerFrame <= 0 ||
        g.shearPixelsPerFrame > 64) {
        return Error::invalidParams("shear_px_per_frame", "a shear in (0, 64] pixels per frame",
                                    g.shearPixelsPerFrame);
    }
    if (!finite(g.frameInterval) || g.frameInterval <= 0) {
        return Error::invalidParams("frame_interval_ps", "a positive, finite frame interval",
                                    units::secondsToPs(g.frameInterval));
    }
    if (timeAxis) return validate(*timeAxis, static_cast<double>(g.frames) * g.frameInterval);
    return ok();
}

Status validateSource(const LightSpringSource& s) {
    // The fit needs only τ; τ0 = 0 means "unknown" here. Everything else is checked by the
    // physics' own validation, so both give the same messages.
    LightSpringSource checked = s;
    if (checked.tau0 == 0 && finite(checked.tau) && checked.tau > 0) checked.tau0 = checked.tau / 2;
    return validate(checked);
}

Status validateMask(const Image& mask) {
    if (mask.height() < 4 || mask.width() < 4) {
        return Error::invalidParams("mask", "a mask of at least 4×4 pixels",
                                    static_cast<std::int64_t>(mask.size()));
    }
    CUP_TRY(checkFinite(mask, "mask"));
    double sum = 0;
    for (std::size_t k = 0; k < mask.size(); ++k) sum += std::abs(mask.data()[k]);
    if (!(sum > 0)) {
        return Error::invalidParams("mask", "a mask that lets some light through",
                                    std::string("an all-zero mask"),
                                    "invalid mask: it is empty (all zero), so the frame carries "
                                    "no image of the scene");
    }
    return ok();
}

Status validateInput(const ModelFitInput& in) {
    CUP_TRY(validateGeometry(in.geometry, in.timeAxis));
    CUP_TRY(validateSource(in.source));
    CUP_TRY(validateMask(in.mask));
    const std::size_t rows =
        measurementRows(in.mask.height(), in.geometry.frames, in.geometry.shearPixelsPerFrame);
    if (in.measurement.height() != rows || in.measurement.width() != in.mask.width()) {
        return Error::invalidParams(
            "measurement",
            std::to_string(rows) + "×" + std::to_string(in.mask.width()) +
                " pixels (mask rows + shear·(frames − 1) by mask columns)",
            std::to_string(in.measurement.height()) + "×" + std::to_string(in.measurement.width()));
    }
    CUP_TRY(checkFinite(in.measurement, "measurement"));

    const ModelFitNoise& n = in.noise;
    if (!finite(n.gain) || n.gain <= 0) {
        return Error::invalidParams("gain", "a positive gain in ADU per electron", n.gain);
    }
    if (!finite(n.excessNoiseFactor) || n.excessNoiseFactor < 0) {
        return Error::invalidParams("excess_noise_factor", "a finite factor ≥ 0",
                                    n.excessNoiseFactor);
    }
    if (!finite(n.readNoise) || n.readNoise < 0) {
        return Error::invalidParams("read_noise", "a finite read noise ≥ 0 electrons", n.readNoise);
    }

    const ModelFitStart& s = in.start;
    CUP_TRY(checkOptional(s.omega, "start.omega", false));
    CUP_TRY(checkOptional(s.phase, "start.phase", false));
    CUP_TRY(checkOptional(s.centreX, "start.centre_x", false));
    CUP_TRY(checkOptional(s.centreY, "start.centre_y", false));
    CUP_TRY(checkOptional(s.beamRadius, "start.beam_radius", true));
    CUP_TRY(checkOptional(s.blurSigma, "start.blur_sigma", false));
    CUP_TRY(checkOptional(s.envelopeCentre, "start.envelope_centre", false));
    if (s.blurSigma && *s.blurSigma < 0) {
        return Error::invalidParams("start.blur_sigma", "a blur σ ≥ 0 pixels", *s.blurSigma);
    }

    const ModelFitOptions& o = in.options;
    if (o.threads < 1 || o.threads > 256) {
        return Error::invalidParams("threads", "between 1 and 256 threads",
                                    static_cast<std::int64_t>(o.threads));
    }
    if (o.maxIterations < 1) {
        return Error::invalidParams("max_iterations", "at least 1 iteration",
                                    static_cast<std::int64_t>(o.maxIterations));
    }
    if (!finite(o.chi2Threshold) || o.chi2Threshold <= 0) {
        return Error::invalidParams("chi2_threshold", "a positive, finite threshold",
                                    o.chi2Threshold);
    }
    if (!finite(o.saturationAdu) || o.saturationAdu < 0) {
        return Error::invalidParams("saturation_adu", "0 (none) or a positive level",
                                    o.saturationAdu);
    }
    return ok();
}

ModelContext makeContext(const LightSpringSource& source, const ModelFitGeometry& geometry,
                         std::size_t sceneHeight, std::size_t sceneWidth,
                         const std::optional<TimeAxis>& timeAxis) {
    ModelContext c;
    c.l1 = source.l1;
    c.l2 = source.l2;
    c.frames = geometry.frames;
    c.shear = geometry.shearPixelsPerFrame;
    c.frameInterval = geometry.frameInterval;
    if (timeAxis) {
        const TimeAxis& a = *timeAxis;
        const double dt = geometry.frameInterval;
        c.sweep = {a.centreRow, a.rowsPerSecond * dt, a.curvature * dt * dt};
    } else {
        // Straight from s, not through rows per second, so that the fixed sweep stays exact.
        const double s = geometry.shearPixelsPerFrame;
        c.sweep = {s * (static_cast<double>(geometry.frames) - 1) / 2, s, 0};
    }
    if (source.tau0 > 0) {
        // δt = δω / C, so h = δt/(2Δt_f) = q / (2 C Δt_f²).
        const double chirpPerFrame2 =
            chirp(source.tau, source.tau0) * geometry.frameInterval * geometry.frameInterval;
        c.halfDelayPerBeat = 1 / (2 * chirpPerFrame2);
    }
    c.sceneHeight = sceneHeight;
    c.sceneWidth = sceneWidth;
    c.measurementHeight =
        measurementRows(sceneHeight, geometry.frames, geometry.shearPixelsPerFrame);
    return c;
}

double NoiseModel::weight(double adu) const { return 1 / std::sqrt(variance(adu)); }

NoiseModel makeNoiseModel(const ModelFitNoise& noise) {
    NoiseModel m;
    m.shot = noise.gain * noise.excessNoiseFactor;
    const double read = noise.gain * noise.readNoise;
    // At least a tenth of an electron's worth, so an ideal sensor still weighs dark pixels.
    m.floor = std::max(read * read, 0.01 * noise.gain * noise.gain);
    return m;
}

bool isSaturated(const ModelFitOptions& options, double adu) {
    return options.saturationAdu > 0 && adu >= options.saturationAdu;
}

StartGuess initialGuess(const ModelFitInput& in, const ModelContext& context,
                        const NoiseModel& noise) {
    const ModelFitStart& start = in.start;
    const double dt = in.geometry.frameInterval;
    const SweepAxis& sweep = context.sweep;
    StartGuess guess;
    ParamVector& p = guess.params;
    p[kBlur] = std::max(start.blurSigma.value_or(kDefaultBlurSigma), kMinimumStartBlur);
    const FrameMoments m = frameMoments(in.measurement, context, std::sqrt(noise.floor), p[kBlur]);
    guess.lightFound = m.found;
    p[kCentreT] = start.envelopeCentre ? *start.envelopeCentre / dt : 0.0;
    p[kCentreX] = start.centreX.value_or(m.centreX);
    if (start.centreY) {
        p[kCentreY] = *start.centreY;
        // The streak's mean row is the centre row plus the sweep's offset at the pulse.
        if (!start.envelopeCentre && m.found) {
            const double half = static_cast<double>(in.geometry.frames) / 2;
            p[kCentreT] = std::clamp(sweep.timeAt(m.rowCentroid - *start.centreY), -half, half);
        }
    } else {
        p[kCentreY] = m.rowCentroid - sweep.offset(p[kCentreT]);
    }
    p[kCentreX] = std::clamp(p[kCentreX], 0.0, static_cast<double>(context.sceneWidth) - 1);
    p[kCentreY] = std::clamp(p[kCentreY], 0.0, static_cast<double>(context.sceneHeight) - 1);
    p[kRadius1] = p[kRadius2] = start.beamRadius.value_or(m.radius);
    p[kWidth] = in.source.tau / dt;
    p[kAmplitude1] = p[kAmplitude2] = 1;
    p[kBackground] = m.background;
    // The phase is not taken: the scan solves it exactly at every δω.
    if (start.omega) p[kBeat] = *start.omega * (in.source.l1 - in.source.l2) * dt;
    return guess;
}

ParameterLimits makeLimits(const ParamVector& start, const ModelContext& context,
                           const ModelFitOptions& options) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    ParameterLimits l;
    l.lower.fill(-kInf);
    l.upper.fill(kInf);
    const double frames = static_cast<double>(context.frames);
    const double width = start[kWidth];
    l.lower[kCentreT] = -(frames + width);
    l.upper[kCentreT] = frames + width;
    l.lower[kWidth] = std::max(0.5, 0.2 * width);
    l.upper[kWidth] = 10 * width;
    l.fixed[kWidth] = !options.fitPulseWidth;
    const double size = static_cast<double>(std::max(context.sceneHeight, context.sceneWidth));
    l.lower[kAmplitude1] = l.lower[kAmplitude2] = 0;
    l.lower[kRadius1] = l.lower[kRadius2] = 0.5;
    l.upper[kRadius1] = l.upper[kRadius2] = 2 * size;
    l.lower[kCentreX] = l.lower[kCentreY] = -0.5;
    l.upper[kCentreX] = static_cast<double>(context.sceneWidth) - 0.5;
    l.upper[kCentreY] = static_cast<double>(context.sceneHeight) - 0.5;
    // The arms are aligned to a fraction of the beam: a wide offset would be another scene.
    const double offset = std::max(2.0, 0.25 * std::min(start[kRadius1], start[kRadius2]));
    l.lower[kOffsetX] = l.lower[kOffsetY] = -offset;
    l.upper[kOffsetX] = l.upper[kOffsetY] = offset;
    l.lower[kEllipCos] = l.lower[kEllipSin] = -0.5;
    l.upper[kEllipCos] = l.upper[kEllipSin] = 0.5;
    l.lower[kBlur] = 0;
    l.upper[kBlur] = 5;
    l.fixed[kBlur] = !options.fitBlur;
    return l;
}

}  // namespace cup::core::fit
