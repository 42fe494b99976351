// The aravis driver against the simulated camera over real GigE Vision on loopback.

#include <algorithm>
#include <cstdio>
#include <vector>

#include "camera_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::CameraSettings;
using drivers::DeviceState;
using drivers::PixelFormat;
using drivers::StreakMode;
using drivers::TriggerSource;

TEST_F(CameraTest, ConnectsByAddressAsTheController) {
    auto camera = connectedCamera();
    EXPECT_EQ(camera->state(), DeviceState::kReady);
    auto info = camera->info();
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_EQ(info->vendor, "Aravis");
    EXPECT_EQ(info->model, "Fake");
    EXPECT_EQ(info->deviceId, "CUPTEST01");
    EXPECT_EQ(info->sensorWidth, 2048);
    EXPECT_TRUE(info->hasStreakFeatures);
    EXPECT_TRUE(info->isController);
}

TEST_F(CameraTest, SecondControllerIsRefused) {
    auto first = connectedCamera();
    auto config = driverConfig();
    // The fake camera ignores (rather than refuses) a non-controller's takeover: Aravis retries
    // it for 2.5 s before it gives up.
    config.defaultTimeout = 4000ms;
    auto second = drivers::makeAravisCamera(config);
    auto connected = second->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(connected.error().message.find("another application"), std::string::npos)
        << connected.error().message;
}

TEST_F(CameraTest, NoCameraAtAnAddressIsUnavailable) {
    auto config = driverConfig();
    config.address = "127.0.0.250";  // nothing listens there
    config.defaultTimeout = 5000ms;
    auto camera = drivers::makeAravisCamera(config);
    const auto start = Clock::now();
    auto connected = camera->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable)
        << connected.error().message;
    EXPECT_LT(millisecondsSince(start), 4500);
}

TEST_F(CameraTest, HostNamesAreRefused) {
    auto config = driverConfig();
    config.address = "localhost";
    auto camera = drivers::makeAravisCamera(config);
    auto connected = camera->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kInvalidParams);
}

TEST_F(CameraTest, ConfigureNegotiatesAndReadsBack) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.width = 320;
    wanted.height = 200;
    wanted.offsetX = 16;
    wanted.offsetY = 8;
    wanted.exposure = 1234.56e-6;  // the camera keeps whole microseconds
    wanted.pixelFormat = PixelFormat::kMono8;
    auto applied = camera->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_EQ(applied->width, 320);
    EXPECT_EQ(applied->offsetX, 16);
    EXPECT_EQ(applied->pixelFormat, PixelFormat::kMono8);
    EXPECT_NEAR(applied->exposure, 1234e-6, 1e-9);
    EXPECT_EQ(camera->desired(), *applied);

    // The camera's registers hold it: read over GVCP by the camera itself.
    EXPECT_EQ(fake_->registers().width, 320);
    EXPECT_EQ(fake_->registers().offsetX, 16);

    auto readBack = camera->readBack();
    ASSERT_TRUE(readBack) << readBack.error().message;
    EXPECT_EQ(readBack->height, 200);
    EXPECT_EQ(readBack->trigger, TriggerSource::kSoftware);
}

TEST_F(CameraTest, OutOfRangeValuesAreInvalidParamsNamingTheField) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.width = 4096;  // wider than the 2048-pixel sensor: range checks are on
    auto refused = camera->configure(wanted);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidParams) << refused.error().message;
    EXPECT_EQ(toString(refused.error().data.at("field")), "width");
    EXPECT_EQ(camera->state(), DeviceState::kReady);  // a refused value is not a fault

    wanted = camera->desired();
    wanted.mcpGain = 64;  // McpGain's XML maximum is 63
    refused = camera->configure(wanted);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, ErrorCode::kInvalidParams) << refused.error().message;
    EXPECT_EQ(toString(refused.error().data.at("field")), "mcp_gain");
}

TEST_F(CameraTest, SoftwareTriggerFrameMatchesTheRenderer) {
    auto camera = connectedCamera();
    auto frame = camera->acquireOne(2000ms);
    ASSERT_TRUE(frame) << frame.error().message;
    EXPECT_EQ(frame->pixelFormat, PixelFormat::kMono16);
    EXPECT_EQ(frame->image.width, 512u);
    expectFormula(*frame);
}

TEST_F(CameraTest, Mono8FramesCarryTheTopByte) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.pixelFormat = PixelFormat::kMono8;
    ASSERT_TRUE(camera->configure(wanted));
    auto frame = camera->acquireOne(2000ms);
    ASSERT_TRUE(frame) << frame.error().message;
    EXPECT_EQ(frame->pixelFormat, PixelFormat::kMono8);
    expectFormula(*frame);
}

TEST_F(CameraTest, RoiAndBinningReachTheRenderer) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.width = 128;
    wanted.height = 96;
    wanted.offsetX = 40;
    wanted.offsetY = 24;
    wanted.binningHorizontal = 2;
    wanted.binningVertical = 4;
    auto applied = camera->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    auto frame = camera->acquireOne(2000ms);
    ASSERT_TRUE(frame) << frame.error().message;
    const sim::RenderRequest request = lastRequest();
    EXPECT_EQ(request.offsetX, 40);
    EXPECT_EQ(request.offsetY, 24);
    EXPECT_EQ(request.binningHorizontal, 2);
    EXPECT_EQ(request.binningVertical, 4);
    EXPECT_EQ(frame->image.height, 96u);
    expectFormula(*frame);
}

TEST_F(CameraTest, CustomStreakFeaturesRoundTrip) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.streakTimeRange = 2e-9;
    wanted.mcpGain = 42;
    wanted.streakMode = StreakMode::kOperate;
    auto applied = camera->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_NEAR(*applied->streakTimeRange, 2e-9, 1e-15);
    EXPECT_EQ(*applied->mcpGain, 42);
    EXPECT_EQ(*applied->streakMode, StreakMode::kOperate);

    // Written over GVCP into the registers the XML adds at 0xA000…
    EXPECT_EQ(fake_->readRegister(sim::FakeCamera::kStreakTimeRangeRegister), 2000u);
    EXPECT_EQ(fake_->readRegister(sim::FakeCamera::kMcpGainRegister), 42u);
    EXPECT_EQ(fake_->readRegister(sim::FakeCamera::kStreakModeRegister), 1u);
    // …and seen by the renderer at trigger time.
    auto frame = camera->acquireOne(2000ms);
    ASSERT_TRUE(frame) << frame.error().message;
    EXPECT_EQ(lastRequest().mcpGain, 42);
    EXPECT_EQ(lastRequest().streakMode, StreakMode::kOperate);
    EXPECT_NEAR(lastRequest().streakTimeRange, 2e-9, 1e-15);
    expectFormula(*frame);

    // Focus mode takes the gain down first: the mode and gain end where they were asked.
    wanted.streakMode = StreakMode::kFocus;
    wanted.mcpGain = 0;
    applied = camera->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_EQ(fake_->readRegister(sim::FakeCamera::kStreakModeRegister), 0u);
    EXPECT_EQ(fake_->readRegister(sim::FakeCamera::kMcpGainRegister), 0u);
}

TEST_F(CameraTest, TriggerToFrameLatencyIsUnder20Milliseconds) {
    auto camera = connectedCamera();
    ASSERT_TRUE(camera->arm());
    ASSERT_TRUE(camera->acquireOne(2000ms));  // the fake camera's first frame after start is slow
    // The bound is the camera's; a machine busy with other tests can stall any one batch, so
    // the best of three batches counts.
    double bestMedianMs = 1e9;
    for (int batch = 0; batch < 3 && bestMedianMs >= 20.0 * kTimingScale; ++batch) {
        std::vector<std::int64_t> latencies;
        for (int i = 0; i < 20; ++i) {
            auto frame = camera->acquireOne(2000ms);
            ASSERT_TRUE(frame) << frame.error().message;
            latencies.push_back(std::chrono::duration_cast<std::chrono::microseconds>(
                                    frame->receivedAt - frame->triggeredAt)
                                    .count());
        }
        std::sort(latencies.begin(), latencies.end());
        const double medianMs = static_cast<double>(latencies[latencies.size() / 2]) / 1000.0;
        std::printf("trigger-to-frame latency, 512x512 Mono16 at %.0f Hz trigger polling, "
                    "%zu frames: median %.2f ms, max %.2f ms\n",
                    fake_->config().triggerFrequency, latencies.size(), medianMs,
                    static_cast<double>(latencies.back()) / 1000.0);
        bestMedianMs = std::min(bestMedianMs, medianMs);
    }
    RecordProperty("latency_median_us", static_cast<int>(bestMedianMs * 1000.0));
    EXPECT_LT(bestMedianMs, 20.0 * kTimingScale);
}

TEST_F(CameraTest, StatisticsCountTheStream) {
    auto camera = connectedCamera();
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(camera->acquireOne(2000ms));
    const drivers::StreamStatistics stats = camera->statistics();
    EXPECT_GE(stats.completed, 3u);
    EXPECT_EQ(stats.delivered, 3u);
    EXPECT_EQ(stats.failures, 0u);
    EXPECT_EQ(stats.underruns, 0u);
    EXPECT_EQ(stats.missingPackets, 0u);
}

TEST_F(CameraTest, ExternalTriggerWaitsAndTimesOutWithoutOne) {
    auto camera = connectedCamera();
    CameraSettings wanted = camera->desired();
    wanted.trigger = TriggerSource::kExternal;
    auto applied = camera->configure(wanted);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_EQ(applied->trigger, TriggerSource::kExternal);
    const auto start = Clock::now();
    auto frame = camera->acquireOne(300ms);
    const auto elapsed = millisecondsSince(start);
    ASSERT_FALSE(frame);
    EXPECT_EQ(frame.error().code, ErrorCode::kTimeout) << frame.error().message;
    EXPECT_GE(elapsed, 250);
    EXPECT_LT(elapsed, 300 + 400);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
