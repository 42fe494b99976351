// The simulated camera is a real GigE Vision device: Aravis' own command-line client reads and
// writes it, custom features included; and its GenICam XML is Aravis' stock one plus ours.

#include <fstream>
#include <map>
#include <sstream>

#include <cup/drivers/aravis_camera.h>

#include "camera_test_fixture.h"
#include "test_paths.h"

namespace cup::test {
namespace {
namespace CUP_TEST_FILE_SCOPE {

std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

// arv-tool prints "Name = value ..." per feature, or a message when it cannot; it exits 0
// either way, so only its output says what happened.
std::map<std::string, std::string> parseControlOutput(const std::string& output) {
    std::map<std::string, std::string> values;
    std::istringstream lines(output);
    std::string line;
    while (std::getline(lines, line)) {
        const auto equals = line.find(" = ");
        if (equals == std::string::npos) continue;
        std::string name = line.substr(0, equals);
        name.erase(0, name.find_first_not_of(" \t"));
        std::string value = line.substr(equals + 3);
        value = value.substr(0, value.find_first_of(" \t"));
        values[name] = value;
    }
    return values;
}

CommandResult arvTool(const std::string& address, const std::string& arguments) {
    return runCommand("arv-tool-0.8 -a " + address + " " + arguments, true);
}

TEST_F(CameraTest, ArvToolSeesARealGigEVisionDevice) {
    if (runCommand("command -v arv-tool-0.8").exitCode != 0) {
        GTEST_SKIP() << "arv-tool-0.8 is not installed (Debian aravis-tools-cli; scripts/setup)";
    }
    auto read = arvTool(address_, "control Width Height PixelFormat McpGain");
    const auto values = parseControlOutput(read.output);
    ASSERT_EQ(values.count("Width"), 1u) << read.output;
    EXPECT_EQ(values.at("Width"), "512");
    EXPECT_EQ(values.at("Height"), "512");
    EXPECT_EQ(values.at("PixelFormat"), "Mono8");
    ASSERT_EQ(values.count("McpGain"), 1u) << read.output;
    EXPECT_EQ(values.at("McpGain"), "0");

    // A write of the custom feature by a client that is not ours lands in the camera's register.
    auto write = arvTool(address_, "control McpGain=17");
    EXPECT_EQ(fake_->readRegister(sim::FakeCamera::kMcpGainRegister), 17u) << write.output;

    // And our driver reads what arv-tool wrote.
    auto camera = connectedCamera();
    auto readBack = camera->readBack();
    ASSERT_TRUE(readBack) << readBack.error().message;
    ASSERT_TRUE(readBack->mcpGain);
    EXPECT_EQ(*readBack->mcpGain, 0);  // connect() applied the desired 0 again…
    camera->disconnect();
    auto after = parseControlOutput(arvTool(address_, "control McpGain").output);
    EXPECT_EQ(after["McpGain"], "0");  // …as arv-tool sees too
}

TEST_F(CameraTest, ArvToolReportsAnAbsentCameraOnlyInItsOutput) {
    if (runCommand("command -v arv-tool-0.8").exitCode != 0) {
        GTEST_SKIP() << "arv-tool-0.8 is not installed (Debian aravis-tools-cli; scripts/setup)";
    }
    auto absent = arvTool("127.0.0.251", "control Width");
    EXPECT_EQ(parseControlOutput(absent.output).count("Width"), 0u) << absent.output;
}

TEST(CameraXml, KeepsEveryStockFeatureAndAddsTheStreakBlock) {
    const std::string merged = readFile(CUP_SIM_CAMERA_XML);
    const std::string stock = readFile(CUP_SIM_CAMERA_STOCK_XML);
    ASSERT_FALSE(stock.empty());
    const std::string closing = "</RegisterDescription>";
    const auto stockClose = stock.find(closing);
    ASSERT_NE(stockClose, std::string::npos);
    // merged = stock up to </RegisterDescription>, our block, then the stock rest: byte for byte.
    ASSERT_GT(merged.size(), stock.size());
    EXPECT_EQ(merged.substr(0, stockClose), stock.substr(0, stockClose));
    const std::size_t added = merged.size() - stock.size();
    EXPECT_EQ(merged.substr(stockClose + added), stock.substr(stockClose));
    const std::string block = merged.substr(stockClose, added);
    for (const char* feature : {"StreakTimeRange", "McpGain", "StreakMode"}) {
        EXPECT_NE(block.find("Name=\"" + std::string(feature) + "\""), std::string::npos)
            << feature;
        EXPECT_EQ(stock.find("Name=\"" + std::string(feature) + "\""), std::string::npos)
            << feature << " is already a stock feature";
    }
    for (const char* address : {"0xa000", "0xa010", "0xa020"}) {
        EXPECT_NE(block.find(address), std::string::npos);
        EXPECT_EQ(stock.find(address), std::string::npos) << address << " is a stock register";
    }
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::test
