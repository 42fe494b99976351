// The simulated stage controller's register map (cup/sim/protocol/stage_manual.h).

#include <cup/sim/protocol/stage_manual.h>

#include <algorithm>
#include <utility>

#include <cup/drivers/device_config_fields.h>

namespace cup::sim::stage {
namespace {

using Json = nlohmann::json;

struct Entry {
    const char* key;
    int RegisterMap::*address;
    int width;  // registers
};
constexpr std::array<Entry, 15> kEntries{{
    {"model_id", &RegisterMap::modelId, 1},
    {"status", &RegisterMap::status, 1},
    {"error_code", &RegisterMap::errorCode, 1},
    {"actual_position", &RegisterMap::actualPosition, 2},
    {"target_position", &RegisterMap::targetPosition, 2},
    {"velocity", &RegisterMap::velocity, 2},
    {"acceleration", &RegisterMap::acceleration, 2},
    {"soft_limit_min", &RegisterMap::softLimitMin, 2},
    {"soft_limit_max", &RegisterMap::softLimitMax, 2},
    {"in_position_window", &RegisterMap::inPositionWindow, 1},
    {"settle_time", &RegisterMap::settleTime, 1},
    {"command", &RegisterMap::command, 1},
    {"command_sequence", &RegisterMap::commandSequence, 1},
    {"command_result", &RegisterMap::commandResult, 1},
    {"watchdog", &RegisterMap::watchdog, 1},
}};

struct Bit {
    const char* key;
    int StatusBits::*bit;
};
constexpr std::array<Bit, 8> kBits{{
    {"enabled", &StatusBits::enabled},
    {"moving", &StatusBits::moving},
    {"in_position", &StatusBits::inPosition},
    {"homed", &StatusBits::homed},
    {"homing", &StatusBits::homing},
    {"error", &StatusBits::error},
    {"negative_limit", &StatusBits::negativeLimit},
    {"positive_limit", &StatusBits::positiveLimit},
}};

struct Code {
    const char* key;
    std::uint16_t CommandCodes::*code;
};
constexpr std::array<Code, 7> kCodes{{
    {"enable", &CommandCodes::enable},
    {"disable", &CommandCodes::disable},
    {"home", &CommandCodes::home},
    {"move_absolute", &CommandCodes::moveAbsolute},
    {"move_relative", &CommandCodes::moveRelative},
    {"stop", &CommandCodes::stop},
    {"clear_error", &CommandCodes::clearError},
}};

}  // namespace

std::string_view toString(WordOrder order) {
    return order == WordOrder::kLowWordFirst ? "low_first" : "high_first";
}

std::optional<WordOrder> parseWordOrder(std::string_view text) {
    if (text == "high_first" || text == "high_word_first" || text == "abcd") {
        return WordOrder::kHighWordFirst;
    }
    if (text == "low_first" || text == "low_word_first" || text == "cdab") {
        return WordOrder::kLowWordFirst;
    }
    return std::nullopt;
}

int registerSpan(const RegisterMap& map) {
    int span = 0;
    for (const Entry& e : kEntries) span = std::max(span, map.*e.address + e.width);
    return span;
}

Status validate(const RegisterMap& map) {
    for (const Entry& e : kEntries) {
        if (map.*e.address < 0 || map.*e.address + e.width > 0x10000) {
            return Error::invalidParams(e.key, "a register address in 0..65535",
                                        static_cast<std::int64_t>(map.*e.address));
        }
    }
    for (std::size_t i = 0; i < kEntries.size(); ++i) {
        for (std::size_t j = i + 1; j < kEntries.size(); ++j) {
            const Entry& a = kEntries[i];
            const Entry& b = kEntries[j];
            const int aFirst = map.*a.address;
            const int bFirst = map.*b.address;
            if (aFirst < bFirst + b.width && bFirst < aFirst + a.width) {
                return Error::invalidParams(b.key,
                                            std::string("registers not shared with ") + a.key,
                                            static_cast<std::int64_t>(bFirst));
            }
        }
    }
    for (const Bit& b : kBits) {
        if (map.bits.*b.bit < 0 || map.bits.*b.bit > 15) {
            return Error::invalidParams(std::string("bits.") + b.key, "a bit number in 0..15",
                                        static_cast<std::int64_t>(map.bits.*b.bit));
        }
    }
    return ok();
}

Expected<RegisterMap> readRegisterMap(const Json& registers, const std::string& where,
                                      RegisterMap base) {
    auto opened = drivers::ConfigFields::open(
        registers, where,
        {"model_id", "status", "error_code", "actual_position", "target_position", "velocity",
         "acceleration", "soft_limit_min", "soft_limit_max", "in_position_window", "settle_time",
         "command", "command_sequence", "command_result", "watchdog", "bits", "commands"});
    if (!opened) return fail(std::move(opened).error());
    const drivers::ConfigFields& f = *opened;
    RegisterMap map = base;
    for (const Entry& e : kEntries) CUP_TRY(f.read(e.key, map.*e.address, 0, 65535));
    auto bits = f.object("bits", {"enabled", "moving", "in_position", "homed", "homing", "error",
                                  "negative_limit", "positive_limit"});
    if (!bits) return fail(std::move(bits).error());
    if (*bits) {
        for (const Bit& b : kBits) CUP_TRY((*bits)->read(b.key, map.bits.*b.bit, 0, 15));
    }
    auto codes = f.object("commands", {"enable", "disable", "home", "move_absolute",
                                       "move_relative", "stop", "clear_error"});
    if (!codes) return fail(std::move(codes).error());
    if (*codes) {
        for (const Code& c : kCodes) CUP_TRY((*codes)->read(c.key, map.commands.*c.code));
    }
    if (auto valid = validate(map); !valid) {
        return fail(drivers::prefixField(std::move(valid).error(), where));
    }
    return map;
}

Json toJson(const RegisterMap& map) {
    Json out = Json::object();
    for (const Entry& e : kEntries) out[e.key] = map.*e.address;
    Json bits = Json::object();
    for (const Bit& b : kBits) bits[b.key] = map.bits.*b.bit;
    Json codes = Json::object();
    for (const Code& c : kCodes) codes[c.key] = map.commands.*c.code;
    out["bits"] = std::move(bits);
    out["commands"] = std::move(codes);
    return out;
}

}  // namespace cup::sim::stage
