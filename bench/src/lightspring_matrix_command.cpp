// `cup-bench lightspring-matrix`: the issue-3 accuracy targets over every kind of shot a user
// could set up (lightspring_matrix.h), each case over several seeds of the simulated lab's
// default world, one table row per case and a line per target.
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command_support.h"
#include "commands.h"
#include "lightspring_matrix.h"

namespace cup::bench {

namespace {

struct MatrixCommandOptions {
    MatrixOptions matrix;
    std::string cases;  // comma-separated names or groups
    bool json = false;
    bool quiet = false;
};

nlohmann::json shotJson(const MatrixShot& s) {
    const LightSpringOutcome& o = s.outcome;
    return {
        {"seed", s.seed},
        {"method", o.method},
        {"omega_deg_per_ps", number(o.omegaDegPerPs)},
        {"fit_omega_deg_per_ps", number(o.fitOmegaDegPerPs)},
        {"fit_omega_stderr_deg_per_ps", number(o.fitStderrDegPerPs)},
        {"true_omega_deg_per_ps", o.trueOmegaDegPerPs},
        {"fit_relative_error", number(s.fitRelativeError)},
        {"recon_omega_deg_per_ps", number(o.reconOmegaDegPerPs)},
        {"recon_relative_error", number(o.reconRelativeError)},
        {"pull", number(s.pull)},
        {"petals", o.petals},
        {"recon_petals", o.reconPetals},
        {"direction", o.direction},
        {"reduced_chi2", number(o.reducedChi2Roi)},
        {"fit_seconds", o.fitSeconds},
        {"analysis_cpu_seconds", o.analysisCpuSeconds},
        {"seconds", o.reconstructionSeconds},
        {"within_target", s.withinTarget},
        {"warnings", o.warnings},
    };
}

nlohmann::json caseJson(const MatrixCaseResult& r) {
    nlohmann::json shots = nlohmann::json::array();
    for (const MatrixShot& s : r.shots) shots.push_back(shotJson(s));
    const MatrixCase& c = r.spec;
    return {
        {"name", c.name},
        {"group", c.group},
        {"l1", c.l1},
        {"l2", c.l2},
        {"delay_fs", c.delayFs},
        {"tau_ps", c.tauPs},
        {"tau0_fs", c.tau0Fs},
        {"ellipticity", c.ellipticity},
        {"peak_photoelectrons", c.peakPhotoelectrons},
        {"theory_omega_deg_per_ps", r.theoryOmegaDegPerPs},
        {"expected_direction", r.expectedDirection},
        {"fit_error_mean", number(r.fitErrorMean)},
        {"fit_error_abs_mean", number(r.fitErrorAbsMean)},
        {"fit_error_abs_max", number(r.fitErrorAbsMax)},
        {"recon_error_mean", number(r.reconErrorMean)},
        {"recon_error_abs_max", number(r.reconErrorAbsMax)},
        {"pull_rms", number(r.pullRms)},
        {"fit_seconds_mean", r.fitSecondsMean},
        {"analysis_cpu_seconds_mean", r.analysisCpuSecondsMean},
        {"reduced_chi2_mean", number(r.chi2Mean)},
        {"model_fit_shots", r.modelFitShots},
        {"petals_correct", r.petalsCorrect},
        {"recon_petals_correct", r.reconPetalsCorrect},
        {"direction_correct", r.directionCorrect},
        {"within_target", r.withinTarget},
        {"shots", shots},
    };
}

void printRow(const MatrixCaseResult& r) {
    const MatrixCase& c = r.spec;
    const int n = static_cast<int>(r.shots.size());
    char pulse[32];
    std::snprintf(pulse, sizeof pulse, "%g/%g", c.tauPs, c.tau0Fs);
    if (c.delayFs == 0) {
        // Theory is 0: the "error" is Ω itself, in °/ps.
        std::printf("%-13s %3d %3d %6g %8s %4.2f %5g %8.4f  |Ω| mean %.4f max %.4f °/ps  "
                    "recon %+8.4f °/ps   %5.2f %6.3f %6.3f %5.3f  %d/%d  %d/%d  %d/%d\n",
                    c.name.c_str(), c.l1, c.l2, c.delayFs, pulse, c.ellipticity,
                    c.peakPhotoelectrons, r.theoryOmegaDegPerPs, r.fitErrorAbsMean,
                    r.fitErrorAbsMax, r.reconErrorMean, r.pullRms, r.fitSecondsMean,
                    r.analysisCpuSecondsMean, r.chi2Mean, r.petalsCorrect, n, r.directionCorrect,
                    n, r.withinTarget, n);
        return;
    }
    std::printf("%-13s %3d %3d %6g %8s %4.2f %5g %8.4f  %+7.3f %6.3f %6.3f  %+8.2f %7.2f   "
                "%5.2f %6.3f %6.3f %5.3f  %d/%d  %d/%d  %d/%d\n",
                c.name.c_str(), c.l1, c.l2, c.delayFs, pulse, c.ellipticity, c.peakPhotoelectrons,
                r.theoryOmegaDegPerPs, 100 * r.fitErrorMean, 100 * r.fitErrorAbsMean,
                100 * r.fitErrorAbsMax, 100 * r.reconErrorMean, 100 * r.reconErrorAbsMax,
                r.pullRms, r.fitSecondsMean, r.analysisCpuSecondsMean, r.chi2Mean,
                r.petalsCorrect, n, r.directionCorrect, n, r.withinTarget, n);
}

void printTable(const std::vector<MatrixCaseResult>& results, const MatrixTotals& t,
                const MatrixOptions& o) {
    std::printf("light-spring matrix: %zu cases × %d seeds (from %llu), %dx%d × %d frames, %s %d "
                "iterations, fit threads %d, default world%s\n",
                results.size(), o.seeds, static_cast<unsigned long long>(o.firstSeed),
                o.base.size, o.base.size, o.base.frames, o.base.algorithm.c_str(),
                o.base.iterations, o.base.fitThreads, o.base.ideal ? " (ideal)" : "");
    std::printf("%-13s %3s %3s %6s %8s %4s %5s %8s  %7s %6s %6s  %8s %7s   %5s %6s %6s %5s  %3s  "
                "%3s  %3s\n",
                "case", "l1", "l2", "δt fs", "τ ps/τ0", "ε", "e⁻", "Ω °/ps", "fit %", "|fit|",
                "max", "recon %", "|max|", "pull", "fit s", "cpu s", "χ²", "pet", "dir", "ok");
    for (const MatrixCaseResult& r : results) printRow(r);
    std::printf(
        "\ntargets: every shot model-fit and < 1 %%: %d/%d (max |error| %.3f %%); mean |error| "
        "at 2000 e⁻ %.3f %% (≤ 0.3 %%); δt = 0 max |Ω| %.4f °/ps (< 0.02); pull rms %.2f (≈ 1); "
        "petals %d/%d (reconstruction route's own count %d/%d), direction %d/%d; fit wall median %.3f s, max %.3f s, analysis CPU median "
        "%.3f s (target: fit ≤ 0.5 s wall on 2 quiet cores); reconstruction route mean |error| at "
        "2000 e⁻ %.2f %%\n",
        t.withinTarget, t.shots, 100 * t.fitErrorAbsMax, 100 * t.fitErrorAbsMean2000,
        t.stillOmegaAbsMax, t.pullRms, t.petalsCorrect, t.shots, t.reconPetalsCorrect, t.shots,
        t.directionCorrect, t.shots,
        t.fitSecondsMedian, t.fitSecondsMax, t.analysisCpuSecondsMedian,
        100 * t.reconErrorAbsMean2000);
}

int runMatrix(const MatrixCommandOptions& c) {
    MatrixOptions o = c.matrix;
    o.cases = splitNames(c.cases);
    auto progress = [&](const MatrixCaseResult& r, const MatrixShot& s) {
        if (c.quiet) return;
        std::fprintf(stderr,
                     "  %s seed %llu: %s fit %+.3f %% recon %+.2f %% pull %+.2f, %s, %.2f s\n",
                     r.spec.name.c_str(), static_cast<unsigned long long>(s.seed),
                     s.outcome.method.c_str(), 100 * s.fitRelativeError,
                     100 * s.outcome.reconRelativeError, s.pull, s.outcome.direction.c_str(),
                     s.outcome.fitSeconds);
    };
    auto results = runLightSpringMatrix(o, progress);
    if (!results) {
        std::cerr << "cup-bench lightspring-matrix: " << results.error().describe() << "\n";
        return results.error().code == ErrorCode::kInternal ? kExitFailure : kExitBadInput;
    }
    const MatrixTotals t = summarize(*results);
    if (c.json) {
        nlohmann::json cases = nlohmann::json::array();
        for (const MatrixCaseResult& r : *results) cases.push_back(caseJson(r));
        const nlohmann::json out = {
            {"cases", cases},
            {"seeds", o.seeds},
            {"first_seed", o.firstSeed},
            {"size", o.base.size},
            {"frames", o.base.frames},
            {"algorithm", o.base.algorithm},
            {"iterations", o.base.iterations},
            {"fit_threads", o.base.fitThreads},
            {"threads", omp_get_max_threads()},
            {"summary",
             {{"shots", t.shots},
              {"within_target", t.withinTarget},
              {"fit_error_abs_max", number(t.fitErrorAbsMax)},
              {"fit_error_abs_mean_2000", number(t.fitErrorAbsMean2000)},
              {"recon_error_abs_mean_2000", number(t.reconErrorAbsMean2000)},
              {"still_omega_abs_max_deg_per_ps", number(t.stillOmegaAbsMax)},
              {"pull_rms", number(t.pullRms)},
              {"petals_correct", t.petalsCorrect},
              {"recon_petals_correct", t.reconPetalsCorrect},
              {"direction_correct", t.directionCorrect},
              {"fit_seconds_median", number(t.fitSecondsMedian)},
              {"fit_seconds_max", t.fitSecondsMax},
              {"analysis_cpu_seconds_median", number(t.analysisCpuSecondsMedian)}}},
        };
        std::cout << out.dump() << "\n";
    } else {
        printTable(*results, t, o);
    }
    return kExitOk;
}

}  // namespace

void addLightSpringMatrixCommand(CLI::App& app, int* exitCode) {
    auto o = std::make_shared<MatrixCommandOptions>();
    CLI::App* cmd = app.add_subcommand(
        "lightspring-matrix",
        "The issue-3 accuracy matrix: every kind of light-spring shot over several seeds");
    cmd->add_option("--seeds", o->matrix.seeds, "seeds per case")->capture_default_str();
    cmd->add_option("--first-seed", o->matrix.firstSeed, "first world seed")
        ->capture_default_str();
    cmd->add_option("--cases", o->cases,
                    "comma-separated case names or groups (paper, odd-petals, unequal, reversed, "
                    "fast, pulse, elliptical, dim, still); default: all");
    cmd->add_option("--size", o->matrix.base.size, "frame height and width, pixels")
        ->capture_default_str();
    cmd->add_option("--frames", o->matrix.base.frames, "frames B")->capture_default_str();
    cmd->add_option("--algorithm", o->matrix.base.algorithm, "gap-tv | admm-tv")
        ->capture_default_str();
    cmd->add_option("--iterations", o->matrix.base.iterations, "solver iterations")
        ->capture_default_str();
    cmd->add_option("--fit-threads", o->matrix.base.fitThreads, "threads of each model fit")
        ->capture_default_str();
    cmd->add_flag("--quiet", o->quiet, "no progress line per shot on stderr");
    cmd->add_flag("--json", o->json, "print one JSON object");
    cmd->callback([o, exitCode] { *exitCode = runMatrix(*o); });
}

}  // namespace cup::bench
