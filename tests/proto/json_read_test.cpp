// Checked reads of JSON from disk and instruments, and the one writer that never throws.
#include <cup/proto/json_read.h>
#include <cup/proto/jsonrpc.h>
#include <gtest/gtest.h>

namespace cup::proto {
namespace {
namespace CUP_TEST_FILE_SCOPE {

TEST(JsonRead, NullMissingAndMistypedMembersAreAbsentNotThrown) {
    // What a shot taken with reconstruct false stores, and what a hand edit may leave.
    const Json summary = Json::parse(R"({"reconstruction": null, "delay_fs": "20", "file": 3,
                                         "analysis": {"omega_deg_per_ps": 1.5, "petals": 2.5}})");
    EXPECT_TRUE(objectAt(summary, "reconstruction").empty());
    EXPECT_TRUE(objectAt(summary, "reconstruction").is_object());
    EXPECT_FALSE(numberAt(objectAt(summary, "reconstruction"), "frame_interval_ps"));
    EXPECT_FALSE(numberAt(summary, "delay_fs"));
    EXPECT_FALSE(stringAt(summary, "file"));
    EXPECT_EQ(numberAt(objectAt(summary, "analysis"), "omega_deg_per_ps"), 1.5);
    EXPECT_FALSE(integerAt(objectAt(summary, "analysis"), "petals")) << "2.5 is no whole number";
    EXPECT_FALSE(member(Json(), "anything"));
    EXPECT_FALSE(member(Json::array({1, 2}), "0"));
    EXPECT_TRUE(valueAt(summary, "absent").is_null());
    EXPECT_EQ(valueAt(summary, "file"), 3);
    // The same reads with nlohmann's own accessors throw (type_error.306) or are undefined.
    EXPECT_THROW((void)summary["reconstruction"].value("frame_interval_ps", 2.0), Json::type_error);
}

TEST(JsonRead, IntegersAreRangeChecked) {
    const Json j = Json::parse(R"({"a": 5, "b": -1, "c": 1e3, "d": 18446744073709551615, "e": true})");
    EXPECT_EQ(integerAt(j, "a", 1, 10), 5);
    EXPECT_FALSE(integerAt(j, "a", 6, 10));
    EXPECT_FALSE(integerAt(j, "b", 0, 10));
    EXPECT_EQ(integerAt(j, "c", 0, 1000), 1000);
    EXPECT_FALSE(integerAt(j, "d")) << "beyond int64";
    EXPECT_FALSE(integerAt(j, "e"));
    EXPECT_EQ(booleanAt(j, "e"), true);
}

TEST(JsonText, BytesThatAreNotUtf8BecomeReplacementCharacters) {
    // A streak unit's line noise quoted in an error: dump() throws type_error.316 on it.
    const Json reply{{"message", std::string("RemoteEx said \xff\xfe")}};
    EXPECT_THROW((void)reply.dump(), Json::type_error);
    const std::string text = toText(reply);
    const Json back = Json::parse(text);  // valid JSON, valid UTF-8
    EXPECT_EQ(back["message"], "RemoteEx said \xEF\xBF\xBD\xEF\xBF\xBD");
    EXPECT_EQ(toText(Json{{"a", 1}}), R"({"a":1})");
    EXPECT_EQ(toText(Json{{"a", 1}}, 1), "{\n \"a\": 1\n}");
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::proto
