// How long a mask upload takes, for the report: the default 256 × 256 mask and a full
// 1920 × 1080 random pattern, over the in-process emulator and over hid-tcp. These are host
// and emulator times; a real DLPC900 is a full-speed USB HID device (one 64-byte report per
// 1 ms frame), so the line also gives reports × 1 ms as the estimate for the lab.
//   ./build-dmd/bin/dmd_tests --gtest_filter='DmdUploadTime*'

#include <cstdio>

#include <gtest/gtest.h>

#include <cup/core/mask.h>

#include "dmd_test_rig.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

void report(const char* what, DmdWire wire, const drivers::DmdUploadReport& upload) {
    std::printf("[ upload ] %-28s %-9s %7.3f s  %8zu bytes  %6zu BMP loads  %6zu reports  "
                "(USB full speed ≈ %.1f s)\n",
                what, toString(wire), upload.seconds, upload.imageBytes, upload.bmpCommands,
                upload.reportsWritten, static_cast<double>(upload.reportsWritten) * 1e-3);
    ::testing::Test::RecordProperty(std::string(what) + " seconds", std::to_string(upload.seconds));
}

class DmdUploadTime : public ::testing::TestWithParam<DmdWire> {};

TEST_P(DmdUploadTime, DefaultMask) {
    DmdRig rig(GetParam());
    ASSERT_TRUE(rig.dmd->connect());
    auto info = rig.dmd->loadMask(1);
    ASSERT_TRUE(info) << info.error().message;
    report("256×256 mask (default)", GetParam(), info->upload);
}

TEST_P(DmdUploadTime, FullArrayRandomPattern) {
    drivers::DmdSettings settings;
    settings.maskOrigin = drivers::MaskOrigin{0, 0};
    DmdRig rig(GetParam(), drivers::Milliseconds{1000}, settings);
    ASSERT_TRUE(rig.dmd->connect());
    auto mask = core::randomBinaryMask(1080, 1920, 2, 0.5);
    ASSERT_TRUE(mask);
    auto info = rig.dmd->uploadMask(*mask);
    ASSERT_TRUE(info) << info.error().message;
    report("1920×1080 random pattern", GetParam(), info->upload);
    auto shown = rig.emulator->displayedPattern();
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, *drivers::toBitPattern(*mask));
}

INSTANTIATE_TEST_SUITE_P(Dmd, DmdUploadTime, ::testing::Values(DmdWire::kInProcess, DmdWire::kHidTcp),
                         wireName);

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
