// Each fault knob of the simulated stage against the driver: the right error, no hang past the
// timeout, and recovery once the fault is gone. Elapsed times are measured, never slept.

#include <cstdio>

#include <gtest/gtest.h>

#include "stage_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::DeviceState;
using sim::StageFaultKind;

// The fixture's driver: 200 ms per reply. A status call is one request, so its failure must come
// after about one response timeout; the bound is generous for loaded or sanitised builds.
constexpr auto kResponseTimeout = 200ms;
constexpr auto kCallTimeout = 400ms;
constexpr auto kHangBound = kCallTimeout + 600ms;

class StageFaults : public StageFixture {
protected:
    // Fails one status call under the active fault; checks its code and that it came in time.
    Error failedStatus(ErrorCode expected) {
        const auto start = std::chrono::steady_clock::now();
        auto s = stage_->status(kCallTimeout);
        const auto took = elapsedSince(start);
        EXPECT_FALSE(s);
        if (s) return Error{};
        EXPECT_EQ(s.error().code, expected) << s.error().message;
        EXPECT_LT(took, kHangBound) << s.error().message;
        std::printf(
            "stage fault %s: failed after %lld ms (call timeout %lld ms, response "
            "timeout %lld ms)\n",
            ::testing::UnitTest::GetInstance()->current_test_info()->name(),
            static_cast<long long>(took.count()), static_cast<long long>(kCallTimeout.count()),
            static_cast<long long>(kResponseTimeout.count()));
        EXPECT_EQ(stage_->state(), DeviceState::kFault);
        return s.error();
    }

    // After the fault: reconnect, and the read-back and a move agree with the simulator.
    void expectRecovery() {
        auto report = stage_->reconnect();
        ASSERT_TRUE(report) << report.error().message;
        EXPECT_EQ(stage_->state(), DeviceState::kReady);
        auto s = stage_->status();
        ASSERT_TRUE(s) << s.error().message;
        EXPECT_NEAR(s->positionUm, sim_->positionUm(), 0.02);
        auto moved = stage_->moveTo(321.0);
        ASSERT_TRUE(moved) << moved.error().message;
        EXPECT_NEAR(moved->positionUm, 321.0, 0.05);
        EXPECT_NEAR(sim_->positionUm(), 321.0, 1e-6);
    }
};

std::string modbusHow(const Error& e) {
    const auto it = e.data.find("modbus");
    return it == e.data.end() ? "" : std::get<std::string>(it->second);
}

TEST_F(StageFaults, NoReplyTimesOutAfterTheResponseTimeoutAndRecovers) {
    sim_->faults().inject(StageFaultKind::kNoReply);
    const auto start = std::chrono::steady_clock::now();
    const Error e = failedStatus(ErrorCode::kDeviceFault);
    EXPECT_GE(elapsedSince(start), kResponseTimeout - 20ms);  // it did wait for the reply
    EXPECT_EQ(modbusHow(e), "timeout");
    EXPECT_NE(e.message.find("stage"), std::string::npos);
    EXPECT_NE(e.message.find("no reply within 200 ms"), std::string::npos) << e.message;

    // While the device is in fault, calls say so at once instead of timing out again.
    const auto again = std::chrono::steady_clock::now();
    auto blocked = stage_->moveTo(100.0);
    ASSERT_FALSE(blocked);
    EXPECT_EQ(blocked.error().code, ErrorCode::kDeviceFault);
    EXPECT_LT(elapsedSince(again), 100ms);

    sim_->faults().clear();
    expectRecovery();
}

TEST_F(StageFaults, ATimedOutMoveIsNotRepeatedAndTheStageIsWhereTheControllerSays) {
    // Lost replies to every request of the move: the controller may have acted on some.
    sim_->faults().inject(StageFaultKind::kNoReply);
    const auto start = std::chrono::steady_clock::now();
    auto moved = stage_->moveTo(500.0, true, kCallTimeout);
    ASSERT_FALSE(moved);
    EXPECT_EQ(moved.error().code, ErrorCode::kDeviceFault);
    EXPECT_LT(elapsedSince(start), kHangBound);
    sim_->faults().clear();
    ASSERT_TRUE(stage_->reconnect());
    auto s = stage_->status();
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->targetUm, sim_->truth().targetUm, 1e-9);
}

TEST_F(StageFaults, LatencyBelowTheResponseTimeoutOnlySlowsCalls) {
    sim_->faults().inject(StageFaultKind::kLatency, 60);
    const auto start = std::chrono::steady_clock::now();
    auto s = stage_->status(kCallTimeout);
    const auto took = elapsedSince(start);
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_GE(took, 55ms);
    EXPECT_LT(took, kHangBound);
    EXPECT_EQ(stage_->state(), DeviceState::kReady);
    sim_->faults().clear();
}

TEST_F(StageFaults, LatencyBeyondTheResponseTimeoutFaultsAndTheLateReplyIsIgnored) {
    sim_->faults().inject(StageFaultKind::kLatency, 450, 1);
    const Error e = failedStatus(ErrorCode::kDeviceFault);
    EXPECT_EQ(modbusHow(e), "timeout");
    expectRecovery();
}

TEST_F(StageFaults, DisconnectIsAFaultAndReconnectRecovers) {
    sim_->faults().inject(StageFaultKind::kDisconnect, 0, 1);
    const Error e = failedStatus(ErrorCode::kDeviceFault);
    EXPECT_EQ(modbusHow(e), "connection");
    EXPECT_NE(e.message.find("lost the connection"), std::string::npos) << e.message;
    EXPECT_TRUE(eventually([&] { return sim_->connectedClients() == 0; }));
    expectRecovery();
}

TEST_F(StageFaults, GarbledReplyIsAProtocolFaultAndRecovers) {
    sim_->faults().inject(StageFaultKind::kProtocolError, 0, 1);
    const Error e = failedStatus(ErrorCode::kDeviceFault);
    EXPECT_EQ(modbusHow(e), "protocol");
    expectRecovery();
}

TEST_F(StageFaults, ExceptionReplyIsAFaultNamingTheException) {
    sim_->faults().inject(StageFaultKind::kException, 4, 1);
    const Error e = failedStatus(ErrorCode::kDeviceFault);
    EXPECT_EQ(modbusHow(e), "exception");
    EXPECT_EQ(std::get<std::int64_t>(e.data.at("exception_code")), 4);
    expectRecovery();
}

TEST_F(StageFaults, StaleReplyIsNeverTakenAsTheAnswer) {
    ASSERT_TRUE(stage_->moveTo(100.0));
    // The reply to this read (position 100) is held back and would come in front of the next
    // answer on the same connection, dressed as it.
    sim_->faults().inject(StageFaultKind::kStaleReply, 0, 1);
    const Error e = failedStatus(ErrorCode::kDeviceFault);
    EXPECT_EQ(modbusHow(e), "timeout");
    EXPECT_EQ(sim_->faults().hits(StageFaultKind::kStaleReply), 1U);

    ASSERT_TRUE(stage_->reconnect());
    auto moved = stage_->moveTo(700.0);
    ASSERT_TRUE(moved) << moved.error().message;
    auto s = stage_->status();
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->positionUm, 700.0, 0.05);  // not the stale 100
    EXPECT_NEAR(s->positionUm, sim_->positionUm(), 0.02);
    EXPECT_NEAR(s->targetUm, 700.0, 1e-9);
}

TEST_F(StageFaults, ReconnectWaitsOutALateReplyButNoLongerThanTheResponseTimeout) {
    sim_->faults().inject(StageFaultKind::kNoReply, 0, 1);
    failedStatus(ErrorCode::kDeviceFault);
    const auto start = std::chrono::steady_clock::now();
    ASSERT_TRUE(stage_->reconnect());
    EXPECT_LT(elapsedSince(start), kResponseTimeout + 300ms);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
