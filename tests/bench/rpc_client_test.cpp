// RpcClient against a broken server (FakeCupd's raw bytes): a line that never ends, one too
// deep to build, lines that are not JSON or not UTF-8. The client must give a clear error or
// skip the line, never grow without bound, crash, or hang past its deadline.
#include <chrono>
#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cup/client/rpc_client.h>

#include "fake_cupd.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using client::RpcClient;
using Json = nlohmann::json;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

std::string nested(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

std::string rawEvent(const std::string& topic, const std::string& dataJson) {
    return R"({"jsonrpc":"2.0","method":"event","params":{"topic":")" + topic +
           R"(","seq":1,"time":"t","data":)" + dataJson + "}}\n";
}

RpcClient connect(const FakeCupd& server, std::size_t lineLimit = client::kDefaultLineLimit) {
    auto c = RpcClient::connectTcp("127.0.0.1", server.port(), milliseconds(5000), {}, lineLimit);
    EXPECT_TRUE(c) << (c ? "" : c.error().message);
    return std::move(*c);
}

TEST(RpcClientBrokenServer, ALineOverTheLimitEndsTheConnectionWithAClearError) {
    FakeCupd server;
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.rawBefore = {std::string(3u << 20, 'x')};  // 3 MiB and no newline, ever
        r.answer = false;
        return r;
    });
    RpcClient c = connect(server, 1u << 20);
    EXPECT_EQ(c.lineLimit(), 1u << 20);
    const auto start = Clock::now();
    auto r = c.call("system.status", Json::object(), milliseconds(20000));
    EXPECT_LT(Clock::now() - start, std::chrono::seconds(10));  // not the call's deadline
    ASSERT_FALSE(r);
    EXPECT_TRUE(client::isTransportError(r.error()));
    EXPECT_EQ(std::get<std::string>(r.error().data.at("transport")), "protocol");
    EXPECT_EQ(r.error().code, ErrorCode::kDeviceUnavailable);
    EXPECT_NE(r.error().message.find("longer than 1048576 bytes"), std::string::npos)
        << r.error().message;
    EXPECT_FALSE(c.connected());
    auto again = c.call("system.status", Json::object(), milliseconds(1000));
    ASSERT_FALSE(again);
    EXPECT_TRUE(client::isTransportError(again.error()));
}

TEST(RpcClientBrokenServer, TheDefaultLimitTakesAWholeCube) {
    // shot.data of a 32-frame 256x256 float32 cube: 8 MiB of .npy, 11.2 MB of base64.
    const std::string base64(((32u * 256 * 256 * 4 + 128) + 2) / 3 * 4, 'A');
    FakeCupd server;
    server.onResult("shot.data", {{"shape", {32, 256, 256}},
                                  {"dtype", "float32"},
                                  {"encoding", "base64"},
                                  {"data", base64}});
    RpcClient c = connect(server);
    EXPECT_EQ(c.lineLimit(), client::kDefaultLineLimit);
    auto r = c.call("shot.data", Json{{"shot_id", "s"}, {"item", "cube"}}, milliseconds(20000));
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ((*r)["data"].get_ref<const std::string&>().size(), base64.size());
}

TEST(RpcClientBrokenServer, AReplyNestedTooDeeplyIsAnErrorNotACrash) {
    FakeCupd server;
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.rawAnswer = R"({"jsonrpc":"2.0","id":$ID,"result":)" + nested(100000) + "}\n";
        return r;
    });
    server.onResult("system.info", {{"version", "0.1.0"}});
    RpcClient c = connect(server);
    auto r = c.call("system.status", Json::object(), milliseconds(10000));
    ASSERT_FALSE(r);
    EXPECT_EQ(std::get<std::string>(r.error().data.at("transport")), "protocol");
    EXPECT_NE(r.error().message.find("nested deeper than 64 levels"), std::string::npos)
        << r.error().message;
    // The line was read whole: the connection goes on.
    EXPECT_TRUE(c.connected());
    auto info = c.call("system.info", Json::object(), milliseconds(5000));
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_EQ(*info, Json({{"version", "0.1.0"}}));
}

TEST(RpcClientBrokenServer, NestingUpToTheLimitIsRead) {
    FakeCupd server;
    // 64 levels in all: the reply object, then 63 arrays.
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.rawAnswer = R"({"jsonrpc":"2.0","id":$ID,"result":)" + nested(63) + "}\n";
        return r;
    });
    RpcClient c = connect(server);
    auto r = c.call("system.status", Json::object(), milliseconds(5000));
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->dump(), nested(63));
    // Brackets inside strings are text, not nesting.
    server.onResult("system.info", {{"text", std::string(1000, '[')}});
    auto text = c.call("system.info", Json::object(), milliseconds(5000));
    ASSERT_TRUE(text) << text.error().message;
}

TEST(RpcClientBrokenServer, BadLinesAreSkippedAndTheNextEventArrives) {
    FakeCupd server;
    server.on("events.subscribe", [](const Json&) {
        FakeCupd::Reply r;
        r.rawBefore = {
            rawEvent("deep", nested(100000)),
            "\xff\xfe{\"jsonrpc\":\"2.0\"}\n",  // not UTF-8
            "{\"jsonrpc\":\"2.0\",\"method\":\"event\",\"params\":{\"topic\":\"x\xc3\"}}\n",
            "not json at all\n",
            "[1,2,3]\n",
            rawEvent("good", R"({"k":1})")};
        r.result = {{"topics", {"*"}}};
        return r;
    });
    RpcClient c = connect(server);
    std::vector<Json> seen;
    auto r = c.call("events.subscribe", Json{{"topics", {"*"}}}, milliseconds(10000),
                    [&](const Json& event) { seen.push_back(event); });
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0]["params"]["topic"], "good");
    EXPECT_EQ(c.unreadableLines(), 5u);

    // The same for nextEvent(): the deep event is skipped, the next one delivered.
    server.on("events.unsubscribe", [](const Json&) {
        FakeCupd::Reply reply;
        reply.result = Json::object();
        reply.rawBefore = {rawEvent("deep", nested(100000)), rawEvent("after", "{}")};
        return reply;
    });
    ASSERT_TRUE(c.call("events.unsubscribe", Json::object(), milliseconds(5000)));
    auto event = c.nextEvent(milliseconds(5000));
    ASSERT_TRUE(event) << event.error().message;
    EXPECT_EQ((*event)["params"]["topic"], "after");
}

TEST(RpcClientBrokenServer, SilenceAfterGarbageSaysWhatCame) {
    FakeCupd server;
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.rawBefore = {"garbage\n", "{\"id\": 1, \"result\": \xff}\n"};
        r.answer = false;
        return r;
    });
    RpcClient c = connect(server);
    auto r = c.call("system.status", Json::object(), milliseconds(300));
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
    EXPECT_NE(r.error().message.find("2 line(s) the client could not read (the last: not JSON)"),
              std::string::npos)
        << r.error().message;
}

// Release only (`Slow`): a 200 MiB line in 64 KiB reads, framing alone (readLine: no JSON).
// Looking for '\n' from the buffer's start again after each read took 3200 reads x 100 MiB on
// average: 18 s for 160 MiB on a 2-core machine; scanned once, well under a second.
TEST(SlowRpcClientBrokenServer, ALongLineIsScannedOnce) {
    const std::string big(200u << 20, 'A');
    FakeCupd server;
    server.on("shot.data", [&big](const Json&) {
        FakeCupd::Reply r;
        r.rawAnswer = big + "\n";
        return r;
    });
    RpcClient c = connect(server);
    ASSERT_TRUE(c.sendRaw("{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"shot.data\"}\n"));
    const auto start = Clock::now();
    auto line = c.readLine(milliseconds(120000));
    const auto took = Clock::now() - start;
    ASSERT_TRUE(line) << line.error().message;
    EXPECT_EQ(line->size(), big.size());
    EXPECT_LT(took, std::chrono::seconds(8))
        << std::chrono::duration_cast<milliseconds>(took).count() << " ms";
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
