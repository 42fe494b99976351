// `cup-bench lightspring-matrix` as a built binary: a smoke run (one seed, two cases) that the
// command works end to end and says what the issue-3 targets need; the full matrix is a
// manual run (minutes).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "test_paths.h"

namespace {
namespace CUP_TEST_FILE_SCOPE {

std::string cupBench(const std::string& arguments) {
    std::string line = "'";
    line += cup::test::binDir();
    line += "/cup-bench' ";
    line += arguments;
    return line;
}

// Slow: accuracy targets, checked in Release (65 s under the sanitizers); PrintsATableRowPerCase
// runs the same code there.
TEST(LightSpringMatrix, SlowSmokeRunMeetsTheTargetsOnTwoCases) {
    const auto result = cup::test::runCommand(
        cupBench("lightspring-matrix --seeds 1 --cases paper-1,still-4 --json --quiet"));
    ASSERT_EQ(result.exitCode, 0) << result.output;
    const nlohmann::json out = nlohmann::json::parse(result.output, nullptr, false);
    ASSERT_FALSE(out.is_discarded()) << result.output;
    ASSERT_TRUE(out["cases"].is_array());
    ASSERT_EQ(out["cases"].size(), 2u) << result.output;
    EXPECT_EQ(out.value("seeds", 0), 1);

    const nlohmann::json& moving = out["cases"][0];
    EXPECT_EQ(moving.value("name", ""), "paper-1");
    EXPECT_NEAR(moving.value("theory_omega_deg_per_ps", 0.0), 1.2411, 1e-3);
    ASSERT_EQ(moving["shots"].size(), 1u);
    const nlohmann::json& shot = moving["shots"][0];
    EXPECT_EQ(shot.value("method", ""), "model-fit") << shot.dump();
    ASSERT_TRUE(shot["fit_relative_error"].is_number()) << shot.dump();
    EXPECT_LT(std::abs(shot["fit_relative_error"].get<double>()), 0.01) << shot.dump();
    ASSERT_TRUE(shot["pull"].is_number()) << shot.dump();
    EXPECT_LT(std::abs(shot["pull"].get<double>()), 5) << shot.dump();
    EXPECT_EQ(shot.value("petals", 0), 2);
    EXPECT_EQ(shot.value("direction", ""), "ccw");
    EXPECT_TRUE(shot.value("within_target", false)) << shot.dump();
    // The reconstruction route is reported beside it, biased as PHYSICS.md says.
    EXPECT_TRUE(shot["recon_relative_error"].is_number()) << shot.dump();

    const nlohmann::json& still = out["cases"][1];
    EXPECT_EQ(still.value("name", ""), "still-4");
    EXPECT_EQ(still.value("theory_omega_deg_per_ps", 1.0), 0.0);
    const nlohmann::json& stillShot = still["shots"][0];
    EXPECT_EQ(stillShot.value("direction", ""), "still") << stillShot.dump();
    ASSERT_TRUE(stillShot["fit_omega_deg_per_ps"].is_number()) << stillShot.dump();
    EXPECT_LT(std::abs(stillShot["fit_omega_deg_per_ps"].get<double>()), 0.02);

    const nlohmann::json& summary = out["summary"];
    EXPECT_EQ(summary.value("shots", 0), 2);
    EXPECT_EQ(summary.value("within_target", 0), 2) << summary.dump();
    EXPECT_EQ(summary.value("direction_correct", 0), 2);
}

TEST(LightSpringMatrix, PrintsATableRowPerCase) {
    const auto result = cup::test::runCommand(
        cupBench("lightspring-matrix --seeds 1 --cases still-4 --quiet"));
    ASSERT_EQ(result.exitCode, 0) << result.output;
    EXPECT_NE(result.output.find("still-4"), std::string::npos) << result.output;
    EXPECT_NE(result.output.find("targets:"), std::string::npos) << result.output;
}

TEST(LightSpringMatrix, UnknownCaseIsBadInput) {
    const auto result = cup::test::runCommand(
        cupBench("lightspring-matrix --seeds 1 --cases no-such-case"), /*mergeStderr=*/true);
    EXPECT_EQ(result.exitCode, 2) << result.output;
    EXPECT_NE(result.output.find("no-such-case"), std::string::npos) << result.output;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
