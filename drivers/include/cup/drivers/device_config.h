#pragma once
// The `devices` block of a daemon config → the drivers that reach the instruments. One parser
// for the lab config (config/lab.example.json), the simulated lab in its own process
// (config/lab-sim.json) and the in-process simulated lab (SimLab::deviceConfig()), so that all
// three run the same drivers. Strict: an unknown key, a wrong type or an out-of-range value is
// invalid_params naming the key (`devices.stage.port`) and saying what is expected.
//
//   "devices": {
//     "camera": {"backend": "aravis", "address": "192.168.10.2", "packet_size": 1400,
//                "packet_resend": true, "socket_buffer_bytes": 4194304, "timeout_ms": 2000,
//                "width": 256, "height": 287, "offset_x": 0, "offset_y": 0,
//                "pixel_format": "Mono16", "exposure_us": 10000},
//                (also interface_address, packet_socket, buffer_count, queue_capacity,
//                binning_horizontal/vertical, trigger "software" | "external",
//                streak_time_range_ps, mcp_gain, streak_mode "Focus" | "Operate")
//     "stage":  {"backend": "modbus", "transport": "tcp", "host": "192.168.10.3", "port": 502,
//                "unit_id": 1, "serial_device": "/dev/ttyUSB0", "baud": 115200,
//                "word_order": "high_first", "nm_per_count": 1.0, "zero_position_um": 0,
//                "registers": {…StageRegisterMap…}, "timeout_ms": 1000},
//                (registers: the map's entries by name, "model_id": 0 … "watchdog": 26, with
//                "bits": {"enabled": 0, …} and "commands": {"enable": 1, …}: see
//                stageRegisterMapToJson; also response_timeout_ms, poll_interval_ms,
//                expected_model_id, velocity_um_per_s, acceleration_um_per_s2,
//                soft_limits_um [min, max], in_position_window_um, settle_time_ms)
//     "streak": {"backend": "remoteex", "host": "192.168.10.4", "port": 1001,
//                "data_port": 1002, "timeout_ms": 2000},
//                (also location, start_application, and the settings desired until the first
//                configure: time_range_ps, mcp_gain, mode "Focus" | "Operate", shutter)
//     "dmd":    {"backend": "dlpc900", "transport": "hidapi" | "hid-tcp",
//                "vendor_id": "0x0451", "product_id": "0xC900", "serial": "",
//                "host": "127.0.0.5", "port": 4900, "mask_width": 256, "mask_height": 256,
//                "mask_origin": [row, column], "timeout_ms": 2000}
//                (also exposure_us, upload_timeout_ms, pixel_byte_order "ti_reference" |
//                "big_endian" | "little_endian"; host must be loopback for hid-tcp)
//   }
// Every device is optional: one that is absent is simply not configured (its methods answer
// -32001). Each block needs its "backend"; the camera its address, the stage its host (tcp) or
// serial_device (rtu), the streak unit its host. Value types and pure functions; thread-safe.

#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>
#include <cup/drivers/aravis_camera.h>
#include <cup/drivers/camera.h>
#include <cup/drivers/device_config_fields.h>
#include <cup/drivers/dmd.h>
#include <cup/drivers/dmd_dlpc900.h>
#include <cup/drivers/hid_backends.h>
#include <cup/drivers/remoteex_streak_unit.h>
#include <cup/drivers/stage.h>
#include <cup/drivers/stage_modbus.h>
#include <cup/drivers/streak_unit.h>

namespace cup::drivers {

struct DmdDeviceConfig {
    enum class Transport { kHidapi, kHidTcp };
    Transport transport = Transport::kHidapi;
    HidUsbId usb;
    HidTcpEndpoint tcp;
    Dlpc900DmdConfig dmd;
};

struct LabDeviceConfig {
    std::optional<AravisCameraConfig> camera;
    std::optional<ModbusStageConfig> stage;
    std::optional<RemoteExConfig> streak;
    std::optional<DmdDeviceConfig> dmd;
};

Expected<LabDeviceConfig> parseDeviceConfig(const nlohmann::json& devices,
                                            const std::string& where = "devices");

// The drivers, each disconnected (the caller connects; a failed connect leaves the device
// `disconnected` or `fault` with its reason, and never stops the daemon).
struct LabDevices {
    std::unique_ptr<Camera> camera;
    std::unique_ptr<Stage> stage;
    std::unique_ptr<StreakUnit> streak;
    std::unique_ptr<Dmd> dmd;
};
Expected<LabDevices> makeLabDevices(const LabDeviceConfig& config);

// The register map as the stage block's "registers" object (every entry), parseable again.
nlohmann::json stageRegisterMapToJson(const StageRegisterMap& map);

}  // namespace cup::drivers
