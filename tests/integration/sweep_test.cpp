// Delay sweeps through the real cupd on the simulated lab (API.md "sweeps"): points on disk
// before their events, the state machine over the socket, pause/stop/abort, a SIGKILL and
// resume, the on_error policies against injected device faults, the up-front checks, and (slow)
// the time-zero accuracy target of issue 6.
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <cup/core/lightspring.h>
#include <cup/core/units.h>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Clock = std::chrono::steady_clock;

// Shots that only expose and save: the tests of the sweep machinery need no Ω.
const Json kQuick{{"reconstruct", false}, {"analyze", false}};
// Shots whose reconstruction runs long enough (≈ 2 s here, 15 ms an iteration) to be caught in
// the middle by a poll every 20 ms; a cancel ends it within one iteration.
// timeout_s is a deadline inside the solver: under ASan 150 iterations can pass the default
// 120 s, and these shots are long on purpose.
const Json kLong{{"iterations", 150}, {"analyze", false}, {"timeout_s", 3600}};

Json with(Json base, const Json& extra) {
    base.merge_patch(extra);
    return base;
}

double theoryOmega(double delayFs) {
    auto t = core::rotationTheory({1, -1, 40e-12, 48e-15}, units::fsToSeconds(delayFs), 2e-12);
    return t ? units::radPerSecondToDegPerPs(t->omega) : std::nan("");
}

// The file opens as HDF5 and holds its raw frame: a shot file that is whole.
bool h5Opens(const std::string& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // a file that does not open is a result here
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return false;
    const hid_t d = H5Dopen2(f, "/raw", H5P_DEFAULT);
    const bool good = d >= 0;
    if (good) H5Dclose(d);
    H5Fclose(f);
    return good;
}

Json readRecord(const std::string& dataDir, const std::string& id) {
    std::ifstream in(std::filesystem::path(dataDir) / "sweeps" / ("sweep-" + id + ".json"));
    if (!in) return Json();
    Json j = Json::parse(in, nullptr, false);
    return j.is_discarded() ? Json() : j;
}

class SweepTest : public LabDaemonTest {
protected:
    explicit SweepTest(Json overrides = Json::object(), bool calibrate = false)
        : LabDaemonTest(std::move(overrides), calibrate) {}

    void SetUp() override {
        LabDaemonTest::SetUp();
        if (IsSkipped() || HasFatalFailure()) return;
        watcher_ = connect();
        ASSERT_TRUE(watcher_.call("events.subscribe", {{"topics", {"sweep.point", "sweep.state"}}}));
    }

    std::string start(const Json& params) {
        auto r = client_.call("sweep.start", params);
        EXPECT_TRUE(r) << (r ? "" : r.error().describe());
        if (!r) return {};
        job_ = (*r)["job_id"];
        return (*r)["sweep_id"];
    }

    // The next sweep event of this sweep (either topic), bounded.
    Json nextSweepEvent(const std::string& id, milliseconds timeout = milliseconds(300000)) {
        const auto deadline = Clock::now() + timeout;
        while (Clock::now() < deadline) {
            auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
            auto event = watcher_.nextEvent(left);
            if (!event) return Json();
            const Json& p = (*event)["params"];
            if (p["data"].value("sweep_id", "") == id) return p;
        }
        return Json();
    }

    Json waitPoint(const std::string& id, std::size_t index) {
        while (true) {
            Json e = nextSweepEvent(id);
            if (e.is_null()) return e;
            if (e["topic"] == "sweep.point" && e["data"]["index"] == index) return e["data"];
        }
    }

    // The next sweep.state event of this sweep in `state`, skipping the others.
    Json waitState(const std::string& id, const std::string& state) {
        while (true) {
            Json e = nextSweepEvent(id);
            if (e.is_null()) return e;
            if (e["topic"] == "sweep.state" && e["data"]["state"] == state) return e["data"];
        }
    }

    Json waitFinal(const std::string& id) {
        while (true) {
            Json e = nextSweepEvent(id);
            if (e.is_null()) return e;
            if (e["topic"] == "sweep.state" && e["data"]["state"] != "running") return e["data"];
        }
    }

    // Polls the sweep job's progress (bounded) until point `index` is reconstructing; returns
    // that shot's id.
    std::string waitReconstructing(std::size_t index) {
        const auto deadline = Clock::now() + milliseconds(120000);
        while (Clock::now() < deadline) {
            auto job = client_.call("jobs.get", {{"job_id", job_}});
            if (!job) return {};
            const Json& p = (*job)["progress"];
            if (p.is_object() && p.value("stage", "") == "reconstruct" && p.value("point", -1) == static_cast<int>(index)) {
                return p.value("shot_id", "");
            }
            std::this_thread::sleep_for(milliseconds(20));
        }
        return {};
    }

    Json get(const std::string& id) {
        auto r = client_.call("sweep.get", {{"sweep_id", id}});
        EXPECT_TRUE(r) << (r ? "" : r.error().describe());
        return r ? *r : Json();
    }

    RpcClient watcher_;
    std::string job_;
};

class Sweep : public SweepTest {};

// Slow: the longest sweep of the suite (154 s under the sanitizers); the other sweep tests take
// the same paths there.
// Calibrated as a lab is before a sweep: without a dark frame the sensor's offset counts as
// light in the noise model, a shot's χ² can fall below the trust gate's floor, and the line
// would rightly leave that point out.
class CalibratedSweep : public SweepTest {
public:
    CalibratedSweep() : SweepTest(Json::object(), true) {}
};

TEST_F(CalibratedSweep, SlowEveryPointIsOnDiskWhenItsEventArrivesAndTheFitFollows) {
    const std::vector<double> delays{-40, -20, 0, 20, 40};
    const std::string id = start({{"delays_fs", delays}, {"iterations", 10}});
    ASSERT_FALSE(id.empty());
    for (std::size_t k = 0; k < delays.size(); ++k) {
        Json event = waitPoint(id, k);
        ASSERT_FALSE(event.is_null()) << "no sweep.point " << k << "\n" << daemon_.output();
        // What the event says is already in the record on disk, and its shot file is whole.
        const Json record = readRecord(daemon_.dataDir(), id);
        ASSERT_TRUE(record.is_object());
        ASSERT_EQ(record["points"].size(), k + 1);
        EXPECT_EQ(record["points"][k]["shot_ids"], event["point"]["shot_ids"]);
        ASSERT_EQ(event["point"]["files"].size(), 1u);
        EXPECT_TRUE(h5Opens(event["point"]["files"][0])) << event.dump();
        EXPECT_EQ(event["point"]["status"], "ok");
        EXPECT_DOUBLE_EQ(event["point"]["delay_fs"].get<double>(), delays[k]);
        EXPECT_EQ(event["fit"].is_object(), k + 1 >= 3) << "a live fit from the third point on";
    }
    Json final = waitFinal(id);
    EXPECT_EQ(final["state"], "done");
    const Json s = get(id);
    EXPECT_EQ(s["state"], "done");
    EXPECT_EQ(s["done_points"], 5);
    EXPECT_EQ(s["total_points"], 5);
    std::set<std::string> shots;
    for (std::size_t k = 0; k < delays.size(); ++k) {
        const Json& p = s["points"][k];
        EXPECT_NEAR(p["theory_omega_deg_per_ps"].get<double>(), theoryOmega(delays[k]), 1e-9);
        ASSERT_TRUE(p["omega_deg_per_ps"].is_number()) << p.dump();
        EXPECT_NEAR(p["omega_deg_per_ps"].get<double>(), theoryOmega(delays[k]), 0.05 + 0.2 * std::abs(theoryOmega(delays[k])));
        shots.insert(p["shot_ids"][0].get<std::string>());
        auto shot = client_.call("shot.get", {{"shot_id", p["shot_ids"][0]}});
        ASSERT_TRUE(shot);
        EXPECT_DOUBLE_EQ((*shot)["delay_fs"].get<double>(), delays[k]);
    }
    EXPECT_EQ(shots.size(), 5u);
    const Json& fit = s["fit"];
    for (const char* key : {"slope_deg_per_ps_per_fs", "slope_stderr", "time_zero_fs", "time_zero_stderr_fs",
                            "chirp_rad_per_ps2", "chirp_stderr", "tau0_fs_estimate", "tau0_stderr_fs",
                            "residuals_deg_per_ps", "reduced_chi2", "points", "left_out"}) {
        EXPECT_TRUE(fit.contains(key)) << key << " in " << fit.dump();
    }
    std::string untrusted;
    for (const auto& out : fit["left_out"]) {
        for (const auto& shotId : out["shot_ids"]) {
            auto shot = client_.call("shot.get", {{"shot_id", shotId}});
            if (shot) {
                untrusted += '\n';
                untrusted += (*shot)["analysis"].dump();
            }
        }
    }
    EXPECT_EQ(fit["points"], 5) << "every shot of the default world is a trusted fit: " << fit["left_out"]
                                << untrusted;
    EXPECT_EQ(fit["residuals_deg_per_ps"].size(), 5u);
    ASSERT_TRUE(s["plot"].is_string()) << "the Ω-vs-δt picture, drawn when the run ended";
    EXPECT_GT(std::filesystem::file_size(s["plot"].get<std::string>()), 1000u);
    // The theory slope dΩ/dδt for l = (1, −1): the fit is near it even uncalibrated.
    const double slope = theoryOmega(1.0);
    EXPECT_NEAR(fit["slope_deg_per_ps_per_fs"].get<double>(), slope, 0.2 * slope);

    auto list = client_.call("sweep.list", {{"limit", 1}});
    ASSERT_TRUE(list);
    ASSERT_EQ(list->size(), 1u);
    EXPECT_EQ((*list)[0]["sweep_id"], id);
    EXPECT_EQ((*list)[0]["state"], "done");
    // An ended sweep moves no more.
    for (const char* verb : {"sweep.pause", "sweep.resume", "sweep.stop", "sweep.abort"}) {
        auto r = client_.call(verb, {{"sweep_id", id}});
        ASSERT_FALSE(r) << verb;
        EXPECT_EQ(r.error().code, ErrorCode::kInvalidState) << verb;
        EXPECT_EQ(std::get<std::string>(r.error().data.at("state")), "done");
    }
    auto none = client_.call("sweep.get", {{"sweep_id", "no-such-sweep"}});
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
    auto noPause = client_.call("sweep.pause", {{"sweep_id", "no-such-sweep"}});
    ASSERT_FALSE(noPause);
    EXPECT_EQ(noPause.error().code, ErrorCode::kNotFound);
}

TEST_F(Sweep, PauseDuringAPointFreesTheDevicesAndResumeRedoesThatPoint) {
    const std::string id = start(with(kLong, {{"delays_fs", {0, 10}}}));
    ASSERT_FALSE(id.empty());
    const std::string cancelled = waitReconstructing(0);
    ASSERT_FALSE(cancelled.empty()) << daemon_.output();
    auto paused = client_.call("sweep.pause", {{"sweep_id", id}}, milliseconds(60000));
    ASSERT_TRUE(paused) << paused.error().describe();
    EXPECT_EQ((*paused)["state"], "paused");
    EXPECT_EQ((*paused)["done_points"], 0);
    EXPECT_EQ(readRecord(daemon_.dataDir(), id)["state"], "paused");
    auto job = client_.call("jobs.get", {{"job_id", job_}});
    ASSERT_TRUE(job);
    EXPECT_EQ((*job)["state"], "done") << "a pause ends the sweep's job";
    // Paused: the instruments are free, and a second pause is refused naming the state.
    auto shot = client_.call("shot.acquire", kQuick, milliseconds(120000));
    EXPECT_TRUE(shot) << shot.error().describe();
    auto again = client_.call("sweep.pause", {{"sweep_id", id}});
    ASSERT_FALSE(again);
    EXPECT_EQ(again.error().code, ErrorCode::kInvalidState);
    EXPECT_EQ(std::get<std::string>(again.error().data.at("state")), "paused");
    // The cancelled shot was never saved.
    auto lost = client_.call("shot.get", {{"shot_id", cancelled}});
    ASSERT_FALSE(lost);
    EXPECT_EQ(lost.error().code, ErrorCode::kNotFound);

    auto resumed = client_.call("sweep.resume", {{"sweep_id", id}});
    ASSERT_TRUE(resumed) << resumed.error().describe();
    EXPECT_EQ((*resumed)["state"], "running");
    auto twice = client_.call("sweep.resume", {{"sweep_id", id}});
    ASSERT_FALSE(twice);
    EXPECT_EQ(twice.error().code, ErrorCode::kInvalidState);
    EXPECT_EQ(std::get<std::string>(twice.error().data.at("state")), "running");
    ASSERT_FALSE(waitState(id, "paused").is_null());  // the events up to the pause
    EXPECT_EQ(waitFinal(id)["state"], "done");
    const Json s = get(id);
    ASSERT_EQ(s["points"].size(), 2u);
    EXPECT_EQ(s["points"][0]["delay_fs"], 0.0) << "point 0 was redone, not skipped";
    EXPECT_EQ(s["points"][0]["shot_ids"].size(), 1u);
    EXPECT_NE(s["points"][0]["shot_ids"][0], cancelled);
    EXPECT_EQ(s["points"][1]["delay_fs"], 10.0);
}

TEST_F(Sweep, StopFinishesTheCurrentPointAndEndsDone) {
    const std::string id = start(with(kLong, {{"delays_fs", {0, 10, 20}}}));
    ASSERT_FALSE(id.empty());
    const std::string current = waitReconstructing(0);
    ASSERT_FALSE(current.empty());
    auto stopped = client_.call("sweep.stop", {{"sweep_id", id}}, milliseconds(120000));
    ASSERT_TRUE(stopped) << stopped.error().describe();
    EXPECT_EQ((*stopped)["state"], "done");
    ASSERT_EQ((*stopped)["points"].size(), 1u);
    EXPECT_EQ((*stopped)["points"][0]["shot_ids"][0], current) << "the shot in progress was finished";
    EXPECT_EQ((*stopped)["total_points"], 3);
    EXPECT_TRUE(h5Opens((*stopped)["points"][0]["files"][0]));
}

TEST_F(Sweep, AShotDuringASweepIsBusyAndAbortKeepsTheCompletedPoints) {
    const std::string id = start(with(kLong, {{"delays_fs", {0, 10, 20}}}));
    ASSERT_FALSE(id.empty());
    ASSERT_FALSE(waitPoint(id, 0).is_null());
    ASSERT_FALSE(waitReconstructing(1).empty());
    auto other = connect();
    auto shot = other.call("shot.acquire", kQuick);
    ASSERT_FALSE(shot);
    EXPECT_EQ(shot.error().code, ErrorCode::kBusy);
    EXPECT_EQ(std::get<std::string>(shot.error().data.at("job_id")), job_);
    EXPECT_EQ(std::get<std::string>(shot.error().data.at("kind")), "sweep");
    auto second = other.call("sweep.start", {{"delays_fs", {0}}});
    ASSERT_FALSE(second);
    EXPECT_EQ(second.error().code, ErrorCode::kBusy);

    auto aborted = other.call("sweep.abort", {{"sweep_id", id}}, milliseconds(60000));
    ASSERT_TRUE(aborted) << aborted.error().describe();
    EXPECT_EQ((*aborted)["state"], "aborted");
    ASSERT_EQ((*aborted)["points"].size(), 1u);
    EXPECT_TRUE(h5Opens((*aborted)["points"][0]["files"][0]));
    const Json record = readRecord(daemon_.dataDir(), id);
    EXPECT_EQ(record["state"], "aborted");
    EXPECT_EQ(record["points"].size(), 1u);
    auto job = client_.call("jobs.get", {{"job_id", job_}});
    ASSERT_TRUE(job);
    EXPECT_EQ((*job)["state"], "cancelled");
    EXPECT_EQ((*job)["error"]["code"], -32009);
    auto list = client_.call("sweep.list");
    ASSERT_TRUE(list);
    EXPECT_EQ(list->size(), 1u) << "a refused sweep.start leaves no sweep behind";
}

TEST_F(Sweep, SkipRecordsTheFailedPointAndGoesOn) {
    // One stage call fails: exactly the first shot (the stage is its first device call).
    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "stage"}, {"fault", "protocol_error"}, {"count", 1}}));
    const std::string id = start(with(kQuick, {{"delays_fs", {0, 10, 20}}, {"on_error", "skip"}}));
    EXPECT_EQ(waitFinal(id)["state"], "done");
    const Json s = get(id);
    ASSERT_EQ(s["points"].size(), 3u);
    EXPECT_EQ(s["points"][0]["status"], "failed");
    EXPECT_EQ(s["points"][0]["error"]["code"], -32002) << s["points"][0].dump();
    EXPECT_NE(s["points"][0]["error"]["message"].get<std::string>().find("stage"), std::string::npos);
    EXPECT_TRUE(s["points"][0]["shot_ids"].empty());
    EXPECT_EQ(s["points"][1]["status"], "ok");
    EXPECT_EQ(s["points"][2]["status"], "ok");
    EXPECT_EQ(s["ok_points"], 2);
}

// One failed stage call per sweep: a second one would hit the driver's reconnect and leave the
// stage disconnected, which no retry mends (devices.connect does).
TEST_F(Sweep, RetryRedoesAFailedShotAndFailsWhenTheRetriesRunOut) {
    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "stage"}, {"fault", "protocol_error"}, {"count", 1}}));
    const std::string id = start(with(kQuick, {{"delays_fs", {0, 10}}, {"on_error", "retry"}}));
    EXPECT_EQ(waitFinal(id)["state"], "done") << get(id).dump();
    Json s = get(id);
    ASSERT_EQ(s["points"].size(), 2u);
    EXPECT_EQ(s["points"][0]["status"], "ok");
    EXPECT_EQ(s["points"][0]["attempts"], 2) << "one failure, then the first of the default 2 retries";
    EXPECT_EQ(s["points"][0]["shot_ids"].size(), 1u);
    EXPECT_EQ(s["points"][0]["error"]["code"], -32002) << "the failure it came through is kept";
    EXPECT_EQ(s["points"][1]["attempts"], 1);

    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "stage"}, {"fault", "protocol_error"}, {"count", 1}}));
    const std::string none = start(with(kQuick, {{"delays_fs", {0, 10}}, {"on_error", "retry"}, {"retries", 0}}));
    Json final = waitFinal(none);
    EXPECT_EQ(final["state"], "failed");
    EXPECT_EQ(final["error"]["code"], -32002) << final.dump();
    s = get(none);
    EXPECT_TRUE(s["points"].empty());
    EXPECT_NE(s["error"]["message"].get<std::string>().find("point 0"), std::string::npos) << s["error"].dump();
}

TEST_F(Sweep, AbortPolicyFailsTheSweepAndKeepsWhatWasDone) {
    // A fault that hits point 1 and no other: pause during point 1, arm the fault, resume.
    const std::string id = start(with(kLong, {{"delays_fs", {0, 10, 20}}}));
    ASSERT_FALSE(waitPoint(id, 0).is_null());
    ASSERT_FALSE(waitReconstructing(1).empty());
    auto paused = client_.call("sweep.pause", {{"sweep_id", id}}, milliseconds(60000));
    ASSERT_TRUE(paused);
    ASSERT_EQ((*paused)["done_points"], 1);
    ASSERT_TRUE(client_.call("sim.inject_fault", {{"device", "stage"}, {"fault", "protocol_error"}, {"count", 1}}));
    ASSERT_TRUE(client_.call("sweep.resume", {{"sweep_id", id}}));
    ASSERT_FALSE(waitState(id, "paused").is_null());  // the events up to the pause
    Json final = waitFinal(id);
    EXPECT_EQ(final["state"], "failed");
    const Json s = get(id);
    ASSERT_EQ(s["points"].size(), 1u);
    EXPECT_EQ(s["points"][0]["status"], "ok");
    EXPECT_TRUE(h5Opens(s["points"][0]["files"][0]));
    EXPECT_EQ(s["error"]["data"]["point"], 1);
    EXPECT_EQ(readRecord(daemon_.dataDir(), id)["state"], "failed");
    auto resume = client_.call("sweep.resume", {{"sweep_id", id}});
    ASSERT_FALSE(resume);
    EXPECT_EQ(resume.error().code, ErrorCode::kInvalidState);
}

class SweepLimitsTest : public SweepTest {
protected:
    SweepLimitsTest() : SweepTest(Json{{"limits", {{"max_sweep_points", 5}}}}) {}
};

// The disk check, made certain to trip on any machine: a reserve larger than any disk leaves
// no room, so even a one-point sweep is refused up front, before the stage moves.
class SweepDiskTest : public SweepTest {
protected:
    SweepDiskTest() : SweepTest(Json{{"limits", {{"disk_reserve_bytes", 1000000000000000000ull}}}}) {}
};

TEST_F(SweepDiskTest, ASweepThatWouldEatTheDiskReserveIsRefusedBeforeAnythingMoves) {
    auto before = client_.call("stage.get");
    ASSERT_TRUE(before) << before.error().message;
    auto full = client_.call("sweep.start", {{"delays_fs", {0}}});
    ASSERT_FALSE(full);
    EXPECT_EQ(full.error().code, ErrorCode::kLimitExceeded) << full.error().describe();
    EXPECT_NE(full.error().message.find("limits.disk_reserve_bytes"), std::string::npos) << full.error().message;
    EXPECT_NE(full.error().message.find(daemon_.dataDir()), std::string::npos) << full.error().message;
    EXPECT_EQ(full.error().data.count("reserve_bytes"), 1u);
    auto after = client_.call("stage.get");
    ASSERT_TRUE(after);
    // Within the read-back's noise (a few nm), far below any move a sweep would make.
    EXPECT_NEAR((*after)["position_um"].get<double>(), (*before)["position_um"].get<double>(), 0.05);
    auto list = client_.call("sweep.list");
    ASSERT_TRUE(list);
    EXPECT_TRUE(list->empty());
}

TEST_F(SweepLimitsTest, BadRequestsAreRefusedBeforeAnythingMoves) {
    auto before = client_.call("stage.get");
    ASSERT_TRUE(before);
    ASSERT_TRUE(client_.call("devices.configure", {{"name", "stage"}, {"settings", {{"soft_limits_um", {990, 1010}}}}}))
        << "±20 µm around the zero at 1000 µm: ±133 fs of travel";
    struct Case {
        Json params;
        const char* field;
    };
    const Case cases[] = {
        {{{"start_fs", 0}, {"stop_fs", 10}, {"step_fs", 0}}, "step_fs"},
        {{{"start_fs", 0}, {"stop_fs", 10}, {"step_fs", -5}}, "step_fs"},
        {{{"start_fs", 0}, {"stop_fs", 50}, {"step_fs", 10}}, "step_fs"},  // 6 points > 5
        {{{"delays_fs", {0, 1, 2, 3, 4, 5}}}, "delays_fs"},
        {{{"delays_fs", {0, 140}}}, "delays_fs[1]"},  // beyond the travel
        {{{"delays_fs", {0, 1200}}}, "delays_fs[1]"},  // beyond travel and aliasing
        {{{"delays_fs", {0}}, {"on_error", "ignore"}}, "on_error"},
        {{{"delays_fs", {0}}, {"on_error", "retry"}, {"retries", -1}}, "retries"},
        {{{"delays_fs", {0}}, {"iterations", 0}}, "iterations"},
    };
    for (const auto& c : cases) {
        auto r = client_.call("sweep.start", c.params);
        ASSERT_FALSE(r) << c.params.dump();
        EXPECT_EQ(r.error().code, ErrorCode::kInvalidParams) << c.params.dump() << ": " << r.error().describe();
        EXPECT_EQ(std::get<std::string>(r.error().data.at("field")), c.field) << r.error().describe();
    }
    auto soft = client_.call("devices.configure", {{"name", "stage"}, {"settings", {{"soft_limits_um", {0, 25000}}}}});
    ASSERT_TRUE(soft);
    auto aliased = client_.call("sweep.start", {{"delays_fs", {0, 1200}}});
    ASSERT_FALSE(aliased);
    EXPECT_NE(aliased.error().message.find("aliasing"), std::string::npos) << aliased.error().describe();

    auto list = client_.call("sweep.list");
    ASSERT_TRUE(list);
    EXPECT_TRUE(list->empty());
    auto taken = client_.call("shot.list");
    ASSERT_TRUE(taken);
    EXPECT_TRUE(taken->empty()) << "no shot was taken";
    auto after = client_.call("stage.get");
    ASSERT_TRUE(after);
    EXPECT_NEAR((*after)["position_um"].get<double>(), (*before)["position_um"].get<double>(), 0.05)
        << "nothing moved (beyond the read-back's noise)";
}

class SweepRestart : public SweepTest {};

TEST_F(SweepRestart, AKilledDaemonLeavesTheSweepInterruptedAndResumeLosesAndRedoesNothing) {
    const std::vector<double> delays{-20, -10, 0, 10, 20};
    const std::string id = start(with(kLong, {{"delays_fs", delays}, {"iterations", 40}}));
    ASSERT_FALSE(waitPoint(id, 1).is_null());
    daemon_.kill9();  // mid-sweep: during point 2, or just after it
    ASSERT_TRUE(daemon_.start(milliseconds(60000))) << daemon_.output();
    client_ = connect();
    watcher_ = connect();
    ASSERT_TRUE(watcher_.call("events.subscribe", {{"topics", {"sweep.point", "sweep.state"}}}));
    Json before = get(id);
    EXPECT_EQ(before["state"], "interrupted");
    const std::size_t kept = before["points"].size();
    ASSERT_GE(kept, 2u);
    ASSERT_LT(kept, delays.size()) << "the kill came too late to test a resume";
    for (const auto& p : before["points"]) EXPECT_TRUE(h5Opens(p["files"][0])) << p.dump();
    EXPECT_EQ(before["next_delay_fs"], delays[kept]);

    auto resumed = client_.call("sweep.resume", {{"sweep_id", id}});
    ASSERT_TRUE(resumed) << resumed.error().describe();
    EXPECT_EQ(waitFinal(id)["state"], "done");
    const Json after = get(id);
    ASSERT_EQ(after["points"].size(), delays.size());
    std::set<std::string> shots;
    for (std::size_t k = 0; k < delays.size(); ++k) {
        const Json& p = after["points"][k];
        EXPECT_EQ(p["index"], k);
        EXPECT_DOUBLE_EQ(p["delay_fs"].get<double>(), delays[k]);
        ASSERT_EQ(p["shot_ids"].size(), 1u);
        shots.insert(p["shot_ids"][0].get<std::string>());
        EXPECT_TRUE(h5Opens(p["files"][0])) << p.dump();
        if (k < kept) {
            EXPECT_EQ(p, before["points"][k]) << "a point done before the kill is kept as it was";
        }
    }
    EXPECT_EQ(shots.size(), delays.size()) << "no point measured twice";
    // A sweep started after the restart has an id of its own, later than the old one.
    const std::string next = start(with(kQuick, {{"delays_fs", {0}}}));
    EXPECT_NE(next, id);
    EXPECT_GT(next, id);
    EXPECT_EQ(waitFinal(next)["state"], "done");
}

class SweepAccuracy : public SweepTest {
protected:
    // An offset the daemon is not told (it lives in the simulated world only).
    static constexpr double kOffsetFs = 6.4;
    SweepAccuracy() : SweepTest(Json{{"sim", {{"world", {{"delay_zero_offset_fs", kOffsetFs}}}}}}, true) {}
};

// Issue 6's target: 11 points across ±100 fs find the time zero within ±0.5 fs and τ0 within
// 1 %; stage.set_zero with it makes the next sweep's time zero ≈ 0. The world's true delay is
// the commanded one minus the offset, so Ω = 0 where the commanded delay is the offset.
TEST_F(SweepAccuracy, SlowTimeZeroWithinHalfAFemtosecondAndSetZeroTakesItOut) {
    const std::string id = start({{"start_fs", -100}, {"stop_fs", 100}, {"step_fs", 20}});
    Json final = waitFinal(id);
    ASSERT_EQ(final["state"], "done") << final.dump();
    const Json fit = get(id)["fit"];
    ASSERT_TRUE(fit.is_object());
    const double t0 = fit["time_zero_fs"].get<double>();
    const double tau0 = fit["tau0_fs_estimate"].get<double>();
    std::printf("time zero %.3f ± %.3f fs (truth %.3f), τ0 %.3f ± %.3f fs (truth 48), slope %.6f °/ps/fs, χ²/ν %.2f\n",
                t0, fit["time_zero_stderr_fs"].get<double>(), kOffsetFs, tau0,
                fit["tau0_stderr_fs"].get<double>(), fit["slope_deg_per_ps_per_fs"].get<double>(),
                fit["reduced_chi2"].get<double>());
    EXPECT_NEAR(t0, kOffsetFs, 0.5);
    EXPECT_NEAR(tau0, 48.0, 0.48);
    EXPECT_EQ(fit["points"], 11);

    // The zero moves to where δt was t0: p = p0 + t0 · c/2 (double pass), c = 0.299792458 µm/fs.
    auto stage = client_.call("stage.get");
    ASSERT_TRUE(stage);
    const double zero = (*stage)["zero_position_um"].get<double>() + t0 * 0.299792458 / 2;
    ASSERT_TRUE(client_.call("stage.set_zero", {{"position_um", zero}}));
    const std::string again = start({{"delays_fs", {-100, -50, 0, 50, 100}}});
    ASSERT_EQ(waitFinal(again)["state"], "done");
    const Json refit = get(again)["fit"];
    ASSERT_TRUE(refit.is_object());
    std::printf("after stage.set_zero: time zero %.3f ± %.3f fs\n", refit["time_zero_fs"].get<double>(),
                refit["time_zero_stderr_fs"].get<double>());
    EXPECT_NEAR(refit["time_zero_fs"].get<double>(), 0.0, 0.5);
    EXPECT_TRUE(get(again)["plot"].is_string());
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
