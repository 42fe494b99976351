// One shot end to end on the simulated lab, through the real cupd over its socket.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include <cup/core/light_spring_prior.h>
#include <cup/core/lightspring.h>
#include <cup/core/units.h>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// Ω from theory, computed here from eqs. 5-7 through core (independent of the daemon's path).
double theoryOmega(int l1, int l2, double delayFs, double tauPs = 40, double tau0Fs = 48) {
    auto t = core::rotationTheory({l1, l2, units::psToSeconds(tauPs), units::fsToSeconds(tau0Fs)},
                                  units::fsToSeconds(delayFs), 2e-12);
    return t ? units::radPerSecondToDegPerPs(t->omega) : std::nan("");
}

class Shot : public LabDaemonTest {};

TEST_F(Shot, SummaryHasEveryApiFieldAndTheFileExists) {
    auto shot = client_.call("shot.acquire", {{"delay_fs", 30}, {"label", "api-fields"}},
                             milliseconds(300000));
    ASSERT_TRUE(shot) << shot.error().message << "\n" << daemon_.output();
    const Json& s = *shot;
    for (const char* key : {"shot_id", "time", "label", "delay_fs", "stage_position_um", "source",
                            "raw", "reconstruction", "analysis", "file", "timings_ms"}) {
        EXPECT_TRUE(s.contains(key)) << key;
    }
    EXPECT_EQ(s["label"], "api-fields");
    EXPECT_DOUBLE_EQ(s["delay_fs"].get<double>(), 30.0);
    for (const char* key : {"shape", "min", "max", "mean", "saturated_pixels"}) {
        EXPECT_TRUE(s["raw"].contains(key)) << key;
    }
    EXPECT_EQ(s["raw"]["shape"], Json({287, 256}));
    for (const char* key : {"algorithm", "iterations", "residual", "time_ms", "shape", "frame_interval_ps"}) {
        EXPECT_TRUE(s["reconstruction"].contains(key)) << key;
    }
    EXPECT_EQ(s["reconstruction"]["algorithm"], "admm-tv");
    EXPECT_EQ(s["reconstruction"]["shape"], Json({32, 256, 256}));
    EXPECT_NEAR(s["reconstruction"]["frame_interval_ps"].get<double>(), 2.0, 1e-9);
    const Json& a = s["analysis"];
    for (const char* key : {"method", "petals", "direction", "omega_deg_per_ps", "omega_stderr_deg_per_ps",
                            "theory_omega_deg_per_ps", "relative_error", "recon_omega_deg_per_ps",
                            "fit", "warnings", "times_ps", "angles_deg"}) {
        EXPECT_TRUE(a.contains(key)) << key;
    }
    for (const char* key : {"reduced_chi2", "parameters", "iterations"}) {
        EXPECT_TRUE(a["fit"].contains(key)) << key;
    }
    for (const char* key : {"move", "arm", "readout", "reconstruct", "analyze", "save"}) {
        EXPECT_TRUE(s["timings_ms"].contains(key)) << key;
    }
    EXPECT_NEAR(a["theory_omega_deg_per_ps"].get<double>(), theoryOmega(1, -1, 30), 1e-9);
    EXPECT_EQ(a["petals"], 2);
    EXPECT_EQ(a["direction"], "ccw");
    ASSERT_TRUE(s["file"].is_string());
    EXPECT_TRUE(std::filesystem::exists(s["file"].get<std::string>()));

    auto again = client_.call("shot.get", {{"shot_id", s["shot_id"]}});
    ASSERT_TRUE(again) << again.error().message;
    EXPECT_EQ((*again)["analysis"]["omega_deg_per_ps"], a["omega_deg_per_ps"]);
    auto list = client_.call("shot.list", {{"limit", 5}});
    ASSERT_TRUE(list);
    ASSERT_GE(list->size(), 1u);
    EXPECT_EQ((*list)[0]["shot_id"], s["shot_id"]);

    auto raw = client_.call("shot.data", {{"shot_id", s["shot_id"]}, {"item", "raw"}});
    ASSERT_TRUE(raw) << raw.error().message;
    EXPECT_EQ((*raw)["shape"], Json({287, 256}));
    EXPECT_EQ((*raw)["encoding"], "base64");
    EXPECT_FALSE((*raw)["data"].get<std::string>().empty());
    auto montage = client_.call("shot.data", {{"shot_id", s["shot_id"]}, {"item", "montage"}, {"format", "png"}});
    ASSERT_TRUE(montage) << montage.error().message;
    auto badIndex = client_.call("shot.data", {{"shot_id", s["shot_id"]}, {"item", "frame"}, {"index", 32}});
    ASSERT_FALSE(badIndex);
    EXPECT_EQ(badIndex.error().code, ErrorCode::kInvalidParams);
    auto none = client_.call("shot.get", {{"shot_id", "no-such-shot"}});
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
}

TEST_F(Shot, SlowPaperCasesAreWithinOnePercentOfTheory) {
    struct Case {
        int l1, l2;
        double delayFs;
    };
    for (const Case c : {Case{1, -1, 30}, Case{1, -1, 100}, Case{2, -2, -40}, Case{2, -2, -80}}) {
        auto source = client_.call("source.configure", {{"l1", c.l1}, {"l2", c.l2}});
        ASSERT_TRUE(source) << source.error().message;
        auto shot = client_.call("shot.acquire", {{"delay_fs", c.delayFs}}, milliseconds(300000));
        ASSERT_TRUE(shot) << shot.error().message;
        const Json& a = (*shot)["analysis"];
        const double theory = theoryOmega(c.l1, c.l2, c.delayFs);
        const double omega = a["omega_deg_per_ps"].get<double>();
        std::printf("l=(%d,%d) δt=%+.0f fs: Ω %.4f ± %.4f °/ps, theory %.4f, error %+.3f %% "
                    "(%s); reconstruction route %.4f (%+.2f %%); timings %s\n",
                    c.l1, c.l2, c.delayFs, omega, a["omega_stderr_deg_per_ps"].get<double>(), theory,
                    100 * (omega - theory) / std::abs(theory), a["method"].get<std::string>().c_str(),
                    a["recon_omega_deg_per_ps"].is_number() ? a["recon_omega_deg_per_ps"].get<double>() : NAN,
                    a["recon_omega_deg_per_ps"].is_number()
                        ? 100 * (a["recon_omega_deg_per_ps"].get<double>() - theory) / std::abs(theory)
                        : NAN,
                    (*shot)["timings_ms"].dump().c_str());
        EXPECT_EQ(a["method"], "model-fit");
        EXPECT_LT(std::abs(omega - theory) / std::abs(theory), 0.01) << a.dump();
        EXPECT_EQ(a["petals"], std::abs(c.l1 - c.l2));
        EXPECT_EQ(a["direction"], (omega > 0) == (theory > 0) ? (theory > 0 ? "ccw" : "cw") : "wrong");
    }
}

TEST_F(Shot, SlowZeroDelayIsStill) {
    auto shot = client_.call("shot.acquire", {{"delay_fs", 0}}, milliseconds(300000));
    ASSERT_TRUE(shot) << shot.error().message;
    const Json& a = (*shot)["analysis"];
    EXPECT_EQ(a["direction"], "still") << a.dump();
    EXPECT_LT(std::abs(a["omega_deg_per_ps"].get<double>()), 0.02);
}

TEST_F(Shot, ProgressEventsAreThrottledAndDoneIsPublished) {
    auto watcher = connect();
    ASSERT_TRUE(watcher.call("events.subscribe", {{"topics", {"shot.progress", "shot.done", "shot.started"}}}));
    auto job = client_.call("shot.acquire", {{"delay_fs", 30}, {"wait", false}, {"iterations", 40}});
    ASSERT_TRUE(job) << job.error().message;
    ASSERT_TRUE((*job).contains("job_id"));
    int progress = 0;
    std::uint64_t lastSeq = 0;
    Json done;
    const auto deadline = std::chrono::steady_clock::now() + milliseconds(300000);
    while (std::chrono::steady_clock::now() < deadline) {
        auto event = watcher.nextEvent(milliseconds(300000));
        ASSERT_TRUE(event);
        const Json& p = (*event)["params"];
        if (p["topic"] == "shot.progress") {
            const auto seq = p["seq"].get<std::uint64_t>();
            if (lastSeq != 0) {
                EXPECT_EQ(seq, lastSeq + 1) << "seq grows by one per topic";
            }
            lastSeq = seq;
            ++progress;
        }
        if (p["topic"] == "shot.done") {
            done = p["data"];
            break;
        }
    }
    ASSERT_FALSE(done.is_null());
    EXPECT_GT(progress, 0);
    // 40 iterations and a few stage events; at ≤ 10/s a sub-10 s reconstruction gives far fewer
    // progress events than iterations.
    const double reconS = done["timings_ms"]["reconstruct"].get<double>() / 1e3;
    EXPECT_LE(progress, 8 + static_cast<int>(std::ceil(reconS * 10)) + 1);
    auto jobState = client_.call("jobs.get", {{"job_id", (*job)["job_id"]}});
    ASSERT_TRUE(jobState);
    EXPECT_EQ((*jobState)["state"], "done");
    // One typed result: the job's result, shot.done and shot.get are the same object.
    EXPECT_EQ((*jobState)["result"], done);
    auto stored = client_.call("shot.get", {{"shot_id", done["shot_id"]}});
    ASSERT_TRUE(stored) << stored.error().message;
    EXPECT_EQ(*stored, done);
}

TEST_F(Shot, SecondOperatorGetsBusyAndCancelStopsTheReconstruction) {
    auto other = connect();
    auto job = client_.call("shot.acquire", {{"delay_fs", 30}, {"wait", false}, {"iterations", 10000},
                                             {"analyze", false}});
    ASSERT_TRUE(job) << job.error().message;
    const std::string id = (*job)["job_id"];
    auto second = other.call("shot.acquire", {{"delay_fs", 30}});
    ASSERT_FALSE(second);
    EXPECT_EQ(second.error().code, ErrorCode::kBusy);
    EXPECT_EQ(std::get<std::string>(second.error().data.at("job_id")), id);
    // Cancel once it is reconstructing (its progress says so).
    const auto deadline = std::chrono::steady_clock::now() + milliseconds(120000);
    while (std::chrono::steady_clock::now() < deadline) {
        auto state = client_.call("jobs.get", {{"job_id", id}});
        ASSERT_TRUE(state);
        if ((*state)["progress"].is_object() && (*state)["progress"].value("stage", "") == "reconstruct") break;
        std::this_thread::sleep_for(milliseconds(20));
    }
    const auto cancelledAt = std::chrono::steady_clock::now();
    ASSERT_TRUE(other.call("jobs.cancel", {{"job_id", id}}));
    ASSERT_TRUE(waitIdle(client_, milliseconds(30000)));
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - cancelledAt).count();
    auto state = client_.call("jobs.get", {{"job_id", id}});
    ASSERT_TRUE(state);
    EXPECT_EQ((*state)["state"], "cancelled") << state->dump();
    EXPECT_EQ((*state)["error"]["code"], -32009);
    std::printf("cancel → idle in %.0f ms\n", ms);
    auto next = other.call("shot.acquire", {{"delay_fs", 30}, {"iterations", 10}, {"analyze", false}},
                           milliseconds(300000));
    EXPECT_TRUE(next) << next.error().message;
}

TEST_F(Shot, CameraFaultFailsTheShotNamingTheDeviceAndTheNextShotWorks) {
    auto fault = client_.call("sim.inject_fault", {{"device", "camera"}, {"fault", "no_reply"}});
    ASSERT_TRUE(fault) << fault.error().message;
    auto shot = client_.call("shot.acquire", {{"iterations", 5}, {"analyze", false}}, milliseconds(300000));
    ASSERT_FALSE(shot);
    EXPECT_TRUE(shot.error().code == ErrorCode::kDeviceFault || shot.error().code == ErrorCode::kTimeout)
        << shot.error().message;
    EXPECT_NE(shot.error().message.find("camera"), std::string::npos) << shot.error().message;
    ASSERT_TRUE(client_.call("sim.clear_faults", Json::object()));
    auto next = client_.call("shot.acquire", {{"iterations", 5}, {"analyze", false}}, milliseconds(300000));
    EXPECT_TRUE(next) << next.error().message << "\n" << daemon_.output();
    auto status = client_.call("system.status");
    ASSERT_TRUE(status);
    EXPECT_EQ((*status)["devices"]["camera"], "ready");
}

// Runs as root in CI, where chmod stops nothing: the shots folder is swapped for a plain file,
// so that every write under it fails (ENOTDIR) whoever we are.
TEST_F(Shot, UnwritableDataDirFailsTheSaveKeepsTheMeasurementAndTheDaemonStaysUp) {
    namespace fs = std::filesystem;
    const fs::path shots = fs::path(daemon_.dataDir()) / "shots";
    const fs::path aside = fs::path(daemon_.dataDir()) / "shots-aside";
    ASSERT_TRUE(fs::is_directory(shots));
    fs::rename(shots, aside);
    { std::ofstream blocker(shots); blocker << "not a folder"; }

    auto shot = client_.call("shot.acquire", {{"delay_fs", 30}, {"iterations", 5}}, milliseconds(300000));
    ASSERT_FALSE(shot);
    EXPECT_EQ(shot.error().code, ErrorCode::kInternal) << shot.error().message;
    EXPECT_NE(shot.error().message.find("could not be saved"), std::string::npos) << shot.error().message;
    EXPECT_NE(shot.error().message.find(shots.string()), std::string::npos) << shot.error().message;
    const auto& data = shot.error().data;
    ASSERT_TRUE(data.count("summary") && data.count("shot_id")) << shot.error().describe();
    const Json kept = Json::parse(std::get<std::string>(data.at("summary")));
    const std::string shotId = std::get<std::string>(data.at("shot_id"));
    EXPECT_TRUE(kept["file"].is_null());
    EXPECT_TRUE(kept["analysis"]["omega_deg_per_ps"].is_number()) << kept.dump();
    EXPECT_EQ(kept["shot_id"], shotId);

    auto status = client_.call("system.status");
    ASSERT_TRUE(status) << status.error().message;
    fs::remove(shots);
    fs::rename(aside, shots);
    auto next = client_.call("shot.acquire", {{"iterations", 5}, {"analyze", false}}, milliseconds(300000));
    ASSERT_TRUE(next) << next.error().message << "\n" << daemon_.output();
    EXPECT_TRUE(fs::exists((*next)["file"].get<std::string>()));
    auto missing = client_.call("shot.get", {{"shot_id", shotId}});
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

TEST_F(Shot, AClientThatLeavesMidShotLosesNothing) {
    auto watcher = connect();
    ASSERT_TRUE(watcher.call("events.subscribe", {{"topics", {"shot.started", "shot.done"}}}));
    {
        auto leaver = connect();
        ASSERT_TRUE(leaver.sendRaw(R"({"jsonrpc":"2.0","method":"shot.acquire","params":{"iterations":10},"id":1})" "\n"));
        // The shot has begun (it holds the instruments) before its client goes away.
        ASSERT_FALSE(nextEventOf(watcher, "shot.started", milliseconds(60000)).is_null());
    }  // closed before the reply
    Json done = nextEventOf(watcher, "shot.done", milliseconds(300000));
    ASSERT_FALSE(done.is_null());
    auto stored = client_.call("shot.get", {{"shot_id", done["data"]["shot_id"]}});
    EXPECT_TRUE(stored) << stored.error().message;
}

TEST_F(Shot, ReconRunReReconstructsAStoredShot) {
    auto shot = client_.call("shot.acquire", {{"delay_fs", 30}, {"iterations", 20}}, milliseconds(300000));
    ASSERT_TRUE(shot) << shot.error().message;
    auto again = client_.call("recon.run", {{"shot_id", (*shot)["shot_id"]}, {"algorithm", "gap-tv"}, {"iterations", 30}},
                              milliseconds(300000));
    ASSERT_TRUE(again) << again.error().message;
    EXPECT_EQ((*again)["reconstruction"]["algorithm"], "gap-tv");
    EXPECT_EQ((*again)["reconstruction"]["iterations"], 30);
    EXPECT_TRUE(std::filesystem::exists((*again)["file"].get<std::string>()));
    auto missing = client_.call("recon.run", {{"shot_id", "nope"}});
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

class StalledSubscriber : public LabDaemonTest {
protected:
    StalledSubscriber()
        : LabDaemonTest(Json{{"limits", {{"event_queue", 8}, {"heartbeat_ms", 100},
                                         {"socket_send_buffer_bytes", 4096}}}}) {}
};

// A subscriber with a tiny receive buffer that never reads: once the socket is full its events
// pile up in its bounded queue, the shots of another client run at full speed, and when it
// reads again it is told how many it lost.
TEST_F(StalledSubscriber, NeverStallsAShotAndIsToldWhatItMissed) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    const int small = 2048;
    ASSERT_EQ(::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small), 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(daemon_.port());
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    const std::string subscribe =
        R"({"jsonrpc":"2.0","id":1,"method":"events.subscribe","params":{"topics":["*"]}})" "\n";
    ASSERT_EQ(::write(fd, subscribe.data(), subscribe.size()), static_cast<ssize_t>(subscribe.size()));
    // It never reads while shots run and heartbeats tick.
    for (int k = 0; k < 3; ++k) {
        const auto begun = std::chrono::steady_clock::now();
        auto shot = client_.call("shot.acquire", {{"iterations", 30}}, milliseconds(300000));
        ASSERT_TRUE(shot) << shot.error().message;
        std::printf("shot %d with a stalled subscriber: %.0f ms\n", k,
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begun).count());
    }
    // Now it reads everything there is (bounded) and looks for the drop notice.
    std::string received;
    const auto deadline = std::chrono::steady_clock::now() + milliseconds(10000);
    while (std::chrono::steady_clock::now() < deadline &&
           received.find("events.dropped") == std::string::npos) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 200) <= 0) continue;
        char buffer[65536];
        const ssize_t n = ::read(fd, buffer, sizeof buffer);
        if (n <= 0) break;
        received.append(buffer, static_cast<std::size_t>(n));
    }
    ::close(fd);
    EXPECT_NE(received.find("events.dropped"), std::string::npos)
        << received.size() << " bytes received without a drop notice";
}

class Restart : public LabDaemonTest {
protected:
    Restart() : LabDaemonTest(Json::object(), false) {}
};

TEST_F(Restart, ShotsSurviveARestart) {
    auto shot = client_.call("shot.acquire", {{"iterations", 5}, {"analyze", false}}, milliseconds(300000));
    ASSERT_TRUE(shot) << shot.error().message;
    client_.close();
    EXPECT_EQ(daemon_.stop(), 0) << daemon_.output();
    ASSERT_TRUE(daemon_.start(milliseconds(60000))) << daemon_.output();
    auto c = connect();
    auto list = c.call("shot.list");
    ASSERT_TRUE(list) << list.error().message;
    ASSERT_EQ(list->size(), 1u);
    EXPECT_EQ((*list)[0]["shot_id"], (*shot)["shot_id"]);
}

// pnp-ffdnet's prior follows the shot's photon noise: a default shot (2000 photoelectrons at
// its peak) keeps about the bright-shot scale, a dim one (300) gets the dim-shot scale, and the
// summary reports the relative noise and the scale that follows from it. A few iterations are
// enough: what is checked is the choice, not the frames. The start-up calibration's dark
// frame is what makes the raw frame's bright end photoelectrons rather than offset.
Json pnpFfdnetReconstruction(RpcClient& client) {
    auto shot = client.call("shot.acquire",
                            {{"delay_fs", 30}, {"algorithm", "pnp-ffdnet"}, {"iterations", 4}},
                            milliseconds(300000));
    EXPECT_TRUE(shot) << (shot ? "" : shot.error().message);
    if (!shot) return Json();
    const Json& r = (*shot)["reconstruction"];
    std::printf("relative noise %s, sigma_scale %s\n", r.value("relative_noise", Json()).dump().c_str(),
                r.value("sigma_scale", Json()).dump().c_str());
    return r;
}

class BrightShotPrior : public LabDaemonTest {
protected:
    BrightShotPrior() : LabDaemonTest(Json::object(), true) {}
};

class DimShotPrior : public LabDaemonTest {
protected:
    DimShotPrior() : LabDaemonTest(Json{{"sim", {{"world", {{"peak_photoelectrons", 300}}}}}}, true) {}
};

// Slow: 50 s under the sanitizers; DimShotPrior takes the same path there.
TEST_F(BrightShotPrior, SlowPnpFfdnetKeepsAboutTheBrightShotScaleAndTvHasNone) {
    const Json r = pnpFfdnetReconstruction(client_);
    ASSERT_TRUE(r.contains("sigma_scale")) << r.dump();
    const double noise = r["relative_noise"].get<double>();
    // Poisson and MCP noise of ~2000 photoelectrons summed over the sheared frames.
    EXPECT_GT(noise, 0.025);
    EXPECT_LT(noise, 0.045);
    EXPECT_DOUBLE_EQ(r["sigma_scale"].get<double>(), core::lightSpringSigmaScale(noise));
    EXPECT_GE(r["sigma_scale"].get<double>(), core::kBrightShotSigmaScale);
    EXPECT_LT(r["sigma_scale"].get<double>(), 6.0);

    // TV has no learned prior to scale.
    auto tv = client_.call("shot.acquire", {{"delay_fs", 30}, {"iterations", 4}}, milliseconds(300000));
    ASSERT_TRUE(tv) << tv.error().message;
    EXPECT_EQ((*tv)["reconstruction"]["algorithm"], "admm-tv");
    EXPECT_FALSE((*tv)["reconstruction"].contains("sigma_scale"));
}

TEST_F(DimShotPrior, PnpFfdnetTakesTheDimShotScale) {
    const Json r = pnpFfdnetReconstruction(client_);
    ASSERT_TRUE(r.contains("sigma_scale")) << r.dump();
    EXPECT_GT(r["relative_noise"].get<double>(), core::kDimShotRelativeNoise);
    EXPECT_DOUBLE_EQ(r["sigma_scale"].get<double>(), core::kDimShotSigmaScale);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
