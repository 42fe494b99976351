// limits.* are range-checked when the config is read: a typo must neither switch a limit off
// nor be clamped silently.
#include <cup/daemon/config.h>
#include <gtest/gtest.h>

namespace cup::daemon {
namespace {
namespace CUP_TEST_FILE_SCOPE {

Expected<DaemonConfig> withLimits(const std::string& limits) {
    return parseConfig(R"({"limits": )" + limits + "}", "test");
}

std::string fieldOf(const Error& e) {
    auto it = e.data.find("field");
    return it == e.data.end() ? std::string() : cup::toString(it->second);
}

TEST(ConfigLimits, ValuesInRangeAreTaken) {
    auto c = withLimits(R"({"max_batch": 7, "max_subscriptions": 3, "job_history_bytes": 4096,
                            "heartbeat_ms": 100, "max_iterations": 500})");
    ASSERT_TRUE(c) << c.error().describe();
    EXPECT_EQ(c->maxBatch, 7u);
    EXPECT_EQ(c->maxSubscriptions, 3u);
    EXPECT_EQ(c->jobHistoryBytes, 4096u);
    EXPECT_EQ(c->heartbeatInterval.count(), 100);
    EXPECT_EQ(c->maxIterations, 500);
    auto defaults = withLimits("{}");
    ASSERT_TRUE(defaults);
    EXPECT_EQ(defaults->maxBatch, 100u);
}

TEST(ConfigLimits, OutOfRangeOrMistypedValuesNameTheKey) {
    for (const char* bad : {R"({"max_batch": 0})", R"({"max_batch": -1})", R"({"max_batch": 1.5})",
                            R"({"max_batch": "100"})", R"({"max_batch": 100001})"}) {
        auto c = withLimits(bad);
        ASSERT_FALSE(c) << bad;
        EXPECT_EQ(c.error().code, ErrorCode::kInvalidParams) << bad;
        EXPECT_EQ(fieldOf(c.error()), "limits.max_batch") << bad;
        EXPECT_NE(c.error().message.find("from 1 to 100000"), std::string::npos) << c.error().message;
    }
    // Once clamped to 100 without a word; now refused.
    auto fast = withLimits(R"({"heartbeat_ms": 50})");
    ASSERT_FALSE(fast);
    EXPECT_EQ(fieldOf(fast.error()), "limits.heartbeat_ms");
    auto zeroIterations = withLimits(R"({"max_iterations": 0})");
    ASSERT_FALSE(zeroIterations);
    EXPECT_EQ(fieldOf(zeroIterations.error()), "limits.max_iterations");
    auto typo = withLimits(R"({"max_batches": 5})");
    ASSERT_FALSE(typo);
    EXPECT_EQ(fieldOf(typo.error()), "limits.max_batches");
}

// etalon.spacing_ps: calibrate.sweep's etalon, a property of the lab's (no default in code).
TEST(ConfigEtalon, SpacingIsReadAndCheckedAndAbsentByDefault) {
    auto c = parseConfig(R"({"etalon": {"spacing_ps": 12.5}})", "test");
    ASSERT_TRUE(c) << c.error().describe();
    ASSERT_TRUE(c->etalonSpacingPs);
    EXPECT_EQ(*c->etalonSpacingPs, 12.5);
    auto none = parseConfig("{}", "test");
    ASSERT_TRUE(none);
    EXPECT_FALSE(none->etalonSpacingPs);
    auto embedded = embeddedConfig();
    ASSERT_TRUE(embedded) << embedded.error().describe();
    EXPECT_TRUE(embedded->etalonSpacingPs) << "config/sim.json names the simulated lab's etalon";
    for (const char* bad : {R"({"etalon": {"spacing_ps": 0}})", R"({"etalon": {"spacing_ps": "12"}})",
                            R"({"etalon": {"spacing_ps": 2000}})"}) {
        auto b = parseConfig(bad, "test");
        ASSERT_FALSE(b) << bad;
        EXPECT_EQ(fieldOf(b.error()), "etalon.spacing_ps") << bad;
    }
    auto typo = parseConfig(R"({"etalon": {"spacing": 12}})", "test");
    ASSERT_FALSE(typo);
    EXPECT_EQ(fieldOf(typo.error()), "etalon.spacing");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::daemon
