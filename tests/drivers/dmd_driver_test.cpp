// The DMD driver over the emulated DLPC900, in process and over hid-tcp on 127.0.0.1: the
// mirrors show exactly the mask asked for, its fingerprint is right, a reconnect re-uploads.

#include <openssl/sha.h>

#include <cstdio>

#include <gtest/gtest.h>

#include <cup/core/mask.h>
#include <cup/drivers/device_config.h>

#include "dmd_test_rig.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Json = nlohmann::json;
using drivers::BitPattern;
using drivers::DeviceState;
using drivers::MaskOrigin;

// Python's hashlib over numpy.uint8(mask).tobytes() for core::randomBinaryMask(256, 256, 7),
// with splitmix64 written again in Python: the fingerprint any lab script can recompute.
constexpr const char* kSeed7Sha256 = "9eccfa700368351d0d68b75608693f2b9dcbbb09cb8a90f4842e3b6a0b672f7d";

std::string opensslSha256(const BitPattern& pattern) {
    unsigned char digest[SHA256_DIGEST_LENGTH];
    SHA256(pattern.bits.data(), pattern.bits.size(), digest);
    std::string hex;
    for (unsigned char byte : digest) {
        char pair[3];
        std::snprintf(pair, sizeof pair, "%02x", byte);
        hex += pair;
    }
    return hex;
}

BitPattern generated(std::size_t h, std::size_t w, std::uint64_t seed, double fill = 0.5) {
    return *drivers::toBitPattern(*core::randomBinaryMask(h, w, seed, fill));
}

class DmdDriver : public ::testing::TestWithParam<DmdWire> {};

TEST_P(DmdDriver, ConnectsToADlp6500) {
    DmdRig rig(GetParam());
    ASSERT_TRUE(rig.dmd);
    auto connected = rig.dmd->connect();
    ASSERT_TRUE(connected) << connected.error().message;
    EXPECT_EQ(rig.dmd->state(), DeviceState::kReady);
    auto status = rig.dmd->status();
    ASSERT_TRUE(status) << status.error().message;
    EXPECT_FALSE(status->sequencerRunning);
    EXPECT_FALSE(status->displaying);
    EXPECT_EQ(status->firmware, "6.0.0 (cupd DLPC900 emulator)");
    EXPECT_FALSE(rig.dmd->mask());
}

TEST_P(DmdDriver, RefusesAnotherDmd) {
    sim::Dlpc900EmulatorConfig dlp9000;
    dlp9000.dmdType = 2;
    DmdRig rig(GetParam(), drivers::Milliseconds{1000}, {}, dlp9000);
    auto connected = rig.dmd->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(connected.error().message.find("not a DLP6500"), std::string::npos)
        << connected.error().message;
    EXPECT_EQ(rig.dmd->state(), DeviceState::kDisconnected);
}

TEST_P(DmdDriver, LoadMaskShowsExactlyThatMask) {
    DmdRig rig(GetParam());
    ASSERT_TRUE(rig.dmd->connect());
    std::vector<drivers::DmdUploadProgress> progress;
    auto info = rig.dmd->loadMask(7, 0.5, [&](const drivers::DmdUploadProgress& p) { progress.push_back(p); });
    ASSERT_TRUE(info) << info.error().message;

    const MaskOrigin centred{412, 832};
    EXPECT_EQ(info->origin, centred);
    EXPECT_EQ(info->width, 256u);
    EXPECT_EQ(info->height, 256u);
    EXPECT_EQ(info->seed, 7u);
    EXPECT_EQ(info->fill, 0.5);
    EXPECT_TRUE(info->displaying);

    bool restIsOff = false;
    auto shown = rig.shownWindow(centred, 256, 256, &restIsOff);
    ASSERT_TRUE(shown) << "the emulator shows nothing";
    const auto expected = generated(256, 256, 7);
    EXPECT_EQ(*shown, expected) << "the mirrors do not show the generated mask";
    EXPECT_TRUE(restIsOff) << "mirrors outside the mask window are on";

    EXPECT_EQ(info->sha256, kSeed7Sha256);
    EXPECT_EQ(info->sha256, opensslSha256(*shown));
    EXPECT_EQ(drivers::sha256Hex(*shown), kSeed7Sha256);

    ASSERT_FALSE(progress.empty());
    EXPECT_EQ(progress.back().bytesSent, progress.back().bytesTotal);
    EXPECT_EQ(progress.back().bytesTotal, info->upload.imageBytes);
    for (std::size_t k = 1; k < progress.size(); ++k) {
        EXPECT_GT(progress[k].bytesSent, progress[k - 1].bytesSent);
    }
    EXPECT_GT(info->upload.seconds, 0.0);
    EXPECT_EQ(info->upload.bmpCommands, (info->upload.imageBytes + 503) / 504);

    auto status = rig.dmd->status();
    ASSERT_TRUE(status);
    EXPECT_TRUE(status->sequencerRunning);
    EXPECT_TRUE(status->displaying);
    ASSERT_TRUE(rig.dmd->mask());
    EXPECT_EQ(rig.dmd->mask()->sha256, kSeed7Sha256);
}

TEST_P(DmdDriver, UploadsAGivenMaskAtTheConfiguredOrigin) {
    drivers::DmdSettings settings;
    settings.maskOrigin = MaskOrigin{10, 1800};
    DmdRig rig(GetParam(), drivers::Milliseconds{1000}, settings);
    ASSERT_TRUE(rig.dmd->connect());
    const auto mask = generated(64, 100, 3, 0.3);
    auto info = rig.dmd->uploadMask(drivers::toImage(mask));
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_FALSE(info->seed);
    bool restIsOff = false;
    auto shown = rig.shownWindow({10, 1800}, 64, 100, &restIsOff);
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, mask);
    EXPECT_TRUE(restIsOff);
    EXPECT_EQ(info->sha256, opensslSha256(mask));
}

TEST_P(DmdDriver, RefusesMasksItCannotShowBeforeSendingAnything) {
    DmdRig rig(GetParam());
    ASSERT_TRUE(rig.dmd->connect());
    const auto before = rig.emulator->snapshot().reportsReceived;
    core::Image grey(8, 8);
    grey.fill(0.5f);
    auto notBinary = rig.dmd->uploadMask(grey);
    ASSERT_FALSE(notBinary);
    EXPECT_EQ(notBinary.error().code, ErrorCode::kInvalidParams);
    core::Image tooBig(1081, 16);
    auto tooLarge = rig.dmd->uploadMask(tooBig);
    ASSERT_FALSE(tooLarge);
    EXPECT_EQ(tooLarge.error().code, ErrorCode::kInvalidParams);
    EXPECT_EQ(rig.emulator->snapshot().reportsReceived, before);
    EXPECT_EQ(rig.dmd->state(), DeviceState::kReady);
}

TEST_P(DmdDriver, ReconnectReuploadsTheMask) {
    DmdRig rig(GetParam());
    ASSERT_TRUE(rig.dmd->connect());
    ASSERT_TRUE(rig.dmd->loadMask(7));
    rig.emulator->powerCycle();  // the controller forgets everything
    EXPECT_FALSE(rig.emulator->displayedPattern());
    auto status = rig.dmd->status();
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_EQ(rig.dmd->state(), DeviceState::kFault);

    auto report = rig.dmd->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_EQ(report->reapplied, std::vector<std::string>{"mask"});
    auto shown = rig.shownWindow({412, 832}, 256, 256);
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, generated(256, 256, 7));
    status = rig.dmd->status();
    ASSERT_TRUE(status);
    EXPECT_TRUE(status->displaying);
}

TEST_P(DmdDriver, ANewMaskReplacesTheOldOne) {
    DmdRig rig(GetParam());
    ASSERT_TRUE(rig.dmd->connect());
    ASSERT_TRUE(rig.dmd->loadMask(1));
    auto second = rig.dmd->loadMask(2, 0.25);
    ASSERT_TRUE(second);
    auto shown = rig.shownWindow({412, 832}, 256, 256);
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, generated(256, 256, 2, 0.25));
    EXPECT_EQ(rig.emulator->snapshot().imagesDecoded, 2u);
}

// The order of a pixel's bytes is unverified on hardware (DEVICES notes in the README), so
// the driver takes it from its config and the emulator from its own: alike, every order shows
// the mask; a driver whose order differs from the emulator's leaves the mirrors wrong.
struct PixelOrders {
    drivers::dlpc900::PixelByteOrder driver;
    sim::dlpc900::PixelByteOrder emulator;
};
constexpr PixelOrders kPixelOrders[] = {
    {drivers::dlpc900::PixelByteOrder::kTiReference, sim::dlpc900::PixelByteOrder::kTiReference},
    {drivers::dlpc900::PixelByteOrder::kBigEndian, sim::dlpc900::PixelByteOrder::kBigEndian},
    {drivers::dlpc900::PixelByteOrder::kLittleEndian, sim::dlpc900::PixelByteOrder::kLittleEndian},
};

TEST_P(DmdDriver, EveryPixelByteOrderShowsTheMaskOnAnEmulatorConfiguredAlike) {
    for (const auto& orders : kPixelOrders) {
        SCOPED_TRACE(std::string(drivers::dlpc900::toString(orders.driver)));
        EXPECT_EQ(drivers::dlpc900::toString(orders.driver),
                  sim::dlpc900::toString(orders.emulator));
        sim::Dlpc900EmulatorConfig emulated;
        emulated.geometry = smallMirrors();
        emulated.pixelByteOrder = orders.emulator;
        DmdRig rig(GetParam(), drivers::Milliseconds{1000}, {}, emulated, orders.driver);
        ASSERT_TRUE(rig.dmd->connect());
        ASSERT_TRUE(rig.dmd->loadMask(7));
        auto shown = rig.shownWindow(drivers::centredOrigin(smallArray(), 256, 256), 256, 256);
        ASSERT_TRUE(shown);
        EXPECT_EQ(*shown, generated(256, 256, 7));
    }
}

TEST_P(DmdDriver, APixelByteOrderOtherThanTheEmulatorsShowsTheWrongMirrors) {
    sim::Dlpc900EmulatorConfig emulated;  // TI's order
    emulated.geometry = smallMirrors();
    DmdRig rig(GetParam(), drivers::Milliseconds{1000}, {}, emulated,
               drivers::dlpc900::PixelByteOrder::kLittleEndian);
    ASSERT_TRUE(rig.dmd->connect());
    ASSERT_TRUE(rig.dmd->loadMask(7)) << "the bytes are well formed, only in another order";
    auto shown = rig.shownWindow(drivers::centredOrigin(smallArray(), 256, 256), 256, 256);
    ASSERT_TRUE(shown);
    EXPECT_EQ(onCount(*shown), 0u) << "bit 0 went first, where TI's order keeps bits 8–15";
}

TEST(DmdConfig, PixelByteOrderIsReadFromTheDmdBlockWithTisOrderByDefault) {
    Json dmd = {{"backend", "dlpc900"}, {"transport", "hid-tcp"}, {"host", "127.0.0.5"},
                {"port", 4900}};
    auto parsed = drivers::parseDeviceConfig(Json{{"dmd", dmd}});
    ASSERT_TRUE(parsed) << parsed.error().message;
    EXPECT_EQ(parsed->dmd->dmd.pixelByteOrder, drivers::dlpc900::PixelByteOrder::kTiReference);
    for (const auto& orders : kPixelOrders) {
        dmd["pixel_byte_order"] = std::string(sim::dlpc900::toString(orders.emulator));
        parsed = drivers::parseDeviceConfig(Json{{"dmd", dmd}});
        ASSERT_TRUE(parsed) << parsed.error().message;
        EXPECT_EQ(parsed->dmd->dmd.pixelByteOrder, orders.driver);
    }
    dmd["pixel_byte_order"] = "bgr";
    parsed = drivers::parseDeviceConfig(Json{{"dmd", dmd}});
    ASSERT_FALSE(parsed);
    EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidParams);
    EXPECT_NE(parsed.error().message.find("devices.dmd.pixel_byte_order"), std::string::npos)
        << parsed.error().message;
}

INSTANTIATE_TEST_SUITE_P(Dmd, DmdDriver,
                         ::testing::Values(DmdWire::kInProcess, DmdWire::kHidTcp),
                         wireName);

TEST(DmdHidTcp, ServesSequentialClients) {
    sim::Dlpc900Emulator emulator;
    auto server = sim::DmdHidTcpServer::start(emulator, {"127.0.0.1", 0});
    ASSERT_TRUE(server) << server.error().message;
    for (int client = 0; client < 3; ++client) {
        auto dmd = drivers::makeDlpc900Dmd({}, drivers::makeHidTcpTransport({"127.0.0.1", (*server)->port()}));
        auto connected = dmd->connect();
        ASSERT_TRUE(connected) << "client " << client << ": " << connected.error().message;
        ASSERT_TRUE(dmd->status());
        dmd->disconnect();
    }
    EXPECT_EQ((*server)->clientsServed(), 3u);
}

TEST(DmdHidTcp, PortAlreadyTakenIsAClearError) {
    sim::Dlpc900Emulator emulator;
    auto first = sim::DmdHidTcpServer::start(emulator, {"127.0.0.1", 0});
    ASSERT_TRUE(first);
    const auto port = (*first)->port();
    auto second = sim::DmdHidTcpServer::start(emulator, {"127.0.0.1", port});
    ASSERT_FALSE(second);
    EXPECT_EQ(second.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(second.error().message.find("127.0.0.1:" + std::to_string(port) + " is already in use"),
              std::string::npos)
        << second.error().message;
}

TEST(DmdHidTcp, LoopbackOnly) {
    sim::Dlpc900Emulator emulator;
    auto server = sim::DmdHidTcpServer::start(emulator, {"192.168.1.10", 0});
    ASSERT_FALSE(server);
    EXPECT_EQ(server.error().code, ErrorCode::kInvalidParams);
    auto client = drivers::makeHidTcpTransport({"10.0.0.1", 4900});
    auto opened = client->open(drivers::Clock::now() + drivers::Milliseconds{100});
    ASSERT_FALSE(opened);
    EXPECT_EQ(opened.error().code, ErrorCode::kInvalidParams);
}

TEST(DmdHidTcp, NoServerIsDeviceUnavailable) {
    sim::Dlpc900Emulator emulator;
    std::uint16_t port = 0;
    {
        auto server = sim::DmdHidTcpServer::start(emulator, {"127.0.0.1", 0});
        ASSERT_TRUE(server);
        port = (*server)->port();
    }  // gone: nobody listens there now
    auto dmd = drivers::makeDlpc900Dmd({}, drivers::makeHidTcpTransport({"127.0.0.1", port}));
    auto connected = dmd->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(connected.error().message.find("127.0.0.1:" + std::to_string(port)), std::string::npos)
        << connected.error().message;
}

TEST(DmdHidTcp, DestroyingTheServerDropsItsClientAtOnce) {
    sim::Dlpc900Emulator emulator;
    auto server = sim::DmdHidTcpServer::start(emulator, {"127.0.0.1", 0});
    ASSERT_TRUE(server);
    auto dmd = drivers::makeDlpc900Dmd({}, drivers::makeHidTcpTransport({"127.0.0.1", (*server)->port()}));
    ASSERT_TRUE(dmd->connect());
    Stopwatch watch;
    server->reset();
    EXPECT_LT(watch.seconds(), 1.0) << "the server did not stop by itself";
    auto status = dmd->status();
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, ErrorCode::kDeviceUnavailable) << status.error().message;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
