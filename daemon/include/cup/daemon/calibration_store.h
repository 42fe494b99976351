#pragma once
// The calibrations in force (calibrate.dark / .psf / .mask / .gain, API.md; PHYSICS.md): the
// dark frame subtracted from every shot, the sensor PSF, the measured mask (Focus-mode image
// deconvolved by the PSF) that reconstructions and fits use instead of the nominal one, and
// the sensor's noise from photon transfer. Each knows what it was taken with, so that
// calibration.get can say when it is stale: the mask once the DMD shows another pattern, the
// dark once the sensor geometry changed, the gain once the MCP gain changed, the time axis
// (calibrate.sweep) once the streak's time range changed.
// Thread-safe (one mutex; values are copied out).

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include <cup/core/calibration.h>
#include <cup/core/cube.h>
#include <cup/core/model_fit.h>
#include <cup/core/photon_transfer.h>
#include <cup/core/time_axis_calibration.h>

namespace cup::daemon {

using Json = nlohmann::json;

struct DarkCalibration {
    core::Image frame;  // mean ADU per sensor pixel
    std::string time;
    std::size_t frames = 0;
    double meanAdu = 0;
    double stdAdu = 0;
};

struct PsfCalibration {
    core::Psf psf;
    std::string time;
    std::size_t frames = 0;
};

struct MaskCalibrationRecord {
    core::Image mask;         // H × W, calibrated
    std::string maskSha256;   // of the DMD pattern it was measured with
    std::string time;
    std::size_t frames = 0;
    double shiftRowsPx = 0, shiftColumnsPx = 0;
    double blurPxEstimate = 0;
    double correlationWithNominal = 0;
    // The affine registration (core::MaskCalibration): rotation, per-axis scale, their errors.
    bool affineRegistered = false;
    double rotationDeg = 0, rotationStderrDeg = 0;
    double scaleRows = 1, scaleColumns = 1, scaleStderrRows = 0, scaleStderrColumns = 0;
    double shiftStderrRowsPx = 0, shiftStderrColumnsPx = 0;
    double dmdBlurPx = 0;
    double registrationResidual = 0;
    double correlationWithRegistered = 0;
    std::vector<std::string> warnings;
};

// The record's registration as calibrate.mask and calibration.get show it (API.md), added to `j`.
void addMaskRegistration(const MaskCalibrationRecord& mask, Json& j);

// Photon transfer (calibrate.gain): the sensor noise the fit weighs the frame by. Good only
// for the MCP gain it was taken at (the MCP multiplies the signal and its noise).
struct GainCalibration {
    core::PhotonTransfer transfer;
    std::string time;
    std::vector<double> levels;  // lamp levels, photoelectrons per pixel
    std::size_t framesPerLevel = 0;
    int mcpGain = 0;

    core::ModelFitNoise noise() const;
};

// The streak camera's time axis (calibrate.sweep): good only for the time range (sweep speed
// setting) it was taken at.
struct SweepCalibration {
    core::TimeAxisCalibration measured;
    std::string time;
    double timeRange = 0;       // s, the streak unit's Time Range it was taken at
    double etalonSpacing = 0;   // s, the etalon's pulse spacing it was computed with
    std::size_t framesPerKind = 0;  // Focus, constant-spot and pulse-train frames, each
};

class CalibrationStore {
public:
    void setSweep(SweepCalibration sweep);
    std::optional<SweepCalibration> sweep() const;
    // The sweep calibration if it was taken at this time range (s), else none.
    std::optional<SweepCalibration> sweepFor(double timeRange) const;
    // calibration.get's `sweep` entry (null when none was taken), stale against this range.
    Json describeSweep(double timeRange) const;

    void setDark(DarkCalibration dark);
    void setGain(GainCalibration gain);
    std::optional<GainCalibration> gain() const;
    // The gain calibration if it was taken at this MCP gain, else none.
    std::optional<GainCalibration> gainFor(int mcpGain) const;
    // calibration.get's `gain` entry (null when none was taken), stale against this MCP gain.
    Json describeGain(int mcpGain) const;

    void setPsf(PsfCalibration psf);
    void setMask(MaskCalibrationRecord mask);
    std::optional<DarkCalibration> dark() const;
    std::optional<PsfCalibration> psf() const;
    std::optional<MaskCalibrationRecord> mask() const;

    // The calibrated mask when it matches the DMD pattern now shown (sha256), else none.
    std::optional<core::Image> maskFor(const std::string& dmdSha256) const;
    // The dark frame if it fits the sensor frame now read out.
    std::optional<core::Image> darkFor(std::size_t rows, std::size_t columns) const;

    // calibration.get: times, statistics and staleness against the DMD pattern and sensor
    // geometry in use now.
    Json describe(const std::string& dmdSha256, std::size_t rows, std::size_t columns) const;

private:
    mutable std::mutex mutex_;
    std::optional<DarkCalibration> dark_;
    std::optional<PsfCalibration> psf_;
    std::optional<MaskCalibrationRecord> mask_;
    std::optional<GainCalibration> gain_;
    std::optional<SweepCalibration> sweep_;
};

}  // namespace cup::daemon
