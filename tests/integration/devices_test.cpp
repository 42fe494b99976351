// devices.*, stage.*, dmd.*, camera.*, source.*, calibrate.*, sim.* against the simulated lab,
// and a lab config whose instrument is missing.
#include <cmath>

#include <cup/drivers/delay_line.h>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

class Devices : public LabDaemonTest {
protected:
    Devices() : LabDaemonTest(Json::object(), false) {}
};

TEST_F(Devices, ListAndGetShowEveryInstrumentReady) {
    auto list = client_.call("devices.list");
    ASSERT_TRUE(list) << list.error().message;
    std::set<std::string> names;
    for (const auto& d : *list) {
        names.insert(d["name"].get<std::string>());
        EXPECT_EQ(d["state"], "ready") << d.dump();
        for (const char* key : {"kind", "backend", "address", "info"}) EXPECT_TRUE(d.contains(key)) << key;
    }
    EXPECT_EQ(names, (std::set<std::string>{"camera", "streak", "dmd", "stage"}));
    auto camera = client_.call("devices.get", {{"name", "camera"}});
    ASSERT_TRUE(camera) << camera.error().message;
    EXPECT_EQ((*camera)["backend"], "aravis");
    EXPECT_TRUE((*camera)["stream"].contains("missing_packets"));
    EXPECT_EQ((*camera)["read_back"]["height"], 287);
    auto unknown = client_.call("devices.get", {{"name", "laser"}});
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidParams);
}

TEST_F(Devices, ConfigureRejectsUnknownAndOutOfRangeSettings) {
    auto unknown = client_.call("devices.configure", {{"name", "stage"}, {"settings", {{"speed", 3}}}});
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(std::get<std::string>(unknown.error().data.at("field")), "settings.speed");
    auto range = client_.call("devices.configure", {{"name", "streak"}, {"settings", {{"mcp_gain", 1000}}}});
    ASSERT_FALSE(range);
    EXPECT_EQ(range.error().code, ErrorCode::kInvalidParams);
    auto ok = client_.call("devices.configure",
                           {{"name", "stage"}, {"settings", {{"velocity_um_per_s", 2000}}}});
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_DOUBLE_EQ((*ok)["settings"]["velocity_um_per_s"].get<double>(), 2000.0);
}

TEST_F(Devices, StageMovesToADelayAndReconnectReappliesSettings) {
    auto moved = client_.call("stage.move", {{"delay_fs", 50}}, milliseconds(60000));
    ASSERT_TRUE(moved) << moved.error().message;
    auto stage = client_.call("stage.get");
    ASSERT_TRUE(stage);
    // The read-back carries the stage's position noise; its delay is 2Δp/c from the zero.
    EXPECT_NEAR((*stage)["delay_fs"].get<double>(), 50.0, 0.5);
    EXPECT_NEAR((*stage)["position_um"].get<double>(),
                drivers::positionUmForDelay(50.0, (*stage)["zero_position_um"].get<double>()), 0.1);
    auto both = client_.call("stage.move", {{"delay_fs", 1}, {"position_um", 1}});
    ASSERT_FALSE(both);
    EXPECT_EQ(both.error().code, ErrorCode::kInvalidParams);
    auto reconnect = client_.call("devices.reconnect", {{"name", "stage"}}, milliseconds(30000));
    ASSERT_TRUE(reconnect) << reconnect.error().message;
    EXPECT_TRUE((*reconnect)["reapplied"].is_array());
    EXPECT_EQ((*reconnect)["state"], "ready");
}

TEST_F(Devices, LoadingAnotherMaskMakesTheMaskCalibrationStale) {
    auto before = client_.call("dmd.get");
    ASSERT_TRUE(before);
    auto loaded = client_.call("dmd.load_mask", {{"seed", 7}, {"fill", 0.4}}, milliseconds(60000));
    ASSERT_TRUE(loaded) << loaded.error().message;
    EXPECT_EQ((*loaded)["seed"], 7);
    EXPECT_TRUE((*loaded)["displaying"].get<bool>());
    EXPECT_EQ((*loaded)["mask_sha256"].get<std::string>().size(), 64u);
    EXPECT_NE((*loaded)["mask_sha256"], (*before)["mask_sha256"]);
    auto missing = client_.call("dmd.load_mask", {{"file", "../etc/passwd"}});
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kInvalidParams);

    ASSERT_TRUE(client_.call("calibrate.dark", {{"frames", 4}}, milliseconds(120000)));
    ASSERT_TRUE(client_.call("calibrate.psf", {{"frames", 4}}, milliseconds(120000)));
    auto mask = client_.call("calibrate.mask", {{"frames", 4}}, milliseconds(120000));
    ASSERT_TRUE(mask) << mask.error().message;
    EXPECT_GT((*mask)["correlation_with_nominal"].get<double>(), 0.8);  // another mask would give ~0
    auto cal = client_.call("calibration.get");
    ASSERT_TRUE(cal);
    EXPECT_FALSE((*cal)["mask"]["stale"].get<bool>());
    ASSERT_TRUE(client_.call("dmd.load_mask", {{"seed", 8}}, milliseconds(60000)));
    cal = client_.call("calibration.get");
    ASSERT_TRUE(cal);
    EXPECT_TRUE((*cal)["mask"]["stale"].get<bool>());
}

TEST_F(Devices, CalibrationsInOrderAndWithoutTheirInputs) {
    auto psf = client_.call("calibrate.psf", {{"frames", 2}}, milliseconds(60000));
    ASSERT_FALSE(psf);
    EXPECT_EQ(psf.error().code, ErrorCode::kInvalidState);
    auto dark = client_.call("calibrate.dark", {{"frames", 4}}, milliseconds(60000));
    ASSERT_TRUE(dark) << dark.error().message;
    for (const char* key : {"time", "frames", "mean_adu", "std_adu"}) EXPECT_TRUE(dark->contains(key)) << key;
    EXPECT_EQ((*dark)["frames"], 4);
    auto psfNow = client_.call("calibrate.psf", {{"frames", 4}}, milliseconds(60000));
    ASSERT_TRUE(psfNow) << psfNow.error().message;
    EXPECT_NEAR((*psfNow)["sigma_px"].get<double>(), 0.6, 0.15);  // the world's sensor blur
}

TEST_F(Devices, SourceAndCameraConfigureValidate) {
    auto same = client_.call("source.configure", {{"l1", 2}, {"l2", 2}});
    ASSERT_FALSE(same);
    EXPECT_EQ(same.error().code, ErrorCode::kInvalidParams);
    auto set = client_.call("source.configure", {{"l1", 3}, {"l2", 1}, {"tau_ps", 25}});
    ASSERT_TRUE(set) << set.error().message;
    EXPECT_EQ((*set)["petals"], 2);
    auto truth = client_.call("sim.get");
    ASSERT_TRUE(truth) << truth.error().message;
    EXPECT_EQ(truth->dump().find("\"l1\":3") != std::string::npos, true) << truth->dump();
    auto camera = client_.call("camera.configure", {{"mcp_gain", 42}}, milliseconds(30000));
    ASSERT_TRUE(camera) << camera.error().message;
    EXPECT_EQ((*camera)["mcp_gain"], 42);
    auto frames = client_.call("camera.configure", {{"frames", 16}});
    ASSERT_FALSE(frames);
    EXPECT_EQ(frames.error().code, ErrorCode::kInvalidParams);
}

TEST_F(Devices, SimFaultsAreValidatedAndListed) {
    auto bad = client_.call("sim.inject_fault", {{"device", "camera"}, {"fault", "stale_reply"}});
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidParams);
    auto ok = client_.call("sim.inject_fault", {{"device", "stage"}, {"fault", "latency_ms"}, {"value", 50}});
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_FALSE(ok->empty());
    auto cleared = client_.call("sim.clear_faults", {{"device", "stage"}});
    ASSERT_TRUE(cleared);
}

TEST_F(Devices, StageTimeoutFaultIsADeviceFaultAndRecovers) {
    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "stage"}, {"fault", "no_reply"}}));
    auto move = client_.call("stage.move", {{"delay_fs", 20}}, milliseconds(60000));
    ASSERT_FALSE(move);
    EXPECT_TRUE(move.error().code == ErrorCode::kDeviceFault || move.error().code == ErrorCode::kTimeout)
        << move.error().message;
    ASSERT_TRUE(client_.call("sim.clear_faults"));
    auto again = client_.call("stage.move", {{"delay_fs", 20}}, milliseconds(60000));
    EXPECT_TRUE(again) << again.error().message;
}

// A lab config whose stage is not there: the daemon starts and says so.
TEST(MissingDevice, TheDaemonStartsAndNamesTheDevice) {
    Json config = Json::parse(R"({"sim": null, "devices": {"stage": {"backend": "modbus",
        "transport": "tcp", "host": "127.0.0.3", "port": 9, "timeout_ms": 300}}})");
    DaemonProcess daemon(config);
    ASSERT_TRUE(daemon.start()) << daemon.output();
    auto c = RpcClient::connectTcp("127.0.0.1", daemon.port());
    ASSERT_TRUE(c);
    auto info = c->call("system.info");
    ASSERT_TRUE(info);
    EXPECT_FALSE((*info)["sim"].get<bool>());
    auto status = c->call("system.status");
    ASSERT_TRUE(status);
    EXPECT_EQ((*status)["devices"]["stage"], "disconnected");
    EXPECT_EQ((*status)["devices"]["camera"], "not_configured");
    auto stage = c->call("stage.get");
    ASSERT_FALSE(stage);
    EXPECT_EQ(stage.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(stage.error().message.find("stage"), std::string::npos);
    auto shot = c->call("shot.acquire");
    ASSERT_FALSE(shot);
    EXPECT_EQ(shot.error().code, ErrorCode::kDeviceUnavailable);
    auto methods = c->call("system.methods");
    ASSERT_TRUE(methods);
    EXPECT_EQ(methods->dump().find("sim.inject_fault"), std::string::npos) << "sim.* only in the simulated lab";
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
