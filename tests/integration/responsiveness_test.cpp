// The io thread never waits for an instrument, the disk or a drawing (issue 16, section 3): with
// the camera hung and with a long calibration running, an observer's pipelined reads are all
// answered, and another client's events keep flowing.
#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <string>

#include <cup/client/rpc_client.h>

#include "daemon_process.h"
#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Clock = std::chrono::steady_clock;

class Responsiveness : public LabDaemonTest {
protected:
    // 127.0.0.1 is trusted (the test's operator connection); a peer on 127.0.0.9 is an
    // observer that never logs in.
    Responsiveness()
        : LabDaemonTest(Json{{"access", {{"trusted", {"127.0.0.1/32"}}}}, {"limits", {{"heartbeat_ms", 100}}}},
                        /*calibrate=*/false) {}

    RpcClient observer() {
        auto c = RpcClient::connectTcp("127.0.0.1", daemon_.port(), milliseconds(5000), "127.0.0.9");
        EXPECT_TRUE(c) << (c ? "" : c.error().message);
        return c ? std::move(*c) : RpcClient();
    }

    // Sends `count` copies of each request in one write and collects every answer, bounded.
    // Returns how many came back (by id) before `deadline`.
    static std::size_t pipelined(RpcClient& client, const std::vector<Json>& requests, int count,
                                 Clock::time_point deadline) {
        std::string lines;
        int id = 0;
        for (int k = 0; k < count; ++k) {
            for (const auto& r : requests) {
                Json call = r;
                call["jsonrpc"] = "2.0";
                call["id"] = ++id;
                lines += call.dump() + "\n";
            }
        }
        if (!client.sendRaw(lines)) return 0;
        std::set<int> answered;
        while (answered.size() < static_cast<std::size_t>(id) && Clock::now() < deadline) {
            auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
            auto line = client.readLine(std::max(left, milliseconds(1)));
            if (!line) break;
            Json reply = Json::parse(*line, nullptr, false);
            if (reply.is_discarded() || !reply.contains("id") || !reply["id"].is_number_integer()) continue;
            answered.insert(reply["id"].get<int>());
        }
        return answered.size();
    }

    std::string someShotId() {
        auto shot = client_.call("shot.acquire", {{"delay_fs", 20}, {"reconstruct", false}, {"analyze", false}},
                                 milliseconds(120000));
        EXPECT_TRUE(shot) << (shot ? "" : shot.error().message);
        return shot ? (*shot)["shot_id"].get<std::string>() : std::string();
    }

    std::vector<Json> reads(const std::string& shotId) {
        return {{{"method", "devices.get"}, {"params", {{"name", "camera"}}}},
                {{"method", "stage.get"}},
                {{"method", "camera.get"}},
                {{"method", "shot.data"}, {"params", {{"shot_id", shotId}, {"item", "raw"}}}},
                {{"method", "sweep.list"}},
                {{"method", "system.status"}}};
    }
};

// `Slow`: Release only. Under ASan the 600 reads themselves take longer than the 10 s hang
// (532 of 600 in 9 s, measured), which says nothing about waiting.
TEST_F(Responsiveness, SlowReadsAreAnsweredWhileTheCameraHangs) {
    const std::string shotId = someShotId();
    ASSERT_FALSE(shotId.empty());
    auto obs = observer();
    // A first read of each instrument, so that there is a last value to answer with.
    ASSERT_TRUE(obs.call("devices.get", {{"name", "camera"}}));
    ASSERT_TRUE(obs.call("camera.get"));
    auto subscriber = connect();
    ASSERT_TRUE(subscriber.call("events.subscribe", {{"topics", {"heartbeat"}}}));

    // Every camera frame now takes 10 s; a shot is started that waits on one.
    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "camera"}, {"fault", "latency_ms"}, {"value", 10000}}));
    const auto hungAt = Clock::now();
    auto waiting = connect();
    ASSERT_TRUE(waiting.sendRaw(R"({"jsonrpc":"2.0","method":"shot.acquire","params":{"reconstruct":false,"analyze":false},"id":1})"
                                "\n"));
    auto asking = observer();  // a read that itself hangs on the camera
    ASSERT_TRUE(asking.sendRaw(R"({"jsonrpc":"2.0","method":"devices.get","params":{"name":"camera"},"id":1})"
                               "\n"));

    const auto requests = reads(shotId);
    const int copies = 100;
    const std::size_t answered = pipelined(obs, requests, copies, hungAt + std::chrono::seconds(9));
    EXPECT_EQ(answered, requests.size() * copies) << daemon_.output();
    EXPECT_LT(Clock::now() - hungAt, std::chrono::seconds(10)) << "answered only once the hang ended";
    // Heartbeats (every 100 ms) reached the subscriber meanwhile.
    int heartbeats = 0;
    while (heartbeats < 3 && Clock::now() < hungAt + std::chrono::seconds(9)) {
        if (nextEventOf(subscriber, "heartbeat", milliseconds(1000)).is_null()) break;
        ++heartbeats;
    }
    EXPECT_GE(heartbeats, 3);
    ASSERT_TRUE(client_.call("sim.clear_faults"));
}

// `Slow` too: 600 reads beside a 1024-frame calibration, Release only.
TEST_F(Responsiveness, SlowReadsAreAnsweredDuringALongCalibration) {
    const std::string shotId = someShotId();
    ASSERT_FALSE(shotId.empty());
    auto obs = observer();
    ASSERT_TRUE(obs.call("devices.get", {{"name", "camera"}}));
    // 1024 dark frames: the camera is busy for the whole calibration.
    ASSERT_TRUE(client_.call("calibrate.dark", {{"frames", 1024}, {"wait", false}}));
    const auto started = Clock::now();
    const auto requests = reads(shotId);
    const std::size_t answered = pipelined(obs, requests, 100, started + std::chrono::seconds(60));
    EXPECT_EQ(answered, requests.size() * 100) << daemon_.output();
    auto status = client_.call("system.status");
    ASSERT_TRUE(status);
    if (auto current = (*status)["job"]; !current.is_null()) {
        ASSERT_TRUE(client_.call("jobs.cancel", {{"job_id", current["job_id"]}}));
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
