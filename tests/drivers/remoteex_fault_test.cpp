// The simulated unit's errors, asynchronous messages and faults, through the remoteex driver:
// the right error, no hang past the timeout (measured, generous bound, no sleeps), recovery.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <map>

#include <cup/drivers/remoteex_protocol.h>

#include "streak_test_fixture.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using drivers::DeviceState;
using drivers::StreakMode;
using drivers::StreakUnitSettings;

// A bare TCP client, to ask the simulated unit things the driver never would.
class RawClient {
public:
    explicit RawClient(std::uint16_t port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in address{};
        address.sin_family = AF_INET;
        address.sin_port = htons(port);
        inet_pton(AF_INET, "127.0.0.1", &address.sin_addr);
        connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0;
    }
    ~RawClient() { ::close(fd_); }
    bool connected() const { return connected_; }

    std::string line(std::chrono::milliseconds timeout = 1000ms) {
        const auto until = Clock::now() + timeout;
        while (Clock::now() < until) {
            if (auto next = lines_.next()) return *next;
            pollfd readable{fd_, POLLIN, 0};
            if (::poll(&readable, 1, 50) <= 0) continue;
            char buffer[512];
            const ssize_t got = ::recv(fd_, buffer, sizeof buffer, 0);
            if (got <= 0) return "<closed>";
            lines_.append(std::string_view(buffer, static_cast<std::size_t>(got)));
        }
        return "<timeout>";
    }
    std::string ask(const std::string& command) {
        const std::string bytes = command + "\r";
        ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
        return line();
    }

private:
    int fd_ = -1;
    bool connected_ = false;
    drivers::remoteex::LineSplitter lines_;
};

TEST_F(RemoteExTest, ServerAnswersLikeAUnit) {
    RawClient client(server_->port());
    ASSERT_TRUE(client.connected());
    EXPECT_EQ(client.line(), "RemoteEx Ready");
    EXPECT_EQ(client.ask("DevParamGet(Streakcamera,MCP Gain)"), "3,DevParamGet");  // no AppStart
    EXPECT_EQ(client.ask("AppStart()"), "0,AppStart");
    EXPECT_EQ(client.ask("DevParamGet(Streakcamera,MCP Gain"), "1,DevParamGet");
    EXPECT_EQ(client.ask("Teleport()"), "2,Teleport");
    EXPECT_EQ(client.ask("DevParamGet(Streakcamera,Sweep Colour)"), "2,DevParamGet");
    EXPECT_EQ(client.ask("DevParamGet(Delaybox,MCP Gain)"), "2,DevParamGet");
    EXPECT_EQ(client.ask("DevParamSet(Streakcamera,MCP Gain)"), "6,DevParamSet");
    EXPECT_EQ(client.ask("DevParamSet(Streakcamera,MCP Gain,64)"), "10,DevParamSet");
    EXPECT_EQ(client.ask("DevParamSet(Streakcamera,Time Range,3 ns)"), "10,DevParamSet");
    EXPECT_EQ(client.ask("DevParamSet(Streakcamera,MCP Gain,12)"), "0,DevParamSet");
    EXPECT_EQ(client.ask("devparamget(Streakcamera,MCP Gain)"), "0,DevParamGet,12");
    EXPECT_EQ(client.ask("DevParamInfoEx(Streakcamera,MCP Gain)"),
              "0,DevParamInfoEx,MCP Gain,12,1,1,1,0,63,1");
    EXPECT_EQ(server_->settings().mcpGain, 12);

    RawClient data(server_->dataPort());
    ASSERT_TRUE(data.connected());
    EXPECT_EQ(data.line(), "RemoteEx Data Ready");
}

TEST_F(RemoteExTest, ErrorCodesBecomeTypedErrors) {
    const std::map<int, ErrorCode> expected = {
        {1, ErrorCode::kInternal},      {2, ErrorCode::kInternal},
        {3, ErrorCode::kInvalidState},  {6, ErrorCode::kInternal},
        {7, ErrorCode::kDeviceFault},   {8, ErrorCode::kDeviceFault},
        {9, ErrorCode::kDeviceFault},   {10, ErrorCode::kInvalidParams}};
    auto unit = connectedUnit();
    for (const auto& [code, cupCode] : expected) {
        server_->failNext(code);
        auto refused = unit->readBack();
        ASSERT_FALSE(refused) << "code " << code;
        EXPECT_EQ(refused.error().code, cupCode) << "code " << code << ": "
                                                 << refused.error().message;
        EXPECT_EQ(std::get<std::int64_t>(refused.error().data.at("remoteex_code")), code);
        EXPECT_NE(refused.error().message.find(drivers::remoteex::describe(code)),
                  std::string::npos);
        // A device fault needs a reconnect; the others leave the unit usable.
        if (cupCode == ErrorCode::kDeviceFault) {
            EXPECT_EQ(unit->state(), DeviceState::kFault);
            ASSERT_TRUE(unit->reconnect());
        } else {
            EXPECT_EQ(unit->state(), DeviceState::kReady) << "code " << code;
        }
    }
    EXPECT_TRUE(unit->readBack());
}

TEST_F(RemoteExTest, AsyncMessagesReachTheListenerAndAnswerNoCommand) {
    auto unit = connectedUnit();
    std::atomic<int> heard{0};
    unit->setMessageListener([&](const drivers::StreakUnitMessage&) { heard.fetch_add(1); });
    // Both arrive just before the replies to the next command: neither may be taken for them.
    server_->setLatency(50ms, 1);
    server_->sendAsync(4, "Livemonitor", {"7"});
    server_->sendAsync(5, "Message", {"sweep ready"});
    auto readBack = unit->readBack();
    ASSERT_TRUE(readBack) << readBack.error().message;
    EXPECT_EQ(readBack->mode, StreakMode::kFocus);
    EXPECT_TRUE(eventually([&] { return heard.load() == 2; }, 1000ms));
    const auto messages = unit->messages();
    ASSERT_EQ(messages.size(), 2u);
    EXPECT_EQ(messages[0].code, 4);
    EXPECT_EQ(messages[0].name, "Livemonitor");
    EXPECT_EQ(messages[0].values, (std::vector<std::string>{"7"}));
    EXPECT_EQ(messages[1].code, 5);
    EXPECT_EQ(unit->state(), DeviceState::kReady);
}

TEST_F(RemoteExTest, NoReplyTimesOutWithinItsDeadline) {
    auto unit = connectedUnit();
    server_->dropReplies(1);
    const auto start = Clock::now();
    auto lost = unit->readBack();
    const auto elapsed = elapsedMs(start);
    ASSERT_FALSE(lost);
    EXPECT_EQ(lost.error().code, ErrorCode::kDeviceFault) << lost.error().message;
    const auto reported = std::get<std::int64_t>(lost.error().data.at("timeout_ms"));
    EXPECT_GE(reported, kTimeout.count() - 50);  // the budget left when the command went out
    EXPECT_LE(reported, kTimeout.count());
    EXPECT_GE(elapsed, kTimeout.count() - 20);
    EXPECT_LT(elapsed, kTimeout.count() + kSlack);
    EXPECT_EQ(unit->state(), DeviceState::kFault);
    ASSERT_TRUE(unit->reconnect());
    EXPECT_TRUE(unit->readBack());
}

TEST_F(RemoteExTest, LatencyWithinTheTimeoutIsWaitedFor) {
    auto unit = connectedUnit();
    server_->setLatency(60ms, 1);
    const auto start = Clock::now();
    auto slow = unit->limits();
    ASSERT_TRUE(slow) << slow.error().message;
    EXPECT_GE(elapsedMs(start), 60);
    EXPECT_EQ(unit->state(), DeviceState::kReady);
}

TEST_F(RemoteExTest, LateReplyAfterATimeoutNeverAnswersTheNextCommand) {
    auto unit = connectedUnit();
    ASSERT_TRUE(unit->configure(StreakUnitSettings{64e-12, 0, StreakMode::kFocus, {}}));
    server_->setLatency(800ms, 1);  // the answer to the first get comes after its timeout
    const auto start = Clock::now();
    auto late = unit->readBack();
    ASSERT_FALSE(late);
    EXPECT_LT(elapsedMs(start), kTimeout.count() + kSlack);
    ASSERT_TRUE(unit->reconnect());  // a new connection: the late line goes to the old one
    StreakUnitSettings operate{500e-12, 20, StreakMode::kOperate, drivers::Shutter::kOpen};
    auto applied = unit->configure(operate);
    ASSERT_TRUE(applied) << applied.error().message;
    EXPECT_EQ(*applied, operate);
}

TEST_F(RemoteExTest, StaleRepliesAreSkipped) {
    auto unit = connectedUnit();
    ASSERT_TRUE(unit->limits());  // the unit's last reply is now a DevParamInfoEx
    server_->sendStaleReplies(1);  // …and it sends that again before the next one
    ASSERT_TRUE(unit->safeStop());
    EXPECT_EQ(server_->settings().mcpGain, 0);
    EXPECT_EQ(unit->state(), DeviceState::kReady);
    auto readBack = unit->readBack();
    ASSERT_TRUE(readBack) << readBack.error().message;
    EXPECT_EQ(readBack->mcpGain, 0);
}

TEST_F(RemoteExTest, ProtocolErrorIsADeviceFault) {
    auto unit = connectedUnit();
    server_->sendProtocolErrors(1);
    const auto start = Clock::now();
    auto garbled = unit->readBack();
    ASSERT_FALSE(garbled);
    EXPECT_EQ(garbled.error().code, ErrorCode::kDeviceFault);
    EXPECT_NE(garbled.error().message.find("protocol error"), std::string::npos)
        << garbled.error().message;
    EXPECT_LT(elapsedMs(start), kTimeout.count());  // not a timeout: it fails at once
    EXPECT_EQ(unit->state(), DeviceState::kFault);
    ASSERT_TRUE(unit->reconnect());
    EXPECT_TRUE(unit->readBack());
}

TEST_F(RemoteExTest, DisconnectRaisesTheFaultWithoutACall) {
    auto unit = connectedUnit();
    server_->disconnectClients();
    EXPECT_TRUE(eventually([&] { return unit->state() == DeviceState::kFault; }, 1000ms));
    EXPECT_NE(unit->lastError().find("connection lost"), std::string::npos) << unit->lastError();
    const auto start = Clock::now();
    EXPECT_FALSE(unit->readBack());
    EXPECT_LT(elapsedMs(start), 100);
    auto report = unit->reconnect();
    ASSERT_TRUE(report) << report.error().message;
    EXPECT_TRUE(unit->readBack());
}

TEST_F(RemoteExTest, NothingListeningIsUnavailable) {
    auto config = driverConfig();
    const std::uint16_t port = server_->port();
    server_.reset();
    config.port = port;
    config.dataPort = 0;
    auto unit = drivers::makeRemoteExStreakUnit(config);
    const auto start = Clock::now();
    auto connected = unit->connect();
    ASSERT_FALSE(connected);
    EXPECT_EQ(connected.error().code, ErrorCode::kDeviceUnavailable) << connected.error().message;
    EXPECT_LT(elapsedMs(start), kTimeout.count() + kSlack);
    EXPECT_EQ(unit->state(), DeviceState::kDisconnected);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
