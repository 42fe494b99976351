#include <gtest/gtest.h>

#include <cup/proto/jsonrpc.h>

namespace cup::proto {
namespace {
namespace CUP_TEST_FILE_SCOPE {

TEST(JsonRpc, ParsesARequestWithEachIdType) {
    for (const std::string id : {"1", "\"abc\"", "null", "2.5"}) {
        auto m = parseMessage(R"({"jsonrpc":"2.0","method":"system.info","id":)" + id + "}");
        ASSERT_EQ(m.calls.size(), 1u);
        ASSERT_TRUE(m.calls[0].request) << id;
        EXPECT_FALSE(m.calls[0].request->isNotification);
        EXPECT_EQ(m.calls[0].request->id, Json::parse(id));
        EXPECT_EQ(m.calls[0].request->method, "system.info");
    }
}

TEST(JsonRpc, NotificationHasNoId) {
    auto m = parseMessage(R"({"jsonrpc":"2.0","method":"x","params":[1,2]})");
    ASSERT_TRUE(m.calls[0].request);
    EXPECT_TRUE(m.calls[0].request->isNotification);
    EXPECT_EQ(m.calls[0].request->params, Json::parse("[1,2]"));
}

TEST(JsonRpc, ParseErrorIs32700WithNullId) {
    auto m = parseMessage(R"({"jsonrpc":"2.0","method":"foo","params":"bar","baz])");
    ASSERT_TRUE(m.errorResponse);
    EXPECT_EQ((*m.errorResponse)["error"]["code"], -32700);
    EXPECT_TRUE((*m.errorResponse)["id"].is_null());
}

TEST(JsonRpc, InvalidRequestsAre32600NamingTheMember) {
    struct Case {
        std::string text;
        std::string field;
    };
    for (const Case& c : {Case{R"({"jsonrpc":"2.0","method":1,"params":"bar"})", "method"},
                          Case{R"({"jsonrpc":"1.0","method":"a","id":1})", "jsonrpc"},
                          Case{R"({"method":"a","id":1})", "jsonrpc"},
                          Case{R"({"jsonrpc":"2.0","method":"a","id":{"x":1}})", "id"},
                          Case{R"({"jsonrpc":"2.0","method":"a","params":3,"id":1})", "params"},
                          Case{R"(17)", "request"}}) {
        auto m = parseMessage(c.text);
        ASSERT_EQ(m.calls.size(), 1u) << c.text;
        ASSERT_TRUE(m.calls[0].errorResponse) << c.text;
        const Json& e = (*m.calls[0].errorResponse)["error"];
        EXPECT_EQ(e["code"], -32600) << c.text;
        EXPECT_EQ(e["data"]["field"], c.field) << c.text;
    }
    // A valid id is echoed even when the rest is wrong.
    auto m = parseMessage(R"({"jsonrpc":"2.0","method":1,"id":7})");
    EXPECT_EQ((*m.calls[0].errorResponse)["id"], 7);
}

TEST(JsonRpc, BatchesFollowTheSpecExamples) {
    auto empty = parseMessage("[]");
    ASSERT_TRUE(empty.errorResponse);
    EXPECT_EQ((*empty.errorResponse)["error"]["code"], -32600);

    auto junk = parseMessage("[1,2,3]");
    ASSERT_TRUE(junk.isBatch);
    ASSERT_EQ(junk.calls.size(), 3u);
    for (const auto& c : junk.calls) EXPECT_EQ((*c.errorResponse)["error"]["code"], -32600);

    auto mixed = parseMessage(
        R"([{"jsonrpc":"2.0","method":"sum","params":[1,2,4],"id":"1"},)"
        R"({"jsonrpc":"2.0","method":"notify_hello","params":[7]},{"foo":"boo"}])");
    ASSERT_EQ(mixed.calls.size(), 3u);
    EXPECT_TRUE(mixed.calls[0].request);
    EXPECT_TRUE(mixed.calls[1].request->isNotification);
    EXPECT_TRUE(mixed.calls[2].errorResponse);
}

TEST(JsonRpc, ErrorsCarryCodeMessageAndData) {
    const Error e = Error::invalidParams("delay_fs", "a number", std::string("\"x\" (string)"));
    const Json r = makeError(5, e);
    EXPECT_EQ(r["jsonrpc"], "2.0");
    EXPECT_EQ(r["id"], 5);
    EXPECT_EQ(r["error"]["code"], -32602);
    EXPECT_EQ(r["error"]["data"]["field"], "delay_fs");
    EXPECT_EQ(r["error"]["data"]["expected"], "a number");
    EXPECT_EQ(r["error"]["data"]["name"], "invalid_params");
    Error nan{ErrorCode::kInternal, "m", {{"v", std::numeric_limits<double>::quiet_NaN()}}};
    EXPECT_EQ(errorObject(nan)["data"]["v"], "NaN");  // still valid JSON
}

// A request whose params nest `levels` arrays deep.
std::string nestedRequest(std::size_t levels) {
    std::string line = R"({"jsonrpc":"2.0","id":1,"method":"x","params":)";
    line.append(levels, '[');
    line.append(levels, ']');
    line.push_back('}');
    return line;
}

// Found while writing tests/fuzz: every recursive step of nlohmann::json (copy, compare, dump)
// costs stack per level, so a line of nested brackets well inside the 16 MiB limit overflowed the
// io thread.
TEST(JsonRpc, DeepNestingIsRejectedWithoutRecursion) {
    auto m = parseMessage(nestedRequest(1'000'000));
    ASSERT_TRUE(m.errorResponse);
    const Json& e = (*m.errorResponse)["error"];
    EXPECT_EQ(e["code"], -32600);
    EXPECT_EQ(e["data"]["field"], "request");
    EXPECT_NE(e["message"].get<std::string>().find(std::to_string(kMaxNestingDepth)),
              std::string::npos);
    EXPECT_TRUE((*m.errorResponse)["id"].is_null());

    std::string unbalanced = "[";
    unbalanced.append(1'000'000, '{');
    auto invalid = parseMessage(unbalanced);  // not JSON at all: still a parse error
    ASSERT_TRUE(invalid.errorResponse);
    EXPECT_EQ((*invalid.errorResponse)["error"]["code"], -32700);
}

TEST(JsonRpc, NestingUpToTheLimitIsAccepted) {
    // The request object is level 1, so params may hold kMaxNestingDepth − 1 levels.
    const auto levels = static_cast<std::size_t>(kMaxNestingDepth - 1);
    auto accepted = parseMessage(nestedRequest(levels));
    ASSERT_FALSE(accepted.errorResponse);
    ASSERT_TRUE(accepted.calls[0].request);
    auto rejected = parseMessage(nestedRequest(levels + 1));
    ASSERT_TRUE(rejected.errorResponse);
    EXPECT_EQ((*rejected.errorResponse)["error"]["code"], -32600);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::proto
