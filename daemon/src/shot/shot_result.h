#pragma once
// The typed result of one shot (shot.acquire, a sweep's point, recon.run): what ShotPipeline
// returns, what shot.done carries and shot.get serves; its JSON (API.md's shot summary) is built
// here and nowhere else, and sweeps read Ω from the typed fields. Value types; thread-safe as
// values.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/shot_analysis.h>
#include <cup/daemon/lab.h>

namespace cup::daemon {

using Json = nlohmann::json;

struct ShotReconstructionSummary {
    std::string algorithm;
    int iterations = 0;
    double residual = 0;
    double seconds = 0, operatorSeconds = 0, denoiserSeconds = 0;
    std::size_t frames = 0, height = 0, width = 0;
    double frameIntervalPs = 0;
    bool calibratedMask = false;
    Json params;  // the parameters asked for (ReconstructionParams::toJson)
    // pnp-ffdnet only: its σ-scale and the shot noise it came from (NaN: not estimated).
    std::optional<double> sigmaScale;
    std::optional<double> relativeNoise;
};

struct ShotResult {
    std::string shotId;
    std::string time;
    std::string label;
    std::string jobId;
    std::optional<double> delayFs;
    std::optional<double> stagePositionUm;
    SourceState source;
    Json raw;  // the raw frame's statistics
    std::optional<ShotReconstructionSummary> reconstruction;
    std::optional<core::ShotAnalysis> analysis;
    // The pipeline's own warnings (calibrations missing, a timeout); the analysis adds its own.
    std::vector<std::string> warnings;
    std::optional<std::string> file;
    // A saved shot's reconstructions by recon.run, as shot.get lists them (none yet for a shot
    // just taken: then an empty list, so that shot.done and shot.get carry the same object).
    std::vector<Json> recons;
    // recon.run: the stored shot it started from (its summary has no stage position then).
    std::optional<Json> sourceShotFile;
    Json timings = Json::object();  // milliseconds per stage

    // The reported Ω and its standard error, deg/ps: none when not analysed or when neither
    // route measured it.
    std::optional<double> omegaDegPerPs() const;
    std::optional<double> omegaStderrDegPerPs() const;
};

Json toJson(const ShotResult& result);

}  // namespace cup::daemon
