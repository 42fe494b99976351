#include "sweep_manager.h"

#include <sys/statvfs.h>

#include <algorithm>
#include <cmath>

#include <spdlog/spdlog.h>

#include <cup/core/sweep_fit.h>
#include <cup/core/units.h>
#include <cup/proto/json_read.h>
#include <cup/proto/jsonrpc.h>

#include "../pictures/sweep_plot.h"
#include "../shot/shot_pipeline.h"
#include "../storage/atomic_file.h"

namespace cup::daemon::sweep {

namespace {

// The shot params a sweep passes on to every shot (API.md shot.acquire, less delay_fs, which
// the sweep sets, and wait/save, which a sweep fixes: it waits, and it keeps every file).
constexpr const char* kShotKeys[] = {"reconstruct", "analyze", "algorithm", "iterations", "rho",
                                     "lambda",      "tv_weight", "label",   "timeout_s"};

// Attributes, summary JSON and HDF5's own structures of one shot file, beyond its datasets.
constexpr std::uintmax_t kShotFileOverheadBytes = 256 * 1024;

Json number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

core::LightSpringSource sourceOf(const Json& recorded) {
    Json keys = Json::object();
    for (const char* key : {"l1", "l2", "tau_ps", "tau0_fs"}) {
        if (recorded.contains(key)) keys[key] = recorded[key];
    }
    auto source = updateSource(SourceState{}, keys, "source");
    return source ? source->core() : SourceState{}.core();
}

double theoryOmega(const core::LightSpringSource& source, double delayFs, double frameIntervalPs) {
    auto t = core::rotationTheory(source, units::fsToSeconds(delayFs), units::psToSeconds(frameIntervalPs));
    return t ? units::radPerSecondToDegPerPs(t->omega) : std::numeric_limits<double>::quiet_NaN();
}

// One point's Ω from its shots: weighted by 1/σ² when every shot has a σ, its standard error
// the larger of the propagated one and the scatter's (shots that disagree beyond their σ).
void combineShots(const std::vector<double>& omega, const std::vector<double>& stderrs,
                  double& mean, double& se) {
    mean = se = std::numeric_limits<double>::quiet_NaN();
    const std::size_t n = omega.size();
    if (n == 0) return;
    bool weighted = true;
    for (double s : stderrs) weighted = weighted && std::isfinite(s) && s > 0;
    double sw = 0, swx = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const double w = weighted ? 1.0 / (stderrs[k] * stderrs[k]) : 1.0;
        sw += w;
        swx += w * omega[k];
    }
    mean = swx / sw;
    double propagated = weighted ? std::sqrt(1.0 / sw) : std::numeric_limits<double>::quiet_NaN();
    if (n == 1) {
        se = weighted ? propagated : (std::isfinite(stderrs[0]) ? stderrs[0] : propagated);
        return;
    }
    double ss = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const double w = weighted ? 1.0 / (stderrs[k] * stderrs[k]) : 1.0;
        ss += w * (omega[k] - mean) * (omega[k] - mean);
    }
    const double scatter = std::sqrt(ss / (static_cast<double>(n - 1) * sw));
    se = std::isfinite(propagated) ? std::max(propagated, scatter) : scatter;
}

Json fitJson(const core::SweepFit& f, const std::vector<double>& delays) {
    return {{"slope_deg_per_ps_per_fs", number(f.slopeDegPerPsPerFs)},
            {"slope_stderr", number(f.slopeStderr)},
            {"time_zero_fs", number(f.timeZeroFs)},
            {"time_zero_stderr_fs", number(f.timeZeroStderrFs)},
            {"chirp_rad_per_ps2", number(f.chirpRadPerPs2)},
            {"chirp_stderr", number(f.chirpStderr)},
            {"tau0_fs_estimate", number(f.tau0FsEstimate)},
            {"tau0_stderr_fs", number(f.tau0StderrFs)},
            {"residuals_deg_per_ps", f.residualsDegPerPs},
            {"delays_fs", delays},
            {"reduced_chi2", number(f.reducedChi2)},
            {"points", f.points}};
}

Error aborted(const std::string& id, const std::string& why) {
    Error e{ErrorCode::kAborted, "sweep " + id + " " + why, {}};
    e.data["sweep_id"] = id;
    return e;
}

}  // namespace

struct SweepManager::PointOutcome {
    enum class Kind { kOk, kFailed, kCancelled } kind = Kind::kOk;
    PointRecord point;
    Error error;
};

SweepManager::SweepManager(SweepSettings settings, JobRunner& jobs, ShotPipeline& pipeline,
                           Lab& lab, EventBus& bus)
    : settings_(std::move(settings)), jobs_(jobs), pipeline_(pipeline), lab_(lab), bus_(bus) {}

SweepManager::~SweepManager() { shutdown(); }

Status SweepManager::open(std::vector<std::string>& warnings) {
    std::error_code ec;
    std::filesystem::create_directories(settings_.dir, ec);
    if (ec) {
        Error e = Error::internal("cannot create the sweeps folder " + settings_.dir.string() + ": " + ec.message());
        e.data["path"] = settings_.dir.string();
        return fail(std::move(e));
    }
    std::lock_guard lock(mutex_);
    for (const auto& item : std::filesystem::directory_iterator(settings_.dir, ec)) {
        const std::string name = item.path().filename().string();
        if (name.ends_with(".tmp")) {
            // A record being rewritten when the daemon went away; the previous one is whole.
            std::filesystem::remove(item.path(), ec);
            continue;
        }
        auto id = sweepIdFromFileName(name);
        if (!id) continue;
        auto record = loadRecord(item.path());
        if (!record || record->id != *id) {
            warnings.push_back(item.path().string() + ": " +
                               (record ? "its sweep_id does not match its name" : record.error().message));
            continue;
        }
        ids_.observe(record->id);
        const SweepState was = record->state;
        record->state = afterRestart(was);
        if (record->state != was) {
            record->updated = isoTimeNow();
            if (auto saved = saveRecord(settings_.dir, *record); !saved) {
                warnings.push_back(saved.error().message);
            }
        }
        auto entry = std::make_shared<Entry>();
        entry->record = std::move(*record);
        entries_[entry->record.id] = std::move(entry);
    }
    if (ec) warnings.push_back("reading " + settings_.dir.string() + ": " + ec.message());
    return ok();
}

std::uintmax_t SweepManager::estimatedShotBytes(bool reconstruct) const {
    // Upper bound: the datasets uncompressed (API.md "Files": raw u16, mask u8, the calibrated
    // mask and dark frame as f32, the cube f32), plus the attributes. Compression only helps.
    const CupGeometry& g = lab_.geometry();
    const std::uintmax_t sensor = g.sensorRows() * g.width;
    const std::uintmax_t scene = g.height * g.width;
    std::uintmax_t bytes = sensor * 2 + scene + scene * 4 + sensor * 4 + kShotFileOverheadBytes;
    if (reconstruct) bytes += g.frames * scene * 4;
    return bytes;
}

Status SweepManager::checkDisk(const SweepRecord& record) const {
    struct statvfs fs {};
    if (::statvfs(settings_.dataDir.c_str(), &fs) != 0) return ok();  // the save will say why
    const double free = static_cast<double>(fs.f_bavail) * static_cast<double>(fs.f_frsize);
    const std::size_t left = record.plan.delaysFs.size() - record.points.size();
    const double shots = static_cast<double>(left) * record.plan.shotsPerPoint;
    const double per = static_cast<double>(estimatedShotBytes(proto::booleanAt(record.shotParams, "reconstruct").value_or(true)));
    const double needed = shots * per;
    const double reserve = static_cast<double>(settings_.diskReserveBytes);
    if (needed + reserve <= free) return ok();
    auto gb = [](double b) { return cup::toString(ErrorValue{std::round(b / 1e7) / 100}) + " GB"; };
    Error e = Error::limitExceeded(
        "disk space", free, needed,
        "this sweep needs up to " + gb(needed) + " for " + cup::toString(ErrorValue{shots}) +
            " shots (" + cup::toString(ErrorValue{std::round(per / 1e4) / 100}) + " MB each at most) but " +
            settings_.dataDir.string() + " has " + gb(free) + " free, of which " + gb(reserve) +
            " stays free (limits.disk_reserve_bytes); free some space or sweep fewer points or "
            "shots per point");
    e.data["free_bytes"] = free;
    e.data["needed_bytes"] = needed;
    e.data["reserve_bytes"] = reserve;
    e.data["path"] = settings_.dataDir.string();
    return fail(std::move(e));
}

Expected<Json> SweepManager::start(const Json& params) {
    if (stopping_) return Error{ErrorCode::kInvalidState, "the daemon is shutting down; no new sweeps", {}};
    auto* stage = lab_.stage();
    if (stage == nullptr) {
        Error e{ErrorCode::kDeviceUnavailable, "a sweep moves the delay stage, and none is configured", {}};
        e.data["device"] = std::string("stage");
        return e;
    }
    const SourceState source = lab_.source();
    SweepLimits limits;
    limits.maxPoints = settings_.maxPoints;
    limits.source = source.core();
    limits.frameIntervalS = lab_.frameInterval();
    if (auto soft = stage->desiredSettings().softLimitsUm) {
        const double a = stage->delayFsAt(soft->minUm), b = stage->delayFsAt(soft->maxUm);
        limits.minDelayFs = std::min(a, b);
        limits.maxDelayFs = std::max(a, b);
    }
    auto plan = planSweep(params, limits);
    if (!plan) return fail(std::move(plan).error());

    Json shotParams = Json::object();
    for (const char* key : kShotKeys) {
        if (params.contains(key)) shotParams[key] = params[key];
    }
    auto shot = readShotParams(proto::Params(shotParams), settings_.maxIterations);
    if (!shot) return fail(std::move(shot).error());

    SweepRecord record;
    record.request = params;
    record.plan = std::move(*plan);
    record.shotParams = shotParams;
    record.source = source.toJson();
    record.frameIntervalPs = units::secondsToPs(limits.frameIntervalS);
    CUP_TRY(checkDisk(record));

    std::string id;
    {
        std::lock_guard lock(mutex_);
        id = ids_.next(std::chrono::system_clock::now());
    }
    record.id = id;
    record.created = record.updated = isoTimeNow();
    // Written before the id is known to anyone, so no other write of this file can overlap it.
    CUP_TRY(saveRecord(settings_.dir, record));
    {
        std::lock_guard lock(mutex_);
        auto entry = std::make_shared<Entry>();
        entry->record = std::move(record);
        entry->cancel = std::make_shared<std::stop_source>();
        entries_[id] = entry;
    }
    auto job = submitRun(id);
    if (!job) {
        // Nothing ran: the sweep is not kept (it never started), and its file goes too.
        std::lock_guard lock(mutex_);
        entries_.erase(id);
        std::error_code ec;
        std::filesystem::remove(settings_.dir / sweepFileName(id), ec);
        return fail(std::move(job).error());
    }
    Json described;
    {
        std::lock_guard lock(mutex_);
        described = describe(*entries_.at(id));
    }
    publishState(described);
    return Json{{"sweep_id", id}, {"job_id", *job}, {"total_points", described["total_points"]},
                {"state", described["state"]}};
}

Expected<std::string> SweepManager::submitRun(const std::string& id) {
    std::shared_ptr<std::stop_source> cancel;
    {
        std::lock_guard lock(mutex_);
        auto& entry = *entries_.at(id);
        cancel = entry.cancel;
        entry.runEnded = false;
    }
    auto submitted = jobs_.submit(
        {"sweep", Json{{"sweep_id", id}},
         [this, id, cancel](JobContext& job) { return run(id, cancel, job); },
         [this, id, cancel](const Expected<Json>&) { runEnded(id, cancel); }});
    if (submitted) {
        std::lock_guard lock(mutex_);
        auto it = entries_.find(id);
        if (it != entries_.end() && it->second->jobId.empty()) it->second->jobId = *submitted;
    }
    return submitted;
}

// After the job has left the runner (so that a client told "paused" can resume at once): the
// waiting pause/stop/abort replies and the sweep.state event. A run that never started
// (cancelled in the queue, or the daemon stopping) left the sweep running with no job: it is
// interrupted, and resumable.
void SweepManager::runEnded(const std::string& id, const std::shared_ptr<std::stop_source>& cancel) {
    Json described;
    std::vector<Reply> waiters;
    std::shared_ptr<Entry> entry;
    bool interrupted = false;
    {
        std::lock_guard lock(mutex_);
        auto it = entries_.find(id);
        if (it == entries_.end() || it->second->cancel != cancel) return;
        entry = it->second;
        Entry& e = *entry;
        if (!e.runEnded && e.record.state == SweepState::kRunning) {
            e.record.state = SweepState::kInterrupted;
            e.record.updated = isoTimeNow();
            interrupted = true;
        }
        e.cancel.reset();
        e.pending.reset();
        waiters.swap(e.waiters);
        described = describe(e);
        e.jobId.clear();
    }
    if (interrupted) {
        if (auto saved = persist(*entry); !saved) {
            spdlog::error("sweep {}: could not write its record: {}", id, saved.error().message);
        }
    }
    publishState(described);
    for (auto& w : waiters) w(described);
}

Json SweepManager::describe(const Entry& entry) const {
    Json j = toJson(entry.record);
    j.erase("format");
    j["file"] = (settings_.dir / sweepFileName(entry.record.id)).string();
    j["job_id"] = entry.jobId.empty() ? Json(nullptr) : Json(entry.jobId);
    j["pending"] = entry.pending ? Json(toString(*entry.pending)) : Json(nullptr);
    const auto& r = entry.record;
    j["next_delay_fs"] = r.finished() ? Json(nullptr) : Json(r.plan.delaysFs[r.points.size()]);
    return j;
}

Expected<Json> SweepManager::get(const std::string& id) const {
    std::lock_guard lock(mutex_);
    auto it = entries_.find(id);
    if (it == entries_.end()) return Error::notFound("sweep", "no sweep '" + id + "' (sweep.list shows them)");
    return describe(*it->second);
}

Json SweepManager::list(std::size_t limit) const {
    std::lock_guard lock(mutex_);
    Json out = Json::array();
    // Ids sort by their time of issue (shot_id.h), so the map's reverse order is newest first.
    for (auto it = entries_.rbegin(); it != entries_.rend() && out.size() < limit; ++it) {
        const SweepRecord& r = it->second->record;
        out.push_back({{"sweep_id", r.id},
                       {"state", toString(r.state)},
                       {"created", r.created},
                       {"updated", r.updated},
                       {"done_points", r.points.size()},
                       {"ok_points", r.okPoints()},
                       {"total_points", r.plan.delaysFs.size()},
                       {"time_zero_fs", proto::valueAt(r.fit, "time_zero_fs")},
                       {"file", (settings_.dir / sweepFileName(r.id)).string()}});
    }
    return out;
}

void SweepManager::request(const std::string& id, SweepRequest request, Reply reply) {
    std::unique_lock lock(mutex_);
    auto it = entries_.find(id);
    if (it == entries_.end()) {
        lock.unlock();
        reply(Error::notFound("sweep", "no sweep '" + id + "' (sweep.list shows them)"));
        return;
    }
    std::shared_ptr<Entry> entry = it->second;
    auto decision = decide(entry->record.state, entry->pending, request, id);
    if (!decision) {
        lock.unlock();
        reply(fail(std::move(decision).error()));
        return;
    }
    switch (decision->kind) {
        case Decision::Kind::kPending: {
            entry->pending = decision->pending;
            // Cancelling the shot in progress ends the point within one solver iteration.
            if (decision->cancelPoint && entry->cancel) entry->cancel->request_stop();
            entry->waiters.push_back(std::move(reply));
            return;
        }
        case Decision::Kind::kNow: {
            const SweepState was = entry->record.state;
            entry->record.state = decision->next;
            entry->record.updated = isoTimeNow();
            lock.unlock();
            if (auto saved = persist(*entry); !saved) {
                lock.lock();
                if (entry->record.state == decision->next) entry->record.state = was;
                lock.unlock();
                reply(fail(std::move(saved).error()));
                return;
            }
            lock.lock();
            Json described = describe(*entry);
            lock.unlock();
            publishState(described);
            reply(described);
            return;
        }
        case Decision::Kind::kStartRun: {
            if (stopping_) {
                lock.unlock();
                reply(Error{ErrorCode::kInvalidState, "the daemon is shutting down; resume after it restarts", {}});
                return;
            }
            if (auto shot = storedShotParams(id, entry->record.shotParams); !shot) {
                lock.unlock();
                reply(fail(std::move(shot).error()));
                return;
            }
            if (auto disk = checkDisk(entry->record); !disk) {
                lock.unlock();
                reply(fail(std::move(disk).error()));
                return;
            }
            const SweepState was = entry->record.state;
            entry->record.state = SweepState::kRunning;
            entry->record.updated = isoTimeNow();
            entry->pending.reset();
            const auto run = entry->cancel = std::make_shared<std::stop_source>();
            entry->jobId.clear();
            lock.unlock();
            // Undoes the resume where nothing else has moved the sweep on since.
            auto undo = [&] {
                std::lock_guard relock(mutex_);
                if (entry->cancel != run || entry->record.state != SweepState::kRunning) return false;
                entry->record.state = was;
                entry->record.updated = isoTimeNow();
                return true;
            };
            if (auto saved = persist(*entry); !saved) {
                (void)undo();
                reply(fail(std::move(saved).error()));
                return;
            }
            auto job = submitRun(id);  // not under mutex_: the job may start at once
            if (!job) {
                if (undo()) (void)persist(*entry);
                reply(fail(std::move(job).error()));
                return;
            }
            lock.lock();
            Json described = describe(*entry);
            lock.unlock();
            publishState(described);
            reply(described);
            return;
        }
    }
}

Expected<ShotParams> SweepManager::storedShotParams(const std::string& id, const Json& shotParams) const {
    // The record's shot params come back from disk, where anyone may have edited them.
    auto params = readShotParams(proto::Params(shotParams), settings_.maxIterations);
    if (params) return params;
    Error e = std::move(params).error();
    if (auto field = e.data.find("field"); field != e.data.end()) {
        if (const auto* name = std::get_if<std::string>(&field->second)) {
            field->second = "shot_params." + *name;
        }
    }
    e.message = "sweep " + id + "'s record holds shot params that cannot be used (" +
                e.message + "); its file " + (settings_.dir / sweepFileName(id)).string() +
                " was changed or damaged: fix that field or start a new sweep";
    return e;
}

void SweepManager::shutdown() {
    stopping_ = true;
    std::lock_guard lock(mutex_);
    for (auto& [id, entry] : entries_) {
        if (entry->record.state == SweepState::kRunning && entry->cancel) entry->cancel->request_stop();
    }
}

void SweepManager::publishState(const Json& d) {
    Json data{{"sweep_id", d["sweep_id"]},
              {"state", d["state"]},
              {"done_points", d["done_points"]},
              {"total_points", d["total_points"]},
              {"job_id", d["job_id"]}};
    if (!d["error"].is_null()) data["error"] = d["error"];
    bus_.publish("sweep.state", std::move(data));
}

SweepManager::PointOutcome SweepManager::measurePoint(const std::string& id, std::size_t index,
                                                      double delayFs, const std::stop_token& cancel,
                                                      JobContext& job) {
    PointOutcome out;
    Json shotJson;
    OnError policy = OnError::kAbort;
    int retries = 0, shots = 1;
    core::LightSpringSource source;
    double frameIntervalPs = 2;
    {
        std::lock_guard lock(mutex_);
        const SweepRecord& r = entries_.at(id)->record;
        shotJson = r.shotParams;
        policy = r.plan.onError;
        retries = policy == OnError::kRetry ? r.plan.retries : 0;
        shots = r.plan.shotsPerPoint;
        source = sourceOf(r.source);
        frameIntervalPs = r.frameIntervalPs;
    }
    auto params = storedShotParams(id, shotJson);
    if (!params) {
        out.kind = PointOutcome::Kind::kFailed;
        out.error = std::move(params).error();
        return out;
    }
    params->delayFs = delayFs;
    params->save = true;
    const std::string userLabel = params->label;

    PointRecord& point = out.point;
    point.index = index;
    point.delayFs = delayFs;
    point.attempts = 0;
    point.theoryOmegaDegPerPs = theoryOmega(source, delayFs, frameIntervalPs);
    std::vector<double> omegas, stderrs;
    JobContext shotJob;
    shotJob.id = job.id;
    shotJob.stop = cancel;
    shotJob.progress = [&](const Json& p) {
        Json q = p;
        q["sweep_id"] = id;
        q["point"] = index;
        job.progress(q);
    };
    int failures = 0;
    for (int k = 0; k < shots;) {
        if (cancel.stop_requested()) {
            out.kind = PointOutcome::Kind::kCancelled;
            return out;
        }
        params->label = (userLabel.empty() ? "sweep " + id : userLabel) + " point " +
                        std::to_string(index) + " shot " + std::to_string(k);
        ++point.attempts;
        auto shot = pipeline_.acquire(*params, shotJob);
        if (!shot) {
            if (cancel.stop_requested()) {
                out.kind = PointOutcome::Kind::kCancelled;
                return out;
            }
            point.error = proto::errorObject(shot.error());
            spdlog::warn("sweep {} point {} (δt {} fs) shot {}: {}", id, index, delayFs, k,
                         shot.error().message);
            if (++failures > retries) {
                out.kind = PointOutcome::Kind::kFailed;
                out.error = std::move(shot).error();
                point.status = "failed";
                return out;
            }
            continue;  // the same shot again
        }
        point.shotIds.push_back(shot->shotId);
        if (shot->file) point.files.push_back(*shot->file);
        if (auto omega = shot->omegaDegPerPs()) {
            omegas.push_back(*omega);
            stderrs.push_back(shot->omegaStderrDegPerPs().value_or(std::numeric_limits<double>::quiet_NaN()));
        }
        ++k;
    }
    combineShots(omegas, stderrs, point.omegaDegPerPs, point.omegaStderrDegPerPs);
    point.status = "ok";
    return out;
}

namespace {

// The fit's input: the points that are ok and have an Ω, with the source's charges and τ.
core::SweepFitInput fitInput(const SweepRecord& r, std::vector<double>& delays) {
    core::SweepFitInput in;
    const core::LightSpringSource source = sourceOf(r.source);
    in.l1 = source.l1;
    in.l2 = source.l2;
    in.tauPs = units::secondsToPs(source.tau);
    for (const auto& p : r.points) {
        if (p.status != "ok" || !std::isfinite(p.omegaDegPerPs)) continue;
        in.points.push_back({p.delayFs, p.omegaDegPerPs, p.omegaStderrDegPerPs});
        delays.push_back(p.delayFs);
    }
    return in;
}

}  // namespace

void SweepManager::updateFit(SweepRecord& r) const {
    std::vector<double> delays;
    const core::SweepFitInput in = fitInput(r, delays);
    if (in.points.size() < 3) return;  // too early for a line with its errors
    auto fit = core::fitSweep(in);
    if (!fit) {
        r.fit = nullptr;
        r.fitError = fit.error().message;
        return;
    }
    r.fit = fitJson(*fit, delays);
    r.fitError.clear();
}

Status SweepManager::persist(Entry& entry) {
    std::lock_guard writing(entry.saving);
    SweepRecord snapshot;
    {
        std::lock_guard lock(mutex_);
        snapshot = entry.record;
    }
    return saveRecord(settings_.dir, snapshot);
}

void SweepManager::drawPlot(Entry& entry) {
    SweepRecord r;
    {
        std::lock_guard lock(mutex_);
        r = entry.record;
    }
    std::vector<double> delays;
    const core::SweepFitInput in = fitInput(r, delays);
    if (in.points.empty()) return;
    std::vector<pictures::SweepPlotPoint> points;
    for (const auto& p : in.points) points.push_back({p.delayFs, p.omegaDegPerPs, p.omegaStderrDegPerPs});
    std::optional<core::SweepFit> fit;
    if (in.points.size() >= 3) {
        if (auto f = core::fitSweep(in)) fit = std::move(*f);
    }
    // Theory is linear in δt: its slope is Ω at 1 fs.
    const double theorySlope = theoryOmega(sourceOf(r.source), 1.0, r.frameIntervalPs);
    auto png = pictures::renderSweepPlotPng(points, fit, theorySlope);
    const auto path = settings_.dir / ("sweep-" + r.id + ".png");
    if (png) {
        if (auto written = storage::writeFileAtomically(path, *png, false); written) {
            std::lock_guard lock(mutex_);
            entry.record.plot = path.string();
            return;
        } else {
            spdlog::warn("sweep {}: its plot could not be written: {}", r.id, written.error().message);
        }
    } else {
        spdlog::warn("sweep {}: its plot could not be drawn: {}", r.id, png.error().message);
    }
}

Expected<Json> SweepManager::run(const std::string& id, const std::shared_ptr<std::stop_source>& cancel,
                                 JobContext& job) {
    std::shared_ptr<Entry> entry;
    {
        std::lock_guard lock(mutex_);
        entry = entries_.at(id);
        entry->jobId = job.id;
    }
    // jobs.cancel on the sweep's job counts as an abort.
    std::atomic<bool> cancelledFromOutside{false};
    std::stop_callback link(job.stop, [&] {
        cancelledFromOutside = true;
        cancel->request_stop();
    });

    bool failed = false;
    Error failure;
    while (true) {
        std::size_t index = 0;
        double delay = 0;
        {
            std::lock_guard lock(mutex_);
            if (entry->pending || entry->record.finished()) break;
            index = entry->record.points.size();
            delay = entry->record.plan.delaysFs[index];
        }
        if (cancel->stop_requested()) break;
        PointOutcome out = measurePoint(id, index, delay, cancel->get_token(), job);
        if (out.kind == PointOutcome::Kind::kCancelled) break;  // discarded: redone on resume

        Json pointEvent;
        bool kept = false;
        {
            std::lock_guard lock(mutex_);
            SweepRecord& r = entry->record;
            out.point.time = isoTimeNow();
            const bool keep = out.kind == PointOutcome::Kind::kOk || r.plan.onError == OnError::kSkip;
            if (keep) {
                r.points.push_back(out.point);
                updateFit(r);
            }
            if (out.kind == PointOutcome::Kind::kFailed && !keep) {
                failed = true;
                failure = out.error;
                failure.message = "sweep " + id + " failed at point " + std::to_string(index) +
                                  " (δt " + cup::toString(ErrorValue{delay}) + " fs, on_error " +
                                  toString(r.plan.onError) + "): " + out.error.message;
                failure.data["sweep_id"] = id;
                failure.data["point"] = static_cast<std::int64_t>(index);
                r.error = proto::errorObject(failure);
                r.state = SweepState::kFailed;
            }
            if (r.finished() && !failed) r.state = SweepState::kDone;
            r.updated = isoTimeNow();
            kept = keep;
            if (keep) {
                pointEvent = {{"sweep_id", id},
                              {"index", index},
                              {"done_points", r.points.size()},
                              {"total_points", r.plan.delaysFs.size()},
                              {"state", toString(r.state)},
                              {"point", toJson(r.points.back())},
                              {"fit", r.fit}};
            }
        }
        if (failed) drawPlot(*entry);
        if (auto saved = persist(*entry); !saved) {
            // The point was measured but not recorded: stop here rather than tell clients a
            // point is on disk that is not. Resume redoes it.
            {
                std::lock_guard lock(mutex_);
                SweepRecord& r = entry->record;
                if (kept) {
                    r.points.pop_back();
                    updateFit(r);
                }
                failed = true;
                failure = std::move(saved).error();
                failure.message = "sweep " + id + ": could not write its record: " + failure.message;
                r.error = proto::errorObject(failure);
                r.state = SweepState::kFailed;
            }
            (void)persist(*entry);
            break;
        }
        if (!pointEvent.is_null()) bus_.publish("sweep.point", std::move(pointEvent));
        if (failed) break;
    }

    if (!failed) {
        {
            std::lock_guard lock(mutex_);
            SweepRecord& r = entry->record;
            std::optional<SweepRequest> pending = entry->pending;
            if (cancelledFromOutside && !pending) pending = SweepRequest::kAbort;
            r.state = settle(pending, r.finished());
            r.updated = isoTimeNow();
        }
        drawPlot(*entry);
        if (auto saved = persist(*entry); !saved) {
            spdlog::error("sweep {}: could not write its record: {}", id, saved.error().message);
        }
    }
    Json described;
    {
        std::lock_guard lock(mutex_);
        entry->runEnded = true;
        described = describe(*entry);
    }
    const std::string state = described["state"];
    if (failed) return fail(std::move(failure));
    if (state == "aborted") return aborted(id, "was aborted; its completed points are kept");
    return described;
}

}  // namespace cup::daemon::sweep
