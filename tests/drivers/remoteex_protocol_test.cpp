// RemoteEx framing and wording, byte for byte (DEVICES.md).

#include <gtest/gtest.h>

#include <cup/drivers/remoteex_protocol.h>

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

namespace rx = drivers::remoteex;

TEST(RemoteExProtocol, FormatsCommandsAsNameParenthesesCarriageReturn) {
    EXPECT_EQ(rx::formatCommand({"DevParamSet", {"Streakcamera", "MCP Gain", "12"}}),
              "DevParamSet(Streakcamera,MCP Gain,12)\r");
    EXPECT_EQ(rx::formatCommand({"AppStart", {}}), "AppStart()\r");
}

TEST(RemoteExProtocol, ParsesCommandsAndRefusesMalformedOnes) {
    auto parsed = rx::parseCommand("DevParamGet(Streakcamera,Time Range)");
    ASSERT_TRUE(parsed);
    EXPECT_EQ(parsed->name, "DevParamGet");
    EXPECT_EQ(parsed->arguments, (std::vector<std::string>{"Streakcamera", "Time Range"}));
    EXPECT_TRUE(rx::parseCommand("Stop()"));
    EXPECT_TRUE(rx::parseCommand("Stop()")->arguments.empty());
    EXPECT_FALSE(rx::parseCommand("DevParamGet"));
    EXPECT_FALSE(rx::parseCommand("DevParamGet(Streakcamera"));
    EXPECT_FALSE(rx::parseCommand("(x)"));
    EXPECT_FALSE(rx::parseCommand("Dev Param(x)"));
    EXPECT_FALSE(rx::parseCommand("A(" + std::string(600, 'x') + ")"));
}

TEST(RemoteExProtocol, FormatsAndParsesReplies) {
    EXPECT_EQ(rx::formatReply({0, "DevParamGet", {"1 ns"}}), "0,DevParamGet,1 ns\r");
    EXPECT_EQ(rx::formatReply({0, "DevParamSet", {}}), "0,DevParamSet\r");
    auto reply = rx::parseReply("10,DevParamSet");
    ASSERT_TRUE(reply);
    EXPECT_EQ(reply->code, 10);
    EXPECT_EQ(reply->name, "DevParamSet");
    EXPECT_TRUE(reply->values.empty());
    reply = rx::parseReply("4,Livemonitor,17,3");
    ASSERT_TRUE(reply);
    EXPECT_TRUE(rx::isAsynchronous(reply->code));
    EXPECT_EQ(reply->values, (std::vector<std::string>{"17", "3"}));
    EXPECT_FALSE(rx::parseReply("garbage"));
    EXPECT_FALSE(rx::parseReply("x,DevParamGet"));
    EXPECT_FALSE(rx::parseReply("0,"));
    EXPECT_TRUE(rx::sameName("devparamget", "DevParamGet"));
}

TEST(RemoteExProtocol, SplitsTheStreamAtCarriageReturns) {
    rx::LineSplitter lines;
    lines.append("RemoteEx Ready\r0,AppSt");
    EXPECT_EQ(lines.next(), "RemoteEx Ready");
    EXPECT_FALSE(lines.next());
    lines.append("art\r\n4,Message,hello\r");
    EXPECT_EQ(lines.next(), "0,AppStart");
    EXPECT_EQ(lines.next(), "4,Message,hello");
    EXPECT_FALSE(lines.next());
}

TEST(RemoteExProtocol, WritesTimeRangesLikeTheUnit) {
    EXPECT_EQ(rx::formatTimeRange(500e-12), "500 ps");
    EXPECT_EQ(rx::formatTimeRange(1e-9), "1 ns");
    EXPECT_EQ(rx::formatTimeRange(2.5e-9), "2.5 ns");
    EXPECT_EQ(rx::formatTimeRange(10e-6), "10 us");
    EXPECT_NEAR(*rx::parseTimeRange("64 ps"), 64e-12, 1e-20);
    EXPECT_NEAR(*rx::parseTimeRange("10 us"), 10e-6, 1e-15);
    EXPECT_NEAR(*rx::parseTimeRange("10 \xC2\xB5s"), 10e-6, 1e-15);
    EXPECT_FALSE(rx::parseTimeRange("fast"));
    EXPECT_FALSE(rx::parseTimeRange("5 parsecs"));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
