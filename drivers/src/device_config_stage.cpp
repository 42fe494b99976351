// The stage block: endpoint (Modbus TCP or RTU), scale, word order, register map and the
// desired motion settings.

#include <array>
#include <utility>

#include "device_config_parts.h"

namespace cup::drivers {

namespace {

using Json = nlohmann::json;

constexpr double kMaxLengthUm = 1e7;

struct Named {
    const char* key;
    int StageRegisterMap::*address;
};
constexpr std::array<Named, 15> kRegisters{{
    {"model_id", &StageRegisterMap::modelId},
    {"status", &StageRegisterMap::status},
    {"error_code", &StageRegisterMap::errorCode},
    {"actual_position", &StageRegisterMap::actualPosition},
    {"target_position", &StageRegisterMap::targetPosition},
    {"velocity", &StageRegisterMap::velocity},
    {"acceleration", &StageRegisterMap::acceleration},
    {"soft_limit_min", &StageRegisterMap::softLimitMin},
    {"soft_limit_max", &StageRegisterMap::softLimitMax},
    {"in_position_window", &StageRegisterMap::inPositionWindow},
    {"settle_time", &StageRegisterMap::settleTime},
    {"command", &StageRegisterMap::command},
    {"command_sequence", &StageRegisterMap::commandSequence},
    {"command_result", &StageRegisterMap::commandResult},
    {"watchdog", &StageRegisterMap::watchdog},
}};

struct NamedBit {
    const char* key;
    int StageStatusBits::*bit;
};
constexpr std::array<NamedBit, 8> kBits{{
    {"enabled", &StageStatusBits::enabled},
    {"moving", &StageStatusBits::moving},
    {"in_position", &StageStatusBits::inPosition},
    {"homed", &StageStatusBits::homed},
    {"homing", &StageStatusBits::homing},
    {"error", &StageStatusBits::error},
    {"negative_limit", &StageStatusBits::negativeLimit},
    {"positive_limit", &StageStatusBits::positiveLimit},
}};

struct NamedCommand {
    const char* key;
    std::uint16_t StageCommandCodes::*code;
};
constexpr std::array<NamedCommand, 7> kCommands{{
    {"enable", &StageCommandCodes::enable},
    {"disable", &StageCommandCodes::disable},
    {"home", &StageCommandCodes::home},
    {"move_absolute", &StageCommandCodes::moveAbsolute},
    {"move_relative", &StageCommandCodes::moveRelative},
    {"stop", &StageCommandCodes::stop},
    {"clear_error", &StageCommandCodes::clearError},
}};

Status readEndpoint(const ConfigFields& f, ModbusEndpoint& e) {
    std::string transport = "tcp";
    CUP_TRY(f.readChoice("transport", transport, {"tcp", "rtu"}));
    e.transport =
        transport == "rtu" ? ModbusEndpoint::Transport::kRtu : ModbusEndpoint::Transport::kTcp;
    const char* needed = e.transport == ModbusEndpoint::Transport::kTcp ? "host" : "serial_device";
    if (!f.has(needed)) {
        return Error::invalidParams(
            f.field(needed),
            e.transport == ModbusEndpoint::Transport::kTcp
                ? "the controller's host or IPv4 address (transport tcp)"
                : "a serial device such as /dev/ttyUSB0 (transport rtu)",
            std::string("missing"),
            "config " + f.field(needed) + " is missing (transport " + transport + ")");
    }
    CUP_TRY(f.read("host", e.host));
    CUP_TRY(f.read("port", e.port, 1, 65535));
    CUP_TRY(f.read("serial_device", e.serialDevice));
    CUP_TRY(f.read("baud", e.baud, 300, 4'000'000));
    std::string parity(1, e.parity);
    CUP_TRY(f.readChoice("parity", parity, {"N", "E", "O"}));
    e.parity = parity.front();
    CUP_TRY(f.read("data_bits", e.dataBits, 5, 8));
    CUP_TRY(f.read("stop_bits", e.stopBits, 1, 2));
    CUP_TRY(f.read("unit_id", e.unitId, 0, 255));
    return ok();
}

Status readDesired(const ConfigFields& f, StageSettings& s) {
    CUP_TRY(f.read("velocity_um_per_s", s.velocityUmPerS, 1e-6, kMaxLengthUm));
    CUP_TRY(f.read("acceleration_um_per_s2", s.accelerationUmPerS2, 1e-6, 1e12));
    if (f.has("soft_limits_um")) {
        std::array<double, 2> limits{};
        CUP_TRY(f.readArray("soft_limits_um", limits, -kMaxLengthUm, kMaxLengthUm));
        if (limits[0] >= limits[1]) {
            return Error::invalidParams(f.field("soft_limits_um"), "[min, max] with min < max",
                                        f.raw("soft_limits_um").dump());
        }
        s.softLimitsUm = StageLimitsUm{limits[0], limits[1]};
    }
    CUP_TRY(f.read("in_position_window_um", s.inPositionWindowUm, 0, 1e4));
    if (f.has("settle_time_ms")) {
        std::int64_t ms = 0;
        CUP_TRY(f.read("settle_time_ms", ms, 0, 65535));
        s.settleTime = Milliseconds{ms};
    }
    return ok();
}

Status readTimeouts(const ConfigFields& f, ModbusStageConfig& c) {
    for (auto [key, target] : {std::pair{"timeout_ms", &c.defaultTimeout},
                               std::pair{"response_timeout_ms", &c.responseTimeout},
                               std::pair{"poll_interval_ms", &c.pollInterval}}) {
        std::int64_t ms = target->count();
        CUP_TRY(f.read(key, ms, 1, 3'600'000));
        *target = Milliseconds{ms};
    }
    return ok();
}

}  // namespace

Status readRegisterMap(const ConfigFields& registers, StageRegisterMap& map) {
    for (const Named& r : kRegisters) CUP_TRY(registers.read(r.key, map.*r.address, 0, 65535));
    auto bits = registers.object("bits", {"enabled", "moving", "in_position", "homed", "homing",
                                          "error", "negative_limit", "positive_limit"});
    if (!bits) return fail(std::move(bits).error());
    if (*bits) {
        for (const NamedBit& b : kBits) CUP_TRY((*bits)->read(b.key, map.bits.*b.bit, 0, 15));
    }
    auto commands = registers.object("commands", {"enable", "disable", "home", "move_absolute",
                                                  "move_relative", "stop", "clear_error"});
    if (!commands) return fail(std::move(commands).error());
    if (*commands) {
        for (const NamedCommand& c : kCommands)
            CUP_TRY((*commands)->read(c.key, map.commands.*c.code));
    }
    if (auto valid = validate(map); !valid) {
        // validate() names entries as register_map.<key>; the config calls the block registers.
        Error e = std::move(valid).error();
        auto field = e.data.find("field");
        if (field != e.data.end() && std::holds_alternative<std::string>(field->second)) {
            std::string name = std::get<std::string>(field->second);
            const std::string prefix = "register_map.";
            if (name.rfind(prefix, 0) == 0) name = name.substr(prefix.size());
            const std::string full = registers.field(name);
            field->second = full;
            e.message = "invalid " + full + ": " + e.message;
        }
        return fail(std::move(e));
    }
    return ok();
}

nlohmann::json stageRegisterMapToJson(const StageRegisterMap& map) {
    Json out = Json::object();
    for (const Named& r : kRegisters) out[r.key] = map.*r.address;
    Json bits = Json::object();
    for (const NamedBit& b : kBits) bits[b.key] = map.bits.*b.bit;
    Json commands = Json::object();
    for (const NamedCommand& c : kCommands) commands[c.key] = map.commands.*c.code;
    out["bits"] = std::move(bits);
    out["commands"] = std::move(commands);
    return out;
}

Expected<ModbusStageConfig> parseStageBlock(const Json& block, const std::string& where) {
    auto opened = ConfigFields::open(block, where,
                                     {"backend",
                                      "transport",
                                      "host",
                                      "port",
                                      "unit_id",
                                      "serial_device",
                                      "baud",
                                      "parity",
                                      "data_bits",
                                      "stop_bits",
                                      "word_order",
                                      "nm_per_count",
                                      "zero_position_um",
                                      "registers",
                                      "timeout_ms",
                                      "response_timeout_ms",
                                      "poll_interval_ms",
                                      "expected_model_id",
                                      "velocity_um_per_s",
                                      "acceleration_um_per_s2",
                                      "soft_limits_um",
                                      "in_position_window_um",
                                      "settle_time_ms"});
    if (!opened) return fail(std::move(opened).error());
    const ConfigFields& f = *opened;
    CUP_TRY(requireBackend(f, "modbus"));
    ModbusStageConfig c;
    CUP_TRY(readEndpoint(f, c.endpoint));
    if (f.has("word_order")) {
        std::string order;
        CUP_TRY(f.readChoice(
            "word_order", order,
            {"high_first", "low_first", "high_word_first", "low_word_first", "abcd", "cdab"}));
        const bool low = order == "low_first" || order == "low_word_first" || order == "cdab";
        c.wordOrder = low ? StageWordOrder::kLowWordFirst : StageWordOrder::kHighWordFirst;
    }
    CUP_TRY(f.read("nm_per_count", c.nmPerCount, 1e-6, 1e6));
    CUP_TRY(f.read("zero_position_um", c.zeroPositionUm, -kMaxLengthUm, kMaxLengthUm));
    auto registers = f.object(
        "registers",
        {"model_id", "status", "error_code", "actual_position", "target_position", "velocity",
         "acceleration", "soft_limit_min", "soft_limit_max", "in_position_window", "settle_time",
         "command", "command_sequence", "command_result", "watchdog", "bits", "commands"});
    if (!registers) return fail(std::move(registers).error());
    if (*registers) CUP_TRY(readRegisterMap(**registers, c.map));
    CUP_TRY(readTimeouts(f, c));
    if (f.has("expected_model_id")) {
        std::uint16_t id = 0;
        CUP_TRY(f.readHex16("expected_model_id", id));
        c.expectedModelId = id;
    }
    CUP_TRY(readDesired(f, c.desired));
    return c;
}

}  // namespace cup::drivers
