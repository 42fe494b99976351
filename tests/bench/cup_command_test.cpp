// `cup-bench cup` as a user runs it, on a small geometry.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

std::string cupBench() { return binDir() + "/cup-bench"; }

TEST(CupBenchCup, PrintsTheDocumentedFigures) {
    auto r = runCommand(cupBench() + " cup --size 64 --frames 8 --iterations 20 --json");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    for (const char* key : {"psnr_db", "seconds", "operator_ms_per_iteration",
                            "denoiser_ms_per_iteration", "threads"}) {
        ASSERT_TRUE(j.contains(key)) << key;
    }
    EXPECT_TRUE(std::isfinite(j["psnr_db"].get<double>()));
    EXPECT_GT(j["psnr_db"].get<double>(), 20.0);
    EXPECT_EQ(j["iterations"], 20);
    EXPECT_GT(j["seconds"].get<double>(), 0.0);
    EXPECT_GE(j["threads"].get<int>(), 1);
}

TEST(CupBenchCup, BadInputExitsTwo) {
    for (const std::string args : {"--size 2", "--frames 0", "--iterations 0",
                                   "--algorithm magic", "--l1 1 --l2 1", "--tv-weight -1"}) {
        auto r = runCommand(cupBench() + " cup " + args, true);
        EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.output;
        EXPECT_FALSE(r.output.empty()) << args;
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
