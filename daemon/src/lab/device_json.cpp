// devices.list / devices.get / devices.configure: each driver's settings and read-back as
// JSON, and JSON settings into each driver.
#include <cup/core/units.h>
#include <cup/daemon/lab.h>

#include "../util/json_fields.h"

namespace cup::daemon {

namespace {

using drivers::DeviceState;

Json cameraSettingsJson(const drivers::CameraSettings& s) {
    Json j{{"offset_x", s.offsetX},
           {"offset_y", s.offsetY},
           {"width", s.width},
           {"height", s.height},
           {"binning_horizontal", s.binningHorizontal},
           {"binning_vertical", s.binningVertical},
           {"pixel_format", drivers::toString(s.pixelFormat)},
           {"exposure_us", units::secondsToUs(s.exposure)},
           {"trigger", drivers::toString(s.trigger)}};
    if (s.streakTimeRange) j["streak_time_range_ps"] = units::secondsToPs(*s.streakTimeRange);
    if (s.mcpGain) j["mcp_gain"] = *s.mcpGain;
    if (s.streakMode) j["streak_mode"] = drivers::toString(*s.streakMode);
    return j;
}

Json streakSettingsJson(const drivers::StreakUnitSettings& s) {
    return {{"time_range_ps", units::secondsToPs(s.timeRange)},
            {"mcp_gain", s.mcpGain},
            {"mode", drivers::toString(s.mode)},
            {"shutter", drivers::toString(s.shutter)}};
}

Json stageSettingsJson(const drivers::StageSettings& s) {
    Json j = Json::object();
    if (s.velocityUmPerS) j[drivers::kStageVelocityField] = *s.velocityUmPerS;
    if (s.accelerationUmPerS2) j[drivers::kStageAccelerationField] = *s.accelerationUmPerS2;
    if (s.softLimitsUm) j[drivers::kStageSoftLimitsField] = {s.softLimitsUm->minUm, s.softLimitsUm->maxUm};
    if (s.inPositionWindowUm) j[drivers::kStageInPositionWindowField] = *s.inPositionWindowUm;
    if (s.settleTime) j[drivers::kStageSettleTimeField] = s.settleTime->count();
    return j;
}

Json stageStatusJson(const drivers::StageStatus& s) {
    return {{"position_um", s.positionUm},     {"target_um", s.targetUm},
            {"delay_fs", s.delayFs},           {"zero_position_um", s.zeroPositionUm},
            {"enabled", s.enabled},            {"moving", s.moving},
            {"in_position", s.inPosition},     {"homed", s.homed},
            {"homing", s.homing},              {"error", s.error},
            {"error_code", s.errorCode},       {"at_negative_limit", s.atNegativeLimit},
            {"at_positive_limit", s.atPositiveLimit}};
}

Json dmdMaskJson(const std::optional<drivers::DmdMaskInfo>& m) {
    if (!m) return nullptr;
    return {{"width", m->width},
            {"height", m->height},
            {"origin", {m->origin.row, m->origin.column}},
            {"seed", m->seed ? Json(*m->seed) : Json(nullptr)},
            {"fill", m->fill ? Json(*m->fill) : Json(nullptr)},
            {"mask_sha256", m->sha256},
            {"displaying", m->displaying},
            {"upload_seconds", m->upload.seconds},
            {"upload_bytes", m->upload.imageBytes}};
}

bool ready(const drivers::Device& d) {
    return d.state() == DeviceState::kReady || d.state() == DeviceState::kBusy;
}

// A read-back failure is part of the answer (the device is in trouble), not an error of
// devices.get itself.
template <typename T, typename F>
Json readBackOrError(const drivers::Device& d, F&& read, T&& toJson) {
    if (!ready(d)) return nullptr;
    auto value = read();
    if (!value) return Json{{"error", value.error().message}};
    return toJson(*value);
}

}  // namespace

Json Lab::deviceList() const {
    Json list = Json::array();
    for (const char* name : {"camera", "streak", "dmd", "stage"}) {
        auto d = device(name);
        if (!d) continue;
        const auto& id = (*d)->identity();
        Json info = Json::object();
        if (!(*d)->lastError().empty()) info["last_error"] = (*d)->lastError();
        list.push_back({{"name", id.name},
                        {"kind", id.kind},
                        {"backend", id.backend},
                        {"state", drivers::toString((*d)->state())},
                        {"address", id.address},
                        {"info", info}});
    }
    return list;
}

Expected<Json> Lab::deviceDetail(const std::string& name) const {
    auto d = device(name);
    if (!d) return fail(std::move(d).error());
    const auto& id = (*d)->identity();
    Json j{{"name", id.name},
           {"kind", id.kind},
           {"backend", id.backend},
           {"state", drivers::toString((*d)->state())},
           {"address", id.address},
           {"last_error", (*d)->lastError()}};
    if (name == "camera") {
        auto* c = devices_.camera.get();
        j["settings"] = cameraSettingsJson(c->desired());
        j["read_back"] = readBackOrError(*c, [c] { return c->readBack(); }, cameraSettingsJson);
        j["info"] = readBackOrError(*c, [c] { return c->info(); }, [](const drivers::CameraInfo& i) {
            return Json{{"vendor", i.vendor},
                        {"model", i.model},
                        {"device_id", i.deviceId},
                        {"version", i.version},
                        {"sensor_width", i.sensorWidth},
                        {"sensor_height", i.sensorHeight},
                        {"streak_features", i.hasStreakFeatures},
                        {"controller", i.isController}};
        });
        const auto st = c->statistics();
        j["stream"] = {{"completed", st.completed},
                       {"failures", st.failures},
                       {"underruns", st.underruns},
                       {"missing_packets", st.missingPackets},
                       {"resent_packets", st.resentPackets},
                       {"delivered", st.delivered},
                       {"dropped_queue_full", st.droppedQueueFull}};
    } else if (name == "streak") {
        auto* s = devices_.streak.get();
        j["settings"] = streakSettingsJson(s->desired());
        j["read_back"] = readBackOrError(*s, [s] { return s->readBack(); }, streakSettingsJson);
    } else if (name == "stage") {
        auto* s = devices_.stage.get();
        j["settings"] = stageSettingsJson(s->desiredSettings());
        j["zero_position_um"] = s->zeroPositionUm();
        j["read_back"] = readBackOrError(*s, [s] { return s->status(); }, stageStatusJson);
    } else if (name == "dmd") {
        auto* m = devices_.dmd.get();
        j["settings"] = {{"mask_width", m->settings().maskWidth},
                         {"mask_height", m->settings().maskHeight},
                         {"mirrors", {m->settings().geometry.height, m->settings().geometry.width}}};
        j["mask"] = dmdMaskJson(m->mask());
        j["read_back"] = readBackOrError(*m, [m] { return m->status(); }, [](const drivers::DmdStatus& s) {
            return Json{{"sequencer_running", s.sequencerRunning},
                        {"parked", s.parked},
                        {"displaying", s.displaying},
                        {"stale_reports_discarded", s.staleReportsDiscarded},
                        {"firmware", s.firmware}};
        });
    }
    return j;
}

Expected<Json> Lab::configureDevice(const std::string& name, const Json& settings) {
    CUP_TRY(device(name, true));
    const JsonFields f(settings, "settings");
    if (name == "camera") {
        CUP_TRY(f.check({"offset_x", "offset_y", "width", "height", "binning_horizontal",
                         "binning_vertical", "pixel_format", "exposure_us", "trigger"}));
        drivers::CameraSettings s = devices_.camera->desired();
        if (f.has("offset_x")) CUP_ASSIGN(s.offsetX, f.integer("offset_x", 0, 65535));
        if (f.has("offset_y")) CUP_ASSIGN(s.offsetY, f.integer("offset_y", 0, 65535));
        if (f.has("width")) CUP_ASSIGN(s.width, f.integer("width", 1, 65535));
        if (f.has("height")) CUP_ASSIGN(s.height, f.integer("height", 1, 65535));
        if (f.has("binning_horizontal")) CUP_ASSIGN(s.binningHorizontal, f.integer("binning_horizontal", 1, 16));
        if (f.has("binning_vertical")) CUP_ASSIGN(s.binningVertical, f.integer("binning_vertical", 1, 16));
        if (f.has("pixel_format")) {
            std::string format;
            CUP_ASSIGN(format, f.choice("pixel_format", {"Mono8", "Mono16"}));
            s.pixelFormat = format == "Mono8" ? drivers::PixelFormat::kMono8 : drivers::PixelFormat::kMono16;
        }
        if (f.has("exposure_us")) {
            double us = 0;
            CUP_ASSIGN(us, f.number("exposure_us", 1, 60e6));
            s.exposure = units::usToSeconds(us);
        }
        if (f.has("trigger")) {
            std::string trigger;
            CUP_ASSIGN(trigger, f.choice("trigger", {"software", "external"}));
            s.trigger = trigger == "software" ? drivers::TriggerSource::kSoftware
                                              : drivers::TriggerSource::kExternal;
        }
        auto applied = devices_.camera->configure(s);
        if (!applied) return fail(std::move(applied).error());
    } else if (name == "streak") {
        CUP_TRY(f.check({"time_range_ps", "mcp_gain", "mode", "shutter"}));
        drivers::StreakUnitSettings s = devices_.streak->desired();
        if (f.has("time_range_ps")) {
            double ps = 0;
            CUP_ASSIGN(ps, f.number("time_range_ps", 1, 1e9));
            s.timeRange = units::psToSeconds(ps);
        }
        if (f.has("mcp_gain")) CUP_ASSIGN(s.mcpGain, f.integer("mcp_gain", 0, 255));
        if (f.has("mode")) {
            std::string mode;
            CUP_ASSIGN(mode, f.choice("mode", {"Focus", "Operate"}));
            s.mode = mode == "Focus" ? drivers::StreakMode::kFocus : drivers::StreakMode::kOperate;
        }
        if (f.has("shutter")) {
            std::string shutter;
            CUP_ASSIGN(shutter, f.choice("shutter", {"Open", "Closed"}));
            s.shutter = shutter == "Open" ? drivers::Shutter::kOpen : drivers::Shutter::kClosed;
        }
        auto applied = devices_.streak->configure(s);
        if (!applied) return fail(std::move(applied).error());
    } else if (name == "stage") {
        CUP_TRY(f.check({drivers::kStageVelocityField, drivers::kStageAccelerationField,
                         drivers::kStageSoftLimitsField, drivers::kStageInPositionWindowField,
                         drivers::kStageSettleTimeField}));
        drivers::StageSettings s;
        if (f.has(drivers::kStageVelocityField)) CUP_ASSIGN(s.velocityUmPerS, f.number(drivers::kStageVelocityField, 1e-3, 1e6));
        if (f.has(drivers::kStageAccelerationField)) CUP_ASSIGN(s.accelerationUmPerS2, f.number(drivers::kStageAccelerationField, 1e-3, 1e8));
        if (f.has(drivers::kStageInPositionWindowField)) CUP_ASSIGN(s.inPositionWindowUm, f.number(drivers::kStageInPositionWindowField, 1e-4, 1e3));
        if (f.has(drivers::kStageSettleTimeField)) {
            int ms = 0;
            CUP_ASSIGN(ms, f.integer(drivers::kStageSettleTimeField, 0, 60000));
            s.settleTime = drivers::Milliseconds(ms);
        }
        if (f.has(drivers::kStageSoftLimitsField)) {
            const Json& l = settings.at(drivers::kStageSoftLimitsField);
            if (!l.is_array() || l.size() != 2 || !l[0].is_number() || !l[1].is_number() ||
                l[0].get<double>() >= l[1].get<double>()) {
                return Error::invalidParams(f.field(drivers::kStageSoftLimitsField),
                                            "[min_um, max_um] with min < max", l.dump());
            }
            s.softLimitsUm = drivers::StageLimitsUm{l[0].get<double>(), l[1].get<double>()};
        }
        auto applied = devices_.stage->configure(s);
        if (!applied) return fail(std::move(applied).error());
    } else {
        CUP_TRY(f.check({}));  // the mask is dmd.load_mask's job
    }
    return deviceDetail(name);
}

}  // namespace cup::daemon
