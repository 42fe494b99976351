#include "read_pool.h"

#include <algorithm>

#include "../util/guarded.h"

namespace cup::daemon {

ReadPool::ReadPool(std::size_t threads, std::size_t maxQueued) : maxQueued_(maxQueued) {
    for (std::size_t k = 0; k < std::max<std::size_t>(threads, 1); ++k) {
        threads_.emplace_back([this] { run(); });
    }
}

ReadPool::~ReadPool() { shutdown(); }

Status ReadPool::submit(std::function<void()> task) {
    {
        std::lock_guard lock(mutex_);
        if (stopping_) return Error{ErrorCode::kInvalidState, "the daemon is shutting down", {}};
        if (queue_.size() >= maxQueued_) {
            return Error::limitExceeded("read queue", static_cast<double>(maxQueued_),
                                        static_cast<double>(queue_.size() + 1),
                                        std::to_string(maxQueued_) +
                                            " reads are waiting already; try again shortly");
        }
        queue_.push_back(std::move(task));
    }
    wake_.notify_one();
    return ok();
}

void ReadPool::shutdown() {
    std::deque<std::function<void()>> dropped;
    {
        std::lock_guard lock(mutex_);
        if (stopping_ && threads_.empty()) return;
        stopping_ = true;
        dropped.swap(queue_);
    }
    wake_.notify_all();
    for (auto& t : threads_) {
        if (t.joinable()) t.join();
    }
    threads_.clear();
    // Tasks answer their callers: run what was queued on this thread rather than leave a
    // client waiting for a reply that never comes.
    for (auto& task : dropped) guarded("reader", task);
}

std::size_t ReadPool::queued() const {
    std::lock_guard lock(mutex_);
    return queue_.size();
}

void ReadPool::run() {
    while (true) {
        std::function<void()> task;
        {
            std::unique_lock lock(mutex_);
            wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
            if (stopping_) return;
            task = std::move(queue_.front());
            queue_.pop_front();
        }
        guarded("reader", task);
    }
}

}  // namespace cup::daemon
