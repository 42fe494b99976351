#include "shot_result.h"

#include <cmath>

namespace cup::daemon {

namespace {

Json number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

template <class T>
Json optional(const std::optional<T>& v) {
    return v ? Json(*v) : Json(nullptr);
}

Json optionalNumber(const std::optional<double>& v) { return v ? number(*v) : Json(nullptr); }

Json reconstructionJson(const ShotReconstructionSummary& r) {
    Json j{{"algorithm", r.algorithm},
           {"iterations", r.iterations},
           {"residual", number(r.residual)},
           {"time_ms", r.seconds * 1e3},
           {"operator_ms", r.operatorSeconds * 1e3},
           {"denoiser_ms", r.denoiserSeconds * 1e3},
           {"shape", {r.frames, r.height, r.width}},
           {"frame_interval_ps", r.frameIntervalPs},
           {"mask", r.calibratedMask ? "calibrated" : "nominal"},
           {"params", r.params}};
    if (r.sigmaScale) {
        j["sigma_scale"] = *r.sigmaScale;
        j["relative_noise"] = optionalNumber(r.relativeNoise);
    }
    return j;
}

Json analysisJson(const core::ShotAnalysis& a, const std::vector<std::string>& pipelineWarnings) {
    Json parameters = Json::object();
    for (const auto& fp : a.parameters) {
        parameters[fp.name] = {{"value", number(fp.value)},
                               {"stderr", number(fp.standardError)},
                               {"out_of_range", fp.outOfRange}};
    }
    std::vector<std::string> warnings = pipelineWarnings;
    warnings.insert(warnings.end(), a.warnings.begin(), a.warnings.end());
    return {{"method", a.method},
            {"petals", a.petals},
            {"direction", a.direction},
            {"omega_deg_per_ps", number(a.omegaDegPerPs)},
            {"omega_stderr_deg_per_ps", number(a.omegaStderrDegPerPs)},
            {"theory_omega_deg_per_ps", number(a.theoryOmegaDegPerPs)},
            {"relative_error", number(a.relativeError)},
            {"recon_omega_deg_per_ps", optionalNumber(a.reconOmegaDegPerPs)},
            {"fit_omega_deg_per_ps", optionalNumber(a.fitOmegaDegPerPs)},
            {"fit",
             {{"reduced_chi2", number(a.reducedChi2Roi)},
              {"reduced_chi2_all", number(a.reducedChi2All)},
              {"parameters", parameters},
              {"iterations", a.fitIterations},
              {"seconds", a.fitSeconds}}},
            {"warnings", warnings},
            {"times_ps", a.timesPs},
            {"angles_deg", a.anglesDeg}};
}

}  // namespace

std::optional<double> ShotResult::omegaDegPerPs() const {
    if (!analysis || !std::isfinite(analysis->omegaDegPerPs)) return std::nullopt;
    return analysis->omegaDegPerPs;
}

std::optional<double> ShotResult::omegaStderrDegPerPs() const {
    if (!omegaDegPerPs()) return std::nullopt;
    return analysis->omegaStderrDegPerPs;
}

Json toJson(const ShotResult& r) {
    Json analysis = nullptr;
    if (r.analysis) {
        analysis = analysisJson(*r.analysis, r.warnings);
    } else if (!r.warnings.empty()) {
        analysis = {{"warnings", r.warnings}};
    }
    Json j{{"shot_id", r.shotId},
           {"time", r.time},
           {"label", r.label},
           {"delay_fs", optional(r.delayFs)},
           {"source", r.source.toJson()},
           {"raw", r.raw},
           {"reconstruction", r.reconstruction ? reconstructionJson(*r.reconstruction) : Json(nullptr)},
           {"analysis", analysis},
           {"file", optional(r.file)},
           {"job_id", r.jobId},
           {"timings_ms", r.timings}};
    if (r.sourceShotFile) {
        j["source_shot_file"] = *r.sourceShotFile;
    } else {
        j["stage_position_um"] = optional(r.stagePositionUm);
        if (r.file) j["recons"] = r.recons;
    }
    return j;
}

}  // namespace cup::daemon
