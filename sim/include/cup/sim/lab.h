#pragma once
// The whole simulated lab around one World: a DLPC900 emulator (reached over hid-tcp), the
// Modbus TCP stage simulator, the RemoteEx streak-unit server and the GigE Vision fake camera,
// wired so that what the drivers do over the real protocols is what the light sees:
// - the mask the world images is decoded from what was uploaded to the DMD emulator (the
//   window at `maskOrigin`; a DMD that shows nothing leaves every mirror off: a dark scene),
// - the world's commanded delay follows the stage simulator's carriage position through the
//   lab's own optics (protocol/delay_optics.h: δt = 2Δx/c) and the configured stage zero (the
//   world adds its own true-zero offset, delay_zero_offset_fs),
// - the world's streak settings follow the streak-unit server's (time range → frame interval,
//   MCP gain, Focus/Operate, shutter),
// - each camera trigger renders World::acquire() with the state above at that moment; the
//   world's sensor sits at the camera sensor's origin and the camera's ROI cuts from it.
// Illumination (light spring, uniform lamp, point lamp, dark) has no instrument of its own:
// the daemon (sim lab in-process) or a test sets it here.
//
// Every device speaks the simulator's own transcription of its protocol (protocol/*.h), and
// where the mask sits is worked out here too (centred, rounding up-left, unless configured):
// the drivers and the lab agree only where both are right.
//
// cupd-sim runs one of these with fixed addresses (config/lab-sim.json); cupd runs one
// in-process with free ports when its config has a `sim` block; tests run their own.
// Thread-safe: every public call may come from any thread.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/drivers/dmd_pattern.h>  // MaskOrigin and BitPattern, value types
#include <cup/sim/illumination.h>
#include <cup/sim/protocol/dlpc900_manual.h>
#include <cup/sim/protocol/stage_manual.h>
#include <cup/sim/world.h>
#include <cup/sim/world_config.h>

namespace cup::sim {

struct SimLabConfig {
    WorldConfig world;
    // Where each device listens (loopback only). Port 0: any free port, see the accessors.
    std::string cameraAddress = "127.0.0.1";  // GVCP 3956 is fixed: the address must be free
    double cameraTriggerFrequency = 200.0;    // Hz (fake_camera.h: latency against CPU)
    std::string stageHost = "127.0.0.1";
    int stagePort = 0;
    double stageZeroPositionUm = 0.0;  // where the stage's configured zero (δt = 0) is
    // The controller's registers, word order and count size where the lab config sets them
    // (devices.stage.registers, word_order, nm_per_count), so that a lab config with another
    // map runs against a simulator that speaks it. Unset: the simulated controller's own
    // (stage_manual.h), which deviceConfig() then leaves to the driver's defaults — they must
    // agree with it.
    std::optional<stage::RegisterMap> stageMap;
    std::optional<stage::WordOrder> stageWordOrder;
    std::optional<double> stageNmPerCount;
    std::string streakHost = "127.0.0.1";
    std::uint16_t streakPort = 0;
    std::uint16_t streakDataPort = 0;
    std::string dmdHost = "127.0.0.5";
    std::uint16_t dmdPort = 0;
    std::optional<drivers::MaskOrigin> maskOrigin;  // unset: centred, rounding up-left
    // How the DMD takes a pixel's bytes (devices.dmd.pixel_byte_order); unset: TI's order,
    // which deviceConfig() leaves to the driver's default.
    std::optional<dlpc900::PixelByteOrder> dmdPixelByteOrder;
};

// Strict JSON readers (an unknown key, a wrong type or a bad value is invalid_params naming
// the key, `where` prefixing it: "sim.world.ellipticity").
// The world: every key of world_config.h's table (ideal, seed, height, width, frames,
// frame_interval_ps, l1, l2, tau_ps, tau0_fs, delay_zero_offset_fs, peak_photoelectrons,
// read_noise_e, ellipticity, …), validated as a whole; absent keys keep their defaults.
Expected<WorldConfig> parseWorldConfig(const nlohmann::json& world, const std::string& where);
nlohmann::json worldConfigToJson(const WorldConfig& config);  // every key, parseable again
// The daemon's in-process `sim` block: {"world": {…}, "camera": {"address": "127.0.0.1",
// "trigger_hz": 200}, "stage": {"zero_position_um": 0}, "dmd": {"mask_origin": [row, col]}};
// every other device listens on 127.0.0.1 at a free port.
Expected<SimLabConfig> parseSimLabConfig(const nlohmann::json& sim, const std::string& where);

class SimLab {
public:
    static Expected<std::unique_ptr<SimLab>> start(SimLabConfig config);
    ~SimLab();  // stops every server and joins their threads
    SimLab(const SimLab&) = delete;
    SimLab& operator=(const SimLab&) = delete;

    // The `devices` block of a daemon config that reaches these devices with the real drivers
    // (camera aravis at cameraAddress with packet resend off, stage modbus, streak remoteex,
    // dmd dlpc900 over hid-tcp), in the format drivers/device_config.h parses.
    nlohmann::json deviceConfig() const;

    const std::string& cameraAddress() const;
    int stagePort() const;
    std::uint16_t streakPort() const;
    std::uint16_t streakDataPort() const;
    std::uint16_t dmdPort() const;
    std::size_t sensorHeight() const;  // the world's sensor (H + ⌈s(B−1)⌉) × W
    std::size_t sensorWidth() const;

    // What the world's DMD mask is now (decoded from the emulator; all off while it shows
    // nothing), H × W of 0/1.
    core::Image nominalMask() const;

    Status setIllumination(const Illumination& illumination);
    // A new source for the scene (l1, l2, τ, τ0, beam radius …); mask, streak, delay and the
    // shot counter are kept.
    Status configureSource(const SourceConfig& source);
    WorldConfig worldConfig() const;  // as configured (`ideal` not yet applied)

    // API.md sim.inject_fault: device camera|dmd|stage|streak; fault no_reply, disconnect,
    // latency_ms, drop_frames, protocol_error, stale_reply; value (ms or count) where it
    // applies; count: calls it hits (none: until cleared). A fault a device cannot have is
    // invalid_params saying which faults that device supports. Returns activeFaults().
    Expected<nlohmann::json> injectFault(const std::string& device, const std::string& fault,
                                         std::optional<std::int64_t> value,
                                         std::optional<std::int64_t> count);
    // Every fault of `device` (none: of all devices) off; a name that is not a device clears
    // nothing. A disconnected camera or DMD comes back (the drivers reconnect).
    nlohmann::json clearFaults(const std::optional<std::string>& device = std::nullopt);
    nlohmann::json activeFaults() const;  // list of {device, fault, value, remaining}

    // sim.get: the world's truth (source, delay_zero_offset_fs, photon level, noise, seed,
    // commanded and true delay now, streak, illumination, active faults, last shot's truth).
    nlohmann::json truth() const;
    std::optional<ShotTruth> lastShotTruth() const;

    struct Impl;

private:
    explicit SimLab(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace cup::sim
