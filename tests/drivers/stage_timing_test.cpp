// How long a typical move takes to settle, with the simulated stage's default dynamics (2 mm/s,
// 20 mm/s², 20 ms settle): printed for the lab notes, and held against the profile.
//   ./build-stage/bin/stage_tests --gtest_filter='StageTiming.*'

#include <cstdio>

#include <gtest/gtest.h>

#include "stage_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

class StageTiming : public StageFixture {
protected:
    void SetUp() override {
        startSimulator(sim::StageSimulatorConfig{});  // the defaults, as cupd-sim runs them
        auto config = driverConfigFor(*sim_);
        const sim::StageMotionConfig motion;
        config.desired.velocityUmPerS = motion.velocityUmPerS;
        config.desired.accelerationUmPerS2 = motion.accelerationUmPerS2;
        config.desired.settleTime = motion.settleTime;
        stage_ = connectDriver(config);
    }
};

TEST_F(StageTiming, MoveAndSettleTimeOfTypicalMoves) {
    ASSERT_TRUE(stage_);
    double position = sim_->positionUm();
    for (const double distance : {1.0, 10.0, 100.0, 1000.0}) {
        const auto start = std::chrono::steady_clock::now();
        auto s = stage_->moveTo(position + distance);
        const auto took =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
        ASSERT_TRUE(s) << s.error().message;
        position += distance;
        const auto expected = stage_->estimatedMoveTime(distance);
        ASSERT_TRUE(expected);
        std::printf("stage move-and-settle: %7.1f um in %6.1f ms (profile + settle %lld ms)\n",
                    distance, took, static_cast<long long>(expected->count()));
        EXPECT_GE(took, static_cast<double>(expected->count()) - 2.0);
        EXPECT_LT(took, static_cast<double>(expected->count()) + 100.0);
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
