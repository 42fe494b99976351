// JSON-RPC 2.0 as cupd speaks it, over a real socket.
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include <cup/client/rpc_client.h>

#include "daemon_process.h"
#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using client::Json;
using client::RpcClient;
using std::chrono::milliseconds;

class Protocol : public ::testing::Test {
protected:
    void SetUp() override {
        ASSERT_TRUE(daemon_.start()) << daemon_.output();
        auto c = RpcClient::connectTcp("127.0.0.1", daemon_.port());
        ASSERT_TRUE(c) << c.error().message;
        client_ = std::move(*c);
    }
    Json raw(const std::string& line) {
        auto r = client_.exchangeRaw(line, milliseconds(5000));
        EXPECT_TRUE(r) << (r ? "" : r.error().message);
        return r ? Json::parse(*r) : Json();
    }
    DaemonProcess daemon_;
    RpcClient client_;
};

TEST_F(Protocol, SystemInfoDescribesTheDaemon) {
    auto info = client_.call("system.info");
    ASSERT_TRUE(info) << info.error().message;
    EXPECT_EQ((*info)["name"], "cupd");
    EXPECT_EQ((*info)["api_version"], "1");
    EXPECT_EQ((*info)["data_dir"], daemon_.dataDir());
    EXPECT_TRUE((*info)["sim"].get<bool>());
    EXPECT_GE((*info)["uptime_s"].get<double>(), 0.0);
}

TEST_F(Protocol, StandardErrorsCarryCodeAndData) {
    Json parseError = raw(R"({"jsonrpc":"2.0","method":"foobar,"params":"bar","baz])");
    EXPECT_EQ(parseError["error"]["code"], -32700);
    EXPECT_TRUE(parseError["id"].is_null());

    Json invalid = raw(R"({"jsonrpc":"2.0","method":1,"params":"bar","id":3})");
    EXPECT_EQ(invalid["error"]["code"], -32600);
    EXPECT_EQ(invalid["id"], 3);

    Json unknown = raw(R"({"jsonrpc":"2.0","method":"no.such","id":"a"})");
    EXPECT_EQ(unknown["error"]["code"], -32601);
    EXPECT_EQ(unknown["id"], "a");

    Json badParams =
        raw(R"({"jsonrpc":"2.0","method":"model.theory","params":{"l1":1,"l2":-1,"delay_fs":"x"},"id":4})");
    EXPECT_EQ(badParams["error"]["code"], -32602);
    EXPECT_EQ(badParams["error"]["data"]["field"], "delay_fs");
    EXPECT_TRUE(badParams["error"]["data"].contains("expected"));
    EXPECT_TRUE(badParams["error"]["data"].contains("got"));

    Json missing = raw(R"({"jsonrpc":"2.0","method":"model.theory","params":{"l1":1},"id":5})");
    EXPECT_EQ(missing["error"]["code"], -32602);
    EXPECT_EQ(missing["error"]["data"]["field"], "l2");
}

TEST_F(Protocol, BatchesNotificationsAndPipelining) {
    Json batch = raw(R"([{"jsonrpc":"2.0","method":"system.status","id":1},)"
                     R"({"jsonrpc":"2.0","method":"system.status"},)"
                     R"({"jsonrpc":"2.0","method":"nope","id":2},1])");
    ASSERT_TRUE(batch.is_array());
    ASSERT_EQ(batch.size(), 3u);  // the notification gets no answer
    EXPECT_EQ(batch[0]["id"], 1);
    EXPECT_EQ(batch[1]["error"]["code"], -32601);
    EXPECT_EQ(batch[2]["error"]["code"], -32600);

    // A batch of notifications only: nothing comes back, so the next reply is the next call's.
    ASSERT_TRUE(client_.sendRaw(R"([{"jsonrpc":"2.0","method":"system.status"}])"
                                "\n"));
    // Pipelining: three requests in one write, answered in order with their ids.
    ASSERT_TRUE(client_.sendRaw(
        R"({"jsonrpc":"2.0","method":"model.theory","params":{"l1":1,"l2":-1,"delay_fs":30},"id":"x"})"
        "\n"
        R"({"jsonrpc":"2.0","method":"model.theory","params":[2,-2,-40],"id":2.5})"
        "\n"
        R"({"jsonrpc":"2.0","method":"system.info","id":null})"
        "\n"));
    std::vector<Json> replies;
    for (int k = 0; k < 3; ++k) {
        auto line = client_.readLine(milliseconds(5000));
        ASSERT_TRUE(line);
        replies.push_back(Json::parse(*line));
    }
    EXPECT_EQ(replies[0]["id"], "x");
    EXPECT_NEAR(replies[0]["result"]["omega_deg_per_ps"].get<double>(), 1.2411, 1e-4);
    EXPECT_EQ(replies[1]["id"], 2.5);
    EXPECT_NEAR(replies[1]["result"]["omega_deg_per_ps"].get<double>(), -0.8274, 1e-4);
    EXPECT_TRUE(replies[2]["id"].is_null());
    EXPECT_EQ(replies[2]["result"]["name"], "cupd");
}

TEST_F(Protocol, OversizeLineClosesOnlyThatConnection) {
    // No simulated lab: the fixture's daemon holds this namespace's camera address.
    DaemonProcess small(Json{{"limits", {{"line_bytes", 4096}}}, {"sim", nullptr}});
    ASSERT_TRUE(small.start()) << small.output();
    auto bystander = RpcClient::connectTcp("127.0.0.1", small.port());
    auto offender = RpcClient::connectTcp("127.0.0.1", small.port());
    ASSERT_TRUE(bystander && offender);
    ASSERT_TRUE(offender->sendRaw(std::string(10000, ' ') + "x"));
    auto reply = offender->readLine(milliseconds(5000));
    ASSERT_TRUE(reply);
    EXPECT_EQ(Json::parse(*reply)["error"]["code"], -32600);
    auto after = offender->readLine(milliseconds(5000));
    EXPECT_FALSE(after);  // closed
    auto still = bystander->call("system.status");
    EXPECT_TRUE(still) << "the daemon must keep serving everyone else";
}

TEST_F(Protocol, DiscoverMatchesTheMethodTableAndTheMetaSchema) {
    auto doc = client_.call("rpc.discover");
    auto methods = client_.call("system.methods");
    ASSERT_TRUE(doc && methods);
    std::set<std::string> described, listed;
    for (const auto& m : (*doc)["methods"]) described.insert(m["name"].get<std::string>());
    for (const auto& m : *methods) listed.insert(m["name"].get<std::string>());
    EXPECT_EQ(described, listed);
    for (const char* name : {"system.info", "system.status", "rpc.discover", "system.methods",
                             "auth.login", "lock.acquire", "events.subscribe", "model.theory"}) {
        EXPECT_EQ(described.count(name), 1u) << name;
    }
    if (!haveShared("data/openrpc/schema.json")) GTEST_SKIP() << "no ../shared OpenRPC schema";
    TempDir dir;
    const std::string path = dir.path() + "/doc.json";
    std::ofstream(path) << doc->dump();
    auto r = runCommand(
        "/usr/bin/python3 -c \"import json,sys; from jsonschema import Draft7Validator as V; "
        "V(json.load(open(sys.argv[1]))).validate(json.load(open(sys.argv[2]))); print('valid')\" " +
            sharedDir() + "/data/openrpc/schema.json " + path,
        true);
    EXPECT_NE(r.output.find("valid"), std::string::npos) << r.output;
}

TEST_F(Protocol, ShutdownFromTheUnixSocketExitsZero) {
    TempDir dir;
    const std::string socketPath = dir.path() + "/cupd.sock";
    // Unix-socket peers are operators unless the config makes them admin (limits_test.cpp).
    DaemonProcess d(Json{{"sim", nullptr}, {"access", {{"unix_role", "admin"}}}},
                    {"--unix", socketPath});
    ASSERT_TRUE(d.start()) << d.output();
    auto tcp = RpcClient::connectTcp("127.0.0.1", d.port());
    ASSERT_TRUE(tcp);
    auto denied = tcp->call("system.shutdown");
    ASSERT_FALSE(denied);
    EXPECT_EQ(denied.error().code, ErrorCode::kUnauthorized);
    auto local = RpcClient::connectUnix(socketPath);
    ASSERT_TRUE(local) << local.error().message;
    auto bye = local->call("system.shutdown");
    ASSERT_TRUE(bye) << bye.error().message;
    EXPECT_EQ(d.waitExit(milliseconds(10000)), 0) << d.output();
}

TEST_F(Protocol, SigtermStopsCleanly) {
    EXPECT_EQ(daemon_.stop(), 0) << daemon_.output();
}

TEST_F(Protocol, EventsSubscribeReturnsTopicsAndASnapshot) {
    auto sub = client_.call("events.subscribe", Json{{"topics", {"shot.done", "log"}}});
    ASSERT_TRUE(sub);
    EXPECT_EQ((*sub)["topics"], Json::parse(R"(["log","shot.done"])"));
    EXPECT_EQ((*sub)["snapshot"]["state"], "idle");
    auto unsub = client_.call("events.unsubscribe", Json{{"topics", {"log"}}});
    ASSERT_TRUE(unsub);
    EXPECT_EQ((*unsub)["topics"], Json::parse(R"(["shot.done"])"));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
