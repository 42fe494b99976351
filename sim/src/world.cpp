#include <cup/sim/world.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

#include "gain_map.h"
#include "mask_optics.h"
#include "random_stream.h"
#include "sensor_blur.h"
#include "sensor_noise.h"
#include "source_model.h"
#include "stray_light.h"
#include "sweep_renderer.h"

namespace cup::sim {

namespace {

constexpr double kMaxDelay = 1e-9;  // s: core's bound on δt
// Focus mode integrates the pulse out to ±2 τ, where its intensity is 1.5e-5 of the peak.
constexpr double kFocusSpanInTaus = 2.0;
// Focus-mode time step: the Operate sub-step, or finer where the pulse is short or the beat
// fast (so that the sum does not alias the petals' turning).
constexpr double kFocusStepsPerTau = 32.0;
constexpr double kFocusMaxBeatPerStep = 0.5;  // rad

struct ShotDraws {
    double jitter = 0;     // uniform in [−1, 1)
    double phase = 0;      // uniform in [0, 1)
    double axis = 0;       // uniform in [0, 1)
    double arm2Axis = 0;   // uniform in [0, 1)
    double gradient = 0;   // uniform in [0, 1)
};

// Always the same draws in this order (new ones only appended), so switching one knob leaves
// the others' values alone.
ShotDraws drawShot(std::uint64_t seed, std::uint64_t shotIndex) {
    RandomStream random(seed, RandomPurpose::kShot, shotIndex, 0);
    ShotDraws d;
    d.jitter = 2.0 * random.uniform() - 1.0;
    d.phase = random.uniform();
    d.axis = random.uniform();
    d.arm2Axis = random.uniform();
    d.gradient = random.uniform();
    return d;
}

// The shot's sweep speed error: its own stream, so that the three draws above keep their values.
double drawSweepSpeedError(const WorldConfig& config, std::uint64_t shotIndex) {
    if (config.sweep.jitterRel == 0) return config.sweep.speedError;
    RandomStream random(config.seed, RandomPurpose::kShot, shotIndex, 1);
    return config.sweep.speedError + config.sweep.jitterRel * random.normal();
}

float peakOf(const core::Image& image) {
    const float* p = image.data();
    return image.size() == 0 ? 0.0f : *std::max_element(p, p + image.size());
}

void scaleImage(core::Image& image, double factor) {
    const auto f = static_cast<float>(factor);
    float* p = image.data();
    for (std::size_t k = 0; k < image.size(); ++k) p[k] *= f;
}

// A point deposited on the scene grid, shared bilinearly between its four nearest pixels.
core::Image pointScene(std::size_t height, std::size_t width, double column, double row) {
    core::Image scene(height, width);
    const double i0 = std::floor(row), j0 = std::floor(column);
    const double fi = row - i0, fj = column - j0;
    const std::array<double, 2> wi{1 - fi, fi}, wj{1 - fj, fj};
    for (int di = 0; di < 2; ++di) {
        for (int dj = 0; dj < 2; ++dj) {
            const double i = i0 + di, j = j0 + dj;
            const double weight =
                wi[static_cast<std::size_t>(di)] * wj[static_cast<std::size_t>(dj)];
            if (weight <= 0 || i < 0 || j < 0 || i >= static_cast<double>(height) ||
                j >= static_cast<double>(width)) {
                continue;
            }
            scene.at(static_cast<std::size_t>(i), static_cast<std::size_t>(j)) +=
                static_cast<float>(weight);
        }
    }
    return scene;
}

void multiply(core::Image& image, const core::Image& by) {
    float* p = image.data();
    const float* q = by.data();
    for (std::size_t k = 0; k < image.size(); ++k) p[k] *= q[k];
}

bool isBinary(const core::Image& mask) {
    const float* p = mask.data();
    return std::all_of(p, p + mask.size(), [](float v) { return v == 0.0f || v == 1.0f; });
}

}  // namespace

World::World(const WorldConfig& config)
    : config_(effectiveConfig(config)),
      nominalMask_(config_.geometry.height, config_.geometry.width),
      fixedPattern_(makeFixedPattern(sensorRows(config_.geometry), config_.geometry.width,
                                     config_.sensor.fixedPatternRmsAdu, config_.seed)),
      gainMap_(makeGainMap(sensorRows(config_.geometry), config_.geometry.width,
                           config_.sensor.mcpGainNonuniformity, config_.seed)),
      streak_(defaultStreakSettings(config_)) {
    nominalMask_.fill(1.0f);
    imagedMask_ = imageMask(nominalMask_, maskImagingOf(config_.optics));
}

Expected<World> World::create(const WorldConfig& config) {
    const WorldConfig effective = effectiveConfig(config);
    CUP_TRY(validate(effective));
    const std::size_t sensorPixels = sensorRows(effective.geometry) * effective.geometry.width;
    CUP_TRY(core::checkFloatAllocation(sensorPixels * 8, "simulated world"));
    return World(effective);
}

std::size_t World::sensorHeight() const { return sensorRows(config_.geometry); }
std::size_t World::sensorWidth() const { return config_.geometry.width; }

Status World::setMask(const core::Image& binaryMask) {
    const WorldGeometry& g = config_.geometry;
    if (binaryMask.height() != g.height || binaryMask.width() != g.width) {
        return Error::invalidParams(
            "mask",
            "a mask of the scene's size " + std::to_string(g.height) + "×" +
                std::to_string(g.width),
            std::to_string(binaryMask.height()) + "×" + std::to_string(binaryMask.width()));
    }
    if (!isBinary(binaryMask)) {
        return Error::invalidParams("mask", "a binary mask (every value 0 or 1)",
                                    std::string("other values"));
    }
    nominalMask_ = binaryMask;
    imagedMask_ = imageMask(nominalMask_, maskImagingOf(config_.optics));
    return ok();
}

Status World::setStreak(const StreakSettings& settings) {
    CUP_TRY(validate(settings));
    streak_ = settings;
    return ok();
}

double World::frameInterval() const {
    return frameIntervalFor(streak_.timeRange, config_.geometry.frames);
}

double World::mcpMultiplier() const { return mcpGainMultiplier(streak_.mcpGain, config_.sweep); }

Status World::setCommandedDelay(double delay) {
    if (!std::isfinite(delay) || std::abs(delay) > kMaxDelay) {
        return Error::invalidParams("delay_fs", "a finite delay within ±1e6 fs",
                                    units::secondsToFs(delay));
    }
    commandedDelay_ = delay;
    return ok();
}

double World::trueDelay() const { return commandedDelay_ - config_.interferometer.delayZeroOffset; }

Status World::setIllumination(const Illumination& illumination) {
    if (illumination.kind == IlluminationKind::kFlat &&
        !(std::isfinite(illumination.flatPhotoelectrons) &&
          illumination.flatPhotoelectrons >= 0 && illumination.flatPhotoelectrons <= 1e9)) {
        return Error::invalidParams("level", "a flat lamp level of 0 to 1e9 photoelectrons",
                                    illumination.flatPhotoelectrons);
    }
    if (illumination.kind == IlluminationKind::kPulseTrain &&
        !(std::isfinite(illumination.pulseSpacing) && illumination.pulseSpacing >= 1e-13 &&
          illumination.pulseSpacing <= 1e-9)) {
        return Error::invalidParams("pulse_spacing_ps", "an etalon spacing of 0.1 to 1000 ps",
                                    units::secondsToPs(illumination.pulseSpacing));
    }
    if (!(std::isfinite(illumination.spotPhotoelectrons) && illumination.spotPhotoelectrons >= 0 &&
          illumination.spotPhotoelectrons <= 1e15)) {
        return Error::invalidParams("photoelectrons", "a spot count of 0 to 1e15 photoelectrons",
                                    illumination.spotPhotoelectrons);
    }
    if (illumination.kind == IlluminationKind::kPoint ||
        illumination.kind == IlluminationKind::kPulseTrain) {
        const double maxColumn = static_cast<double>(config_.geometry.width - 1);
        const double maxRow = static_cast<double>(config_.geometry.height - 1);
        const bool defaulted = illumination.pointColumn < 0 && illumination.pointRow < 0;
        if (!defaulted &&
            !(illumination.pointColumn >= 0 && illumination.pointColumn <= maxColumn &&
              illumination.pointRow >= 0 && illumination.pointRow <= maxRow)) {
            return Error::invalidParams("point",
                                        "a position on the scene grid (column 0.." +
                                            toString(maxColumn) + ", row 0.." + toString(maxRow) +
                                            ")",
                                        std::string("(") + toString(illumination.pointColumn) +
                                            ", " + toString(illumination.pointRow) + ")");
        }
    }
    illumination_ = illumination;
    return ok();
}

namespace {

// Everything a shot's rendering needs, fixed before any pixel is touched.
struct ShotPlan {
    ShotTruth truth;
    ArmGeometry arm1;
    ArmGeometry arm2;
    PulseTiming timing;
};

ShotPlan planShot(const WorldConfig& config, const StreakSettings& streak,
                  const Illumination& illumination, double commandedDelay, double mcpMultiplier,
                  std::uint64_t shotIndex) {
    const SourceConfig& src = config.source;
    const WorldGeometry& g = config.geometry;
    const ShotDraws draws = drawShot(config.seed, shotIndex);
    ShotPlan plan;
    ShotTruth& t = plan.truth;
    t.shotIndex = shotIndex;
    t.illumination = illumination.kind;
    t.mode = streak.mode;
    t.shutterOpen = streak.shutterOpen;
    t.frameInterval = frameIntervalFor(streak.timeRange, g.frames);
    t.mcpMultiplier = mcpMultiplier;
    t.commandedDelay = commandedDelay;
    t.trueDelay = commandedDelay - config.interferometer.delayZeroOffset;
    t.chirp = core::chirp(src.tau, src.tau0);
    t.beat = t.chirp * t.trueDelay;
    t.omega = t.beat / (src.l1 - src.l2);
    t.petalPhase = src.randomPetalPhase ? 2.0 * std::numbers::pi * draws.phase : src.petalPhase;
    t.pulseCentre = src.triggerJitter * draws.jitter;
    t.sweepSpeedError = drawSweepSpeedError(config, shotIndex);
    t.ellipticity = src.perArmEllipticity() ? src.armEllipticity[0] : src.ellipticity;
    // An ellipse repeats after half a turn.
    t.ellipticityAxis =
        src.randomEllipticityAxis ? std::numbers::pi * draws.axis : src.ellipticityAxis;
    t.arm2Ellipticity = src.perArmEllipticity() ? src.armEllipticity[1] : src.ellipticity;
    t.arm2EllipticityAxis = !src.perArmEllipticity() ? t.ellipticityAxis
                            : src.randomEllipticityAxis ? std::numbers::pi * draws.arm2Axis
                                                        : src.ellipticityAxis;
    t.wavefrontCurvature = src.wavefrontCurvature;
    t.gradientDirection = 2.0 * std::numbers::pi * draws.gradient;
    t.arm1CentreColumn = (static_cast<double>(g.width) - 1) / 2 + src.beamCentreOffset.x;
    t.arm1CentreRow = (static_cast<double>(g.height) - 1) / 2 + src.beamCentreOffset.y;
    t.arm2CentreColumn = t.arm1CentreColumn + src.arm2Offset.x;
    t.arm2CentreRow = t.arm1CentreRow + src.arm2Offset.y;
    t.arm1RadiusPx = src.beamRadiusPx > 0
                         ? src.beamRadiusPx
                         : core::defaultBeamRadius(std::min(g.height, g.width), src.l1, src.l2);
    t.arm2RadiusPx = t.arm1RadiusPx * src.arm2RadiusRatio;
    t.arm2AmplitudeRatio = src.arm2AmplitudeRatio;

    plan.arm1 = {src.l1,           1.0,
                 t.arm1RadiusPx,   t.arm1CentreColumn,
                 t.arm1CentreRow,  {t.ellipticity, t.ellipticityAxis},
                 0.0};
    plan.arm2 = {src.l2,
                 t.arm2AmplitudeRatio,
                 t.arm2RadiusPx,
                 t.arm2CentreColumn,
                 t.arm2CentreRow,
                 {t.arm2Ellipticity, t.arm2EllipticityAxis},
                 t.wavefrontCurvature};
    plan.timing = {src.tau, t.pulseCentre, t.trueDelay, t.beat, t.petalPhase,
                   src.envelope == PulseEnvelope::kSech2 ? EnvelopeShape::kSech2
                                                         : EnvelopeShape::kGaussian};
    return plan;
}

SweepDistortion sweepDistortion(const WorldConfig& config, const ShotTruth& truth) {
    return {truth.sweepSpeedError, config.sweep.nonlinearity, config.sweep.focusRowOffsetPx};
}

// Where the sweep puts light arriving at `time` (s from the window's centre), rows below the
// Focus-mode image; nullopt outside the window (the tube records nothing then).
std::optional<double> sweepRowOffset(const WorldConfig& config, const ShotTruth& truth,
                                     double time) {
    const WorldGeometry& g = config.geometry;
    const double frames = static_cast<double>(g.frames);
    const double half = frames / 2 * truth.frameInterval;
    if (!(time >= -half && time < half)) return std::nullopt;
    const double s = g.shearPixelsPerFrame;
    const double nominal = s * (time / truth.frameInterval + (frames - 1) / 2);
    return nominal + sweepRowsBeyondNominal(sweepDistortion(config, truth), g.frames,
                                            truth.frameInterval, s, time);
}

// The Operate-mode sweep of a scene with time-dependent weights `weightsAt(t)`.
template <typename WeightsAt>
std::vector<SweepSample> operateSamples(const WorldConfig& config, const ShotTruth& truth,
                                        WeightsAt weightsAt) {
    const WorldGeometry& g = config.geometry;
    const std::vector<SubStep> steps =
        operateSubSteps(g.frames, truth.frameInterval, g.shearPixelsPerFrame,
                        config.sweep.substepsPerFrame, sweepDistortion(config, truth));
    std::vector<SweepSample> samples;
    samples.reserve(steps.size());
    for (const SubStep& step : steps) {
        SweepSample s;
        s.rowOffset = step.rowOffset;
        const auto w = weightsAt(step.time);
        for (std::size_t b = 0; b < w.size(); ++b) s.weights[b] = step.weight * w[b];
        samples.push_back(s);
    }
    return samples;
}

// Focus mode: the whole pulse at the sweep's start position, in the frame units of Operate
// (a frame interval of light has weight 1). Every instant lands at the same offset, so their
// weights add into one sample.
SweepSample focusSample(const PulseTiming& timing, double frameInterval, int substeps) {
    double step = std::min(frameInterval / substeps, timing.tau / kFocusStepsPerTau);
    if (timing.beat != 0) step = std::min(step, kFocusMaxBeatPerStep / std::abs(timing.beat));
    // sech²'s exponential tails fall more slowly than a Gaussian's: twice the span takes them
    // to the same 1e-5.
    const double halfSpan = (timing.envelope == EnvelopeShape::kSech2 ? 2.0 : 1.0) *
                            kFocusSpanInTaus * timing.tau;
    const auto count = static_cast<std::size_t>(std::ceil(2.0 * halfSpan / step));
    const double start = timing.pulseCentre - halfSpan;
    SweepSample sample;
    for (std::size_t q = 0; q < count; ++q) {
        const auto w = timing.weights(start + (static_cast<double>(q) + 0.5) * step);
        for (std::size_t b = 0; b < w.size(); ++b) sample.weights[b] += w[b] * step / frameInterval;
    }
    return sample;
}

}  // namespace

namespace {

// Each exposure writes the expected photocathode e⁻ and returns its photon scale.
double exposeLightSpring(const WorldConfig& config, const ShotPlan& plan,
                         const core::Image& imagedMask, bool focus, core::Image& photoelectrons) {
    const LightSpringBasis basis = lightSpringBasis(plan.arm1, plan.arm2, imagedMask);
    const std::array<const core::Image*, 4> images{&basis.arm1, &basis.arm2, &basis.beatCos,
                                                   &basis.beatSin};
    const double frameInterval = plan.truth.frameInterval;
    // The photon budget is set on the Operate-mode image of this very shot.
    const std::vector<SweepSample> samples =
        operateSamples(config, plan.truth, [&](double t) { return plan.timing.weights(t); });
    integrateSweep(images, samples, photoelectrons);
    blurSensor(photoelectrons, config.optics.sensorBlurSigmaPx);
    const float peak = peakOf(photoelectrons);
    const double photonScale = peak > 0 ? config.sensor.peakPhotoelectrons / peak : 0.0;
    if (focus) {
        const SweepSample still =
            focusSample(plan.timing, frameInterval, config.sweep.substepsPerFrame);
        integrateSweep(images, std::span(&still, 1), photoelectrons);
        blurSensor(photoelectrons, config.optics.sensorBlurSigmaPx);
    }
    scaleImage(photoelectrons, photonScale);
    return photonScale;
}

// The etalon's pulses inside the window, each an instant of unit weight (so that the scale is
// per pulse), at the shot's trigger jitter plus whole spacings.
std::vector<SweepSample> pulseTrainSamples(const WorldConfig& config, const ShotTruth& truth,
                                           double spacing) {
    const double half = static_cast<double>(config.geometry.frames) / 2 * truth.frameInterval;
    std::vector<SweepSample> samples;
    const auto first = static_cast<long>(std::ceil((-half - truth.pulseCentre) / spacing));
    for (long k = first;; ++k) {
        const double time = truth.pulseCentre + static_cast<double>(k) * spacing;
        if (time >= half) break;
        if (auto row = sweepRowOffset(config, truth, time)) samples.push_back({*row, {1.0}});
    }
    return samples;
}

// The uniform, flat and point lamps (and the etalon's pulses): constant in time, so their count spreads evenly over the sweep
// window (Operate) or all lands at the start position (Focus).
double exposeLamp(const WorldConfig& config, const Illumination& illumination,
                  const core::Image& imagedMask, bool focus, const ShotTruth& truth,
                  core::Image& photoelectrons) {
    const WorldGeometry& g = config.geometry;
    const bool train = illumination.kind == IlluminationKind::kPulseTrain;
    const bool point = illumination.kind == IlluminationKind::kPoint || train;
    core::Image scene = imagedMask;
    if (point) {
        const double column = illumination.pointColumn < 0 ? static_cast<double>(g.width / 2)
                                                           : illumination.pointColumn;
        const double row =
            illumination.pointRow < 0 ? static_cast<double>(g.height / 2) : illumination.pointRow;
        scene = pointScene(g.height, g.width, column, row);
        multiply(scene, imagedMask);
    }
    const core::Image* image = &scene;
    const double share = 1.0 / static_cast<double>(g.frames);
    const std::vector<SweepSample> samples =
        focus   ? std::vector<SweepSample>{SweepSample{0.0, {1.0}}}
        : train ? pulseTrainSamples(config, truth, illumination.pulseSpacing)
                : operateSamples(config, truth,
                                 [&](double) { return std::array<double, 1>{share}; });
    integrateSweep(std::span(&image, 1), samples, photoelectrons);
    blurSensor(photoelectrons, config.optics.sensorBlurSigmaPx);
    const double photonScale = point && illumination.spotPhotoelectrons > 0
                                   ? illumination.spotPhotoelectrons
                               : point ? config.sensor.pointPhotoelectrons
                               : illumination.kind == IlluminationKind::kFlat
                                   ? illumination.flatPhotoelectrons
                                   : config.sensor.uniformPhotoelectrons;
    scaleImage(photoelectrons, photonScale);
    return photonScale;
}

}  // namespace

Expected<Shot> World::render(std::uint64_t shotIndex) const {
    const ShotPlan plan =
        planShot(config_, streak_, illumination_, commandedDelay_, mcpMultiplier(), shotIndex);
    const bool focus = streak_.mode == StreakMode::kFocus;
    core::Image photoelectrons(sensorHeight(), sensorWidth());
    double photonScale = 0;
    if (streak_.shutterOpen) {
        switch (illumination_.kind) {
            case IlluminationKind::kLightSpring:
                photonScale = exposeLightSpring(config_, plan, imagedMask_, focus, photoelectrons);
                break;
            case IlluminationKind::kUniform:
            case IlluminationKind::kPoint:
            case IlluminationKind::kFlat:
            case IlluminationKind::kPulseTrain:
                photonScale = exposeLamp(config_, illumination_, imagedMask_, focus, plan.truth,
                                         photoelectrons);
                break;
            case IlluminationKind::kDark:
                break;
        }
    }

    Shot shot;
    shot.truth = plan.truth;
    shot.truth.photonScale = photonScale;
    shot.truth.peakPhotoelectrons = peakOf(photoelectrons);
    if (streak_.shutterOpen && illumination_.kind == IlluminationKind::kLightSpring) {
        addStrayLightRamp(photoelectrons,
                          config_.optics.backgroundGradient * config_.sensor.peakPhotoelectrons,
                          plan.truth.gradientDirection);
    }
    if (gainMap_.size() > 0) multiply(photoelectrons, gainMap_);
    shot.frame = digitise(photoelectrons, shot.truth.mcpMultiplier, config_.sensor, fixedPattern_,
                          config_.seed, shotIndex);
    scaleImage(photoelectrons, shot.truth.mcpMultiplier);
    shot.expectedElectrons = std::move(photoelectrons);
    return shot;
}

Expected<core::RawFrame> World::acquire() {
    auto shot = render(nextShotIndex_);
    if (!shot) return std::move(shot).error();
    ++nextShotIndex_;
    lastShot_ = std::move(shot).value();
    return lastShot_->frame;
}

Expected<core::Cube> World::sceneFrames(std::uint64_t shotIndex) const {
    const WorldGeometry& g = config_.geometry;
    auto cube = core::Cube::create({g.frames, g.height, g.width});
    if (!cube) return cube;
    const ShotPlan plan = planShot(config_, streak_, Illumination::lightSpring(), commandedDelay_,
                                   mcpMultiplier(), shotIndex);
    core::Image open(g.height, g.width);
    open.fill(1.0f);
    const LightSpringBasis basis = lightSpringBasis(plan.arm1, plan.arm2, open);
    const std::array<const core::Image*, 4> images{&basis.arm1, &basis.arm2, &basis.beatCos,
                                                   &basis.beatSin};
    const int substeps = std::max(config_.sweep.substepsPerFrame, 1);
    const double interval = plan.truth.frameInterval;
    const std::size_t n = g.height * g.width;
    for (std::size_t k = 0; k < g.frames; ++k) {
        std::array<double, 4> w{};
        for (int u = 0; u < substeps; ++u) {
            const double t = core::frameTime(k, g.frames, interval) +
                             ((u + 0.5) / substeps - 0.5) * interval;
            const auto wu = plan.timing.weights(t);
            for (std::size_t b = 0; b < w.size(); ++b) w[b] += wu[b] / substeps;
        }
        float* frame = cube->frame(k);
        for (std::size_t p = 0; p < n; ++p) {
            double v = 0;
            for (std::size_t b = 0; b < images.size(); ++b) v += w[b] * images[b]->data()[p];
            frame[p] = static_cast<float>(v);
        }
    }
    return cube;
}

}  // namespace cup::sim
