#pragma once
// The shape every instrument driver shares (STYLE.md, "Drivers"): public non-virtual calls over
// protected do… hooks. The base checks the state, takes the lock, hands the backend a deadline,
// maps failures to typed errors, logs and times; the backend only does the work.
// Thread-safe: every public call holds the device's mutex, so one call runs at a time; a caller
// that cannot get the device within its own timeout gets `busy` instead of waiting forever.

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <cup/core/expected.h>

namespace cup::drivers {

enum class DeviceState { kDisconnected, kConnecting, kReady, kBusy, kFault };
const char* toString(DeviceState state);

using Clock = std::chrono::steady_clock;
using Deadline = Clock::time_point;
using Milliseconds = std::chrono::milliseconds;

// Time left until `deadline`, never negative.
Milliseconds remaining(Deadline deadline);

// What a reconnect did: the desired settings it wrote back to the device, by name.
struct ReconnectReport {
    std::vector<std::string> reapplied;
};

struct DeviceIdentity {
    std::string name;     // config name, e.g. "stage"
    std::string kind;     // camera | dmd | stage | streak
    std::string backend;  // modbus | aravis | remoteex | dlpc900 | …
    std::string address;  // where it is, for people (host:port, USB ids)
};

class Device {
public:
    virtual ~Device() = default;
    Device(const Device&) = delete;
    Device& operator=(const Device&) = delete;

    const DeviceIdentity& identity() const { return identity_; }
    DeviceState state() const;
    std::string lastError() const;
    Milliseconds defaultTimeout() const { return defaultTimeout_; }

    // Opens the connection and applies the desired settings. Idempotent when ready.
    Status connect();
    void disconnect();
    // Drops and reopens the connection, then writes every desired setting again.
    Expected<ReconnectReport> reconnect();

protected:
    Device(DeviceIdentity identity, Milliseconds defaultTimeout);

    virtual Status doConnect(Deadline deadline) = 0;
    virtual void doDisconnect() = 0;
    // Writes the desired settings kept by the backend; returns the names written.
    virtual Expected<std::vector<std::string>> doApplyDesired(Deadline deadline) = 0;

    // Runs one device operation under the lock with a deadline: the device must be ready; it is
    // busy meanwhile; a device_fault or timeout error puts it into fault (the next call then
    // answers device_fault until reconnect). `what` names the operation in errors and logs.
    template <typename Op>
    auto call(const char* what, Milliseconds timeout, Op&& op) -> decltype(op(Deadline{}));

    // Builds errors that name this device.
    Error unavailable(const std::string& why) const;
    Error fault(const std::string& operation, const std::string& why) const;
    Error timeout(const std::string& operation, Milliseconds after) const;
    Error busyError(const std::string& operation, Milliseconds waited) const;

    // For a backend's own threads (a library's heartbeat, a receive loop) that see the device
    // break between calls. Never blocks and never takes the device's lock, so it is safe from a
    // library callback that fires while a call holds the lock or while doDisconnect joins that
    // thread. state() and lastError() show the fault at once, the next call fails with it, and
    // connect/disconnect/reconnect clear it (a backend stops its threads in doDisconnect, so an
    // old connection cannot raise a fault against a new one).
    void raiseFault(const std::string& why);

private:
    Status checkUsable(const char* what) const;  // with mutex_ held
    void noteFailure(const Error& error);       // with mutex_ held
    void absorbRaisedFault();                   // with mutex_ held: a raised fault becomes state_
    void clearRaisedFault();
    bool faultPending() const { return faultRaised_.load(std::memory_order_acquire); }

    DeviceIdentity identity_;
    Milliseconds defaultTimeout_;
    mutable std::timed_mutex mutex_;
    std::atomic<DeviceState> state_{DeviceState::kDisconnected};  // written under mutex_ only
    mutable std::mutex errorMutex_;  // guards lastError_ only
    std::string lastError_;
    void setLastError(std::string why);
    std::atomic<bool> faultRaised_{false};
    mutable std::mutex raisedMutex_;  // guards raisedWhy_ only; never held with mutex_ waiting
    std::string raisedWhy_;
};

template <typename Op>
auto Device::call(const char* what, Milliseconds timeout, Op&& op) -> decltype(op(Deadline{})) {
    std::unique_lock lock(mutex_, std::defer_lock);
    if (!lock.try_lock_for(timeout)) return fail(busyError(what, timeout));
    absorbRaisedFault();
    if (auto usable = checkUsable(what); !usable) return fail(std::move(usable).error());
    state_ = DeviceState::kBusy;
    auto result = op(Clock::now() + timeout);
    if (!result) {
        noteFailure(result.error());
    } else {
        state_ = DeviceState::kReady;
    }
    return result;
}

}  // namespace cup::drivers
