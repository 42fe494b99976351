#include <iterator>
#include <vector>

#include <spdlog/spdlog.h>

#include <cup/daemon/event_bus.h>
#include <cup/daemon/jobs.h>
#include <cup/proto/jsonrpc.h>

#include "../util/guarded.h"

namespace cup::daemon {

JobRunner::JobRunner(bool queue, std::size_t maxQueue, std::size_t historyBytes)
    : queue_(queue), maxQueue_(maxQueue), historyBytes_(historyBytes), worker_([this] { run(); }) {}

JobRunner::~JobRunner() { shutdown(); }

Expected<std::string> JobRunner::submit(JobRequest request) {
    std::lock_guard lock(mutex_);
    if (stopping_) {
        return Error{ErrorCode::kInvalidState, "the daemon is shutting down; no new jobs", {}};
    }
    std::shared_ptr<Job> busyWith;  // the first active job that does not let others wait
    if (running_ && !running_->othersWait) busyWith = running_;
    for (const auto& p : pending_) {
        if (!busyWith && !p->othersWait) busyWith = p;
    }
    if (busyWith && !queue_) {
        Error e{ErrorCode::kBusy,
                "the instruments are busy with job " + busyWith->id + " (" + busyWith->kind +
                    "); wait for it (jobs.get) or cancel it (jobs.cancel)",
                {}};
        e.data["job_id"] = busyWith->id;
        e.data["kind"] = busyWith->kind;
        return e;
    }
    if (busyWith && queue_ && pending_.size() >= maxQueue_) {
        return Error::limitExceeded("job queue", static_cast<double>(maxQueue_),
                                    static_cast<double>(pending_.size() + 1),
                                    "the job queue is full (" + std::to_string(maxQueue_) +
                                        " waiting); try again when a job has finished");
    }
    auto job = std::make_shared<Job>();
    job->id = "job-" + std::to_string(nextId_++);
    job->kind = std::move(request.kind);
    job->params = std::move(request.params);
    job->created = isoTimeNow();
    job->work = std::move(request.work);
    job->done = std::move(request.done);
    job->othersWait = request.othersWait;
    pending_.push_back(job);
    remember(job);
    wake_.notify_all();
    return job->id;
}

void JobRunner::remember(const std::shared_ptr<Job>& job) {
    jobs_[job->id] = job;
    order_.push_back(job->id);
    forget();
}

void JobRunner::forget() {
    // Oldest first; a job that has not ended yet stays (and keeps its place), whatever it costs,
    // and so does the newest, so that a client polling jobs.get finds the job it just ran.
    auto it = order_.begin();
    while (order_.size() > 1 && it != std::prev(order_.end()) &&
           (order_.size() > kKept || keptBytes_ > historyBytes_)) {
        auto job = jobs_.find(*it);
        if (job == jobs_.end()) {
            it = order_.erase(it);
            continue;
        }
        const std::string& state = job->second->state;
        if (job->second == running_ || state == "queued" || state == "running") {
            ++it;
            continue;
        }
        keptBytes_ -= std::min(keptBytes_, job->second->bytes);
        jobs_.erase(job);
        it = order_.erase(it);
    }
}

Json JobRunner::describe(const Job& job) const {
    Json j{{"job_id", job.id},
           {"kind", job.kind},
           {"state", job.state},
           {"params", job.params},
           {"created", job.created},
           {"started", job.started.empty() ? Json(nullptr) : Json(job.started)},
           {"finished", job.finished.empty() ? Json(nullptr) : Json(job.finished)},
           {"progress", job.progress.is_null() ? Json(nullptr) : job.progress}};
    if (!job.result.is_null()) j["result"] = job.result;
    if (!job.error.is_null()) j["error"] = job.error;
    if (job.stop.stop_requested() && job.state == "running") j["cancel_requested"] = true;
    return j;
}

Expected<Json> JobRunner::get(const std::string& id) const {
    std::lock_guard lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) {
        return Error::notFound("job", "no job '" + id + "' (jobs are kept for the last " +
                                          std::to_string(kKept) + " submitted)");
    }
    return describe(*it->second);
}

Expected<Json> JobRunner::cancel(const std::string& id) {
    std::lock_guard lock(mutex_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return Error::notFound("job", "no job '" + id + "'");
    Job& job = *it->second;
    if (job.state == "queued") {
        job.state = "cancelled";
        job.finished = isoTimeNow();
        for (auto p = pending_.begin(); p != pending_.end(); ++p) {
            if ((*p)->id == id) {
                pending_.erase(p);
                break;
            }
        }
        Error aborted{ErrorCode::kAborted, "job " + id + " was cancelled before it started", {}};
        job.error = proto::errorObject(aborted);
        if (job.done) notifyGuarded(job.id, job.kind, job.done, fail(std::move(aborted)));
    } else if (job.state == "running") {
        job.stop.request_stop();
    } else {
        Error e{ErrorCode::kInvalidState, "job " + id + " has already ended (" + job.state + ")",
                {}};
        e.data["state"] = job.state;
        return e;
    }
    return describe(job);
}

std::optional<Json> JobRunner::current() const {
    std::lock_guard lock(mutex_);
    // A queued job holds the instruments as much as a running one: between submit() and the
    // worker picking it up, callers must not take the daemon for idle.
    if (running_) return describe(*running_);
    if (!pending_.empty()) return describe(*pending_.front());
    return std::nullopt;
}

std::size_t JobRunner::queueDepth() const {
    std::lock_guard lock(mutex_);
    return pending_.size();
}

void JobRunner::shutdown() {
    std::unique_lock lock(mutex_);
    if (!stopping_) {
        stopping_ = true;
        for (auto& job : pending_) {
            job->state = "cancelled";
            job->finished = isoTimeNow();
            if (job->done) {
                notifyGuarded(job->id, job->kind, job->done,
                              fail(Error{ErrorCode::kAborted,
                                         "job " + job->id + " was cancelled: the daemon is shutting down",
                                         {}}));
            }
        }
        pending_.clear();
        wake_.notify_all();
    }
    lock.unlock();
    if (worker_.joinable()) worker_.join();
}

void JobRunner::run() {
    std::unique_lock lock(mutex_);
    while (true) {
        wake_.wait(lock, [this] { return stopping_ || !pending_.empty(); });
        if (pending_.empty()) return;  // stopping, nothing left
        std::shared_ptr<Job> job = pending_.front();
        pending_.pop_front();
        running_ = job;
        job->state = "running";
        job->started = isoTimeNow();
        JobContext context;
        context.id = job->id;
        context.stop = job->stop.get_token();
        context.progress = [this, weak = std::weak_ptr<Job>(job)](const Json& p) {
            std::lock_guard inner(mutex_);
            if (auto j = weak.lock()) j->progress = p;
        };
        std::vector<std::function<void()>> announcements;
        context.whenFree = [&announcements](std::function<void()> announce) {
            announcements.push_back(std::move(announce));
        };
        lock.unlock();

        Expected<Json> outcome = runGuarded(*job, context);

        lock.lock();
        job->finished = isoTimeNow();
        if (outcome) {
            job->state = "done";
            job->result = *outcome;
        } else {
            job->state = outcome.error().code == ErrorCode::kAborted ? "cancelled" : "failed";
            job->error = proto::errorObject(outcome.error());
        }
        job->bytes = proto::toText(job->params).size() + proto::toText(job->result).size() +
                     proto::toText(job->error).size();
        keptBytes_ += job->bytes;
        forget();
        JobDone done = std::move(job->done);
        // Free before the reply goes out: a client that submits its next job the moment it
        // has the answer must not find this one still "running".
        running_.reset();
        lock.unlock();
        for (auto& announce : announcements) {
            guarded("job runner announcing a job's end", announce);
        }
        if (done) notifyGuarded(job->id, job->kind, done, outcome);
        lock.lock();
    }
}

Expected<Json> JobRunner::runGuarded(Job& job, JobContext& context) {
    // The worker is the only thread that owns the instruments: a job that throws must fail
    // alone, not end the daemon (std::terminate) or leave the runner without a worker.
    try {
        if (!job.work) return Error::internal("job " + job.id + " has no work");
        return job.work(context);
    } catch (const std::exception& e) {
        return thrown(job.id, job.kind, e.what());
    } catch (...) {
        return thrown(job.id, job.kind, "an exception that is not a std::exception");
    }
}

void JobRunner::notifyGuarded(const std::string& id, const std::string& kind, const JobDone& done,
                              const Expected<Json>& outcome) {
    try {
        done(outcome);
    } catch (const std::exception& e) {
        spdlog::error("job {} ({}): its completion handler threw: {}", id, kind, e.what());
    } catch (...) {
        spdlog::error("job {} ({}): its completion handler threw", id, kind);
    }
}

Error JobRunner::thrown(const std::string& id, const std::string& kind, const std::string& what) {
    spdlog::error("job {} ({}) threw: {}", id, kind, what);
    Error e = Error::internal("job " + id + " (" + kind + ") failed unexpectedly: " + what +
                              "; the daemon is still running (report this with the log)");
    e.data["job_id"] = id;
    e.data["kind"] = kind;
    return e;
}

}  // namespace cup::daemon
