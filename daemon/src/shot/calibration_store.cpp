#include <cup/daemon/calibration_store.h>

namespace cup::daemon {

void CalibrationStore::setDark(DarkCalibration dark) {
    std::lock_guard lock(mutex_);
    dark_ = std::move(dark);
}
void CalibrationStore::setPsf(PsfCalibration psf) {
    std::lock_guard lock(mutex_);
    psf_ = std::move(psf);
}
void CalibrationStore::setMask(MaskCalibrationRecord mask) {
    std::lock_guard lock(mutex_);
    mask_ = std::move(mask);
}
std::optional<DarkCalibration> CalibrationStore::dark() const {
    std::lock_guard lock(mutex_);
    return dark_;
}
std::optional<PsfCalibration> CalibrationStore::psf() const {
    std::lock_guard lock(mutex_);
    return psf_;
}
std::optional<MaskCalibrationRecord> CalibrationStore::mask() const {
    std::lock_guard lock(mutex_);
    return mask_;
}

std::optional<core::Image> CalibrationStore::maskFor(const std::string& dmdSha256) const {
    std::lock_guard lock(mutex_);
    if (!mask_ || mask_->maskSha256 != dmdSha256) return std::nullopt;
    return mask_->mask;
}

std::optional<core::Image> CalibrationStore::darkFor(std::size_t rows, std::size_t columns) const {
    std::lock_guard lock(mutex_);
    if (!dark_ || dark_->frame.height() != rows || dark_->frame.width() != columns) {
        return std::nullopt;
    }
    return dark_->frame;
}

Json CalibrationStore::describe(const std::string& dmdSha256, std::size_t rows,
                                std::size_t columns) const {
    std::lock_guard lock(mutex_);
    Json j = Json::object();
    if (dark_) {
        const bool fits = dark_->frame.height() == rows && dark_->frame.width() == columns;
        j["dark"] = {{"time", dark_->time},
                     {"frames", dark_->frames},
                     {"mean_adu", dark_->meanAdu},
                     {"std_adu", dark_->stdAdu},
                     {"shape", {dark_->frame.height(), dark_->frame.width()}},
                     {"stale", !fits},
                     {"why_stale", fits ? Json(nullptr)
                                        : Json("the sensor frame is now " + std::to_string(rows) +
                                               "×" + std::to_string(columns) +
                                               ": run calibrate.dark again")}};
    } else {
        j["dark"] = nullptr;
    }
    if (psf_) {
        j["psf"] = {{"time", psf_->time},
                    {"frames", psf_->frames},
                    {"sigma_px", psf_->psf.sigmaPx},
                    {"sigma_stderr_px", psf_->psf.sigmaStderrPx},
                    {"kernel_size", psf_->psf.kernel.width()},
                    {"stale", false}};
    } else {
        j["psf"] = nullptr;
    }
    if (mask_) {
        const bool current = mask_->maskSha256 == dmdSha256;
        j["mask"] = {{"time", mask_->time},
                     {"frames", mask_->frames},
                     {"mask_sha256", mask_->maskSha256},
                     {"shift_px", {mask_->shiftRowsPx, mask_->shiftColumnsPx}},
                     {"blur_px_estimate", mask_->blurPxEstimate},
                     {"correlation_with_nominal", mask_->correlationWithNominal},
                     {"warnings", mask_->warnings},
                     {"stale", !current},
                     {"why_stale", current ? Json(nullptr)
                                           : Json("the DMD now shows another pattern: run "
                                                  "calibrate.mask again")}};
    } else {
        j["mask"] = nullptr;
    }
    return j;
}

}  // namespace cup::daemon
