#include "acquisition.h"

#include <cmath>

#include <spdlog/spdlog.h>

#include <cup/core/mask.h>
#include <cup/core/photon_transfer.h>
#include <cup/core/units.h>
#include <cup/drivers/dmd_pattern.h>
#include <cup/sim/lab.h>

namespace cup::daemon {

namespace {

Error aborted(const std::string& what) {
    return Error{ErrorCode::kAborted, what + " was cancelled by a client (jobs.cancel)", {}};
}

Expected<std::string> patternSha(const core::Image& mask) {
    auto bits = drivers::toBitPattern(mask);
    if (!bits) return fail(std::move(bits).error());
    return drivers::sha256Hex(*bits);
}

}  // namespace

Acquisition::Acquisition(Lab& lab, CalibrationStore& calibrations, EventBus& bus)
    : lab_(lab), calibrations_(calibrations), bus_(bus) {
    const CupGeometry& g = lab.geometry();
    operate_.timeRange = units::psToSeconds(g.timeRangePs);
    operate_.mcpGain = g.mcpGain;
    operate_.mode = drivers::StreakMode::kOperate;
    operate_.shutter = drivers::Shutter::kOpen;
}

void Acquisition::say(const std::string& text) {
    spdlog::info("{}", text);
    bus_.publish("log", {{"level", "info"}, {"message", text}});
}

Status Acquisition::ensureReady(const std::string& name) {
    auto d = lab_.device(name, true);
    if (!d) return fail(std::move(d).error());
    if ((*d)->state() == drivers::DeviceState::kFault) {
        spdlog::warn("{} is in fault ({}): reconnecting", name, (*d)->lastError());
        auto report = (*d)->reconnect();
        if (!report) return fail(std::move(report).error());
        std::string list;
        for (const auto& s : report->reapplied) list += (list.empty() ? "" : ", ") + s;
        say(name + " reconnected after a fault; re-applied: " + (list.empty() ? "nothing" : list));
        if (name == "camera") CUP_TRY(configureCameraForCup());
    }
    return ok();
}

Status Acquisition::configureCameraForCup() {
    auto* camera = lab_.camera();
    if (camera == nullptr) return ok();
    const CupGeometry& g = lab_.geometry();
    drivers::CameraSettings s = camera->desired();
    const int rows = static_cast<int>(g.sensorRows());
    const int columns = static_cast<int>(g.width);
    if (s.height == rows && s.width == columns && s.offsetX == 0 && s.offsetY == 0 &&
        s.pixelFormat == drivers::PixelFormat::kMono16 &&
        s.trigger == drivers::TriggerSource::kSoftware && s.binningHorizontal == 1 &&
        s.binningVertical == 1 && camera->state() == drivers::DeviceState::kReady) {
        return ok();
    }
    s.offsetX = s.offsetY = 0;
    s.width = columns;
    s.height = rows;
    s.binningHorizontal = s.binningVertical = 1;
    s.pixelFormat = drivers::PixelFormat::kMono16;
    s.trigger = drivers::TriggerSource::kSoftware;
    auto applied = camera->configure(s);
    if (!applied) return fail(std::move(applied).error());
    return ok();
}

Expected<MaskChoice> Acquisition::maskChoice() {
    std::lock_guard lock(mutex_);
    if (!mask_) {
        const CupGeometry& g = lab_.geometry();
        auto nominal = core::randomBinaryMask(g.height, g.width, lab_.defaultMaskSeed(),
                                              lab_.defaultMaskFill());
        if (!nominal) return fail(std::move(nominal).error());
        MaskChoice c;
        CUP_ASSIGN(c.sha256, patternSha(*nominal));
        c.nominal = std::move(*nominal);
        c.seed = lab_.defaultMaskSeed();
        c.fill = lab_.defaultMaskFill();
        mask_ = std::move(c);
    }
    return *mask_;
}

Status Acquisition::chooseMask(MaskChoice choice) {
    CUP_TRY(ensureReady("dmd"));
    auto* dmd = lab_.dmd();
    auto shown = choice.seed && choice.file.empty()
                     ? dmd->loadMask(*choice.seed, choice.fill.value_or(0.5))
                     : dmd->uploadMask(choice.nominal);
    if (!shown) return fail(std::move(shown).error());
    if (shown->sha256 != choice.sha256) {
        return Error::internal("the DMD reports mask sha256 " + shown->sha256 +
                               " but the daemon made " + choice.sha256 +
                               ": the mask generators disagree");
    }
    std::lock_guard lock(mutex_);
    mask_ = std::move(choice);
    return ok();
}

Status Acquisition::ensureMaskShown() {
    auto choice = maskChoice();
    if (!choice) return fail(std::move(choice).error());
    CUP_TRY(ensureReady("dmd"));
    const auto info = lab_.dmd()->mask();
    if (info && info->sha256 == choice->sha256 && info->displaying) return ok();
    return chooseMask(std::move(*choice));
}

Status Acquisition::showAllOn() {
    CUP_TRY(ensureReady("dmd"));
    const CupGeometry& g = lab_.geometry();
    core::Image allOn(g.height, g.width);
    allOn.fill(1.0f);
    auto shown = lab_.dmd()->uploadMask(allOn);
    if (!shown) return fail(std::move(shown).error());
    return ok();
}

drivers::StreakUnitSettings Acquisition::operateSettings() const {
    std::lock_guard lock(mutex_);
    return operate_;
}

void Acquisition::setOperateSettings(const drivers::StreakUnitSettings& s) {
    std::lock_guard lock(mutex_);
    operate_ = s;
}

Status Acquisition::streakForShot() {
    CUP_TRY(ensureReady("streak"));
    const auto wanted = operateSettings();
    if (lab_.streak()->desired() == wanted) return ok();
    auto applied = lab_.streak()->configure(wanted);
    if (!applied) return fail(std::move(applied).error());
    return ok();
}

Status Acquisition::streakFocus() {
    CUP_TRY(ensureReady("streak"));
    drivers::StreakUnitSettings s = operateSettings();
    s.mode = drivers::StreakMode::kFocus;
    s.shutter = drivers::Shutter::kOpen;
    auto applied = lab_.streak()->configure(s);
    if (!applied) return fail(std::move(applied).error());
    return ok();
}

Status Acquisition::streakShutterClosed() {
    CUP_TRY(ensureReady("streak"));
    drivers::StreakUnitSettings s = operateSettings();
    s.shutter = drivers::Shutter::kClosed;
    auto applied = lab_.streak()->configure(s);
    if (!applied) return fail(std::move(applied).error());
    return ok();
}

Status Acquisition::illuminate(const std::string& kind) {
    sim::SimLab* simLab = lab_.sim();
    if (simLab == nullptr) {
        if (kind != "light_spring") {
            say("calibration needs " + kind + " illumination: in the lab, provide it now (" +
                (kind == "point" ? "a pinhole in the beam" : kind == "uniform" ? "the flat lamp" : "the beam blocked") +
                ")");
        }
        return ok();
    }
    sim::Illumination light = sim::Illumination::lightSpring();
    if (kind == "uniform") light = sim::Illumination::uniform();
    if (kind == "point") light = sim::Illumination::point();
    if (kind == "dark") light = sim::Illumination::dark();
    return simLab->setIllumination(light);
}

Expected<core::RawFrame> Acquisition::grab(std::chrono::milliseconds timeout) {
    auto frame = lab_.camera()->acquireOne(timeout);
    if (!frame) return fail(std::move(frame).error());
    return std::move(frame->image);
}

Status Acquisition::illuminateFlat(double photoelectrons) {
    sim::SimLab* simLab = lab_.sim();
    if (simLab == nullptr) {
        say("calibration needs the flat lamp at " + std::to_string(photoelectrons) +
            " photoelectrons per pixel: in the lab, set it now");
        return ok();
    }
    return simLab->setIllumination(sim::Illumination::flat(photoelectrons));
}

Expected<std::vector<core::RawFrame>> Acquisition::take(std::size_t frames,
                                                        const std::stop_token& stop) {
    CUP_TRY(ensureReady("camera"));
    CUP_TRY(configureCameraForCup());
    CUP_TRY(lab_.camera()->arm());
    std::vector<core::RawFrame> taken;
    taken.reserve(frames);
    Status outcome = ok();
    for (std::size_t k = 0; k < frames; ++k) {
        if (stop.stop_requested()) {
            outcome = fail(aborted("the calibration"));
            break;
        }
        auto frame = grab(lab_.camera()->defaultTimeout());
        if (!frame) {
            outcome = fail(std::move(frame).error());
            break;
        }
        taken.push_back(std::move(*frame));
    }
    (void)lab_.camera()->disarm();
    if (!outcome) return fail(std::move(outcome).error());
    return taken;
}

Expected<core::AveragedFrame> Acquisition::average(std::size_t frames, const std::stop_token& stop) {
    auto taken = take(frames, stop);
    if (!taken) return fail(std::move(taken).error());
    return core::averageFrames(*taken);
}

Status Acquisition::restoreForShot() {
    CUP_TRY(illuminate("light_spring"));
    CUP_TRY(ensureMaskShown());
    return streakForShot();
}

Expected<Json> Acquisition::calibrateDark(std::size_t frames, const std::stop_token& stop) {
    CUP_TRY(streakShutterClosed());
    CUP_TRY(illuminate("dark"));
    auto averaged = average(frames, stop);
    Status restored = restoreForShot();
    if (!averaged) return fail(std::move(averaged).error());
    CUP_TRY(restored);
    DarkCalibration dark;
    dark.frame = averaged->mean;
    dark.time = isoTimeNow();
    dark.frames = averaged->frames;
    dark.meanAdu = averaged->meanAdu;
    dark.stdAdu = averaged->stdAdu;
    Json result{{"time", dark.time},
                {"frames", dark.frames},
                {"mean_adu", dark.meanAdu},
                {"std_adu", dark.stdAdu},
                {"fixed_pattern_std_adu", averaged->spatialStdAdu}};
    calibrations_.setDark(std::move(dark));
    return result;
}

Expected<Json> Acquisition::calibratePsf(std::size_t frames, const std::stop_token& stop) {
    const auto dark = calibrations_.dark();
    if (!dark) {
        return Error{ErrorCode::kInvalidState,
                     "calibrate.psf needs a dark frame first: run calibrate.dark", {}};
    }
    CUP_TRY(streakFocus());
    CUP_TRY(showAllOn());
    CUP_TRY(illuminate("point"));
    auto averaged = average(frames, stop);
    Status restored = restoreForShot();
    if (!averaged) return fail(std::move(averaged).error());
    CUP_TRY(restored);
    auto image = core::subtractDark(averaged->mean, dark->frame);
    if (!image) return fail(std::move(image).error());
    auto psf = core::estimatePsf(*image);
    if (!psf) return fail(std::move(psf).error());
    PsfCalibration record{*psf, isoTimeNow(), averaged->frames};
    Json result{{"time", record.time},
                {"sigma_px", psf->sigmaPx},
                {"sigma_stderr_px", psf->sigmaStderrPx},
                {"peak_snr", psf->peakSnr},
                {"frames", record.frames},
                {"warnings", psf->warnings}};
    calibrations_.setPsf(std::move(record));
    return result;
}

Expected<Json> Acquisition::calibrateMask(std::size_t frames, const std::stop_token& stop) {
    const auto dark = calibrations_.dark();
    const auto psf = calibrations_.psf();
    if (!dark || !psf) {
        return Error{ErrorCode::kInvalidState,
                     std::string("calibrate.mask needs ") +
                         (!dark ? "a dark frame (calibrate.dark)" : "the sensor PSF (calibrate.psf)") +
                         " first",
                     {}};
    }
    auto choice = maskChoice();
    if (!choice) return fail(std::move(choice).error());
    CUP_TRY(streakFocus());
    CUP_TRY(illuminate("uniform"));
    // The flat field (every mirror on) first, then the mask itself, under the same lamp.
    CUP_TRY(showAllOn());
    auto flat = average(frames, stop);
    if (!flat) {
        (void)restoreForShot();
        return fail(std::move(flat).error());
    }
    CUP_TRY(chooseMask(*choice));
    auto focus = average(frames, stop);
    Status restored = restoreForShot();
    if (!focus) return fail(std::move(focus).error());
    CUP_TRY(restored);
    auto flatImage = core::subtractDark(flat->mean, dark->frame);
    if (!flatImage) return fail(std::move(flatImage).error());
    auto focusImage = core::subtractDark(focus->mean, dark->frame);
    if (!focusImage) return fail(std::move(focusImage).error());
    auto measured = core::calibrateMask(*focusImage, &*flatImage, psf->psf, choice->nominal);
    if (!measured) return fail(std::move(measured).error());
    MaskCalibrationRecord record;
    record.mask = measured->mask;
    record.maskSha256 = choice->sha256;
    record.time = isoTimeNow();
    record.frames = focus->frames;
    record.shiftRowsPx = measured->shiftRowsPx;
    record.shiftColumnsPx = measured->shiftColumnsPx;
    record.blurPxEstimate = measured->blurPxEstimate;
    record.correlationWithNominal = measured->correlationWithNominal;
    record.affineRegistered = measured->affineRegistered;
    record.rotationDeg = measured->rotationDeg;
    record.rotationStderrDeg = measured->rotationStderrDeg;
    record.scaleRows = measured->scaleRows;
    record.scaleColumns = measured->scaleColumns;
    record.scaleStderrRows = measured->scaleStderrRows;
    record.scaleStderrColumns = measured->scaleStderrColumns;
    record.shiftStderrRowsPx = measured->shiftStderrRowsPx;
    record.shiftStderrColumnsPx = measured->shiftStderrColumnsPx;
    record.dmdBlurPx = measured->dmdBlurPx;
    record.registrationResidual = measured->registrationResidual;
    record.correlationWithRegistered = measured->correlationWithRegistered;
    record.warnings = measured->warnings;
    Json result{{"time", record.time},
                {"frames", record.frames},
                {"shift_px", {record.shiftRowsPx, record.shiftColumnsPx}},
                {"blur_px_estimate", record.blurPxEstimate},
                {"correlation_with_nominal", record.correlationWithNominal},
                {"mask_sha256", record.maskSha256},
                {"warnings", record.warnings}};
    addMaskRegistration(record, result);
    calibrations_.setMask(std::move(record));
    return result;
}

namespace {

// The pixels the flat lamp lights evenly in Operate mode: sensor rows that every frame of the
// sweep reaches (from s·(B − 1) down to the mask's last row), a margin in from the edges the
// mask and the sensor blur soften.
Expected<core::PhotonTransferRegion> evenlyLit(const CupGeometry& g) {
    constexpr std::size_t kMargin = 4;
    const auto swept = static_cast<std::size_t>(
        std::ceil(g.shearPixelsPerFrame * static_cast<double>(g.frames - 1) - 1e-9));
    if (g.height < swept + 2 * kMargin + 4 || g.width < 2 * kMargin + 4) {
        return Error{ErrorCode::kInvalidState,
                     "calibrate.gain needs rows that every frame of the sweep lights: the mask's " +
                         std::to_string(g.height) + " rows are too few for a sweep of " +
                         std::to_string(swept) + " rows",
                     {}};
    }
    return core::PhotonTransferRegion{swept + kMargin, g.height - swept - 2 * kMargin, kMargin,
                                      g.width - 2 * kMargin};
}

Status checkUnsaturated(const std::vector<core::RawFrame>& frames,
                        const core::PhotonTransferRegion& r, double level) {
    for (const core::RawFrame& f : frames) {
        for (std::size_t i = r.row0; i < r.row0 + r.rows; ++i) {
            for (std::size_t j = r.column0; j < r.column0 + r.columns; ++j) {
                if (f.at(i, j) == 65535) {
                    return Error::invalidParams(
                        "levels", "lamp levels below the sensor's full scale", level,
                        "the flat field at " + std::to_string(level) +
                            " photoelectrons per pixel saturates the sensor: choose lower levels");
                }
            }
        }
    }
    return ok();
}

}  // namespace

Expected<Json> Acquisition::calibrateGain(const std::vector<double>& levels, std::size_t frames,
                                          const std::stop_token& stop) {
    const CupGeometry& g = lab_.geometry();
    const auto dark = calibrations_.darkFor(g.sensorRows(), g.width);
    if (!dark) {
        return Error{ErrorCode::kInvalidState,
                     "calibrate.gain needs a dark frame of this sensor first: run calibrate.dark",
                     {}};
    }
    auto region = evenlyLit(g);
    if (!region) return fail(std::move(region).error());
    // Operate mode: the MCP at the gain the shots use (Focus mode holds it at 0).
    CUP_TRY(streakForShot());
    const int mcpGain = operateSettings().mcpGain;
    CUP_TRY(showAllOn());
    std::vector<core::PhotonTransferLevel> series;
    auto measure = [&](double level) -> Status {
        CUP_TRY(illuminateFlat(level));
        auto taken = take(frames, stop);
        if (!taken) return fail(std::move(taken).error());
        CUP_TRY(checkUnsaturated(*taken, *region, level));
        core::PhotonTransferLevel l{level, {}};
        for (const core::RawFrame& f : *taken) {
            auto image = core::subtractDark(f, *dark);
            if (!image) return fail(std::move(image).error());
            l.frames.push_back(std::move(*image));
        }
        series.push_back(std::move(l));
        return ok();
    };
    Status outcome = ok();
    for (double level : levels) {
        outcome = measure(level);
        if (!outcome) break;
    }
    Status restored = restoreForShot();
    CUP_TRY(outcome);
    CUP_TRY(restored);
    core::PhotonTransferOptions options;
    options.region = *region;
    auto transfer = core::measurePhotonTransfer(series, options);
    if (!transfer) return fail(std::move(transfer).error());
    GainCalibration record;
    record.transfer = std::move(*transfer);
    record.time = isoTimeNow();
    record.levels = levels;
    record.framesPerLevel = frames;
    record.mcpGain = mcpGain;
    calibrations_.setGain(std::move(record));
    return calibrations_.describeGain(mcpGain);
}

}  // namespace cup::daemon
