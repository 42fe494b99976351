#pragma once
// The physics of the simulated piezo stage: a trapezoidal move (velocity and acceleration
// limits), a settle time before "in position", travel limits and a homing run to a reference.
// Advanced by the caller's clock, so it needs no thread of its own. Neither thread-safe nor
// thread-bound: the simulated controller guards it.

#include <chrono>
#include <cstdint>

#include <cup/sim/protocol/stage_manual.h>

namespace cup::sim {

using StageClock = std::chrono::steady_clock;

struct StageMotionConfig {
    double travelMinUm = 0.0;
    double travelMaxUm = 25000.0;
    double initialPositionUm = 1000.0;  // where the carriage sits at power-on
    double homePositionUm = 0.0;        // the reference a homing run goes to
    double velocityUmPerS = 2000.0;
    double accelerationUmPerS2 = 20000.0;
    double maxVelocityUmPerS = 10000.0;
    double maxAccelerationUmPerS2 = 200000.0;
    double homingVelocityUmPerS = 2000.0;
    std::chrono::milliseconds settleTime{20};
    double inPositionWindowUm = 0.05;
    double positionNoiseUm = 0.002;  // rms noise of the controller's position read-back
};

class StageMotion {
public:
    StageMotion(const StageMotionConfig& config, StageClock::time_point now);

    void advanceTo(StageClock::time_point now);

    // Commands; each answers as the controller's result register would.
    stage::CommandResult moveTo(double targetUm);
    stage::CommandResult home();
    void stop();  // decelerates; the target becomes the point where it comes to rest
    void enable() { enabled_ = true; }
    void disable();  // the servo lets go where the carriage is
    void clearError() { errorCode_ = 0; }
    void raiseError(std::uint16_t code);  // the axis stops and refuses motion until cleared
    // A controller restart: disabled, reference lost, settings back to the configuration; the
    // carriage stays where it is.
    void restart();

    void setVelocity(double umPerS) { velocityUmPerS_ = umPerS; }
    void setAcceleration(double umPerS2) { accelerationUmPerS2_ = umPerS2; }
    void setSettleTime(std::chrono::milliseconds settle) { settleTime_ = settle; }
    void setInPositionWindow(double um) { windowUm_ = um; }

    double positionUm() const { return positionUm_; }
    double speedUmPerS() const { return speedUmPerS_; }
    double targetUm() const { return targetUm_; }
    bool moving() const { return phase_ != Phase::kIdle; }  // settling counts as moving
    bool inPosition() const;
    bool homed() const { return homed_; }
    bool homing() const { return homing_; }
    bool enabled() const { return enabled_; }
    std::uint16_t errorCode() const { return errorCode_; }
    bool atNegativeLimit() const;
    bool atPositiveLimit() const;
    const StageMotionConfig& config() const { return config_; }

private:
    enum class Phase { kIdle, kMoving, kSettling };
    void integrate(double dtSeconds, StageClock::time_point stepEnd);

    StageMotionConfig config_;
    StageClock::time_point now_;
    double positionUm_;
    double speedUmPerS_ = 0.0;  // signed
    double targetUm_;
    double velocityUmPerS_;
    double accelerationUmPerS2_;
    std::chrono::milliseconds settleTime_;
    double windowUm_;
    Phase phase_ = Phase::kIdle;
    StageClock::time_point settledAt_{};
    bool enabled_ = false;
    bool homed_ = false;
    bool homing_ = false;
    std::uint16_t errorCode_ = 0;
};

}  // namespace cup::sim
