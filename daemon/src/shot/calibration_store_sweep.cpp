// calibrate.sweep's record in the calibration store: the measured time axis, kept for the time
// range it was taken at.

#include <cmath>

#include <cup/core/units.h>
#include <cup/daemon/calibration_store.h>

namespace cup::daemon {

namespace {

// Time ranges are settings the streak unit reads back; equal ones come back equal, but a
// round trip through ps may leave the last bits.
bool sameRange(double a, double b) { return std::abs(a - b) <= 1e-9 * std::abs(b); }

Json numberOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

void CalibrationStore::setSweep(SweepCalibration sweep) {
    std::lock_guard lock(mutex_);
    sweep_ = std::move(sweep);
}

std::optional<SweepCalibration> CalibrationStore::sweep() const {
    std::lock_guard lock(mutex_);
    return sweep_;
}

std::optional<SweepCalibration> CalibrationStore::sweepFor(double timeRange) const {
    std::lock_guard lock(mutex_);
    if (!sweep_ || !sameRange(sweep_->timeRange, timeRange)) return std::nullopt;
    return sweep_;
}

Json CalibrationStore::describeSweep(double timeRange) const {
    std::lock_guard lock(mutex_);
    if (!sweep_) return nullptr;
    const core::TimeAxisCalibration& m = sweep_->measured;
    const core::TimeAxis& a = m.axis;
    const double ps = units::kPicosecond;
    const bool current = sameRange(sweep_->timeRange, timeRange);
    Json offsets = Json::array();
    for (double t : m.pulseOffsets) offsets.push_back(units::secondsToPs(t));
    std::string why;
    if (!current) {
        why = "measured at a time range of ";
        why += std::to_string(units::secondsToPs(sweep_->timeRange));
        why += " ps, now ";
        why += std::to_string(units::secondsToPs(timeRange));
        why += " ps: run calibrate.sweep again";
    }
    return {{"time", sweep_->time},
            {"time_range_ps", units::secondsToPs(sweep_->timeRange)},
            {"etalon_spacing_ps", units::secondsToPs(sweep_->etalonSpacing)},
            {"frames", sweep_->framesPerKind},
            {"rows_per_ps", a.rowsPerSecond * ps},
            {"rows_per_ps_stderr", numberOrNull(a.rowsPerSecondStderr * ps)},
            {"rows_per_ps_shot_rms", a.rowsPerSecondShotRms * ps},
            {"speed_relative_stderr", numberOrNull(a.relativeSpeedStderr())},
            {"curvature_rows_per_ps2", a.curvature * ps * ps},
            {"curvature_stderr_rows_per_ps2", numberOrNull(a.curvatureStderr * ps * ps)},
            {"nonlinearity", m.nonlinearity},
            {"nonlinearity_stderr", numberOrNull(m.nonlinearityStderr)},
            {"centre_row_px", a.centreRow},
            {"centre_row_stderr_px", numberOrNull(a.centreRowStderr)},
            {"focus_row_px", m.focusRow},
            {"spot_column_px", m.spotColumn},
            {"pulses_per_frame", m.pulsesPerShot},
            {"pulse_offsets_ps", offsets},
            {"residual_rms_rows", m.residualRmsRows},
            {"warnings", m.warnings},
            {"stale", !current},
            {"why_stale", current ? Json(nullptr) : Json(why)}};
}

}  // namespace cup::daemon
