#include "shot_pipeline.h"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include <spdlog/spdlog.h>

#include <cup/core/calibration.h>
#include <cup/core/cnn_denoiser.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/shot_processing.h>
#include <cup/core/units.h>
#include <cup/daemon/app.h>
#include <cup/proto/json_read.h>
#include <cup/proto/jsonrpc.h>

#include "../pictures/picture_service.h"

namespace cup::daemon {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

Json rawStats(const core::RawFrame& raw) {
    std::uint16_t lo = 65535, hi = 0;
    double sum = 0;
    std::size_t saturated = 0;
    for (std::uint16_t v : raw.pixels) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        sum += v;
        saturated += v == 65535 ? 1 : 0;
    }
    const double n = raw.pixels.empty() ? 1.0 : static_cast<double>(raw.pixels.size());
    return {{"shape", {raw.height, raw.width}},
            {"min", raw.pixels.empty() ? 0 : lo},
            {"max", hi},
            {"mean", sum / n},
            {"saturated_pixels", saturated}};
}

// NaN and infinities are not JSON: report them as null.
Json number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Error timedOut(const std::string& stage, double limitS) {
    Error e{ErrorCode::kTimeout,
            "the shot passed its timeout_s (" + Json(limitS).dump() + " s) during " + stage +
                "; raise timeout_s or reduce iterations",
            {}};
    e.data["stage"] = stage;
    e.data["timeout_s"] = limitS;
    return e;
}

}  // namespace

Json ReconstructionParams::toJson() const {
    Json j{{"algorithm", algorithm}, {"iterations", iterations}};
    if (rho) j["rho"] = *rho;
    if (lambda) j["lambda"] = *lambda;
    if (tvWeight) j["tv_weight"] = *tvWeight;
    return j;
}

namespace {

// One optional member of the shot's params, of one type. The method table has checked the
// params of a call already; a sweep record read back from disk has been checked by nothing, so
// the types are checked here once more, with an error that names the field.
template <typename T>
Status readOptional(const Json& raw, const char* key, std::optional<T>& out) {
    const Json* m = proto::member(raw, key);
    if (m == nullptr) return ok();
    if constexpr (std::is_same_v<T, bool>) {
        if (!m->is_boolean()) return Error::invalidParams(key, "true or false", proto::toText(*m));
        out = m->get<bool>();
    } else if constexpr (std::is_same_v<T, std::string>) {
        if (!m->is_string()) return Error::invalidParams(key, "a string", proto::toText(*m));
        out = m->get<std::string>();
    } else if constexpr (std::is_same_v<T, int>) {
        auto v = proto::integerAt(raw, key, 1, 100000);
        if (!v) return Error::invalidParams(key, "an integer from 1 to 100000", proto::toText(*m));
        out = static_cast<int>(*v);
    } else {
        auto v = proto::numberAt(raw, key);
        if (!v || !std::isfinite(*v)) return Error::invalidParams(key, "a number", proto::toText(*m));
        out = *v;
    }
    return ok();
}

template <typename T>
Status readInto(const Json& raw, const char* key, T& out) {
    std::optional<T> v;
    CUP_TRY(readOptional(raw, key, v));
    if (v) out = std::move(*v);
    return ok();
}

}  // namespace

Expected<ShotParams> readShotParams(const proto::Params& p, int maxIterations) {
    const Json& raw = p.raw();
    if (!raw.is_object()) return Error::invalidParams("params", "an object", proto::toText(raw));
    ShotParams s;
    CUP_TRY(readOptional(raw, "delay_fs", s.delayFs));
    CUP_TRY(readInto(raw, "reconstruct", s.reconstruct));
    CUP_TRY(readInto(raw, "analyze", s.analyze));
    CUP_TRY(readInto(raw, "save", s.save));
    CUP_TRY(readInto(raw, "label", s.label));
    CUP_TRY(readInto(raw, "timeout_s", s.timeoutS));
    if (!(s.timeoutS > 0)) return Error::invalidParams("timeout_s", "a number > 0", s.timeoutS);
    auto& r = s.reconstruction;
    // pnp-ffdnet: the registry loads the model; a missing one fails the shot with its error.
    CUP_TRY(readInto(raw, "algorithm", r.algorithm));
    CUP_TRY(readInto(raw, "iterations", r.iterations));
    if (r.iterations > maxIterations) {
        return Error::limitExceeded("iterations", maxIterations, r.iterations,
                                    "iterations " + std::to_string(r.iterations) +
                                        " exceeds limits.max_iterations (" +
                                        std::to_string(maxIterations) + ")");
    }
    CUP_TRY(readOptional(raw, "rho", r.rho));
    CUP_TRY(readOptional(raw, "lambda", r.lambda));
    CUP_TRY(readOptional(raw, "tv_weight", r.tvWeight));
    if (s.analyze && !s.reconstruct) {
        // The model fit starts from the reconstruction route; without it there is no start.
        return Error::invalidParams("analyze", "false when reconstruct is false", true,
                                    "analysis needs a reconstruction to start from: set "
                                    "reconstruct true or analyze false");
    }
    return s;
}

struct ShotPipeline::Outcome {
    std::string shotId;
    std::string time;
    std::string label;
    std::optional<double> delayFs;
    std::optional<double> stagePositionUm;
    SourceState source;
    core::RawFrame raw;
    core::Image measurement;
    std::vector<std::uint8_t> nominalMask;
    core::Image maskUsed;
    bool calibratedMask = false;
    std::optional<core::Image> dark;
    std::optional<core::Cube> cube;
    std::optional<ShotReconstructionSummary> reconstruction;
    std::optional<core::ShotAnalysis> analysis;
    std::optional<ShotTimeAxis> timeAxis;
    std::vector<double> timesPs, anglesDeg;
    std::vector<std::string> warnings;
    Json timings = Json::object();
    double frameIntervalS = 0;
    Json deviceSettings = Json::object();
    Clock::time_point deadline = Clock::time_point::max();  // the shot's timeout_s
    double timeoutS = 0;
};

ShotPipeline::ShotPipeline(Lab& lab, Acquisition& acquisition, CalibrationStore& calibrations,
                           ShotStore* store, EventBus& bus, const DaemonConfig& config)
    : lab_(lab), acquisition_(acquisition), calibrations_(calibrations), store_(store), bus_(bus),
      config_(config) {}

Expected<std::shared_ptr<core::Denoiser>> ShotPipeline::learnedDenoiser() {
    // Loaded on the job thread the first time a shot asks for pnp-ffdnet, then kept: reading
    // and compiling the network per shot cost more than some reconstructions.
    if (!cnn_) {
        auto loaded = core::CnnDenoiser::load();
        if (!loaded) return fail(std::move(loaded).error());
        cnn_ = std::shared_ptr<core::Denoiser>(std::move(*loaded));
    }
    return cnn_;
}

Status ShotPipeline::reconstructAndAnalyze(Outcome& shot, const ShotParams& params,
                                           JobContext& job) {
    const CupGeometry& g = lab_.geometry();
    if (!params.reconstruct) return ok();
    const auto& r = params.reconstruction;
    core::ShotProcessingInput in;
    in.measurement = &shot.measurement;
    in.calibrations.mask = &shot.maskUsed;
    // The camera's noise model, as the fit uses it: measured (calibrate.gain) at this MCP gain,
    // else the config's nominal values.
    in.calibrations.noise = {g.gainAduPerE, g.excessNoiseFactor, g.readNoiseE};
    if (const auto gain = calibrations_.gainFor(acquisition_.operateSettings().mcpGain)) {
        in.calibrations.noise = gain->noise();
    } else {
        shot.warnings.push_back(calibrations_.gain()
                                    ? "gain calibration stale (another MCP gain): nominal sensor "
                                      "noise used (run calibrate.gain)"
                                    : "no gain calibration: nominal sensor noise used (run "
                                      "calibrate.gain)");
    }
    if (auto psf = calibrations_.psf()) in.calibrations.psfSigmaPx = psf->psf.sigmaPx;
    if (shot.dark) {
        in.calibrations.darkPeakAdu = *std::max_element(shot.dark->data(), shot.dark->data() + shot.dark->size());
    }
    in.source = shot.source.core();
    in.commandedDelay = units::fsToSeconds(shot.delayFs.value_or(0.0));
    in.frames = g.frames;
    in.shearPixelsPerFrame = g.shearPixelsPerFrame;
    in.frameInterval = shot.frameIntervalS;
    const double window = shot.frameIntervalS * static_cast<double>(g.frames);
    // The time axis measured at this shot's time range, else the nominal sweep (whose error
    // biases Ω and shows in no stderr).
    const auto sweep = calibrations_.sweepFor(window);
    ShotTimeAxis timeAxis;
    timeAxis.windowSeconds = window;
    if (sweep) {
        in.timeAxis = sweep->measured.axis;
        timeAxis.calibrated = true;
        timeAxis.calibratedAt = sweep->time;
        timeAxis.axis = sweep->measured.axis;
    } else {
        timeAxis.axis = core::TimeAxis::nominal(g.frames, g.shearPixelsPerFrame, shot.frameIntervalS);
        if (params.analyze) {
            shot.warnings.push_back(calibrations_.sweep()
                                        ? "sweep calibration stale (another time range): nominal time "
                                          "axis used (run calibrate.sweep)"
                                        : "no sweep calibration: nominal time axis used, Ω carries the "
                                          "sweep speed's unknown error (run calibrate.sweep)");
        }
    }
    in.reconstruct = true;
    in.analyze = params.analyze;
    in.reconstruction.algorithm = r.algorithm;
    core::SolverParams& solverParams = in.reconstruction.params;
    CUP_TRY(solverParams.set("iterations", r.iterations));
    CUP_TRY(solverParams.set("tv_weight", r.tvWeight.value_or(0.05)));
    if (r.rho) CUP_TRY(solverParams.set("rho", *r.rho));
    if (r.lambda) CUP_TRY(solverParams.set("lambda", *r.lambda));
    if (r.algorithm == "pnp-ffdnet") {
        auto cnn = learnedDenoiser();
        if (!cnn) return fail(std::move(cnn).error());
        in.reconstruction.denoiser = *cnn;
    }

    core::SolveControl control;
    control.stop = job.stop;
    control.deadline = shot.deadline;
    auto lastEvent = Clock::now() - std::chrono::seconds(1);
    control.progress = [&](const core::Progress& p) {
        Json data{{"shot_id", shot.shotId},
                  {"job_id", job.id},
                  {"stage", "reconstruct"},
                  {"iteration", p.iteration},
                  {"total", p.total},
                  {"residual", number(p.residual)}};
        job.progress(data);
        // ≤ 10 events/s, and always the last iteration.
        if (Clock::now() - lastEvent >= std::chrono::milliseconds(100) || p.iteration == p.total) {
            lastEvent = Clock::now();
            bus_.publish("shot.progress", std::move(data));
        }
    };
    in.analysisBegins = [&] {
        bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "analyze"}});
    };
    auto processed = core::processShot(in, control);
    if (!processed) return fail(std::move(processed).error());
    core::ShotProcessing& done = *processed;
    shot.warnings.insert(shot.warnings.end(), done.warnings.begin(), done.warnings.end());
    if (done.interrupted == core::SolveStatus::kCancelled) {
        Error e{ErrorCode::kAborted,
                "shot " + shot.shotId + " was cancelled during reconstruction (iteration " +
                    std::to_string(done.interruptedAtIteration) + ")",
                {}};
        e.data["shot_id"] = shot.shotId;
        return e;
    }
    if (done.interrupted == core::SolveStatus::kTimedOut) {
        return timedOut("the reconstruction (iteration " + std::to_string(done.interruptedAtIteration) + ")",
                        shot.timeoutS);
    }
    if (done.analysisTimedOut) return timedOut("the analysis", shot.timeoutS);
    shot.timings["reconstruct"] = done.reconstructSeconds * 1e3;
    core::ShotReconstruction& rec = *done.reconstruction;
    ShotReconstructionSummary summary;
    summary.algorithm = rec.algorithm;
    summary.iterations = rec.report.iterations;
    summary.residual = rec.report.residual;
    summary.seconds = rec.report.seconds;
    summary.operatorSeconds = rec.report.operatorSeconds;
    summary.denoiserSeconds = rec.report.denoiserSeconds;
    summary.frames = g.frames;
    summary.height = g.height;
    summary.width = g.width;
    summary.frameIntervalPs = units::secondsToPs(shot.frameIntervalS);
    summary.calibratedMask = shot.calibratedMask;
    summary.params = r.toJson();
    summary.sigmaScale = rec.sigmaScale;
    summary.relativeNoise = rec.relativeNoise;
    shot.reconstruction = std::move(summary);
    shot.cube = std::move(rec.cube);
    if (done.analysis) {
        shot.timings["analyze"] = done.analyzeSeconds * 1e3;
        shot.timesPs = done.analysis->timesPs;
        shot.anglesDeg = done.analysis->anglesDeg;
        shot.analysis = std::move(done.analysis);
        shot.timeAxis = timeAxis;
    }
    return ok();
}

Expected<ShotResult> ShotPipeline::acquire(const ShotParams& params, JobContext& job) {
    auto result = takeShot(params, job);
    // Announced here for every caller; once the job runner is free of a shot.acquire job, so
    // that a client who takes the next shot on hearing this one is not told the lab is busy.
    Json event = result ? toJson(*result) : proto::errorObject(result.error());
    const char* topic = result ? "shot.done" : "shot.failed";
    job.afterJob([this, topic, event = std::move(event)]() mutable { bus_.publish(topic, std::move(event)); });
    return result;
}

Expected<ShotResult> ShotPipeline::takeShot(const ShotParams& params, JobContext& job) {
    const auto begun = Clock::now();
    const auto deadline = begun + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(params.timeoutS));
    auto check = [&](const std::string& stage) -> Status {
        if (job.stop.stop_requested()) {
            return Error{ErrorCode::kAborted, "the shot was cancelled before " + stage, {}};
        }
        if (Clock::now() > deadline) return timedOut(stage, params.timeoutS);
        return ok();
    };
    Outcome shot;
    shot.deadline = deadline;
    shot.timeoutS = params.timeoutS;
    shot.shotId = store_ ? store_->newShotId() : "unsaved-" + job.id;
    shot.time = isoTimeNow();
    shot.label = params.label;
    shot.source = lab_.source();
    bus_.publish("shot.started", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"label", shot.label}});

    // Stage.
    auto t = Clock::now();
    if (params.delayFs || lab_.stage() != nullptr) {
        CUP_TRY(acquisition_.ensureReady("stage"));
        if (params.delayFs) {
            bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "move"}});
            auto moved = lab_.stage()->moveToDelay(*params.delayFs, true);
            if (!moved) return fail(std::move(moved).error());
            shot.stagePositionUm = moved->positionUm;
        } else {
            auto status = lab_.stage()->status();
            if (!status) return fail(std::move(status).error());
            shot.stagePositionUm = status->positionUm;
        }
        shot.delayFs = lab_.stage()->delayFsAt(*shot.stagePositionUm);
        if (params.delayFs) shot.delayFs = *params.delayFs;  // what was asked; the read-back differs by the stage's noise
    }
    shot.timings["move"] = msSince(t);
    CUP_TRY(check("the DMD check"));

    // DMD, streak, camera.
    t = Clock::now();
    CUP_TRY(acquisition_.illuminate("light_spring"));
    CUP_TRY(acquisition_.ensureMaskShown());
    CUP_TRY(acquisition_.streakForShot());
    CUP_TRY(acquisition_.ensureReady("camera"));
    CUP_TRY(acquisition_.configureCameraForCup());
    CUP_TRY(lab_.camera()->arm());
    shot.timings["arm"] = msSince(t);
    t = Clock::now();
    bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "readout"}});
    auto raw = acquisition_.grab(lab_.camera()->defaultTimeout());
    (void)lab_.camera()->disarm();
    if (!raw) return fail(std::move(raw).error());
    shot.raw = std::move(*raw);
    shot.timings["readout"] = msSince(t);
    bus_.publish("shot.exposed", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"raw", rawStats(shot.raw)}});

    const CupGeometry& g = lab_.geometry();
    if (shot.raw.height != g.sensorRows() || shot.raw.width != g.width) {
        return Error{ErrorCode::kDeviceFault,
                     "the camera delivered " + std::to_string(shot.raw.height) + "×" +
                         std::to_string(shot.raw.width) + " but a CUP frame is " +
                         std::to_string(g.sensorRows()) + "×" + std::to_string(g.width) +
                         "; reset its region of interest (devices.reconnect camera)",
                     {{"device", std::string("camera")}}};
    }
    shot.frameIntervalS = lab_.frameInterval();
    shot.deviceSettings = {{"streak", {{"time_range_ps", units::secondsToPs(lab_.streak()->desired().timeRange)},
                                       {"mcp_gain", lab_.streak()->desired().mcpGain}}},
                           {"stage", {{"position_um", shot.stagePositionUm ? Json(*shot.stagePositionUm) : Json(nullptr)},
                                      {"zero_position_um", lab_.stage() ? Json(lab_.stage()->zeroPositionUm()) : Json(nullptr)}}},
                           {"dmd", {{"mask_sha256", lab_.dmd()->mask() ? lab_.dmd()->mask()->sha256 : ""}}}};

    // Calibrations.
    auto mask = acquisition_.maskChoice();
    if (!mask) return fail(std::move(mask).error());
    shot.nominalMask.resize(mask->nominal.size());
    for (std::size_t k = 0; k < mask->nominal.size(); ++k) {
        shot.nominalMask[k] = mask->nominal.data()[k] > 0.5f ? 1 : 0;
    }
    if (auto calibrated = calibrations_.maskFor(mask->sha256)) {
        shot.maskUsed = std::move(*calibrated);
        shot.calibratedMask = true;
    } else {
        shot.maskUsed = mask->nominal;
        shot.warnings.push_back("no current mask calibration: reconstructed and fitted with the "
                                "nominal mask, which ignores the optics' blur and registration "
                                "(run calibrate.dark, calibrate.psf, calibrate.mask)");
    }
    shot.dark = calibrations_.darkFor(shot.raw.height, shot.raw.width);
    if (shot.dark) {
        auto m = core::subtractDark(shot.raw, *shot.dark);
        if (!m) return fail(std::move(m).error());
        shot.measurement = std::move(*m);
    } else {
        // Without a dark frame the sensor's offset reads as light: the fit's background term
        // takes it up, and the warning says the shot is uncalibrated.
        core::Image zero(shot.raw.height, shot.raw.width);
        auto m = core::subtractDark(shot.raw, zero);
        if (!m) return fail(std::move(m).error());
        shot.measurement = std::move(*m);
        shot.warnings.push_back("no dark frame for this sensor geometry: nothing subtracted "
                                "(run calibrate.dark)");
    }
    if (!calibrations_.psf()) {
        shot.warnings.push_back("no PSF calibration: the fit starts from a nominal blur (run calibrate.psf)");
    }
    if (auto inTime = check("the reconstruction"); !inTime) {
        return keepMeasurement(shot, params, std::move(inTime).error(), job);
    }

    if (auto processed = reconstructAndAnalyze(shot, params, job); !processed) {
        return keepMeasurement(shot, params, std::move(processed).error(), job);
    }

    // Summary, then the file (whose path goes into the summary).
    ShotResult result = resultOf(shot, job);
    t = Clock::now();
    if (params.save && store_) {
        bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "save"}});
        auto path = store_->save(recordOf(shot, toJson(result), params));
        if (!path) {
            Error e = std::move(path).error();
            e.message = "shot " + shot.shotId + " was measured but could not be saved: " + e.message +
                        " (free space or make the data dir writable; the measurement is in this "
                        "error's data.summary, as JSON text)";
            e.data["shot_id"] = shot.shotId;
            // The instruments' time and the analysis are not lost with the file: the caller
            // still gets every summary field, only "file" stays null. Text, because error data
            // holds scalars only (core/error.h has no JSON).
            result.timings["save"] = msSince(t);
            result.timings["total"] = msSince(begun);
            e.data["summary"] = proto::toText(toJson(result));
            return fail(std::move(e));
        }
        result.file = path->string();
    }
    result.timings["save"] = msSince(t);
    result.timings["total"] = msSince(begun);
    if (result.file) {
        // The file was written before its own save time was known: shot.get serves the summary
        // as shot.done carries it (the file's copy lacks only timings_ms.save and total).
        const Json summary = toJson(result);
        store_->amendSummary(shot.shotId, summary);
        // The pictures are drawn on the picture thread, from what this shot no longer needs.
        if (pictures_ != nullptr) {
            pictures_->submit({shot.shotId, summary, std::move(shot.cube),
                               std::move(shot.measurement), shot.timesPs, shot.anglesDeg});
        }
    }
    return result;
}

ShotResult ShotPipeline::resultOf(const Outcome& shot, const JobContext& job) const {
    ShotResult r;
    r.shotId = shot.shotId;
    r.time = shot.time;
    r.label = shot.label;
    r.jobId = job.id;
    r.delayFs = shot.delayFs;
    r.stagePositionUm = shot.stagePositionUm;
    r.source = shot.source;
    r.raw = rawStats(shot.raw);
    r.reconstruction = shot.reconstruction;
    r.analysis = shot.analysis;
    r.timeAxis = shot.timeAxis;
    r.warnings = shot.warnings;
    r.timings = shot.timings;
    return r;
}

ShotRecord ShotPipeline::recordOf(const Outcome& shot, const Json& summary, const ShotParams& params) const {
    const CupGeometry& g = lab_.geometry();
    ShotRecord record;
    record.shotId = shot.shotId;
    record.summary = summary;
    record.raw = shot.raw;
    record.mask = shot.nominalMask;
    record.maskHeight = g.height;
    record.maskWidth = g.width;
    if (shot.calibratedMask) record.calibratedMask = shot.maskUsed;
    record.dark = shot.dark;
    record.cube = shot.cube;
    record.timesPs = shot.timesPs;
    record.anglesDeg = shot.anglesDeg;
    record.deviceSettings = shot.deviceSettings;
    record.reconstruction = params.reconstruction.toJson();
    record.effectiveConfig = config_.effective;
    record.softwareVersion = kVersion;
    return record;
}

Error ShotPipeline::keepMeasurement(Outcome& shot, const ShotParams& params, Error why,
                                             JobContext& job) {
    // A timed-out shot has its raw frame: that is the measurement, and the instruments' time
    // spent on it. It is saved without a reconstruction, so that recon.run can finish it later
    // (with a longer timeout_s or fewer iterations). A cancelled shot is not kept: the operator
    // asked for it to end.
    why.data["shot_id"] = shot.shotId;
    if (why.code != ErrorCode::kTimeout || !params.save || store_ == nullptr) return why;
    // Whatever the reconstruction reached is dropped: the file says "raw frame only".
    shot.reconstruction.reset();
    shot.analysis.reset();
    shot.timeAxis.reset();
    shot.cube.reset();
    shot.timesPs.clear();
    shot.anglesDeg.clear();
    shot.warnings.push_back(why.message + "; the raw frame is saved: recon.run finishes the shot");
    auto path = store_->save(recordOf(shot, toJson(resultOf(shot, job)), params));
    if (!path) {
        why.message += "; saving its raw frame failed too: " + path.error().message;
        return why;
    }
    why.data["file"] = path->string();
    why.message += "; the raw frame is saved as shot " + shot.shotId + " (" + path->string() +
                   "): recon.run with that shot_id finishes it";
    return why;
}

Expected<ShotResult> ShotPipeline::reconstructStored(const std::string& shotId, const ShotParams& params,
                                               JobContext& job) {
    if (store_ == nullptr) return Error::notFound("shot", "this daemon stores no shots");
    auto stored = store_->load(shotId);
    if (!stored) return fail(std::move(stored).error());
    const auto begun = Clock::now();
    Outcome shot;
    shot.deadline = begun + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(params.timeoutS));
    shot.timeoutS = params.timeoutS;
    shot.shotId = shotId;
    shot.time = isoTimeNow();
    shot.label = params.label;
    // Read back from disk: every member through the checked accessors (a shot taken with
    // reconstruct false has a null "reconstruction", an old or edited file may lack anything).
    const Json& old = stored->summary;
    shot.delayFs = proto::numberAt(old, "delay_fs");
    // The source the shot was taken with, not the one configured now.
    Json storedSource = Json::object();
    const Json& oldSource = proto::objectAt(old, "source");
    for (const char* key : {"l1", "l2", "tau_ps", "tau0_fs", "wavelength_nm"}) {
        if (const Json* v = proto::member(oldSource, key)) storedSource[key] = *v;
    }
    auto source = updateSource(lab_.source(), storedSource, "source");
    if (!source) return fail(std::move(source).error());
    shot.source = *source;
    shot.raw = stored->raw;
    shot.dark = stored->dark;
    if (stored->calibratedMask) {
        shot.maskUsed = *stored->calibratedMask;
        shot.calibratedMask = true;
    } else {
        shot.maskUsed = core::Image(stored->maskHeight, stored->maskWidth);
        for (std::size_t k = 0; k < stored->mask.size(); ++k) shot.maskUsed.data()[k] = stored->mask[k];
    }
    shot.nominalMask = stored->mask;
    auto m = shot.dark ? core::subtractDark(shot.raw, *shot.dark)
                       : core::subtractDark(shot.raw, core::Image(shot.raw.height, shot.raw.width));
    if (!m) return fail(std::move(m).error());
    shot.measurement = std::move(*m);
    // The frame interval the shot was taken with when its summary says (a reconstructed
    // shot's does); a raw-only shot was taken with the lab's present time axis.
    const double frameIntervalPs =
        proto::numberAt(proto::objectAt(old, "reconstruction"), "frame_interval_ps")
            .value_or(units::secondsToPs(lab_.frameInterval()));
    if (!(frameIntervalPs > 0) || !std::isfinite(frameIntervalPs)) {
        return Error::invalidParams("reconstruction.frame_interval_ps", "a positive number of ps",
                                    frameIntervalPs,
                                    "shot " + shotId + "'s stored summary has an unusable frame "
                                    "interval; its file may be damaged");
    }
    shot.frameIntervalS = units::psToSeconds(frameIntervalPs);
    CUP_TRY(reconstructAndAnalyze(shot, params, job));
    ShotResult result = resultOf(shot, job);
    result.sourceShotFile = proto::valueAt(old, "file");
    if (params.save) {
        ShotRecord record;
        record.shotId = shotId;
        record.summary = toJson(result);
        record.mask = shot.nominalMask;
        record.maskHeight = stored->maskHeight;
        record.maskWidth = stored->maskWidth;
        record.cube = shot.cube;
        record.timesPs = shot.timesPs;
        record.anglesDeg = shot.anglesDeg;
        record.reconstruction = params.reconstruction.toJson();
        record.effectiveConfig = config_.effective;
        record.softwareVersion = kVersion;
        auto path = store_->saveReconstruction(shotId, std::move(record));
        if (!path) return fail(std::move(path).error());
        result.file = path->string();
    }
    result.timings["total"] = msSince(begun);
    return result;
}

}  // namespace cup::daemon
