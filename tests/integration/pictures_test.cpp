// The operator's pictures through the real cupd: drawn after the save, served by shot.data,
// saved beside the shot's file, listed by rpc.discover; a shot without a reconstruction says
// which pictures it lacks.
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "lab_daemon.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

// RFC 4648 base64, written here so that the test does not lean on the daemon's own decoder.
std::vector<std::uint8_t> fromBase64(const std::string& text) {
    auto value = [](char c) -> int {
        if (c >= 'A' && c <= 'Z') return c - 'A';
        if (c >= 'a' && c <= 'z') return c - 'a' + 26;
        if (c >= '0' && c <= '9') return c - '0' + 52;
        if (c == '+') return 62;
        if (c == '/') return 63;
        return -1;
    };
    std::vector<std::uint8_t> out;
    unsigned buffer = 0;
    int bits = 0;
    for (char c : text) {
        const int v = value(c);
        if (v < 0) break;  // '=' padding ends the data
        buffer = (buffer << 6) | static_cast<unsigned>(v);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out.push_back(static_cast<std::uint8_t>((buffer >> bits) & 0xff));
        }
    }
    return out;
}

cv::Mat decodeItem(const Json& reply) {
    return cv::imdecode(fromBase64(reply["data"].get<std::string>()), cv::IMREAD_COLOR);
}

bool notUniform(const cv::Mat& image) {
    cv::Scalar mean, deviation;
    cv::meanStdDev(image, mean, deviation);
    return deviation[0] + deviation[1] + deviation[2] > 10;
}

class Pictures : public LabDaemonTest {};

TEST_F(Pictures, ShotDataServesTheThreePicturesSavedBesideTheFile) {
    auto shot = client_.call("shot.acquire", {{"delay_fs", 30}}, milliseconds(300000));
    ASSERT_TRUE(shot) << shot.error().message << "\n" << daemon_.output();
    const std::string id = (*shot)["shot_id"].get<std::string>();
    const std::filesystem::path file = (*shot)["file"].get<std::string>();

    // Sizes from the default world: 32 frames of 256 × 256 (every 2nd frame: 16 tiles, 4 × 4
    // of 256 px with 4 px gaps, a 30 px title and a 46 px colour bar), a 287 × 256 sensor
    // under a 28 px caption.
    struct Expect {
        const char* item;
        int rows, cols;
    };
    for (const Expect e : {Expect{"montage", 30 + 4 * 256 + 5 * 4 + 46, 4 * 256 + 5 * 4},
                           Expect{"angles", 560, 900}, Expect{"streak", 28 + 287, 0}}) {
        auto data =
            client_.call("shot.data", {{"shot_id", id}, {"item", e.item}, {"format", "png"}},
                         milliseconds(60000));
        ASSERT_TRUE(data) << e.item << ": " << data.error().message;
        EXPECT_EQ((*data)["format"], "png");
        // The streak picture is as wide as its caption needs (0 here: at least 360).
        const int cols = e.cols > 0 ? e.cols : (*data)["shape"][1].get<int>();
        EXPECT_GE(cols, 360);
        EXPECT_EQ((*data)["shape"], Json({e.rows, cols, 3})) << e.item;
        const cv::Mat image = decodeItem(*data);
        ASSERT_FALSE(image.empty()) << e.item;
        EXPECT_EQ(image.rows, e.rows) << e.item;
        EXPECT_EQ(image.cols, cols) << e.item;
        EXPECT_TRUE(notUniform(image)) << e.item;
        const std::filesystem::path beside = file.parent_path() / (id + "." + e.item + ".png");
        EXPECT_TRUE(std::filesystem::exists(beside)) << beside;
    }
    // The default format of angles and streak is png; npy they have not.
    auto angles = client_.call("shot.data", {{"shot_id", id}, {"item", "angles"}});
    ASSERT_TRUE(angles) << angles.error().message;
    auto npy = client_.call("shot.data", {{"shot_id", id}, {"item", "streak"}, {"format", "npy"}});
    ASSERT_FALSE(npy);
    EXPECT_EQ(npy.error().code, ErrorCode::kInvalidParams);
    // montage as npy is still the plain array of every frame.
    auto plain = client_.call("shot.data", {{"shot_id", id}, {"item", "montage"}});
    ASSERT_TRUE(plain) << plain.error().message;
    EXPECT_EQ((*plain)["dtype"], "float32");

    auto doc = client_.call("rpc.discover");
    ASSERT_TRUE(doc);
    std::string params;
    for (const auto& m : (*doc)["methods"]) {
        if (m["name"] == "shot.data") params = m.dump();
    }
    for (const char* item : {"\"montage\"", "\"angles\"", "\"streak\""}) {
        EXPECT_NE(params.find(item), std::string::npos) << item << " in " << params;
    }
}

TEST_F(Pictures, ShotWithoutReconstructionNamesThePicturesItLacks) {
    auto shot =
        client_.call("shot.acquire", {{"delay_fs", 30}, {"reconstruct", false}, {"analyze", false}},
                     milliseconds(300000));
    ASSERT_TRUE(shot) << shot.error().message << "\n" << daemon_.output();
    const std::string id = (*shot)["shot_id"].get<std::string>();
    for (const char* item : {"montage", "angles"}) {
        auto data = client_.call("shot.data", {{"shot_id", id}, {"item", item}, {"format", "png"}},
                                 milliseconds(60000));
        ASSERT_FALSE(data) << item;
        EXPECT_EQ(data.error().code, ErrorCode::kNotFound) << item;
        EXPECT_NE(data.error().message.find(item), std::string::npos) << data.error().message;
    }
    auto streak =
        client_.call("shot.data", {{"shot_id", id}, {"item", "streak"}}, milliseconds(60000));
    ASSERT_TRUE(streak) << streak.error().message;
    EXPECT_TRUE(notUniform(decodeItem(*streak)));
    auto unknown = client_.call("shot.data", {{"shot_id", "no-such-shot"}, {"item", "streak"}});
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
