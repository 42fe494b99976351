#pragma once
// The instruments as the daemon holds them: the four drivers built from the config's `devices`
// block (or, with a `sim` block, from an in-process simulated lab that the same drivers reach
// over loopback), the light-spring source description, and the CUP geometry the shot pipeline
// needs. A device that is missing or unreachable at start leaves the daemon running: it is
// `disconnected` and every call that needs it answers −32001 naming it.
// Thread-safe: drivers are thread-safe; the source has its own mutex; a monitor thread
// publishes `device.state` when a device's state changes.

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/core/lightspring.h>
#include <cup/daemon/config.h>
#include <cup/daemon/event_bus.h>
#include <cup/drivers/camera.h>
#include <cup/drivers/device_config.h>
#include <cup/drivers/dmd.h>
#include <cup/drivers/stage.h>
#include <cup/drivers/streak_unit.h>

namespace cup::sim {
class SimLab;
}

namespace cup::daemon {

using Json = nlohmann::json;

// source.get / source.configure (API.md): what analysis assumes, and in the simulated lab what
// the scene is.
struct SourceState {
    int l1 = 1;
    int l2 = -1;
    double tauPs = 40;
    double tau0Fs = 48;
    double wavelengthNm = 800;
    std::optional<double> beamRadiusUm;  // unset: the default for the charges

    core::LightSpringSource core() const;
    Json toJson() const;
};
// Reads the keys present in `json` over `base` (strict: unknown keys and bad values are −32602
// naming the field); the result is validated as a light spring (l1 ≠ l2, 0 < τ0 < τ, …).
Expected<SourceState> updateSource(const SourceState& base, const Json& json,
                                   const std::string& where);

// The CUP geometry the pipeline reconstructs with.
struct CupGeometry {
    std::size_t frames = 32;   // B
    std::size_t height = 256;  // H: the mask
    std::size_t width = 256;   // W
    double shearPixelsPerFrame = 1;
    double timeRangePs = 64;  // the streak sweep for a measurement: B frames of Δt_f
    int mcpGain = 40;         // MCP gain for a measurement
    // The sensor's noise model for the fit's weights (the simulated lab: its world's).
    double gainAduPerE = 0.5;
    double excessNoiseFactor = 1.5;
    double readNoiseE = 3;
    std::size_t sensorRows() const;  // H + ⌈s(B − 1)⌉
};

class Lab {
public:
    static Expected<std::unique_ptr<Lab>> open(const DaemonConfig& config, EventBus& bus);
    ~Lab();
    Lab(const Lab&) = delete;
    Lab& operator=(const Lab&) = delete;

    // Connects every configured device; a failure is logged and leaves that device as it is.
    void connectAll();

    bool simulated() const { return sim_ != nullptr; }
    sim::SimLab* sim() const { return sim_.get(); }

    // The drivers (null when not configured).
    drivers::Camera* camera() const { return devices_.camera.get(); }
    drivers::Stage* stage() const { return devices_.stage.get(); }
    drivers::StreakUnit* streak() const { return devices_.streak.get(); }
    drivers::Dmd* dmd() const { return devices_.dmd.get(); }

    // The named device if it is configured (−32001 naming it otherwise; unknown names are
    // −32602 listing the known ones). `usable` also refuses a disconnected one.
    Expected<drivers::Device*> device(const std::string& name, bool usable = false) const;

    Json deviceList() const;
    Expected<Json> deviceDetail(const std::string& name) const;
    Json deviceStates() const;  // name → state, for system.status
    Expected<Json> configureDevice(const std::string& name, const Json& settings);

    SourceState source() const;
    Expected<SourceState> configureSource(const Json& changes);

    const CupGeometry& geometry() const { return geometry_; }
    double frameInterval() const;  // s: the streak unit's time range over B
    const drivers::LabDeviceConfig& deviceConfig() const { return deviceConfig_; }

    // The DMD mask the lab uses unless told otherwise (config `mask`: seed, fill).
    std::uint64_t defaultMaskSeed() const { return defaultMaskSeed_; }
    double defaultMaskFill() const { return defaultMaskFill_; }

private:
    explicit Lab(EventBus& bus);
    void monitor();

    EventBus& bus_;
    std::unique_ptr<sim::SimLab> sim_;  // destroyed after the drivers (declared first)
    drivers::LabDeviceConfig deviceConfig_;
    drivers::LabDevices devices_;
    CupGeometry geometry_;
    std::uint64_t defaultMaskSeed_ = 1;
    double defaultMaskFill_ = 0.5;

    mutable std::mutex sourceMutex_;
    SourceState source_;

    std::mutex monitorMutex_;
    std::condition_variable monitorCv_;
    bool stopping_ = false;
    std::thread monitor_;
};

}  // namespace cup::daemon
