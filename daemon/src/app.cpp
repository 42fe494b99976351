#include <cup/daemon/app.h>

#include <atomic>

#include <spdlog/spdlog.h>

#include "shot/acquisition.h"
#include "pictures/picture_service.h"
#include "shot/shot_pipeline.h"
#include "storage/data_dir_lock.h"
#include "sweep/sweep_manager.h"
#include "jobs/coalesced_reads.h"
#include "jobs/read_pool.h"
#include "util/guarded.h"

namespace cup::daemon {

namespace {

// Two readers: one may wait on a slow disk or a hung instrument while the other answers.
constexpr std::size_t kReaderThreads = 2;
constexpr std::size_t kReaderQueue = 256;
constexpr std::size_t kRecordWriterQueue = 64;

}  // namespace

App::App(DaemonConfig config) : config_(std::move(config)) {
    registerSystemMethods();
    registerAccessMethods();
    registerEventMethods();
    registerTheoryMethods();
    registerDeviceMethods();
    registerInstrumentMethods();
    registerCalibrationMethods();
    registerShotMethods();
    registerJobMethods();
    registerSweepMethods();
    if (!config_.sim.is_null()) registerSimMethods();
}

App::~App() { stop(); }

Status App::start() {
    startedAt_ = std::chrono::steady_clock::now();
    auto trusted = NetworkList::parse(config_.trusted);
    if (!trusted) return fail(std::move(trusted).error());
    if (!config_.tokenFile.empty()) {
        auto token = TokenCheck::fromFile(config_.tokenFile);
        if (!token) return fail(std::move(token).error());
        token_ = std::move(*token);
    }

    // Before anything reads the data dir: a second daemon would move the first one's
    // half-written files aside as a crash's leftovers, and interleave shot ids with it.
    auto dataDirLock = storage::DataDirLock::acquire(config_.dataDir);
    if (!dataDirLock) return fail(std::move(dataDirLock).error());
    dataDirLock_ = std::make_unique<storage::DataDirLock>(std::move(*dataDirLock));

    StoreOptions storeOptions;
    storeOptions.summaryBudgetBytes = config_.shotIndexBytes;
    auto store = ShotStore::open(config_.dataDir, storeOptions);
    if (!store) return fail(std::move(store).error());
    store_ = std::move(*store);
    const StoreOpenReport& report = store_->openReport();
    for (const auto& f : report.incomplete) {
        spdlog::warn("a half-written shot file was found (a crash while saving?): {} — moved "
                     "aside, not listed as a shot", f);
    }
    for (const auto& f : report.unreadable) spdlog::warn("unreadable shot file, not listed: {}", f);

    auto lab = Lab::open(config_, bus_);
    if (!lab) return fail(std::move(lab).error());
    lab_ = std::move(*lab);
    acquisition_ = std::make_unique<Acquisition>(*lab_, calibrations_, bus_);
    pictures_ = std::make_unique<pictures::PictureService>(store_->dataDir() / "shots");
    pipeline_ = std::make_unique<ShotPipeline>(*lab_, *acquisition_, calibrations_, store_.get(),
                                               bus_, config_);
    pipeline_->setPictures(pictures_.get());
    jobs_ = std::make_unique<JobRunner>(config_.queueJobs, config_.maxQueue, config_.jobHistoryBytes);
    sweeps_ = std::make_unique<sweep::SweepManager>(
        sweep::SweepSettings{std::filesystem::path(config_.dataDir) / "sweeps", config_.dataDir,
                             config_.maxSweepPoints, config_.maxIterations,
                             config_.diskReserveBytes},
        *jobs_, *pipeline_, *lab_, bus_);
    std::vector<std::string> sweepWarnings;
    CUP_TRY(sweeps_->open(sweepWarnings));
    for (const auto& w : sweepWarnings) spdlog::warn("unreadable sweep record, not listed: {}", w);
    lab_->connectAll();
    if (lab_->camera() && lab_->camera()->state() == drivers::DeviceState::kReady) {
        if (auto configured = acquisition_->configureCameraForCup(); !configured) {
            spdlog::warn("camera: could not set the CUP region of interest: {}",
                         configured.error().message);
        }
    }

    if (lab_->simulated() && config_.calibrateAtStart) {
        // In the simulated lab the daemon controls the illumination, so it can calibrate as a
        // lab does at the start of a day; a shot right after start then uses the measured mask.
        // Queued before the socket opens, so that no client can find the daemon idle before it.
        auto submitted = jobs_->submit({"calibrate.startup", Json::object(),
                                        [this](JobContext& job) -> Expected<Json> {
                                            Json all;
                                            CUP_ASSIGN(all["dark"], acquisition_->calibrateDark(16, job.stop));
                                            CUP_ASSIGN(all["gain"], acquisition_->calibrateGain(kDefaultGainLevels, 2, job.stop));
                                            CUP_ASSIGN(all["psf"], acquisition_->calibratePsf(16, job.stop));
                                            CUP_ASSIGN(all["mask"], acquisition_->calibrateMask(16, job.stop));
                                            return all;
                                        },
                                        [this](const Expected<Json>& r) {
                                            if (r) {
                                                spdlog::info("start-up calibration done: PSF σ {:.3f} px, mask correlation {:.4f}",
                                                             (*r)["psf"].value("sigma_px", 0.0),
                                                             (*r)["mask"].value("correlation_with_nominal", 0.0));
                                                bus_.publish("calibration.done", *r);
                                            } else {
                                                spdlog::warn("start-up calibration failed: {}", r.error().message);
                                            }
                                        },
                                        /*othersWait=*/true});
        if (!submitted) spdlog::warn("start-up calibration not run: {}", submitted.error().message);
    }
    readers_ = std::make_unique<ReadPool>(kReaderThreads, kReaderQueue);
    recordWriter_ = std::make_unique<ReadPool>(1, kRecordWriterQueue);
    instrumentReads_ = std::make_unique<CoalescedReads>();
    ServerOptions options;
    options.tcpHost = config_.listenHost;
    options.tcpPort = config_.listenPort;
    options.unixPath = config_.unixSocket;
    options.lineLimit = config_.lineLimitBytes;
    options.eventQueue = config_.eventQueue;
    options.socketSendBuffer = config_.socketSendBuffer;
    options.maxBatch = config_.maxBatch;
    options.trusted = std::move(*trusted);
    options.unixRole = proto::roleFromString(config_.unixRole).value_or(proto::Role::kOperator);
    options.maxConnections = config_.maxConnections;
    options.lineTimeout = config_.lineTimeout;
    options.idleTimeout = config_.idleTimeout;
    server_ = std::make_unique<Server>(std::move(options), methods_, lock_, bus_);
    CUP_TRY(server_->start());
    spdlog::info("cupd {} listening on {}:{}{} ({} shots in {})", kVersion, config_.listenHost,
                 server_->tcpPort(),
                 config_.unixSocket.empty() ? "" : " and " + config_.unixSocket, report.shots,
                 config_.dataDir);

    heartbeat_ = std::thread([this] { heartbeat(); });
    return ok();
}

void App::heartbeat() {
    std::unique_lock lock(heartbeatMutex_);
    while (!heartbeatCv_.wait_for(lock, config_.heartbeatInterval, [this] { return heartbeatStop_; })) {
        lock.unlock();
        guarded("heartbeat", [this] {
            const double uptime = std::chrono::duration<double>(std::chrono::steady_clock::now() - startedAt_).count();
            Json snapshot = statusSnapshot();
            bus_.publish("heartbeat", {{"uptime_s", uptime}, {"state", snapshot["state"]}});
        });
        lock.lock();
    }
}

void App::requestShutdown() {
    {
        std::lock_guard lock(shutdownMutex_);
        shutdownRequested_ = true;
    }
    shutdownCv_.notify_all();
}

void App::waitForShutdown() {
    std::unique_lock lock(shutdownMutex_);
    shutdownCv_.wait(lock, [this] { return shutdownRequested_; });
}

void App::stop() {
    {
        std::lock_guard lock(heartbeatMutex_);
        heartbeatStop_ = true;
    }
    heartbeatCv_.notify_all();
    if (heartbeat_.joinable()) heartbeat_.join();
    // The running job (a shot being saved) ends first, and its reply still goes out.
    // A sweep would hold the job runner for all its points: its current shot is cancelled and
    // it is left interrupted, to be resumed after the restart.
    if (sweeps_) sweeps_->shutdown();
    if (jobs_) jobs_->shutdown();
    // Queued sweep requests are answered before the readers and the server go (a resume now
    // finds the job runner shut and says so).
    if (recordWriter_) recordWriter_->shutdown();
    // The readers answer through the io thread's executor: they finish (and answer what was
    // queued) while the server still runs; later reads are refused at once.
    if (readers_) readers_->shutdown();
    {
        std::unique_lock serverLock(serverMutex_);
        if (server_) server_->stop();
        server_.reset();
    }
    jobs_.reset();
    sweeps_.reset();
    pipeline_.reset();
    pictures_.reset();  // after the pipeline that feeds it and the server that reads it
    acquisition_.reset();
    lab_.reset();
    store_.reset();
    dataDirLock_.reset();
}

Expected<Json> App::readLater(CallContext& ctx, std::function<Expected<Json>()> work) {
    Reply reply = ctx.defer();
    auto queued = readers_->submit([reply, work = std::move(work)] {
        Expected<Json> result = Error::internal("the read did not run");
        try {
            result = work();
        } catch (const std::exception& e) {
            result = Error::internal(std::string("the read failed unexpectedly: ") + e.what());
        }
        reply(std::move(result));
    });
    if (!queued) {
        ctx.deferred = false;  // answered now, with the refusal
        return fail(std::move(queued).error());
    }
    return Json(nullptr);
}

Expected<Json> App::writeLater(CallContext& ctx, std::function<void(Reply)> work) {
    // Once only: `work` may have answered before it threw.
    auto answered = std::make_shared<std::atomic<bool>>(false);
    Reply reply = [answered, deferred = ctx.defer()](Expected<Json> result) {
        if (!answered->exchange(true)) deferred(std::move(result));
    };
    auto queued = recordWriter_->submit([reply, work = std::move(work)] {
        try {
            work(reply);
        } catch (const std::exception& e) {
            reply(Error::internal(std::string("the request failed unexpectedly: ") + e.what()));
        }
    });
    if (!queued) {
        ctx.deferred = false;  // answered now, with the refusal
        return fail(std::move(queued).error());
    }
    return Json(nullptr);
}

Expected<Json> App::readInstrument(CallContext& ctx, std::string key, std::function<Expected<Json>()> work) {
    instrumentReads_->read(key, std::move(work), ctx.defer(), *readers_);
    return Json(nullptr);
}

void App::wakeSubscriber(const std::shared_ptr<Session>& session) {
    std::shared_lock serverLock(serverMutex_);
    if (server_) server_->flushEvents(session);  // posts to the io thread: no waiting here
}

std::uint16_t App::tcpPort() const { return server_ ? server_->tcpPort() : 0; }

Json App::statusSnapshot() const {
    Json job = nullptr;
    std::size_t depth = 0;
    if (jobs_) {
        if (auto current = jobs_->current()) job = *current;
        depth = jobs_->queueDepth();
    }
    Json devices = lab_ ? lab_->deviceStates() : Json::object();
    bool fault = false;
    for (const auto& [name, state] : devices.items()) fault = fault || state == "fault";
    return {{"state", !job.is_null() ? "busy" : (fault ? "fault" : "idle")},
            {"job", job},
            {"queue_depth", depth},
            {"devices", devices}};
}

Expected<Json> App::runJob(CallContext& ctx, std::string kind, Json params, bool wait,
                           JobWork work, std::function<void(const Expected<Json>&)> after) {
    Reply reply = wait ? ctx.defer() : Reply();
    auto submitted = jobs_->submit(
        {kind, params, std::move(work),
         [reply, after = std::move(after)](const Expected<Json>& outcome) {
             if (after) after(outcome);
             if (reply) reply(outcome);
         }});
    if (!submitted) {
        if (wait) {
            ctx.deferred = false;  // answer now
        }
        return fail(std::move(submitted).error());
    }
    return Json{{"job_id", *submitted}};
}

}  // namespace cup::daemon
