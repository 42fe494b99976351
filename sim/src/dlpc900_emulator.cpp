// The emulated DLPC900's USB side: connections, the input-report queue with its latency, and
// the faults (dmd_emulator.h). The commands themselves are the controller's.

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <mutex>

#include <cup/sim/dmd_emulator.h>

#include "dlpc900_command_assembler.h"
#include "dlpc900_controller.h"
#include "dlpc900_faults.h"

namespace cup::sim {

using drivers::Clock;
using HidInputReport = dlpc900::InputReport;

struct Dlpc900Emulator::Impl {
    explicit Impl(Dlpc900EmulatorConfig c) : config(std::move(c)), controller(config) {
        controller.powerOn();
    }

    // The reports a reply takes, as the controller sends them: header, data, zero padding.
    static std::vector<HidInputReport> reportsOf(const ControllerReply& reply) {
        std::vector<std::uint8_t> stream = {reply.flags, reply.sequence,
                                            static_cast<std::uint8_t>(reply.data.size() & 0xFF),
                                            static_cast<std::uint8_t>(reply.data.size() >> 8)};
        stream.insert(stream.end(), reply.data.begin(), reply.data.end());
        std::vector<HidInputReport> reports;
        for (std::size_t at = 0; at < stream.size(); at += dlpc900::kReportBytes) {
            HidInputReport report{};
            const std::size_t n = std::min(dlpc900::kReportBytes, stream.size() - at);
            std::copy_n(stream.begin() + static_cast<std::ptrdiff_t>(at), n, report.begin());
            reports.push_back(report);
        }
        return reports;
    }

    // Every call that meets an unplugged device uses up one hit of the fault.
    bool unpluggedHit() { return faults.hit(DmdFault::kDisconnect).has_value(); }

    void killConnections() {
        connection = 0;
        replies.clear();
        assembler.reset();
        replyReady.notify_all();
    }

    void handle(const AssembledCommand& command) {
        const bool wantsReply = (command.flags & dlpc900::kFlagReplyWanted) != 0;
        const auto nak = wantsReply ? faults.hit(DmdFault::kProtocolError) : std::nullopt;
        std::optional<ControllerReply> reply;
        if (nak) {
            const auto code = *nak > 0 && *nak <= 255
                                  ? static_cast<dlpc900::ErrorCode>(*nak)
                                  : dlpc900::ErrorCode::kDeviceFailure;
            reply = controller.reject(command, code, "injected fault: protocol_error");
        } else {
            reply = controller.execute(command);
        }
        if (!reply) return;
        if (faults.hit(DmdFault::kNoReply)) return;
        const auto latency = std::max<std::int64_t>(0, faults.hit(DmdFault::kLatency).value_or(0));
        const auto due = Clock::now() + drivers::Milliseconds{latency};
        if (const auto stale = faults.hit(DmdFault::kStaleReply)) {
            HidInputReport old = lastReply.value_or(HidInputReport{});
            if (!lastReply) {  // nothing answered yet: an old-looking reply to the previous seq
                old[0] = static_cast<std::uint8_t>(dlpc900::kFlagRead | dlpc900::kFlagReplyWanted);
                old[1] = static_cast<std::uint8_t>(command.sequence - 1);
            }
            for (std::int64_t k = 0; k < std::max<std::int64_t>(1, *stale); ++k) {
                replies.push_back({due, old});
            }
        }
        const auto reports = reportsOf(*reply);
        for (const auto& report : reports) replies.push_back({due, report});
        lastReply = reports.front();
        ++repliesSent;
        replyReady.notify_all();
    }

    struct Pending {
        Clock::time_point due;
        HidInputReport report;
    };

    Dlpc900EmulatorConfig config;
    mutable std::mutex mutex;
    std::condition_variable replyReady;
    Dlpc900Controller controller;
    Dlpc900CommandAssembler assembler;
    Dlpc900FaultBook faults;
    std::deque<Pending> replies;  // the host's input-report queue
    std::optional<HidInputReport> lastReply;
    std::uint64_t connection = 0;  // the live connection; 0: none
    std::uint64_t nextConnection = 1;
    std::uint64_t reportsReceived = 0;
    std::uint64_t repliesSent = 0;
};

Dlpc900Emulator::Dlpc900Emulator(Dlpc900EmulatorConfig config)
    : impl_(std::make_unique<Impl>(std::move(config))) {}

Dlpc900Emulator::~Dlpc900Emulator() = default;

std::optional<std::uint64_t> Dlpc900Emulator::openConnection() {
    std::lock_guard lock(impl_->mutex);
    if (impl_->unpluggedHit()) return std::nullopt;
    impl_->killConnections();  // one host at a time; a fresh open starts with an empty queue
    impl_->connection = impl_->nextConnection++;
    return impl_->connection;
}

bool Dlpc900Emulator::connectionAlive(std::uint64_t connection) const {
    std::lock_guard lock(impl_->mutex);
    return connection != 0 && connection == impl_->connection &&
           !impl_->faults.active(DmdFault::kDisconnect);
}

bool Dlpc900Emulator::hostWrite(std::uint64_t connection, const dlpc900::OutputReport& report) {
    std::lock_guard lock(impl_->mutex);
    if (impl_->unpluggedHit() || connection == 0 || connection != impl_->connection) return false;
    ++impl_->reportsReceived;
    if (auto command = impl_->assembler.feed(report)) impl_->handle(*command);
    return true;
}

Dlpc900Emulator::ReadResult Dlpc900Emulator::hostRead(std::uint64_t connection,
                                                      HidInputReport& report,
                                                      drivers::Deadline deadline) {
    std::unique_lock lock(impl_->mutex);
    if (impl_->unpluggedHit()) return ReadResult::kDisconnected;
    while (true) {
        if (connection == 0 || connection != impl_->connection) return ReadResult::kDisconnected;
        const auto now = Clock::now();
        if (!impl_->replies.empty() && impl_->replies.front().due <= now) {
            report = impl_->replies.front().report;
            impl_->replies.pop_front();
            return ReadResult::kReport;
        }
        if (now >= deadline) return ReadResult::kTimeout;
        auto wakeAt = deadline;
        if (!impl_->replies.empty()) wakeAt = std::min(wakeAt, impl_->replies.front().due);
        impl_->replyReady.wait_until(lock, wakeAt);
    }
}

std::optional<Clock::time_point> Dlpc900Emulator::nextReplyDue(std::uint64_t connection) const {
    std::lock_guard lock(impl_->mutex);
    if (connection != impl_->connection || impl_->replies.empty()) return std::nullopt;
    return impl_->replies.front().due;
}

bool Dlpc900Emulator::takeDueReply(std::uint64_t connection, HidInputReport& report) {
    std::lock_guard lock(impl_->mutex);
    if (connection != impl_->connection || impl_->replies.empty() ||
        impl_->replies.front().due > Clock::now()) {
        return false;
    }
    report = impl_->replies.front().report;
    impl_->replies.pop_front();
    return true;
}

std::optional<drivers::BitPattern> Dlpc900Emulator::displayedPattern() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->controller.displayed();
}

std::optional<core::Image> Dlpc900Emulator::displayedMask() const {
    auto pattern = displayedPattern();
    if (!pattern) return std::nullopt;
    return drivers::toImage(*pattern);
}

Dlpc900Snapshot Dlpc900Emulator::snapshot() const {
    std::lock_guard lock(impl_->mutex);
    Dlpc900Snapshot snapshot;
    impl_->controller.fillSnapshot(snapshot);
    snapshot.reportsReceived = impl_->reportsReceived;
    snapshot.repliesSent = impl_->repliesSent;
    return snapshot;
}

const Dlpc900EmulatorConfig& Dlpc900Emulator::config() const { return impl_->config; }

void Dlpc900Emulator::injectFault(DmdFault fault, std::int64_t value,
                                  std::optional<std::int64_t> count) {
    std::lock_guard lock(impl_->mutex);
    impl_->faults.inject(fault, value, count);
    if (fault == DmdFault::kDisconnect && impl_->faults.active(fault)) impl_->killConnections();
    impl_->replyReady.notify_all();
}

void Dlpc900Emulator::clearFaults() {
    std::lock_guard lock(impl_->mutex);
    impl_->faults.clear();
    impl_->replyReady.notify_all();
}

std::vector<DmdFaultState> Dlpc900Emulator::activeFaults() const {
    std::lock_guard lock(impl_->mutex);
    return impl_->faults.list();
}

void Dlpc900Emulator::powerCycle() {
    std::lock_guard lock(impl_->mutex);
    impl_->controller.powerOn();
    impl_->lastReply.reset();
    impl_->killConnections();
}

}  // namespace cup::sim
