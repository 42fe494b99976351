#pragma once
// The sweep runner (ARCHITECTURE.md "sweep"): sweep.start / get / list / pause / resume / stop /
// abort. Each run of a sweep is one job (kind "sweep") on the job runner, so a sweep holds the
// instruments like a shot does and a concurrent shot.acquire gets −32003 naming its job. The job
// loops over the points and takes each point's shots through ShotPipeline::acquire; requests
// are honoured between points, and pause or abort cancel the current shot through its stop
// token (its point is discarded: a paused sweep redoes it on resume; stop lets it finish). A
// pause ends the job, so the devices are free while paused; resume submits a new one that
// continues at the first point not done. After every point the record is written (sweep_record.h)
// and then sweep.point goes out; sweep.state marks every change of state. Records found at start
// that say running are interrupted.
// Thread-safe: calls come from the daemon's workers (never the io thread: they write records),
// runs from the job runner's. mutex_ guards the entries and is never held across a record's
// write, a plot's drawing or a device call, so that sweep.get and sweep.list never wait for them.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/daemon/event_bus.h>
#include <cup/daemon/jobs.h>
#include <cup/daemon/lab.h>

#include "../storage/shot_id.h"
#include "sweep_record.h"

namespace cup::daemon {
class ShotPipeline;
struct ShotParams;
}

namespace cup::daemon::sweep {

struct SweepSettings {
    std::filesystem::path dir;  // DATA_DIR/sweeps
    std::filesystem::path dataDir;  // where the shots go: its free space is what a sweep needs
    std::size_t maxPoints = 1000;
    int maxIterations = 10000;
    std::uint64_t diskReserveBytes = 0;  // limits.disk_reserve_bytes: left free after the sweep
};

class SweepManager {
public:
    using Reply = std::function<void(Expected<Json>)>;

    SweepManager(SweepSettings settings, JobRunner& jobs, ShotPipeline& pipeline, Lab& lab,
                 EventBus& bus);
    ~SweepManager();
    SweepManager(const SweepManager&) = delete;
    SweepManager& operator=(const SweepManager&) = delete;

    // Reads the records in the sweeps folder (creating it); running ones become interrupted.
    // Unreadable files are reported in `warnings`, left where they are.
    Status open(std::vector<std::string>& warnings);

    // `params` checked against sweep.start's schema; validated here before anything moves.
    Expected<Json> start(const Json& params);
    Expected<Json> get(const std::string& id) const;
    Json list(std::size_t limit) const;
    // pause / stop / abort answer once the request has taken effect (the job has ended or,
    // for stop, finished its point); resume answers at once.
    void request(const std::string& id, SweepRequest request, Reply reply);

    // The daemon is stopping: the running sweep's current shot is cancelled and the sweep is
    // left interrupted (resumable), so the job runner's shutdown does not wait for a whole sweep.
    void shutdown();

    // Bytes one shot file may take at most with these params (uncompressed datasets plus
    // attributes): what the up-front disk check multiplies.
    std::uintmax_t estimatedShotBytes(bool reconstruct) const;

private:
    struct Entry {
        SweepRecord record;
        std::optional<SweepRequest> pending;
        std::string jobId;
        std::shared_ptr<std::stop_source> cancel;  // the current run's (null: no run)
        bool runEnded = false;                     // the current run's job has done its work
        std::vector<Reply> waiters;
        // Serialises this sweep's record writes, which run outside mutex_ so that no read waits
        // for the disk; each write takes the record as it is then, so the newest state lands last.
        std::mutex saving;
    };
    struct PointOutcome;

    Json describe(const Entry& entry) const;  // with mutex_ held
    Status checkDisk(const SweepRecord& record) const;
    // The record's shot params as a shot takes them; −32602 naming shot_params.<field>.
    Expected<ShotParams> storedShotParams(const std::string& id, const Json& shotParams) const;
    Expected<std::string> submitRun(const std::string& id);
    Expected<Json> run(const std::string& id, const std::shared_ptr<std::stop_source>& cancel,
                       JobContext& job);
    void runEnded(const std::string& id, const std::shared_ptr<std::stop_source>& cancel);
    PointOutcome measurePoint(const std::string& id, std::size_t index, double delayFs,
                              const std::stop_token& cancel, JobContext& job);
    void updateFit(SweepRecord& record) const;  // with mutex_ held
    // Without mutex_ held: the record as it is now goes to disk (persist), or is drawn and its
    // plot's path stored in it (drawPlot); neither keeps the lock across the file or the drawing.
    Status persist(Entry& entry);
    void drawPlot(Entry& entry);
    void publishState(const Json& described);

    SweepSettings settings_;
    JobRunner& jobs_;
    ShotPipeline& pipeline_;
    Lab& lab_;
    EventBus& bus_;
    mutable std::mutex mutex_;
    std::map<std::string, std::shared_ptr<Entry>> entries_;
    storage::ShotIdGenerator ids_;
    std::atomic<bool> stopping_{false};
};

}  // namespace cup::daemon::sweep
