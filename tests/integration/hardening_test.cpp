// Requests and replies that once ended cupd (issue 16, section 1), each driven over the real
// socket: after each one the daemon must answer the next call.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <cup/client/rpc_client.h>

#include "daemon_process.h"
#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

namespace fs = std::filesystem;

// The daemon is still there: it answers a call on a fresh connection.
void expectAlive(DaemonProcess& daemon) {
    auto c = RpcClient::connectTcp("127.0.0.1", daemon.port());
    ASSERT_TRUE(c) << c.error().message << "\n" << daemon.output();
    auto status = c->call("system.status");
    ASSERT_TRUE(status) << status.error().message << "\n" << daemon.output();
    EXPECT_TRUE(status->contains("state"));
    EXPECT_TRUE(daemon.running());
}

std::string fieldOf(const Error& e) {
    auto it = e.data.find("field");
    return it == e.data.end() ? std::string() : cup::toString(it->second);
}

class Hardening : public LabDaemonTest {
protected:
    Hardening() : LabDaemonTest(Json::object(), /*calibrate=*/false) {}
};

TEST_F(Hardening, ReconRunOnAShotTakenWithoutReconstructionReconstructsIt) {
    // Before: the stored summary's "reconstruction" is null and value() on it threw on the job
    // thread, which ended the daemon (terminate, type_error.306).
    auto raw = client_.call("shot.acquire", {{"delay_fs", 20}, {"reconstruct", false}, {"analyze", false}},
                            milliseconds(120000));
    ASSERT_TRUE(raw) << raw.error().message;
    EXPECT_TRUE((*raw)["reconstruction"].is_null());
    auto again = client_.call("recon.run", {{"shot_id", (*raw)["shot_id"]}, {"algorithm", "gap-tv"}, {"iterations", 10}},
                              milliseconds(120000));
    ASSERT_TRUE(again) << again.error().message << "\n" << daemon_.output();
    EXPECT_EQ((*again)["shot_id"], (*raw)["shot_id"]);
    ASSERT_TRUE((*again)["reconstruction"].is_object());
    EXPECT_EQ((*again)["reconstruction"]["iterations"], 10);
    // The frame interval came from the lab's time axis: that of a normal shot.
    auto normal = client_.call("shot.acquire", {{"delay_fs", 20}, {"iterations", 5}}, milliseconds(120000));
    ASSERT_TRUE(normal) << normal.error().message;
    EXPECT_EQ((*again)["reconstruction"]["frame_interval_ps"], (*normal)["reconstruction"]["frame_interval_ps"]);
    expectAlive(daemon_);
}

TEST_F(Hardening, AStreakUnitThatAnswersBytesThatAreNotUtf8LeavesEveryReplyValidJson) {
    // The simulated unit's protocol error is line noise: 0xff 0xfe in its reply. Quoted in an
    // error message, such bytes once made the JSON writer throw on the io thread.
    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "streak"}, {"fault", "protocol_error"}}));
    auto reconnect = client_.call("devices.reconnect", {{"name", "streak"}}, milliseconds(60000));
    ASSERT_FALSE(reconnect) << "a unit that answers noise cannot be reconnected: " << reconnect->dump();
    // The unit's line is quoted readably (\xff), and the reply was valid JSON: RpcClient parses
    // every line strictly, so a raw 0xff would have been a transport error, not this one.
    EXPECT_FALSE(client::isTransportError(reconnect.error())) << reconnect.error().message;
    EXPECT_NE(reconnect.error().message.find("\\xff"), std::string::npos) << reconnect.error().message;
    EXPECT_EQ(reconnect.error().message.find('\xff'), std::string::npos) << reconnect.error().message;
    // Every device description, the streak unit's last_error included, goes out as JSON.
    auto devices = client_.call("devices.list");
    ASSERT_TRUE(devices) << devices.error().message << "\n" << daemon_.output();
    auto streak = client_.call("devices.get", {{"name", "streak"}});
    ASSERT_TRUE(streak) << streak.error().message << "\n" << daemon_.output();
    ASSERT_TRUE(client_.call("sim.clear_faults"));
    expectAlive(daemon_);
}

// A sweep record written into the data dir before cupd starts (as a crash, an old version or a
// hand edit leaves one).
void writeSweepRecord(const std::string& dataDir, const std::string& id, Json changes) {
    Json record{{"format", "cupd-sweep-1"},
                {"sweep_id", id},
                {"created", "2026-12-21T10:00:00.000Z"},
                {"updated", "2026-12-21T10:00:00.000Z"},
                {"state", "paused"},
                {"delays_fs", {0, 20, 40}},
                {"shots_per_point", 1},
                {"on_error", "abort"},
                {"retries", 0},
                {"request", Json::object()},
                {"shot_params", {{"iterations", 5}}},
                {"source", Json::object()},
                {"frame_interval_ps", 2.0},
                {"points", Json::array()},
                {"error", nullptr}};
    record.merge_patch(changes);
    fs::create_directories(fs::path(dataDir) / "sweeps");
    std::ofstream(fs::path(dataDir) / "sweeps" / ("sweep-" + id + ".json")) << record.dump(1);
}

class StoredSweeps : public ::testing::Test {
protected:
    void SetUp() override {
        if (auto why = configSkipReason(); !why.empty()) GTEST_SKIP() << why;
        // A fit that is an object without time_zero_fs: const operator[] on it was undefined
        // behaviour (an assertion in a Debug build) in sweep.list.
        writeSweepRecord(daemon_.dataDir(), "20261221-100000-0001", {{"fit", Json::object()}});
        writeSweepRecord(daemon_.dataDir(), "20261221-100000-0002", {{"fit", nullptr}});
        // Shot params a shot cannot take: get<int>() on a string threw on the job thread.
        writeSweepRecord(daemon_.dataDir(), "20261221-100000-0003",
                         {{"shot_params", {{"iterations", "many"}}}});
        writeSweepRecord(daemon_.dataDir(), "20261221-100000-0004", {{"shot_params", "not an object"}});
        ASSERT_TRUE(daemon_.start(milliseconds(60000))) << daemon_.output();
        auto c = RpcClient::connectTcp("127.0.0.1", daemon_.port());
        ASSERT_TRUE(c) << c.error().message;
        client_ = std::move(*c);
    }
    DaemonProcess daemon_;
    RpcClient client_;
};

TEST_F(StoredSweeps, SweepListShowsRecordsWhoseFitIsMissingOrEmpty) {
    auto list = client_.call("sweep.list");
    ASSERT_TRUE(list) << list.error().message << "\n" << daemon_.output();
    ASSERT_EQ(list->size(), 4u) << list->dump();
    for (const auto& entry : *list) EXPECT_TRUE(entry["time_zero_fs"].is_null()) << entry.dump();
    auto one = client_.call("sweep.get", {{"sweep_id", "20261221-100000-0001"}});
    ASSERT_TRUE(one) << one.error().message;
    EXPECT_EQ((*one)["state"], "paused");
    expectAlive(daemon_);
}

TEST_F(StoredSweeps, ResumingARecordWithMistypedShotParamsIsRefusedNamingTheField) {
    auto resumed = client_.call("sweep.resume", {{"sweep_id", "20261221-100000-0003"}});
    ASSERT_FALSE(resumed);
    EXPECT_EQ(resumed.error().code, ErrorCode::kInvalidParams) << resumed.error().message;
    EXPECT_EQ(fieldOf(resumed.error()), "shot_params.iterations") << resumed.error().message;
    EXPECT_NE(resumed.error().message.find("20261221-100000-0003"), std::string::npos);

    auto notObject = client_.call("sweep.resume", {{"sweep_id", "20261221-100000-0004"}});
    ASSERT_FALSE(notObject);
    EXPECT_EQ(notObject.error().code, ErrorCode::kInvalidParams) << notObject.error().message;

    // Nothing moved: the records are still paused, and the daemon takes the next call.
    auto still = client_.call("sweep.get", {{"sweep_id", "20261221-100000-0003"}});
    ASSERT_TRUE(still);
    EXPECT_EQ((*still)["state"], "paused");
    expectAlive(daemon_);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
