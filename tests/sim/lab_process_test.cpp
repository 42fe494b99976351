// cupd-sim as its own process, on the shipped config/lab-sim.json, inside this test's own
// network namespace (so its fixed addresses and ports are the namespace's, not the host's):
// the lab's drivers, built from the same file's devices block, reach every device; SIGTERM
// stops it with status 0; a second one finds the ports taken and says which.

#include <signal.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <cup/drivers/device_config.h>

#include "sim_process.h"
#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using namespace std::chrono_literals;
using Json = nlohmann::json;

#if defined(__SANITIZE_ADDRESS__) || !defined(NDEBUG)
constexpr int kScale = 6;
#else
constexpr int kScale = 1;
#endif

std::string cupdSim() { return binDir() + "/cupd-sim"; }
std::string shippedConfig() { return sourceDir() + "/config/lab-sim.json"; }

Json readJson(const std::string& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return Json::parse(text.str(), nullptr, false, true);
}

class CupdSimProcess : public ::testing::Test {
protected:
    void SetUp() override {
        if (const char* why = std::getenv("CUP_NETNS_UNAVAILABLE"); why != nullptr) {
            GTEST_SKIP() << "cupd-sim's fixed addresses need a network namespace of their own: "
                         << why;
        }
        const char* address = std::getenv("CUP_TEST_CAMERA_ADDRESS");
        if (address == nullptr || *address == '\0') {
            GTEST_SKIP() << "run through tests/support/netns_run.sh (CTest does): cupd-sim "
                            "binds the lab's fixed ports";
        }
        spareAddress_ = address;
    }

    std::unique_ptr<ChildProcess> startSim(std::vector<std::string> extra = {}) {
        std::vector<std::string> argv{cupdSim(), "--config", shippedConfig()};
        argv.insert(argv.end(), extra.begin(), extra.end());
        return std::make_unique<ChildProcess>(argv);
    }

    std::string spareAddress_;  // on lo in this namespace, besides 127.0.0.1
};

TEST_F(CupdSimProcess, ServesTheShippedConfigToTheLabsDriversAndStopsOnSigterm) {
    auto sim = startSim();
    ASSERT_TRUE(sim->waitForOutput("cupd-sim: ready", 10000ms * kScale)) << sim->output();
    const std::string banner = sim->output();
    for (const char* endpoint :
         {"127.0.0.1:3956", "127.0.0.3:502", "127.0.0.4:1001 (data 1002)", "127.0.0.5:4900"}) {
        EXPECT_NE(banner.find(endpoint), std::string::npos) << endpoint << " in\n" << banner;
    }

    const Json config = readJson(shippedConfig());
    ASSERT_FALSE(config.is_discarded());
    auto parsed = drivers::parseDeviceConfig(config["devices"], "devices");
    ASSERT_TRUE(parsed) << parsed.error().describe();
    auto made = drivers::makeLabDevices(*parsed);
    ASSERT_TRUE(made) << made.error().describe();
    drivers::LabDevices devices = std::move(*made);
    for (drivers::Device* d : std::initializer_list<drivers::Device*>{
             devices.camera.get(), devices.stage.get(), devices.streak.get(), devices.dmd.get()}) {
        auto connected = d->connect();
        EXPECT_TRUE(connected) << d->identity().name << ": " << connected.error().describe();
    }
    auto frame = devices.camera->acquireOne(5000ms * kScale);
    ASSERT_TRUE(frame) << frame.error().describe();
    EXPECT_EQ(frame->image.height, 287u);
    EXPECT_EQ(frame->image.width, 256u);
    auto status = devices.stage->status();
    ASSERT_TRUE(status) << status.error().describe();
    EXPECT_NEAR(status->delayFs, 0.0, 0.1) << "the shipped zero is where the carriage powers up";
    devices = {};

    EXPECT_EQ(sim->signalAndWait(SIGTERM, 10000ms * kScale), 0) << sim->output();
    EXPECT_NE(sim->output().find("cupd-sim: stopped"), std::string::npos) << sim->output();
}

TEST_F(CupdSimProcess, StopsOnSigintToo) {
    auto sim = startSim();
    ASSERT_TRUE(sim->waitForOutput("cupd-sim: ready", 10000ms * kScale)) << sim->output();
    EXPECT_EQ(sim->signalAndWait(SIGINT, 10000ms * kScale), 0) << sim->output();
}

TEST_F(CupdSimProcess, ATakenPortIsAnErrorNamingIt) {
    auto first = startSim();
    ASSERT_TRUE(first->waitForOutput("cupd-sim: ready", 10000ms * kScale)) << first->output();

    auto second = startSim();
    EXPECT_EQ(second->waitExit(10000ms * kScale), 1) << second->output();
    EXPECT_NE(second->output().find("127.0.0.1:3956"), std::string::npos) << second->output();
    EXPECT_NE(second->output().find("already in use"), std::string::npos) << second->output();

    // With the camera elsewhere, the next fixed port in the way is the DMD's.
    auto third = startSim({"--camera-address", spareAddress_});
    EXPECT_EQ(third->waitExit(10000ms * kScale), 1) << third->output();
    EXPECT_NE(third->output().find("127.0.0.5:4900"), std::string::npos) << third->output();

    EXPECT_EQ(first->signalAndWait(SIGTERM, 10000ms * kScale), 0) << first->output();
}

TEST_F(CupdSimProcess, ABadConfigIsBadInputNamingTheKey) {
    Json config = readJson(shippedConfig());
    config["devices"]["stage"]["prot"] = 502;
    const std::string path = ::testing::TempDir() + "/cupd-sim-bad.json";
    std::ofstream(path) << config.dump(2);
    ChildProcess sim({cupdSim(), "--config", path});
    EXPECT_EQ(sim.waitExit(10000ms * kScale), 2) << sim.output();
    EXPECT_NE(sim.output().find("devices.stage.prot"), std::string::npos) << sim.output();

    config = readJson(shippedConfig());
    config["simulator"]["world"]["width"] = 128;  // the DMD block still says 256
    std::ofstream(path) << config.dump(2);
    ChildProcess mismatch({cupdSim(), "--config", path});
    EXPECT_EQ(mismatch.waitExit(10000ms * kScale), 2) << mismatch.output();
    EXPECT_NE(mismatch.output().find("cup.width"), std::string::npos) << mismatch.output();
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
