// The `devices` block parser: every shipped config parses, every value reaches its driver
// config, and every refusal names the key with its whole path.

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include <cup/drivers/device_config.h>

#include "test_paths.h"

namespace cup::drivers {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Json = nlohmann::json;

Json minimalDevices() {
    return Json{
        {"camera", {{"backend", "aravis"}, {"address", "192.168.10.2"}}},
        {"stage", {{"backend", "modbus"}, {"host", "192.168.10.3"}}},
        {"streak", {{"backend", "remoteex"}, {"host", "192.168.10.4"}}},
        {"dmd", {{"backend", "dlpc900"}}},
    };
}

std::string fieldOf(const Error& error) {
    auto it = error.data.find("field");
    return it == error.data.end() ? std::string() : cup::toString(it->second);
}

// The key the parser refuses after `change` is applied to a valid block.
std::string refused(const std::function<void(Json&)>& change) {
    Json devices = minimalDevices();
    change(devices);
    auto parsed = parseDeviceConfig(devices, "devices");
    if (parsed) return "accepted";
    EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidParams);
    const std::string field = fieldOf(parsed.error());
    EXPECT_NE(parsed.error().message.find(field), std::string::npos)
        << "the message names " << field << ": " << parsed.error().message;
    return field;
}

Json shippedDevices(const std::string& name) {
    std::ifstream in(test::sourceDir() + "/config/" + name);
    std::stringstream text;
    text << in.rdbuf();
    const Json doc = Json::parse(text.str(), nullptr, false, true);
    EXPECT_FALSE(doc.is_discarded()) << name;
    return doc.is_discarded() ? Json() : doc["devices"];
}

TEST(DeviceConfig, MinimalBlocksTakeTheDriversDefaults) {
    auto parsed = parseDeviceConfig(minimalDevices());
    ASSERT_TRUE(parsed) << parsed.error().describe();
    ASSERT_TRUE(parsed->camera && parsed->stage && parsed->streak && parsed->dmd);
    EXPECT_EQ(parsed->camera->address, "192.168.10.2");
    EXPECT_TRUE(parsed->camera->packetResend) << "a real camera resends by default";
    EXPECT_EQ(parsed->stage->endpoint.host, "192.168.10.3");
    EXPECT_EQ(parsed->stage->endpoint.port, 502);
    EXPECT_EQ(parsed->streak->port, 1001);
    EXPECT_EQ(parsed->dmd->transport, DmdDeviceConfig::Transport::kHidapi);
    EXPECT_EQ(parsed->dmd->usb.vendorId, 0x0451);
    EXPECT_EQ(parsed->dmd->usb.productId, 0xC900);
}

TEST(DeviceConfig, EveryDeviceIsOptional) {
    auto parsed = parseDeviceConfig(Json::object());
    ASSERT_TRUE(parsed);
    EXPECT_FALSE(parsed->camera || parsed->stage || parsed->streak || parsed->dmd);
    auto made = makeLabDevices(*parsed);
    ASSERT_TRUE(made);
    EXPECT_FALSE(made->camera || made->stage || made->streak || made->dmd);
}

TEST(DeviceConfig, ValuesReachTheDriverConfigs) {
    Json devices = minimalDevices();
    devices["camera"].update({{"packet_resend", false},
                              {"packet_size", 8000},
                              {"width", 256},
                              {"height", 287},
                              {"offset_y", 4},
                              {"pixel_format", "Mono8"},
                              {"exposure_us", 2500},
                              {"trigger", "external"},
                              {"timeout_ms", 1500}});
    devices["stage"].update({{"port", 1502},
                             {"unit_id", 3},
                             {"word_order", "low_first"},
                             {"nm_per_count", 2.5},
                             {"zero_position_um", 1000},
                             {"soft_limits_um", {10, 900}},
                             {"velocity_um_per_s", 500},
                             {"registers", {{"status", 40}, {"bits", {{"moving", 9}}}}}});
    devices["streak"].update({{"port", 2001},
                              {"data_port", 2002},
                              {"time_range_ps", 500},
                              {"mcp_gain", 12},
                              {"mode", "Operate"},
                              {"shutter", "Open"}});
    devices["dmd"].update({{"transport", "hid-tcp"},
                           {"host", "127.0.0.5"},
                           {"port", 4900},
                           {"mask_width", 128},
                           {"mask_height", 64},
                           {"mask_origin", {10, 20}},
                           {"vendor_id", "0x1234"},
                           {"product_id", 51456}});
    auto parsed = parseDeviceConfig(devices);
    ASSERT_TRUE(parsed) << parsed.error().describe();
    const AravisCameraConfig& camera = *parsed->camera;
    EXPECT_FALSE(camera.packetResend);
    EXPECT_EQ(camera.packetSize, 8000);
    EXPECT_EQ(camera.initial.width, 256);
    EXPECT_EQ(camera.initial.height, 287);
    EXPECT_EQ(camera.initial.offsetY, 4);
    EXPECT_EQ(camera.initial.pixelFormat, PixelFormat::kMono8);
    EXPECT_DOUBLE_EQ(camera.initial.exposure, 2.5e-3);
    EXPECT_EQ(camera.initial.trigger, TriggerSource::kExternal);
    EXPECT_EQ(camera.defaultTimeout, Milliseconds{1500});
    const ModbusStageConfig& stage = *parsed->stage;
    EXPECT_EQ(stage.endpoint.port, 1502);
    EXPECT_EQ(stage.endpoint.unitId, 3);
    EXPECT_EQ(stage.wordOrder, StageWordOrder::kLowWordFirst);
    EXPECT_EQ(stage.nmPerCount, 2.5);
    EXPECT_EQ(stage.zeroPositionUm, 1000);
    ASSERT_TRUE(stage.desired.softLimitsUm);
    EXPECT_EQ(stage.desired.softLimitsUm->maxUm, 900);
    EXPECT_EQ(stage.desired.velocityUmPerS, 500);
    EXPECT_EQ(stage.map.status, 40);
    EXPECT_EQ(stage.map.bits.moving, 9);
    EXPECT_EQ(stage.map.errorCode, StageRegisterMap{}.errorCode);
    const RemoteExConfig& streak = *parsed->streak;
    EXPECT_EQ(streak.port, 2001);
    EXPECT_EQ(streak.dataPort, 2002);
    EXPECT_DOUBLE_EQ(streak.initial.timeRange, 500e-12);
    EXPECT_EQ(streak.initial.mcpGain, 12);
    EXPECT_EQ(streak.initial.mode, StreakMode::kOperate);
    EXPECT_EQ(streak.initial.shutter, Shutter::kOpen);
    const DmdDeviceConfig& dmd = *parsed->dmd;
    EXPECT_EQ(dmd.transport, DmdDeviceConfig::Transport::kHidTcp);
    EXPECT_EQ(dmd.tcp.host, "127.0.0.5");
    EXPECT_EQ(dmd.dmd.settings.maskWidth, 128u);
    EXPECT_EQ(dmd.dmd.settings.maskHeight, 64u);
    ASSERT_TRUE(dmd.dmd.settings.maskOrigin);
    EXPECT_EQ(dmd.dmd.settings.maskOrigin->column, 20u);
    EXPECT_EQ(dmd.usb.vendorId, 0x1234);
    EXPECT_EQ(dmd.usb.productId, 0xC900);
}

TEST(DeviceConfig, TheRegisterMapRoundTrips) {
    StageRegisterMap map;
    map.status = 30;
    map.bits.error = 12;
    map.commands.stop = 99;
    Json devices = minimalDevices();
    devices["stage"]["registers"] = stageRegisterMapToJson(map);
    auto parsed = parseDeviceConfig(devices);
    ASSERT_TRUE(parsed) << parsed.error().describe();
    EXPECT_EQ(stageRegisterMapToJson(parsed->stage->map), stageRegisterMapToJson(map));
}

TEST(DeviceConfig, TheShippedConfigsParse) {
    for (const char* name : {"lab.example.json", "lab-sim.json"}) {
        auto parsed = parseDeviceConfig(shippedDevices(name));
        ASSERT_TRUE(parsed) << name << ": " << parsed.error().describe();
        EXPECT_TRUE(parsed->camera && parsed->stage && parsed->streak && parsed->dmd) << name;
        auto made = makeLabDevices(*parsed);
        ASSERT_TRUE(made) << name << ": " << made.error().describe();
        EXPECT_EQ(made->camera->state(), DeviceState::kDisconnected);
        EXPECT_EQ(made->dmd->identity().kind, "dmd");
    }
    auto sim = parseDeviceConfig(shippedDevices("lab-sim.json"));
    ASSERT_TRUE(sim);
    EXPECT_FALSE(sim->camera->packetResend) << "the simulated camera cannot resend";
    EXPECT_EQ(sim->stage->endpoint.host, "127.0.0.3");
    EXPECT_EQ(sim->streak->host, "127.0.0.4");
    EXPECT_EQ(sim->dmd->tcp.host, "127.0.0.5");
    auto lab = parseDeviceConfig(shippedDevices("lab.example.json"));
    ASSERT_TRUE(lab);
    EXPECT_TRUE(lab->camera->packetResend) << "a real camera must resend";
}

TEST(DeviceConfig, RefusalsNameTheKey) {
    EXPECT_EQ(refused([](Json& d) { d["laser"] = Json::object(); }), "devices.laser");
    EXPECT_EQ(refused([](Json& d) { d["camera"]["adress"] = "1.2.3.4"; }), "devices.camera.adress");
    EXPECT_EQ(refused([](Json& d) { d["camera"].erase("address"); }), "devices.camera.address");
    EXPECT_EQ(refused([](Json& d) { d["camera"]["address"] = "camera.lab"; }),
              "devices.camera.address");
    EXPECT_EQ(refused([](Json& d) { d["camera"]["packet_resend"] = "no"; }),
              "devices.camera.packet_resend");
    EXPECT_EQ(refused([](Json& d) { d["camera"]["pixel_format"] = "RGB8"; }),
              "devices.camera.pixel_format");
    EXPECT_EQ(refused([](Json& d) { d["camera"]["backend"] = "genicam"; }),
              "devices.camera.backend");
    EXPECT_EQ(refused([](Json& d) { d["streak"].erase("backend"); }), "devices.streak.backend");
    EXPECT_EQ(refused([](Json& d) { d["stage"]["port"] = "502"; }), "devices.stage.port");
    EXPECT_EQ(refused([](Json& d) { d["stage"]["port"] = 70000; }), "devices.stage.port");
    EXPECT_EQ(refused([](Json& d) { d["stage"]["word_order"] = "big"; }),
              "devices.stage.word_order");
    EXPECT_EQ(refused([](Json& d) {
                  d["stage"]["soft_limits_um"] = {5, 1};
              }),
              "devices.stage.soft_limits_um");
    EXPECT_EQ(refused([](Json& d) {
                  d["stage"] = {{"backend", "modbus"}, {"transport", "rtu"}};
              }),
              "devices.stage.serial_device");
    EXPECT_EQ(refused([](Json& d) {
                  d["stage"]["registers"] = {{"watchdog", 5}};
              }),
              "devices.stage.registers.watchdog");  // it would share actual_position's
    EXPECT_EQ(refused([](Json& d) {
                  d["stage"]["registers"] = {{"bits", {{"moving", 16}}}};
              }),
              "devices.stage.registers.bits.moving");
    EXPECT_EQ(refused([](Json& d) {
                  d["stage"]["registers"] = {{"stauts", 2}};
              }),
              "devices.stage.registers.stauts");
    EXPECT_EQ(refused([](Json& d) { d["streak"]["mode"] = "focus"; }), "devices.streak.mode");
    EXPECT_EQ(refused([](Json& d) { d["streak"]["timeout_ms"] = 0; }), "devices.streak.timeout_ms");
    EXPECT_EQ(refused([](Json& d) { d["dmd"]["transport"] = "usb"; }), "devices.dmd.transport");
    EXPECT_EQ(refused([](Json& d) { d["dmd"]["vendor_id"] = "0xZZ"; }), "devices.dmd.vendor_id");
    EXPECT_EQ(refused([](Json& d) {
                  d["dmd"].update({{"transport", "hid-tcp"}, {"host", "10.0.0.5"}});
              }),
              "devices.dmd.host");
    EXPECT_EQ(refused([](Json& d) {
                  d["dmd"]["mask_origin"] = {1000, 0};
              }),
              "devices.dmd.mask_origin");  // a 256-row mask from row 1000 leaves the array
    EXPECT_EQ(refused([](Json& d) { d["dmd"] = "dlpc900"; }), "devices.dmd");
    EXPECT_EQ(refused([](Json& d) { d = Json::array(); }), "devices");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::drivers
