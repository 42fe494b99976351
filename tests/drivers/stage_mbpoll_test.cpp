// A Modbus client written by someone else (Debian's mbpoll) against the simulated stage: proof
// that it speaks Modbus TCP, not just whatever our own driver expects.

#include <cstdlib>
#include <map>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

#include "stage_fixture.h"
#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

bool haveMbpoll() { return runCommand("command -v mbpoll").exitCode == 0; }

// mbpoll prints one `[reference]: \tvalue` line per register (TOOLCHAIN.md §7).
std::map<int, long> parseMbpoll(const std::string& output) {
    std::map<int, long> values;
    const std::regex line(R"(^\[(\d+)\]:\s+(-?\d+))");
    std::istringstream in(output);
    for (std::string text; std::getline(in, text);) {
        std::smatch m;
        if (std::regex_search(text, m, line)) values[std::stoi(m[1])] = std::stol(m[2]);
    }
    return values;
}

class StageMbpoll : public StageFixture {
protected:
    void SetUp() override {
        if (!haveMbpoll())
            GTEST_SKIP() << "mbpoll is not installed (Debian package mbpoll; scripts/setup)";
        StageFixture::SetUp();
    }
    std::string mbpoll(const std::string& args) const {
        return "mbpoll -m tcp -a 1 -p " + std::to_string(sim_->port()) + " " + args + " " +
               sim_->address();
    }
};

TEST_F(StageMbpoll, ReadsTheRegisterMap) {
    ASSERT_TRUE(stage_->moveTo(150.0));
    // References are 1-based: [1] is register 0 (model id), [5]-[6] the actual position, [7]-[8]
    // the target (high word first, nm).
    const auto result = runCommand(mbpoll("-r 1 -c 8 -1 -t 4"), true);
    ASSERT_EQ(result.exitCode, 0) << result.output;
    const auto values = parseMbpoll(result.output);
    ASSERT_EQ(values.size(), 8U) << result.output;
    EXPECT_EQ(values.at(1), 0x5D01);
    const long status = values.at(3);
    EXPECT_TRUE((status & 0x1) != 0) << "enabled";
    EXPECT_TRUE((status & 0x4) != 0) << "in position";
    EXPECT_EQ(values.at(7), 2);  // 150 000 nm = 0x000249F0
    EXPECT_EQ(values.at(8), 0x49F0);
    const long actualNm = values.at(5) * 65536 + values.at(6);
    EXPECT_NEAR(static_cast<double>(actualNm), 150000.0, 20.0);
}

TEST_F(StageMbpoll, WriteIsTakenAndAnOutOfRangeWriteGetsAnException) {
    // Register 17 (reference 18): settle time in ms.
    auto good = runCommand(mbpoll("-r 18 -t 4 -1") + " 25", true);
    ASSERT_EQ(good.exitCode, 0) << good.output;
    EXPECT_EQ(sim_->truth().settleTime, 25ms);

    // Register 16 (reference 17): the in-position window must be at least one count.
    auto bad = runCommand(mbpoll("-r 17 -t 4 -1") + " 0", true);
    EXPECT_NE(bad.exitCode, 0) << bad.output;
    EXPECT_NE(bad.output.find("Illegal data value"), std::string::npos) << bad.output;
    EXPECT_DOUBLE_EQ(sim_->truth().inPositionWindowUm, 0.05);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
