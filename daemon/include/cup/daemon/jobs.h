#pragma once
// The job runner: one worker thread owns the instruments during a shot, a calibration or a
// reconstruction, so that two operators can never interleave device calls. A second job gets
// −32003 naming the running one — or, with config jobs.queue, waits in a bounded queue
// (−32008 when full). jobs.cancel requests a stop through the job's stop token (solvers check
// it every iteration); a queued job that is cancelled never starts.
// Thread-safe.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::daemon {

using Json = nlohmann::json;

struct JobContext {
    std::string id;
    std::stop_token stop;
    // Progress for jobs.get (the last one is kept), e.g. {stage, iteration, total, residual}.
    std::function<void(const Json&)> progress;
    // Where afterJob's announcements go; empty: they run at once (a sweep's shots, whose job
    // goes on after each of them).
    std::function<void(std::function<void()>)> whenFree;

    // Runs `announce` once the runner is free of this job: an event that tells a client it may
    // take the next shot must not reach it while this job still holds the instruments.
    void afterJob(std::function<void()> announce) {
        if (whenFree) {
            whenFree(std::move(announce));
        } else {
            announce();
        }
    }
};

using JobWork = std::function<Expected<Json>(JobContext&)>;
using JobDone = std::function<void(const Expected<Json>&)>;

struct JobRequest {
    std::string kind;  // shot | calibrate.dark | … | recon
    Json params = Json::object();
    JobWork work;
    JobDone done;  // called on the worker thread after the job ends (not for a refused one)
    // Jobs submitted while this one runs wait for it instead of getting −32003 (the simulated
    // lab's start-up calibration: a shot asked for right after start waits seconds, not fails).
    bool othersWait = false;
};

class JobRunner {
public:
    // `historyBytes`: what the ended jobs kept for jobs.get may hold (their params, results and
    // errors as JSON text), besides the count kKept; the oldest go first.
    JobRunner(bool queue, std::size_t maxQueue, std::size_t historyBytes = 8u << 20);
    ~JobRunner();  // shutdown()
    JobRunner(const JobRunner&) = delete;
    JobRunner& operator=(const JobRunner&) = delete;

    // The new job's id, or busy (−32003, data.job_id) / limit_exceeded (queue full) /
    // invalid_state (shutting down).
    Expected<std::string> submit(JobRequest request);

    Expected<Json> get(const std::string& id) const;   // not_found for unknown ids
    Expected<Json> cancel(const std::string& id);      // the job after the request
    std::optional<Json> current() const;               // the running job, else the next queued
    std::size_t queueDepth() const;

    // Refuses new jobs, cancels the queued ones and waits until the running one has ended
    // (its `done` included), so that a shot being saved is finished before exit.
    void shutdown();

private:
    struct Job {
        std::string id;
        std::string kind;
        Json params;
        std::string state = "queued";  // queued | running | done | failed | cancelled
        std::string created, started, finished;
        Json progress;
        Json result;
        Json error;
        std::stop_source stop;
        JobWork work;
        JobDone done;
        bool othersWait = false;
        std::size_t bytes = 0;  // of params, result and error as text, once ended
    };
    Json describe(const Job& job) const;  // with mutex_ held
    void run();
    // The job's work, with anything it throws turned into its failure (−32603, data.job_id).
    static Expected<Json> runGuarded(Job& job, JobContext& context);
    // Its completion handler, with anything it throws logged.
    static void notifyGuarded(const std::string& id, const std::string& kind, const JobDone& done,
                              const Expected<Json>& outcome);
    static Error thrown(const std::string& id, const std::string& kind, const std::string& what);
    void remember(const std::shared_ptr<Job>& job);  // with mutex_ held

    void forget();  // with mutex_ held: ended jobs beyond kKept or historyBytes_
    const bool queue_;
    const std::size_t maxQueue_;
    const std::size_t historyBytes_;
    std::size_t keptBytes_ = 0;
    mutable std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<std::shared_ptr<Job>> pending_;
    std::shared_ptr<Job> running_;
    std::map<std::string, std::shared_ptr<Job>> jobs_;  // the last kKept, by id
    std::deque<std::string> order_;
    std::uint64_t nextId_ = 1;
    bool stopping_ = false;
    std::thread worker_;
    static constexpr std::size_t kKept = 256;
};

}  // namespace cup::daemon
