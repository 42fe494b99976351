// calibrate.sweep as a lab makes it (PHYSICS.md, "Beyond the default world"): a pinhole spot
// seen in Focus mode, then swept in Operate mode lit constantly (the window's extent) and by an
// etalon's pulse train of known spacing (known times along the sweep); core turns the three
// into the time axis the fits use.

#include <cmath>
#include <string>

#include <cup/core/calibration.h>
#include <cup/core/time_axis_calibration.h>
#include <cup/core/units.h>
#include <cup/sim/lab.h>

#include "acquisition.h"

namespace cup::daemon {

Status Acquisition::illuminateSpot(double photoelectrons) {
    sim::SimLab* simLab = lab_.sim();
    if (simLab == nullptr) {
        say("calibration needs a pinhole in the beam, constant (not pulsed) light, at a few "
            "thousand ADU at the brightest pixel: in the lab, provide it now");
        return ok();
    }
    return simLab->setIllumination(sim::Illumination::point(-1, -1, photoelectrons));
}

Status Acquisition::illuminatePulseTrain(double spacing, double photoelectronsPerPulse) {
    sim::SimLab* simLab = lab_.sim();
    if (simLab == nullptr) {
        std::string text = "calibration needs the etalon's pulse train (";
        text += std::to_string(units::secondsToPs(spacing));
        text += " ps spacing) through the same pinhole: in the lab, put the etalon in the beam now";
        say(text);
        return ok();
    }
    return simLab->setIllumination(
        sim::Illumination::pulseTrain(spacing, photoelectronsPerPulse));
}

Expected<Json> Acquisition::calibrateSweep(std::size_t frames, double etalonSpacing,
                                           const std::stop_token& stop) {
    const CupGeometry& g = lab_.geometry();
    const auto dark = calibrations_.darkFor(g.sensorRows(), g.width);
    if (!dark) {
        return Error{ErrorCode::kInvalidState,
                     "calibrate.sweep needs a dark frame of this sensor first: run calibrate.dark",
                     {}};
    }
    const double timeRange = operateSettings().timeRange;
    core::TimeAxisCalibrationInput in;
    in.pulseSpacing = etalonSpacing;
    in.frames = g.frames;
    in.frameInterval = timeRange / static_cast<double>(g.frames);
    in.shearPixelsPerFrame = g.shearPixelsPerFrame;

    auto collect = [&](std::vector<core::Image>& into) -> Status {
        auto taken = take(frames, stop);
        if (!taken) return fail(std::move(taken).error());
        for (const core::RawFrame& f : *taken) {
            auto image = core::subtractDark(f, *dark);
            if (!image) return fail(std::move(image).error());
            into.push_back(std::move(*image));
        }
        return ok();
    };
    auto measure = [&]() -> Status {
        CUP_TRY(showAllOn());
        CUP_TRY(streakFocus());
        CUP_TRY(illuminate("point"));
        CUP_TRY(collect(in.focus));
        CUP_TRY(streakForShot());
        CUP_TRY(illuminateSpot(kSweepSpotPhotoelectrons));
        CUP_TRY(collect(in.window));
        CUP_TRY(illuminatePulseTrain(etalonSpacing, kEtalonPulsePhotoelectrons));
        return collect(in.pulseTrains);
    };
    Status outcome = measure();
    Status restored = restoreForShot();
    CUP_TRY(outcome);
    CUP_TRY(restored);
    auto measured = core::calibrateTimeAxis(in);
    if (!measured) return fail(std::move(measured).error());
    SweepCalibration record;
    record.measured = std::move(*measured);
    record.time = isoTimeNow();
    record.timeRange = timeRange;
    record.etalonSpacing = etalonSpacing;
    record.framesPerKind = frames;
    calibrations_.setSweep(std::move(record));
    return calibrations_.describeSweep(timeRange);
}

}  // namespace cup::daemon
