// cupctl's pieces on their own: base64 as shot.data sends it, the progress bar a terminal gets
// (the process tests only see the non-terminal lines), summaries with values missing, the shot
// id rule, and the command line's last line of defence.
#include <functional>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "base64.h"
#include "commands.h"
#include "progress.h"
#include "shot_summary.h"

namespace cup::cupctl {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using nlohmann::json;

TEST(CupctlBase64, DecodesTheRfc4648Vectors) {
    const std::pair<const char*, const char*> vectors[] = {{"", ""},
                                                           {"Zg==", "f"},
                                                           {"Zm8=", "fo"},
                                                           {"Zm9v", "foo"},
                                                           {"Zm9vYg==", "foob"},
                                                           {"Zm9vYmE=", "fooba"},
                                                           {"Zm9vYmFy", "foobar"}};
    for (const auto& [encoded, decoded] : vectors) {
        auto got = decodeBase64(encoded);
        ASSERT_TRUE(got) << encoded;
        EXPECT_EQ(*got, decoded) << encoded;
    }
    auto wrapped = decodeBase64("Zm9v\r\nYmFy\n");
    ASSERT_TRUE(wrapped);
    EXPECT_EQ(*wrapped, "foobar");
    auto binary = decodeBase64("AP8A/w==");
    ASSERT_TRUE(binary);
    EXPECT_EQ(*binary, std::string("\x00\xff\x00\xff", 4));
}

TEST(CupctlBase64, RejectsWhatIsNotBase64) {
    for (const char* bad : {"Zm9", "Zm9v=", "Z===", "Zg==Zg==", "Zm9v*mFy", "Zg=a", "===="}) {
        auto got = decodeBase64(bad);
        ASSERT_FALSE(got) << bad;
        EXPECT_NE(got.error().message.find("not valid base64"), std::string::npos);
    }
}

json progressEvent(json data) {
    return {{"jsonrpc", "2.0"},
            {"method", "event"},
            {"params", {{"topic", "shot.progress"}, {"seq", 1}, {"data", std::move(data)}}}};
}

TEST(CupctlProgress, ATerminalGetsOneBarRedrawnInPlace) {
    std::ostringstream out;
    ShotProgress progress(out, /*terminal=*/true);
    progress.onEvent(progressEvent({{"shot_id", "s7"}, {"stage", "move"}}));
    progress.onEvent(progressEvent({{"shot_id", "s7"},
                                    {"stage", "reconstruct"},
                                    {"iteration", 25},
                                    {"total", 100},
                                    {"residual", 0.0123}}));
    EXPECT_EQ(out.str(),
              "\r\033[Kshot s7  move"
              "\r\033[Kshot s7  reconstruct  [########......................] 25/100  residual "
              "0.0123");
    progress.onEvent(progressEvent(
        {{"shot_id", "s7"}, {"stage", "reconstruct"}, {"iteration", 100}, {"total", 100}}));
    EXPECT_NE(out.str().find("[##############################] 100/100"), std::string::npos);
    out.str("");
    progress.finish();
    EXPECT_EQ(out.str(), "\r\033[K");  // the summary starts on a clean line
    out.str("");
    progress.finish();
    EXPECT_EQ(out.str(), "");
}

TEST(CupctlProgress, OtherTopicsAndOddEventsAreIgnored) {
    std::ostringstream out;
    ShotProgress progress(out, /*terminal=*/false);
    progress.onEvent({{"jsonrpc", "2.0"},
                      {"method", "event"},
                      {"params", {{"topic", "heartbeat"}, {"data", {{"stage", "x"}}}}}});
    progress.onEvent({{"jsonrpc", "2.0"}, {"method", "event"}, {"params", 5}});
    progress.onEvent(progressEvent(json::array()));
    progress.onEvent(progressEvent({{"stage", 3}}));
    EXPECT_EQ(out.str(), "shot: working\n");
}

TEST(CupctlSummary, NullsAndMissingFieldsReadAsNotAvailable) {
    const json summary = json::parse(R"({
        "shot_id": "s1", "delay_fs": null,
        "analysis": {"method": "model-fit", "petals": 4, "direction": "still",
                     "omega_deg_per_ps": null, "omega_stderr_deg_per_ps": null,
                     "theory_omega_deg_per_ps": 0, "relative_error": null}
    })");
    const std::string text = formatShotSummary(summary);
    EXPECT_NE(text.find("  delay           n/a\n"), std::string::npos) << text;
    EXPECT_NE(text.find("  omega           n/a deg/ps (model-fit)\n"), std::string::npos) << text;
    EXPECT_NE(text.find("relative error n/a\n"), std::string::npos) << text;
    EXPECT_NE(text.find("4 petals, still\n"), std::string::npos) << text;
    EXPECT_EQ(formatShotSummary(json::object()).substr(0, 9), "shot n/a\n");
    EXPECT_NE(formatShotTable(json::array()).find("SHOT"), std::string::npos);
}

TEST(CupctlShotId, TheDaemonsRule) {
    for (const char* good : {"20260105-120301-0007", "dark-run", "a", "A_1", "9-"}) {
        EXPECT_TRUE(isValidShotId(good)) << good;
    }
    EXPECT_TRUE(isValidShotId(std::string(128, 'a')));
    EXPECT_FALSE(isValidShotId(std::string(129, 'a')));
    for (const char* bad : {"", "..", "../x", "/etc/x", "a/b", "a\\b", "-a", "_a", ".a", "a.b",
                            "a b", "a\n", "caf\xc3\xa9", "a:b", "a%2f"}) {
        EXPECT_FALSE(isValidShotId(bad)) << bad;
    }
    EXPECT_FALSE(isValidShotId(std::string_view("a\0b", 3)));
}

// What cupctl's main runs: a command that throws, whatever it throws, is exit 1 with a message
// naming the command, not std::terminate.
TEST(CupctlCommandLine, AnythingACommandThrowsIsExitOneWithAMessage) {
    const std::function<void()> throwers[] = {
        [] { throw std::runtime_error("boom"); },
        [] { (void)json::array().at("key"); },  // nlohmann's type_error, as a surprising reply
        [] { throw 42; },
    };
    const char* const expected[] = {"cupctl status: unexpected failure: boom\n",
                                    "cupctl status: unexpected failure: [json.exception",
                                    "cupctl status: unexpected failure of an unknown kind\n"};
    for (std::size_t k = 0; k < std::size(throwers); ++k) {
        CLI::App app{"test"};
        app.require_subcommand(1);
        int exitCode = 0;
        app.add_subcommand("status", "")->callback([&] {
            exitCode = 7;
            throwers[k]();
        });
        std::ostringstream err;
        std::streambuf* saved = std::cerr.rdbuf(err.rdbuf());
        char arg0[] = "cupctl";
        char arg1[] = "status";
        char* argv[] = {arg0, arg1, nullptr};
        const int status = runCommandLine(app, 2, argv, exitCode);
        std::cerr.rdbuf(saved);
        EXPECT_EQ(status, kExitFailure) << k;
        EXPECT_EQ(err.str().rfind(expected[k], 0), 0u) << err.str();
        EXPECT_NE(err.str().find("what to do:"), std::string::npos) << err.str();
    }
    // Otherwise the command's own status, and a usage error is 2.
    CLI::App app{"test"};
    app.require_subcommand(1);
    int exitCode = 0;
    app.add_subcommand("status", "")->callback([&] { exitCode = kExitNotFound; });
    char arg0[] = "cupctl";
    char arg1[] = "status";
    char bad[] = "--nope";
    char* argv[] = {arg0, arg1, nullptr};
    EXPECT_EQ(runCommandLine(app, 2, argv, exitCode), kExitNotFound);
    char* badArgv[] = {arg0, bad, nullptr};
    std::ostringstream err;
    std::streambuf* saved = std::cerr.rdbuf(err.rdbuf());
    std::streambuf* savedOut = std::cout.rdbuf(err.rdbuf());
    EXPECT_EQ(runCommandLine(app, 2, badArgv, exitCode), kExitBadInput);
    std::cerr.rdbuf(saved);
    std::cout.rdbuf(savedOut);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::cupctl
