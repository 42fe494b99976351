// `cup-bench lightspring`: one shot of the simulated lab, end to end, as the lab would take it:
// calibrations first (dark, sensor PSF, Focus-mode mask image deconvolved by the PSF), then a
// light-spring shot rendered by sim's world (continuous sweep, blur, unequal arms, offsets,
// jitter, sensor noise — unless --ideal), reconstruction, and both routes to Ω.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include <cup/core/units.h>

#include "commands.h"
#include "lightspring_shot.h"

namespace cup::bench {

namespace {

int runLightSpring(const LightSpringOptions& o) {
    auto shot = runLightSpringShot(o);
    if (!shot) {
        std::cerr << "cup-bench lightspring: " << shot.error().describe() << "\n";
        return shot.error().code == ErrorCode::kInternal ? kExitFailure : kExitBadInput;
    }
    const LightSpringOutcome& r = *shot;
    auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    nlohmann::json out = {
        {"omega_deg_per_ps", number(r.omegaDegPerPs)},
        {"omega_stderr_deg_per_ps", number(r.omegaStderrDegPerPs)},
        {"theory_omega_deg_per_ps", r.theoryOmegaDegPerPs},
        {"relative_error", number(r.relativeError)},
        {"method", r.method},
        {"recon_omega_deg_per_ps", number(r.reconOmegaDegPerPs)},
        {"recon_relative_error", number(r.reconRelativeError)},
        {"fit_omega_deg_per_ps", number(r.fitOmegaDegPerPs)},
        {"fit_omega_stderr_deg_per_ps", number(r.fitStderrDegPerPs)},
        {"fit_trusted", r.fitTrusted},
        {"petals", r.petals},
        {"recon_petals", r.reconPetals},
        {"direction", r.direction},
        {"psnr_db", number(r.psnrDb)},
        {"reduced_chi2", number(r.reducedChi2Roi)},
        {"reduced_chi2_all", number(r.reducedChi2All)},
        {"seconds", r.reconstructionSeconds},
        {"fit_seconds", r.fitSeconds},
        {"analysis_cpu_seconds", r.analysisCpuSeconds},
        {"calibration", {{"psf_sigma_px", r.psfSigmaPx},
                         {"mask_shift_px", {r.maskShiftColumnsPx, r.maskShiftRowsPx}},
                         {"mask_correlation", r.maskCorrelation}}},
        {"true_omega_deg_per_ps", r.trueOmegaDegPerPs},
        {"algorithm", o.algorithm},
        {"iterations", o.iterations},
        {"sigma_scale", r.sigmaScale},
        {"relative_noise", r.relativeNoise},
        {"cycle_views", o.cycleViews},
        {"joint_tv", o.algorithm == "pnp-ffdnet" ? o.jointTv : 0.0},
        {"mask", o.calibratedMask ? "calibrated" : "nominal"},
        {"ideal", o.ideal},
        {"seed", o.seed},
        {"threads", omp_get_max_threads()},
        {"warnings", r.warnings},
    };
    nlohmann::json parameters = nlohmann::json::object();
    for (const auto& p : r.fitParameters) {
        parameters[p.name] = {{"value", number(p.value)}, {"stderr", number(p.standardError)}};
    }
    out["fit_parameters"] = parameters;
    const sim::ShotTruth& t = r.truth;
    out["truth"] = {
        {"true_delay_fs", units::secondsToFs(t.trueDelay)},
        {"petal_phase", t.petalPhase},
        {"pulse_centre_ps", units::secondsToPs(t.pulseCentre)},
        {"ellipticity", t.ellipticity},
        {"ellipticity_axis", t.ellipticityAxis},
        {"arm1_centre_px", {t.arm1CentreColumn, t.arm1CentreRow}},
        {"arm2_centre_px", {t.arm2CentreColumn, t.arm2CentreRow}},
        {"arm_radii_px", {t.arm1RadiusPx, t.arm2RadiusPx}},
        {"arm2_amplitude_ratio", t.arm2AmplitudeRatio},
    };
    if (o.json) {
        std::cout << out.dump() << "\n";
    } else {
        std::printf(
            "light spring l1=%d l2=%d δt=%g fs: Ω %.4f ± %.4f °/ps (theory %.4f, error %+.3f %%, "
            "%s), reconstruction route %.4f °/ps (%+.2f %%), %d petals %s, PSNR %.2f dB, "
            "χ² %.3f, reconstruction %.3f s, fit %.3f s\n",
            o.l1, o.l2, o.delayFs, r.omegaDegPerPs, r.omegaStderrDegPerPs, r.theoryOmegaDegPerPs,
            100 * r.relativeError, r.method.c_str(), r.reconOmegaDegPerPs,
            100 * r.reconRelativeError, r.petals, r.direction.c_str(), r.psnrDb,
            r.reducedChi2Roi, r.reconstructionSeconds, r.fitSeconds);
        for (const auto& w : r.warnings) std::printf("  warning: %s\n", w.c_str());
    }
    return kExitOk;
}

}  // namespace

void addLightSpringCommand(CLI::App& app, int* exitCode) {
    auto o = std::make_shared<LightSpringOptions>();
    CLI::App* cmd = app.add_subcommand(
        "lightspring", "One simulated-lab shot: calibrate, reconstruct, measure Ω both ways");
    cmd->add_option("--l1", o->l1, "topological charge of arm 1")->capture_default_str();
    cmd->add_option("--l2", o->l2, "topological charge of arm 2")->capture_default_str();
    cmd->add_option("--delay-fs", o->delayFs, "delay between the pulses, fs")
        ->capture_default_str();
    cmd->add_option("--tau-ps", o->tauPs, "chirped pulse width, ps")->capture_default_str();
    cmd->add_option("--tau0-fs", o->tau0Fs, "transform-limited width, fs")->capture_default_str();
    cmd->add_option("--size", o->size, "frame height and width, pixels")->capture_default_str();
    cmd->add_option("--frames", o->frames, "frames B")->capture_default_str();
    cmd->add_option("--peak-photoelectrons", o->peakPhotoelectrons,
                    "photoelectrons in the brightest sensor pixel")
        ->capture_default_str();
    cmd->add_option("--ellipticity", o->ellipticity, "beam ellipticity ε")->capture_default_str();
    cmd->add_option("--seed", o->seed, "world seed (noise, jitter, phase)")->capture_default_str();
    cmd->add_flag("--ideal", o->ideal, "switch every effect of the default world off");
    auto* maskOption = cmd->add_option("--mask", o->maskKind, "calibrated | nominal")
                           ->capture_default_str();
    maskOption->check(CLI::IsMember({"calibrated", "nominal"}));
    cmd->add_option("--algorithm", o->algorithm, "gap-tv | admm-tv | pnp-ffdnet")
        ->capture_default_str();
    cmd->add_option("--iterations", o->iterations, "solver iterations")->capture_default_str();
    cmd->add_option("--tv-weight", o->tvWeight, "TV weight (data normalised)")
        ->capture_default_str();
    cmd->add_option("--sigma-scale", o->sigmaScale,
                    "pnp-ffdnet: multiplies the σ schedule 50/25/12/6 (of 255); default: from "
                    "the shot's relative noise, 4 (bright) to 16 (dim)");
    cmd->add_flag("!--no-cycle-views", o->cycleViews,
                  "pnp-ffdnet: every call in the same view (the baseline of view cycling)");
    cmd->add_option("--joint-tv", o->jointTv,
                    "pnp-ffdnet: 3-D TV after each CNN call, weight × σ (default 0, as the "
                    "daemon: it smooths the rotation)")
        ->capture_default_str();
    cmd->add_option("--fit-threads", o->fitThreads, "threads of the model fit")
        ->capture_default_str();
    cmd->add_flag("--json", o->json, "print one JSON object");
    cmd->callback([o, exitCode] {
        o->calibratedMask = o->maskKind == "calibrated";
        *exitCode = runLightSpring(*o);
    });
}

}  // namespace cup::bench
