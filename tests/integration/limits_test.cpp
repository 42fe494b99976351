// The daemon's bounds on its sockets, over real connections: how many clients, how long a line
// may take, how long an observer may idle, what happens when descriptors run out; one daemon
// per data dir; the Unix socket's role and file. None of these daemons runs the simulated lab
// (fast, and no camera address to share).
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <cup/client/rpc_client.h>

#include "daemon_process.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using client::Json;
using client::RpcClient;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

constexpr const char* kToken = "limits-test-token-0123456789abcdef";

Json withoutLab(Json overrides) {
    Json base{{"sim", nullptr}};
    base.merge_patch(overrides);
    return base;
}

RpcClient connectOrFail(std::uint16_t port, const std::string& from = {}) {
    auto c = RpcClient::connectTcp("127.0.0.1", port, milliseconds(5000), from);
    EXPECT_TRUE(c) << (c ? "" : c.error().message);
    return c ? std::move(*c) : RpcClient();
}

// The one error line a closing daemon sends, then the end of the stream.
Json errorLineThenEof(RpcClient& client, milliseconds timeout) {
    auto line = client.readLine(timeout);
    if (!line) {
        ADD_FAILURE() << "no error line: " << line.error().message;
        return Json();
    }
    Json reply = Json::parse(*line, nullptr, false);
    auto after = client.readLine(timeout);
    EXPECT_FALSE(after) << "still open after the error line; next: " << *after;
    if (!after) {
        EXPECT_EQ(after.error().code, ErrorCode::kDeviceUnavailable) << after.error().message;
    }
    return reply;
}

std::size_t occurrences(const std::string& text, const std::string& what) {
    std::size_t count = 0;
    for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
        ++count;
    }
    return count;
}

// Seconds of CPU the process has used (all its threads).
double cpuSeconds(pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // Fields after the command name (which may hold spaces) start after the last ')'.
    std::istringstream fields(text.substr(text.rfind(')') + 2));
    std::string field;
    double ticks = 0;
    for (int k = 3; fields >> field; ++k) {
        if (k == 14 || k == 15) ticks += std::stod(field);  // utime, stime
        if (k == 15) break;
    }
    return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

bool waitForOutput(DaemonProcess& d, const std::string& what, milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
        if (d.output().find(what) != std::string::npos) return true;
        if (!d.running()) break;
        // output() polls without waiting; a short pause paces the loop, it decides nothing.
        std::this_thread::sleep_for(milliseconds(20));
    }
    return d.output().find(what) != std::string::npos;
}

std::string infoRequest(int id) {
    return R"({"jsonrpc":"2.0","method":"system.info","id":)" + std::to_string(id) + "}\n";
}

TEST(Limits, ConnectionsBeyondTheLimitGetOneErrorLineAndAreClosed) {
    DaemonProcess d(withoutLab({{"limits", {{"max_connections", 4}}}}));
    ASSERT_TRUE(d.start()) << d.output();
    std::vector<RpcClient> served;
    for (int k = 0; k < 4; ++k) {
        served.push_back(connectOrFail(d.port()));
        // Answered: the daemon has taken this one before the next arrives.
        ASSERT_TRUE(served.back().call("system.info")) << "connection " << k;
    }
    RpcClient extra = connectOrFail(d.port());
    Json refusal = errorLineThenEof(extra, milliseconds(5000));
    EXPECT_EQ(refusal["error"]["code"], static_cast<int>(ErrorCode::kLimitExceeded)) << refusal;
    EXPECT_NE(refusal["error"]["message"].get<std::string>().find("limits.max_connections"),
              std::string::npos)
        << refusal;
    EXPECT_EQ(refusal["error"]["data"]["field"], "limits.max_connections");
    EXPECT_EQ(refusal["error"]["data"]["limit"], 4);
    EXPECT_TRUE(refusal["id"].is_null());
    for (auto& c : served) EXPECT_TRUE(c.call("system.status"));  // the four are unharmed

    // A slot that frees is taken again; the daemon sees the close a moment after the client
    // makes it, so a refusal meanwhile is retried until the deadline.
    served.front().close();
    const auto deadline = Clock::now() + milliseconds(10000);
    bool accepted = false;
    while (!accepted && Clock::now() < deadline) {
        RpcClient next = connectOrFail(d.port());
        accepted = static_cast<bool>(next.call("system.info", Json::object(), milliseconds(2000)));
    }
    EXPECT_TRUE(accepted) << d.output();
    EXPECT_EQ(occurrences(d.output(), "limits.max_connections"), 1u)
        << "refusals are logged once per episode:\n" << d.output();
}

TEST(Limits, APartialLineIsClosedAfterTheLineTimeoutForEveryone) {
    DaemonProcess d(withoutLab({{"limits", {{"line_timeout_ms", 300}}}}));
    ASSERT_TRUE(d.start()) << d.output();
    RpcClient bystander = connectOrFail(d.port());
    RpcClient slow = connectOrFail(d.port());  // loopback: an operator, which does not matter
    const auto sent = Clock::now();
    // A whole request, answered; then a line begun and never ended.
    ASSERT_TRUE(slow.sendRaw(infoRequest(1) + R"({"jsonrpc":"2.0","method":"syst)"));
    auto answer = slow.readLine(milliseconds(5000));
    ASSERT_TRUE(answer) << answer.error().message;
    EXPECT_EQ(Json::parse(*answer)["id"], 1);
    Json closing = errorLineThenEof(slow, milliseconds(5000));
    const auto elapsed = Clock::now() - sent;
    EXPECT_EQ(closing["error"]["code"], static_cast<int>(ErrorCode::kTimeout)) << closing;
    EXPECT_NE(closing["error"]["message"].get<std::string>().find("limits.line_timeout_ms"),
              std::string::npos)
        << closing;
    EXPECT_GE(elapsed, milliseconds(300));
    EXPECT_LT(elapsed, milliseconds(4000));
    EXPECT_TRUE(bystander.call("system.status"));
}

TEST(Limits, IdleObserverIsClosedButOperatorsAndLoggedInPeersAreNot) {
    TempDir dir;
    const std::string tokenPath = dir.path() + "/token";
    std::ofstream(tokenPath) << kToken << "\n";
    ::chmod(tokenPath.c_str(), 0600);
    // Only 127.0.0.1 is trusted: clients bound to 127.0.0.9 and .10 are observers.
    DaemonProcess d(
        withoutLab({{"access", {{"trusted", {"127.0.0.1/32"}}, {"token_file", tokenPath}}},
                    {"limits", {{"idle_timeout_ms", 400}}}}));
    ASSERT_TRUE(d.start()) << d.output();
    // Each of these is idle from its last request on; the observer's request comes last, so
    // by the time it is closed the others have been idle longer than the timeout.
    RpcClient trusted = connectOrFail(d.port());
    ASSERT_TRUE(trusted.call("system.info"));
    RpcClient loggedIn = connectOrFail(d.port(), "127.0.0.10");
    auto login = loggedIn.call("auth.login", Json{{"token", kToken}});
    ASSERT_TRUE(login) << login.error().message;
    ASSERT_EQ((*login)["role"], "operator");
    RpcClient observer = connectOrFail(d.port(), "127.0.0.9");
    const auto lastRequest = Clock::now();  // before sending: the daemon's clock starts later
    ASSERT_TRUE(observer.call("system.info"));

    Json closing = errorLineThenEof(observer, milliseconds(5000));
    EXPECT_GE(Clock::now() - lastRequest, milliseconds(400));
    EXPECT_EQ(closing["error"]["code"], static_cast<int>(ErrorCode::kTimeout)) << closing;
    EXPECT_NE(closing["error"]["message"].get<std::string>().find("limits.idle_timeout_ms"),
              std::string::npos)
        << closing;
    EXPECT_TRUE(trusted.call("system.status")) << d.output();
    EXPECT_TRUE(loggedIn.call("system.status")) << d.output();
}

TEST(Limits, RunningOutOfDescriptorsPausesAcceptingWithoutSpinning) {
    DaemonProcess d(withoutLab({{"limits", {{"max_connections", 1000}}}}));
    d.limitOpenFiles(64);
    ASSERT_TRUE(d.start()) << d.output();
    RpcClient first = connectOrFail(d.port());
    ASSERT_TRUE(first.call("system.info"));

    // Connect until one is not served: the kernel completes the handshake, but the daemon
    // cannot accept it. That connection's two-second wait (the served ones answer in
    // milliseconds) is also the window in which a daemon spinning on its listener would burn
    // most of two seconds of CPU.
    std::vector<RpcClient> served;
    std::optional<RpcClient> waiting;
    double cpuDuringWait = 0;
    for (int k = 0; k < 200 && !waiting; ++k) {
        RpcClient c = connectOrFail(d.port());
        ASSERT_TRUE(c.connected());
        ASSERT_TRUE(c.sendRaw(infoRequest(100 + k)));
        const double cpuBefore = cpuSeconds(d.pid());
        auto reply = c.readLine(milliseconds(2000));
        if (reply) {
            served.push_back(std::move(c));
            continue;
        }
        ASSERT_EQ(reply.error().code, ErrorCode::kTimeout) << reply.error().message;
        cpuDuringWait = cpuSeconds(d.pid()) - cpuBefore;
        waiting = std::move(c);
    }
    ASSERT_TRUE(waiting) << "200 connections and descriptors never ran out\n" << d.output();
    ASSERT_FALSE(served.empty());
    EXPECT_LT(cpuDuringWait, 0.1) << "the daemon spun while it could not accept";
    // Existing connections are served meanwhile.
    EXPECT_TRUE(first.call("system.status", Json::object(), milliseconds(2000)));
    ASSERT_TRUE(waitForOutput(d, "cannot accept connections", milliseconds(5000))) << d.output();
    EXPECT_EQ(occurrences(d.output(), "cannot accept connections"), 1u) << d.output();

    // A connection that closes frees a descriptor: the waiting one is taken and answered.
    served.back().close();
    auto late = waiting->readLine(milliseconds(5000));
    ASSERT_TRUE(late) << late.error().message << "\n" << d.output();
    EXPECT_EQ(Json::parse(*late)["result"]["name"], "cupd");
    EXPECT_TRUE(waitForOutput(d, "accepting connections again", milliseconds(5000)))
        << d.output();
}

TEST(Limits, OneDaemonPerDataDir) {
    DaemonProcess first(withoutLab(Json::object()));
    ASSERT_TRUE(first.start()) << first.output();
    const pid_t holder = first.pid();
    DaemonProcess second(withoutLab(Json::object()));
    second.useDataDir(first.dataDir());
    EXPECT_FALSE(second.start());
    EXPECT_EQ(second.exitStatus(), 1) << second.output();
    EXPECT_NE(second.output().find(first.dataDir()), std::string::npos) << second.output();
    EXPECT_NE(second.output().find("pid " + std::to_string(holder)), std::string::npos)
        << second.output();
    RpcClient c = connectOrFail(first.port());
    EXPECT_TRUE(c.call("system.status"));  // the first one is untouched

    // A daemon that dies however it dies leaves no lock behind.
    first.kill9();
    DaemonProcess third(withoutLab(Json::object()));
    third.useDataDir(first.dataDir());
    EXPECT_TRUE(third.start()) << third.output();
}

TEST(Limits, UnixSocketPeersAreOperatorsUnlessTheConfigSaysAdmin) {
    TempDir dir;
    const std::string path = dir.path() + "/cupd.sock";
    DaemonProcess d(withoutLab({{"unix_socket", path}}));
    ASSERT_TRUE(d.start()) << d.output();
    struct stat info {};
    ASSERT_EQ(::lstat(path.c_str(), &info), 0);
    EXPECT_TRUE(S_ISSOCK(info.st_mode));
    EXPECT_EQ(info.st_mode & 0777, 0600u);
    auto local = RpcClient::connectUnix(path);
    ASSERT_TRUE(local) << local.error().message;
    EXPECT_TRUE(local->call("lock.acquire", Json{{"owner", "unix"}}));  // operator may
    auto denied = local->call("system.shutdown");
    ASSERT_FALSE(denied);
    EXPECT_EQ(denied.error().code, ErrorCode::kUnauthorized) << denied.error().describe();
    EXPECT_EQ(d.stop(), 0) << d.output();
    EXPECT_NE(::lstat(path.c_str(), &info), 0) << "the socket file is removed at exit";

    DaemonProcess admin(withoutLab({{"unix_socket", path}, {"access", {{"unix_role", "admin"}}}}));
    ASSERT_TRUE(admin.start()) << admin.output();
    auto root = RpcClient::connectUnix(path);
    ASSERT_TRUE(root) << root.error().message;
    EXPECT_TRUE(root->call("system.shutdown"));
    EXPECT_EQ(admin.waitExit(milliseconds(10000)), 0) << admin.output();
}

TEST(Limits, TheSocketPathIsReplacedOnlyWhenItHoldsAStaleSocket) {
    TempDir dir;
    // A regular file is somebody's data: refused, named, untouched.
    const std::string filePath = dir.path() + "/not-a-socket";
    std::ofstream(filePath) << "precious\n";
    DaemonProcess onFile(withoutLab({{"unix_socket", filePath}}));
    EXPECT_FALSE(onFile.start());
    EXPECT_EQ(onFile.exitStatus(), 2) << onFile.output();
    EXPECT_NE(onFile.output().find(filePath), std::string::npos) << onFile.output();
    EXPECT_NE(onFile.output().find("regular file"), std::string::npos) << onFile.output();
    std::ifstream kept(filePath);
    std::string content;
    std::getline(kept, content);
    EXPECT_EQ(content, "precious");

    // A socket nobody listens on (a crash's leftover) is replaced.
    const std::string stalePath = dir.path() + "/stale.sock";
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, stalePath.c_str(), sizeof address.sun_path - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
    ::close(fd);  // the file stays, with no one behind it
    DaemonProcess onStale(withoutLab({{"unix_socket", stalePath}}));
    ASSERT_TRUE(onStale.start()) << onStale.output();
    auto local = RpcClient::connectUnix(stalePath);
    ASSERT_TRUE(local) << local.error().message;
    EXPECT_TRUE(local->call("system.info"));

    // A socket someone listens on is that daemon's: a second one is refused and it serves on.
    DaemonProcess onLive(withoutLab({{"unix_socket", stalePath}}));
    EXPECT_FALSE(onLive.start());
    EXPECT_EQ(onLive.exitStatus(), 2) << onLive.output();
    EXPECT_NE(onLive.output().find(stalePath), std::string::npos) << onLive.output();
    EXPECT_TRUE(local->call("system.status"));
    auto again = RpcClient::connectUnix(stalePath);
    ASSERT_TRUE(again) << again.error().message;
    EXPECT_TRUE(again->call("system.info"));
}

TEST(Limits, BadValuesNameTheKey) {
    const std::vector<std::pair<Json, std::string>> cases = {
        {{{"limits", {{"max_connections", 0}}}}, "limits.max_connections"},
        {{{"limits", {{"line_timeout_ms", 5}}}}, "limits.line_timeout_ms"},
        {{{"limits", {{"idle_timeout_ms", -1}}}}, "limits.idle_timeout_ms"},
        {{{"access", {{"unix_role", "root"}}}}, "access.unix_role"},
    };
    for (const auto& [overrides, key] : cases) {
        DaemonProcess d(withoutLab(overrides));
        EXPECT_FALSE(d.start()) << key;
        EXPECT_EQ(d.exitStatus(), 2) << d.output();
        EXPECT_NE(d.output().find(key), std::string::npos) << d.output();
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
