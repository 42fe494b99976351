#include <cup/sim/stage_motion.h>

#include <algorithm>
#include <cmath>

namespace cup::sim {
namespace {

// Integration step: at 10 mm/s the carriage moves 0.2 µm per step, and the final step is
// snapped onto the target, so the profile's timing is good to a step.
constexpr std::chrono::microseconds kStep{20};
// Numerical slack when deciding whether the carriage sits on a travel end.
constexpr double kLimitToleranceUm = 1e-6;

}  // namespace

using StageCommandResult = stage::CommandResult;

StageMotion::StageMotion(const StageMotionConfig& config, StageClock::time_point now)
    : config_(config),
      now_(now),
      positionUm_(config.initialPositionUm),
      targetUm_(config.initialPositionUm),
      velocityUmPerS_(config.velocityUmPerS),
      accelerationUmPerS2_(config.accelerationUmPerS2),
      settleTime_(config.settleTime),
      windowUm_(config.inPositionWindowUm) {}

void StageMotion::advanceTo(StageClock::time_point now) {
    while (now_ < now) {
        if (phase_ == Phase::kIdle) {
            now_ = now;
            return;
        }
        if (phase_ == Phase::kSettling) {
            if (now < settledAt_) {
                now_ = now;
                return;
            }
            now_ = settledAt_;
            phase_ = Phase::kIdle;
            if (homing_) {
                homing_ = false;
                homed_ = true;
            }
            continue;
        }
        const auto step = std::min<StageClock::duration>(kStep, now - now_);
        integrate(std::chrono::duration<double>(step).count(), now_ + step);
        now_ += step;
    }
}

void StageMotion::integrate(double dt, StageClock::time_point stepEnd) {
    const double toGo = targetUm_ - positionUm_;
    const double topSpeed = homing_ ? config_.homingVelocityUmPerS : velocityUmPerS_;
    const double a = accelerationUmPerS2_;
    // The fastest speed from which the carriage can still stop on the target.
    const double wanted =
        std::copysign(std::min(topSpeed, std::sqrt(2.0 * a * std::abs(toGo))), toGo);
    speedUmPerS_ += std::clamp(wanted - speedUmPerS_, -a * dt, a * dt);
    const double step = speedUmPerS_ * dt;
    const bool reaches = toGo == 0.0 || (step * toGo > 0.0 && std::abs(step) >= std::abs(toGo));
    if (reaches) {
        positionUm_ = targetUm_;
        speedUmPerS_ = 0.0;
        phase_ = Phase::kSettling;
        settledAt_ = stepEnd + settleTime_;
        return;
    }
    positionUm_ = std::clamp(positionUm_ + step, config_.travelMinUm, config_.travelMaxUm);
}

StageCommandResult StageMotion::moveTo(double targetUm) {
    if (!enabled_) return StageCommandResult::kNotEnabled;
    if (errorCode_ != 0) return StageCommandResult::kInError;
    if (homing_) return StageCommandResult::kHoming;
    if (targetUm < config_.travelMinUm || targetUm > config_.travelMaxUm) {
        return StageCommandResult::kOutsideTravel;
    }
    targetUm_ = targetUm;
    phase_ = Phase::kMoving;
    return StageCommandResult::kAccepted;
}

StageCommandResult StageMotion::home() {
    if (!enabled_) return StageCommandResult::kNotEnabled;
    if (errorCode_ != 0) return StageCommandResult::kInError;
    homing_ = true;
    homed_ = false;
    targetUm_ = config_.homePositionUm;
    phase_ = Phase::kMoving;
    return StageCommandResult::kAccepted;
}

void StageMotion::stop() {
    homing_ = false;
    if (phase_ != Phase::kMoving) return;
    const double a = accelerationUmPerS2_;
    const double brakingUm = speedUmPerS_ * speedUmPerS_ / (2.0 * a);
    targetUm_ = std::clamp(positionUm_ + std::copysign(brakingUm, speedUmPerS_),
                           config_.travelMinUm, config_.travelMaxUm);
}

void StageMotion::disable() {
    enabled_ = false;
    homing_ = false;
    speedUmPerS_ = 0.0;
    phase_ = Phase::kIdle;
    targetUm_ = positionUm_;
}

void StageMotion::raiseError(std::uint16_t code) {
    errorCode_ = code;
    homing_ = false;
    speedUmPerS_ = 0.0;
    phase_ = Phase::kIdle;
    targetUm_ = positionUm_;
}

void StageMotion::restart() {
    disable();
    homed_ = false;
    errorCode_ = 0;
    velocityUmPerS_ = config_.velocityUmPerS;
    accelerationUmPerS2_ = config_.accelerationUmPerS2;
    settleTime_ = config_.settleTime;
    windowUm_ = config_.inPositionWindowUm;
}

bool StageMotion::inPosition() const {
    return phase_ == Phase::kIdle && std::abs(positionUm_ - targetUm_) <= windowUm_;
}

bool StageMotion::atNegativeLimit() const {
    return positionUm_ <= config_.travelMinUm + kLimitToleranceUm;
}

bool StageMotion::atPositiveLimit() const {
    return positionUm_ >= config_.travelMaxUm - kLimitToleranceUm;
}

}  // namespace cup::sim
