// devices.list / devices.get / devices.configure: each driver's settings and read-back as
// JSON, and JSON settings into each driver.
#include <cup/core/units.h>
#include <cup/daemon/lab.h>

#include <cup/drivers/device_config_fields.h>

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
    using drivers::ConfigFields;
    CUP_TRY(device(name, true));
    auto open = [&](std::initializer_list<std::string_view> known) {
        return ConfigFields::open(settings, "settings", known);
    };
    if (name == "camera") {
        auto f = open({"offset_x", "offset_y", "width", "height", "binning_horizontal",
                       "binning_vertical", "pixel_format", "exposure_us", "trigger"});
        if (!f) return fail(std::move(f).error());
        drivers::CameraSettings s = devices_.camera->desired();
        CUP_TRY(f->read("offset_x", s.offsetX, 0, 65535));
        CUP_TRY(f->read("offset_y", s.offsetY, 0, 65535));
        CUP_TRY(f->read("width", s.width, 1, 65535));
        CUP_TRY(f->read("height", s.height, 1, 65535));
        CUP_TRY(f->read("binning_horizontal", s.binningHorizontal, 1, 16));
        CUP_TRY(f->read("binning_vertical", s.binningVertical, 1, 16));
        std::string format = drivers::toString(s.pixelFormat);
        CUP_TRY(f->readChoice("pixel_format", format, {"Mono8", "Mono16"}));
        s.pixelFormat = format == "Mono8" ? drivers::PixelFormat::kMono8 : drivers::PixelFormat::kMono16;
        double us = units::secondsToUs(s.exposure);
        CUP_TRY(f->read("exposure_us", us, 1, 60e6));
        s.exposure = units::usToSeconds(us);
        std::string trigger = drivers::toString(s.trigger);
        CUP_TRY(f->readChoice("trigger", trigger, {"software", "external"}));
        s.trigger = trigger == "software" ? drivers::TriggerSource::kSoftware
                                          : drivers::TriggerSource::kExternal;
        auto applied = devices_.camera->configure(s);
        if (!applied) return fail(std::move(applied).error());
    } else if (name == "streak") {
        auto f = open({"time_range_ps", "mcp_gain", "mode", "shutter"});
        if (!f) return fail(std::move(f).error());
        drivers::StreakUnitSettings s = devices_.streak->desired();
        double ps = units::secondsToPs(s.timeRange);
        CUP_TRY(f->read("time_range_ps", ps, 1, 1e9));
        s.timeRange = units::psToSeconds(ps);
        CUP_TRY(f->read("mcp_gain", s.mcpGain, 0, 255));
        std::string mode = drivers::toString(s.mode);
        CUP_TRY(f->readChoice("mode", mode, {"Focus", "Operate"}));
        s.mode = mode == "Focus" ? drivers::StreakMode::kFocus : drivers::StreakMode::kOperate;
        std::string shutter = drivers::toString(s.shutter);
        CUP_TRY(f->readChoice("shutter", shutter, {"Open", "Closed"}));
        s.shutter = shutter == "Open" ? drivers::Shutter::kOpen : drivers::Shutter::kClosed;
        auto applied = devices_.streak->configure(s);
        if (!applied) return fail(std::move(applied).error());
    } else if (name == "stage") {
        auto f = open({drivers::kStageVelocityField, drivers::kStageAccelerationField,
                       drivers::kStageSoftLimitsField, drivers::kStageInPositionWindowField,
                       drivers::kStageSettleTimeField});
        if (!f) return fail(std::move(f).error());
        drivers::StageSettings s;
        CUP_TRY(f->read(drivers::kStageVelocityField, s.velocityUmPerS, 1e-3, 1e6));
        CUP_TRY(f->read(drivers::kStageAccelerationField, s.accelerationUmPerS2, 1e-3, 1e8));
        CUP_TRY(f->read(drivers::kStageInPositionWindowField, s.inPositionWindowUm, 1e-4, 1e3));
        std::optional<int> settleMs;
        CUP_TRY(f->read(drivers::kStageSettleTimeField, settleMs, 0, 60000));
        if (settleMs) s.settleTime = drivers::Milliseconds(*settleMs);
        if (f->has(drivers::kStageSoftLimitsField)) {
            std::array<double, 2> limits{};
            CUP_TRY(f->readArray(drivers::kStageSoftLimitsField, limits, -1e6, 1e6));
            if (limits[0] >= limits[1]) {
                return Error::invalidParams(f->field(drivers::kStageSoftLimitsField),
                                            "[min_um, max_um] with min < max",
                                            f->raw(drivers::kStageSoftLimitsField).dump());
            }
            s.softLimitsUm = drivers::StageLimitsUm{limits[0], limits[1]};
        }
        auto applied = devices_.stage->configure(s);
        if (!applied) return fail(std::move(applied).error());
    } else {
        CUP_TRY(open({}));  // the mask is dmd.load_mask's job
    }
    return deviceDetail(name);
}

}  // namespace cup::daemon
