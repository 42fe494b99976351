#pragma once
// The simulated controller's firmware: what each register means. It keeps the register table,
// checks every write before taking it (a bad one is answered with a Modbus exception and changes
// nothing), runs commands, counts them in the sequence register and reports motion through the
// read-only registers. Knows nothing of sockets or libmodbus.
// Thread-safe: one mutex guards the table and the motion; the server thread builds each reply
// inside serve(), other threads read the truth.

#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <random>
#include <vector>

#include <cup/sim/protocol/stage_manual.h>
#include <cup/sim/stage_motion.h>
#include <cup/sim/stage_simulator.h>

namespace cup::sim {

// Modbus exception codes the controller answers with.
inline constexpr int kIllegalFunction = 1;
inline constexpr int kIllegalDataAddress = 2;
inline constexpr int kIllegalDataValue = 3;

// A request as far as the controller cares.
struct RegisterRequest {
    enum class Kind {
        kRead,         // holding registers
        kWrite,        // one (function 6) or several (function 16) holding registers
        kUnsupported,  // writes that would bypass the checks (functions 22, 23)
        kOther,        // left to libmodbus (it answers what the empty coil/input tables allow)
    };
    Kind kind = Kind::kOther;
    int address = 0;
    int count = 0;
    std::vector<std::uint16_t> values;
};

class StageController {
public:
    explicit StageController(const StageSimulatorConfig& config);

    using Reply = std::function<void(std::uint16_t* registers, int count)>;
    // Brings the registers up to now, checks and takes a write (running a command written with
    // it), then lets `reply` build the answer from the table under the same lock. Returns the
    // exception to answer instead; `reply` is then not called.
    std::optional<int> serve(const RegisterRequest& request, const Reply& reply);

    double positionUm();
    StageSimulatorTruth truth();
    void powerCycle();
    void raiseAxisError(std::uint16_t code);

private:
    enum class Field {
        kUnused,
        kModelId,
        kStatus,
        kErrorCode,
        kActualPosition,
        kTargetPosition,
        kVelocity,
        kAcceleration,
        kSoftLimitMin,
        kSoftLimitMax,
        kInPositionWindow,
        kSettleTime,
        kCommand,
        kCommandSequence,
        kCommandResult,
        kWatchdog,
    };
    struct Slot {
        Field field = Field::kUnused;
        int first = 0;  // the field's first register
        int width = 1;
        bool writable = false;
    };

    void mapSlots();
    void resetRegistersLocked();
    void refreshLocked();
    std::optional<int> checkWriteLocked(const RegisterRequest& request) const;
    bool valueAcceptable(Field field, const std::vector<std::uint16_t>& proposed) const;
    void takeWriteLocked(const RegisterRequest& request);
    void runCommandLocked(std::uint16_t code);

    std::int32_t counts32(const std::vector<std::uint16_t>& table, int address) const;
    double um32(const std::vector<std::uint16_t>& table, int address) const;
    void store32(int address, double um);
    std::int32_t toCounts(double um) const;

    double umFromCounts(double counts) const { return counts * config_.nmPerCount / 1000.0; }

    StageSimulatorConfig config_;
    std::vector<Slot> slots_;  // one per register address

    mutable std::mutex mutex_;
    StageMotion motion_;
    std::vector<std::uint16_t> registers_;
    std::mt19937_64 noise_;
    std::normal_distribution<double> gaussian_{0.0, 1.0};
    std::uint16_t sequence_ = 0;
    std::uint64_t requests_ = 0;
};

}  // namespace cup::sim
