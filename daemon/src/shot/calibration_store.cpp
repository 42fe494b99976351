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
void addMaskRegistration(const MaskCalibrationRecord& mask, Json& j) {
    j["registration"] = mask.affineRegistered ? "affine" : "shift";
    j["rotation_deg"] = mask.rotationDeg;
    j["rotation_stderr_deg"] = mask.rotationStderrDeg;
    j["scale"] = {mask.scaleRows, mask.scaleColumns};
    j["scale_stderr"] = {mask.scaleStderrRows, mask.scaleStderrColumns};
    j["shift_stderr_px"] = {mask.shiftStderrRowsPx, mask.shiftStderrColumnsPx};
    j["dmd_blur_px"] = mask.dmdBlurPx;
    j["registration_residual"] = mask.registrationResidual;
    j["correlation_with_registered"] = mask.correlationWithRegistered;
}

void CalibrationStore::setMask(MaskCalibrationRecord mask) {
    std::lock_guard lock(mutex_);
    mask_ = std::move(mask);
}
void CalibrationStore::setGain(GainCalibration gain) {
    std::lock_guard lock(mutex_);
    gain_ = std::move(gain);
}
std::optional<GainCalibration> CalibrationStore::gain() const {
    std::lock_guard lock(mutex_);
    return gain_;
}
std::optional<GainCalibration> CalibrationStore::gainFor(int mcpGain) const {
    std::lock_guard lock(mutex_);
    if (!gain_ || gain_->mcpGain != mcpGain) return std::nullopt;
    return gain_;
}

core::ModelFitNoise GainCalibration::noise() const {
    return {transfer.gainAduPerE, transfer.excessNoiseFactor, transfer.readNoiseE};
}

Json CalibrationStore::describeGain(int mcpGain) const {
    std::lock_guard lock(mutex_);
    if (!gain_) return nullptr;
    const core::PhotonTransfer& t = gain_->transfer;
    const bool current = gain_->mcpGain == mcpGain;
    Json points = Json::array();
    for (const auto& p : t.points) {
        points.push_back({{"photoelectrons", p.photoelectrons},
                          {"mean_adu", p.meanAdu},
                          {"mean_stderr_adu", p.meanStderrAdu},
                          {"variance_adu2", p.varianceAdu2},
                          {"variance_stderr_adu2", p.varianceStderrAdu2}});
    }
    return {{"time", gain_->time},
            {"levels", gain_->levels},
            {"frames", gain_->framesPerLevel},
            {"mcp_gain", gain_->mcpGain},
            {"pixels", t.pixels},
            {"gain_adu_per_e", t.gainAduPerE},
            {"gain_stderr_adu_per_e", t.gainStderr},
            {"excess_noise_factor", t.excessNoiseFactor},
            {"excess_noise_factor_stderr", t.excessNoiseStderr},
            {"read_noise_e", t.readNoiseE},
            {"read_noise_stderr_e", t.readNoiseStderrE},
            {"shot_noise_adu_per_adu", t.shotNoiseAduPerAdu},
            {"shot_noise_stderr_adu_per_adu", t.shotNoiseStderr},
            {"read_variance_adu2", t.readVarianceAdu2},
            {"read_variance_stderr_adu2", t.readVarianceStderrAdu2},
            {"offset_adu", t.offsetAdu},
            {"variance_reduced_chi2", t.varianceChi2},
            {"mean_reduced_chi2", t.meanChi2},
            {"points", points},
            {"warnings", t.warnings},
            {"stale", !current},
            {"why_stale", current ? Json(nullptr)
                                  : Json("measured at MCP gain " + std::to_string(gain_->mcpGain) +
                                         ", now " + std::to_string(mcpGain) +
                                         ": run calibrate.gain again")}};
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
        addMaskRegistration(*mask_, j["mask"]);
    } else {
        j["mask"] = nullptr;
    }
    return j;
}

}  // namespace cup::daemon
