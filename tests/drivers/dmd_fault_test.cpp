// Each fault knob of the emulated DLPC900 against the real driver: the right error, no wait
// past the driver's timeout, and recovery once the fault clears. No sleeps: every wait is the
// driver's own.

#include <gtest/gtest.h>

#include <cup/core/mask.h>
#include <cup/drivers/dmd_protocol.h>

#include "dmd_test_rig.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::DeviceState;
using drivers::Milliseconds;
using sim::DmdFault;

constexpr Milliseconds kTimeout{200};
// A call may overrun its timeout by scheduling and the error read-back, never by much.
constexpr double kBoundSeconds = 0.2 + 0.5;

class DmdFaults : public ::testing::TestWithParam<DmdWire> {
protected:
    void SetUp() override {
        ASSERT_TRUE(rig_.dmd);
        auto connected = rig_.dmd->connect();
        ASSERT_TRUE(connected) << connected.error().message;
        ASSERT_TRUE(rig_.dmd->loadMask(7));
    }

    // After the fault clears, a reconnect brings the mask back.
    void expectRecovery() {
        rig_.emulator->clearFaults();
        auto report = rig_.dmd->reconnect();
        ASSERT_TRUE(report) << report.error().message;
        EXPECT_EQ(report->reapplied, std::vector<std::string>{"mask"});
        auto shown = rig_.shownWindow(origin_, 256, 256);
        ASSERT_TRUE(shown);
        EXPECT_EQ(*shown, *drivers::toBitPattern(*core::randomBinaryMask(256, 256, 7)));
        auto status = rig_.dmd->status();
        ASSERT_TRUE(status) << status.error().message;
        EXPECT_TRUE(status->displaying);
    }

    static sim::Dlpc900EmulatorConfig small() {
        sim::Dlpc900EmulatorConfig config;
        config.geometry = smallMirrors();
        return config;
    }

    const drivers::MaskOrigin origin_ = drivers::centredOrigin(smallArray(), 256, 256);
    DmdRig rig_{GetParam(), kTimeout, {}, small()};
};

TEST_P(DmdFaults, NoReplyTimesOutThenRecovers) {
    rig_.emulator->injectFault(DmdFault::kNoReply);
    Stopwatch watch;
    auto status = rig_.dmd->status();
    const double took = watch.seconds();
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kDeviceFault);
    EXPECT_NE(status.error().message.find("got no answer within"), std::string::npos)
        << status.error().message;
    EXPECT_GE(took, 0.15);
    EXPECT_LT(took, kBoundSeconds);
    EXPECT_EQ(rig_.dmd->state(), DeviceState::kFault);
    // Still broken: a reconnect fails within its own timeout too.
    watch = Stopwatch{};
    EXPECT_FALSE(rig_.dmd->reconnect());
    EXPECT_LT(watch.seconds(), kBoundSeconds);
    expectRecovery();
}

TEST_P(DmdFaults, LatencyBelowTheTimeoutOnlySlowsDown) {
    rig_.emulator->injectFault(DmdFault::kLatency, 60);
    Stopwatch watch;
    auto status = rig_.dmd->status();
    ASSERT_TRUE(status) << status.error().message;
    EXPECT_GE(watch.seconds(), 0.055);
    EXPECT_TRUE(status->displaying);
}

TEST_P(DmdFaults, LatencyAboveTheTimeoutIsATimeout) {
    rig_.emulator->injectFault(DmdFault::kLatency, 1000);
    Stopwatch watch;
    auto status = rig_.dmd->status();
    ASSERT_FALSE(status);
    EXPECT_NE(status.error().message.find("got no answer within"), std::string::npos);
    EXPECT_LT(watch.seconds(), kBoundSeconds);
    expectRecovery();
}

TEST_P(DmdFaults, ProtocolErrorIsADeviceFaultWithTheControllersWords) {
    rig_.emulator->injectFault(DmdFault::kProtocolError, 0, 1);
    auto loaded = rig_.dmd->loadMask(8);
    ASSERT_FALSE(loaded);
    EXPECT_EQ(loaded.error().code, ErrorCode::kDeviceFault);
    EXPECT_NE(loaded.error().message.find("error 2 (device failure): injected fault: protocol_error"),
              std::string::npos)
        << loaded.error().message;
    EXPECT_EQ(rig_.dmd->state(), DeviceState::kFault);
    // The failed mask is still the one wanted: the reconnect shows seed 8.
    rig_.emulator->clearFaults();
    auto report = rig_.dmd->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    auto shown = rig_.shownWindow(origin_, 256, 256);
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, *drivers::toBitPattern(*core::randomBinaryMask(256, 256, 8)));
    EXPECT_EQ(rig_.dmd->mask()->seed, 8u);
}

TEST_P(DmdFaults, StaleRepliesAreDroppedWithoutFailing) {
    rig_.emulator->injectFault(DmdFault::kStaleReply, 2);
    auto loaded = rig_.dmd->loadMask(9);
    ASSERT_TRUE(loaded) << loaded.error().message;
    auto status = rig_.dmd->status();
    ASSERT_TRUE(status) << status.error().message;
    EXPECT_TRUE(status->displaying);
    EXPECT_GE(status->staleReportsDiscarded, 2u * 8u) << "stale reports ahead of every reply";
    auto shown = rig_.shownWindow(origin_, 256, 256);
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, *drivers::toBitPattern(*core::randomBinaryMask(256, 256, 9)));
}

TEST_P(DmdFaults, DisconnectIsUnavailableUntilReplugged) {
    rig_.emulator->injectFault(DmdFault::kDisconnect);
    Stopwatch watch;
    auto status = rig_.dmd->status();
    ASSERT_FALSE(status);
    EXPECT_LT(watch.seconds(), kBoundSeconds);
    EXPECT_EQ(status.error().code, ErrorCode::kDeviceUnavailable) << status.error().message;
    EXPECT_NE(status.error().message.find("disconnected"), std::string::npos) << status.error().message;
    EXPECT_EQ(rig_.dmd->state(), DeviceState::kFault);
    auto again = rig_.dmd->reconnect();
    ASSERT_FALSE(again);
    EXPECT_EQ(again.error().code, ErrorCode::kDeviceUnavailable);
    expectRecovery();
}

TEST_P(DmdFaults, FaultCountsRunOut) {
    rig_.emulator->injectFault(DmdFault::kNoReply, 0, 1);
    EXPECT_EQ(rig_.emulator->activeFaults().size(), 1u);
    EXPECT_FALSE(rig_.dmd->status());
    EXPECT_TRUE(rig_.emulator->activeFaults().empty()) << "one hit, then gone";
    auto report = rig_.dmd->reconnect();  // no clearFaults: it cleared itself
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_TRUE(rig_.dmd->status());
}

INSTANTIATE_TEST_SUITE_P(Dmd, DmdFaults, ::testing::Values(DmdWire::kInProcess, DmdWire::kHidTcp),
                         wireName);

TEST(DmdFaultNames, ParseTheApiNames) {
    EXPECT_EQ(*sim::parseDmdFault("no_reply"), DmdFault::kNoReply);
    EXPECT_EQ(*sim::parseDmdFault("latency_ms"), DmdFault::kLatency);
    EXPECT_EQ(*sim::parseDmdFault("disconnect"), DmdFault::kDisconnect);
    EXPECT_EQ(*sim::parseDmdFault("protocol_error"), DmdFault::kProtocolError);
    EXPECT_EQ(*sim::parseDmdFault("stale_reply"), DmdFault::kStaleReply);
    auto frames = sim::parseDmdFault("drop_frames");
    ASSERT_FALSE(frames);
    EXPECT_EQ(frames.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(frames.error().message.find("no frames"), std::string::npos);
}

// A reply that arrives after its request timed out must not be taken for the next one's.
TEST(DmdLateReply, IsDroppedByTheSequenceCheck) {
    sim::Dlpc900Emulator emulator;
    auto transport = sim::makeEmulatorHidTransport(emulator);
    ASSERT_TRUE(transport->open(drivers::Clock::now() + Milliseconds{100}));
    drivers::dlpc900::Link link(*transport);
    emulator.injectFault(DmdFault::kLatency, 150, 1);
    auto late = link.read(drivers::dlpc900::Command::kDisplayMode, drivers::Clock::now() + Milliseconds{30});
    ASSERT_FALSE(late);
    EXPECT_EQ(late.error().code, ErrorCode::kTimeout);
    // The late reply (mode 0) is due while this request waits; it must be skipped.
    auto firmware = link.read(drivers::dlpc900::Command::kFirmwareType, drivers::Clock::now() + Milliseconds{1000});
    ASSERT_TRUE(firmware) << firmware.error().message;
    EXPECT_EQ(firmware->size(), 32u);
    EXPECT_EQ(link.counters().staleReportsDiscarded, 1u);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
