// Each fault of the simulated camera: the driver's error, no hang past its timeout, recovery.
// Elapsed times are measured against the configured timeout with a generous bound, no sleeps.

#include <algorithm>

#include "camera_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::CameraSettings;
using drivers::DeviceState;
using drivers::StreakMode;

constexpr auto kShotTimeout = 500ms;
constexpr std::int64_t kSlack = 400;  // ms beyond a timeout that still counts as "no hang"

bool contains(const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
}

TEST_F(CameraTest, DroppedFrameTimesOutThenRecovers) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->acquireOne(2000ms));
    fake_->dropFrames(1);
    const auto start = Clock::now();
    auto frame = camera->acquireOne(kShotTimeout);
    ASSERT_FALSE(frame);
    EXPECT_EQ(frame.error().code, ErrorCode::kTimeout) << frame.error().message;
    EXPECT_LT(millisecondsSince(start), kShotTimeout.count() + kSlack);
    EXPECT_EQ(camera->state(), DeviceState::kFault);

    auto report = camera->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    auto again = camera->acquireOne(2000ms);
    ASSERT_TRUE(again) << again.error().message;
    expectFormula(*again);
}

TEST_F(CameraTest, PacketLossShowsInTheStatistics) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->acquireOne(2000ms));
    fake_->setPacketLoss(0.2);  // with ~66 packets a frame, nearly every frame loses some
    const auto start = Clock::now();
    auto frame = camera->acquireOne(kShotTimeout);
    EXPECT_LT(millisecondsSince(start), kShotTimeout.count() + kSlack);
    ASSERT_FALSE(frame);  // packet resend is off against the simulator: the frame is lost
    EXPECT_TRUE(eventually(
        [&] {
            const auto stats = camera->statistics();
            return stats.missingPackets > 0 || stats.failures > 0;
        },
        1000ms));

    fake_->clearFaults();
    ASSERT_TRUE(camera->reconnect());
    ASSERT_TRUE(camera->acquireOne(2000ms));
}

TEST_F(CameraTest, AddedLatencyDelaysTheFrameWithinItsTimeout) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->acquireOne(2000ms));
    fake_->setLatency(80ms);
    auto slow = camera->acquireOne(1000ms);
    ASSERT_TRUE(slow) << slow.error().message;
    EXPECT_GE(slow->latency().count(), 80);
    fake_->setLatency(0ms);
    auto fast = camera->acquireOne(1000ms);
    ASSERT_TRUE(fast) << fast.error().message;
    EXPECT_LT(fast->latency().count(), static_cast<std::int64_t>(40 * kTimingScale));
}

TEST_F(CameraTest, LatencyBeyondTheTimeoutIsATimeout) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->acquireOne(2000ms));
    fake_->setLatency(1500ms);
    const auto start = Clock::now();
    auto frame = camera->acquireOne(kShotTimeout);
    ASSERT_FALSE(frame);
    EXPECT_EQ(frame.error().code, ErrorCode::kTimeout);
    EXPECT_LT(millisecondsSince(start), kShotTimeout.count() + kSlack);
    fake_->clearFaults();
}

TEST_F(CameraTest, NoReplyTimesOutAndReconnectRecovers) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->acquireOne(2000ms));
    fake_->setNoReply(true);
    const auto start = Clock::now();
    auto frame = camera->acquireOne(kShotTimeout);
    ASSERT_FALSE(frame);
    EXPECT_LT(millisecondsSince(start), kShotTimeout.count() + kSlack);
    EXPECT_EQ(camera->state(), DeviceState::kFault);
    // A hung camera answers nothing: the next call fails at once, it does not wait again.
    const auto second = Clock::now();
    EXPECT_FALSE(camera->readBack());
    EXPECT_LT(millisecondsSince(second), 100);

    fake_->setNoReply(false);
    auto report = camera->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    ASSERT_TRUE(camera->acquireOne(2000ms));
}

TEST_F(CameraTest, VanishedCameraFaultsAndReconnectReappliesSettings) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.width = 256;
    wanted.height = 128;
    wanted.exposure = 5e-3;
    wanted.mcpGain = 7;
    wanted.streakMode = StreakMode::kOperate;
    ASSERT_TRUE(camera->configure(wanted));
    ASSERT_TRUE(camera->acquireOne(2000ms));

    fake_->disconnect();
    const auto start = Clock::now();
    auto lost = camera->acquireOne(kShotTimeout);
    ASSERT_FALSE(lost);
    EXPECT_LT(millisecondsSince(start), kShotTimeout.count() + kSlack);
    EXPECT_EQ(camera->state(), DeviceState::kFault);

    // It comes back power-cycled: every register at its default.
    ASSERT_TRUE(fake_->restart());
    EXPECT_EQ(fake_->registers().width, 512);
    EXPECT_EQ(fake_->registers().mcpGain, 0);

    auto report = camera->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_TRUE(contains(report->reapplied, "width"));
    EXPECT_TRUE(contains(report->reapplied, "exposure_us"));
    EXPECT_TRUE(contains(report->reapplied, "mcp_gain"));
    EXPECT_TRUE(contains(report->reapplied, "streak_mode"));
    EXPECT_EQ(fake_->registers().width, 256);
    EXPECT_EQ(fake_->registers().height, 128);
    EXPECT_EQ(fake_->registers().mcpGain, 7);
    EXPECT_EQ(fake_->registers().streakMode, StreakMode::kOperate);
    EXPECT_NEAR(fake_->registers().exposure, 5e-3, 1e-9);

    auto frame = camera->acquireOne(2000ms);
    ASSERT_TRUE(frame) << frame.error().message;
    EXPECT_EQ(frame->image.width, 256u);
    expectFormula(*frame);
}

TEST_F(CameraTest, ControlLostRaisesTheFaultWithoutACall) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->acquireOne(2000ms));
    fake_->revokeControl();
    // Aravis' heartbeat (1 s in 0.8.26) notices; nothing calls the driver meanwhile.
    EXPECT_TRUE(eventually([&] { return camera->state() == DeviceState::kFault; }, 3000ms));
    EXPECT_NE(camera->lastError().find("control-lost"), std::string::npos) << camera->lastError();
    auto refused = camera->acquireOne(kShotTimeout);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kDeviceFault);

    ASSERT_TRUE(camera->reconnect());
    EXPECT_EQ(camera->state(), DeviceState::kReady);
    ASSERT_TRUE(camera->acquireOne(2000ms));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
