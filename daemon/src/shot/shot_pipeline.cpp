#include "shot_pipeline.h"

#include <algorithm>
#include <cmath>
#include <type_traits>

#include <spdlog/spdlog.h>

#include <cup/core/calibration.h>
#include <cup/core/cup_operator.h>
#include <cup/core/light_spring_prior.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/solver.h>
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
    Json reconstruction = nullptr;
    Json analysis = nullptr;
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

Status ShotPipeline::reconstructAndAnalyze(Outcome& shot, const ShotParams& params,
                                           JobContext& job) {
    const CupGeometry& g = lab_.geometry();
    if (!params.reconstruct) return ok();
    auto start = Clock::now();
    auto op = core::CupOperator::create(
        shot.maskUsed, {g.frames, static_cast<int>(std::lround(g.shearPixelsPerFrame)),
                        core::ShearAxis::kRows});
    if (!op) return fail(std::move(op).error());
    core::SolverParams solverParams;
    const auto& r = params.reconstruction;
    CUP_TRY(solverParams.set("iterations", r.iterations));
    CUP_TRY(solverParams.set("tv_weight", r.tvWeight.value_or(0.05)));
    if (r.rho) CUP_TRY(solverParams.set("rho", *r.rho));
    if (r.lambda) CUP_TRY(solverParams.set("lambda", *r.lambda));
    // The camera's noise model, as the fit uses it: measured (calibrate.gain) at this MCP gain,
    // else the config's nominal values.
    const auto gain = calibrations_.gainFor(acquisition_.operateSettings().mcpGain);
    core::ModelFitNoise noise{g.gainAduPerE, g.excessNoiseFactor, g.readNoiseE};
    if (gain) {
        noise = gain->noise();
    } else {
        shot.warnings.push_back(calibrations_.gain()
                                    ? "gain calibration stale (another MCP gain): nominal sensor "
                                      "noise used (run calibrate.gain)"
                                    : "no gain calibration: nominal sensor noise used (run "
                                      "calibrate.gain)");
    }
    noise.readNoise = std::max(noise.readNoise, 0.5);
    // pnp-ffdnet only: the dimmer the shot, the stronger its learned prior (light_spring_prior.h).
    Json learnedPrior;
    if (r.algorithm == "pnp-ffdnet") {
        auto relativeNoise = core::brightRelativeNoise(shot.measurement, noise);
        solverParams.sigmaScale =
            core::lightSpringSigmaScale(relativeNoise ? *relativeNoise : std::nan(""));
        learnedPrior = {{"sigma_scale", solverParams.sigmaScale},
                        {"relative_noise", relativeNoise ? number(*relativeNoise) : Json()}};
        if (!relativeNoise) {
            shot.warnings.push_back("the shot's noise could not be estimated (" +
                                    relativeNoise.error().message +
                                    "): pnp-ffdnet used the bright-shot prior");
        }
    }
    solverParams.init = core::InitialEstimate::kNormalizedAdjoint;
    auto solver = core::makeSolver(r.algorithm, solverParams);
    if (!solver) return fail(std::move(solver).error());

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
    core::Cube cube;
    auto report = (*solver)->solve(*op, shot.measurement, cube, control);
    if (!report) return fail(std::move(report).error());
    if (report->status == core::SolveStatus::kCancelled) {
        Error e{ErrorCode::kAborted,
                "shot " + shot.shotId + " was cancelled during reconstruction (iteration " +
                    std::to_string(report->iterations) + ")",
                {}};
        e.data["shot_id"] = shot.shotId;
        return e;
    }
    if (report->status == core::SolveStatus::kTimedOut) {
        return timedOut("the reconstruction (iteration " + std::to_string(report->iterations) + ")",
                        shot.timeoutS);
    }
    if (report->status == core::SolveStatus::kDiverged) {
        shot.warnings.push_back("the reconstruction diverged; its frames are not reliable");
    }
    shot.timings["reconstruct"] = msSince(start);
    shot.reconstruction = {{"algorithm", r.algorithm},
                           {"iterations", report->iterations},
                           {"residual", number(report->residual)},
                           {"time_ms", report->seconds * 1e3},
                           {"operator_ms", report->operatorSeconds * 1e3},
                           {"denoiser_ms", report->denoiserSeconds * 1e3},
                           {"shape", {g.frames, g.height, g.width}},
                           {"frame_interval_ps", units::secondsToPs(shot.frameIntervalS)},
                           {"mask", shot.calibratedMask ? "calibrated" : "nominal"},
                           {"params", r.toJson()}};
    if (!learnedPrior.is_null()) shot.reconstruction.update(learnedPrior);
    shot.cube = std::move(cube);
    if (!params.analyze) return ok();

    start = Clock::now();
    bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "analyze"}});
    core::ShotAnalysisInput in;
    in.measurement = &shot.measurement;
    in.mask = &shot.maskUsed;
    in.reconstruction = &*shot.cube;
    in.source = shot.source.core();
    in.commandedDelay = units::fsToSeconds(shot.delayFs.value_or(0.0));
    in.frames = g.frames;
    in.shearPixelsPerFrame = g.shearPixelsPerFrame;
    in.frameInterval = shot.frameIntervalS;
    in.noise = noise;
    if (auto psf = calibrations_.psf()) in.psfSigmaPx = psf->psf.sigmaPx;
    float darkPeak = 0;
    if (shot.dark) darkPeak = *std::max_element(shot.dark->data(), shot.dark->data() + shot.dark->size());
    in.saturationAdu = 65535.0 - darkPeak - 1.0;
    in.deadline = shot.deadline;
    auto analysis = core::analyzeShot(in);
    if (!analysis) return fail(std::move(analysis).error());
    // The fit's solves stop at the deadline with whatever they reached: not a result to report.
    if (Clock::now() > shot.deadline) return timedOut("the analysis", shot.timeoutS);
    shot.timings["analyze"] = msSince(start);
    const core::ShotAnalysis& a = *analysis;
    Json parameters = Json::object();
    for (const auto& fp : a.parameters) {
        parameters[fp.name] = {{"value", number(fp.value)},
                               {"stderr", number(fp.standardError)},
                               {"out_of_range", fp.outOfRange}};
    }
    std::vector<std::string> warnings = shot.warnings;
    warnings.insert(warnings.end(), a.warnings.begin(), a.warnings.end());
    shot.analysis = {{"method", a.method},
                     {"trusted", a.trusted},
                     {"petals", a.petals},
                     {"direction", a.direction},
                     {"omega_deg_per_ps", number(a.omegaDegPerPs)},
                     {"omega_stderr_deg_per_ps", number(a.omegaStderrDegPerPs)},
                     {"theory_omega_deg_per_ps", number(a.theoryOmegaDegPerPs)},
                     {"relative_error", number(a.relativeError)},
                     {"recon_omega_deg_per_ps",
                      a.reconOmegaDegPerPs ? number(*a.reconOmegaDegPerPs) : Json(nullptr)},
                     {"fit_omega_deg_per_ps",
                      a.fitOmegaDegPerPs ? number(*a.fitOmegaDegPerPs) : Json(nullptr)},
                     {"recon_bias_deg_per_ps",
                      a.reconBiasDegPerPs ? number(*a.reconBiasDegPerPs) : Json(nullptr)},
                     {"fit",
                      {{"reduced_chi2", number(a.reducedChi2Roi)},
                       {"reduced_chi2_all", number(a.reducedChi2All)},
                       {"parameters", parameters},
                       {"iterations", a.fitIterations},
                       {"seconds", a.fitSeconds}}},
                     {"warnings", warnings},
                     {"times_ps", a.timesPs},
                     {"angles_deg", a.anglesDeg}};
    shot.timesPs = a.timesPs;
    shot.anglesDeg = a.anglesDeg;
    return ok();
}

Expected<Json> ShotPipeline::acquire(const ShotParams& params, JobContext& job) {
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
    Json summary = summaryOf(shot, job);
    t = Clock::now();
    if (params.save && store_) {
        bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "save"}});
        auto path = store_->save(recordOf(shot, summary, params));
        if (!path) {
            Error e = std::move(path).error();
            e.message = "shot " + shot.shotId + " was measured but could not be saved: " + e.message +
                        " (free space or make the data dir writable; the measurement is in this "
                        "error's data.summary, as JSON text)";
            e.data["shot_id"] = shot.shotId;
            // The instruments' time and the analysis are not lost with the file: the caller
            // still gets every summary field, only "file" stays null. Text, because error data
            // holds scalars only (core/error.h has no JSON).
            summary["timings_ms"]["save"] = msSince(t);
            summary["timings_ms"]["total"] = msSince(begun);
            e.data["summary"] = proto::toText(summary);
            return fail(std::move(e));
        }
        summary["file"] = path->string();
        // The pictures are drawn on the picture thread, from what this shot no longer needs.
        if (pictures_ != nullptr) {
            pictures_->submit({shot.shotId, summary, std::move(shot.cube),
                               std::move(shot.measurement), shot.timesPs, shot.anglesDeg});
        }
    }
    summary["timings_ms"]["save"] = msSince(t);
    summary["timings_ms"]["total"] = msSince(begun);
    return summary;
}

Json ShotPipeline::summaryOf(const Outcome& shot, const JobContext& job) const {
    Json analysis = shot.analysis;
    if (analysis.is_null() && !shot.warnings.empty()) analysis = {{"warnings", shot.warnings}};
    return {{"shot_id", shot.shotId},
            {"time", shot.time},
            {"label", shot.label},
            {"delay_fs", shot.delayFs ? Json(*shot.delayFs) : Json(nullptr)},
            {"stage_position_um", shot.stagePositionUm ? Json(*shot.stagePositionUm) : Json(nullptr)},
            {"source", shot.source.toJson()},
            {"raw", rawStats(shot.raw)},
            {"reconstruction", shot.reconstruction},
            {"analysis", analysis},
            {"file", nullptr},
            {"job_id", job.id},
            {"timings_ms", shot.timings}};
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

Expected<Json> ShotPipeline::keepMeasurement(Outcome& shot, const ShotParams& params, Error why,
                                             JobContext& job) {
    // A timed-out shot has its raw frame: that is the measurement, and the instruments' time
    // spent on it. It is saved without a reconstruction, so that recon.run can finish it later
    // (with a longer timeout_s or fewer iterations). A cancelled shot is not kept: the operator
    // asked for it to end.
    why.data["shot_id"] = shot.shotId;
    if (why.code != ErrorCode::kTimeout || !params.save || store_ == nullptr) return why;
    // Whatever the reconstruction reached is dropped: the file says "raw frame only".
    shot.reconstruction = nullptr;
    shot.analysis = nullptr;
    shot.cube.reset();
    shot.timesPs.clear();
    shot.anglesDeg.clear();
    shot.warnings.push_back(why.message + "; the raw frame is saved: recon.run finishes the shot");
    auto path = store_->save(recordOf(shot, summaryOf(shot, job), params));
    if (!path) {
        why.message += "; saving its raw frame failed too: " + path.error().message;
        return why;
    }
    why.data["file"] = path->string();
    why.message += "; the raw frame is saved as shot " + shot.shotId + " (" + path->string() +
                   "): recon.run with that shot_id finishes it";
    return why;
}

Expected<Json> ShotPipeline::reconstructStored(const std::string& shotId, const ShotParams& params,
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
    Json summary{{"shot_id", shotId},
                 {"time", shot.time},
                 {"label", shot.label},
                 {"source_shot_file", proto::valueAt(old, "file")},
                 {"delay_fs", shot.delayFs ? Json(*shot.delayFs) : Json(nullptr)},
                 {"source", shot.source.toJson()},
                 {"raw", rawStats(shot.raw)},
                 {"reconstruction", shot.reconstruction},
                 {"analysis", shot.analysis},
                 {"job_id", job.id},
                 {"timings_ms", shot.timings}};
    if (params.save) {
        ShotRecord record;
        record.shotId = shotId;
        record.summary = summary;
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
        summary["file"] = path->string();
    }
    summary["timings_ms"]["total"] = msSince(begun);
    return summary;
}

}  // namespace cup::daemon
