#pragma once
// The instrument sequences a job runs (on the job runner's thread, which owns the devices):
// bring a device back from a fault, put the streak unit and DMD in the state a shot or a
// calibration needs, grab or average frames, and the three calibrations as a lab makes them
// (API.md calibrate.*; PHYSICS.md). In the simulated lab the illumination each calibration
// needs is switched here; in a real lab the operator provides it (a `log` event says what).

#include <cstdint>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include <cup/core/calibration.h>
#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/raw_frame.h>
#include <cup/daemon/calibration_store.h>
#include <cup/daemon/event_bus.h>
#include <cup/daemon/lab.h>
#include <cup/drivers/streak_unit_settings.h>

namespace cup::daemon {

// The pattern the daemon wants on the DMD (dmd.load_mask; the config's default otherwise).
struct MaskChoice {
    core::Image nominal;  // H × W, 0/1
    std::optional<std::uint64_t> seed;
    std::optional<double> fill;
    std::string sha256;
    std::string file;  // when loaded from a file
};

// calibrate.gain's lamp levels (photoelectrons per pixel): lamp off for the read noise, then
// up to where the default sensor is at a tenth of its range.
inline const std::vector<double> kDefaultGainLevels{0, 250, 1000, 2500, 5000};
inline constexpr std::size_t kMinGainLevels = 5;

// calibrate.sweep's light in Operate mode, photoelectrons: the constant spot over the window
// and each etalon pulse, a few thousand ADU at the brightest pixel on the default sensor (the
// operator attenuates the beam to that in a lab).
inline constexpr double kSweepSpotPhotoelectrons = 2e5;
inline constexpr double kEtalonPulsePhotoelectrons = 2e4;

class Acquisition {
public:
    Acquisition(Lab& lab, CalibrationStore& calibrations, EventBus& bus);

    // A device in `fault` is reconnected once (its desired settings re-applied); one that is
    // disconnected is −32001 naming it.
    Status ensureReady(const std::string& name);

    // The camera's region of interest to the CUP sensor (H + ⌈s(B−1)⌉) × W, Mono16, software
    // trigger, at connect and whenever it was changed.
    Status configureCameraForCup();

    // The mask the lab uses; the first call makes the default (config seed/fill).
    Expected<MaskChoice> maskChoice();
    Status chooseMask(MaskChoice choice);  // uploads it and makes it the one shots use
    // Uploads the chosen mask if the DMD does not show it (sha256 check).
    Status ensureMaskShown();
    Status showAllOn();  // every mirror of the mask window on (PSF, flat field)

    // Streak unit for a measurement (Operate, shutter open, the configured time range and MCP
    // gain) or for Focus mode (no sweep, shutter open: the driver takes the MCP gain to 0).
    Status streakForShot();
    Status streakFocus();
    Status streakShutterClosed();
    drivers::StreakUnitSettings operateSettings() const;
    void setOperateSettings(const drivers::StreakUnitSettings& s);

    Status illuminate(const std::string& kind);  // light_spring | uniform | point | dark (sim)
    Status illuminateFlat(double photoelectrons);  // the flat lamp at a level (sim)
    // The point lamp at a count (sim), and the etalon's pulse train through the same pinhole.
    Status illuminateSpot(double photoelectrons);
    Status illuminatePulseTrain(double spacing, double photoelectronsPerPulse);

    Expected<core::RawFrame> grab(std::chrono::milliseconds timeout);
    Expected<std::vector<core::RawFrame>> take(std::size_t frames, const std::stop_token& stop);
    Expected<core::AveragedFrame> average(std::size_t frames, const std::stop_token& stop);

    // calibrate.dark / .psf / .mask: each leaves the lab ready for a shot again.
    Expected<Json> calibrateDark(std::size_t frames, const std::stop_token& stop);
    Expected<Json> calibratePsf(std::size_t frames, const std::stop_token& stop);
    Expected<Json> calibrateMask(std::size_t frames, const std::stop_token& stop);
    // calibrate.gain: photon transfer in Operate mode at the shots' MCP gain, DMD all on, the
    // flat lamp at each level (photoelectrons per pixel); needs a dark frame.
    Expected<Json> calibrateGain(const std::vector<double>& levels, std::size_t frames,
                                 const std::stop_token& stop);
    // calibrate.sweep: the time axis at the shots' time range from a pinhole spot, DMD all on:
    // `frames` Focus frames, `frames` Operate frames of the spot lit constantly and `frames`
    // of the etalon's pulse train (`etalonSpacing` s apart); needs a dark frame.
    Expected<Json> calibrateSweep(std::size_t frames, double etalonSpacing,
                                  const std::stop_token& stop);

private:
    Status restoreForShot();
    void say(const std::string& text);  // a `log` event and an info line

    Lab& lab_;
    CalibrationStore& calibrations_;
    EventBus& bus_;
    mutable std::mutex mutex_;
    std::optional<MaskChoice> mask_;
    drivers::StreakUnitSettings operate_;
};

}  // namespace cup::daemon
