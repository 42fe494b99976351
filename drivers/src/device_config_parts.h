#pragma once
// One reader per device block of device_config.h, each strict about its own keys, and the
// register map's JSON both ways. Private to the device-config files.

#include <cup/drivers/device_config.h>
#include <cup/drivers/device_config_fields.h>

namespace cup::drivers {

Expected<AravisCameraConfig> parseCameraBlock(const nlohmann::json& block,
                                              const std::string& where);
Expected<ModbusStageConfig> parseStageBlock(const nlohmann::json& block, const std::string& where);
Expected<RemoteExConfig> parseStreakBlock(const nlohmann::json& block, const std::string& where);
Expected<DmdDeviceConfig> parseDmdBlock(const nlohmann::json& block, const std::string& where);

Status readRegisterMap(const ConfigFields& registers, StageRegisterMap& map);

// Every device block says which backend it wants; this one names the only one there is, so
// that a lab config asking for another gets a message and not a silent default.
Status requireBackend(const ConfigFields& block, std::string_view backend);

}  // namespace cup::drivers
