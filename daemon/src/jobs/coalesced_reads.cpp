#include "coalesced_reads.h"

#include <cup/daemon/event_bus.h>

namespace cup::daemon {

void CoalescedReads::read(const std::string& key, std::function<Expected<Json>()> work, Reply reply,
                          ReadPool& pool) {
    {
        std::lock_guard lock(mutex_);
        Slot& slot = slots_[key];
        if (slot.inFlight) {
            if (slot.last) {
                Json stale = *slot.last;
                stale["stale"] = true;
                reply(std::move(stale));  // replies only post to the io thread: safe under the lock
                return;
            }
            if (slot.waiters.size() >= maxWaiters_) {
                reply(Error::limitExceeded("waiting reads", static_cast<double>(maxWaiters_),
                                           static_cast<double>(slot.waiters.size() + 1),
                                           "too many reads of " + key + " wait for the instrument; try again"));
                return;
            }
            slot.waiters.push_back(std::move(reply));
            return;
        }
        slot.inFlight = true;
        slot.waiters.push_back(std::move(reply));
    }
    auto queued = pool.submit([this, key, work = std::move(work)] {
        Expected<Json> result = Error::internal("the read of " + key + " did not run");
        try {
            result = work();
        } catch (const std::exception& e) {
            result = Error::internal("the read of " + key + " failed unexpectedly: " + e.what());
        }
        finish(key, std::move(result));
    });
    if (!queued) finish(key, fail(std::move(queued).error()));
}

void CoalescedReads::finish(const std::string& key, Expected<Json> result) {
    std::vector<Reply> waiters;
    {
        std::lock_guard lock(mutex_);
        Slot& slot = slots_[key];
        slot.inFlight = false;
        waiters.swap(slot.waiters);
        if (result && result->is_object()) {
            (*result)["read_at"] = isoTimeNow();
            slot.last = *result;
        }
    }
    for (auto& reply : waiters) reply(result);
}

}  // namespace cup::daemon
