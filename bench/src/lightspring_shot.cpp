#include "lightspring_shot.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <sys/resource.h>

#include <cup/core/calibration.h>
#include <cup/core/lightspring.h>
#include <cup/core/mask.h>
#include <cup/core/metrics.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/shot_processing.h>
#include <cup/core/solver.h>
#include <cup/core/units.h>
#include <cup/sim/world.h>

namespace cup::bench {

namespace {

using core::Image;
using core::RawFrame;

Status validateOptions(const LightSpringOptions& o) {
    if (o.size < 32 || o.size > 1024) {
        return Error::invalidParams("size", "32 to 1024 pixels", static_cast<std::int64_t>(o.size));
    }
    if (o.frames < 4 || o.frames > 256) {
        return Error::invalidParams("frames", "4 to 256 frames", static_cast<std::int64_t>(o.frames));
    }
    if (!std::isfinite(o.peakPhotoelectrons) || o.peakPhotoelectrons < 10 ||
        o.peakPhotoelectrons > 1e6) {
        return Error::invalidParams("peak_photoelectrons", "10 to 1e6", o.peakPhotoelectrons);
    }
    if (!std::isfinite(o.ellipticity) || o.ellipticity < 0 || o.ellipticity > 0.3) {
        return Error::invalidParams("ellipticity", "0 to 0.3", o.ellipticity);
    }
    if (o.iterations < 1 || o.iterations > 10000) {
        return Error::invalidParams("iterations", "1 to 10000",
                                    static_cast<std::int64_t>(o.iterations));
    }
    if (o.calibrationFrames < 1 || o.calibrationFrames > 256) {
        return Error::invalidParams("calibration_frames", "1 to 256",
                                    static_cast<std::int64_t>(o.calibrationFrames));
    }
    if (o.fitThreads < 1 || o.fitThreads > 256) {
        return Error::invalidParams("fit_threads", "1 to 256",
                                    static_cast<std::int64_t>(o.fitThreads));
    }
    return ok();
}

// Averages `count` frames of what the world shows now, as calibrate.* does.
Expected<core::AveragedFrame> average(sim::World& world, int count) {
    std::vector<RawFrame> frames;
    for (int k = 0; k < count; ++k) {
        auto frame = world.acquire();
        if (!frame) return fail(std::move(frame).error());
        frames.push_back(std::move(*frame));
    }
    return core::averageFrames(frames);
}

struct Calibrations {
    Image dark;
    Image mask;  // what the operator and the fit use
    double psfSigmaPx = 0;
    double shiftRows = 0, shiftColumns = 0, correlation = 1;
};

// The lab's calibration sequence on the simulated world: dark (shutter closed), sensor PSF
// (Focus mode, DMD all on, point source), flat field and mask image (Focus mode, uniform lamp),
// the mask image deconvolved by the PSF.
Expected<Calibrations> calibrate(sim::World& world, const Image& nominal, bool useCalibrated,
                                 int frames) {
    const sim::WorldConfig& config = world.config();
    Calibrations c;
    sim::StreakSettings streak = sim::defaultStreakSettings(config);
    streak.shutterOpen = false;
    CUP_TRY(world.setStreak(streak));
    CUP_TRY(world.setIllumination(sim::Illumination::dark()));
    auto dark = average(world, frames);
    if (!dark) return fail(std::move(dark).error());
    c.dark = dark->mean;

    c.mask = nominal;
    // The ideal world has no blur by definition, and the fit must know it (see analyzeShot).
    if (config.ideal) return c;
    streak.shutterOpen = true;
    streak.mode = sim::StreakMode::kFocus;
    CUP_TRY(world.setStreak(streak));
    Image allOn(nominal.height(), nominal.width());
    allOn.fill(1.0f);
    CUP_TRY(world.setMask(allOn));
    CUP_TRY(world.setIllumination(sim::Illumination::point()));
    auto point = average(world, frames);
    if (!point) return fail(std::move(point).error());
    auto pointImage = core::subtractDark(point->mean, c.dark);
    if (!pointImage) return fail(std::move(pointImage).error());
    auto psf = core::estimatePsf(*pointImage);
    if (!psf) return fail(std::move(psf).error());
    c.psfSigmaPx = psf->sigmaPx;
    if (!useCalibrated) return c;

    CUP_TRY(world.setIllumination(sim::Illumination::uniform()));
    auto flat = average(world, frames);
    if (!flat) return fail(std::move(flat).error());
    auto flatImage = core::subtractDark(flat->mean, c.dark);
    if (!flatImage) return fail(std::move(flatImage).error());
    CUP_TRY(world.setMask(nominal));
    auto focus = average(world, frames);
    if (!focus) return fail(std::move(focus).error());
    auto focusImage = core::subtractDark(focus->mean, c.dark);
    if (!focusImage) return fail(std::move(focusImage).error());
    auto measured = core::calibrateMask(*focusImage, &*flatImage, *psf, nominal);
    if (!measured) return fail(std::move(measured).error());
    c.mask = measured->mask;
    c.shiftRows = measured->shiftRowsPx;
    c.shiftColumns = measured->shiftColumnsPx;
    c.correlation = measured->correlationWithNominal;
    return c;
}

// CPU time of every thread of the process: on a machine shared with other work the wall time
// of a 2-thread fit is inflated by waiting for the cores, its CPU time much less.
double processCpuSeconds() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    const auto seconds = [](const timeval& t) {
        return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
    };
    return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

}  // namespace

Expected<LightSpringOutcome> runLightSpringShot(const LightSpringOptions& o) {
    CUP_TRY(validateOptions(o));
    const core::LightSpringSource source{o.l1, o.l2, units::psToSeconds(o.tauPs),
                                         units::fsToSeconds(o.tau0Fs)};
    sim::WorldConfig config;
    config.ideal = o.ideal;
    config.seed = o.seed;
    config.geometry.height = config.geometry.width = static_cast<std::size_t>(o.size);
    config.geometry.frames = static_cast<std::size_t>(o.frames);
    config.source.l1 = o.l1;
    config.source.l2 = o.l2;
    config.source.tau = source.tau;
    config.source.tau0 = source.tau0;
    config.source.ellipticity = o.ellipticity;
    config.sensor.peakPhotoelectrons = o.peakPhotoelectrons;
    if (o.adjustWorld) o.adjustWorld(config);
    auto created = sim::World::create(config);
    if (!created) return fail(std::move(created).error());
    sim::World& world = *created;
    const double frameInterval = world.frameInterval();
    auto theory = core::rotationTheory(source, units::fsToSeconds(o.delayFs), frameInterval);
    if (!theory) return fail(std::move(theory).error());

    LightSpringOutcome out;
    out.theoryOmegaDegPerPs = units::radPerSecondToDegPerPs(theory->omega);

    auto nominal = core::randomBinaryMask(config.geometry.height, config.geometry.width,
                                          o.maskSeed);
    if (!nominal) return fail(std::move(nominal).error());
    auto calibration = calibrate(world, *nominal, o.calibratedMask, o.calibrationFrames);
    if (!calibration) return fail(std::move(calibration).error());
    out.psfSigmaPx = calibration->psfSigmaPx;
    out.maskShiftRowsPx = calibration->shiftRows;
    out.maskShiftColumnsPx = calibration->shiftColumns;
    out.maskCorrelation = calibration->correlation;

    // The shot.
    CUP_TRY(world.setMask(*nominal));
    CUP_TRY(world.setStreak(sim::defaultStreakSettings(world.config())));
    CUP_TRY(world.setIllumination(sim::Illumination::lightSpring()));
    CUP_TRY(world.setCommandedDelay(units::fsToSeconds(o.delayFs)));
    auto raw = world.acquire();
    if (!raw) return fail(std::move(raw).error());
    const sim::ShotTruth truth = world.lastShot()->truth;
    out.trueOmegaDegPerPs = units::radPerSecondToDegPerPs(truth.omega);
    out.truth = truth;
    auto measurement = core::subtractDark(*raw, calibration->dark);
    if (!measurement) return fail(std::move(measurement).error());

    // The shot's processing, as the daemon runs it (core/shot_processing.h). The camera's noise
    // model is the world's own here: this bench measures the fit, not the photon transfer.
    const sim::WorldConfig& effective = world.config();
    core::ShotProcessingInput in;
    in.measurement = &*measurement;
    in.calibrations.mask = &calibration->mask;
    in.calibrations.noise = {effective.sensor.gainAduPerE, effective.sensor.excessNoiseFactor,
                             effective.sensor.readNoiseE};
    in.calibrations.psfSigmaPx = calibration->psfSigmaPx;
    in.calibrations.darkPeakAdu = *std::max_element(calibration->dark.data(),
                                                    calibration->dark.data() + calibration->dark.size());
    in.source = source;
    in.envelope =
        o.sech2Envelope ? core::PulseEnvelopeShape::kSech2 : core::PulseEnvelopeShape::kGaussian;
    in.commandedDelay = units::fsToSeconds(o.delayFs);
    in.frames = config.geometry.frames;
    in.shearPixelsPerFrame = 1.0;
    in.frameInterval = frameInterval;
    in.fitThreads = o.fitThreads;
    in.reconstruction.algorithm = o.algorithm;
    core::SolverParams& params = in.reconstruction.params;
    CUP_TRY(params.set("iterations", o.iterations));
    CUP_TRY(params.set("tv_weight", o.tvWeight));
    params.cycleViews = o.cycleViews;
    CUP_TRY(params.set("joint_tv", o.jointTv));
    in.reconstruction.sigmaScale = o.sigmaScale;
    double cpuBefore = 0;
    in.analysisBegins = [&cpuBefore] { cpuBefore = processCpuSeconds(); };
    auto processed = core::processShot(in, {});
    if (!processed) return fail(std::move(processed).error());
    out.analysisCpuSeconds = processCpuSeconds() - cpuBefore;
    if (!processed->reconstruction || !processed->analysis) {
        return Error::internal("the shot's processing ended without a reconstruction and analysis");
    }
    const core::Cube& cube = processed->reconstruction->cube;
    out.reconstructionSeconds = processed->reconstruction->report.seconds;
    out.relativeNoise = processed->reconstruction->relativeNoise.value_or(std::nan(""));
    out.sigmaScale = processed->reconstruction->sigmaScale.value_or(std::nan(""));
    out.warnings.insert(out.warnings.end(), processed->warnings.begin(), processed->warnings.end());

    auto truthCube = world.sceneFrames(truth.shotIndex);
    if (truthCube) {
        // The reconstruction is in measurement units: compare shapes, not photon scales, by
        // scaling the truth to the reconstruction's least-squares level.
        double xy = 0, yy = 0;
        for (std::size_t k = 0; k < cube.size(); ++k) {
            xy += double(cube.data()[k]) * truthCube->data()[k];
            yy += double(truthCube->data()[k]) * truthCube->data()[k];
        }
        const float scale = yy > 0 ? static_cast<float>(xy / yy) : 1.0f;
        for (std::size_t k = 0; k < truthCube->size(); ++k) truthCube->data()[k] *= scale;
        const float peak = *std::max_element(truthCube->data(),
                                             truthCube->data() + truthCube->size());
        auto psnr = core::meanFramePsnr(*truthCube, cube, peak);
        out.psnrDb = psnr ? *psnr : std::nan("");
    } else {
        out.psnrDb = std::nan("");
    }

    const core::ShotAnalysis& a = *processed->analysis;
    out.warnings.insert(out.warnings.end(), a.warnings.begin(), a.warnings.end());
    out.method = a.method;
    out.omegaDegPerPs = a.omegaDegPerPs;
    out.omegaStderrDegPerPs = a.omegaStderrDegPerPs;
    out.relativeError = a.relativeError;
    out.fitOmegaDegPerPs = a.fitOmegaDegPerPs.value_or(std::nan(""));
    out.fitStderrDegPerPs = a.fitStderrDegPerPs.value_or(std::nan(""));
    out.fitTrusted = a.fitTrusted;
    out.reconOmegaDegPerPs = a.reconOmegaDegPerPs.value_or(std::nan(""));
    out.reconRelativeError = a.reconRelativeError.value_or(std::nan(""));
    out.petals = a.petals;
    out.reconPetals = a.reconPetals;
    out.direction = a.direction;
    out.reducedChi2Roi = a.reducedChi2Roi;
    out.reducedChi2All = a.reducedChi2All;
    out.fitSeconds = a.fitSeconds;
    out.fitParameters = a.parameters;
    return out;
}

}  // namespace cup::bench
