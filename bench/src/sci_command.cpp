// `cup-bench sci`: the public grayscale video-SCI benchmark (CACTI scenes), reconstructed
// with the reference code's settings so that PSNR, SSIM and time compare with
// shared/tools/sci_gaptv_reference.py run beside it.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/bench/sci_dataset.h>
#include <cup/core/metrics.h>
#include <cup/core/sci_operator.h>
#include <cup/core/solver.h>

#include "commands.h"

namespace cup::bench {

namespace {

constexpr int kMaxIterations = 100000;
constexpr int kMaxTvIterations = 10000;
// The data is divided by 255, so its peak (PSNR) and range (SSIM) are 1.
constexpr double kDataRange = 1.0;

struct SciOptions {
    std::string dataDir = "../shared/data/sci-benchmark";
    std::string scene;
    std::string file;  // a .mat in the benchmark's layout instead of a named scene
    std::string algorithm = "gap-tv";
    int iterations = 40;
    int snapshots = 0;  // read only when given on the command line
    bool snapshotsGiven = false;
    double tvWeight = 0.3;
    int tvIterations = 5;
    double sigmaScale = 1.0;  // pnp-ffdnet's schedule scale: natural video keeps 1
    bool cycleViews = true;   // pnp-ffdnet's dihedral view cycling
    // pnp-ffdnet's 3-D TV step after each CNN call, × σ (SolverParams::jointTv). Natural video
    // gains from it; 0.1 was chosen on clips of Debian's videos, not on the benchmark
    // (scripts/sci_validation_clips.py, README "Learned denoiser").
    double jointTv = 0.1;
    bool json = false;
};

int reportBadInput(const Error& error) {
    std::cerr << "cup-bench sci: " << error.describe() << "\n";
    return kExitBadInput;
}

int reportFailure(const std::string& what, const Error& error) {
    std::cerr << "cup-bench sci: " << what << ": " << error.describe() << "\n";
    return kExitFailure;
}

std::string joined(const std::vector<std::string>& names) {
    std::string text;
    for (const std::string& name : names) text += (text.empty() ? "" : "|") + name;
    return text;
}

Status checkOptions(const SciOptions& o) {
    // Both at once CLI11 refuses (--file excludes --scene).
    if (o.scene.empty() && o.file.empty()) {
        return Error::invalidParams("scene", "a --scene or a --file", "neither");
    }
    if (!o.scene.empty() && findSciScene(o.scene) == nullptr) {
        return Error::invalidParams("scene", "one of " + sciSceneNames(), o.scene);
    }
    const std::vector<std::string> algorithms = core::solverNames();
    if (std::find(algorithms.begin(), algorithms.end(), o.algorithm) == algorithms.end()) {
        return Error::invalidParams("algorithm", "one of " + joined(algorithms), o.algorithm);
    }
    if (o.iterations < 1 || o.iterations > kMaxIterations) {
        return Error::invalidParams("iterations",
                                    "1 to " + std::to_string(kMaxIterations) + " iterations",
                                    static_cast<std::int64_t>(o.iterations));
    }
    if (o.snapshotsGiven && o.snapshots < 1) {
        return Error::invalidParams("snapshots", "at least 1 snapshot",
                                    static_cast<std::int64_t>(o.snapshots));
    }
    if (!std::isfinite(o.tvWeight) || o.tvWeight <= 0.0) {
        return Error::invalidParams("tv_weight", "a finite weight > 0", o.tvWeight);
    }
    if (o.tvIterations < 1 || o.tvIterations > kMaxTvIterations) {
        return Error::invalidParams("tv_iterations",
                                    "1 to " + std::to_string(kMaxTvIterations) + " iterations",
                                    static_cast<std::int64_t>(o.tvIterations));
    }
    if (o.scene.empty()) return ok();  // --file: CLI11 checked that it exists
    std::error_code ec;
    if (!std::filesystem::is_directory(o.dataDir, ec)) {
        return Error::invalidParams("data", "a directory holding the benchmark's .mat files",
                                    o.dataDir + " (no such directory)");
    }
    return ok();
}

Expected<core::SolverParams> solverParams(const SciOptions& o) {
    core::SolverParams params;
    CUP_TRY(params.set("iterations", o.iterations));
    CUP_TRY(params.set("tv_weight", o.tvWeight));
    CUP_TRY(params.set("tv_iterations", o.tvIterations));
    CUP_TRY(params.set("sigma_scale", o.sigmaScale));
    CUP_TRY(params.set("joint_tv", o.jointTv));
    params.cycleViews = o.cycleViews;
    // The reference's settings: accelerated GAP from x0 = Aᵀy on data / 255, not rescaled,
    // never clamped (clamping at 0 costs 7 dB after 5 iterations on runner).
    params.accelerate = true;
    params.normalize = false;
    params.nonnegative = false;
    params.init = core::InitialEstimate::kAdjoint;
    CUP_TRY(params.validate());
    return params;
}

// The first `frames` frames of `cube`.
core::Cube leadingFrames(const core::Cube& cube, std::size_t frames) {
    core::Cube out(frames, cube.height(), cube.width());
    std::memcpy(out.data(), cube.data(), out.size() * sizeof(float));
    return out;
}

int runSci(const SciOptions& o) {
    if (auto s = checkOptions(o); !s) return reportBadInput(s.error());
    std::filesystem::path file = o.file;
    std::string sceneName = file.stem().string();
    std::size_t defaultSnapshots = 0;  // all of a file's
    if (!o.scene.empty()) {
        const SciSceneInfo& scene = *findSciScene(o.scene);
        file = std::filesystem::path(o.dataDir) / scene.fileName;
        sceneName = o.scene;
        defaultSnapshots = scene.defaultSnapshots;
    }
    auto dataset = loadSciDataset(file);
    if (!dataset) return reportBadInput(dataset.error());

    const std::size_t available = dataset->snapshots();
    std::size_t snapshots = defaultSnapshots == 0 ? available : defaultSnapshots;
    if (o.snapshotsGiven) {
        if (static_cast<std::size_t>(o.snapshots) > available) {
            return reportBadInput(Error::invalidParams("snapshots",
                                                       "1 to " + std::to_string(available) +
                                                           " (the snapshots in " +
                                                           file.filename().string() + ")",
                                                       static_cast<std::int64_t>(o.snapshots)));
        }
        snapshots = static_cast<std::size_t>(o.snapshots);
    }
    snapshots = std::min(snapshots, available);

    auto op = core::SciOperator::create(dataset->masks);
    if (!op) return reportBadInput(op.error());
    auto params = solverParams(o);
    if (!params) return reportBadInput(params.error());
    auto solver = core::makeSolver(o.algorithm, *params);
    if (!solver) return reportBadInput(solver.error());

    const std::size_t ratio = dataset->compressionRatio();
    core::Cube reconstruction(snapshots * ratio, dataset->masks.height(), dataset->masks.width());
    double seconds = 0.0;
    int iterationsDone = 0;
    for (std::size_t k = 0; k < snapshots; ++k) {
        const core::Image y = dataset->measurement(k);
        core::Cube x;
        const auto start = std::chrono::steady_clock::now();
        auto report = (*solver)->solve(*op, y, x);
        seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (!report) {
            return reportFailure("reconstruction of snapshot " + std::to_string(k) + " failed",
                                 report.error());
        }
        if (report->status != core::SolveStatus::kCompleted) {
            std::cerr << "cup-bench sci: reconstruction of snapshot " << k
                      << " stopped: " << core::toString(report->status) << " after "
                      << report->iterations << " iterations\n";
            return kExitFailure;
        }
        iterationsDone = report->iterations;
        std::memcpy(reconstruction.frame(k * ratio), x.data(), x.size() * sizeof(float));
    }

    const core::Cube truth = leadingFrames(dataset->truth, snapshots * ratio);
    auto psnr = core::meanFramePsnr(truth, reconstruction, kDataRange);
    if (!psnr) return reportFailure("PSNR", psnr.error());
    auto ssim = core::meanFrameSsim(truth, reconstruction, kDataRange);
    if (!ssim) return reportFailure("SSIM", ssim.error());

    const double perSnapshot = seconds / static_cast<double>(snapshots);
    if (o.json) {
        const nlohmann::json out = {
            {"scene", sceneName},
            {"algorithm", o.algorithm},
            {"psnr_db", *psnr},  // +inf (a perfect reconstruction) prints as null
            {"ssim", *ssim},
            {"seconds", seconds},
            {"seconds_per_snapshot", perSnapshot},
            {"iterations", iterationsDone},
            {"snapshots", snapshots},
            {"compression_ratio", ratio},
            {"tv_weight", o.tvWeight},
            {"tv_iterations", o.tvIterations},
            {"sigma_scale", o.sigmaScale},
            {"cycle_views", o.cycleViews},
            {"joint_tv", o.algorithm == "pnp-ffdnet" ? o.jointTv : 0.0},
            {"threads", omp_get_max_threads()},
        };
        std::cout << out.dump() << "\n";
    } else {
        std::printf(
            "%s: %s, %zu snapshot(s) of %zu frames, %d iterations: PSNR %.2f dB, SSIM %.4f, "
            "%.3f s (%.3f s per snapshot), %d threads\n",
            sceneName.c_str(), o.algorithm.c_str(), snapshots, ratio, iterationsDone, *psnr, *ssim,
            seconds, perSnapshot, omp_get_max_threads());
    }
    return kExitOk;
}

}  // namespace

void addSciCommand(CLI::App& app, int* exitCode) {
    auto o = std::make_shared<SciOptions>();
    CLI::App* cmd = app.add_subcommand(
        "sci", "Reconstruct a public video-SCI benchmark scene (CACTI, 8 masks per snapshot)");
    cmd->add_option("--data", o->dataDir, "folder with the scenes' .mat files")
        ->capture_default_str();
    CLI::Option* scene = cmd->add_option("--scene", o->scene, sciSceneNames());
    cmd->add_option("--file", o->file,
                    "a .mat in the benchmark's layout (mask, meas, orig) instead of --scene; "
                    "all its snapshots unless --snapshots")
        ->check(CLI::ExistingFile)
        ->excludes(scene);
    cmd->add_option("--algorithm", o->algorithm, joined(core::solverNames()))
        ->capture_default_str();
    cmd->add_option("--iterations", o->iterations, "solver iterations per snapshot")
        ->capture_default_str();
    CLI::Option* snapshots = cmd->add_option(
        "--snapshots", o->snapshots, "snapshots to reconstruct (default: traffic all, others 1)");
    cmd->add_option("--tv-weight", o->tvWeight, "TV weight (data / 255)")->capture_default_str();
    cmd->add_option("--tv-iterations", o->tvIterations, "Chambolle iterations per call")
        ->capture_default_str();
    cmd->add_option("--sigma-scale", o->sigmaScale,
                    "pnp-ffdnet: multiplies the σ schedule 50/25/12/6 (of 255)")
        ->capture_default_str();
    cmd->add_flag("!--no-cycle-views", o->cycleViews,
                  "pnp-ffdnet: every call in the same view (the baseline of view cycling)");
    cmd->add_option("--joint-tv", o->jointTv,
                    "pnp-ffdnet: 3-D TV after each CNN call, weight × σ (0: the CNN alone)")
        ->capture_default_str();
    cmd->add_flag("--json", o->json, "print one JSON object");
    cmd->callback([o, snapshots, exitCode] {
        o->snapshotsGiven = snapshots->count() > 0;
        *exitCode = runSci(*o);
    });
}

}  // namespace cup::bench
