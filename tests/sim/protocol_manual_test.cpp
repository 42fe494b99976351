// The simulator's own transcriptions of the device protocols, held against the numbers the
// manuals and DEVICES.md / PHYSICS.md write — on the sim side only, with bytes typed from the
// documents and no driver code: the DLPC900's command codes, report layout, error codes, image
// header and pixel byte order; the stage's register map, word order and count size; RemoteEx's
// greeting, command words and reply codes; δt = 2·Δx/c. The drivers' tests against these
// simulators (tests/drivers/*) then compare each driver with the documents, not with itself.

#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <cup/sim/dmd_emulator.h>
#include <cup/sim/protocol/delay_optics.h>
#include <cup/sim/protocol/dlpc900_manual.h>
#include <cup/sim/protocol/remoteex_manual.h>
#include <cup/sim/protocol/stage_manual.h>
#include <cup/sim/stage_simulator.h>
#include <cup/sim/streak_unit_server.h>

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

using Bytes = std::vector<std::uint8_t>;
using namespace std::chrono_literals;

// --- δt per stage position, with its double pass ----------------------------------------------

TEST(DelayOptics, FifteenMicrometresOfTravelIs100Femtoseconds) {
    // 2 · 15e-6 m / 299 792 458 m/s = 1.000 69e-13 s.
    EXPECT_NEAR(optics::delayFsAtCarriage(1015.0, 1000.0), 100.069, 0.001);
    EXPECT_NEAR(optics::delayFsAtCarriage(985.0, 1000.0), -100.069, 0.001);
    EXPECT_DOUBLE_EQ(optics::delayFsAtCarriage(1000.0, 1000.0), 0.0);
    // DEVICES.md: 1 µm ↔ 6.6713 fs (a single pass would be half).
    EXPECT_NEAR(optics::delayFsAtCarriage(1.0, 0.0), 6.6713, 5e-5);
    EXPECT_DOUBLE_EQ(optics::kSpeedOfLightMPerS, 299792458.0);
}

// --- DLPC900 --------------------------------------------------------------------------------

TEST(Dlpc900Manual, CommandCodesAreTheProgrammersGuides) {
    using dlpc900::Command;
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kDisplayMode), 0x1A1B);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kPatternStartStop), 0x1A24);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kLutDefinition), 0x1A34);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kLutConfiguration), 0x1A31);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kInitBmpLoad), 0x1A2A);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kBmpLoad), 0x1A2B);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kMainStatus), 0x1A0C);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kFirmwareVersion), 0x0205);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kFirmwareType), 0x0206);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kErrorCode), 0x0100);
    EXPECT_EQ(static_cast<std::uint16_t>(Command::kErrorDescription), 0x0101);
    EXPECT_EQ(dlpc900::kUsbVendorId, 0x0451);
    EXPECT_EQ(dlpc900::kUsbProductId, 0xC900);
    EXPECT_EQ(dlpc900::kCommandBufferBytes, 512u);
    EXPECT_EQ(dlpc900::kMaxBmpChunkBytes, 504u);
    EXPECT_EQ(dlpc900::kImageHeaderBytes, 48u);
}

// One command as DEVICES.md lays it out — [report ID 0] flags seq lenLSB lenMSB cmdLSB cmdMSB
// data…, the length counting command and data bytes, continued in the next reports without a
// header — written here from the document, not with anyone's framing code.
std::vector<dlpc900::OutputReport> reportsOf(std::uint8_t flags, std::uint8_t seq,
                                             std::uint16_t command, const Bytes& data) {
    const std::size_t length = 2 + data.size();
    Bytes stream = {flags,
                    seq,
                    static_cast<std::uint8_t>(length & 0xFF),
                    static_cast<std::uint8_t>(length >> 8),
                    static_cast<std::uint8_t>(command & 0xFF),
                    static_cast<std::uint8_t>(command >> 8)};
    stream.insert(stream.end(), data.begin(), data.end());
    std::vector<dlpc900::OutputReport> reports;
    for (std::size_t at = 0; at < stream.size(); at += 64) {
        dlpc900::OutputReport report{};  // report ID 0, zero padding
        for (std::size_t k = 0; k < 64 && at + k < stream.size(); ++k) {
            report[1 + k] = stream[at + k];
        }
        reports.push_back(report);
    }
    return reports;
}

class Dlpc900ByHand : public ::testing::Test {
protected:
    void start(dlpc900::PixelByteOrder order) {
        Dlpc900EmulatorConfig config;
        config.geometry = {2, 4};  // two lines of four mirrors
        config.pixelByteOrder = order;
        emulator_ = std::make_unique<Dlpc900Emulator>(config);
        connection_ = emulator_->openConnection().value_or(0);
        ASSERT_NE(connection_, 0u);
    }

    // Writes the reports; returns the first report of the reply (none: all zero).
    dlpc900::InputReport exchange(const std::vector<dlpc900::OutputReport>& reports,
                                  bool replyWanted = true) {
        for (const auto& report : reports) EXPECT_TRUE(emulator_->hostWrite(connection_, report));
        dlpc900::InputReport reply{};
        if (replyWanted) {
            const auto deadline = drivers::Clock::now() + drivers::Milliseconds{1000};
            const auto got = emulator_->hostRead(connection_, reply, deadline);
            EXPECT_EQ(got, Dlpc900Emulator::ReadResult::kReport);
        }
        return reply;
    }

    // A write with the reply bit (0x40); the reply must be `40 seq 00 00` (accepted, no data).
    void write(std::uint8_t seq, std::uint16_t command, const Bytes& data) {
        const auto reply = exchange(reportsOf(0x40, seq, command, data));
        EXPECT_EQ(reply[0], 0x40) << "command 0x" << std::hex << command << " was refused";
        EXPECT_EQ(reply[1], seq);
        EXPECT_EQ(reply[2], 0x00);
        EXPECT_EQ(reply[3], 0x00);
    }

    // Shows a 4 × 2 image whose pixels are given as wire bytes, 3 per pixel, by the LUT's bit 0.
    void show(const Bytes& onPixel, const Bytes& offPixel) {
        write(0x01, 0x1A24, {0x00});  // sequencer stop
        write(0x02, 0x1A1B, {0x03});  // pattern on-the-fly mode
        // LUT entry 0: exposure 1000 µs (E8 03 00), clear after exposure + 1 bit + all LEDs
        // (0x71), no dark time, image 0 at bit position 0.
        write(0x03, 0x1A34,
              {0x00, 0x00, 0xE8, 0x03, 0x00, 0x71, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00});
        write(0x04, 0x1A31, {0x01, 0x00, 0x00, 0x00, 0x00, 0x00});  // 1 entry, shown forever
        // ERLE: line 0 = on, off, off, on; line 1 = four on; then the end-of-image code.
        Bytes data;
        auto repeat = [&](std::uint8_t n, const Bytes& pixel) {
            data.push_back(n);
            data.insert(data.end(), pixel.begin(), pixel.end());
        };
        repeat(1, onPixel);
        repeat(2, offPixel);
        repeat(1, onPixel);
        repeat(4, onPixel);
        data.insert(data.end(), {0x00, 0x01, 0x00});
        // The 48-byte header: "Spld", width 4, height 2, data bytes, FF × 8, background 0,
        // reserved 0, compression 2 (enhanced RLE), reserved 1, 21 zeros.
        Bytes image = {0x53, 0x70, 0x6C, 0x64, 0x04, 0x00, 0x02, 0x00,
                       static_cast<std::uint8_t>(data.size()), 0x00, 0x00, 0x00};
        image.insert(image.end(), 8, 0xFF);
        image.insert(image.end(), {0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0x01});
        image.insert(image.end(), 21, 0x00);
        ASSERT_EQ(image.size(), 48u);
        image.insert(image.end(), data.begin(), data.end());
        const auto size = static_cast<std::uint8_t>(image.size());
        write(0x05, 0x1A2A, {0x00, 0x00, size, 0x00, 0x00, 0x00});  // image 0, its size
        Bytes load = {size, 0x00};                                  // count, then the bytes
        load.insert(load.end(), image.begin(), image.end());
        exchange(reportsOf(0x00, 0x06, 0x1A2B, load), /*replyWanted=*/false);
        write(0x07, 0x1A24, {0x02});  // start
    }

    std::unique_ptr<Dlpc900Emulator> emulator_;
    std::uint64_t connection_ = 0;
};

TEST_F(Dlpc900ByHand, AnswersTheProgrammersGuideReportLayout) {
    start(dlpc900::kDefaultPixelByteOrder);
    // TI's read example has the shape 00 C0 11 02 00 <cmd LSB> <cmd MSB>: here main status.
    dlpc900::OutputReport status{};
    const Bytes request = {0x00, 0xC0, 0x11, 0x02, 0x00, 0x0C, 0x1A};
    std::copy(request.begin(), request.end(), status.begin());
    const auto reply = exchange({status});
    EXPECT_EQ(reply[0], 0xC0);  // the flags echoed, error bit clear
    EXPECT_EQ(reply[1], 0x11);  // the sequence byte echoed
    EXPECT_EQ(reply[2], 0x01);  // one data byte
    EXPECT_EQ(reply[3], 0x00);
    EXPECT_EQ(reply[4], 0x00);  // not parked, sequencer stopped

    // TI's write example verbatim (curtain colour 0x1100, no reply asked): a command this
    // emulator does not have, so error code 3 (invalid command) is latched for 0x0100.
    dlpc900::OutputReport curtain{};
    const Bytes written = {0x00, 0x00, 0x12, 0x08, 0x00, 0x00, 0x11,
                           0xFF, 0x01, 0xFF, 0x01, 0xFF, 0x01};
    std::copy(written.begin(), written.end(), curtain.begin());
    exchange({curtain}, /*replyWanted=*/false);
    dlpc900::OutputReport errorRead{};
    const Bytes readError = {0x00, 0xC0, 0x13, 0x02, 0x00, 0x00, 0x01};
    std::copy(readError.begin(), readError.end(), errorRead.begin());
    const auto error = exchange({errorRead});
    EXPECT_EQ(error[0], 0xC0);
    EXPECT_EQ(error[1], 0x13);
    EXPECT_EQ(error[2], 0x01);
    EXPECT_EQ(error[4], 0x03) << "DLPU018's code for an invalid command is 3";

    // A write the mode forbids answers with the error flag (bit 5): LUT before pattern mode.
    const auto refused = exchange(reportsOf(0x40, 0x14, 0x1A34, Bytes(12, 0x00)));
    EXPECT_EQ(refused[0], 0x60);
    EXPECT_EQ(emulator_->snapshot().latchedError, 5) << "DLPU018: 5 = not allowed in this mode";
}

TEST_F(Dlpc900ByHand, ShowsAHandWrittenImageWithBitZeroInThePixelsThirdByte) {
    // TI's reference order: bits 8–15, 16–23, 0–7 — a pattern at bit 0 is the third byte.
    start(dlpc900::PixelByteOrder::kTiReference);
    show({0x00, 0x00, 0x01}, {0x00, 0x00, 0x00});
    const auto shown = emulator_->displayedPattern();
    ASSERT_TRUE(shown) << emulator_->snapshot().latchedErrorText;
    EXPECT_EQ(shown->bits, (Bytes{1, 0, 0, 1, 1, 1, 1, 1}));
}

TEST_F(Dlpc900ByHand, PixelByteOrderIsASetting) {
    // The same bytes to an emulator told little-endian: the 01 is bit 16, bit 0 stays dark.
    start(dlpc900::PixelByteOrder::kLittleEndian);
    show({0x00, 0x00, 0x01}, {0x00, 0x00, 0x00});
    auto shown = emulator_->displayedPattern();
    ASSERT_TRUE(shown) << emulator_->snapshot().latchedErrorText;
    EXPECT_EQ(shown->bits, Bytes(8, 0));
    // … and bit 0 first is what it shows.
    start(dlpc900::PixelByteOrder::kLittleEndian);
    show({0x01, 0x00, 0x00}, {0x00, 0x00, 0x00});
    shown = emulator_->displayedPattern();
    ASSERT_TRUE(shown);
    EXPECT_EQ(shown->bits, (Bytes{1, 0, 0, 1, 1, 1, 1, 1}));
    // Big-endian keeps bits 0–7 last, as TI's order does.
    start(dlpc900::PixelByteOrder::kBigEndian);
    show({0x00, 0x00, 0x01}, {0x00, 0x00, 0x00});
    shown = emulator_->displayedPattern();
    ASSERT_TRUE(shown);
    EXPECT_EQ(shown->bits, (Bytes{1, 0, 0, 1, 1, 1, 1, 1}));

    EXPECT_EQ(dlpc900::parsePixelByteOrder("ti_reference"), dlpc900::PixelByteOrder::kTiReference);
    EXPECT_EQ(dlpc900::parsePixelByteOrder("big_endian"), dlpc900::PixelByteOrder::kBigEndian);
    EXPECT_EQ(dlpc900::parsePixelByteOrder("little_endian"),
              dlpc900::PixelByteOrder::kLittleEndian);
    EXPECT_FALSE(dlpc900::parsePixelByteOrder("bgr"));
    EXPECT_EQ(dlpc900::kDefaultPixelByteOrder, dlpc900::PixelByteOrder::kTiReference);
}

// --- The stage controller ---------------------------------------------------------------------

TEST(StageManual, DefaultMapIsDevicesMd) {
    const stage::RegisterMap map;
    EXPECT_EQ(map.modelId, 0);
    EXPECT_EQ(map.status, 2);
    EXPECT_EQ(map.errorCode, 3);
    EXPECT_EQ(map.actualPosition, 4);
    EXPECT_EQ(map.targetPosition, 6);
    EXPECT_EQ(map.velocity, 8);
    EXPECT_EQ(map.acceleration, 10);
    EXPECT_EQ(map.softLimitMin, 12);
    EXPECT_EQ(map.softLimitMax, 14);
    EXPECT_EQ(map.inPositionWindow, 16);
    EXPECT_EQ(map.settleTime, 17);
    EXPECT_EQ(map.command, 18);
    EXPECT_EQ(map.commandSequence, 19);
    EXPECT_EQ(map.commandResult, 20);
    EXPECT_EQ(map.watchdog, 26);
    EXPECT_EQ(stage::registerSpan(map), 27);
    EXPECT_TRUE(stage::validate(map));
    EXPECT_EQ(stage::splitWords(0x12345678, stage::WordOrder::kHighWordFirst),
              (std::array<std::uint16_t, 2>{0x1234, 0x5678}));
    EXPECT_EQ(stage::splitWords(0x12345678, stage::WordOrder::kLowWordFirst),
              (std::array<std::uint16_t, 2>{0x5678, 0x1234}));
    EXPECT_EQ(stage::joinWords(0xFFFE, 0x7960, stage::WordOrder::kHighWordFirst), -100000);
}

TEST(StageManual, RegistersOnTheWireAreDevicesMdsMap) {
    StageSimulatorConfig config;  // 127.0.0.1, a free port; the carriage powers up at 1000 µm
    config.motion.positionNoiseUm = 0;
    auto started = StageSimulator::start(config);
    ASSERT_TRUE(started) << started.error().message;
    StageSimulator& sim = **started;
    modbus_t* ctx = modbus_new_tcp(sim.address().c_str(), sim.port());
    ASSERT_NE(ctx, nullptr);
    ASSERT_EQ(modbus_connect(ctx), 0);
    std::uint16_t r[27] = {};
    ASSERT_EQ(modbus_read_registers(ctx, 0, 27, r), 27);
    // 6–7 target, int32 nm, high word first: 1000 µm = 1 000 000 = 0x000F4240.
    EXPECT_EQ(r[6], 0x000F);
    EXPECT_EQ(r[7], 0x4240);
    EXPECT_EQ(r[4], 0x000F);  // 4–5 actual position: the same place
    EXPECT_EQ(r[5], 0x4240);
    // 8–9 velocity: 2000 µm/s = 2 000 000 nm/s = 0x001E8480.
    EXPECT_EQ(r[8], 0x001E);
    EXPECT_EQ(r[9], 0x8480);
    EXPECT_EQ(r[2] & 0x1, 0) << "bit 0 (enabled) is clear at power-on";

    // 18 command: 1 enables; 19 counts it, 20 says accepted (0).
    ASSERT_EQ(modbus_write_register(ctx, 18, 1), 1);
    ASSERT_EQ(modbus_read_registers(ctx, 0, 27, r), 27);
    EXPECT_EQ(r[2] & 0x1, 1) << "bit 0 (enabled)";
    EXPECT_EQ(r[19], 1);
    EXPECT_EQ(r[20], 0);
    // Target 1015 µm = 0x000F7CD8, then 4 = move absolute.
    const std::uint16_t target[2] = {0x000F, 0x7CD8};
    ASSERT_EQ(modbus_write_registers(ctx, 6, 2, target), 2);
    ASSERT_EQ(modbus_write_register(ctx, 18, 4), 1);
    bool settled = false;
    for (int k = 0; k < 200 && !settled; ++k) {
        std::this_thread::sleep_for(10ms);
        ASSERT_EQ(modbus_read_registers(ctx, 0, 27, r), 27);
        settled = (r[2] & 0x2) == 0 && (r[2] & 0x4) != 0;  // bit 1 moving clear, bit 2 in position
    }
    EXPECT_TRUE(settled);
    EXPECT_EQ(r[19], 2);
    EXPECT_EQ(r[4], 0x000F);
    EXPECT_EQ(r[5], 0x7CD8);
    EXPECT_NEAR(sim.positionUm(), 1015.0, 1e-3);
    // That move is 100.07 fs of delay (δt = 2·Δx/c) in the simulated lab.
    EXPECT_NEAR(optics::delayFsAtCarriage(sim.positionUm(), 1000.0), 100.069, 0.01);
    // 5 = move relative: −15 µm (0xFFFFC568) back to 1000 µm.
    const std::uint16_t back[2] = {0xFFFF, 0xC568};
    ASSERT_EQ(modbus_write_registers(ctx, 6, 2, back), 2);
    ASSERT_EQ(modbus_write_register(ctx, 18, 5), 1);
    for (int k = 0; k < 200 && std::abs(sim.positionUm() - 1000.0) > 1e-3; ++k) {
        std::this_thread::sleep_for(10ms);
    }
    EXPECT_NEAR(sim.positionUm(), 1000.0, 1e-3);
    modbus_close(ctx);
    modbus_free(ctx);
}

// --- RemoteEx ---------------------------------------------------------------------------------

class RawLine {
public:
    explicit RawLine(std::uint16_t port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in to{};
        to.sin_family = AF_INET;
        to.sin_port = htons(port);
        ::inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
        connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&to), sizeof to) == 0;
    }
    ~RawLine() { ::close(fd_); }
    bool connected() const { return connected_; }

    // The next line up to and including its '\r' ("" after 2 s of silence).
    std::string line() {
        std::string out;
        char c = 0;
        while (true) {
            pollfd waiting{fd_, POLLIN, 0};
            if (::poll(&waiting, 1, 2000) <= 0 || ::recv(fd_, &c, 1, 0) != 1) return "";
            out.push_back(c);
            if (c == '\r') return out;
        }
    }
    std::string ask(const std::string& command) {
        ::send(fd_, command.data(), command.size(), MSG_NOSIGNAL);
        return line();
    }

private:
    int fd_ = -1;
    bool connected_ = false;
};

TEST(RemoteExManual, GreetingCommandWordsAndReplyCodesAreDevicesMds) {
    auto started = StreakUnitServer::start({});
    ASSERT_TRUE(started) << started.error().message;
    RawLine unit((*started)->port());
    ASSERT_TRUE(unit.connected());
    EXPECT_EQ(unit.line(), "RemoteEx Ready\r");
    // 3: not possible now (device commands need AppStart first).
    EXPECT_EQ(unit.ask("DevParamGet(Streakcamera,MCP Gain)\r"), "3,DevParamGet\r");
    EXPECT_EQ(unit.ask("AppStart()\r"), "0,AppStart\r");
    EXPECT_EQ(unit.ask("DevParamSet(Streakcamera,MCP Gain,30)\r"), "0,DevParamSet\r");
    EXPECT_EQ(unit.ask("DevParamGet(Streakcamera,MCP Gain)\r"), "0,DevParamGet,30\r");
    EXPECT_EQ(unit.ask("DevParamSet(Streakcamera,Mode,Focus)\r"), "0,DevParamSet\r");
    EXPECT_EQ(unit.ask("devparamget(streakcamera,Mode)\r"), "0,DevParamGet,Focus\r")
        << "RemoteEx names ignore case";
    EXPECT_EQ(unit.ask("DevParamSet(Streakcamera,Time Range,128 ps)\r"), "0,DevParamSet\r");
    EXPECT_EQ(unit.ask("DevParamGet(Streakcamera,Time Range)\r"), "0,DevParamGet,128 ps\r");
    EXPECT_EQ(unit.ask("DevParamInfoEx(Streakcamera,Mode)\r"),
              "0,DevParamInfoEx,Mode,Focus,2,1,1,2,Focus,Operate\r");
    EXPECT_EQ(unit.ask("DevParamSet(Streakcamera,MCP Gain)\r"), "6,DevParamSet\r");   // missing
    EXPECT_EQ(unit.ask("DevParamSet(Streakcamera,MCP Gain,64)\r"), "10,DevParamSet\r"); // range
    EXPECT_EQ(unit.ask("Calibrate()\r"), "2,Calibrate\r");  // unknown
    EXPECT_EQ(unit.ask("no parentheses\r"), "1,Unknown\r");  // syntax
    EXPECT_EQ(unit.ask("Stop()\r\n"), "0,Stop\r") << "a '\\n' after '\\r' is no command";
    EXPECT_EQ(unit.ask("AppEnd()\r"), "0,AppEnd\r");
    RawLine data((*started)->dataPort());
    ASSERT_TRUE(data.connected());
    EXPECT_EQ(data.line(), "RemoteEx Data Ready\r");
    EXPECT_EQ((*started)->settings().mcpGain, 30);
}

TEST(RemoteExManual, TimeRangesAreSpeltAsHpdTaSpellsThem) {
    EXPECT_EQ(remoteex::spellTimeRange(500e-12), "500 ps");
    EXPECT_EQ(remoteex::spellTimeRange(1e-9), "1 ns");
    EXPECT_EQ(remoteex::spellTimeRange(2.5e-9), "2.5 ns");
    EXPECT_EQ(remoteex::spellTimeRange(10e-6), "10 us");
    EXPECT_NEAR(*remoteex::secondsOfTimeRange("10 \xC2\xB5s"), 10e-6, 1e-18);
    EXPECT_NEAR(*remoteex::secondsOfTimeRange("1 ms"), 1e-3, 1e-15);
    EXPECT_FALSE(remoteex::secondsOfTimeRange("1ns"));
    EXPECT_FALSE(remoteex::secondsOfTimeRange("1 fortnight"));
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
