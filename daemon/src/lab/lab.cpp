#include <cup/daemon/lab.h>

#include <cmath>

#include <spdlog/spdlog.h>

#include <cup/core/units.h>
#include <cup/sim/lab.h>
#include <cup/sim/streak_settings.h>

#include <cup/drivers/device_config_fields.h>

#include "../util/guarded.h"

namespace cup::daemon {

namespace {

constexpr const char* kDeviceNames[] = {"camera", "streak", "dmd", "stage"};

// The `cup` block of a lab config: the geometry the lab's optics give (the simulated lab takes
// it from its world instead).
Status readGeometry(const Json& cup, CupGeometry& geometry, std::uint64_t& maskSeed,
                    double& maskFill) {
    if (cup.is_null()) return ok();
    auto opened = drivers::ConfigFields::open(
        cup, "cup",
        {"frames", "height", "width", "shear_px_per_frame", "mask_seed", "mask_fill",
         "time_range_ps", "mcp_gain", "gain_adu_per_e", "excess_noise_factor", "read_noise_e"});
    if (!opened) return fail(std::move(opened).error());
    const drivers::ConfigFields& f = *opened;
    CUP_TRY(f.read("frames", geometry.frames, 2, 1024));
    CUP_TRY(f.read("height", geometry.height, 8, 4096));
    CUP_TRY(f.read("width", geometry.width, 8, 4096));
    CUP_TRY(f.read("shear_px_per_frame", geometry.shearPixelsPerFrame, 0.1, 16));
    CUP_TRY(f.read("mask_seed", maskSeed));
    CUP_TRY(f.read("mask_fill", maskFill, 0.01, 0.99));
    CUP_TRY(f.read("time_range_ps", geometry.timeRangePs, 1, 1e9));
    CUP_TRY(f.read("mcp_gain", geometry.mcpGain, 0, 255));
    CUP_TRY(f.read("gain_adu_per_e", geometry.gainAduPerE, 1e-4, 1e4));
    CUP_TRY(f.read("excess_noise_factor", geometry.excessNoiseFactor, 1, 10));
    CUP_TRY(f.read("read_noise_e", geometry.readNoiseE, 0, 1e4));
    return ok();
}

}  // namespace

std::size_t CupGeometry::sensorRows() const {
    return height + static_cast<std::size_t>(
                        std::ceil(shearPixelsPerFrame * static_cast<double>(frames - 1) - 1e-9));
}

Lab::Lab(EventBus& bus) : bus_(bus) {}

Expected<std::unique_ptr<Lab>> Lab::open(const DaemonConfig& config, EventBus& bus) {
    std::unique_ptr<Lab> lab(new Lab(bus));
    Json devices = config.devices;
    if (!config.sim.is_null()) {
        auto simConfig = sim::parseSimLabConfig(config.sim, "sim");
        if (!simConfig) return fail(std::move(simConfig).error());
        auto started = sim::SimLab::start(std::move(*simConfig));
        if (!started) {
            Error e = std::move(started).error();
            e.message = "cannot start the simulated lab: " + e.message;
            return fail(std::move(e));
        }
        lab->sim_ = std::move(*started);
        devices = lab->sim_->deviceConfig();
        const sim::WorldConfig world = lab->sim_->worldConfig();
        lab->geometry_.frames = world.geometry.frames;
        lab->geometry_.height = world.geometry.height;
        lab->geometry_.width = world.geometry.width;
        // The nominal sweep, as a lab's `cup` block names it: the world's shear_px_per_frame
        // is the design value; how the tube departs from it (sweep_speed_error,
        // sweep_nonlinearity, focus_row_offset_px) stays in the world, for calibrate.sweep.
        lab->geometry_.shearPixelsPerFrame = world.geometry.shearPixelsPerFrame;
        const sim::StreakSettings streak = sim::defaultStreakSettings(world);
        lab->geometry_.timeRangePs = units::secondsToPs(streak.timeRange);
        lab->geometry_.mcpGain = streak.mcpGain;
        // The sensor's noise is not copied from the world: a lab knows it only by measuring
        // it (calibrate.gain); until then the nominal values of CupGeometry stand in.
        // The world's source is the configured one, so that the scene and the analysis agree
        // until someone changes one of them (sim.* can make them disagree on purpose).
        lab->source_.l1 = world.source.l1;
        lab->source_.l2 = world.source.l2;
        lab->source_.tauPs = units::secondsToPs(world.source.tau);
        lab->source_.tau0Fs = units::secondsToFs(world.source.tau0);
    } else {
        CUP_TRY(readGeometry(config.cup, lab->geometry_, lab->defaultMaskSeed_,
                             lab->defaultMaskFill_));
    }
    auto source = updateSource(lab->source_, config.source, "source");
    if (!source) return fail(std::move(source).error());
    lab->source_ = *source;
    if (lab->sim_) {
        sim::SourceConfig scene = lab->sim_->worldConfig().source;
        scene.l1 = lab->source_.l1;
        scene.l2 = lab->source_.l2;
        scene.tau = units::psToSeconds(lab->source_.tauPs);
        scene.tau0 = units::fsToSeconds(lab->source_.tau0Fs);
        CUP_TRY(lab->sim_->configureSource(scene));
    }

    if (!devices.is_null()) {
        auto parsed = drivers::parseDeviceConfig(devices, "devices");
        if (!parsed) return fail(std::move(parsed).error());
        lab->deviceConfig_ = std::move(*parsed);
        auto made = drivers::makeLabDevices(lab->deviceConfig_);
        if (!made) return fail(std::move(made).error());
        lab->devices_ = std::move(*made);
    }
    lab->monitor_ = std::thread([raw = lab.get()] { raw->monitor(); });
    return lab;
}

Lab::~Lab() {
    {
        std::lock_guard lock(monitorMutex_);
        stopping_ = true;
    }
    monitorCv_.notify_all();
    if (monitor_.joinable()) monitor_.join();
    // The streak tube's safety rule holds on the way out too (DEVICES.md: MCP gain to 0 on
    // stop); a device that is not connected simply refuses.
    if (devices_.streak && devices_.streak->state() == drivers::DeviceState::kReady) {
        (void)devices_.streak->safeStop();
    }
    devices_ = {};  // the drivers go before the simulated devices they talk to
    sim_.reset();
}

void Lab::connectAll() {
    for (const char* name : kDeviceNames) {
        auto d = device(name);
        if (!d) continue;  // not configured
        if (auto connected = (*d)->connect(); !connected) {
            spdlog::warn("{} did not connect: {} (the daemon runs on; devices.connect retries)",
                         name, connected.error().message);
        } else {
            spdlog::info("{} connected ({})", name, (*d)->identity().address);
        }
    }
}

Expected<drivers::Device*> Lab::device(const std::string& name, bool usable) const {
    drivers::Device* d = nullptr;
    if (name == "camera") {
        d = devices_.camera.get();
    } else if (name == "stage") {
        d = devices_.stage.get();
    } else if (name == "streak") {
        d = devices_.streak.get();
    } else if (name == "dmd") {
        d = devices_.dmd.get();
    } else {
        return Error::invalidParams("name", "one of camera, streak, dmd, stage", name);
    }
    if (d == nullptr) {
        Error e{ErrorCode::kDeviceUnavailable,
                "the " + name + " is not configured: add it to the config's devices block", {}};
        e.data["device"] = name;
        return e;
    }
    if (usable && d->state() == drivers::DeviceState::kDisconnected) {
        Error e{ErrorCode::kDeviceUnavailable,
                "the " + name + " is disconnected" +
                    (d->lastError().empty() ? "" : " (" + d->lastError() + ")") +
                    "; check it and call devices.connect {\"name\": \"" + name + "\"}",
                {}};
        e.data["device"] = name;
        e.data["state"] = std::string(drivers::toString(d->state()));
        return e;
    }
    return d;
}

Json Lab::deviceStates() const {
    Json states = Json::object();
    for (const char* name : kDeviceNames) {
        auto d = device(name);
        states[name] = d ? drivers::toString((*d)->state()) : "not_configured";
    }
    return states;
}

SourceState Lab::source() const {
    std::lock_guard lock(sourceMutex_);
    return source_;
}

Expected<SourceState> Lab::configureSource(const Json& changes) {
    std::lock_guard lock(sourceMutex_);
    auto updated = updateSource(source_, changes, "");
    if (!updated) return fail(std::move(updated).error());
    if (sim_) {
        sim::SourceConfig scene = sim_->worldConfig().source;
        scene.l1 = updated->l1;
        scene.l2 = updated->l2;
        scene.tau = units::psToSeconds(updated->tauPs);
        scene.tau0 = units::fsToSeconds(updated->tau0Fs);
        CUP_TRY(sim_->configureSource(scene));
    }
    source_ = *updated;
    return source_;
}

double Lab::frameInterval() const {
    double range = 64e-12;
    if (devices_.streak) range = devices_.streak->desired().timeRange;
    return range / static_cast<double>(geometry_.frames);
}

void Lab::monitor() {
    Json last = deviceStates();
    std::unique_lock lock(monitorMutex_);
    while (!stopping_) {
        // A periodic look, not a race fix: driver-internal faults (a camera that vanished
        // mid-stream) change states without any call of ours to report them.
        monitorCv_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stopping_; });
        if (stopping_) break;
        lock.unlock();
        guarded("lab monitor", [&] {
            const Json now = deviceStates();
            for (const auto& [name, state] : now.items()) {
                const Json before = last.contains(name) ? last[name] : Json();
                if (before != state) {
                    Json data{{"device", name}, {"state", state}, {"previous", before}};
                    if (auto d = device(name); d && !(*d)->lastError().empty()) {
                        data["last_error"] = (*d)->lastError();
                    }
                    bus_.publish("device.state", std::move(data));
                }
            }
            last = now;
        });
        lock.lock();
    }
}

}  // namespace cup::daemon
