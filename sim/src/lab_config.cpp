// The daemon's in-process `sim` block → SimLabConfig.

#include <cup/drivers/device_config_fields.h>
#include <cup/sim/lab.h>

namespace cup::sim {

using drivers::ConfigFields;

Expected<SimLabConfig> parseSimLabConfig(const nlohmann::json& sim, const std::string& where) {
    auto opened = ConfigFields::open(sim, where, {"world", "camera", "stage", "dmd"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    SimLabConfig c;
    if (f.has("world")) {
        auto world = parseWorldConfig(f.raw("world"), f.field("world"));
        if (!world) return fail(std::move(world).error());
        c.world = *world;
    }
    auto camera = f.object("camera", {"address", "trigger_hz"});
    if (!camera) return fail(std::move(camera).error());
    if (*camera) {
        CUP_TRY((*camera)->read("address", c.cameraAddress));
        // Above ~1 kHz Aravis' fake camera spins a whole core while armed (fake_camera.h).
        CUP_TRY((*camera)->read("trigger_hz", c.cameraTriggerFrequency, 1, 5000));
    }
    auto stage = f.object("stage", {"zero_position_um"});
    if (!stage) return fail(std::move(stage).error());
    if (*stage) CUP_TRY((*stage)->read("zero_position_um", c.stageZeroPositionUm, -1e7, 1e7));
    auto dmd = f.object("dmd", {"mask_origin"});
    if (!dmd) return fail(std::move(dmd).error());
    if (*dmd && (*dmd)->has("mask_origin")) {
        std::array<double, 2> rowColumn{};
        CUP_TRY((*dmd)->readArray("mask_origin", rowColumn, 0, 1e5));
        c.maskOrigin = drivers::MaskOrigin{static_cast<std::size_t>(rowColumn[0]),
                                           static_cast<std::size_t>(rowColumn[1])};
    }
    // In-process, nothing else may take fixed ports: the daemon's tests run side by side.
    c.stageHost = c.streakHost = c.dmdHost = "127.0.0.1";
    c.stagePort = 0;
    c.streakPort = c.streakDataPort = c.dmdPort = 0;
    return c;
}

}  // namespace cup::sim
