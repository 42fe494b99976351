#include "cupd_sim_config.h"

#include <arpa/inet.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include <cup/drivers/device_config.h>

namespace cup::sim::tool {

namespace {

using Json = nlohmann::json;
using drivers::ConfigFields;

bool isLoopback(const std::string& address) {
    in_addr parsed{};
    return ::inet_pton(AF_INET, address.c_str(), &parsed) == 1 &&
           (ntohl(parsed.s_addr) >> 24U) == 127U;
}

Status requireLoopback(const std::string& field, const std::string& address) {
    if (isLoopback(address)) return ok();
    return Error::invalidParams(
        field, "a loopback address (127.x.y.z): cupd-sim serves loopback only", address);
}

Error missing(const std::string& field, const std::string& why) {
    return Error::invalidParams(field, why, std::string("missing"),
                                "config " + field + " is missing: " + why);
}

// The CUP geometry the daemon reconstructs with (`cup`) must be the world's.
Status checkCupBlock(const Json& doc, const WorldGeometry& world) {
    if (!doc.contains("cup")) return ok();
    const Json& cup = doc["cup"];
    if (!cup.is_object()) return Error::invalidParams("cup", "an object", cup.dump());
    auto agrees = [&](const char* key, double value) -> Status {
        if (!cup.contains(key)) return ok();
        if (!cup[key].is_number() || std::fabs(cup[key].get<double>() - value) > 1e-9) {
            return Error::invalidParams(
                std::string("cup.") + key,
                std::string("the world's value (simulator.world.") + key + ")", cup[key].dump(),
                std::string("config cup.") + key + " = " + cup[key].dump() +
                    " differs from the simulated world's " + key + " (" + toString(value) +
                    "): the daemon would reconstruct another geometry than the one rendered");
        }
        return ok();
    };
    CUP_TRY(agrees("frames", static_cast<double>(world.frames)));
    CUP_TRY(agrees("height", static_cast<double>(world.height)));
    CUP_TRY(agrees("width", static_cast<double>(world.width)));
    return agrees("shear_px_per_frame", world.shearPixelsPerFrame);
}

Status readSimulatorBlock(const Json& doc, SimLabConfig& lab) {
    if (!doc.contains("simulator")) return ok();
    auto opened = ConfigFields::open(doc["simulator"], "simulator", {"world", "camera"});
    if (!opened) return fail(std::move(opened).error());
    if (opened->has("world")) {
        auto world = parseWorldConfig(opened->raw("world"), "simulator.world");
        if (!world) return fail(std::move(world).error());
        lab.world = *world;
    }
    auto camera = opened->object("camera", {"trigger_hz"});
    if (!camera) return fail(std::move(camera).error());
    if (*camera) CUP_TRY((*camera)->read("trigger_hz", lab.cameraTriggerFrequency, 1, 5000));
    return ok();
}

// The settings the simulated devices take from the lab config as they stand there: where the
// config leaves one out, the simulator keeps its own (its manuals), not the driver's default,
// so that the two are compared rather than copied. The driver's parser has checked the block.
Status takeDeviceSettings(const Json& devices, SimLabConfig& lab) {
    const Json& stageBlock = devices.at("stage");
    if (stageBlock.contains("word_order")) {
        const auto order = stage::parseWordOrder(stageBlock["word_order"].get<std::string>());
        if (!order) {
            return Error::invalidParams("devices.stage.word_order", "high_first or low_first",
                                        stageBlock["word_order"].dump());
        }
        lab.stageWordOrder = *order;
    }
    if (stageBlock.contains("nm_per_count")) {
        lab.stageNmPerCount = stageBlock["nm_per_count"].get<double>();
    }
    if (stageBlock.contains("registers")) {
        auto map = stage::readRegisterMap(stageBlock["registers"], "devices.stage.registers");
        if (!map) return fail(std::move(map).error());
        lab.stageMap = *map;
    }
    const Json& dmdBlock = devices.at("dmd");
    if (dmdBlock.contains("pixel_byte_order")) {
        const auto order =
            dlpc900::parsePixelByteOrder(dmdBlock["pixel_byte_order"].get<std::string>());
        if (!order) {
            return Error::invalidParams("devices.dmd.pixel_byte_order",
                                        "ti_reference, big_endian or little_endian",
                                        dmdBlock["pixel_byte_order"].dump());
        }
        lab.dmdPixelByteOrder = *order;
    }
    return ok();
}

Status takeEndpoints(const drivers::LabDeviceConfig& devices, SimLabConfig& lab) {
    if (!devices.camera) return missing("devices.camera", "the simulated camera's address");
    if (!devices.stage) return missing("devices.stage", "the simulated stage's host and port");
    if (!devices.streak)
        return missing("devices.streak", "the simulated streak unit's host and port");
    if (!devices.dmd) return missing("devices.dmd", "the simulated DMD's hid-tcp host and port");

    lab.cameraAddress = devices.camera->address;

    const drivers::ModbusStageConfig& stage = *devices.stage;
    if (stage.endpoint.transport != drivers::ModbusEndpoint::Transport::kTcp) {
        return Error::invalidParams("devices.stage.transport",
                                    "tcp: the simulated stage is a Modbus TCP server",
                                    std::string("rtu"));
    }
    CUP_TRY(requireLoopback("devices.stage.host", stage.endpoint.host));
    lab.stageHost = stage.endpoint.host;
    lab.stagePort = stage.endpoint.port;
    lab.stageZeroPositionUm = stage.zeroPositionUm;

    const drivers::RemoteExConfig& streak = *devices.streak;
    CUP_TRY(requireLoopback("devices.streak.host", streak.host));
    lab.streakHost = streak.host;
    lab.streakPort = streak.port;
    lab.streakDataPort =
        streak.dataPort != 0 ? streak.dataPort : static_cast<std::uint16_t>(streak.port + 1);

    const drivers::DmdDeviceConfig& dmd = *devices.dmd;
    if (dmd.transport != drivers::DmdDeviceConfig::Transport::kHidTcp) {
        return Error::invalidParams("devices.dmd.transport",
                                    "hid-tcp: the simulated DMD has no USB device", "hidapi");
    }
    lab.dmdHost = dmd.tcp.host;
    lab.dmdPort = dmd.tcp.port;
    const drivers::DmdSettings& mask = dmd.dmd.settings;
    const WorldGeometry& g = lab.world.geometry;
    if (mask.maskHeight != g.height || mask.maskWidth != g.width) {
        return Error::invalidParams(
            "devices.dmd.mask_height/mask_width",
            "the world's " + std::to_string(g.height) + "×" + std::to_string(g.width) +
                " (simulator.world.height/width)",
            std::to_string(mask.maskHeight) + "×" + std::to_string(mask.maskWidth));
    }
    lab.maskOrigin = mask.maskOrigin;
    return ok();
}

}  // namespace

Expected<CupdSimSetup> loadCupdSimSetup(const CupdSimOptions& options) {
    std::ifstream in(options.configPath);
    if (!in) {
        return Error::invalidParams("--config", "a readable JSON file", options.configPath,
                                    "cannot read config file '" + options.configPath + "'");
    }
    std::stringstream text;
    text << in.rdbuf();
    const Json doc = Json::parse(text.str(), nullptr, false, /*ignore_comments=*/true);
    if (doc.is_discarded() || !doc.is_object()) {
        return Error::invalidParams("--config", "a JSON object", options.configPath,
                                    "config " + options.configPath + " is not a valid JSON object");
    }
    CupdSimSetup setup;
    if (doc.contains("log_level") && doc["log_level"].is_string()) {
        setup.logLevel = doc["log_level"].get<std::string>();
    }
    CUP_TRY(readSimulatorBlock(doc, setup.lab));
    CUP_TRY(checkCupBlock(doc, setup.lab.world.geometry));
    if (!doc.contains("devices")) {
        return missing("devices", "the devices block whose endpoints cupd-sim serves");
    }
    auto devices = drivers::parseDeviceConfig(doc["devices"], "devices");
    if (!devices) return fail(std::move(devices).error());
    CUP_TRY(takeEndpoints(*devices, setup.lab));
    CUP_TRY(takeDeviceSettings(doc.at("devices"), setup.lab));
    if (options.cameraAddress) setup.lab.cameraAddress = *options.cameraAddress;
    return setup;
}

}  // namespace cup::sim::tool
