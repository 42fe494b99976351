// calibrate.gain on the simulated lab: photon transfer recovers the sensor the world was given
// (which the daemon is not told), calibration.get shows it and says when it is stale, and the
// shots' fit uses it instead of the nominal noise.
#include <cmath>
#include <string>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// A sensor unlike the daemon's nominal one (0.5 ADU/e⁻, F 1.5, 3 e⁻): only a measurement can
// find these.
constexpr double kGain = 0.8;
constexpr double kExcess = 1.8;
constexpr double kReadNoise = 4.5;

Json worldSensor() {
    return {{"sim",
             {{"world",
               {{"gain_adu_per_e", kGain},
                {"excess_noise_factor", kExcess},
                {"read_noise_e", kReadNoise}}}}}};
}

void expectWorldSensor(const Json& gain) {
    ASSERT_TRUE(gain.is_object()) << gain.dump();
    EXPECT_NEAR(gain["gain_adu_per_e"].get<double>(), kGain, 0.03 * kGain) << gain.dump();
    EXPECT_NEAR(gain["excess_noise_factor"].get<double>(), kExcess, 0.03 * kExcess) << gain.dump();
    EXPECT_NEAR(gain["read_noise_e"].get<double>(), kReadNoise, 0.03 * kReadNoise) << gain.dump();
    // The standard errors come with them, and are what a 3 % check can trust: several below it.
    EXPECT_LT(gain["gain_stderr_adu_per_e"].get<double>(), 0.01 * kGain);
    EXPECT_LT(gain["excess_noise_factor_stderr"].get<double>(), 0.01 * kExcess);
    EXPECT_LT(gain["read_noise_stderr_e"].get<double>(), 0.01 * kReadNoise);
    EXPECT_GT(gain["gain_stderr_adu_per_e"].get<double>(), 0.0);
}

bool hasWarning(const Json& shot, const std::string& part) {
    for (const auto& w : shot["analysis"]["warnings"]) {
        if (w.get<std::string>().find(part) != std::string::npos) return true;
    }
    return false;
}

class CalibrationGain : public LabDaemonTest {
protected:
    CalibrationGain() : LabDaemonTest(worldSensor(), false) {}
};

TEST_F(CalibrationGain, PhotonTransferFindsTheWorldsSensorAndGoesStaleWithTheMcpGain) {
    auto noDark = client_.call("calibrate.gain", Json::object(), milliseconds(60000));
    ASSERT_FALSE(noDark);
    EXPECT_EQ(noDark.error().code, ErrorCode::kInvalidState) << noDark.error().message;
    auto fewLevels = client_.call("calibrate.gain", {{"levels", {0, 100, 1000}}});
    ASSERT_FALSE(fewLevels);
    EXPECT_EQ(fewLevels.error().code, ErrorCode::kInvalidParams);

    ASSERT_TRUE(client_.call("calibrate.dark", {{"frames", 8}}, milliseconds(60000)));
    auto before = client_.call("calibration.get");
    ASSERT_TRUE(before);
    EXPECT_TRUE((*before)["gain"].is_null());

    auto measured = client_.call("calibrate.gain", {{"frames", 4}}, milliseconds(120000));
    ASSERT_TRUE(measured) << measured.error().message << daemon_.output();
    expectWorldSensor(*measured);
    EXPECT_EQ((*measured)["levels"].size(), 5u);
    EXPECT_EQ((*measured)["frames"], 4);
    EXPECT_EQ((*measured)["points"].size(), 5u);
    EXPECT_FALSE((*measured)["time"].get<std::string>().empty());

    auto shown = client_.call("calibration.get");
    ASSERT_TRUE(shown);
    const Json& gain = (*shown)["gain"];
    expectWorldSensor(gain);
    EXPECT_FALSE(gain["stale"].get<bool>());
    const int mcp = gain["mcp_gain"].get<int>();

    ASSERT_TRUE(client_.call("camera.configure", {{"mcp_gain", mcp + 5}}, milliseconds(60000)));
    auto after = client_.call("calibration.get");
    ASSERT_TRUE(after);
    EXPECT_TRUE((*after)["gain"]["stale"].get<bool>());
    EXPECT_NE((*after)["gain"]["why_stale"].get<std::string>().find("calibrate.gain"),
              std::string::npos);
}

TEST_F(CalibrationGain, ShotsSayWhenTheyUseTheNominalNoise) {
    const Json quick{{"iterations", 2}, {"save", false}, {"delay_fs", 30}};
    auto nominal = client_.call("shot.acquire", quick, milliseconds(120000));
    ASSERT_TRUE(nominal) << nominal.error().message;
    EXPECT_TRUE(hasWarning(*nominal, "no gain calibration")) << (*nominal)["analysis"].dump();

    ASSERT_TRUE(client_.call("calibrate.dark", {{"frames", 4}}, milliseconds(60000)));
    ASSERT_TRUE(client_.call("calibrate.gain", {{"frames", 2}}, milliseconds(120000)));
    auto measured = client_.call("shot.acquire", quick, milliseconds(120000));
    ASSERT_TRUE(measured) << measured.error().message;
    EXPECT_FALSE(hasWarning(*measured, "nominal sensor noise")) << (*measured)["analysis"].dump();
}

class StartupGain : public LabDaemonTest {
protected:
    StartupGain() : LabDaemonTest(worldSensor(), true) {}
};

TEST_F(StartupGain, TheStartUpCalibrationMeasuresTheGain) {
    auto shown = client_.call("calibration.get");
    ASSERT_TRUE(shown);
    expectWorldSensor((*shown)["gain"]);
    EXPECT_EQ((*shown)["gain"]["frames"], 2);
    EXPECT_FALSE((*shown)["gain"]["stale"].get<bool>());
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
