// From a sweep's shots to its fit: untrusted shots (the reconstruction route's biased Ω) stay
// out of a point's Ω, untrusted points out of the line, and the fit's JSON names both.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "sweep_points.h"

namespace cup::daemon::sweep {
namespace {
namespace CUP_TEST_FILE_SCOPE {

Json shotSummary(const std::string& id, double omega, double stderrDegPerPs, const char* method,
                 const Json& trusted) {
    Json a = {{"method", method},
              {"omega_deg_per_ps", omega},
              {"omega_stderr_deg_per_ps", stderrDegPerPs}};
    if (!trusted.is_null()) a["trusted"] = trusted;
    return {{"shot_id", id}, {"analysis", a}};
}

TEST(SweepPoints, AShotsTrustIsItsAnalysisOrElseItsMethod) {
    auto s = shotOmega(shotSummary("a", 1.2, 0.01, "model-fit", true));
    ASSERT_TRUE(s);
    EXPECT_EQ(s->shotId, "a");
    EXPECT_DOUBLE_EQ(s->omegaDegPerPs, 1.2);
    EXPECT_DOUBLE_EQ(s->omegaStderrDegPerPs, 0.01);
    EXPECT_TRUE(s->trusted);
    s = shotOmega(shotSummary("b", 0.8, 0.3, "reconstruction", false));
    ASSERT_TRUE(s);
    EXPECT_FALSE(s->trusted);
    // Summaries written before analysis.trusted: only the model fit was ever trusted.
    EXPECT_TRUE(shotOmega(shotSummary("c", 1.2, 0.01, "model-fit", nullptr))->trusted);
    EXPECT_FALSE(shotOmega(shotSummary("d", 0.8, 0.3, "reconstruction", nullptr))->trusted);
    // No Ω at all (method none: null), or no analysis: nothing to combine.
    Json none = shotSummary("e", 0, 0, "none", false);
    none["analysis"]["omega_deg_per_ps"] = nullptr;
    EXPECT_FALSE(shotOmega(none));
    EXPECT_FALSE(shotOmega(Json{{"shot_id", "f"}}));
    // A stderr reported as null (unknown) is NaN.
    Json unknown = shotSummary("g", 0.8, 0, "reconstruction", false);
    unknown["analysis"]["omega_stderr_deg_per_ps"] = nullptr;
    EXPECT_TRUE(std::isnan(shotOmega(unknown)->omegaStderrDegPerPs));
}

TEST(SweepPoints, APointStandsOnItsTrustedShots) {
    PointRecord p;
    combinePoint({{"a", 1.00, 0.01, true}, {"b", 0.60, 0.40, false}, {"c", 1.02, 0.01, true}}, p);
    EXPECT_TRUE(p.trusted);
    EXPECT_EQ(p.untrustedShotIds, std::vector<std::string>{"b"});
    // Equal σ: the plain mean of the two; the scatter (0.01 / √2 · √2 = 0.01) beats the
    // propagated 0.01 / √2.
    EXPECT_NEAR(p.omegaDegPerPs, 1.01, 1e-12);
    EXPECT_NEAR(p.omegaStderrDegPerPs, 0.01, 1e-12);

    // With none trusted the point keeps all its shots' Ω for the plot, and is untrusted.
    PointRecord q;
    combinePoint({{"d", 0.60, 0.40, false}, {"e", 0.70, 0.40, false}}, q);
    EXPECT_FALSE(q.trusted);
    EXPECT_EQ(q.untrustedShotIds, (std::vector<std::string>{"d", "e"}));
    EXPECT_NEAR(q.omegaDegPerPs, 0.65, 1e-12);
}

// Five points on Ω = slope·(δt − t0), one of them measured only by an untrusted (biased) shot,
// one with a biased shot beside a trusted one, one failed: the line is the others' and the
// fit's JSON names what it left out.
TEST(SweepPoints, TheFitLeavesOutUntrustedPointsAndSaysWhich) {
    const double slope = 0.0414, t0 = 5;
    SweepRecord r;
    r.source = {{"l1", 1}, {"l2", -1}, {"tau_ps", 40}, {"tau0_fs", 48}};
    const std::vector<double> delays = {-60, -30, 0, 30, 60, 90};
    for (std::size_t i = 0; i < delays.size(); ++i) {
        PointRecord p;
        p.index = i;
        p.delayFs = delays[i];
        const double line = slope * (delays[i] - t0);
        std::string id = "s";
        id += std::to_string(i);
        if (i == 1) {
            combinePoint({{id, 0.5 * line, 0.6 * std::abs(line), false}}, p);
        } else if (i == 3) {
            std::string a = id, b = id;
            a += "a";
            b += "b";
            combinePoint({{a, line + 0.002, 0.004, true}, {b, 2 * line, 0.5, false}}, p);
        } else if (i == 5) {
            p.status = "failed";
        } else {
            combinePoint({{id, line - 0.001 * static_cast<double>(i % 2), 0.004, true}}, p);
        }
        r.points.push_back(p);
    }
    std::vector<std::size_t> indices;
    const core::SweepFitInput in = fitInput(r, core::LightSpringSource{}, indices);
    EXPECT_EQ(indices, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
    ASSERT_EQ(in.points.size(), 5u);
    EXPECT_FALSE(in.points[1].trusted);
    EXPECT_TRUE(in.points[3].trusted);
    auto fit = core::fitSweep(in);
    ASSERT_TRUE(fit) << fit.error().describe();
    EXPECT_EQ(fit->points, 4u);
    EXPECT_EQ(fit->leftOut, std::vector<std::size_t>{1});
    // The biased point (Ω half the line's) would have pulled the slope by far more than this.
    EXPECT_NEAR(fit->slopeDegPerPsPerFs, slope, 3 * fit->slopeStderr + 1e-4);
    EXPECT_NEAR(fit->timeZeroFs, t0, 3 * fit->timeZeroStderrFs + 0.1);

    const Json j = fitJson(*fit, r, indices);
    EXPECT_EQ(j["points"], 4);
    EXPECT_EQ(j["delays_fs"], Json({-60, -30, 0, 30, 60}));
    ASSERT_EQ(j["left_out"].size(), 2u);
    EXPECT_EQ(j["left_out"][0],
              Json({{"point", 1}, {"delay_fs", -30}, {"shot_ids", {"s1"}}, {"whole_point", true}}));
    EXPECT_EQ(j["left_out"][1],
              Json({{"point", 3}, {"delay_fs", 30}, {"shot_ids", {"s3b"}}, {"whole_point", false}}));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon::sweep
