// DLPC900 USB framing against TI's documented bytes (DLPU018 §"USB read/write transaction
// sequence example": curtain colour 0x1100, three 16-bit intensities of 511), multi-report
// commands, the buffer limit, LUT fields and the link's reply checks.

#include <deque>
#include <functional>

#include <gtest/gtest.h>

#include <cup/drivers/dmd_protocol.h>

namespace cup::drivers::dlpc900 {
namespace {
namespace CUP_TEST_FILE_SCOPE {

constexpr auto kCurtainColour = static_cast<Command>(0x1100);

std::vector<std::uint8_t> head(const HidOutputReport& report, std::size_t n) {
    return {report.begin(), report.begin() + static_cast<std::ptrdiff_t>(n)};
}

bool zeroFrom(const HidOutputReport& report, std::size_t from) {
    for (std::size_t k = from; k < report.size(); ++k) {
        if (report[k] != 0) return false;
    }
    return true;
}

HidInputReport inputReport(std::initializer_list<std::uint8_t> bytes) {
    HidInputReport report{};
    std::copy(bytes.begin(), bytes.end(), report.begin());
    return report;
}

// A transport whose device is a function of the last report written.
class ScriptedTransport final : public HidTransport {
public:
    std::function<std::vector<HidInputReport>(const HidOutputReport&)> device;
    std::vector<HidOutputReport> written;
    std::deque<HidInputReport> queued;

    Status open(Deadline) override { return ok(); }
    void close() override {}
    bool isOpen() const override { return true; }
    Status write(const HidOutputReport& report, Milliseconds) override {
        written.push_back(report);
        if (device) {
            for (const auto& reply : device(report)) queued.push_back(reply);
        }
        return ok();
    }
    Expected<bool> read(HidInputReport& report, Milliseconds) override {
        if (queued.empty()) return false;
        report = queued.front();
        queued.pop_front();
        return true;
    }
    std::string kind() const override { return "scripted"; }
    std::string address() const override { return "test"; }
};

TEST(Dlpc900Framing, ReadRequestMatchesTiExample) {
    auto reports = frameRequest(Request{kFlagRead | kFlagReplyWanted, 0x11, kCurtainColour, {}});
    ASSERT_TRUE(reports);
    ASSERT_EQ(reports->size(), 1u);
    // report ID 0, flags read + reply wanted, sequence 0x11, length 2 (the command), 0x1100 LSB first
    EXPECT_EQ(head(reports->front(), 7), (std::vector<std::uint8_t>{0x00, 0xC0, 0x11, 0x02, 0x00, 0x00, 0x11}));
    EXPECT_TRUE(zeroFrom(reports->front(), 7));
}

TEST(Dlpc900Framing, WriteRequestMatchesTiExample) {
    auto reports =
        frameRequest(Request{0x00, 0x12, kCurtainColour, {0xFF, 0x01, 0xFF, 0x01, 0xFF, 0x01}});
    ASSERT_TRUE(reports);
    ASSERT_EQ(reports->size(), 1u);
    // length 8 = 2 command + 6 data bytes: red, green, blue = 0x01FF = 511 each
    EXPECT_EQ(head(reports->front(), 13),
              (std::vector<std::uint8_t>{0x00, 0x00, 0x12, 0x08, 0x00, 0x00, 0x11, 0xFF, 0x01,
                                         0xFF, 0x01, 0xFF, 0x01}));
    EXPECT_TRUE(zeroFrom(reports->front(), 13));
}

TEST(Dlpc900Framing, LinkSpeaksTiExamplesAndParsesTiReply) {
    ScriptedTransport transport;
    transport.device = [](const HidOutputReport& request) -> std::vector<HidInputReport> {
        if ((request[1] & kFlagRead) == 0) return {};
        // TI's reply: flags as sent, same sequence, 6 data bytes
        return {inputReport({0xC0, request[2], 0x06, 0x00, 0xFF, 0x01, 0xFF, 0x01, 0xFF, 0x01})};
    };
    Link link(transport, 0x11);
    const auto deadline = Clock::now() + Milliseconds{100};
    auto reply = link.read(kCurtainColour, deadline);
    ASSERT_TRUE(reply) << reply.error().message;
    EXPECT_EQ(*reply, (std::vector<std::uint8_t>{0xFF, 0x01, 0xFF, 0x01, 0xFF, 0x01}));
    const std::uint8_t rgb[] = {0xFF, 0x01, 0xFF, 0x01, 0xFF, 0x01};
    ASSERT_TRUE(link.send(kCurtainColour, rgb, deadline));
    ASSERT_EQ(transport.written.size(), 2u);
    EXPECT_EQ(head(transport.written[0], 7), (std::vector<std::uint8_t>{0x00, 0xC0, 0x11, 0x02, 0x00, 0x00, 0x11}));
    EXPECT_EQ(head(transport.written[1], 13),
              (std::vector<std::uint8_t>{0x00, 0x00, 0x12, 0x08, 0x00, 0x00, 0x11, 0xFF, 0x01,
                                         0xFF, 0x01, 0xFF, 0x01}));
}

TEST(Dlpc900Framing, ReplyHeaderOfTiExample) {
    const auto header = parseReplyHeader(inputReport({0xC0, 0x11, 0x06, 0x00, 0xFF, 0x01}));
    EXPECT_EQ(header.flags, 0xC0);
    EXPECT_EQ(header.sequence, 0x11);
    EXPECT_EQ(header.length, 6);
}

TEST(Dlpc900Framing, LongCommandContinuesWithoutHeader) {
    // A full BMP-load packet: count (2) + 504 bytes → length 508, 512 bytes with the header,
    // exactly 8 reports; only the first carries the header.
    Request request{0x00, 0x05, Command::kBmpLoad, {0xF8, 0x01}};
    for (int k = 0; k < 504; ++k) request.data.push_back(static_cast<std::uint8_t>(k * 7 + 1));
    auto reports = frameRequest(request);
    ASSERT_TRUE(reports);
    ASSERT_EQ(reports->size(), 8u);
    const auto& first = reports->front();
    EXPECT_EQ(head(first, 9), (std::vector<std::uint8_t>{0x00, 0x00, 0x05, 0xFC, 0x01, 0x2B, 0x1A, 0xF8, 0x01}));
    std::vector<std::uint8_t> carried;
    for (std::size_t r = 0; r < reports->size(); ++r) {
        EXPECT_EQ((*reports)[r][0], 0x00) << "report ID of report " << r;
        const std::size_t from = r == 0 ? 1 + kHeaderBytes + 2 : 1;
        carried.insert(carried.end(), (*reports)[r].begin() + static_cast<std::ptrdiff_t>(from),
                       (*reports)[r].end());
    }
    EXPECT_EQ(carried, request.data);  // 58 + 7 × 64 = 506 bytes, no padding needed

    // 60 data bytes: 58 in the first report, 2 in the second, then zero padding.
    auto two = frameRequest(Request{0x40, 1, Command::kLutDefinition, std::vector<std::uint8_t>(60, 0xAB)});
    ASSERT_TRUE(two);
    ASSERT_EQ(two->size(), 2u);
    EXPECT_EQ((*two)[1][1], 0xAB);
    EXPECT_EQ((*two)[1][2], 0xAB);
    EXPECT_TRUE(zeroFrom((*two)[1], 3));
}

TEST(Dlpc900Framing, CommandOverTheBufferIsRefused) {
    auto fits = frameRequest(Request{0, 1, Command::kBmpLoad, std::vector<std::uint8_t>(506, 1)});
    EXPECT_TRUE(fits);
    auto over = frameRequest(Request{0, 1, Command::kBmpLoad, std::vector<std::uint8_t>(507, 1)});
    ASSERT_FALSE(over);
    EXPECT_EQ(over.error().code, cup::ErrorCode::kLimitExceeded);
    EXPECT_NE(over.error().message.find("512-byte buffer"), std::string::npos);
}

TEST(Dlpc900Framing, LutEntriesMatchTiPatternOnTheFlyExample) {
    // DLPU018 "Pattern on-the-fly example": pattern 0, 200 µs, red, 1 bit, image 0 bit 0 …
    LutEntry first;
    first.exposureUs = 200;
    first.leds = 0b001;
    EXPECT_EQ(encodeLutEntry(first),
              (std::vector<std::uint8_t>{0x00, 0x00, 0xC8, 0x00, 0x00, 0x11, 0x00, 0x00, 0x00,
                                         0x00, 0x00, 0x00}));
    // … and pattern 1, 400 µs, green, 2 bits, image 0 starting at bit 1.
    LutEntry second;
    second.patternIndex = 1;
    second.exposureUs = 400;
    second.bitDepth = 2;
    second.leds = 0b010;
    second.bitPosition = 1;
    EXPECT_EQ(encodeLutEntry(second),
              (std::vector<std::uint8_t>{0x01, 0x00, 0x90, 0x01, 0x00, 0x23, 0x00, 0x00, 0x00,
                                         0x00, 0x00, 0x08}));
}

TEST(Dlpc900Framing, LinkDropsStaleReportsAndChecksFlags) {
    ScriptedTransport transport;
    transport.device = [](const HidOutputReport& request) -> std::vector<HidInputReport> {
        const std::uint8_t seq = request[2];
        // a late reply to the previous request first, then the real one
        return {inputReport({0xC0, static_cast<std::uint8_t>(seq - 1), 0x01, 0x00, 0x55}),
                inputReport({0xC0, seq, 0x01, 0x00, 0x02})};
    };
    Link link(transport);
    auto status = link.read(Command::kMainStatus, Clock::now() + Milliseconds{100});
    ASSERT_TRUE(status) << status.error().message;
    EXPECT_EQ(*status, std::vector<std::uint8_t>{0x02});
    EXPECT_EQ(link.counters().staleReportsDiscarded, 1u);

    // A reply whose flags do not echo the request's is a protocol error.
    transport.device = [](const HidOutputReport& request) -> std::vector<HidInputReport> {
        return {inputReport({0x00, request[2], 0x00, 0x00})};
    };
    auto bad = link.read(Command::kMainStatus, Clock::now() + Milliseconds{100});
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, cup::ErrorCode::kDeviceFault);
    EXPECT_NE(bad.error().message.find("do not echo"), std::string::npos) << bad.error().message;
}

TEST(Dlpc900Framing, LinkFlushesQueuedReportsBeforeARequest) {
    ScriptedTransport transport;
    transport.queued.push_back(inputReport({0xC0, 0x01, 0x01, 0x00, 0x77}));  // same seq as next!
    transport.device = [](const HidOutputReport& request) -> std::vector<HidInputReport> {
        return {inputReport({0xC0, request[2], 0x01, 0x00, 0x02})};
    };
    Link link(transport, 0x01);
    auto status = link.read(Command::kMainStatus, Clock::now() + Milliseconds{100});
    ASSERT_TRUE(status);
    EXPECT_EQ(*status, std::vector<std::uint8_t>{0x02}) << "the queued report was taken as the reply";
    EXPECT_EQ(link.counters().staleReportsDiscarded, 1u);
}

TEST(Dlpc900Framing, ErrorFlagReadsCodeAndDescriptionBack) {
    ScriptedTransport transport;
    transport.device = [](const HidOutputReport& request) -> std::vector<HidInputReport> {
        const std::uint8_t seq = request[2];
        const auto command = static_cast<std::uint16_t>(request[5] | (request[6] << 8));
        if (command == 0x0100) return {inputReport({0xC0, seq, 0x01, 0x00, 0x05})};
        if (command == 0x0101) {
            // 128 bytes of text: 60 in the first report, the rest in two more
            HidInputReport a = inputReport({0xC0, seq, 0x80, 0x00, 'b', 'u', 's', 'y'});
            return {a, HidInputReport{}, HidInputReport{}};
        }
        return {inputReport({static_cast<std::uint8_t>(request[1] | kFlagError), seq, 0, 0})};
    };
    Link link(transport);
    const std::uint8_t mode[] = {3};
    auto written = link.write(Command::kDisplayMode, mode, Clock::now() + Milliseconds{100});
    ASSERT_FALSE(written);
    EXPECT_EQ(written.error().code, cup::ErrorCode::kDeviceFault);
    EXPECT_NE(written.error().message.find("error 5 (command not allowed in current mode): busy"),
              std::string::npos)
        << written.error().message;
    EXPECT_TRUE(transport.queued.empty()) << "the description's continuation reports were not read";
}

TEST(Dlpc900Framing, NoReplyIsATimeoutAtTheDeadline) {
    ScriptedTransport transport;  // answers nothing
    Link link(transport);
    auto status = link.read(Command::kMainStatus, Clock::now() + Milliseconds{20});
    ASSERT_FALSE(status);
    EXPECT_EQ(status.error().code, cup::ErrorCode::kTimeout);
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::drivers::dlpc900
