#pragma once
// A SimLab of the test's own and the lab's real drivers in front of it, built from the lab's
// deviceConfig() through drivers/device_config.h — the route the daemon takes. The camera sits
// on 127.0.0.N in the test's own network namespace (tests/support/netns_run.sh, which CTest puts
// in front of every case of this binary); every other device on 127.0.0.1 at a free port.

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <cup/drivers/device_config.h>
#include <cup/sim/lab.h>

namespace cup::test {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

// Timing bounds hold in an optimised build; Debug + sanitizers only guard against hangs.
#if defined(__SANITIZE_ADDRESS__) || !defined(NDEBUG)
inline constexpr int kTimingScale = 12;
#else
inline constexpr int kTimingScale = 1;
#endif

// A world small enough to render in a few milliseconds: 64 × 64 scene, 8 frames.
inline sim::WorldConfig smallWorld() {
    sim::WorldConfig world;
    world.geometry.height = 64;
    world.geometry.width = 64;
    world.geometry.frames = 8;
    world.geometry.frameInterval = 8e-12;  // a 64 ps sweep, one of the unit's ranges
    return world;
}

inline bool eventually(const std::function<bool()>& condition, std::chrono::milliseconds bound) {
    const auto until = Clock::now() + bound;
    while (Clock::now() < until) {
        if (condition()) return true;
        std::this_thread::sleep_for(5ms);
    }
    return condition();
}

inline double median(std::vector<double> values) {
    if (values.empty()) return 0;
    std::sort(values.begin(), values.end());
    return values[values.size() / 2];
}

class SimLabTest : public ::testing::Test {
protected:
    void SetUp() override {
        if (const char* why = std::getenv("CUP_NETNS_UNAVAILABLE"); why != nullptr) {
            GTEST_SKIP() << "the simulated lab's camera needs a network namespace of its own: "
                         << why;
        }
        const char* address = std::getenv("CUP_TEST_CAMERA_ADDRESS");
        if (address == nullptr || *address == '\0') {
            GTEST_SKIP() << "run through tests/support/netns_run.sh (CTest does): the simulated "
                            "camera needs an address of its own";
        }
        cameraAddress_ = address;
    }

    void TearDown() override {
        devices_ = {};  // the drivers go before the devices they talk to
        lab_.reset();
    }

    // Starts the lab and builds (not connects) its drivers; `tweak` may change the devices
    // block first (shorter timeouts for fault tests), `configure` the lab's own settings.
    void startLab(sim::WorldConfig world = smallWorld(),
                  const std::function<void(Json&)>& tweak = {},
                  const std::function<void(sim::SimLabConfig&)>& configure = {}) {
        sim::SimLabConfig config;
        config.world = world;
        config.cameraAddress = cameraAddress_;
        if (configure) configure(config);
        auto started = sim::SimLab::start(config);
        ASSERT_TRUE(started) << started.error().describe();
        lab_ = std::move(*started);
        Json devices = lab_->deviceConfig();
        if (tweak) tweak(devices);
        auto parsed = drivers::parseDeviceConfig(devices, "devices");
        ASSERT_TRUE(parsed) << parsed.error().describe();
        ASSERT_TRUE(parsed->camera && !parsed->camera->packetResend);
        auto made = drivers::makeLabDevices(*parsed);
        ASSERT_TRUE(made) << made.error().describe();
        devices_ = std::move(*made);
    }

    void connectAll() {
        for (drivers::Device* d :
             std::initializer_list<drivers::Device*>{devices_.camera.get(), devices_.stage.get(),
                                                     devices_.streak.get(), devices_.dmd.get()}) {
            auto connected = d->connect();
            ASSERT_TRUE(connected) << d->identity().name << ": " << connected.error().describe();
        }
    }

    // The camera's next frame, failing the test when there is none.
    drivers::CameraFrame frame(std::chrono::milliseconds timeout = 3000ms * kTimingScale) {
        auto got = devices_.camera->acquireOne(timeout);
        EXPECT_TRUE(got) << got.error().describe();
        return got ? std::move(*got) : drivers::CameraFrame{};
    }

    std::string cameraAddress_;
    std::unique_ptr<sim::SimLab> lab_;
    drivers::LabDevices devices_;
};

}  // namespace cup::test
