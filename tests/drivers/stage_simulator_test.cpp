// The simulated stage seen by plain libmodbus clients: it listens where told, serves several
// clients, refuses bad writes with exceptions, and its stale-reply knob really springs the trap
// that the driver's recovery is there for.

#include <modbus.h>

#include <gtest/gtest.h>

#include "stage_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using sim::StageFaultKind;

class StageSimulator : public StageFixture {
protected:
    void SetUp() override { startSimulator(fastStageConfig()); }
};

TEST_F(StageSimulator, PortZeroPicksAFreePortAndATakenPortIsAnErrorNamingIt) {
    EXPECT_GT(sim_->port(), 0);
    auto config = fastStageConfig();
    config.port = sim_->port();
    auto second = sim::StageSimulator::start(config);
    ASSERT_FALSE(second);
    EXPECT_NE(second.error().message.find("127.0.0.1:" + std::to_string(sim_->port())),
              std::string::npos)
        << second.error().message;
}

TEST_F(StageSimulator, ListensOnOtherLoopbackAddressesButNeverBeyondLoopback) {
    auto config = fastStageConfig();
    config.address = "127.0.0.3";
    auto other = sim::StageSimulator::start(config);
    ASSERT_TRUE(other) << other.error().message;
    RawModbusClient client("127.0.0.3", (*other)->port());
    ASSERT_TRUE(client.connected());
    EXPECT_EQ(client.read(0, 1), (std::vector<std::uint16_t>{0x5D01}));

    config.address = "0.0.0.0";
    auto everywhere = sim::StageSimulator::start(config);
    ASSERT_FALSE(everywhere);
    EXPECT_EQ(everywhere.error().code, ErrorCode::kInvalidParams);
}

TEST_F(StageSimulator, RefusesBadWritesWithExceptionsAndKeepsTheOldValues) {
    RawModbusClient client(sim_->address(), sim_->port());
    ASSERT_TRUE(client.connected());
    EXPECT_EQ(client.write(16, {0}), EMBXILVAL);               // in-position window 0
    EXPECT_EQ(client.write(18, {99}), EMBXILVAL);              // no such command
    EXPECT_EQ(client.write(8, {0, 0}), EMBXILVAL);             // velocity 0
    EXPECT_EQ(client.write(8, {0x7FFF, 0xFFFF}), EMBXILVAL);   // beyond the maximum
    EXPECT_EQ(client.write(12, {0, 500, 0, 100}), EMBXILVAL);  // soft min > max
    EXPECT_EQ(client.write(4, {0, 0}), EMBXILADD);             // actual position is read-only
    EXPECT_EQ(client.write(19, {7}), EMBXILADD);               // so is the sequence counter
    EXPECT_EQ(client.write(9, {5}), EMBXILADD);                // half of a 32-bit value
    EXPECT_EQ(client.write(22, {1}), EMBXILADD);               // unused
    EXPECT_EQ(client.write(200, {1}), EMBXILADD);              // beyond the map
    const auto truth = sim_->truth();
    EXPECT_DOUBLE_EQ(truth.velocityUmPerS, 2000.0);
    EXPECT_DOUBLE_EQ(truth.inPositionWindowUm, 0.05);
    EXPECT_EQ(truth.commandCount, 0);
    EXPECT_EQ(client.write(16, {40}), 0);  // a good write is taken
    EXPECT_DOUBLE_EQ(sim_->truth().inPositionWindowUm, 0.04);
}

TEST_F(StageSimulator, ServesSeveralClientsAtOnce) {
    stage_ = connectDriver(driverConfigFor(*sim_));
    RawModbusClient a(sim_->address(), sim_->port());
    RawModbusClient b(sim_->address(), sim_->port());
    ASSERT_TRUE(a.connected() && b.connected());
    EXPECT_TRUE(eventually([&] { return sim_->connectedClients() == 3; }));
    ASSERT_TRUE(stage_->moveTo(400.0, false));
    EXPECT_EQ(a.read(0, 1), (std::vector<std::uint16_t>{0x5D01}));
    EXPECT_EQ(b.read(6, 2), (std::vector<std::uint16_t>{0x0006, 0x1A80}));  // 400 000 nm
    ASSERT_TRUE(stage_->waitUntilInPosition(400.0, 2000ms));
    const auto status = a.read(2, 1);
    ASSERT_EQ(status.size(), 1U);
    EXPECT_TRUE((status[0] & (1U << 2U)) != 0);  // in position
}

TEST_F(StageSimulator, MoveCommandsAreCountedAndAnsweredInTheResultRegister) {
    RawModbusClient client(sim_->address(), sim_->port());
    ASSERT_TRUE(client.connected());
    EXPECT_EQ(client.write(6, {0x0001, 0x86A0}), 0);  // target 100 000 nm
    EXPECT_EQ(client.write(18, {4}), 0);              // move absolute, axis not enabled yet
    EXPECT_EQ(client.read(19, 2), (std::vector<std::uint16_t>{1, 2}));  // counted, not enabled
    EXPECT_EQ(client.write(18, {1}), 0);                                // enable
    EXPECT_EQ(client.write(18, {4}), 0);
    EXPECT_EQ(client.read(19, 2), (std::vector<std::uint16_t>{3, 0}));
    EXPECT_TRUE(eventually([&] { return sim_->truth().inPosition; }));
    EXPECT_NEAR(sim_->positionUm(), 100.0, 1e-9);
}

// Why the driver never reuses a connection after a timeout: a client that does takes the held
// reply for the answer to its next request, and stays one answer behind from then on.
TEST_F(StageSimulator, StaleReplyFoolsAClientThatKeepsItsConnection) {
    RawModbusClient client(sim_->address(), sim_->port(), 100ms);
    RawModbusClient other(sim_->address(), sim_->port());
    ASSERT_TRUE(client.connected() && other.connected());
    const std::vector<std::uint16_t> old{0, 50000};  // target 50 µm, in nm
    const std::vector<std::uint16_t> changed{0, 60000};
    ASSERT_EQ(client.read(6, 2), old);

    sim_->faults().inject(StageFaultKind::kStaleReply, 0, 1);
    EXPECT_TRUE(client.read(6, 2).empty());
    EXPECT_EQ(client.lastError(), ETIMEDOUT);

    ASSERT_EQ(other.write(6, changed), 0);
    ASSERT_EQ(other.read(6, 2), changed);
    EXPECT_EQ(client.read(6, 2), old);       // the stale reply, accepted as this answer
    EXPECT_TRUE(client.read(6, 2).empty());  // and now every answer is the previous one's
    EXPECT_EQ(client.lastError(), EMBBADDATA);
}

TEST_F(StageSimulator, FaultKnobsUseTheApiNamesAndCountDown) {
    for (const char* name :
         {"latency_ms", "no_reply", "disconnect", "protocol_error", "exception", "stale_reply"}) {
        auto kind = sim::parseStageFault(name);
        ASSERT_TRUE(kind) << name;
        EXPECT_EQ(sim::apiName(*kind), name);
    }
    EXPECT_EQ(sim::parseStageFault("drop_frames").error().code, ErrorCode::kInvalidParams);

    sim_->faults().inject(StageFaultKind::kException, 2, 2);
    RawModbusClient client(sim_->address(), sim_->port());
    ASSERT_TRUE(client.connected());
    EXPECT_TRUE(client.read(0, 1).empty());
    EXPECT_EQ(client.lastError(), EMBXILADD);  // the injected code, 2
    ASSERT_EQ(sim_->faults().active().size(), 1U);
    EXPECT_EQ(sim_->faults().active()[0].remaining, 1);
    EXPECT_TRUE(client.read(0, 1).empty());
    EXPECT_TRUE(sim_->faults().active().empty());
    EXPECT_EQ(client.read(0, 1), (std::vector<std::uint16_t>{0x5D01}));
    EXPECT_EQ(sim_->faults().hits(StageFaultKind::kException), 2U);
}

TEST_F(StageSimulator, StopsItsThreadAndClosesConnectionsWithItsOwner) {
    RawModbusClient client(sim_->address(), sim_->port(), 200ms);
    ASSERT_TRUE(client.connected());
    const int port = sim_->port();
    sim_.reset();
    EXPECT_TRUE(client.read(0, 1).empty());
    RawModbusClient late("127.0.0.1", port);
    EXPECT_FALSE(late.connected());
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
