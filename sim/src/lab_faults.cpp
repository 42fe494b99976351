// sim.inject_fault / sim.clear_faults: the API's faults put onto each simulated device's own
// knobs, so that they act below the real drivers.

#include <algorithm>
#include <array>
#include <string_view>
#include <vector>

#include "lab_impl.h"

namespace cup::sim {

namespace {

using Json = nlohmann::json;

constexpr std::int64_t kMaxLatencyMs = 600000;

struct DeviceFaults {
    std::string_view device;
    std::string_view what;  // for messages
    std::vector<std::string_view> faults;
};

// What each device can suffer. The camera's packet_loss and the stage's exception are knobs
// beyond API.md's list; a streak `disconnect` drops the connections once (the unit itself
// stays up, as HPD-TA does when its client goes).
const std::array<DeviceFaults, 4> kSupported{{
    {"camera", "camera", {"latency_ms", "drop_frames", "no_reply", "disconnect", "packet_loss"}},
    {"dmd", "DMD", {"latency_ms", "no_reply", "disconnect", "protocol_error", "stale_reply"}},
    {"stage",
     "stage",
     {"latency_ms", "no_reply", "disconnect", "protocol_error", "exception", "stale_reply"}},
    {"streak",
     "streak unit",
     {"latency_ms", "no_reply", "disconnect", "protocol_error", "stale_reply"}},
}};

std::string joined(const std::vector<std::string_view>& names) {
    std::string out;
    for (std::string_view n : names) out += (out.empty() ? "" : ", ") + std::string(n);
    return out;
}

Expected<const DeviceFaults*> supportedBy(const std::string& device, const std::string& fault) {
    const auto it = std::find_if(kSupported.begin(), kSupported.end(),
                                 [&](const DeviceFaults& d) { return d.device == device; });
    if (it == kSupported.end()) {
        return Error::invalidParams("device", "one of camera, dmd, stage, streak", device);
    }
    if (std::find(it->faults.begin(), it->faults.end(), fault) == it->faults.end()) {
        return Error::invalidParams(
            "fault", "one of " + joined(it->faults) + " for the " + std::string(it->what), fault,
            "the " + std::string(it->what) + " cannot have fault '" + fault +
                "'; the faults it supports: " + joined(it->faults));
    }
    return &*it;
}

Status checkValue(const std::string& fault, std::optional<std::int64_t> value) {
    if (fault == "latency_ms") {
        if (!value || *value < 0 || *value > kMaxLatencyMs) {
            return Error::invalidParams("value", "the added latency in ms, 0 to 600000",
                                        value ? ErrorValue{*value} : ErrorValue{});
        }
    } else if (fault == "packet_loss") {
        if (!value || *value < 0 || *value > 100) {
            return Error::invalidParams("value", "the per cent of packets lost, 0 to 100",
                                        value ? ErrorValue{*value} : ErrorValue{});
        }
    } else if (value && (*value < 0 || *value > 65535)) {
        return Error::invalidParams("value", "a count or code from 0 to 65535", *value);
    }
    return ok();
}

Status checkCount(const std::string& device, const std::string& fault,
                  std::optional<std::int64_t> count) {
    if (!count) return ok();
    if (*count < 1 || *count > 1'000'000'000) {
        return Error::invalidParams("count", "how many calls the fault hits, at least 1", *count);
    }
    const bool uncounted = (device == "camera" && (fault == "no_reply" || fault == "disconnect" ||
                                                   fault == "packet_loss")) ||
                           (device == "streak" && fault == "disconnect");
    if (uncounted) {
        return Error::invalidParams(
            "count",
            "no count: " + device + " " + fault +
                (device == "streak" ? " happens once, at once" : " lasts until sim.clear_faults"),
            *count);
    }
    return ok();
}

Json fault(std::string_view device, std::string_view name, Json value,
           std::optional<std::int64_t> remaining) {
    return Json{{"device", device},
                {"fault", name},
                {"value", std::move(value)},
                {"remaining", remaining ? Json(*remaining) : Json(nullptr)}};
}

std::optional<std::int64_t> untilCleared(std::int64_t count) {
    return count < 0 ? std::nullopt : std::optional<std::int64_t>(count);
}

}  // namespace

Expected<Json> SimLab::injectFault(const std::string& device, const std::string& name,
                                   std::optional<std::int64_t> value,
                                   std::optional<std::int64_t> count) {
    auto supported = supportedBy(device, name);
    if (!supported) return fail(std::move(supported).error());
    CUP_TRY(checkValue(name, value));
    CUP_TRY(checkCount(device, name, count));
    Impl& lab = *impl_;
    if (device == "camera") {
        {
            // Not held while calling the camera: disconnect() joins the thread that renders,
            // and rendering counts frames in this book.
            std::lock_guard lock(lab.cameraFaultsMutex);
            CameraFaultBook& book = lab.cameraFaults;
            if (name == "latency_ms") {
                book.latencyMs = value;
                book.latencyRemaining = count;
            }
            if (name == "no_reply") book.noReply = true;
            if (name == "disconnect") book.disconnected = true;
            if (name == "packet_loss") book.packetLossPercent = value;
        }
        if (name == "latency_ms") {
            lab.camera->setLatency(Milliseconds{*value});
        } else if (name == "drop_frames") {
            lab.camera->dropFrames(count.value_or(value.value_or(-1)));
        } else if (name == "no_reply") {
            lab.camera->setNoReply(true);
        } else if (name == "disconnect") {
            lab.camera->disconnect();
        } else {
            lab.camera->setPacketLoss(static_cast<double>(*value) / 100.0);
        }
    } else if (device == "dmd") {
        auto kind = parseDmdFault(name);
        if (!kind) return fail(std::move(kind).error());
        lab.dmd->injectFault(*kind, value.value_or(0), count);
    } else if (device == "stage") {
        auto kind = parseStageFault(name);
        if (!kind) return fail(std::move(kind).error());
        lab.stage->faults().inject(
            *kind, static_cast<int>(value.value_or(0)),
            count ? std::optional<int>(static_cast<int>(*count)) : std::nullopt);
    } else {
        const std::int64_t hits = count.value_or(-1);
        if (name == "latency_ms") {
            lab.streak->setLatency(Milliseconds{*value}, hits);
        } else if (name == "no_reply") {
            lab.streak->dropReplies(hits);
        } else if (name == "protocol_error") {
            lab.streak->sendProtocolErrors(hits);
        } else if (name == "stale_reply") {
            lab.streak->sendStaleReplies(hits);
        } else {
            lab.streak->disconnectClients();
        }
    }
    return activeFaults();
}

Json SimLab::clearFaults(const std::optional<std::string>& device) {
    Impl& lab = *impl_;
    auto clears = [&](const char* name) { return !device || *device == name; };
    if (clears("camera")) {
        {
            std::lock_guard lock(lab.cameraFaultsMutex);
            lab.cameraFaults = {};
        }
        lab.camera->clearFaults();  // restarts a disconnected camera
    }
    if (clears("dmd")) lab.dmd->clearFaults();
    if (clears("stage")) lab.stage->faults().clear();
    if (clears("streak")) lab.streak->clearFaults();
    return activeFaults();
}

Json SimLab::activeFaults() const {
    const Impl& lab = *impl_;
    Json out = Json::array();
    {
        std::lock_guard lock(lab.cameraFaultsMutex);
        const CameraFaultBook& book = lab.cameraFaults;
        if (book.latencyMs) {
            out.push_back(fault("camera", "latency_ms", *book.latencyMs, book.latencyRemaining));
        }
        if (book.noReply) out.push_back(fault("camera", "no_reply", nullptr, std::nullopt));
        if (book.disconnected) out.push_back(fault("camera", "disconnect", nullptr, std::nullopt));
        if (book.packetLossPercent) {
            out.push_back(fault("camera", "packet_loss", *book.packetLossPercent, std::nullopt));
        }
    }
    if (const std::int64_t drops = lab.camera->faults().dropFrames; drops != 0) {
        out.push_back(fault("camera", "drop_frames", nullptr, untilCleared(drops)));
    }
    for (const DmdFaultState& f : lab.dmd->activeFaults()) {
        out.push_back(fault("dmd", toString(f.fault), f.value, f.remaining));
    }
    for (const StageFault& f : lab.stage->faults().active()) {
        out.push_back(
            fault("stage", apiName(f.kind), f.value,
                  f.remaining ? std::optional<std::int64_t>(*f.remaining) : std::nullopt));
    }
    const StreakUnitServerFaults s = lab.streak->faults();
    if (s.latency.count() > 0 && s.latencyCount != 0) {
        out.push_back(
            fault("streak", "latency_ms", s.latency.count(), untilCleared(s.latencyCount)));
    }
    if (s.noReply != 0)
        out.push_back(fault("streak", "no_reply", nullptr, untilCleared(s.noReply)));
    if (s.protocolError != 0) {
        out.push_back(fault("streak", "protocol_error", nullptr, untilCleared(s.protocolError)));
    }
    if (s.staleReply != 0) {
        out.push_back(fault("streak", "stale_reply", nullptr, untilCleared(s.staleReply)));
    }
    return out;
}

}  // namespace cup::sim
