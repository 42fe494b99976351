// cupctl's pieces on their own: base64 as shot.data sends it, the progress bar a terminal gets
// (the process tests only see the non-terminal lines), and summaries with values missing.
#include <sstream>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "base64.h"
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

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::cupctl
