#include "stage_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cup::sim {
namespace {

// The longest settle time the controller takes (ms).
constexpr std::uint16_t kMaxSettleMs = 10000;

std::uint16_t setBit(std::uint16_t word, int bit, bool on) {
    const auto mask = static_cast<std::uint16_t>(1U << static_cast<unsigned>(bit));
    return on ? static_cast<std::uint16_t>(word | mask) : static_cast<std::uint16_t>(word & ~mask);
}

}  // namespace

using StageCommandResult = stage::CommandResult;

StageController::StageController(const StageSimulatorConfig& config)
    : config_(config),
      motion_(config.motion, StageClock::now()),
      registers_(static_cast<std::size_t>(stage::registerSpan(config.map)), 0),
      noise_(config.seed) {
    mapSlots();
    std::lock_guard lock(mutex_);
    resetRegistersLocked();
}

void StageController::mapSlots() {
    const auto& m = config_.map;
    slots_.assign(registers_.size(), Slot{});
    auto put = [this](Field field, int first, int width, bool writable) {
        for (int i = 0; i < width; ++i) {
            slots_[static_cast<std::size_t>(first + i)] = Slot{field, first, width, writable};
        }
    };
    put(Field::kModelId, m.modelId, 1, false);
    put(Field::kStatus, m.status, 1, false);
    put(Field::kErrorCode, m.errorCode, 1, false);
    put(Field::kActualPosition, m.actualPosition, 2, false);
    put(Field::kTargetPosition, m.targetPosition, 2, true);
    put(Field::kVelocity, m.velocity, 2, true);
    put(Field::kAcceleration, m.acceleration, 2, true);
    put(Field::kSoftLimitMin, m.softLimitMin, 2, true);
    put(Field::kSoftLimitMax, m.softLimitMax, 2, true);
    put(Field::kInPositionWindow, m.inPositionWindow, 1, true);
    put(Field::kSettleTime, m.settleTime, 1, true);
    put(Field::kCommand, m.command, 1, true);
    put(Field::kCommandSequence, m.commandSequence, 1, false);
    put(Field::kCommandResult, m.commandResult, 1, false);
    put(Field::kWatchdog, m.watchdog, 1, true);
}

std::int32_t StageController::toCounts(double um) const {
    const double counts = std::round(um * 1000.0 / config_.nmPerCount);
    constexpr double kMin = std::numeric_limits<std::int32_t>::min();
    constexpr double kMax = std::numeric_limits<std::int32_t>::max();
    return static_cast<std::int32_t>(std::clamp(counts, kMin, kMax));
}

std::int32_t StageController::counts32(const std::vector<std::uint16_t>& table, int address) const {
    return stage::joinWords(table[static_cast<std::size_t>(address)],
                            table[static_cast<std::size_t>(address + 1)], config_.wordOrder);
}

double StageController::um32(const std::vector<std::uint16_t>& table, int address) const {
    return umFromCounts(counts32(table, address));
}

void StageController::store32(int address, double um) {
    const auto words = stage::splitWords(toCounts(um), config_.wordOrder);
    registers_[static_cast<std::size_t>(address)] = words[0];
    registers_[static_cast<std::size_t>(address + 1)] = words[1];
}

void StageController::resetRegistersLocked() {
    const auto& m = config_.map;
    const auto& motion = config_.motion;
    std::fill(registers_.begin(), registers_.end(), std::uint16_t{0});
    registers_[static_cast<std::size_t>(m.modelId)] = config_.modelId;
    store32(m.targetPosition, motion_.targetUm());
    store32(m.velocity, motion.velocityUmPerS);
    store32(m.acceleration, motion.accelerationUmPerS2);
    store32(m.softLimitMin, motion.travelMinUm);
    store32(m.softLimitMax, motion.travelMaxUm);
    registers_[static_cast<std::size_t>(m.inPositionWindow)] = static_cast<std::uint16_t>(
        std::clamp<std::int32_t>(toCounts(motion.inPositionWindowUm), 1, 65535));
    registers_[static_cast<std::size_t>(m.settleTime)] =
        static_cast<std::uint16_t>(std::min<std::int64_t>(motion.settleTime.count(), kMaxSettleMs));
    sequence_ = 0;
    refreshLocked();
}

void StageController::refreshLocked() {
    const auto& m = config_.map;
    motion_.advanceTo(StageClock::now());
    std::uint16_t status = 0;
    status = setBit(status, m.bits.enabled, motion_.enabled());
    status = setBit(status, m.bits.moving, motion_.moving());
    status = setBit(status, m.bits.inPosition, motion_.inPosition());
    status = setBit(status, m.bits.homed, motion_.homed());
    status = setBit(status, m.bits.homing, motion_.homing());
    status = setBit(status, m.bits.error, motion_.errorCode() != 0);
    status = setBit(status, m.bits.negativeLimit, motion_.atNegativeLimit());
    status = setBit(status, m.bits.positiveLimit, motion_.atPositiveLimit());
    registers_[static_cast<std::size_t>(m.status)] = status;
    registers_[static_cast<std::size_t>(m.errorCode)] = motion_.errorCode();
    const double noiseUm = config_.motion.positionNoiseUm * gaussian_(noise_);
    store32(m.actualPosition, motion_.positionUm() + noiseUm);
    registers_[static_cast<std::size_t>(m.commandSequence)] = sequence_;
}

std::optional<int> StageController::serve(const RegisterRequest& request, const Reply& reply) {
    std::lock_guard lock(mutex_);
    ++requests_;
    refreshLocked();
    if (request.kind == RegisterRequest::Kind::kUnsupported) return kIllegalFunction;
    if (request.kind == RegisterRequest::Kind::kWrite) {
        if (auto refused = checkWriteLocked(request)) return refused;
        takeWriteLocked(request);
        refreshLocked();
    }
    reply(registers_.data(), static_cast<int>(registers_.size()));
    return std::nullopt;
}

std::optional<int> StageController::checkWriteLocked(const RegisterRequest& request) const {
    const int size = static_cast<int>(registers_.size());
    if (request.count < 1 || request.address < 0 || request.address + request.count > size ||
        static_cast<int>(request.values.size()) != request.count) {
        return kIllegalDataAddress;
    }
    std::vector<std::uint16_t> proposed = registers_;
    std::vector<Field> touched;
    const int end = request.address + request.count;
    for (int a = request.address; a < end; ++a) {
        const Slot& slot = slots_[static_cast<std::size_t>(a)];
        // Read-only and unused registers, and half of a 32-bit value (it would be torn).
        if (!slot.writable) return kIllegalDataAddress;
        if (slot.first < request.address || slot.first + slot.width > end) {
            return kIllegalDataAddress;
        }
        proposed[static_cast<std::size_t>(a)] =
            request.values[static_cast<std::size_t>(a - request.address)];
        if (std::find(touched.begin(), touched.end(), slot.field) == touched.end()) {
            touched.push_back(slot.field);
        }
    }
    for (Field field : touched) {
        if (!valueAcceptable(field, proposed)) return kIllegalDataValue;
    }
    return std::nullopt;
}

bool StageController::valueAcceptable(Field field,
                                      const std::vector<std::uint16_t>& proposed) const {
    const auto& m = config_.map;
    const auto& motion = config_.motion;
    const double oneCountUm = umFromCounts(1);
    switch (field) {
        case Field::kTargetPosition: {
            // A position, or for move-relative a distance: nothing beyond one travel length
            // outside the travel is either.
            const double span = motion.travelMaxUm - motion.travelMinUm;
            const double value = um32(proposed, m.targetPosition);
            return value >= motion.travelMinUm - span && value <= motion.travelMaxUm + span;
        }
        case Field::kVelocity: {
            const double v = um32(proposed, m.velocity);
            return v >= oneCountUm && v <= motion.maxVelocityUmPerS;
        }
        case Field::kAcceleration: {
            const double a = um32(proposed, m.acceleration);
            return a >= oneCountUm && a <= motion.maxAccelerationUmPerS2;
        }
        case Field::kSoftLimitMin:
        case Field::kSoftLimitMax: {
            const double low = um32(proposed, m.softLimitMin);
            const double high = um32(proposed, m.softLimitMax);
            return low >= motion.travelMinUm && high <= motion.travelMaxUm && low < high;
        }
        case Field::kInPositionWindow:
            return proposed[static_cast<std::size_t>(m.inPositionWindow)] >= 1;
        case Field::kSettleTime:
            return proposed[static_cast<std::size_t>(m.settleTime)] <= kMaxSettleMs;
        case Field::kCommand: {
            const auto code = proposed[static_cast<std::size_t>(m.command)];
            const auto& c = m.commands;
            return code == c.enable || code == c.disable || code == c.home ||
                   code == c.moveAbsolute || code == c.moveRelative || code == c.stop ||
                   code == c.clearError;
        }
        case Field::kWatchdog:
            return true;
        default:
            return false;
    }
}

void StageController::takeWriteLocked(const RegisterRequest& request) {
    const auto& m = config_.map;
    bool commandWritten = false;
    for (int i = 0; i < request.count; ++i) {
        const int a = request.address + i;
        registers_[static_cast<std::size_t>(a)] = request.values[static_cast<std::size_t>(i)];
        switch (slots_[static_cast<std::size_t>(a)].field) {
            case Field::kVelocity:
                motion_.setVelocity(um32(registers_, m.velocity));
                break;
            case Field::kAcceleration:
                motion_.setAcceleration(um32(registers_, m.acceleration));
                break;
            case Field::kInPositionWindow:
                motion_.setInPositionWindow(umFromCounts(registers_[static_cast<std::size_t>(a)]));
                break;
            case Field::kSettleTime:
                motion_.setSettleTime(
                    std::chrono::milliseconds{registers_[static_cast<std::size_t>(a)]});
                break;
            case Field::kCommand:
                commandWritten = true;
                break;
            default:
                break;
        }
    }
    // Last, so that a command written together with its parameters sees them.
    if (commandWritten) runCommandLocked(registers_[static_cast<std::size_t>(m.command)]);
}

void StageController::runCommandLocked(std::uint16_t code) {
    const auto& m = config_.map;
    const auto& c = m.commands;
    const double softMin = um32(registers_, m.softLimitMin);
    const double softMax = um32(registers_, m.softLimitMax);
    auto moveWithinSoftLimits = [&](double target) {
        if (target < softMin || target > softMax) return StageCommandResult::kOutsideSoftLimits;
        return motion_.moveTo(target);
    };
    StageCommandResult result = StageCommandResult::kAccepted;
    if (code == c.enable) {
        motion_.enable();
    } else if (code == c.disable) {
        motion_.disable();
        store32(m.targetPosition, motion_.targetUm());
    } else if (code == c.home) {
        result = motion_.home();
        if (result == StageCommandResult::kAccepted) store32(m.targetPosition, motion_.targetUm());
    } else if (code == c.moveAbsolute) {
        result = moveWithinSoftLimits(um32(registers_, m.targetPosition));
    } else if (code == c.moveRelative) {
        const double target = motion_.positionUm() + um32(registers_, m.targetPosition);
        result = moveWithinSoftLimits(target);
        if (result == StageCommandResult::kAccepted) store32(m.targetPosition, motion_.targetUm());
    } else if (code == c.stop) {
        motion_.stop();
        store32(m.targetPosition, motion_.targetUm());
    } else if (code == c.clearError) {
        motion_.clearError();
    } else {
        result = StageCommandResult::kUnknownCommand;
    }
    ++sequence_;
    registers_[static_cast<std::size_t>(m.commandSequence)] = sequence_;
    registers_[static_cast<std::size_t>(m.commandResult)] = static_cast<std::uint16_t>(result);
}

double StageController::positionUm() {
    std::lock_guard lock(mutex_);
    motion_.advanceTo(StageClock::now());
    return motion_.positionUm();
}

StageSimulatorTruth StageController::truth() {
    std::lock_guard lock(mutex_);
    motion_.advanceTo(StageClock::now());
    const auto& m = config_.map;
    StageSimulatorTruth t;
    t.positionUm = motion_.positionUm();
    t.speedUmPerS = motion_.speedUmPerS();
    t.targetUm = motion_.targetUm();
    t.enabled = motion_.enabled();
    t.moving = motion_.moving();
    t.inPosition = motion_.inPosition();
    t.homed = motion_.homed();
    t.homing = motion_.homing();
    t.errorCode = motion_.errorCode();
    t.velocityUmPerS = um32(registers_, m.velocity);
    t.accelerationUmPerS2 = um32(registers_, m.acceleration);
    t.softLimitMinUm = um32(registers_, m.softLimitMin);
    t.softLimitMaxUm = um32(registers_, m.softLimitMax);
    t.inPositionWindowUm = umFromCounts(registers_[static_cast<std::size_t>(m.inPositionWindow)]);
    t.settleTime = std::chrono::milliseconds{registers_[static_cast<std::size_t>(m.settleTime)]};
    t.commandCount = sequence_;
    t.requests = requests_;
    return t;
}

void StageController::powerCycle() {
    std::lock_guard lock(mutex_);
    motion_.advanceTo(StageClock::now());
    motion_.restart();
    resetRegistersLocked();
}

void StageController::raiseAxisError(std::uint16_t code) {
    std::lock_guard lock(mutex_);
    motion_.advanceTo(StageClock::now());
    motion_.raiseError(code);
    store32(config_.map.targetPosition, motion_.targetUm());
    refreshLocked();
}

}  // namespace cup::sim
