#include <cup/drivers/device.h>

#include <spdlog/spdlog.h>

namespace cup::drivers {

const char* toString(DeviceState state) {
    switch (state) {
        case DeviceState::kDisconnected: return "disconnected";
        case DeviceState::kConnecting: return "connecting";
        case DeviceState::kReady: return "ready";
        case DeviceState::kBusy: return "busy";
        case DeviceState::kFault: return "fault";
    }
    return "unknown";
}

Milliseconds remaining(Deadline deadline) {
    const auto left = std::chrono::duration_cast<Milliseconds>(deadline - Clock::now());
    return left.count() > 0 ? left : Milliseconds{0};
}

Device::Device(DeviceIdentity identity, Milliseconds defaultTimeout)
    : identity_(std::move(identity)), defaultTimeout_(defaultTimeout) {}

// Readers never take the call lock: system.status must answer while a stage move or a frame
// wait holds the device for seconds.
DeviceState Device::state() const {
    const DeviceState now = state_.load();
    const bool wasUsable = now == DeviceState::kReady || now == DeviceState::kBusy;
    if (wasUsable && faultPending()) return DeviceState::kFault;
    return now;
}

std::string Device::lastError() const {
    if (faultPending()) {
        std::lock_guard<std::mutex> raisedLock(raisedMutex_);
        return raisedWhy_;
    }
    std::lock_guard<std::mutex> errorLock(errorMutex_);
    return lastError_;
}

void Device::setLastError(std::string why) {
    std::lock_guard<std::mutex> errorLock(errorMutex_);
    lastError_ = std::move(why);
}

void Device::raiseFault(const std::string& why) {
    {
        std::lock_guard<std::mutex> raisedLock(raisedMutex_);
        if (faultPending()) return;  // the first cause is the one worth reporting
        raisedWhy_ = why;
    }
    faultRaised_.store(true, std::memory_order_release);
    spdlog::warn("{} {}: {}", identity_.kind, identity_.name, why);
}

void Device::absorbRaisedFault() {
    if (!faultPending()) return;
    std::lock_guard<std::mutex> raisedLock(raisedMutex_);
    if (state_ == DeviceState::kReady || state_ == DeviceState::kBusy) {
        state_ = DeviceState::kFault;
        setLastError(raisedWhy_);
    }
}

void Device::clearRaisedFault() {
    std::lock_guard<std::mutex> raisedLock(raisedMutex_);
    faultRaised_.store(false, std::memory_order_release);
    raisedWhy_.clear();
}

Status Device::connect() {
    std::lock_guard<std::timed_mutex> lock(mutex_);
    absorbRaisedFault();
    if (state_ == DeviceState::kReady) return ok();
    // A faulted device still holds its broken connection: close it before opening a new one.
    if (state_ == DeviceState::kFault) doDisconnect();
    clearRaisedFault();
    state_ = DeviceState::kConnecting;
    const Deadline deadline = Clock::now() + defaultTimeout_;
    if (auto opened = doConnect(deadline); !opened) {
        state_ = DeviceState::kDisconnected;
        setLastError(opened.error().message);
        spdlog::warn("{} {}: connect failed: {}", identity_.kind, identity_.name, opened.error().message);
        return opened;
    }
    auto applied = doApplyDesired(deadline);
    if (!applied) {
        doDisconnect();
        state_ = DeviceState::kDisconnected;
        setLastError(applied.error().message);
        return fail(std::move(applied).error());
    }
    state_ = DeviceState::kReady;
    setLastError({});
    spdlog::info("{} {} ready at {}", identity_.kind, identity_.name, identity_.address);
    return ok();
}

void Device::disconnect() {
    std::lock_guard<std::timed_mutex> lock(mutex_);
    if (state_ != DeviceState::kDisconnected) doDisconnect();
    clearRaisedFault();
    state_ = DeviceState::kDisconnected;
}

Expected<ReconnectReport> Device::reconnect() {
    std::lock_guard<std::timed_mutex> lock(mutex_);
    if (state_ != DeviceState::kDisconnected) doDisconnect();
    clearRaisedFault();
    state_ = DeviceState::kConnecting;
    const Deadline deadline = Clock::now() + defaultTimeout_;
    if (auto opened = doConnect(deadline); !opened) {
        state_ = DeviceState::kDisconnected;
        setLastError(opened.error().message);
        return fail(std::move(opened).error());
    }
    auto applied = doApplyDesired(deadline);
    if (!applied) {
        noteFailure(applied.error());
        return fail(std::move(applied).error());
    }
    state_ = DeviceState::kReady;
    setLastError({});
    spdlog::info("{} {} reconnected; re-applied {} setting(s)", identity_.kind, identity_.name,
                 applied->size());
    return ReconnectReport{std::move(*applied)};
}

Status Device::checkUsable(const char* what) const {
    switch (state_.load()) {
        case DeviceState::kReady: return ok();
        case DeviceState::kFault:
            return fault(what, "the device is in fault after: " + lastError() +
                                   "; reconnect it (devices.reconnect)");
        case DeviceState::kBusy: return busyError(what, Milliseconds{0});
        case DeviceState::kDisconnected:
        case DeviceState::kConnecting: break;
    }
    return unavailable(std::string("cannot ") + what + ": it is " + toString(state_.load()));
}

void Device::noteFailure(const Error& error) {
    setLastError(error.message);
    const bool deviceBroke = error.code == ErrorCode::kDeviceFault ||
                             error.code == ErrorCode::kTimeout ||
                             error.code == ErrorCode::kDeviceUnavailable;
    state_ = deviceBroke ? DeviceState::kFault : DeviceState::kReady;
    spdlog::warn("{} {}: {}", identity_.kind, identity_.name, error.message);
}

Error Device::unavailable(const std::string& why) const {
    Error e{ErrorCode::kDeviceUnavailable, identity_.name + " (" + identity_.kind + ") " + why,
            {}};
    e.data["device"] = identity_.name;
    return e;
}

Error Device::fault(const std::string& operation, const std::string& why) const {
    Error e{ErrorCode::kDeviceFault, identity_.name + ": " + operation + " failed: " + why, {}};
    e.data["device"] = identity_.name;
    e.data["operation"] = operation;
    return e;
}

Error Device::busyError(const std::string& operation, Milliseconds waited) const {
    Error e{ErrorCode::kBusy,
            identity_.name + ": cannot " + operation + ": another call has held the device for " +
                std::to_string(waited.count()) + " ms; try again when it finishes",
            {}};
    e.data["device"] = identity_.name;
    return e;
}

Error Device::timeout(const std::string& operation, Milliseconds after) const {
    Error e{ErrorCode::kDeviceFault,
            identity_.name + ": " + operation + " got no answer within " +
                std::to_string(after.count()) + " ms",
            {}};
    e.data["device"] = identity_.name;
    e.data["operation"] = operation;
    e.data["timeout_ms"] = static_cast<std::int64_t>(after.count());
    return e;
}

}  // namespace cup::drivers
