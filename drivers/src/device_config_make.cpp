// The drivers a parsed `devices` block asks for, each disconnected.

#include <cup/drivers/device_config.h>

namespace cup::drivers {

Expected<LabDevices> makeLabDevices(const LabDeviceConfig& config) {
    LabDevices devices;
    if (config.camera) devices.camera = makeAravisCamera(*config.camera);
    if (config.stage) {
        auto stage = makeModbusStage(*config.stage);
        if (!stage) return fail(prefixField(std::move(stage).error(), "devices.stage"));
        devices.stage = std::move(*stage);
    }
    if (config.streak) devices.streak = makeRemoteExStreakUnit(*config.streak);
    if (config.dmd) {
        const DmdDeviceConfig& d = *config.dmd;
        std::unique_ptr<HidTransport> transport = d.transport == DmdDeviceConfig::Transport::kHidTcp
                                                      ? makeHidTcpTransport(d.tcp)
                                                      : makeHidapiTransport(d.usb);
        devices.dmd = makeDlpc900Dmd(d.dmd, std::move(transport));
    }
    return devices;
}

}  // namespace cup::drivers
