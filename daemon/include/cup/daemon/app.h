#pragma once
// The daemon as one object: config, event bus, lock, method table and server, wired in order and
// torn down in reverse. main() builds one, runs it until a signal or system.shutdown, and
// destroys it. start/stop/waitForShutdown from the main thread; the rest is thread-safe.

#include <condition_variable>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <thread>

#include <cup/daemon/access.h>
#include <cup/daemon/calibration_store.h>
#include <cup/daemon/config.h>
#include <cup/daemon/dispatcher.h>
#include <cup/daemon/event_bus.h>
#include <cup/daemon/jobs.h>
#include <cup/daemon/lab.h>
#include <cup/daemon/server.h>
#include <cup/daemon/shot_store.h>

namespace cup::daemon {

class Acquisition;
class ShotPipeline;
class ReadPool;
class CoalescedReads;
namespace sweep {
class SweepManager;
}
namespace pictures {
class PictureService;
}
namespace storage {
class DataDirLock;
}

inline constexpr const char* kVersion = "0.1.0";
inline constexpr const char* kApiVersion = "1";

class App {
public:
    explicit App(DaemonConfig config);
    ~App();

    Status start();
    void requestShutdown();  // thread-safe; also what system.shutdown and signals call
    void waitForShutdown();
    void stop();

    std::uint16_t tcpPort() const;
    const DaemonConfig& config() const { return config_; }
    EventBus& bus() { return bus_; }

private:
    void registerSystemMethods();
    void registerAccessMethods();
    void registerEventMethods();
    void registerTheoryMethods();
    void registerDeviceMethods();
    void registerInstrumentMethods();  // source, stage, dmd, camera
    void registerCalibrationMethods();
    void registerShotMethods();
    void registerJobMethods();
    void registerSimMethods();
    void registerSweepMethods();

    Json statusSnapshot() const;
    Expected<Json> shotData(const proto::Params& params);  // shot.data, on a reader
    // Runs `work` as a job; with `wait` the reply comes when it ends, else {job_id} now.
    Expected<Json> runJob(CallContext& ctx, std::string kind, Json params, bool wait, JobWork work,
                          std::function<void(const Expected<Json>&)> after = {});
    void heartbeat();
    // Answers on a reader thread (reads of the disk): the io thread does not wait; −32008 at
    // once when the readers' queue is full.
    Expected<Json> readLater(CallContext& ctx, std::function<Expected<Json>()> work);
    // Methods that write a record (sweep.start, pause, resume, stop, abort) run on the record
    // writer: one thread, so that one client's pipelined requests keep their order, and never
    // the io thread, which must not wait for the disk. `work` answers through the reply it is
    // handed (at once or later); −32008 at once when the writer's queue is full.
    Expected<Json> writeLater(CallContext& ctx, std::function<void(Reply)> work);
    // The same for a read of an instrument, with one such read in flight per `key`.
    Expected<Json> readInstrument(CallContext& ctx, std::string key, std::function<Expected<Json>()> work);

    DaemonConfig config_;
    EventBus bus_;
    AdvisoryLock lock_;
    DaemonMethods methods_;
    TokenCheck token_;
    LoginLimiter logins_;
    std::unique_ptr<storage::DataDirLock> dataDirLock_;  // first taken, last let go
    std::unique_ptr<Lab> lab_;
    CalibrationStore calibrations_;
    std::unique_ptr<ShotStore> store_;
    std::unique_ptr<Acquisition> acquisition_;
    std::unique_ptr<pictures::PictureService> pictures_;  // before the pipeline that feeds it
    std::unique_ptr<ShotPipeline> pipeline_;
    std::unique_ptr<JobRunner> jobs_;
    std::unique_ptr<sweep::SweepManager> sweeps_;
    std::unique_ptr<ReadPool> readers_;
    std::unique_ptr<ReadPool> recordWriter_;
    std::unique_ptr<CoalescedReads> instrumentReads_;
    std::unique_ptr<Server> server_;
    // Subscriptions' wake-ups come from any thread (the job runner, the lab monitor) and may
    // arrive while stop() tears the server down: they take this shared, stop() exclusively.
    std::shared_mutex serverMutex_;
    void wakeSubscriber(const std::shared_ptr<Session>& session);
    std::thread heartbeat_;
    std::mutex heartbeatMutex_;
    std::condition_variable heartbeatCv_;
    bool heartbeatStop_ = false;
    std::chrono::steady_clock::time_point startedAt_;
    std::mutex shutdownMutex_;
    std::condition_variable shutdownCv_;
    bool shutdownRequested_ = false;
};

}  // namespace cup::daemon
