// The `modbus` stage driver against the simulated stage over real Modbus TCP on loopback.

#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include <cup/drivers/delay_line.h>

#include "stage_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::DeviceState;
using drivers::StageSettings;

class StageDriver : public StageFixture {};

std::string fieldOf(const Error& e) { return std::get<std::string>(e.data.at("field")); }

TEST_F(StageDriver, ConnectEnablesTheAxisAndReadsStatusInOneRequest) {
    ASSERT_EQ(stage_->state(), DeviceState::kReady);
    EXPECT_TRUE(sim_->truth().enabled);
    const auto before = sim_->truth().requests;
    auto s = stage_->status();
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_EQ(sim_->truth().requests, before + 1);  // flags and position from one read
    EXPECT_TRUE(s->enabled);
    EXPECT_NEAR(s->positionUm, sim_->positionUm(), 0.02);
    EXPECT_NEAR(s->targetUm, 50.0, 1e-9);
}

TEST_F(StageDriver, MoveWaitsUntilSettledAtTheTarget) {
    const auto start = std::chrono::steady_clock::now();
    auto s = stage_->moveTo(150.0);
    const auto took = elapsedSince(start);
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_TRUE(s->inPosition);
    EXPECT_FALSE(s->moving);
    EXPECT_NEAR(s->positionUm, 150.0, 0.05);
    EXPECT_NEAR(sim_->positionUm(), 150.0, 1e-6);
    // 100 µm at 2 mm/s and 50 mm/s²: two 40 ms ramps and 10 ms cruising, then 10 ms settling.
    EXPECT_GE(took, 95ms);
    EXPECT_LT(took, 1000ms);
}

TEST_F(StageDriver, MoveWithoutWaitReturnsWhileMovingAndCanBeWaitedFor) {
    auto s = stage_->moveTo(1000.0, false);
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_TRUE(s->moving);
    EXPECT_FALSE(s->inPosition);
    auto settled = stage_->waitUntilInPosition(1000.0, 2000ms);
    ASSERT_TRUE(settled) << settled.error().message;
    EXPECT_NEAR(settled->positionUm, 1000.0, 0.05);
}

TEST_F(StageDriver, MoveByStepsFromTheCommandedTarget) {
    ASSERT_TRUE(stage_->moveTo(100.0));
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(stage_->moveBy(0.5));
    auto s = stage_->status();
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->targetUm, 102.5, 1e-9);  // no drift from the noisy read-back
    EXPECT_NEAR(sim_->positionUm(), 102.5, 1e-6);
}

TEST_F(StageDriver, HomeRunsToTheReference) {
    EXPECT_FALSE(sim_->truth().homed);
    auto s = stage_->home();
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_TRUE(s->homed);
    EXPECT_FALSE(s->homing);
    EXPECT_NEAR(s->positionUm, 10.0, 0.05);
    EXPECT_TRUE(sim_->truth().homed);
}

TEST_F(StageDriver, StopMidMoveComesToRestShortOfTheTarget) {
    ASSERT_TRUE(stage_->moveTo(1900.0, false));
    ASSERT_TRUE(eventually([&] { return sim_->truth().speedUmPerS > 1000.0; }));
    auto s = stage_->stop();
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_FALSE(s->moving);
    const double rest = sim_->positionUm();
    EXPECT_GT(rest, 60.0);
    EXPECT_LT(rest, 1800.0);
    EXPECT_NEAR(s->targetUm, rest, 0.01);
    EXPECT_NEAR(sim_->positionUm(), rest, 1e-9);  // at rest: it stays there
}

TEST_F(StageDriver, StopFromAnotherThreadEndsAWaitingMoveAsAborted) {
    Expected<drivers::StageStatus> moved = Error{};
    std::thread mover([&] { moved = stage_->moveTo(1900.0); });
    EXPECT_TRUE(eventually([&] { return sim_->truth().speedUmPerS > 1000.0; }));
    auto stopped = stage_->stop();
    mover.join();
    ASSERT_TRUE(stopped) << stopped.error().message;
    ASSERT_FALSE(moved);
    EXPECT_EQ(moved.error().code, ErrorCode::kAborted) << moved.error().message;
    EXPECT_EQ(stage_->state(), DeviceState::kReady);
}

TEST_F(StageDriver, SoftLimitsRejectTargetsBeforeAnyMotion) {
    StageSettings limits;
    limits.softLimitsUm = drivers::StageLimitsUm{20.0, 500.0};
    ASSERT_TRUE(stage_->configure(limits));
    EXPECT_DOUBLE_EQ(sim_->truth().softLimitMinUm, 20.0);
    const auto commands = sim_->truth().commandCount;

    auto far = stage_->moveTo(600.0);
    ASSERT_FALSE(far);
    EXPECT_EQ(far.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(fieldOf(far.error()), "position_um");

    auto step = stage_->moveBy(-40.0);  // 50 − 40 = 10 < 20
    ASSERT_FALSE(step);
    EXPECT_EQ(fieldOf(step.error()), "delta_um");

    ASSERT_TRUE(stage_->setZero(100.0));
    auto late = stage_->moveToDelay(5000.0);  // 100 µm + 749 µm
    ASSERT_FALSE(late);
    EXPECT_EQ(fieldOf(late.error()), "delay_fs");

    EXPECT_EQ(sim_->truth().commandCount, commands);  // nothing was sent to move
    EXPECT_FALSE(sim_->truth().moving);
    EXPECT_EQ(stage_->state(), DeviceState::kReady);
}

TEST_F(StageDriver, DelayMovesGoThroughTheZeroPosition) {
    auto zeroed = stage_->setZero(100.0);
    ASSERT_TRUE(zeroed);
    EXPECT_DOUBLE_EQ(stage_->zeroPositionUm(), 100.0);
    auto s = stage_->moveToDelay(667.128190);  // 100 µm of travel, double pass
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_NEAR(sim_->positionUm(), 200.0, 1e-3);
    EXPECT_NEAR(s->delayFs, 667.128, 0.5);  // read-back noise is ~2 nm ≈ 0.013 fs
    EXPECT_DOUBLE_EQ(s->zeroPositionUm, 100.0);

    auto here = stage_->setZero();  // the current position becomes zero delay
    ASSERT_TRUE(here);
    EXPECT_NEAR(stage_->zeroPositionUm(), 200.0, 0.02);
    EXPECT_DOUBLE_EQ(here->delayFs, 0.0);
}

TEST_F(StageDriver, ConfigureRejectsBadValuesNamingTheField) {
    StageSettings bad;
    bad.velocityUmPerS = -5.0;
    auto refused = stage_->configure(bad);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(fieldOf(refused.error()), "velocity_um_per_s");

    StageSettings inverted;
    inverted.softLimitsUm = drivers::StageLimitsUm{500.0, 20.0};
    auto limits = stage_->configure(inverted);
    ASSERT_FALSE(limits);
    EXPECT_EQ(fieldOf(limits.error()), "soft_limits_um");
    EXPECT_FALSE(stage_->desiredSettings().softLimitsUm);
}

TEST_F(StageDriver, ControllerRefusalOfASettingIsInvalidParamsAndTheStageStaysReady) {
    StageSettings fast;
    fast.velocityUmPerS = 50000.0;  // the controller allows 10 mm/s
    auto refused = stage_->configure(fast);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidParams) << refused.error().message;
    EXPECT_EQ(fieldOf(refused.error()), "velocity_um_per_s");
    EXPECT_DOUBLE_EQ(sim_->truth().velocityUmPerS, 2000.0);  // unchanged
    EXPECT_EQ(stage_->state(), DeviceState::kReady);
    EXPECT_DOUBLE_EQ(*stage_->desiredSettings().velocityUmPerS, 2000.0);
}

TEST_F(StageDriver, ConfigureReturnsWhatTheControllerHolds) {
    StageSettings s;
    s.inPositionWindowUm = 0.0304;  // 30.4 nm → 30 counts
    s.settleTime = 15ms;
    auto held = stage_->configure(s);
    ASSERT_TRUE(held) << held.error().message;
    EXPECT_DOUBLE_EQ(*held->inPositionWindowUm, 0.030);
    EXPECT_EQ(*held->settleTime, 15ms);
    EXPECT_DOUBLE_EQ(*held->velocityUmPerS, 2000.0);
    EXPECT_EQ(sim_->truth().settleTime, 15ms);
}

TEST_F(StageDriver, ReconnectWritesTheDesiredSettingsAgain) {
    StageSettings s;
    s.velocityUmPerS = 3000.0;
    s.accelerationUmPerS2 = 60000.0;
    s.softLimitsUm = drivers::StageLimitsUm{5.0, 1500.0};
    s.inPositionWindowUm = 0.04;
    s.settleTime = 12ms;
    ASSERT_TRUE(stage_->configure(s));

    sim_->powerCycle();  // the controller forgets everything and disables the axis
    ASSERT_DOUBLE_EQ(sim_->truth().velocityUmPerS, 2000.0);
    ASSERT_FALSE(sim_->truth().enabled);

    auto report = stage_->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_EQ(report->reapplied, (std::vector<std::string>{
                                     "velocity_um_per_s", "acceleration_um_per_s2",
                                     "soft_limits_um", "in_position_window_um", "settle_time_ms"}));
    const auto truth = sim_->truth();
    EXPECT_TRUE(truth.enabled);
    EXPECT_DOUBLE_EQ(truth.velocityUmPerS, 3000.0);
    EXPECT_DOUBLE_EQ(truth.accelerationUmPerS2, 60000.0);
    EXPECT_DOUBLE_EQ(truth.softLimitMinUm, 5.0);
    EXPECT_DOUBLE_EQ(truth.softLimitMaxUm, 1500.0);
    EXPECT_DOUBLE_EQ(truth.inPositionWindowUm, 0.04);
    EXPECT_EQ(truth.settleTime, 12ms);
    EXPECT_TRUE(stage_->moveTo(300.0));
}

TEST_F(StageDriver, CallsWhileDisconnectedAreDeviceUnavailable) {
    stage_->disconnect();
    auto s = stage_->status();
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kDeviceUnavailable);
    auto m = stage_->moveTo(100.0);
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::kDeviceUnavailable);
    // Settings given meanwhile are kept and written at the next connect.
    StageSettings later;
    later.settleTime = 7ms;
    ASSERT_TRUE(stage_->configure(later));
    ASSERT_TRUE(stage_->connect());
    EXPECT_EQ(sim_->truth().settleTime, 7ms);
}

TEST_F(StageDriver, AxisErrorDuringAMoveIsADeviceFaultNamingTheCode) {
    Expected<drivers::StageStatus> moved = Error{};
    std::thread mover([&] { moved = stage_->moveTo(1900.0); });
    EXPECT_TRUE(eventually([&] { return sim_->truth().moving; }));
    sim_->raiseAxisError(42);
    mover.join();
    ASSERT_FALSE(moved);
    EXPECT_EQ(moved.error().code, ErrorCode::kDeviceFault);
    EXPECT_NE(moved.error().message.find("error code 42"), std::string::npos)
        << moved.error().message;
    // The controller refuses motion until the error is cleared; the driver says so.
    auto again = stage_->moveTo(100.0);
    ASSERT_FALSE(again);
    EXPECT_NE(again.error().message.find("in error"), std::string::npos) << again.error().message;
}

TEST_F(StageDriver, ModelIdOfAnotherControllerRefusesToConnect) {
    auto config = driverConfigFor(*sim_);
    config.expectedModelId = 0x1234;
    auto made = drivers::makeModbusStage(config);
    ASSERT_TRUE(made);
    auto connected = (*made)->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_EQ((*made)->state(), DeviceState::kDisconnected);
}

TEST_F(StageDriver, NothingListeningIsDeviceUnavailableNamingTheAddress) {
    auto config = driverConfigFor(*sim_);
    const int port = sim_->port();
    sim_.reset();
    config.endpoint.port = port;
    auto made = drivers::makeModbusStage(config);
    ASSERT_TRUE(made);
    auto connected = (*made)->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(connected.error().message.find("127.0.0.1:" + std::to_string(port)),
              std::string::npos)
        << connected.error().message;
}

TEST_F(StageDriver, RtuToAMissingSerialDeviceIsUnavailableNamingIt) {
    drivers::ModbusStageConfig config;
    config.endpoint.transport = drivers::ModbusEndpoint::Transport::kRtu;
    config.endpoint.serialDevice = "/dev/cup-no-such-serial-port";
    config.endpoint.baud = 57600;
    config.endpoint.parity = 'E';
    auto made = drivers::makeModbusStage(config);
    ASSERT_TRUE(made) << made.error().message;
    auto connected = (*made)->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(connected.error().message.find("/dev/cup-no-such-serial-port"), std::string::npos)
        << connected.error().message;

    config.endpoint.parity = 'X';
    auto bad = drivers::makeModbusStage(config);
    ASSERT_FALSE(bad);
    EXPECT_EQ(fieldOf(bad.error()), "endpoint.parity");
}

// Another word order and count size on both ends; the registers hold what a hand computation
// says they must.
TEST_F(StageDriver, WordOrderAndScaleHoldOverTheWire) {
    stage_.reset();
    sim_.reset();
    auto simConfig = fastStageConfig();
    simConfig.wordOrder = sim::stage::WordOrder::kLowWordFirst;
    simConfig.nmPerCount = 2.5;
    startSimulator(simConfig);
    auto config = driverConfigFor(*sim_);
    config.wordOrder = drivers::StageWordOrder::kLowWordFirst;
    config.nmPerCount = 2.5;
    stage_ = connectDriver(config);
    ASSERT_TRUE(stage_);

    ASSERT_TRUE(stage_->moveTo(1234.5675));  // 1 234 567.5 nm = 493 827 counts = 0x00078903
    EXPECT_NEAR(sim_->positionUm(), 1234.5675, 1e-9);
    RawModbusClient raw(sim_->address(), sim_->port());
    ASSERT_TRUE(raw.connected());
    const auto target = raw.read(6, 2);
    ASSERT_EQ(target.size(), 2U);
    EXPECT_EQ(target[0], 0x8903);  // low word first
    EXPECT_EQ(target[1], 0x0007);
    const auto velocity = raw.read(8, 2);  // 2000 µm/s = 800 000 counts/s = 0x000C3500
    ASSERT_EQ(velocity.size(), 2U);
    EXPECT_EQ(velocity[0], 0x3500);
    EXPECT_EQ(velocity[1], 0x000C);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
