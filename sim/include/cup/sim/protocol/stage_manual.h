#pragma once
// The simulated piezo stage controller's register map — its "manual" — written from DEVICES.md
// ("Piezo delay stage over Modbus") apart from the driver's, so that the stage tests
// (tests/drivers/stage_*) check the driver's defaults against it: a driver that read the
// position from another register, or the words of a 32-bit value the other way round, fails
// there. tests/sim/protocol_manual_test.cpp holds these numbers against DEVICES.md's.
//
// Holding registers, 0-based as on the wire (DEVICES.md's default map):
//   0 model id          2 status bits        3 error code          4–5 actual position
//   6–7 target          8–9 velocity         10–11 acceleration    12–13, 14–15 soft limits
//   16 in-position window   17 settle time (ms)   18 command   19 command sequence counter
//   20 command result   26 watchdog (ms)
// Lengths are int32 counts of 1 nm; a 32-bit value fills its register and the next, high word
// first (Modbus is big-endian; the word order is the one freedom controllers take, so it is a
// setting). Status bits, in DEVICES.md's order from bit 0: enabled, moving, in position,
// homed, homing, error, negative limit, positive limit. Command codes, in DEVICES.md's order
// from 1: enable, disable, home, move absolute, move relative (the target registers hold the
// distance), stop, clear error. A lab whose controller differs configures its map
// (devices.stage.registers), and the simulator then speaks that one.
// Value types and pure functions: thread-safe.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include <cup/core/expected.h>

namespace cup::sim::stage {

enum class WordOrder {
    kHighWordFirst,  // the lower address holds bits 31..16
    kLowWordFirst,
};
inline constexpr WordOrder kDefaultWordOrder = WordOrder::kHighWordFirst;
// The config spellings (devices.stage.word_order): high_first, low_first.
std::string_view toString(WordOrder order);
std::optional<WordOrder> parseWordOrder(std::string_view text);

constexpr std::array<std::uint16_t, 2> splitWords(std::int32_t value, WordOrder order) {
    const auto bits = static_cast<std::uint32_t>(value);
    const std::uint16_t high = static_cast<std::uint16_t>(bits >> 16);
    const std::uint16_t low = static_cast<std::uint16_t>(bits);
    return order == WordOrder::kHighWordFirst ? std::array{high, low} : std::array{low, high};
}

constexpr std::int32_t joinWords(std::uint16_t atLower, std::uint16_t atHigher, WordOrder order) {
    const std::uint32_t high = order == WordOrder::kHighWordFirst ? atLower : atHigher;
    const std::uint32_t low = order == WordOrder::kHighWordFirst ? atHigher : atLower;
    return static_cast<std::int32_t>((high << 16) | low);
}

// One count is 1 nm on the simulated controller.
inline constexpr double kNmPerCount = 1.0;

struct StatusBits {
    int enabled = 0;
    int moving = 1;  // from the command until the move has settled
    int inPosition = 2;
    int homed = 3;
    int homing = 4;
    int error = 5;
    int negativeLimit = 6;
    int positiveLimit = 7;
    bool operator==(const StatusBits&) const = default;
};

struct CommandCodes {
    std::uint16_t enable = 1;
    std::uint16_t disable = 2;
    std::uint16_t home = 3;
    std::uint16_t moveAbsolute = 4;
    std::uint16_t moveRelative = 5;
    std::uint16_t stop = 6;
    std::uint16_t clearError = 7;
    bool operator==(const CommandCodes&) const = default;
};

// What the controller leaves in the command-result register for the command it counted last.
enum class CommandResult : std::uint16_t {
    kAccepted = 0,
    kUnknownCommand = 1,
    kNotEnabled = 2,
    kOutsideSoftLimits = 3,
    kOutsideTravel = 4,
    kInError = 5,
    kHoming = 6,
};

struct RegisterMap {
    int modelId = 0;
    int status = 2;
    int errorCode = 3;
    int actualPosition = 4;  // 2 registers
    int targetPosition = 6;  // 2
    int velocity = 8;        // 2, counts/s
    int acceleration = 10;   // 2, counts/s²
    int softLimitMin = 12;   // 2
    int softLimitMax = 14;   // 2
    int inPositionWindow = 16;
    int settleTime = 17;
    int command = 18;
    int commandSequence = 19;
    int commandResult = 20;
    int watchdog = 26;
    StatusBits bits;
    CommandCodes commands;
    bool operator==(const RegisterMap&) const = default;
};

// One past the highest register the map uses: the size of the controller's table.
int registerSpan(const RegisterMap& map);
// Overlapping or negative registers, or bits outside 0..15: invalid_params naming the entry.
Status validate(const RegisterMap& map);

// The `registers` object of a stage block (devices.stage.registers: the entries by name,
// "model_id" … "watchdog", with "bits" and "commands"), over `base` for what it leaves out.
// A wrong key or value is invalid_params naming it under `where`.
Expected<RegisterMap> readRegisterMap(const nlohmann::json& registers, const std::string& where,
                                      RegisterMap base = {});
nlohmann::json toJson(const RegisterMap& map);  // every entry, readable again

}  // namespace cup::sim::stage
