#pragma once
// A cupd on the in-process simulated lab for the shot tests: started, connected, and waited
// for until its start-up calibration (dark, PSF, mask) has finished.

#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include <cup/client/rpc_client.h>

#include "daemon_process.h"

namespace cup::test {

using client::Json;
using client::RpcClient;
using std::chrono::milliseconds;

// Polls system.status until no job runs (bounded): the condition a test waits for, not a
// fixed delay.
inline bool waitIdle(RpcClient& client, milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
        auto status = client.call("system.status");
        if (status && (*status)["job"].is_null()) return true;
        std::this_thread::sleep_for(milliseconds(50));
    }
    return false;
}

// The next event of `topic`, skipping others (bounded).
inline Json nextEventOf(RpcClient& client, const std::string& topic, milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
        auto left = std::chrono::duration_cast<milliseconds>(deadline - std::chrono::steady_clock::now());
        auto event = client.nextEvent(left);
        if (!event) return Json();
        if ((*event)["params"]["topic"] == topic) return (*event)["params"];
    }
    return Json();
}

inline std::string configSkipReason() {
    if (const char* why = std::getenv("CUP_NETNS_UNAVAILABLE")) {
        return std::string("the simulated lab's camera needs a network namespace of its own: ") + why;
    }
    return {};
}

class LabDaemonTest : public ::testing::Test {
protected:
    explicit LabDaemonTest(Json overrides = Json::object(), bool calibrate = true)
        : daemon_(merged(std::move(overrides), calibrate)) {}

    void SetUp() override {
        if (auto why = configSkipReason(); !why.empty()) GTEST_SKIP() << why;
        ASSERT_TRUE(daemon_.start(milliseconds(60000))) << daemon_.output();
        auto c = RpcClient::connectTcp("127.0.0.1", daemon_.port());
        ASSERT_TRUE(c) << c.error().message;
        client_ = std::move(*c);
        ASSERT_TRUE(waitIdle(client_, milliseconds(180000))) << daemon_.output();
    }

    RpcClient connect() {
        auto c = RpcClient::connectTcp("127.0.0.1", daemon_.port());
        EXPECT_TRUE(c) << (c ? "" : c.error().message);
        return c ? std::move(*c) : RpcClient();
    }

    // Not merge_patch: a null in `overrides` (a key to remove) must reach DaemonProcess,
    // whose own merge_patch removes it from the default config.
    static Json merged(Json overrides, bool calibrate) {
        if (!overrides["sim"].contains("calibrate_at_start")) {
            overrides["sim"]["calibrate_at_start"] = calibrate;
        }
        return overrides;
    }

    DaemonProcess daemon_;
    RpcClient client_;
};

}  // namespace cup::test
