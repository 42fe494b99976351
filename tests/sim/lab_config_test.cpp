// The simulated lab's config readers: the world's keys both ways, and the daemon's `sim` block.
// Every refusal names the key with its full path.

#include <string>

#include <gtest/gtest.h>

#include <cup/core/units.h>
#include <cup/sim/lab.h>

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Json = nlohmann::json;

std::string fieldOf(const Error& error) {
    auto it = error.data.find("field");
    return it == error.data.end() ? std::string() : cup::toString(it->second);
}

template <typename T>
std::string refusedField(const Expected<T>& parsed) {
    if (parsed) return "accepted";
    EXPECT_EQ(parsed.error().code, ErrorCode::kInvalidParams) << parsed.error().message;
    EXPECT_NE(parsed.error().message.find(fieldOf(parsed.error())), std::string::npos)
        << "the message names the key: " << parsed.error().message;
    return fieldOf(parsed.error());
}

TEST(WorldConfigJson, ReadsTheDocumentedKeysInTheirUnits) {
    const Json world = {{"ideal", false},
                        {"seed", 7},
                        {"delay_zero_offset_fs", 2.5},
                        {"peak_photoelectrons", 1500},
                        {"read_noise_e", 4},
                        {"ellipticity", 0.1},
                        {"l1", 2},
                        {"l2", -2},
                        {"tau_ps", 30},
                        {"tau0_fs", 60},
                        {"height", 128},
                        {"width", 96},
                        {"frames", 16},
                        {"frame_interval_ps", 4},
                        {"mask_registration_px", {0.5, -0.25}},
                        {"petal_phase_deg", 90},
                        {"$comment", "ignored"}};
    auto parsed = parseWorldConfig(world, "sim.world");
    ASSERT_TRUE(parsed) << parsed.error().describe();
    const WorldConfig& c = *parsed;
    EXPECT_EQ(c.seed, 7u);
    EXPECT_NEAR(units::secondsToFs(c.interferometer.delayZeroOffset), 2.5, 1e-9);
    EXPECT_EQ(c.sensor.peakPhotoelectrons, 1500);
    EXPECT_EQ(c.sensor.readNoiseE, 4);
    EXPECT_EQ(c.source.ellipticity, 0.1);
    EXPECT_EQ(c.source.l1, 2);
    EXPECT_EQ(c.source.l2, -2);
    EXPECT_NEAR(units::secondsToPs(c.source.tau), 30, 1e-9);
    EXPECT_NEAR(units::secondsToFs(c.source.tau0), 60, 1e-9);
    EXPECT_EQ(c.geometry.height, 128u);
    EXPECT_EQ(c.geometry.width, 96u);
    EXPECT_EQ(c.geometry.frames, 16u);
    EXPECT_NEAR(units::secondsToPs(c.geometry.frameInterval), 4, 1e-9);
    EXPECT_EQ(c.optics.maskRegistration.x, 0.5);
    EXPECT_EQ(c.optics.maskRegistration.y, -0.25);
    EXPECT_NEAR(units::radToDeg(c.source.petalPhase), 90, 1e-9);
    // Untouched keys keep the documented defaults.
    EXPECT_EQ(c.sensor.darkOffsetAdu, WorldConfig{}.sensor.darkOffsetAdu);
}

TEST(WorldConfigJson, RoundTripsEveryKey) {
    WorldConfig c;
    c.seed = 42;
    c.source.l1 = 3;
    c.source.tau = 35e-12;
    c.sensor.uniformPhotoelectrons = 2e6;
    c.optics.maskRegistration = {0.1, 0.2};
    const Json written = worldConfigToJson(c);
    auto back = parseWorldConfig(written, "world");
    ASSERT_TRUE(back) << back.error().describe();
    EXPECT_EQ(worldConfigToJson(*back), written);
}

TEST(WorldConfigJson, RefusalsNameTheKey) {
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"elipticity", 0.1}}, "sim.world")),
              "sim.world.elipticity");
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"ellipticity", "round"}}, "sim.world")),
              "sim.world.ellipticity");
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"ellipticity", 0.9}}, "sim.world")),
              "sim.world.ellipticity");
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"l1", 1}, {"l2", 1}}, "sim.world")),
              "sim.world.l2");
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"frames", 0}}, "sim.world")), "sim.world.frames");
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"seed", -1}}, "sim.world")), "sim.world.seed");
    EXPECT_EQ(refusedField(parseWorldConfig(Json{{"arm2_offset_px", {1}}}, "sim.world")),
              "sim.world.arm2_offset_px");
    EXPECT_EQ(refusedField(parseWorldConfig(Json::array(), "sim.world")), "sim.world");
}

TEST(SimLabConfigJson, ReadsTheDaemonsSimBlock) {
    const Json sim = {{"world", {{"seed", 3}, {"read_noise_e", 2}}},
                      {"camera", {{"address", "127.0.0.1"}, {"trigger_hz", 500}}},
                      {"stage", {{"zero_position_um", 1000}}},
                      {"dmd", {{"mask_origin", {100, 200}}}}};
    auto parsed = parseSimLabConfig(sim, "sim");
    ASSERT_TRUE(parsed) << parsed.error().describe();
    EXPECT_EQ(parsed->world.seed, 3u);
    EXPECT_EQ(parsed->cameraAddress, "127.0.0.1");
    EXPECT_EQ(parsed->cameraTriggerFrequency, 500);
    EXPECT_EQ(parsed->stageZeroPositionUm, 1000);
    ASSERT_TRUE(parsed->maskOrigin);
    EXPECT_EQ(parsed->maskOrigin->row, 100u);
    EXPECT_EQ(parsed->maskOrigin->column, 200u);
    // In-process every other device takes a free port.
    EXPECT_EQ(parsed->stagePort, 0);
    EXPECT_EQ(parsed->streakPort, 0);
    EXPECT_EQ(parsed->dmdPort, 0);
}

TEST(SimLabConfigJson, RefusalsNameTheKey) {
    EXPECT_EQ(refusedField(parseSimLabConfig(Json{{"wrld", Json::object()}}, "sim")), "sim.wrld");
    EXPECT_EQ(refusedField(parseSimLabConfig(Json{{"world", {{"seeds", 1}}}}, "sim")),
              "sim.world.seeds");
    EXPECT_EQ(refusedField(parseSimLabConfig(Json{{"camera", {{"trigger_hz", 0}}}}, "sim")),
              "sim.camera.trigger_hz");
    EXPECT_EQ(refusedField(parseSimLabConfig(Json{{"camera", {{"port", 3956}}}}, "sim")),
              "sim.camera.port");
    EXPECT_EQ(refusedField(parseSimLabConfig(Json{{"stage", {{"zero_position_um", "x"}}}}, "sim")),
              "sim.stage.zero_position_um");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
