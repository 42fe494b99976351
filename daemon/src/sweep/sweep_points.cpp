#include "sweep_points.h"

#include <cmath>
#include <limits>

#include <cup/core/units.h>

namespace cup::daemon::sweep {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Json number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

std::optional<ShotOmega> shotOmega(const Json& shot) {
    if (!shot.is_object()) return std::nullopt;
    const Json a = shot.value("analysis", Json::object());
    if (!a.is_object() || !a.contains("omega_deg_per_ps") || !a["omega_deg_per_ps"].is_number()) {
        return std::nullopt;
    }
    ShotOmega s;
    s.shotId = shot.value("shot_id", std::string());
    s.omegaDegPerPs = a["omega_deg_per_ps"].get<double>();
    s.omegaStderrDegPerPs =
        a.contains("omega_stderr_deg_per_ps") && a["omega_stderr_deg_per_ps"].is_number()
            ? a["omega_stderr_deg_per_ps"].get<double>()
            : kNaN;
    if (a.contains("trusted") && a["trusted"].is_boolean()) {
        s.trusted = a["trusted"].get<bool>();
    } else {
        s.trusted = a.value("method", std::string()) == "model-fit";
    }
    return s;
}

void combineShots(const std::vector<double>& omega, const std::vector<double>& stderrs,
                  double& mean, double& se) {
    mean = se = kNaN;
    const std::size_t n = omega.size();
    if (n == 0) return;
    bool weighted = true;
    for (double s : stderrs) weighted = weighted && std::isfinite(s) && s > 0;
    double sw = 0, swx = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const double w = weighted ? 1.0 / (stderrs[k] * stderrs[k]) : 1.0;
        sw += w;
        swx += w * omega[k];
    }
    mean = swx / sw;
    double propagated = weighted ? std::sqrt(1.0 / sw) : kNaN;
    if (n == 1) {
        se = weighted ? propagated : (std::isfinite(stderrs[0]) ? stderrs[0] : propagated);
        return;
    }
    double ss = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const double w = weighted ? 1.0 / (stderrs[k] * stderrs[k]) : 1.0;
        ss += w * (omega[k] - mean) * (omega[k] - mean);
    }
    const double scatter = std::sqrt(ss / (static_cast<double>(n - 1) * sw));
    se = std::isfinite(propagated) ? std::max(propagated, scatter) : scatter;
}

void combinePoint(const std::vector<ShotOmega>& shots, PointRecord& point) {
    std::vector<double> trustedOmega, trustedStderr, allOmega, allStderr;
    point.untrustedShotIds.clear();
    for (const ShotOmega& s : shots) {
        allOmega.push_back(s.omegaDegPerPs);
        allStderr.push_back(s.omegaStderrDegPerPs);
        if (s.trusted) {
            trustedOmega.push_back(s.omegaDegPerPs);
            trustedStderr.push_back(s.omegaStderrDegPerPs);
        } else {
            point.untrustedShotIds.push_back(s.shotId);
        }
    }
    point.trusted = !trustedOmega.empty();
    if (point.trusted) {
        combineShots(trustedOmega, trustedStderr, point.omegaDegPerPs, point.omegaStderrDegPerPs);
    } else {
        combineShots(allOmega, allStderr, point.omegaDegPerPs, point.omegaStderrDegPerPs);
    }
}

core::SweepFitInput fitInput(const SweepRecord& r, const core::LightSpringSource& source,
                             std::vector<std::size_t>& indices) {
    core::SweepFitInput in;
    in.l1 = source.l1;
    in.l2 = source.l2;
    in.tauPs = units::secondsToPs(source.tau);
    for (std::size_t i = 0; i < r.points.size(); ++i) {
        const PointRecord& p = r.points[i];
        if (p.status != "ok" || !std::isfinite(p.omegaDegPerPs)) continue;
        core::SweepPoint point{p.delayFs, p.omegaDegPerPs, p.omegaStderrDegPerPs};
        point.trusted = p.trusted;
        in.points.push_back(point);
        indices.push_back(i);
    }
    return in;
}

Json fitJson(const core::SweepFit& f, const SweepRecord& r,
             const std::vector<std::size_t>& indices) {
    std::vector<double> delays;
    for (std::size_t i : indices) delays.push_back(r.points[i].delayFs);
    Json leftOut = Json::array();
    for (std::size_t i : indices) {
        const PointRecord& p = r.points[i];
        if (p.trusted && p.untrustedShotIds.empty()) continue;
        leftOut.push_back({{"point", p.index},
                           {"delay_fs", p.delayFs},
                           {"shot_ids", p.untrustedShotIds},
                           {"whole_point", !p.trusted}});
    }
    return {{"slope_deg_per_ps_per_fs", number(f.slopeDegPerPsPerFs)},
            {"slope_stderr", number(f.slopeStderr)},
            {"time_zero_fs", number(f.timeZeroFs)},
            {"time_zero_stderr_fs", number(f.timeZeroStderrFs)},
            {"chirp_rad_per_ps2", number(f.chirpRadPerPs2)},
            {"chirp_stderr", number(f.chirpStderr)},
            {"tau0_fs_estimate", number(f.tau0FsEstimate)},
            {"tau0_stderr_fs", number(f.tau0StderrFs)},
            {"residuals_deg_per_ps", f.residualsDegPerPs},
            {"delays_fs", delays},
            {"reduced_chi2", number(f.reducedChi2)},
            {"points", f.points},
            {"left_out", leftOut}};
}

}  // namespace cup::daemon::sweep
