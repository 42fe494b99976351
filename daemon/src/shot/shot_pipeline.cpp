#include "shot_pipeline.h"

#include <algorithm>
#include <cmath>

#include <spdlog/spdlog.h>

#include <cup/core/calibration.h>
#include <cup/core/cup_operator.h>
#include <cup/core/light_spring_prior.h>
#include <cup/core/shot_analysis.h>
#include <cup/core/solver.h>
#include <cup/core/units.h>
#include <cup/daemon/app.h>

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

Expected<ShotParams> readShotParams(const proto::Params& p, int maxIterations) {
    ShotParams s;
    if (p.has("delay_fs")) s.delayFs = p.at("delay_fs").get<double>();
    s.reconstruct = p.value("reconstruct", true);
    s.analyze = p.value("analyze", true);
    s.save = p.value("save", true);
    s.label = p.value("label", std::string());
    s.timeoutS = p.value("timeout_s", s.timeoutS);
    auto& r = s.reconstruction;
    r.algorithm = p.value("algorithm", r.algorithm);
    // pnp-ffdnet: the registry loads the model; a missing one fails the shot with its error.
    if (p.has("iterations")) r.iterations = p.at("iterations").get<int>();
    if (r.iterations > maxIterations) {
        return Error::limitExceeded("iterations", maxIterations, r.iterations,
                                    "iterations " + std::to_string(r.iterations) +
                                        " exceeds limits.max_iterations (" +
                                        std::to_string(maxIterations) + ")");
    }
    if (p.has("rho")) r.rho = p.at("rho").get<double>();
    if (p.has("lambda")) r.lambda = p.at("lambda").get<double>();
    if (p.has("tv_weight")) r.tvWeight = p.at("tv_weight").get<double>();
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
    // The camera's noise model, as the fit uses it.
    const core::ModelFitNoise noise{g.gainAduPerE, g.excessNoiseFactor, std::max(g.readNoiseE, 0.5)};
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
    auto analysis = core::analyzeShot(in);
    if (!analysis) return fail(std::move(analysis).error());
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
    CUP_TRY(check("the reconstruction"));

    CUP_TRY(reconstructAndAnalyze(shot, params, job));
    CUP_TRY(check("saving"));

    // Summary, then the file (whose path goes into the summary).
    Json analysis = shot.analysis;
    if (analysis.is_null() && !shot.warnings.empty()) analysis = {{"warnings", shot.warnings}};
    Json summary{{"shot_id", shot.shotId},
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
    t = Clock::now();
    if (params.save && store_) {
        bus_.publish("shot.progress", {{"shot_id", shot.shotId}, {"job_id", job.id}, {"stage", "save"}});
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
        auto path = store_->save(std::move(record));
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
            e.data["summary"] = summary.dump();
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

Expected<Json> ShotPipeline::reconstructStored(const std::string& shotId, const ShotParams& params,
                                               JobContext& job) {
    if (store_ == nullptr) return Error::notFound("shot", "this daemon stores no shots");
    auto stored = store_->load(shotId);
    if (!stored) return fail(std::move(stored).error());
    const auto begun = Clock::now();
    Outcome shot;
    shot.shotId = shotId;
    shot.time = isoTimeNow();
    shot.label = params.label;
    const Json& old = stored->summary;
    shot.delayFs = old.contains("delay_fs") && old["delay_fs"].is_number()
                       ? std::optional<double>(old["delay_fs"].get<double>())
                       : std::nullopt;
    // The source the shot was taken with, not the one configured now.
    Json storedSource = Json::object();
    for (const char* key : {"l1", "l2", "tau_ps", "tau0_fs", "wavelength_nm"}) {
        if (old.contains("source") && old["source"].contains(key)) storedSource[key] = old["source"][key];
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
    const double frameIntervalPs = old.value("reconstruction", Json::object()).value("frame_interval_ps", units::secondsToPs(lab_.frameInterval()));
    shot.frameIntervalS = units::psToSeconds(frameIntervalPs);
    CUP_TRY(reconstructAndAnalyze(shot, params, job));
    Json summary{{"shot_id", shotId},
                 {"time", shot.time},
                 {"label", shot.label},
                 {"source_shot_file", old.value("file", Json(nullptr))},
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
