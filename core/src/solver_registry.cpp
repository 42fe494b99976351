// The explicit registry of solvers by name (no static self-registration).
#include <cup/core/cnn_denoiser.h>
#include <cup/core/joint_tv_denoiser.h>
#include <cup/core/solver.h>
#include <cup/core/tv_denoiser.h>
#include <cup/core/view_cycling_denoiser.h>

#include <algorithm>

#include "admm_solver.h"
#include "gap_solver.h"

namespace cup::core {

namespace {

std::unique_ptr<Denoiser> makeTv(const SolverParams& params) {
    TvOptions options;
    options.iterations = params.tvIterations;
    options.mode = params.tv3d ? TvMode::kVolume3D : TvMode::kPerFrame2D;
    return std::make_unique<TvDenoiser>(options);
}

// PnP-SCI's FFDNet schedule (σ = 50, 25, 12, 6 on the 0–255 scale, a quarter of the
// iterations each), in the [0, 1] units the model was trained in, times `scale`.
std::vector<double> ffdnetSchedule(int iterations, double scale) {
    constexpr double kLevels[] = {50.0 / 255, 25.0 / 255, 12.0 / 255, 6.0 / 255};
    std::vector<double> schedule(static_cast<std::size_t>(iterations));
    for (int k = 0; k < iterations; ++k) {
        schedule[static_cast<std::size_t>(k)] = scale * kLevels[k * 4 / iterations];
    }
    return schedule;
}

// How many iterations at the end of the solve share the last iteration's strength.
int finalStageIterations(const SolverParams& params) {
    const int last = params.iterations - 1;
    int k = last;
    while (k > 0 && params.strengthAt(k - 1) == params.strengthAt(last)) --k;
    return last - k + 1;
}

}  // namespace

std::vector<std::string> solverNames() {
    return {"gap-tv", "admm-tv", "pnp-gap", "pnp-admm", "pnp-ffdnet"};
}

Expected<std::unique_ptr<Solver>> makeSolver(const std::string& name, const SolverParams& params,
                                             std::unique_ptr<Denoiser> denoiser) {
    CUP_TRY(params.validate());
    std::unique_ptr<Solver> solver;
    if (name == "gap-tv") {
        solver = std::make_unique<GapSolver>(name, params, makeTv(params));
    } else if (name == "admm-tv") {
        // TV at a constant weight: the σ schedule is PnP's business.
        SolverParams constant = params;
        constant.sigmaSchedule.clear();
        solver = std::make_unique<AdmmSolver>(name, constant, makeTv(params));
    } else if (name == "pnp-gap") {
        solver = std::make_unique<GapSolver>(name, params,
                                             denoiser ? std::move(denoiser) : makeTv(params));
    } else if (name == "pnp-admm") {
        solver = std::make_unique<AdmmSolver>(name, params,
                                              denoiser ? std::move(denoiser) : makeTv(params));
    } else if (name == "pnp-ffdnet") {
        // The paper's ADMM-FFDNet: a missing model is an Error here, the TV solvers unaffected.
        if (!denoiser) {
            auto cnn = CnnDenoiser::load();
            if (!cnn) return fail(std::move(cnn).error());
            denoiser = std::move(*cnn);
        }
        SolverParams scheduled = params;
        if (scheduled.sigmaSchedule.empty()) {
            scheduled.sigmaSchedule = ffdnetSchedule(params.iterations, params.sigmaScale);
        }
        if (params.cycleViews) {
            denoiser = std::make_unique<ViewCyclingDenoiser>(std::move(denoiser));
            // The last estimate carries one view's artefacts; the mean over a cycle of views
            // at the final σ carries all eight, averaged (the ensemble's last step, for free).
            scheduled.averageLast = std::min(kDihedralViews, finalStageIterations(scheduled));
        }
        if (params.jointTv > 0) {
            denoiser = std::make_unique<JointTvDenoiser>(std::move(denoiser), params.jointTv,
                                                         params.tvIterations);
        }
        solver = std::make_unique<AdmmSolver>(name, scheduled, std::move(denoiser));
    } else {
        std::string names;
        for (const auto& n : solverNames()) names += (names.empty() ? "" : ", ") + n;
        return Error::invalidParams("algorithm", "one of " + names, name,
                                    "unknown algorithm '" + name + "': use one of " + names);
    }
    return solver;
}

}  // namespace cup::core
