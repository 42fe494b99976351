// Roles over real sockets: trusted = 127.0.0.1/32, so a client bound to 127.0.0.9 is an
// untrusted peer on loopback.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <fstream>

#include <cup/client/rpc_client.h>

#include "daemon_process.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using client::Json;
using client::RpcClient;

constexpr const char* kToken = "s3cret-token-for-tests-0123456789";

class Access : public ::testing::Test {
protected:
    void SetUp() override {
        tokenPath_ = dir_.path() + "/token";
        std::ofstream(tokenPath_) << kToken << "\n";
        ::chmod(tokenPath_.c_str(), 0600);
    }
    Json config() const {
        return {{"access", {{"trusted", {"127.0.0.1/32"}}, {"token_file", tokenPath_}}}};
    }
    TempDir dir_;
    std::string tokenPath_;
};

TEST_F(Access, UntrustedPeerIsObserverUntilLogin) {
    DaemonProcess d(config());
    ASSERT_TRUE(d.start()) << d.output();
    auto outsider = RpcClient::connectTcp("127.0.0.1", d.port(), std::chrono::milliseconds(5000),
                                          "127.0.0.9");
    ASSERT_TRUE(outsider) << outsider.error().message;
    EXPECT_TRUE(outsider->call("system.info"));  // observers may read
    auto denied = outsider->call("lock.acquire", Json{{"owner", "me"}});
    ASSERT_FALSE(denied);
    EXPECT_EQ(denied.error().code, ErrorCode::kUnauthorized);
    EXPECT_NE(denied.error().message.find("auth.login"), std::string::npos);

    auto login = outsider->call("auth.login", Json{{"token", kToken}});
    ASSERT_TRUE(login) << login.error().message;
    EXPECT_EQ((*login)["role"], "operator");
    EXPECT_TRUE(outsider->call("lock.acquire", Json{{"owner", "me"}}));

    // The trusted peer is an operator without logging in, but the bench is locked by "me".
    auto insider = RpcClient::connectTcp("127.0.0.1", d.port());
    ASSERT_TRUE(insider);
    auto locked = insider->call("lock.acquire", Json{{"owner", "other"}});
    ASSERT_FALSE(locked);
    EXPECT_EQ(locked.error().code, ErrorCode::kLocked);
    EXPECT_NE(locked.error().message.find("me"), std::string::npos);
    EXPECT_TRUE(outsider->call("lock.release"));
    EXPECT_TRUE(insider->call("lock.acquire", Json{{"owner", "other"}}));
    // The token never appears in the log.
    EXPECT_EQ(d.output().find(kToken), std::string::npos);
}

TEST_F(Access, FailedLoginsAreRateLimitedAndLogged) {
    DaemonProcess d(config());
    ASSERT_TRUE(d.start()) << d.output();
    auto outsider = RpcClient::connectTcp("127.0.0.1", d.port(), std::chrono::milliseconds(5000),
                                          "127.0.0.9");
    ASSERT_TRUE(outsider);
    auto wrong = outsider->call("auth.login", Json{{"token", "guess"}});
    ASSERT_FALSE(wrong);
    EXPECT_EQ(wrong.error().code, ErrorCode::kUnauthorized);
    // Right away again, even with the right token: the peer must wait first.
    auto again = outsider->call("auth.login", Json{{"token", kToken}});
    ASSERT_FALSE(again);
    EXPECT_NE(again.error().message.find("try again"), std::string::npos);
    EXPECT_NE(d.output().find("127.0.0.9"), std::string::npos) << d.output();
}

TEST_F(Access, TokenFileReadableByOthersIsRefusedAtStart) {
    ::chmod(tokenPath_.c_str(), 0644);
    DaemonProcess d(config());
    EXPECT_FALSE(d.start());
    EXPECT_NE(d.output().find("chmod 600"), std::string::npos) << d.output();
}

TEST_F(Access, BadConfigNamesTheKey) {
    DaemonProcess typo(Json{{"acess", {{"trusted", {"127.0.0.1/32"}}}}});
    EXPECT_FALSE(typo.start());
    EXPECT_NE(typo.output().find("acess"), std::string::npos) << typo.output();
    DaemonProcess badNet(Json{{"access", {{"trusted", {"127.0.0.1/99"}}}}});
    EXPECT_FALSE(badNet.start());
    EXPECT_NE(badNet.output().find("access.trusted[0]"), std::string::npos) << badNet.output();
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
