// `cup-bench effects`: the trust policy's table (effects_matrix.h). Each instrument flaw at two
// magnitudes on the paper's cases: |error| of the fit's Ω, how many shots cupd trusted, and
// the warning that untrusted the others. Exits 1 if any trusted shot is more than 1 % off.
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
#include "effects_matrix.h"

namespace cup::bench {

namespace {

struct EffectsCommandOptions {
    EffectOptions effects;
    std::string cases = "paper-1,paper-2,paper-3,paper-4";
    std::string only;  // comma-separated effect keys
    bool json = false;
    bool quiet = false;
};

nlohmann::json rowJson(const EffectRow& r) {
    nlohmann::json shots = nlohmann::json::array();
    for (const EffectShot& s : r.shots) {
        shots.push_back({{"case", s.caseName},
                         {"seed", s.seed},
                         {"method", s.outcome.method},
                         {"trusted", s.trusted},
                         {"fit_relative_error", number(s.fitRelativeError)},
                         {"reduced_chi2", number(s.outcome.reducedChi2Roi)},
                         {"warnings", s.outcome.warnings}});
    }
    return {{"effect", r.level->effect},
            {"magnitude", r.level->magnitude},
            {"error_abs_mean", number(r.errorAbsMean)},
            {"error_abs_max", number(r.errorAbsMax)},
            {"trusted", r.trusted},
            {"shots_count", r.shots.size()},
            {"trusted_error_abs_max", number(r.trustedErrorAbsMax)},
            {"violation", r.violation},
            {"common_warning", commonUntrustedWarning(r)},
            {"shots", shots}};
}

void printTable(const std::vector<EffectRow>& rows, const EffectsCommandOptions& c) {
    const EffectOptions& o = c.effects;
    std::printf("instrument effects: %zu cases (%s) × %d seeds (from %llu), %dx%d × %d frames, "
                "%s %d iterations; |error| of the fit's Ω against theory\n",
                splitNames(c.cases).size(), c.cases.c_str(), o.seeds,
                static_cast<unsigned long long>(o.firstSeed), o.base.size, o.base.size,
                o.base.frames, o.base.algorithm.c_str(), o.base.iterations);
    std::printf("%-24s %-13s %8s %8s %9s %11s  %s\n", "effect", "magnitude", "|err| %", "max %",
                "trusted", "trusted max", "warning on the untrusted shots (most frequent)");
    for (const EffectRow& r : rows) {
        const std::string trusted =
            std::to_string(r.trusted) + "/" + std::to_string(r.shots.size());
        std::printf("%-24s %-13s %8.3f %8.3f %9s %10.3f%s  %s\n", r.level->effect.c_str(),
                    r.level->magnitude.c_str(), 100 * r.errorAbsMean, 100 * r.errorAbsMax,
                    trusted.c_str(), 100 * r.trustedErrorAbsMax, r.violation ? "!" : " ",
                    commonUntrustedWarning(r).c_str());
    }
}

int runCommand(const EffectsCommandOptions& c) {
    EffectOptions o = c.effects;
    o.cases = splitNames(c.cases);
    o.effects = splitNames(c.only);
    auto progress = [&](const EffectRow& r, const EffectShot& s) {
        if (c.quiet) return;
        std::fprintf(stderr, "  %s %s %s seed %llu: %s fit %+.3f %% χ² %.3f\n",
                     r.level->effect.c_str(), r.level->magnitude.c_str(), s.caseName.c_str(),
                     static_cast<unsigned long long>(s.seed), s.outcome.method.c_str(),
                     100 * s.fitRelativeError, s.outcome.reducedChi2Roi);
    };
    auto rows = runEffects(o, progress);
    if (!rows) {
        std::cerr << "cup-bench effects: " << rows.error().describe() << "\n";
        return rows.error().code == ErrorCode::kInternal ? kExitFailure : kExitBadInput;
    }
    bool violation = false;
    for (const EffectRow& r : *rows) violation = violation || r.violation;
    if (c.json) {
        nlohmann::json out = nlohmann::json::array();
        for (const EffectRow& r : *rows) out.push_back(rowJson(r));
        std::cout << nlohmann::json{{"rows", out}, {"seeds", o.seeds}, {"violation", violation}}
                         .dump()
                  << "\n";
    } else {
        printTable(*rows, c);
        std::printf("%s\n", violation ? "FAILED: a trusted shot is more than 1 % off (marked !)"
                                      : "every trusted shot within 1 %");
    }
    return violation ? kExitFailure : kExitOk;
}

}  // namespace

void addEffectsCommand(CLI::App& app, int* exitCode) {
    auto o = std::make_shared<EffectsCommandOptions>();
    CLI::App* cmd = app.add_subcommand(
        "effects",
        "What real instruments add (PHYSICS.md, \"Beyond the default world\"): each effect at "
        "two magnitudes; fails if a trusted shot is more than 1 % off");
    cmd->add_option("--seeds", o->effects.seeds, "seeds per case and magnitude")
        ->capture_default_str();
    cmd->add_option("--first-seed", o->effects.firstSeed, "first world seed")
        ->capture_default_str();
    cmd->add_option("--cases", o->cases, "comma-separated lightspring-matrix case names")
        ->capture_default_str();
    cmd->add_option("--effects", o->only,
                    "comma-separated effects (none, arm_ellipticity, background_gradient, "
                    "mcp_gain_nonuniformity, wavefront_curvature_rad, envelope); default: all");
    cmd->add_flag("--strongest", o->effects.strongestOnly, "only each effect's larger magnitude");
    cmd->add_option("--iterations", o->effects.base.iterations, "reconstruction iterations")
        ->capture_default_str();
    cmd->add_option("--fit-threads", o->effects.base.fitThreads, "threads of each model fit")
        ->capture_default_str();
    cmd->add_flag("--quiet", o->quiet, "no progress line per shot on stderr");
    cmd->add_flag("--json", o->json, "print one JSON object");
    cmd->callback([o, exitCode] { *exitCode = runCommand(*o); });
}

}  // namespace cup::bench
