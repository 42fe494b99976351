#pragma once
// One shot end to end (API.md shot.acquire; ARCHITECTURE.md "Data flow of one shot"): stage →
// DMD check → streak → arm → trigger → read → dark-subtract → reconstruct with the calibrated
// mask → analyse (both routes; the model fit is reported) → save → shot.done, with timings per
// stage and shot.progress events (throttled to ≤ 10/s). recon.run re-reconstructs a stored raw
// frame. Runs on the job runner's thread.

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/daemon/calibration_store.h>
#include <cup/daemon/config.h>
#include <cup/daemon/event_bus.h>
#include <cup/daemon/jobs.h>
#include <cup/daemon/lab.h>
#include <cup/daemon/shot_store.h>
#include <cup/proto/method_table.h>

#include <cup/core/denoiser.h>

#include "acquisition.h"
#include "shot_result.h"

namespace cup::daemon {

namespace pictures {
class PictureService;
}

struct ReconstructionParams {
    std::string algorithm = "admm-tv";
    int iterations = 60;
    std::optional<double> rho;
    std::optional<double> lambda;
    std::optional<double> tvWeight;
    Json toJson() const;
};

struct ShotParams {
    std::optional<double> delayFs;
    bool reconstruct = true;
    bool analyze = true;
    bool save = true;
    ReconstructionParams reconstruction;
    std::string label;
    double timeoutS = 120;
};

// From validated shot.acquire / recon.run params; checks algorithm names and limits.
Expected<ShotParams> readShotParams(const proto::Params& params, int maxIterations);

class ShotPipeline {
public:
    ShotPipeline(Lab& lab, Acquisition& acquisition, CalibrationStore& calibrations,
                 ShotStore* store, EventBus& bus, const DaemonConfig& config);

    // The shot, announced with shot.started … shot.done or shot.failed (the last once the job
    // runner is free of the job, JobContext::afterJob).
    Expected<ShotResult> acquire(const ShotParams& params, JobContext& job);
    // recon.run: a stored raw frame reconstructed and analysed again (the caller announces
    // recon.done).
    Expected<ShotResult> reconstructStored(const std::string& shotId, const ShotParams& params,
                                           JobContext& job);
    // Where saved shots' pictures are drawn (none: not drawn until shot.data asks).
    void setPictures(pictures::PictureService* pictures) { pictures_ = pictures; }

private:
    struct Outcome;
    Expected<ShotResult> takeShot(const ShotParams& params, JobContext& job);
    // The shot's processing (core::processShot) with the lab's calibrations.
    Status reconstructAndAnalyze(Outcome& shot, const ShotParams& params, JobContext& job);
    Expected<std::shared_ptr<core::Denoiser>> learnedDenoiser();
    // A shot that failed after its readout: on a timeout its raw frame and calibrations are
    // saved; the error carries data.shot_id (and data.file when saved).
    Error keepMeasurement(Outcome& shot, const ShotParams& params, Error why, JobContext& job);
    // What shot.done carries and the shot file stores, built in one place for every path.
    ShotResult resultOf(const Outcome& shot, const JobContext& job) const;
    ShotRecord recordOf(const Outcome& shot, const Json& summary, const ShotParams& params) const;

    Lab& lab_;
    Acquisition& acquisition_;
    CalibrationStore& calibrations_;
    ShotStore* store_;
    EventBus& bus_;
    const DaemonConfig& config_;
    pictures::PictureService* pictures_ = nullptr;
    std::shared_ptr<core::Denoiser> cnn_;  // pnp-ffdnet's network, loaded at its first use
};

}  // namespace cup::daemon
