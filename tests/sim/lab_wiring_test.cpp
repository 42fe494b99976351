// SimLab's wiring through the real drivers: what the DMD, stage and streak drivers do over
// their protocols is what the world's light sees, and what the camera driver reads is the
// world's shot cut to its ROI.

#include <cmath>
#include <cstdio>

#include <cup/core/mask.h>
#include <cup/core/units.h>
#include <cup/drivers/dmd_pattern.h>

#include "lab_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

bool sameImage(const core::Image& a, const core::Image& b) {
    if (a.height() != b.height() || a.width() != b.width()) return false;
    return std::equal(a.data(), a.data() + a.size(), b.data());
}

TEST_F(SimLabTest, EveryDriverConnectsThroughTheLabsDeviceConfig) {
    startLab();
    connectAll();
    auto info = devices_.camera->info();
    ASSERT_TRUE(info) << info.error().describe();
    EXPECT_TRUE(info->isController);
    EXPECT_TRUE(info->hasStreakFeatures);
    const auto applied = devices_.camera->desired();
    EXPECT_EQ(static_cast<std::size_t>(applied.height), lab_->sensorHeight());  // 64 + 8 − 1
    EXPECT_EQ(lab_->sensorHeight(), 71u);
    EXPECT_EQ(static_cast<std::size_t>(applied.width), lab_->sensorWidth());
    auto status = devices_.dmd->status();
    ASSERT_TRUE(status) << status.error().describe();
    EXPECT_FALSE(status->displaying);
}

TEST_F(SimLabTest, MaskUploadedThroughTheDmdDriverIsTheWorldsMask) {
    startLab();
    connectAll();
    const core::Image before = lab_->nominalMask();
    EXPECT_TRUE(std::all_of(before.data(), before.data() + before.size(), [](float v) {
        return v == 0.0f;
    })) << "a DMD that shows nothing leaves every mirror off";

    auto shown = devices_.dmd->loadMask(5, 0.5);
    ASSERT_TRUE(shown) << shown.error().describe();
    auto expected = core::randomBinaryMask(64, 64, 5, 0.5);
    ASSERT_TRUE(expected);
    const core::Image world = lab_->nominalMask();
    EXPECT_TRUE(sameImage(world, *expected));
    EXPECT_EQ(lab_->truth()["dmd"]["mask_sha256"], shown->sha256);
    std::printf("[ upload ] 64×64 mask over hid-tcp: %.3f s, %zu bytes\n", shown->upload.seconds,
                shown->upload.imageBytes);

    // Another mask replaces it; a stopped sequencer shows nothing at all.
    core::Image ones(64, 64);
    ones.fill(1.0f);
    ASSERT_TRUE(devices_.dmd->uploadMask(ones));
    EXPECT_TRUE(sameImage(lab_->nominalMask(), ones));
}

// The DLPC900's pixel byte order is unverified on hardware, so both ends take it as a setting:
// a lab told little-endian writes it into its devices block, and the driver that reads the
// block uploads what that emulator shows. (With bits 0–7 first, a driver that ignored the
// setting would leave the mask dark.)
TEST_F(SimLabTest, DmdPixelByteOrderReachesTheDriverThroughTheDevicesBlock) {
    startLab(smallWorld(), {}, [](sim::SimLabConfig& c) {
        c.dmdPixelByteOrder = sim::dlpc900::PixelByteOrder::kLittleEndian;
    });
    EXPECT_EQ(lab_->deviceConfig()["dmd"]["pixel_byte_order"], "little_endian");
    connectAll();
    auto shown = devices_.dmd->loadMask(5, 0.5);
    ASSERT_TRUE(shown) << shown.error().describe();
    EXPECT_TRUE(sameImage(lab_->nominalMask(), *core::randomBinaryMask(64, 64, 5, 0.5)));
}

// A lab left at its manuals' settings says nothing of them: the drivers' defaults must be the
// same numbers, and the tests through this block (mask, delay, sweep) check that they are.
TEST_F(SimLabTest, DefaultLabLeavesProtocolSettingsToTheDriversDefaults) {
    startLab();
    const Json devices = lab_->deviceConfig();
    EXPECT_FALSE(devices["dmd"].contains("pixel_byte_order"));
    for (const char* key : {"registers", "word_order", "nm_per_count"}) {
        EXPECT_FALSE(devices["stage"].contains(key)) << key;
    }
}

// δt = 2·Δx/c, each side with its own numbers: the driver turns a delay into a carriage
// position, the lab turns the carriage's position back into the light's delay.
TEST_F(SimLabTest, FifteenMicrometresOfStageTravelDelayTheLightBy100Femtoseconds) {
    startLab();
    connectAll();
    ASSERT_TRUE(devices_.stage->moveTo(15.0));  // the lab's stage zero is at 0 µm
    EXPECT_NEAR(lab_->truth()["commanded_delay_fs"].get<double>(), 100.069, 0.01);
    ASSERT_TRUE(devices_.stage->moveToDelay(100.069));
    EXPECT_NEAR(lab_->truth()["stage_position_um"].get<double>(), 15.0, 0.002);
}

TEST_F(SimLabTest, StageDriverSetsTheWorldsCommandedDelay) {
    sim::WorldConfig world = smallWorld();
    world.interferometer.delayZeroOffset = 5e-15;
    startLab(world);
    connectAll();
    auto moved = devices_.stage->moveToDelay(30.0);
    ASSERT_TRUE(moved) << moved.error().describe();
    const Json truth = lab_->truth();
    // One controller count is 1 nm: 0.0067 fs.
    EXPECT_NEAR(truth["commanded_delay_fs"].get<double>(), 30.0, 0.01);
    EXPECT_NEAR(truth["true_delay_fs"].get<double>(), 25.0, 0.01);
    // 30 fs · c / 2 = 4.49689 µm of travel.
    EXPECT_NEAR(truth["stage_position_um"].get<double>(), 4.49689, 0.002);

    ASSERT_TRUE(devices_.stage->moveToDelay(60.0));
    EXPECT_NEAR(lab_->truth()["commanded_delay_fs"].get<double>(), 60.0, 0.01);
}

TEST_F(SimLabTest, StreakDriverSetsTheWorldsSweep) {
    startLab();
    connectAll();
    drivers::StreakUnitSettings operate{128e-12, 30, drivers::StreakMode::kOperate,
                                        drivers::Shutter::kOpen};
    auto applied = devices_.streak->configure(operate);
    ASSERT_TRUE(applied) << applied.error().describe();
    Json streak = lab_->truth()["streak"];
    EXPECT_NEAR(streak["time_range_ps"].get<double>(), 128, 1e-9);
    EXPECT_NEAR(streak["frame_interval_ps"].get<double>(), 16, 1e-9);  // 128 ps over 8 frames
    EXPECT_EQ(streak["mcp_gain"], 30);
    EXPECT_EQ(streak["mode"], "Operate");
    EXPECT_EQ(streak["shutter"], "Open");

    drivers::StreakUnitSettings focus = operate;
    focus.mode = drivers::StreakMode::kFocus;
    focus.shutter = drivers::Shutter::kClosed;
    ASSERT_TRUE(devices_.streak->configure(focus));
    streak = lab_->truth()["streak"];
    EXPECT_EQ(streak["mode"], "Focus");
    EXPECT_EQ(streak["mcp_gain"], 0) << "the driver's safety rule reaches the world";
    EXPECT_EQ(streak["shutter"], "Closed");
}

TEST_F(SimLabTest, CameraFrameIsTheWorldsShotCutToItsRoi) {
    startLab();
    connectAll();
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::dark()));
    drivers::CameraSettings roi = devices_.camera->desired();
    roi.offsetX = 32;  // the right half of the frame lies beyond the world's 64 columns
    roi.width = 64;
    ASSERT_TRUE(devices_.camera->configure(roi));
    const auto before = lab_->truth()["next_shot_index"].get<std::uint64_t>();
    const drivers::CameraFrame dark = frame();
    ASSERT_EQ(dark.image.width, 64u);
    ASSERT_EQ(dark.image.height, 71u);
    EXPECT_EQ(lab_->truth()["next_shot_index"].get<std::uint64_t>(), before + 1);
    ASSERT_TRUE(lab_->lastShotTruth());
    EXPECT_EQ(lab_->lastShotTruth()->illumination, sim::IlluminationKind::kDark);
    double inside = 0;
    std::size_t outsideOff = 0;
    for (std::size_t r = 0; r < dark.image.height; ++r) {
        for (std::size_t c = 0; c < dark.image.width; ++c) {
            if (c < 32) {
                inside += dark.image.at(r, c);
            } else if (dark.image.at(r, c) != 100) {
                ++outsideOff;  // beyond the world's sensor: the bare dark offset
            }
        }
    }
    EXPECT_EQ(outsideOff, 0u);
    EXPECT_NEAR(inside / (71.0 * 32.0), 100.0, 1.0);  // offset, fixed pattern, read noise

    // Light: the all-on mask in Focus under the lamp lights the top 64 rows of the world only.
    roi.offsetX = 0;
    ASSERT_TRUE(devices_.camera->configure(roi));
    core::Image ones(64, 64);
    ones.fill(1.0f);
    ASSERT_TRUE(devices_.dmd->uploadMask(ones));
    ASSERT_TRUE(devices_.streak->configure(
        {64e-12, 0, drivers::StreakMode::kFocus, drivers::Shutter::kOpen}));
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::uniform()));
    const drivers::CameraFrame lit = frame();
    // 20000 e⁻ × 0.01 (MCP gain 0) × 0.5 ADU/e⁻ over the 100 ADU offset.
    EXPECT_NEAR(lit.image.at(32, 32), 200.0, 40.0);
    EXPECT_NEAR(lit.image.at(69, 32), 100.0, 15.0);
}

TEST_F(SimLabTest, TriggerToFrameLatency) {
    startLab();
    connectAll();
    std::vector<double> latencies;
    for (int k = 0; k < 12; ++k) {
        const drivers::CameraFrame f = frame();
        if (k > 0) latencies.push_back(static_cast<double>(f.latency().count()));  // first: arming
    }
    const double typical = median(latencies);
    std::printf(
        "[ latency ] SimLab 64×64×8 world, 71×64 Mono16: median %.0f ms, max %.0f ms over "
        "%zu triggers\n",
        typical, *std::max_element(latencies.begin(), latencies.end()), latencies.size());
    RecordProperty("median_latency_ms", std::to_string(typical));
    // The camera alone answers within 20 ms (camera_tests); here the world's rendering adds its
    // own time at each trigger, which a loaded machine stretches: this only catches a stall.
    EXPECT_LT(typical, 200.0 * kTimingScale);
}

TEST_F(SimLabTest, ConfigureSourceKeepsMaskStreakDelayAndShotCounter) {
    startLab();
    connectAll();
    ASSERT_TRUE(devices_.dmd->loadMask(9));
    ASSERT_TRUE(devices_.stage->moveToDelay(20.0));
    ASSERT_TRUE(devices_.streak->configure(
        {128e-12, 35, drivers::StreakMode::kOperate, drivers::Shutter::kOpen}));
    ASSERT_TRUE(lab_->setIllumination(sim::Illumination::uniform()));
    frame();
    const Json before = lab_->truth();

    sim::SourceConfig source = lab_->worldConfig().source;
    source.l1 = 2;
    source.l2 = -2;
    ASSERT_TRUE(lab_->configureSource(source));
    const Json after = lab_->truth();
    EXPECT_EQ(after["source"]["l1"], 2);
    EXPECT_EQ(after["source"]["l2"], -2);
    EXPECT_EQ(lab_->worldConfig().source.l1, 2);
    for (const char* kept :
         {"dmd", "streak", "commanded_delay_fs", "illumination", "next_shot_index"}) {
        EXPECT_EQ(after[kept], before[kept]) << kept;
    }
    source.l2 = 2;  // l1 = l2 is no light spring
    EXPECT_FALSE(lab_->configureSource(source));
    EXPECT_EQ(lab_->truth()["source"]["l2"], -2);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
