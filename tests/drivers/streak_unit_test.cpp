// The remoteex driver against the simulated streak unit over TCP on loopback: every command,
// the safety rules, reconnect.

#include <algorithm>

#include "streak_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::DeviceState;
using drivers::Shutter;
using drivers::StreakMode;
using drivers::StreakUnitSettings;

std::ptrdiff_t positionOf(const std::vector<std::string>& log, const std::string& line) {
    const auto found = std::find(log.rbegin(), log.rend(), line);
    return found == log.rend() ? -1 : std::distance(found, log.rend()) - 1;
}

TEST_F(StreakUnitTest, ConnectsStartsTheApplicationAndReadsTheLimits) {
    auto unit = connectedUnit();
    EXPECT_EQ(unit->state(), DeviceState::kReady);
    EXPECT_TRUE(server_->applicationStarted());
    auto limits = unit->limits();
    ASSERT_TRUE(limits) << limits.error().message;
    ASSERT_EQ(limits->timeRanges.size(), 10u);
    EXPECT_NEAR(limits->timeRanges.front(), 64e-12, 1e-20);
    EXPECT_NEAR(limits->timeRanges.back(), 50e-9, 1e-18);
    EXPECT_EQ(limits->mcpGainMin, 0);
    EXPECT_EQ(limits->mcpGainMax, 63);
    const auto log = server_->commandLog();
    ASSERT_FALSE(log.empty());
    EXPECT_EQ(log.front(), "AppStart()");
    EXPECT_GE(positionOf(log, "DevParamInfoEx(Streakcamera,Time Range)"), 0);
}

TEST_F(StreakUnitTest, EverySettingRoundTripsOverTheWire) {
    auto unit = connectedUnit();
    StreakUnitSettings wanted;
    wanted.timeRange = 500e-12;
    wanted.mcpGain = 30;
    wanted.mode = StreakMode::kOperate;
    wanted.shutter = Shutter::kOpen;
    auto applied = unit->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_EQ(*applied, wanted);
    EXPECT_EQ(unit->desired(), wanted);

    const sim::StreakSettings truth = server_->settings();  // what the world would read
    EXPECT_NEAR(truth.timeRange, 500e-12, 1e-20);
    EXPECT_EQ(truth.mcpGain, 30);
    EXPECT_EQ(truth.mode, sim::StreakMode::kOperate);
    EXPECT_TRUE(truth.shutterOpen);

    const auto log = server_->commandLog();
    EXPECT_GE(positionOf(log, "DevParamSet(Streakcamera,Time Range,500 ps)"), 0);
    EXPECT_GE(positionOf(log, "DevParamSet(Streakcamera,Shutter,Open)"), 0);
    auto readBack = unit->readBack();
    ASSERT_TRUE(readBack) << readBack.error().message;
    EXPECT_EQ(*readBack, wanted);
}

TEST_F(StreakUnitTest, GainRisesOnlyAfterTheSweepRuns) {
    auto unit = connectedUnit();
    StreakUnitSettings wanted;
    wanted.mode = StreakMode::kOperate;
    wanted.mcpGain = 40;
    ASSERT_TRUE(unit->configure(wanted));
    const auto log = server_->commandLog();
    EXPECT_LT(positionOf(log, "DevParamSet(Streakcamera,Mode,Operate)"),
              positionOf(log, "DevParamSet(Streakcamera,MCP Gain,40)"));
}

TEST_F(StreakUnitTest, FocusModeTakesTheMcpGainToZeroFirst) {
    auto unit = connectedUnit();
    StreakUnitSettings wanted;
    wanted.mode = StreakMode::kOperate;
    wanted.mcpGain = 40;
    ASSERT_TRUE(unit->configure(wanted));
    EXPECT_EQ(server_->settings().mcpGain, 40);

    wanted.mode = StreakMode::kFocus;  // gain still asked at 40: Focus overrides it
    auto applied = unit->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_EQ(applied->mcpGain, 0);
    EXPECT_EQ(applied->mode, StreakMode::kFocus);
    EXPECT_EQ(server_->settings().mcpGain, 0);
    EXPECT_EQ(server_->settings().mode, sim::StreakMode::kFocus);
    const auto log = server_->commandLog();
    EXPECT_LT(positionOf(log, "DevParamSet(Streakcamera,MCP Gain,0)"),
              positionOf(log, "DevParamSet(Streakcamera,Mode,Focus)"));
}

TEST_F(StreakUnitTest, SafeStopZeroesTheGainForGood) {
    auto unit = connectedUnit();
    StreakUnitSettings wanted;
    wanted.mode = StreakMode::kOperate;
    wanted.mcpGain = 50;
    ASSERT_TRUE(unit->configure(wanted));
    ASSERT_TRUE(unit->safeStop());
    EXPECT_EQ(server_->settings().mcpGain, 0);
    EXPECT_EQ(unit->desired().mcpGain, 0);
    ASSERT_TRUE(unit->reconnect());  // a reconnect does not raise it again
    EXPECT_EQ(server_->settings().mcpGain, 0);
}

TEST_F(StreakUnitTest, DisconnectLeavesTheGainAtZero) {
    auto unit = connectedUnit();
    StreakUnitSettings wanted;
    wanted.mode = StreakMode::kOperate;
    wanted.mcpGain = 25;
    ASSERT_TRUE(unit->configure(wanted));
    unit->disconnect();
    EXPECT_EQ(server_->settings().mcpGain, 0);
    EXPECT_EQ(unit->state(), DeviceState::kDisconnected);
}

TEST_F(StreakUnitTest, ValuesOutsideTheLimitsAreRefusedBeforeTheWire) {
    auto unit = connectedUnit();
    const auto sentBefore = server_->commandsReceived();
    StreakUnitSettings wanted;
    wanted.timeRange = 3e-9;  // not among the unit's choices
    auto refused = unit->configure(wanted);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(toString(refused.error().data.at("field")), "time_range_ps");
    EXPECT_NE(refused.error().message.find("500 ps"), std::string::npos);  // lists the choices

    wanted = StreakUnitSettings{};
    wanted.timeRange = 64e-12;
    wanted.mode = StreakMode::kOperate;
    wanted.mcpGain = 70;
    refused = unit->configure(wanted);
    ASSERT_FALSE(refused);
    EXPECT_EQ(toString(refused.error().data.at("field")), "mcp_gain");
    EXPECT_EQ(unit->state(), DeviceState::kReady);
    // The refused gain never reached the unit (the settings before it did).
    for (const auto& line : server_->commandLog()) {
        EXPECT_EQ(line.find("MCP Gain,70"), std::string::npos);
    }
    EXPECT_GT(server_->commandsReceived(), sentBefore);
}

TEST_F(StreakUnitTest, ReconnectReappliesEverySettingToARestartedUnit) {
    auto unit = connectedUnit();
    StreakUnitSettings wanted;
    wanted.timeRange = 2e-9;
    wanted.mcpGain = 33;
    wanted.mode = StreakMode::kOperate;
    wanted.shutter = Shutter::kOpen;
    ASSERT_TRUE(unit->configure(wanted));

    const std::uint16_t port = server_->port();
    const std::uint16_t dataPort = server_->dataPort();
    server_.reset();  // the HPD-TA computer restarts: the unit comes back at its defaults
    EXPECT_TRUE(eventually([&] { return unit->state() == DeviceState::kFault; }, 1000ms));
    startServer(port, dataPort);
    EXPECT_EQ(server_->settings().mcpGain, sim::StreakSettings{}.mcpGain);

    auto report = unit->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_EQ(report->reapplied,
              (std::vector<std::string>{"time_range_ps", "streak_mode", "shutter", "mcp_gain"}));
    const sim::StreakSettings truth = server_->settings();
    EXPECT_NEAR(truth.timeRange, 2e-9, 1e-18);
    EXPECT_EQ(truth.mcpGain, 33);
    EXPECT_EQ(truth.mode, sim::StreakMode::kOperate);
    EXPECT_TRUE(truth.shutterOpen);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
