// sim.inject_fault through SimLab: each fault acts in the simulated device, the real driver sees
// it (within its own timeout), and after sim.clear_faults the driver recovers by reconnecting.

#include "lab_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr int kTimeoutMs = 400;

// Short driver timeouts, so that a fault that swallows replies costs the test little.
void shortTimeouts(Json& devices) {
    for (const char* device : {"camera", "stage", "streak", "dmd"}) {
        devices[device]["timeout_ms"] = kTimeoutMs;
    }
    devices["camera"]["timeout_ms"] = 1500;  // Aravis' own GVCP retries need a little more
}

class SimLabFaultTest : public SimLabTest {
protected:
    void SetUp() override {
        SimLabTest::SetUp();
        if (IsSkipped()) return;
        startLab(smallWorld(), shortTimeouts);
        connectAll();
    }

    Json inject(const std::string& device, const std::string& fault,
                std::optional<std::int64_t> value = std::nullopt,
                std::optional<std::int64_t> count = std::nullopt) {
        auto active = lab_->injectFault(device, fault, value, count);
        EXPECT_TRUE(active) << active.error().describe();
        return active ? *active : Json();
    }

    static bool lists(const Json& faults, const std::string& device, const std::string& fault) {
        for (const Json& f : faults) {
            if (f["device"] == device && f["fault"] == fault) return true;
        }
        return false;
    }

    static void expectRecovered(drivers::Device& device) {
        auto back = device.reconnect();
        EXPECT_TRUE(back) << device.identity().name << ": " << back.error().describe();
        EXPECT_EQ(device.state(), drivers::DeviceState::kReady);
    }
};

TEST_F(SimLabFaultTest, StageNoReplyTimesOutThenRecovers) {
    const Json active = inject("stage", "no_reply");
    EXPECT_TRUE(lists(active, "stage", "no_reply"));
    const auto start = Clock::now();
    auto status = devices_.stage->status();
    ASSERT_FALSE(status);
    EXPECT_TRUE(status.error().code == ErrorCode::kTimeout ||
                status.error().code == ErrorCode::kDeviceFault)
        << status.error().describe();
    EXPECT_LT(Clock::now() - start, std::chrono::milliseconds(kTimeoutMs + 1000) * kTimingScale);
    EXPECT_TRUE(lab_->clearFaults("stage").empty());
    expectRecovered(*devices_.stage);
    EXPECT_TRUE(devices_.stage->status());
}

TEST_F(SimLabFaultTest, StageExceptionWithACountHitsOnce) {
    const Json active = inject("stage", "exception", 4, 1);
    ASSERT_TRUE(lists(active, "stage", "exception"));
    EXPECT_EQ(active[0]["remaining"], 1);
    EXPECT_FALSE(devices_.stage->status());
    EXPECT_TRUE(lab_->activeFaults().empty()) << "its one hit is spent";
    expectRecovered(*devices_.stage);
}

TEST_F(SimLabFaultTest, DmdNoReplyTimesOutThenRecovers) {
    inject("dmd", "no_reply");
    auto status = devices_.dmd->status();
    ASSERT_FALSE(status);
    EXPECT_TRUE(status.error().code == ErrorCode::kTimeout ||
                status.error().code == ErrorCode::kDeviceFault)
        << status.error().describe();
    lab_->clearFaults("dmd");
    expectRecovered(*devices_.dmd);
    EXPECT_TRUE(devices_.dmd->status());
}

TEST_F(SimLabFaultTest, DmdProtocolErrorIsADeviceFault) {
    inject("dmd", "protocol_error", std::nullopt, 1);
    auto status = devices_.dmd->status();
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kDeviceFault) << status.error().describe();
    expectRecovered(*devices_.dmd);
}

TEST_F(SimLabFaultTest, StreakNoReplyTimesOutThenRecovers) {
    inject("streak", "no_reply");
    EXPECT_TRUE(lists(lab_->activeFaults(), "streak", "no_reply"));
    auto read = devices_.streak->readBack();
    ASSERT_FALSE(read);
    EXPECT_TRUE(read.error().code == ErrorCode::kTimeout ||
                read.error().code == ErrorCode::kDeviceFault)
        << read.error().describe();
    lab_->clearFaults("streak");
    expectRecovered(*devices_.streak);
    EXPECT_TRUE(devices_.streak->readBack());
}

TEST_F(SimLabFaultTest, StreakDisconnectIsSeenByTheDriver) {
    inject("streak", "disconnect");
    ASSERT_TRUE(eventually([&] { return devices_.streak->state() == drivers::DeviceState::kFault; },
                           2000ms * kTimingScale))
        << "the driver's receive thread sees the connection close";
    expectRecovered(*devices_.streak);
}

TEST_F(SimLabFaultTest, CameraDropsCountedFramesThenDeliversAgain) {
    ASSERT_TRUE(frame().image.width > 0);  // armed and streaming
    const Json active = inject("camera", "drop_frames", std::nullopt, 1);
    EXPECT_TRUE(lists(active, "camera", "drop_frames"));
    auto lost = devices_.camera->acquireOne(800ms * kTimingScale);
    ASSERT_FALSE(lost);
    EXPECT_TRUE(lab_->activeFaults().empty());
    expectRecovered(*devices_.camera);
    EXPECT_TRUE(frame().image.width > 0);
}

TEST_F(SimLabFaultTest, CameraLatencyDelaysFramesUntilItsCountIsSpent) {
    frame();
    inject("camera", "latency_ms", 150, 2);
    for (int k = 0; k < 2; ++k) {
        const drivers::CameraFrame slow = frame();
        EXPECT_GE(slow.latency().count(), 150);
    }
    EXPECT_TRUE(lab_->activeFaults().empty());
    const drivers::CameraFrame quick = frame();
    EXPECT_LT(quick.latency().count(), 150);
}

TEST_F(SimLabFaultTest, CameraDisconnectThenClearRestartsIt) {
    inject("camera", "disconnect");
    EXPECT_FALSE(devices_.camera->acquireOne(1000ms * kTimingScale));
    lab_->clearFaults();
    expectRecovered(*devices_.camera);
    EXPECT_TRUE(frame().image.width > 0);
}

TEST_F(SimLabFaultTest, UnsupportedFaultsNameWhatTheDeviceSupports) {
    auto dmdDrop = lab_->injectFault("dmd", "drop_frames", std::nullopt, std::nullopt);
    ASSERT_FALSE(dmdDrop);
    EXPECT_EQ(dmdDrop.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(dmdDrop.error().message.find("latency_ms, no_reply, disconnect, protocol_error, "
                                           "stale_reply"),
              std::string::npos)
        << dmdDrop.error().message;
    auto cameraNak = lab_->injectFault("camera", "protocol_error", std::nullopt, std::nullopt);
    ASSERT_FALSE(cameraNak);
    EXPECT_NE(cameraNak.error().message.find("drop_frames"), std::string::npos);
    auto noValue = lab_->injectFault("stage", "latency_ms", std::nullopt, std::nullopt);
    ASSERT_FALSE(noValue);
    EXPECT_EQ(toString(noValue.error().data.at("field")), "value");
    auto nobody = lab_->injectFault("laser", "no_reply", std::nullopt, std::nullopt);
    ASSERT_FALSE(nobody);
    EXPECT_EQ(toString(nobody.error().data.at("field")), "device");
    EXPECT_TRUE(lab_->activeFaults().empty());
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
