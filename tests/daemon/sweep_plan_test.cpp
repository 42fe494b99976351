// sweep.start's request checks (API.md; issue 6): the delays from a list or a range, the
// policy, and every refusal naming its field, before anything moves.
#include <gtest/gtest.h>

#include <cup/core/lightspring.h>

#include <cmath>
#include <numbers>

#include <cup/core/units.h>

#include "sweep_plan.h"

namespace cup::daemon::sweep {
namespace {
namespace CUP_TEST_FILE_SCOPE {

SweepLimits limits(std::size_t maxPoints = 1000) {
    SweepLimits l;
    l.maxPoints = maxPoints;
    return l;  // source l = (1, −1), τ 40 ps, τ0 48 fs; Δt_f 2 ps; no travel known
}

std::string fieldOf(const Error& e) { return std::get<std::string>(e.data.at("field")); }

TEST(SweepPlan, RangeIncludesItsEndsAndIsBuiltByMultiplication) {
    auto plan = planSweep({{"start_fs", -100}, {"stop_fs", 100}, {"step_fs", 20}}, limits());
    ASSERT_TRUE(plan) << plan.error().message;
    ASSERT_EQ(plan->delaysFs.size(), 11u);
    for (std::size_t k = 0; k < 11; ++k) EXPECT_DOUBLE_EQ(plan->delaysFs[k], -100.0 + 20.0 * static_cast<double>(k));
    EXPECT_EQ(plan->shotsPerPoint, 1);
    EXPECT_EQ(plan->onError, OnError::kAbort);
    EXPECT_EQ(plan->retries, 0);
    // 0.1 fs steps: 3/0.1 is 29.999999999999996 in doubles, and the last point must not be lost.
    auto fine = planSweep({{"start_fs", 0}, {"stop_fs", 3}, {"step_fs", 0.1}}, limits());
    ASSERT_TRUE(fine);
    ASSERT_EQ(fine->delaysFs.size(), 31u);
    EXPECT_NEAR(fine->delaysFs.back(), 3.0, 1e-12);
    // Downwards with a negative step; a stop between steps is not reached.
    auto down = planSweep({{"start_fs", 50}, {"stop_fs", -45}, {"step_fs", -20}}, limits());
    ASSERT_TRUE(down);
    EXPECT_EQ(down->delaysFs, (std::vector<double>{50, 30, 10, -10, -30}));
    auto single = planSweep({{"start_fs", 7}, {"stop_fs", 7}, {"step_fs", -1}}, limits());
    ASSERT_TRUE(single);
    EXPECT_EQ(single->delaysFs, std::vector<double>{7});
}

TEST(SweepPlan, ListIsKeptInItsOrder) {
    auto plan = planSweep({{"delays_fs", {30, -10, 0, 30}}, {"shots_per_point", 3}}, limits());
    ASSERT_TRUE(plan);
    EXPECT_EQ(plan->delaysFs, (std::vector<double>{30, -10, 0, 30}));
    EXPECT_EQ(plan->shotsPerPoint, 3);
}

TEST(SweepPlan, PoliciesAndRetries) {
    auto retry = planSweep({{"delays_fs", {0}}, {"on_error", "retry"}}, limits());
    ASSERT_TRUE(retry);
    EXPECT_EQ(retry->onError, OnError::kRetry);
    EXPECT_EQ(retry->retries, 2);  // API.md default
    auto five = planSweep({{"delays_fs", {0}}, {"on_error", "retry"}, {"retries", 5}}, limits());
    ASSERT_TRUE(five);
    EXPECT_EQ(five->retries, 5);
    auto skip = planSweep({{"delays_fs", {0}}, {"on_error", "skip"}}, limits());
    ASSERT_TRUE(skip);
    EXPECT_EQ(skip->onError, OnError::kSkip);
    EXPECT_EQ(skip->retries, 0);
}

struct Refusal {
    const char* name;
    Json params;
    const char* field;
};

TEST(SweepPlan, EveryBadRequestIsInvalidParamsNamingTheField) {
    const Refusal cases[] = {
        {"step zero", {{"start_fs", 0}, {"stop_fs", 10}, {"step_fs", 0}}, "step_fs"},
        {"step away from stop", {{"start_fs", 0}, {"stop_fs", 10}, {"step_fs", -1}}, "step_fs"},
        {"step away, downwards", {{"start_fs", 10}, {"stop_fs", 0}, {"step_fs", 1}}, "step_fs"},
        {"range too long", {{"start_fs", 0}, {"stop_fs", 100}, {"step_fs", 0.01}}, "step_fs"},
        {"list too long", {{"delays_fs", Json(std::vector<double>(1001, 1.0))}}, "delays_fs"},
        {"empty list", {{"delays_fs", Json::array()}}, "delays_fs"},
        {"both forms", {{"delays_fs", {1}}, {"start_fs", 0}, {"stop_fs", 1}, {"step_fs", 1}}, "delays_fs"},
        {"neither form", Json::object(), "delays_fs"},
        {"range without step", {{"start_fs", 0}, {"stop_fs", 1}}, "step_fs"},
        {"unknown on_error", {{"delays_fs", {1}}, {"on_error", "ignore"}}, "on_error"},
        {"negative retries", {{"delays_fs", {1}}, {"on_error", "retry"}, {"retries", -1}}, "retries"},
        {"retries without retry", {{"delays_fs", {1}}, {"retries", 3}}, "retries"},
        {"no shots", {{"delays_fs", {1}}, {"shots_per_point", 0}}, "shots_per_point"},
        {"aliased list", {{"delays_fs", {0, 1200}}}, "delays_fs[1]"},
        {"aliased range end", {{"start_fs", 0}, {"stop_fs", 1500}, {"step_fs", 500}}, "stop_fs"},
        {"aliased range start", {{"start_fs", -1500}, {"stop_fs", 0}, {"step_fs", 500}}, "start_fs"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        auto plan = planSweep(c.params, limits());
        ASSERT_FALSE(plan);
        EXPECT_EQ(plan.error().code, ErrorCode::kInvalidParams) << plan.error().message;
        EXPECT_EQ(fieldOf(plan.error()), c.field) << plan.error().describe();
        EXPECT_TRUE(plan.error().data.count("expected")) << plan.error().describe();
        EXPECT_TRUE(plan.error().data.count("got")) << plan.error().describe();
    }
}

TEST(SweepPlan, TheConfiguredMaximumIsInclusive) {
    EXPECT_TRUE(planSweep({{"start_fs", 0}, {"stop_fs", 9}, {"step_fs", 1}}, limits(10)));
    auto over = planSweep({{"start_fs", 0}, {"stop_fs", 10}, {"step_fs", 1}}, limits(10));
    ASSERT_FALSE(over);
    EXPECT_NE(over.error().message.find("max_sweep_points"), std::string::npos) << over.error().describe();
}

TEST(SweepPlan, DelaysBeyondTheStagesTravelAreRefused) {
    SweepLimits l = limits();
    l.minDelayFs = -50;
    l.maxDelayFs = 80;
    EXPECT_TRUE(planSweep({{"start_fs", -50}, {"stop_fs", 80}, {"step_fs", 10}}, l));
    auto high = planSweep({{"delays_fs", {0, 81}}}, l);
    ASSERT_FALSE(high);
    EXPECT_EQ(fieldOf(high.error()), "delays_fs[1]");
    EXPECT_NE(high.error().describe().find("stage"), std::string::npos);
    auto low = planSweep({{"start_fs", -60}, {"stop_fs", 0}, {"step_fs", 10}}, l);
    ASSERT_FALSE(low);
    EXPECT_EQ(fieldOf(low.error()), "start_fs");
}

TEST(SweepPlan, AliasingLimitIsHalfTheSymmetryAnglePerFrame) {
    // Independent of the code: C from eq. 5, then |Ω| Δt_f = (π / |l1 − l2|) at the limit.
    const double tau = 40e-12, tau0 = 48e-15, dt = 2e-12;
    const double c = 4 * std::log(2.0) / (tau * tau) * std::sqrt(tau * tau / (tau0 * tau0) - 1);
    for (int l : {1, 2, 3}) {
        core::LightSpringSource s{l, -l, tau, tau0};
        const double limitS = (std::numbers::pi / (2.0 * l)) * (2.0 * l) / (c * dt);
        EXPECT_NEAR(aliasingLimitFs(s, dt), units::secondsToFs(limitS), 1e-6) << l;
        SweepLimits lim = limits();
        lim.source = s;
        const double fs = units::secondsToFs(limitS);
        EXPECT_TRUE(planSweep({{"delays_fs", {-0.999 * fs, 0.999 * fs}}}, lim)) << l;
        EXPECT_FALSE(planSweep({{"delays_fs", {1.001 * fs}}}, lim)) << l;
        // The same criterion as core's theory, which says "aliased" per delay.
        auto aliasedAt = [&](double delayS) {
            auto t = core::rotationTheory(s, delayS, dt);
            return t && !t->warnings.empty() && t->warnings.front().starts_with("aliased");
        };
        EXPECT_FALSE(aliasedAt(0.999 * limitS)) << l;
        EXPECT_TRUE(aliasedAt(1.001 * limitS)) << l;
    }
    // A shorter frame interval moves the limit out in proportion.
    SweepLimits fast = limits();
    fast.frameIntervalS = 1e-12;
    EXPECT_NEAR(aliasingLimitFs(fast.source, 1e-12), 2 * aliasingLimitFs(fast.source, 2e-12), 1e-6);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon::sweep
