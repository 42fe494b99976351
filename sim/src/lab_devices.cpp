// The `devices` block that reaches a running SimLab with the real drivers. What the simulated
// devices take as settings of their own (the stage's map, word order and count size, the DMD's
// pixel byte order) is written only where the lab was configured with it: otherwise the drivers'
// defaults must agree with the simulator's manuals, and the tests through this block check
// that they do.

#include <cup/core/units.h>

#include "lab_impl.h"

namespace cup::sim {

nlohmann::json SimLab::deviceConfig() const {
    const SimLabConfig& c = impl_->config;
    WorldConfig world;
    std::size_t sensorRows = 0;
    std::size_t sensorColumns = 0;
    {
        std::lock_guard lock(impl_->worldMutex);
        world = impl_->world.config();
        sensorRows = impl_->world.sensorHeight();
        sensorColumns = impl_->world.sensorWidth();
    }
    const StreakSettings streak = defaultStreakSettings(world);
    const StageMotionConfig motion;  // the simulator's dynamics (StageSimulator's defaults)
    nlohmann::json devices{
        {"camera",
         {{"backend", "aravis"},
          {"address", c.cameraAddress},
          {"packet_resend", false},  // the simulated camera cannot resend
          {"packet_size", 8000},     // loopback carries jumbo packets
          {"timeout_ms", 3000},
          {"width", sensorColumns},
          {"height", sensorRows},
          {"offset_x", 0},
          {"offset_y", 0},
          {"pixel_format", "Mono16"},
          {"trigger", "software"}}},
        {"stage",
         {{"backend", "modbus"},
          {"transport", "tcp"},
          {"host", c.stageHost},
          {"port", c.stagePort},
          {"zero_position_um", c.stageZeroPositionUm},
          {"velocity_um_per_s", motion.velocityUmPerS},
          {"acceleration_um_per_s2", motion.accelerationUmPerS2},
          // The carriage's travel as the driver's soft limits, so that a move or a sweep beyond
          // it is refused up front, naming the limit, as on the lab's configured stage.
          {"soft_limits_um", {motion.travelMinUm, motion.travelMaxUm}},
          {"timeout_ms", 2000}}},
        {"streak",
         {{"backend", "remoteex"},
          {"host", c.streakHost},
          {"port", c.streakPort},
          {"data_port", c.streakDataPort},
          {"timeout_ms", 2000},
          // The unit powers up ready to sweep as the world's default; desired says the same, so
          // that connecting changes nothing.
          {"time_range_ps", units::secondsToPs(streak.timeRange)},
          {"mcp_gain", streak.mcpGain},
          {"mode", streak.mode == StreakMode::kFocus ? "Focus" : "Operate"},
          {"shutter", streak.shutterOpen ? "Open" : "Closed"}}},
        {"dmd",
         {{"backend", "dlpc900"},
          {"transport", "hid-tcp"},
          {"host", c.dmdHost},
          {"port", c.dmdPort},
          {"mask_width", world.geometry.width},
          {"mask_height", world.geometry.height},
          {"mask_origin", nlohmann::json::array({impl_->origin.row, impl_->origin.column})},
          {"timeout_ms", 2000}}},
    };
    nlohmann::json& stageBlock = devices["stage"];
    if (c.stageWordOrder) {
        stageBlock["word_order"] = std::string(stage::toString(*c.stageWordOrder));
    }
    if (c.stageNmPerCount) stageBlock["nm_per_count"] = *c.stageNmPerCount;
    if (c.stageMap) stageBlock["registers"] = stage::toJson(*c.stageMap);
    if (c.dmdPixelByteOrder) {
        devices["dmd"]["pixel_byte_order"] = std::string(dlpc900::toString(*c.dmdPixelByteOrder));
    }
    return devices;
}

}  // namespace cup::sim
