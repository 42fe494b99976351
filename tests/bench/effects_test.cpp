// `cup-bench effects` as a built binary on the strongest magnitude of each instrument flaw
// (effects_matrix.h): every shot is within 1 % of theory, or untrusted with a warning that says
// what does not fit — never a trusted number more than 1 % off. The full table (two magnitudes,
// four cases) is a manual run of a few minutes.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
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

// What an untrusted shot's warnings must say: the model does not describe the frame (χ²), or
// the residual has a structure, with the likely effect named.
bool namesWhatDoesNotFit(const nlohmann::json& warnings) {
    for (const auto& w : warnings) {
        const std::string text = w.get<std::string>();
        if (text.find("model does not describe this frame") != std::string::npos) return true;
        if (text.find("structure that noise does not explain") != std::string::npos &&
            text.find("likely") != std::string::npos) {
            return true;
        }
    }
    return false;
}

// Slow: 12 shots through the whole chain (about 2 minutes on 2 cores in Release).
TEST(Effects, SlowStrongestOfEachIsWithinOnePercentOrUntrustedWithAReason) {
    const auto result = cup::test::runCommand(
        cupBench("effects --strongest --cases paper-1,paper-4 --json --quiet"));
    const nlohmann::json out = nlohmann::json::parse(result.output, nullptr, false);
    ASSERT_FALSE(out.is_discarded()) << result.output;
    ASSERT_TRUE(out["rows"].is_array());
    std::set<std::string> effects;
    for (const auto& row : out["rows"]) {
        const std::string effect = row.value("effect", "");
        effects.insert(effect);
        for (const auto& shot : row["shots"]) {
            SCOPED_TRACE(effect + " " + row.value("magnitude", "") + " " + shot.dump());
            ASSERT_TRUE(shot["fit_relative_error"].is_number());
            const double error = std::abs(shot["fit_relative_error"].get<double>());
            if (shot.value("trusted", false)) {
                EXPECT_LT(error, 0.01);
            } else {
                EXPECT_NE(effect, "none") << "the default world's shots are trusted";
                EXPECT_TRUE(namesWhatDoesNotFit(shot["warnings"]));
            }
        }
    }
    EXPECT_EQ(effects, (std::set<std::string>{"none", "arm_ellipticity", "background_gradient",
                                              "mcp_gain_nonuniformity", "wavefront_curvature_rad",
                                              "envelope"}));
    // The exit status says whether any trusted shot was more than 1 % off.
    EXPECT_EQ(result.exitCode, out.value("violation", true) ? 1 : 0);
    EXPECT_FALSE(out.value("violation", true));
}

TEST(Effects, UnknownEffectIsBadInputNamingIt) {
    const auto result = cup::test::runCommand(cupBench("effects --effects sparkle --quiet"), true);
    EXPECT_EQ(result.exitCode, 2) << result.output;
    EXPECT_NE(result.output.find("sparkle"), std::string::npos) << result.output;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
