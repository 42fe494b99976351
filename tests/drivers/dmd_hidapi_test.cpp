// The lab's transport, hidapi over libusb, on a machine with no DMD (and here no USB at all):
// a clear device_unavailable that names the udev rule, quickly, and no crash.

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <cup/drivers/dmd_dlpc900.h>
#include <cup/drivers/hid_backends.h>

#include "dmd_test_rig.h"
#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

TEST(DmdHidapi, NoDeviceIsAClearErrorNamingTheUdevRule) {
    auto transport = drivers::makeHidapiTransport();
    Stopwatch watch;
    auto opened = transport->open(drivers::Clock::now() + drivers::Milliseconds{1000});
    EXPECT_LT(watch.seconds(), 2.0);
    ASSERT_FALSE(opened) << "a DLPC900 is attached to this machine: this test expects none";
    EXPECT_EQ(opened.error().code, ErrorCode::kDeviceUnavailable);
    const auto& message = opened.error().message;
    EXPECT_NE(message.find("config/udev/70-dlpc900.rules"), std::string::npos) << message;
    EXPECT_NE(message.find("0451:c900"), std::string::npos) << message;
    EXPECT_NE(message.find("plugdev"), std::string::npos) << message;
    EXPECT_FALSE(transport->isOpen());
    drivers::HidInputReport report{};
    EXPECT_FALSE(transport->read(report, drivers::Milliseconds{0}));
    std::printf("[ hidapi ] %s\n", message.c_str());
}

TEST(DmdHidapi, DriverConnectFailsCleanly) {
    auto dmd = drivers::makeDlpc900Dmd({}, drivers::makeHidapiTransport());
    EXPECT_EQ(dmd->identity().backend, "dlpc900");
    EXPECT_EQ(dmd->identity().address, "hidapi usb 0451:c900");
    auto connected = dmd->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(connected.error().message.find("dmd (dmd) not found"), std::string::npos)
        << connected.error().message;
    EXPECT_NE(connected.error().message.find("70-dlpc900.rules"), std::string::npos);
    EXPECT_EQ(dmd->state(), drivers::DeviceState::kDisconnected);
    auto loaded = dmd->loadMask(1);
    ASSERT_FALSE(loaded);
    EXPECT_EQ(loaded.error().code, ErrorCode::kDeviceUnavailable);
}

TEST(DmdHidapi, UdevRuleIsShipped) {
    std::ifstream file(sourceDir() + "/config/udev/70-dlpc900.rules");
    ASSERT_TRUE(file) << "config/udev/70-dlpc900.rules is missing";
    std::stringstream text;
    text << file.rdbuf();
    const std::string rule = text.str();
    for (const char* needed : {"0451", "c900", "plugdev", "hidraw", "usb"}) {
        EXPECT_NE(rule.find(needed), std::string::npos) << needed;
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
