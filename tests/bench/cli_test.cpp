// The command-line tools, run as built binaries.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "test_paths.h"

namespace {
namespace CUP_TEST_FILE_SCOPE {

// ---- cup-bench sci: the public video-SCI benchmark --------------------------------------------

const char* const kRunnerFile = "data/sci-benchmark/runner40_cacti.mat";

std::string quoted(const std::string& text) { return "'" + text + "'"; }

std::string cupBenchSci(const std::string& arguments) {
    return quoted(cup::test::binDir() + "/cup-bench") + " sci " + arguments;
}

std::string sciDataArgument() {
    return "--data " + quoted(cup::test::sharedDir() + "/data/sci-benchmark");
}

// Exit status 2 and a message on stderr that contains every one of `words`.
void expectBadInput(const std::string& arguments, std::initializer_list<std::string> words) {
    const auto result = cup::test::runCommand(cupBenchSci(arguments), /*mergeStderr=*/true);
    EXPECT_EQ(result.exitCode, 2) << arguments << "\n" << result.output;
    for (const std::string& word : words) {
        EXPECT_NE(result.output.find(word), std::string::npos)
            << "expected \"" << word << "\" in the message for: " << arguments << "\n"
            << result.output;
    }
}

TEST(CupBenchCli, SciRunnerPrintsOneJsonObject) {
    if (!cup::test::haveShared(kRunnerFile)) GTEST_SKIP() << "needs shared/" << kRunnerFile;
    const auto result = cup::test::runCommand(
        cupBenchSci(sciDataArgument() + " --scene runner --iterations 10 --json"));
    ASSERT_EQ(result.exitCode, 0) << result.output;
    const nlohmann::json out = nlohmann::json::parse(result.output, nullptr, false);
    ASSERT_FALSE(out.is_discarded()) << result.output;
    for (const char* key : {"scene", "algorithm", "psnr_db", "ssim", "seconds",
                            "seconds_per_snapshot", "iterations", "snapshots", "threads"}) {
        EXPECT_TRUE(out.contains(key)) << key << " missing in " << result.output;
    }
    EXPECT_EQ(out.value("scene", ""), "runner");
    EXPECT_EQ(out.value("algorithm", ""), "gap-tv");
    EXPECT_EQ(out.value("iterations", 0), 10);
    EXPECT_EQ(out.value("snapshots", 0), 1);  // runner's default, as the published figures
    ASSERT_TRUE(out["psnr_db"].is_number()) << result.output;
    const double psnr = out["psnr_db"].get<double>();
    EXPECT_TRUE(std::isfinite(psnr));
    // The reference gives 27.97 dB after 10 iterations (19.06 after 5, 29.81 after 40).
    EXPECT_GT(psnr, 25.0);
    const double ssim = out.value("ssim", -1.0);
    EXPECT_GT(ssim, 0.0);
    EXPECT_LE(ssim, 1.0);
    EXPECT_GT(out.value("seconds", 0.0), 0.0);
    EXPECT_GE(out.value("threads", 0), 1);
}

TEST(CupBenchCli, SciWithoutJsonPrintsOneLine) {
    if (!cup::test::haveShared(kRunnerFile)) GTEST_SKIP() << "needs shared/" << kRunnerFile;
    const auto result = cup::test::runCommand(
        cupBenchSci(sciDataArgument() + " --scene runner --iterations 2 --algorithm admm-tv"));
    ASSERT_EQ(result.exitCode, 0) << result.output;
    EXPECT_NE(result.output.find("runner: admm-tv"), std::string::npos) << result.output;
    EXPECT_NE(result.output.find("dB"), std::string::npos) << result.output;
    EXPECT_EQ(result.output.find('\n'), result.output.size() - 1) << result.output;
}

TEST(CupBenchCli, SciRejectsBadInputWithStatus2) {
    const std::string data = sciDataArgument();
    expectBadInput(data + " --scene nowhere", {"scene", "nowhere", "traffic|runner|drop"});
    expectBadInput(data + " --scene runner --iterations 0", {"iterations", "0"});
    expectBadInput(data + " --scene runner --iterations 100001", {"iterations", "100001"});
    expectBadInput(data + " --scene runner --iterations many", {"iterations"});
    expectBadInput(data + " --scene runner --algorithm simplex", {"algorithm", "simplex"});
    expectBadInput(data + " --scene runner --tv-weight -1", {"tv_weight"});
    expectBadInput(data + " --scene runner --snapshots 0", {"snapshots"});
    expectBadInput(data, {"scene", "--file"});  // a --scene or a --file is required
    expectBadInput(data + " --scene runner --joint-tv -0.5", {"joint_tv", "-0.5"});
    expectBadInput("--file /nonexistent/clip.mat", {"file", "/nonexistent/clip.mat"});
    expectBadInput("--data /nonexistent/cup-sci-data --scene runner",
                   {"data", "/nonexistent/cup-sci-data"});
}

TEST(CupBenchCli, SciRejectsMoreSnapshotsThanTheFileHas) {
    if (!cup::test::haveShared(kRunnerFile)) GTEST_SKIP() << "needs shared/" << kRunnerFile;
    expectBadInput(sciDataArgument() + " --scene runner --snapshots 6 --iterations 1",
                   {"snapshots", "6", "1 to 5"});
}

// --file reads any .mat in the benchmark's layout: the runner file named by path gives the
// figures of --scene runner, and all five of its snapshots unless told otherwise.
TEST(CupBenchCli, SciFileIsReadAsAScene) {
    if (!cup::test::haveShared(kRunnerFile)) GTEST_SKIP() << "needs shared/" << kRunnerFile;
    const std::string file = quoted(cup::test::sharedDir() + "/" + kRunnerFile);
    auto json = [](const std::string& arguments) {
        const auto result = cup::test::runCommand(cupBenchSci(arguments + " --json"));
        EXPECT_EQ(result.exitCode, 0) << result.output;
        return nlohmann::json::parse(result.output, nullptr, false);
    };
    const nlohmann::json byScene = json(sciDataArgument() + " --scene runner --iterations 5");
    const nlohmann::json byFile = json("--file " + file + " --snapshots 1 --iterations 5");
    ASSERT_FALSE(byScene.is_discarded());
    ASSERT_FALSE(byFile.is_discarded());
    EXPECT_EQ(byFile.value("scene", ""), "runner40_cacti");
    EXPECT_EQ(byFile.value("psnr_db", 0.0), byScene.value("psnr_db", -1.0));
    const nlohmann::json all = json("--file " + file + " --iterations 1");
    ASSERT_FALSE(all.is_discarded());
    EXPECT_EQ(all.value("snapshots", 0), 5);
    expectBadInput(sciDataArgument() + " --scene runner --file " + file, {"excludes"});
}

// ---- end of cup-bench sci ---------------------------------------------------------------------

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
