// `cupctl theory` as a user runs it: exit codes, the JSON keys, the paper's numbers.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

std::string cupctl() { return binDir() + "/cupctl"; }

TEST(CupctlTheory, JsonHasTheDocumentedKeysAndThePaperValue) {
    auto r = runCommand(cupctl() + " theory --l1 1 --l2 -1 --delay-fs 100 --json");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    for (const char* key : {"chirp_rad_per_ps2", "beat_rad_per_ps", "omega_deg_per_ps",
                            "period_ps", "symmetry_deg", "deg_per_frame"}) {
        EXPECT_TRUE(j.contains(key)) << key;
    }
    EXPECT_NEAR(j["omega_deg_per_ps"].get<double>(), 4.14, 0.005);
    EXPECT_DOUBLE_EQ(j["symmetry_deg"].get<double>(), 180.0);
    // deg_per_frame = Ω · 2 ps, period = 360° / Ω
    EXPECT_NEAR(j["deg_per_frame"].get<double>(), 2 * j["omega_deg_per_ps"].get<double>(), 1e-9);
    EXPECT_NEAR(j["period_ps"].get<double>(), 360.0 / j["omega_deg_per_ps"].get<double>(), 1e-6);
}

TEST(CupctlTheory, OptionalArgumentsChangeTheResult) {
    auto r = runCommand(cupctl() +
                        " theory --l1 2 --l2 -2 --delay-fs -40 --tau-ps 25 --tau0-fs 35 "
                        "--frame-interval-ps 4 --json");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    // C(25 ps, 35 fs) = 3.168670 rad/ps², Ω = 3.168670 · (−0.040) / 4 = −0.03168670 rad/ps = −1.815514 °/ps
    EXPECT_NEAR(j["chirp_rad_per_ps2"].get<double>(), 3.168670, 1e-5);
    EXPECT_NEAR(j["omega_deg_per_ps"].get<double>(), -1.815514, 1e-5);
    EXPECT_NEAR(j["deg_per_frame"].get<double>(), 4 * -1.815514, 1e-4);
    EXPECT_EQ(j["direction"], "cw");
}

TEST(CupctlTheory, HumanOutputNamesDirection) {
    auto r = runCommand(cupctl() + " theory --l1 1 --l2 -1 --delay-fs 30");
    ASSERT_EQ(r.exitCode, 0);
    EXPECT_NE(r.output.find("1.2411 deg/ps (counter-clockwise)"), std::string::npos) << r.output;
}

TEST(CupctlTheory, AliasingIsWarned) {
    auto r = runCommand(cupctl() + " theory --l1 1 --l2 -1 --delay-fs 1200 --json");
    ASSERT_EQ(r.exitCode, 0);
    const auto j = nlohmann::json::parse(r.output);
    EXPECT_TRUE(j["aliasing_warning"].get<bool>());
    ASSERT_FALSE(j["warnings"].empty());
}

TEST(CupctlTheory, BadInputExitsTwoWithAMessage) {
    struct Case {
        std::string args;
        std::string mention;
    };
    for (const Case& c : {Case{"--l1 1 --l2 1 --delay-fs 30", "l2"},
                          Case{"--l1 1 --l2 -1 --delay-fs 30 --tau-ps 1 --tau0-fs 5000", "tau0_fs"},
                          Case{"--l1 1 --l2 -1 --delay-fs nan", "delay"},
                          Case{"--l1 1 --l2 -1 --delay-fs 30 --frame-interval-ps -2", "frame_interval"},
                          Case{"--l1 1 --l2 -1", "delay-fs"},
                          Case{"--l1 one --l2 -1 --delay-fs 3", "l1"}}) {
        auto r = runCommand(cupctl() + " theory " + c.args, true);
        EXPECT_EQ(r.exitCode, 2) << c.args << "\n" << r.output;
        EXPECT_NE(r.output.find(c.mention), std::string::npos) << c.args << "\n" << r.output;
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
