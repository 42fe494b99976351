// The end-to-end check: a light-spring shot of the default world rendered through the
// real protocols — calibrations with SimLab's lamps and the streak unit in Focus mode over
// RemoteEx, the random mask uploaded over hid-tcp, the stage moved to δt over Modbus, every
// frame read over GigE Vision with the Aravis driver — measured with core as the daemon does
// (cup-bench lightspring runs the same chain on a bare World), within 1 % of theory.

#include <cstdio>

#include <cup/core/calibration.h>
#include <cup/core/cup_operator.h>
#include <cup/core/lightspring.h>
#include <cup/core/mask.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/solver.h>
#include <cup/core/units.h>

#include "lab_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr double kDelayFs = 30;
constexpr std::uint64_t kMaskSeed = 1;
constexpr int kCalibrationFrames = 8;

using drivers::Shutter;
using drivers::StreakMode;
using drivers::StreakUnitSettings;

class SimulatedShot : public SimLabTest {
protected:
    // Averages frames as calibrate.* does, keeping each trigger-to-frame latency.
    core::AveragedFrame average(int count) {
        std::vector<core::RawFrame> frames;
        for (int k = 0; k < count; ++k) {
            drivers::CameraFrame f = frame();
            latenciesMs_.push_back(static_cast<double>(f.latency().count()));
            frames.push_back(std::move(f.image));
        }
        auto averaged = core::averageFrames(frames);
        EXPECT_TRUE(averaged) << averaged.error().describe();
        return averaged ? std::move(*averaged) : core::AveragedFrame{};
    }

    core::Image darkSubtracted(const core::Image& image) {
        auto out = core::subtractDark(image, dark_);
        EXPECT_TRUE(out) << out.error().describe();
        return out ? std::move(*out) : core::Image{};
    }

    void configureStreak(const StreakUnitSettings& settings) {
        auto applied = devices_.streak->configure(settings);
        ASSERT_TRUE(applied) << applied.error().describe();
    }

    core::Image dark_;
    std::vector<double> latenciesMs_;
};

// "Slow": about 100 s in the Debug + sanitizer build, which leaves it out (scripts/test).
TEST_F(SimulatedShot, SlowOmegaMeasuredThroughAravisIsWithinOnePercentOfTheory) {
    sim::WorldConfig world;  // the default world, PHYSICS.md: every imperfection on
    // Focus mode holds the MCP gain at 0 (×0.01): lamps 100× the reference-gain defaults give
    // the calibration images the signal cup-bench lightspring's have.
    world.sensor.uniformPhotoelectrons = 2e6;
    world.sensor.pointPhotoelectrons = 1e7;
    startLab(world);
    connectAll();
    if (HasFatalFailure()) return;
    const sim::WorldConfig effective = effectiveConfig(world);
    const std::size_t h = world.geometry.height, w = world.geometry.width;
    const double timeRange =
        world.geometry.frameInterval * static_cast<double>(world.geometry.frames);
    const StreakUnitSettings operate{timeRange, world.sweep.mcpGainReference, StreakMode::kOperate,
                                     Shutter::kOpen};
    StreakUnitSettings focus = operate;
    focus.mode = StreakMode::kFocus;

    // Dark: shutter closed.
    StreakUnitSettings closed = operate;
    closed.shutter = Shutter::kClosed;
    configureStreak(closed);
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::dark()));
    dark_ = average(kCalibrationFrames).mean;

    // PSF: Focus mode, every mirror on, the point lamp.
    configureStreak(focus);
    core::Image allOn(h, w);
    allOn.fill(1.0f);
    ASSERT_TRUE(devices_.dmd->uploadMask(allOn));
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::point()));
    auto psf = core::estimatePsf(darkSubtracted(average(kCalibrationFrames).mean));
    ASSERT_TRUE(psf) << psf.error().describe();

    // Flat field (all on) and the mask's image under the uniform lamp.
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::uniform()));
    const core::Image flat = darkSubtracted(average(kCalibrationFrames).mean);
    auto shown = devices_.dmd->loadMask(kMaskSeed);
    ASSERT_TRUE(shown) << shown.error().describe();
    auto nominal = core::randomBinaryMask(h, w, kMaskSeed);
    ASSERT_TRUE(nominal);
    ASSERT_TRUE(
        std::equal(nominal->data(), nominal->data() + nominal->size(), lab_->nominalMask().data()))
        << "the world shows the mask the DMD driver uploaded";
    const core::Image focusImage = darkSubtracted(average(kCalibrationFrames).mean);
    auto calibrated = core::calibrateMask(focusImage, &flat, *psf, *nominal);
    ASSERT_TRUE(calibrated) << calibrated.error().describe();

    // The shot: sweep, light spring, stage at δt.
    configureStreak(operate);
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::lightSpring()));
    const auto moveStart = Clock::now();
    auto moved = devices_.stage->moveToDelay(kDelayFs);
    ASSERT_TRUE(moved) << moved.error().describe();
    const auto moveMs =
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - moveStart).count();
    drivers::CameraFrame shot = frame();
    latenciesMs_.push_back(static_cast<double>(shot.latency().count()));
    const auto truth = lab_->lastShotTruth();
    ASSERT_TRUE(truth);
    EXPECT_EQ(truth->illumination, sim::IlluminationKind::kLightSpring);
    EXPECT_EQ(truth->mode, sim::StreakMode::kOperate);
    EXPECT_NEAR(units::secondsToFs(truth->commandedDelay), kDelayFs, 0.01);
    auto measurement = core::subtractDark(shot.image, dark_);
    ASSERT_TRUE(measurement) << measurement.error().describe();

    // Reconstruction (GAP-TV with the calibrated mask) and both analysis routes.
    auto op = core::CupOperator::create(calibrated->mask,
                                        {world.geometry.frames, 1, core::ShearAxis::kRows});
    ASSERT_TRUE(op) << op.error().describe();
    core::SolverParams params;
    ASSERT_TRUE(params.set("iterations", 60));
    ASSERT_TRUE(params.set("tv_weight", 0.05));
    params.init = core::InitialEstimate::kNormalizedAdjoint;
    auto solver = core::makeSolver("gap-tv", params);
    ASSERT_TRUE(solver) << solver.error().describe();
    core::Cube cube;
    auto report = (*solver)->solve(*op, *measurement, cube);
    ASSERT_TRUE(report) << report.error().describe();

    const core::LightSpringSource source{world.source.l1, world.source.l2, world.source.tau,
                                         world.source.tau0};
    const double frameInterval = timeRange / static_cast<double>(world.geometry.frames);
    core::ShotAnalysisInput input;
    input.measurement = &*measurement;
    input.mask = &calibrated->mask;
    input.reconstruction = &cube;
    input.source = source;
    input.commandedDelay = units::fsToSeconds(kDelayFs);
    input.frames = world.geometry.frames;
    input.frameInterval = frameInterval;
    input.noise = {effective.sensor.gainAduPerE, effective.sensor.excessNoiseFactor,
                   effective.sensor.readNoiseE};
    input.psfSigmaPx = psf->sigmaPx;
    input.saturationAdu =
        65535.0 - *std::max_element(dark_.data(), dark_.data() + dark_.size()) - 1;
    auto analysed = core::analyzeShot(input);
    ASSERT_TRUE(analysed) << analysed.error().describe();

    auto theory = core::rotationTheory(source, units::fsToSeconds(kDelayFs), frameInterval);
    ASSERT_TRUE(theory);
    const double theoryOmega = units::radPerSecondToDegPerPs(theory->omega);
    std::printf(
        "[ shot ] Ω %.4f ± %.4f °/ps (%s), theory %.4f, world %.4f: %+.2f %%; "
        "reconstruction route %.4f; χ²ᵣ %.3f; PSF σ %.2f px, mask correlation %.3f\n",
        analysed->omegaDegPerPs, analysed->omegaStderrDegPerPs, analysed->method.c_str(),
        theoryOmega, units::radPerSecondToDegPerPs(truth->omega), 100 * analysed->relativeError,
        analysed->reconOmegaDegPerPs.value_or(NAN), analysed->reducedChi2Roi, psf->sigmaPx,
        calibrated->correlationWithNominal);
    std::printf(
        "[ latency ] trigger to frame through SimLab, default world 287×256 Mono16: the "
        "light-spring shot %lld ms; all %zu triggers (calibrations too) median %.0f ms, "
        "max %.0f ms\n",
        static_cast<long long>(shot.latency().count()), latenciesMs_.size(), median(latenciesMs_),
        *std::max_element(latenciesMs_.begin(), latenciesMs_.end()));
    std::printf(
        "[ devices ] mask upload 256×256 over hid-tcp %.3f s (%zu bytes); stage move to "
        "δt = %.0f fs and settle %lld ms\n",
        shown->upload.seconds, shown->upload.imageBytes, kDelayFs, static_cast<long long>(moveMs));
    RecordProperty("omega_relative_error", std::to_string(analysed->relativeError));
    RecordProperty("median_latency_ms", std::to_string(median(latenciesMs_)));
    for (const auto& warning : analysed->warnings)
        std::printf("[ shot ] warning: %s\n", warning.c_str());

    EXPECT_EQ(analysed->method, "model-fit");
    EXPECT_EQ(analysed->petals, 2);
    EXPECT_EQ(analysed->direction, "ccw");
    EXPECT_NEAR(analysed->theoryOmegaDegPerPs, theoryOmega, 1e-9);
    EXPECT_LT(std::abs(analysed->omegaDegPerPs - theoryOmega), 0.01 * std::abs(theoryOmega));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
