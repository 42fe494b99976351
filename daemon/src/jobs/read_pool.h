#pragma once
// The readers: a few threads that answer the read methods which touch the disk or an
// instrument (shot.data, sweep.get/list, devices.get, stage.get, camera.get), so that the io
// thread never waits for either and one slow read stalls no other client. The queue is
// bounded: past it a read is refused at once (−32008) instead of piling up.
// Thread-safe.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include <cup/core/expected.h>

namespace cup::daemon {

class ReadPool {
public:
    ReadPool(std::size_t threads, std::size_t maxQueued);
    ~ReadPool();  // shutdown()
    ReadPool(const ReadPool&) = delete;
    ReadPool& operator=(const ReadPool&) = delete;

    // Queues `task`; limit_exceeded when the queue is full, invalid_state after shutdown.
    // A task that throws is logged and the thread goes on.
    Status submit(std::function<void()> task);
    // Lets the running tasks finish, then runs what was still queued on the calling thread:
    // every task answers a client, and none may be left without its reply.
    void shutdown();
    std::size_t queued() const;

private:
    void run();

    const std::size_t maxQueued_;
    mutable std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<std::function<void()>> queue_;
    bool stopping_ = false;
    std::vector<std::thread> threads_;
};

}  // namespace cup::daemon
