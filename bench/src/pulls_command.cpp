// `cup-bench pulls`: the issue-17 check that the model fit's Ω standard error is honest (pulls.h):
// one line per shot on stderr, then the pull rms and mean, the error mean against the mean
// stderr, and a pass/fail line (or one JSON object). Exits 0 when the figures are within the
// limits, 1 when they are not, 2 on bad input.
#include <chrono>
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
#include "pulls.h"

namespace cup::bench {

namespace {

struct PullsCommandOptions {
    PullsOptions pulls;
    std::string cases = "paper-1";
    bool json = false;
    bool quiet = false;
};

nlohmann::json shotJson(const PullShot& p) {
    return {{"case", p.caseName},
            {"seed", p.seed},
            {"mask_seed", p.maskSeed},
            {"true_omega_deg_per_ps", p.trueOmegaDegPerPs},
            {"fit_omega_deg_per_ps", number(p.fitOmegaDegPerPs)},
            {"fit_omega_stderr_deg_per_ps", number(p.fitStderrDegPerPs)},
            {"error_deg_per_ps", number(p.errorDegPerPs)},
            {"pull", number(p.pull)},
            {"fit_trusted", p.fitTrusted},
            {"reduced_chi2", number(p.reducedChi2Roi)},
            {"seconds", p.seconds}};
}

void printSummary(const PullSummary& s, const PullsCommandOptions& c, double wallSeconds) {
    const PullsOptions& o = c.pulls;
    std::printf("pulls: %d shots of %s (world seeds %llu…, mask seed = world seed + %llu), "
                "%dx%d × %d frames, %s %d iterations, fit threads %d, wall %.0f s\n",
                s.shots, c.cases.c_str(), static_cast<unsigned long long>(o.firstSeed),
                static_cast<unsigned long long>(o.maskSeedOffset), o.base.size, o.base.size,
                o.base.frames, o.base.algorithm.c_str(), o.base.iterations, o.base.fitThreads,
                wallSeconds);
    std::printf("  pulls %d (untrusted fits among them %d)\n", s.pulls, s.untrusted);
    std::printf("  pull rms     %.3f   (limits [%.2f, %.2f]; its own spread ≈ %.3f)\n",
                s.pullRms, kPullRmsLow, kPullRmsHigh,
                s.pulls > 0 ? s.pullRms / std::sqrt(2.0 * s.pulls) : NAN);
    std::printf("  pull mean    %+.3f\n", s.pullMean);
    std::printf("  error mean   %+.5f °/ps (± %.5f), rms %.5f °/ps, relative mean %+.4f %%\n",
                s.errorMeanDegPerPs, s.errorMeanStderrDegPerPs, s.errorRmsDegPerPs,
                100 * s.relativeErrorMean);
    std::printf("  stderr mean  %.5f °/ps\n", s.stderrMeanDegPerPs);
    std::printf("  |error mean| / stderr mean  %.3f   (limit < %.3f)\n", s.errorMeanOverStderr,
                kErrorMeanOfStderr);
    std::printf("%s: pull rms %s, error mean %s%s\n", s.pass ? "PASS" : "FAIL",
                s.pullRmsWithin ? "within" : "outside", s.errorMeanWithin ? "within" : "outside",
                s.pulls == s.shots ? "" : ", some shots gave no pull");
}

int runPullsCommand(PullsCommandOptions c) {
    c.pulls.cases = splitNames(c.cases);
    auto progress = [&](const PullShot& p) {
        if (c.quiet) return;
        std::fprintf(stderr, "  %s seed %llu mask %llu: Ω %.5f true %.5f stderr %.5f pull %+.2f "
                     "χ² %.3f%s, %.1f s\n",
                     p.caseName.c_str(), static_cast<unsigned long long>(p.seed),
                     static_cast<unsigned long long>(p.maskSeed), p.fitOmegaDegPerPs,
                     p.trueOmegaDegPerPs, p.fitStderrDegPerPs, p.pull, p.reducedChi2Roi,
                     p.fitTrusted ? "" : " (untrusted)", p.seconds);
    };
    const auto begun = std::chrono::steady_clock::now();
    auto shots = runPulls(c.pulls, progress);
    if (!shots) {
        std::cerr << "cup-bench pulls: " << shots.error().describe() << "\n";
        return shots.error().code == ErrorCode::kInternal ? kExitFailure : kExitBadInput;
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - begun).count();
    const PullSummary s = summarizePulls(*shots);
    if (c.json) {
        nlohmann::json list = nlohmann::json::array();
        for (const PullShot& p : *shots) list.push_back(shotJson(p));
        const nlohmann::json out = {
            {"cases", c.cases},
            {"seeds", c.pulls.seeds},
            {"first_seed", c.pulls.firstSeed},
            {"mask_seed_offset", c.pulls.maskSeedOffset},
            {"size", c.pulls.base.size},
            {"frames", c.pulls.base.frames},
            {"algorithm", c.pulls.base.algorithm},
            {"iterations", c.pulls.base.iterations},
            {"fit_threads", c.pulls.base.fitThreads},
            {"wall_seconds", wall},
            {"summary",
             {{"shots", s.shots},
              {"pulls", s.pulls},
              {"untrusted", s.untrusted},
              {"pull_rms", number(s.pullRms)},
              {"pull_mean", number(s.pullMean)},
              {"error_mean_deg_per_ps", number(s.errorMeanDegPerPs)},
              {"error_mean_stderr_deg_per_ps", number(s.errorMeanStderrDegPerPs)},
              {"error_rms_deg_per_ps", number(s.errorRmsDegPerPs)},
              {"stderr_mean_deg_per_ps", number(s.stderrMeanDegPerPs)},
              {"error_mean_over_stderr", number(s.errorMeanOverStderr)},
              {"relative_error_mean", number(s.relativeErrorMean)},
              {"pull_rms_within", s.pullRmsWithin},
              {"error_mean_within", s.errorMeanWithin},
              {"pass", s.pass}}},
            {"shots", list},
        };
        std::cout << out.dump() << "\n";
    } else {
        printSummary(s, c, wall);
    }
    return s.pass ? kExitOk : kExitFailure;
}

}  // namespace

void addPullsCommand(CLI::App& app, int* exitCode) {
    auto o = std::make_shared<PullsCommandOptions>();
    CLI::App* cmd = app.add_subcommand(
        "pulls",
        "Whether the model fit's Ω stderr is honest: pulls over many seeds and DMD masks");
    cmd->add_option("--seeds", o->pulls.seeds, "shots, each with its own world seed and mask")
        ->capture_default_str();
    cmd->add_option("--first-seed", o->pulls.firstSeed, "first world seed")->capture_default_str();
    cmd->add_option("--mask-seed-offset", o->pulls.maskSeedOffset,
                    "a shot's DMD mask seed is its world seed plus this")
        ->capture_default_str();
    cmd->add_option("--cases", o->cases,
                    "comma-separated moving matrix cases or groups, taken in turn")
        ->capture_default_str();
    cmd->add_option("--size", o->pulls.base.size, "frame height and width, pixels")
        ->capture_default_str();
    cmd->add_option("--frames", o->pulls.base.frames, "frames B")->capture_default_str();
    cmd->add_option("--algorithm", o->pulls.base.algorithm, "gap-tv | admm-tv")
        ->capture_default_str();
    cmd->add_option("--iterations", o->pulls.base.iterations,
                    "solver iterations (the reconstruction starts the fit)")
        ->capture_default_str();
    cmd->add_option("--fit-threads", o->pulls.base.fitThreads, "threads of each model fit")
        ->capture_default_str();
    cmd->add_flag("--quiet", o->quiet, "no line per shot on stderr");
    cmd->add_flag("--json", o->json, "print one JSON object");
    cmd->callback([o, exitCode] { *exitCode = runPullsCommand(*o); });
}

}  // namespace cup::bench
