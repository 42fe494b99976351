// cupctl's daemon commands as a user runs them, against FakeCupd: what they send (API.md's names
// and fields), what they print on stdout and stderr, and their exit status for every error code.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "fake_cupd.h"
#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Json = nlohmann::json;
namespace fs = std::filesystem;

struct CupctlRun {
    int exitCode = -1;
    std::string out;
    std::string err;
};

fs::path scratch(const std::string& name) {
    static std::atomic<int> counter{0};
    return fs::temp_directory_path() / ("cupctl-test-" + std::to_string(::getpid()) + "-" +
                                        std::to_string(counter++) + "-" + name);
}

std::string readFile(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

CupctlRun cupctl(const FakeCupd& server, const std::string& args) {
    const fs::path errPath = scratch("stderr");
    auto r = runCommand(binDir() + "/cupctl --connect " + server.address() + " " + args + " 2>" +
                        errPath.string());
    CupctlRun run{r.exitCode, r.output, readFile(errPath)};
    fs::remove(errPath);
    return run;
}

bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
}

// A summary as API.md's shot.acquire describes it.
Json cannedSummary() {
    return Json::parse(R"({
        "shot_id": "20260105-120301-0007", "time": "2026-01-05T12:03:01Z", "label": "first light",
        "delay_fs": 30, "stage_position_um": 4.4969,
        "source": {"l1": 1, "l2": -1, "tau_ps": 40, "tau0_fs": 48, "wavelength_nm": 800},
        "raw": {"shape": [287, 256], "min": 12, "max": 4011, "mean": 153.25, "saturated_pixels": 0},
        "reconstruction": {"algorithm": "gap-tv", "iterations": 50, "residual": 0.0123,
                           "time_ms": 812.5, "shape": [32, 256, 256], "frame_interval_ps": 2},
        "analysis": {"method": "model-fit", "petals": 2, "direction": "ccw",
                     "omega_deg_per_ps": 1.24263, "omega_stderr_deg_per_ps": 0.00541,
                     "theory_omega_deg_per_ps": 1.24113, "relative_error": 0.0012086,
                     "recon_omega_deg_per_ps": 0.4591,
                     "fit": {"reduced_chi2": 1.0112, "parameters": {}, "iterations": 23},
                     "warnings": ["no PSF calibration: the fit starts from a nominal blur"],
                     "times_ps": [0, 2], "angles_deg": [0, 2.48]},
        "file": "/data/shots/20260105-120301-0007.h5",
        "timings_ms": {"move": 120, "arm": 3, "readout": 41, "reconstruct": 812, "analyze": 490,
                       "save": 35, "total": 1501}
    })");
}

FakeCupd::Reply shotWithProgress(const Json& summary) {
    FakeCupd::Reply r;
    r.result = summary;
    const Json id = summary.is_object() ? summary.value("shot_id", Json()) : Json();
    std::int64_t seq = 1;
    for (const char* stage : {"move", "readout"}) {
        r.eventsBefore.push_back(
            FakeCupd::event("shot.progress", seq++, {{"shot_id", id}, {"stage", stage}}));
    }
    for (int it : {10, 20, 50}) {
        r.eventsBefore.push_back(FakeCupd::event("shot.progress", seq++,
                                                 {{"shot_id", id},
                                                  {"stage", "reconstruct"},
                                                  {"iteration", it},
                                                  {"total", 50},
                                                  {"residual", 0.1 / it}}));
    }
    for (const char* stage : {"analyze", "save"}) {
        r.eventsBefore.push_back(
            FakeCupd::event("shot.progress", seq++, {{"shot_id", id}, {"stage", stage}}));
    }
    return r;
}

void serveShots(FakeCupd& server) {
    server.onResult("events.subscribe",
                    {{"topics", {"shot.progress"}}, {"snapshot", {{"state", "idle"}}}});
    server.on("shot.acquire", [](const Json&) { return shotWithProgress(cannedSummary()); });
}

TEST(CupctlShot, SendsTheOptionsAsApiParamsAndPrintsTheSummary) {
    FakeCupd server;
    serveShots(server);
    auto r = cupctl(server,
                    "shot --delay-fs 30 --label 'first light' --algorithm gap-tv --iterations 50");
    ASSERT_EQ(r.exitCode, 0) << r.out << r.err;

    const auto requests = server.requests();
    ASSERT_EQ(requests.size(), 2u);
    // Subscribed on the same connection before acquiring, so that no stage is missed.
    EXPECT_EQ(requests[0]["method"], "events.subscribe");
    EXPECT_EQ(requests[0]["params"]["topics"], Json::array({"shot.progress"}));
    EXPECT_EQ(requests[1]["method"], "shot.acquire");
    EXPECT_EQ(requests[1]["params"], Json::parse(R"({"delay_fs": 30.0, "label": "first light",
        "algorithm": "gap-tv", "iterations": 50, "wait": true})"));

    for (const std::string line :
         {"shot 20260105-120301-0007 \"first light\"  2026-01-05T12:03:01Z\n",
          "  delay           30 fs (stage at 4.4969 um)\n",
          "  source          l1=1 l2=-1, tau 40 ps, tau0 48 fs\n",
          "  omega           1.2426 ± 0.0054 deg/ps (model-fit)\n",
          "  theory          1.2411 deg/ps, relative error +0.12 %\n",
          "  recon route     0.4591 deg/ps (-63.01 %)\n",
          "  pattern         2 petals, counter-clockwise (ccw)\n",
          "  fit             reduced chi2 1.011, 23 iterations\n",
          "  raw             287x256, 12..4011 ADU (mean 153.25), 0 saturated pixels\n",
          "  reconstruction  gap-tv, 50 iterations, residual 0.0123, cube 32x256x256, 2 ps per "
          "frame\n",
          "  timings         move 120, arm 3, readout 41, reconstruct 812, analyze 490, save 35 "
          "ms (total 1501 ms)\n",
          "  file            /data/shots/20260105-120301-0007.h5\n",
          "  warning         no PSF calibration: the fit starts from a nominal blur\n"}) {
        EXPECT_TRUE(contains(r.out, line)) << "missing: " << line << "in:\n" << r.out;
    }
}

TEST(CupctlShot, ShowsOneProgressLinePerStageWhenStderrIsNoTerminal) {
    FakeCupd server;
    serveShots(server);
    auto r = cupctl(server, "shot");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(r.err,
              "shot 20260105-120301-0007: move\n"
              "shot 20260105-120301-0007: readout\n"
              "shot 20260105-120301-0007: reconstruct (50 iterations)\n"
              "shot 20260105-120301-0007: analyze\n"
              "shot 20260105-120301-0007: save\n");
    EXPECT_FALSE(contains(r.out, "shot.progress"));  // progress never lands on stdout
    EXPECT_EQ(server.lastParams("shot.acquire"), Json({{"wait", true}}));
}

TEST(CupctlShot, JsonPrintsTheRawResultOnOneLine) {
    FakeCupd server;
    serveShots(server);
    auto r = cupctl(server, "shot --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    ASSERT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    const Json parsed = Json::parse(r.out);
    EXPECT_EQ(parsed, cannedSummary());
}

TEST(CupctlShot, NoWaitReturnsTheJob) {
    FakeCupd server;
    serveShots(server);
    server.onResult("shot.acquire", {{"job_id", "job-42"}});
    auto r = cupctl(server, "shot --no-wait --delay-fs -40");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(server.lastParams("shot.acquire"), Json({{"delay_fs", -40.0}, {"wait", false}}));
    EXPECT_TRUE(server.lastParams("events.subscribe").is_null());  // nothing to follow
    EXPECT_TRUE(contains(r.out, "job job-42 started")) << r.out;
    auto j = cupctl(server, "shot --no-wait --json");
    EXPECT_EQ(Json::parse(j.out), Json({{"job_id", "job-42"}}));
}

TEST(CupctlShot, AShotWithoutAnalysisSaysSo) {
    FakeCupd server;
    serveShots(server);
    Json summary = cannedSummary();
    summary["analysis"] = nullptr;
    summary.erase("reconstruction");
    server.onResult("shot.acquire", summary);
    auto r = cupctl(server, "shot");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "  omega           not analysed\n")) << r.out;
    EXPECT_FALSE(contains(r.out, "reconstruction  ")) << r.out;
}

TEST(CupctlShot, AFailedShotReportsTheDeviceAndItsExitStatus) {
    FakeCupd server;
    serveShots(server);
    server.on("shot.acquire", [](const Json&) {
        FakeCupd::Reply r = shotWithProgress(cannedSummary());
        r.eventsBefore.resize(2);
        r.error = FakeCupd::error(-32002, "the camera did not deliver a frame within 2000 ms",
                                  {{"device", "camera"}, {"name", "device_fault"}});
        return r;
    });
    auto r = cupctl(server, "shot");
    EXPECT_EQ(r.exitCode, 4);
    EXPECT_TRUE(contains(r.err, "shot 20260105-120301-0007: readout\n")) << r.err;
    EXPECT_TRUE(contains(r.err,
                         "cupctl shot: device 'camera' answered with an error or timed out "
                         "[device_fault -32002]"))
        << r.err;
    EXPECT_TRUE(contains(r.err, "devices.reconnect '{\"name\":\"camera\"}'")) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
}

// ---- every error code: what was wrong, what to do, cupd's message and data, exit status ------

struct ErrorCase {
    int code;
    Json data;
    int exitStatus;
    std::string what;  // cupctl's own words for the class
    std::string todo;  // part of what it says to do
};

TEST(CupctlErrors, EveryApiCodeHasItsMessageAndExitStatus) {
    const ErrorCase cases[] = {
        {-32700, {}, 2, "cupd could not parse the request as JSON", "quote it"},
        {-32600, {}, 2, "cupd rejected the request's form", "JSON object or array"},
        {-32601,
         {{"method", "system.status"}},
         2,
         "cupd has no method 'system.status'",
         "cupctl methods"},
        {-32602,
         {{"field", "iterations"}, {"expected", "an integer"}, {"got", "1.5"}},
         2,
         "parameter 'iterations' is missing, unknown or out of range",
         "expected/got"},
        {-32603, {}, 1, "cupd failed inside", "daemon bug"},
        {-32001,
         {{"device", "stage"}},
         4,
         "device 'stage' is disconnected or not configured",
         "devices.reconnect '{\"name\":\"stage\"}'"},
        {-32002,
         {{"device", "dmd"}, {"detail", "checksum"}},
         4,
         "device 'dmd' answered with an error or timed out",
         "re-applies its settings"},
        {-32003,
         {{"job_id", "job-7"}},
         5,
         "another job holds the devices (job job-7)",
         "jobs.cancel '{\"job_id\":\"job-7\"}'"},
        {-32004, {{"what", "shot"}}, 6, "no such shot, sweep, job or file", "cupctl shots"},
        {-32005,
         {{"required_role", "operator"}, {"role", "observer"}},
         7,
         "this connection may not call that method",
         "--token-file"},
        {-32006, {}, 8, "the call's deadline passed inside cupd", "--timeout-s"},
        {-32007,
         {{"state", "paused"}},
         9,
         "that is not possible in the current state",
         "cupctl status"},
        {-32008,
         {{"field", "iterations"}, {"limit", 100000}, {"requested", 1e6}},
         2,
         "the request goes beyond a configured bound",
         "ask for less"},
        {-32009, {}, 10, "the job was aborted or cancelled by a client", "run it again"},
        {-32050,
         {{"owner", "alice@bench"}},
         5,
         "another client holds the bench lock ('alice@bench')",
         "lock.force_release"},
        {-32099, {}, 1, "error -32099, unknown to this cupctl", "older than the daemon"},
    };
    FakeCupd server;
    for (const ErrorCase& c : cases) {
        Json data = c.data.is_null() ? Json::object() : c.data;
        data["name"] = "whatever";
        const std::string message = "cupd's own words for " + std::to_string(c.code);
        server.onError("system.status", c.code, message, data);
        auto r = cupctl(server, "status");
        SCOPED_TRACE(std::to_string(c.code) + "\n" + r.err);
        EXPECT_EQ(r.exitCode, c.exitStatus);
        EXPECT_TRUE(r.out.empty());
        EXPECT_TRUE(contains(r.err, "cupctl status: " + c.what));
        if (c.code != -32099) {
            std::string codeTag(" ");
            codeTag += std::to_string(c.code);
            EXPECT_TRUE(contains(r.err, codeTag + "]"));
        }
        EXPECT_TRUE(contains(r.err, "\n  cupd says: " + message + "\n"));
        EXPECT_TRUE(contains(r.err, "\n  what to do: "));
        EXPECT_TRUE(contains(r.err, c.todo));
        for (const auto& [key, value] : c.data.items()) {
            EXPECT_TRUE(contains(r.err, key + "=")) << key;
        }
        EXPECT_FALSE(contains(r.err, "name=whatever"));  // the code's name is said once, above
    }
}

TEST(CupctlErrors, NoDaemonIsUnreachable) {
    std::string address;
    {
        FakeCupd gone;
        address = gone.address();
    }
    auto r = runCommand(binDir() + "/cupctl --connect " + address + " status 2>&1");
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_TRUE(contains(r.output, "cupctl status: cannot reach cupd")) << r.output;
    EXPECT_TRUE(contains(r.output, "--connect HOST:PORT")) << r.output;
}

TEST(CupctlErrors, SilenceIsATimeoutAndAClosedConnectionIsLost) {
    FakeCupd server;
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.answer = false;
        return r;
    });
    const auto start = std::chrono::steady_clock::now();
    auto quiet = cupctl(server, "--timeout 0.3 status");
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
    EXPECT_EQ(quiet.exitCode, 8) << quiet.err;
    EXPECT_TRUE(contains(quiet.err, "no answer from cupd in time")) << quiet.err;
    EXPECT_TRUE(contains(quiet.err, "--timeout")) << quiet.err;

    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.answer = false;
        r.closeAfter = true;
        return r;
    });
    auto lost = cupctl(server, "status");
    EXPECT_EQ(lost.exitCode, 3) << lost.err;
    EXPECT_TRUE(contains(lost.err, "the connection to cupd was lost")) << lost.err;
}

TEST(CupctlErrors, BadLocalInputNeverReachesTheDaemon) {
    FakeCupd server;
    for (const std::string args : {"stage move", "stage move --delay-fs 1 --position-um 2",
                                   "source set", "call system.info '{nope'", "call system.info 3",
                                   "shot --iterations many", "save s1 raw"}) {
        auto r = cupctl(server, args);
        EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
        EXPECT_FALSE(r.err.empty()) << args;
    }
    auto r = runCommand(binDir() + "/cupctl --connect localhost status 2>&1");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_TRUE(contains(r.output, "--connect wants HOST:PORT")) << r.output;
    EXPECT_TRUE(server.requests().empty());
}

TEST(CupctlErrors, MalformedAnswersAreFailuresNotCrashes) {
    FakeCupd server;
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.error = Json{{"code", "oops"}, {"message", 17}};
        return r;
    });
    auto r = cupctl(server, "status");
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_TRUE(contains(r.err, "cupd says: error without a message")) << r.err;

    server.onResult("devices.list", {{"not", "a list"}});
    server.onResult("shot.list", "nope");
    server.onResult("shot.get", Json::array({1, 2}));
    server.onResult("system.methods", Json::array({1, {{"name", 3}}}));
    for (const char* args : {"devices", "shots", "get s1", "methods"}) {
        auto odd = cupctl(server, args);
        EXPECT_EQ(odd.exitCode, 0) << args << "\n" << odd.err;
    }
}

// A broken server: cupctl ends with exit 1 and a message, whatever the reply's depth.
TEST(CupctlErrors, AReplyNestedTooDeeplyIsAFailureNotACrash) {
    FakeCupd server;
    server.on("system.status", [](const Json&) {
        FakeCupd::Reply r;
        r.rawAnswer = R"({"jsonrpc":"2.0","id":$ID,"result":)" + std::string(100000, '[') +
                      std::string(100000, ']') + "}\n";
        return r;
    });
    for (const char* args : {"status", "status --json", "call system.status --json"}) {
        auto r = cupctl(server, args);
        EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, "cupctl does not read")) << r.err;
        EXPECT_TRUE(contains(r.err, "nested deeper than 64 levels")) << r.err;
        EXPECT_TRUE(r.out.empty()) << args;
    }
}

TEST(CupctlErrors, HelpListsTheExitStatuses) {
    auto r = runCommand(binDir() + "/cupctl --help");
    EXPECT_EQ(r.exitCode, 0);
    for (const char* line : {"Exit status:", "3  cupd unreachable", "5  bench taken",
                             "10  aborted or cancelled (-32009)"}) {
        EXPECT_TRUE(contains(r.output, line)) << line;
    }
}

// ---- save ------------------------------------------------------------------------------------

std::string base64(const std::string& bytes) {
    static const char* const kAlphabet =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    std::size_t k = 0;
    for (; k + 2 < bytes.size(); k += 3) {
        const unsigned v = static_cast<unsigned char>(bytes[k]) << 16 |
                           static_cast<unsigned char>(bytes[k + 1]) << 8 |
                           static_cast<unsigned char>(bytes[k + 2]);
        for (int s : {18, 12, 6, 0}) out += kAlphabet[(v >> s) & 63];
    }
    if (bytes.size() - k == 1) {
        const unsigned v = static_cast<unsigned char>(bytes[k]) << 16;
        out += std::string{kAlphabet[(v >> 18) & 63], kAlphabet[(v >> 12) & 63], '=', '='};
    } else if (bytes.size() - k == 2) {
        const unsigned v = static_cast<unsigned char>(bytes[k]) << 16 |
                           static_cast<unsigned char>(bytes[k + 1]) << 8;
        out += std::string{kAlphabet[(v >> 18) & 63], kAlphabet[(v >> 12) & 63],
                           kAlphabet[(v >> 6) & 63], '='};
    }
    return out;
}

TEST(CupctlSave, WritesTheDecodedBytes) {
    // Every byte value, and a length that needs padding.
    std::string bytes = "\x93NUMPY\x01\x00";
    for (int v = 0; v < 256; ++v) bytes.push_back(static_cast<char>(v));
    bytes += "tail!";
    FakeCupd server;
    server.onResult(
        "shot.data",
        {{"shape", {4, 8}}, {"dtype", "uint16"}, {"encoding", "base64"}, {"data", base64(bytes)}});
    const fs::path file = scratch("frame.npy");
    auto r =
        cupctl(server, "save 20260105-0007 frame " + file.string() + " --index 3 --format npy");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(readFile(file), bytes);
    EXPECT_FALSE(fs::exists(file.string() + ".part"));
    EXPECT_EQ(
        server.lastParams("shot.data"),
        Json({{"shot_id", "20260105-0007"}, {"item", "frame"}, {"index", 3}, {"format", "npy"}}));
    EXPECT_TRUE(contains(r.out, "saved frame 3 of shot 20260105-0007 (4x8 uint16, npy, " +
                                    std::to_string(bytes.size()) + " bytes) to " + file.string()))
        << r.out;
    fs::remove(file);

    auto toStdout = cupctl(server, "save 20260105-0007 raw -");
    ASSERT_EQ(toStdout.exitCode, 0) << toStdout.err;
    EXPECT_EQ(toStdout.out, bytes);
    EXPECT_TRUE(contains(toStdout.err, "saved raw of shot"));
}

TEST(CupctlSave, BadDataOrAMissingShotLeavesNoFile) {
    FakeCupd server;
    server.onResult(
        "shot.data",
        {{"shape", {1}}, {"dtype", "uint8"}, {"encoding", "base64"}, {"data", "QUJD*A=="}});
    const fs::path file = scratch("bad.npy");
    auto r = cupctl(server, "save s1 raw " + file.string());
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_TRUE(contains(r.err, "not valid base64")) << r.err;
    EXPECT_FALSE(fs::exists(file));

    server.onError("shot.data", -32004, "no shot 's1' (cupctl shots lists them)",
                   {{"what", "shot"}, {"shot_id", "s1"}});
    auto missing = cupctl(server, "save s1 raw " + file.string());
    EXPECT_EQ(missing.exitCode, 6);
    EXPECT_TRUE(contains(missing.err, "shot_id=s1")) << missing.err;
    EXPECT_FALSE(fs::exists(file));

    const fs::path noDir = scratch("no-such-dir") / "x.npy";
    server.onResult("shot.data", {{"encoding", "base64"}, {"data", "QUJD"}});
    auto unwritable = cupctl(server, "save s1 raw " + noDir.string());
    EXPECT_EQ(unwritable.exitCode, 1);
    EXPECT_TRUE(contains(unwritable.err, "cannot write")) << unwritable.err;
}

// ---- shot --show: pictures named after the shot, and only after a valid id -------------------

void servePictures(FakeCupd& server) {
    server.on("shot.data", [](const Json& p) {
        FakeCupd::Reply r;
        const std::string item = p.value("item", "");
        if (item == "angles") {
            r.error = FakeCupd::error(-32004, "shot has no angle picture (not analysed)",
                                      {{"what", "picture"}});
        } else {
            r.result = {{"encoding", "base64"}, {"data", base64("png of " + item)}};
        }
        return r;
    });
}

std::size_t countRequests(const FakeCupd& server, const std::string& method) {
    std::size_t n = 0;
    for (const Json& r : server.requests()) n += r["method"] == method ? 1 : 0;
    return n;
}

std::size_t filesUnder(const fs::path& root) {
    std::size_t n = 0;
    for (const auto& entry : fs::recursive_directory_iterator(root)) {
        n += entry.is_regular_file() ? 1 : 0;
    }
    return n;
}

TEST(CupctlShow, WritesThePicturesNamedAfterTheShot) {
    FakeCupd server;
    serveShots(server);
    servePictures(server);
    const fs::path dir = scratch("show");
    fs::create_directories(dir);
    auto r = cupctl(server, "shot --show --show-dir " + dir.string());
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const fs::path montage = dir / "20260105-120301-0007.montage.png";
    const fs::path streak = dir / "20260105-120301-0007.streak.png";
    EXPECT_EQ(readFile(montage), "png of montage");
    EXPECT_EQ(readFile(streak), "png of streak");
    EXPECT_EQ(filesUnder(dir), 2u);
    EXPECT_TRUE(contains(r.out, "montage: " + montage.string() + "\n")) << r.out;
    EXPECT_TRUE(contains(r.err, "no angles picture")) << r.err;
    fs::remove_all(dir);
}

// The names come from cupd: a reply must not make cupctl write outside --show-dir.
TEST(CupctlShow, RefusesAShotIdThatIsNotAValidId) {
    FakeCupd server;
    serveShots(server);
    servePictures(server);
    const fs::path root = scratch("show-root");
    const fs::path dir = root / "a" / "b";
    fs::create_directories(dir);
    const Json badIds[] = {"../../escaped", "../b/x", (root / "absolute").string(), "a/b", "",
                           ".hidden", "-rf", std::string(129, 'a'), "x\n", "caf\xc3\xa9", "a b",
                           "a\\b", 42, nullptr};
    for (const Json& id : badIds) {
        SCOPED_TRACE(id.dump());
        Json summary = cannedSummary();
        if (id.is_null()) {
            summary.erase("shot_id");
        } else {
            summary["shot_id"] = id;
        }
        server.on("shot.acquire", [summary](const Json&) { return shotWithProgress(summary); });
        const std::size_t before = countRequests(server, "shot.data");
        auto r = cupctl(server, "shot --show --show-dir " + dir.string());
        EXPECT_EQ(r.exitCode, 1) << r.err;
        EXPECT_TRUE(contains(r.err, id.is_null() ? "has no shot_id" : "not a valid shot id"))
            << r.err;
        EXPECT_EQ(countRequests(server, "shot.data"), before);  // nothing fetched, nothing written
        EXPECT_EQ(filesUnder(root), 0u);
    }
    // The longest valid id still works.
    Json summary = cannedSummary();
    summary["shot_id"] = "Z" + std::string(126, '-') + "_";
    server.on("shot.acquire", [summary](const Json&) { return shotWithProgress(summary); });
    auto r = cupctl(server, "shot --show --show-dir " + dir.string());
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(filesUnder(root), 2u);
    fs::remove_all(root);
}

TEST(CupctlShow, AResultThatIsNoObjectIsAFailureNotACrash) {
    FakeCupd server;
    serveShots(server);
    servePictures(server);
    server.onResult("shot.acquire", Json::array({1, 2}));
    const fs::path dir = scratch("show-odd");
    fs::create_directories(dir);
    auto r = cupctl(server, "shot --show --show-dir " + dir.string());
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_TRUE(contains(r.err, "cupctl shot: ")) << r.err;
    EXPECT_EQ(filesUnder(dir), 0u);
    fs::remove_all(dir);
}

// ---- shots, get, devices, stage, source, calibrate, call, events ----------------------------

TEST(CupctlCommands, ShotsAndGet) {
    FakeCupd server;
    Json older = cannedSummary();
    older["shot_id"] = "20260105-115900-0006";
    older["label"] = "";
    older["analysis"] = nullptr;
    server.onResult("shot.list", Json::array({cannedSummary(), older}));
    server.onResult("shot.get", cannedSummary());

    auto list = cupctl(server, "shots --limit 5");
    ASSERT_EQ(list.exitCode, 0) << list.err;
    EXPECT_EQ(server.lastParams("shot.list"), Json({{"limit", 5}}));
    std::istringstream lines(list.out);
    std::string header, first, second;
    std::getline(lines, header);
    std::getline(lines, first);
    std::getline(lines, second);
    EXPECT_TRUE(contains(header, "SHOT") && contains(header, "OMEGA deg/ps")) << header;
    EXPECT_TRUE(contains(first, "20260105-120301-0007") && contains(first, "1.2426 ± 0.0054") &&
                contains(first, "+0.12 %") && contains(first, "first light"))
        << first;
    EXPECT_TRUE(contains(second, "20260105-115900-0006") && contains(second, "n/a")) << second;
    EXPECT_EQ(Json::parse(cupctl(server, "shots --json").out).size(), 2u);

    auto get = cupctl(server, "get 20260105-120301-0007");
    ASSERT_EQ(get.exitCode, 0) << get.err;
    EXPECT_EQ(server.lastParams("shot.get"), Json({{"shot_id", "20260105-120301-0007"}}));
    EXPECT_TRUE(contains(get.out, "1.2426 ± 0.0054 deg/ps (model-fit)")) << get.out;
    EXPECT_EQ(Json::parse(cupctl(server, "get x --json").out), cannedSummary());
}

TEST(CupctlCommands, DevicesTable) {
    FakeCupd server;
    const Json devices = Json::parse(R"([
        {"name": "camera", "kind": "camera", "backend": "sim", "state": "connected",
         "address": "127.0.0.1:3956", "info": {"model": "Fake"}},
        {"name": "stage", "kind": "stage", "backend": "modbus", "state": "disconnected",
         "address": "127.0.0.1:1502", "info": {}}])");
    server.onResult("devices.list", devices);
    auto r = cupctl(server, "devices");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(contains(r.out, "NAME     KIND    BACKEND   STATE         ADDRESS\n")) << r.out;
    EXPECT_TRUE(contains(r.out, "stage    stage   modbus    disconnected  127.0.0.1:1502\n"))
        << r.out;
    EXPECT_EQ(Json::parse(cupctl(server, "devices --json").out), devices);
}

TEST(CupctlCommands, StageAndSource) {
    FakeCupd server;
    const Json stage = {{"position_um", 4.4969},
                        {"delay_fs", 30.0},
                        {"zero_position_um", 0.0},
                        {"moving", false},
                        {"homed", true}};
    server.onResult("stage.move", stage);
    server.onResult("stage.get", stage);
    auto moved = cupctl(server, "stage move --delay-fs 30");
    ASSERT_EQ(moved.exitCode, 0) << moved.err;
    EXPECT_EQ(server.lastParams("stage.move"), Json({{"delay_fs", 30.0}, {"wait", true}}));
    EXPECT_TRUE(contains(moved.out, "delay_fs          30\n")) << moved.out;
    EXPECT_TRUE(contains(moved.out, "homed             true\n")) << moved.out;
    ASSERT_EQ(cupctl(server, "stage move --position-um 12.5 --no-wait").exitCode, 0);
    EXPECT_EQ(server.lastParams("stage.move"), Json({{"position_um", 12.5}, {"wait", false}}));
    EXPECT_EQ(Json::parse(cupctl(server, "stage get --json").out), stage);

    const Json source = {{"l1", 2},
                         {"l2", -2},
                         {"tau_ps", 40.0},
                         {"tau0_fs", 48.0},
                         {"wavelength_nm", 800.0},
                         {"beam_radius_um", nullptr}};
    server.onResult("source.configure", source);
    server.onResult("source.get", source);
    auto set = cupctl(server, "source set --l1 2 --l2 -2 --tau-ps 40 --tau0-fs 48");
    ASSERT_EQ(set.exitCode, 0) << set.err;
    EXPECT_EQ(server.lastParams("source.configure"),
              Json({{"l1", 2}, {"l2", -2}, {"tau_ps", 40.0}, {"tau0_fs", 48.0}}));
    EXPECT_TRUE(contains(set.out, "l2              -2\n")) << set.out;
    EXPECT_TRUE(contains(set.out, "beam_radius_um  n/a\n")) << set.out;
    ASSERT_EQ(cupctl(server, "source set --tau-ps 25").exitCode, 0);
    EXPECT_EQ(server.lastParams("source.configure"), Json({{"tau_ps", 25.0}}));
    auto get = cupctl(server, "source get");
    EXPECT_EQ(get.exitCode, 0);
    EXPECT_TRUE(contains(get.out, "wavelength_nm   800\n")) << get.out;
}

TEST(CupctlCommands, Calibrate) {
    FakeCupd server;
    server.onResult(
        "calibrate.dark",
        {{"time", "2026-01-05T12:00:00Z"}, {"frames", 8}, {"mean_adu", 99.75}, {"std_adu", 3.25}});
    server.onResult("calibrate.mask", {{"time", "2026-01-05T12:01:00Z"},
                                       {"frames", 16},
                                       {"shift_px", {0.25, -0.5}},
                                       {"blur_px_estimate", 1.2},
                                       {"rotation_deg", 0.5},
                                       {"scale", {1.01, 1.02}},
                                       {"correlation_with_nominal", 0.93}});
    auto dark = cupctl(server, "calibrate dark --frames 8");
    ASSERT_EQ(dark.exitCode, 0) << dark.err;
    EXPECT_EQ(server.lastParams("calibrate.dark"), Json({{"frames", 8}}));
    EXPECT_TRUE(contains(dark.out, "mean_adu  99.75\n")) << dark.out;
    auto mask = cupctl(server, "calibrate mask");
    ASSERT_EQ(mask.exitCode, 0) << mask.err;
    EXPECT_EQ(server.lastParams("calibrate.mask"), Json::object());
    EXPECT_TRUE(contains(mask.out, "shift_px                  [0.25, -0.5]\n")) << mask.out;
    EXPECT_TRUE(contains(mask.out, "rotation_deg              0.5\n")) << mask.out;
    EXPECT_TRUE(contains(mask.out, "scale                     [1.01, 1.02]\n")) << mask.out;
    server.onResult("calibrate.gain", {{"gain_adu_per_e", 0.5}, {"excess_noise_factor", 1.5}});
    auto gain = cupctl(server, "calibrate gain --frames 3");
    ASSERT_EQ(gain.exitCode, 0) << gain.err;
    EXPECT_EQ(server.lastParams("calibrate.gain"), Json({{"frames", 3}}));
    EXPECT_TRUE(contains(gain.out, "excess_noise_factor")) << gain.out;
    server.onResult("calibrate.sweep", {{"rows_per_ps", 0.515}, {"nonlinearity", 0.02}});
    auto sweep = cupctl(server, "calibrate sweep --frames 2 --etalon-spacing-ps 10");
    ASSERT_EQ(sweep.exitCode, 0) << sweep.err;
    EXPECT_EQ(server.lastParams("calibrate.sweep"),
              Json({{"frames", 2}, {"etalon_spacing_ps", 10.0}}));
    EXPECT_TRUE(contains(sweep.out, "rows_per_ps")) << sweep.out;
    auto plain = cupctl(server, "calibrate sweep");
    ASSERT_EQ(plain.exitCode, 0) << plain.err;
    EXPECT_EQ(server.lastParams("calibrate.sweep"), Json::object()) << "the config's etalon";
    auto psf = cupctl(server, "calibrate psf");  // not served: as an older daemon would answer
    EXPECT_EQ(psf.exitCode, 2);
    EXPECT_TRUE(contains(psf.err, "cupd has no method 'calibrate.psf'")) << psf.err;
}

TEST(CupctlCommands, CallPassesParamsThrough) {
    FakeCupd server;
    server.onResult("sweep.start", {{"sweep_id", "sw-1"}});
    auto r =
        cupctl(server, R"(call sweep.start '{"delays_fs":[10,20],"shots_per_point":2}' --json)");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(Json::parse(r.out), Json({{"sweep_id", "sw-1"}}));
    EXPECT_EQ(server.lastParams("sweep.start"),
              Json::parse(R"({"delays_fs":[10,20],"shots_per_point":2})"));
}

TEST(CupctlCommands, TokenFileLogsInFirst) {
    FakeCupd server;
    server.onResult("auth.login", {{"role", "operator"}});
    server.onResult("system.status", {{"state", "idle"}});
    const fs::path token = scratch("token");
    std::ofstream(token) << "s3cret\n";
    auto r = cupctl(server, "--token-file " + token.string() + " status --json");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto requests = server.requests();
    ASSERT_EQ(requests.size(), 2u);
    EXPECT_EQ(requests[0]["method"], "auth.login");
    EXPECT_EQ(requests[0]["params"], Json({{"token", "s3cret"}}));
    fs::remove(token);

    server.onError("auth.login", -32005, "wrong token", {{"peer", "127.0.0.9"}});
    std::ofstream(token) << "wrong\n";
    auto denied = cupctl(server, "--token-file " + token.string() + " status");
    EXPECT_EQ(denied.exitCode, 7) << denied.err;
    fs::remove(token);
}

TEST(CupctlCommands, EventsFollowsTheStreamUntilItEnds) {
    FakeCupd server;
    server.on("events.subscribe", [](const Json&) {
        FakeCupd::Reply r;
        r.result = {{"topics", {"shot.done", "device.state"}}, {"snapshot", {{"state", "idle"}}}};
        r.eventsAfter = {
            FakeCupd::event("shot.done", 1, {{"shot_id", "a"}}),
            FakeCupd::event("device.state", 1, {{"name", "stage"}, {"state", "moving"}}),
            FakeCupd::event("shot.done", 2, {{"shot_id", "b"}})};
        r.closeAfter = true;  // as a daemon that shuts down
        return r;
    });
    auto r = cupctl(server, "events shot.done device.state");
    EXPECT_EQ(server.lastParams("events.subscribe"),
              Json({{"topics", {"shot.done", "device.state"}}}));
    std::istringstream lines(r.out);
    std::string line;
    std::vector<Json> seen;
    while (std::getline(lines, line)) seen.push_back(Json::parse(line));
    ASSERT_EQ(seen.size(), 3u) << r.out;
    EXPECT_EQ(seen[0]["topic"], "shot.done");
    EXPECT_EQ(seen[1]["data"]["state"], "moving");
    EXPECT_EQ(seen[2]["seq"], 2);
    EXPECT_EQ(r.exitCode, 3);
    EXPECT_TRUE(contains(r.err, "the connection to cupd was lost")) << r.err;
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
