#pragma once
// One instrument read in flight per key (devices.get camera, stage.get, …): a client that asks
// while one runs gets the last value read, marked with its time and "stale", or waits for the
// running read when there is none yet. So 100 observers polling a hung camera cost one device
// call at a time, not 100, and are answered as soon as that one call returns or times out.
// Thread-safe.

#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

#include "read_pool.h"

namespace cup::daemon {

class CoalescedReads {
public:
    using Json = nlohmann::json;
    using Reply = std::function<void(Expected<Json>)>;

    explicit CoalescedReads(std::size_t maxWaiters = 1024) : maxWaiters_(maxWaiters) {}

    // Answers `reply` (on some thread, exactly once) with an object result of `work` plus
    // "read_at" (and "stale": true when it was the last value, not a fresh read).
    void read(const std::string& key, std::function<Expected<Json>()> work, Reply reply, ReadPool& pool);

private:
    struct Slot {
        bool inFlight = false;
        std::vector<Reply> waiters;
        std::optional<Json> last;
    };
    void finish(const std::string& key, Expected<Json> result);

    const std::size_t maxWaiters_;
    std::mutex mutex_;
    std::map<std::string, Slot> slots_;
};

}  // namespace cup::daemon
