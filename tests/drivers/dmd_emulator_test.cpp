// The emulated DLPC900 enforces the controller's rules and answers as the device does: each
// test breaks one rule through the real protocol layer and reads the error back.

#include <gtest/gtest.h>

#include <cup/drivers/dmd_image.h>
#include <cup/drivers/dmd_protocol.h>
#include <cup/sim/dmd_emulator.h>
#include <cup/sim/dmd_emulator_transport.h>

namespace cup::sim {
namespace {
namespace CUP_TEST_FILE_SCOPE {

namespace dlpc900 = drivers::dlpc900;
using dlpc900::Command;
using Bytes = std::vector<std::uint8_t>;

Bytes le(std::uint32_t value, int bytes) {
    Bytes out;
    for (int k = 0; k < bytes; ++k) out.push_back(static_cast<std::uint8_t>(value >> (8 * k)));
    return out;
}

template <typename T>
Status statusOf(const Expected<T>& result) {
    if (result) return ok();
    return fail(result.error());
}

Bytes concat(Bytes a, const Bytes& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

class Dlpc900EmulatorTest : public ::testing::Test {
protected:
    void SetUp() override {
        ASSERT_TRUE(transport_->open(deadline()));
    }

    static drivers::Deadline deadline() { return drivers::Clock::now() + drivers::Milliseconds{1000}; }

    Status write(Command command, const Bytes& data) { return link_.write(command, data, deadline()); }
    Status send(Command command, const Bytes& data) { return link_.send(command, data, deadline()); }

    // The error code a rejected command left, read back like the driver does.
    void expectRejected(const Status& status, dlpc900::ControllerError code, const char* why) {
        ASSERT_FALSE(status) << "the emulator accepted it";
        EXPECT_EQ(status.error().code, cup::ErrorCode::kDeviceFault);
        auto said = status.error().data.find("dlpc900_error");
        ASSERT_NE(said, status.error().data.end()) << status.error().message;
        EXPECT_EQ(std::get<std::int64_t>(said->second), static_cast<std::int64_t>(code))
            << status.error().message;
        EXPECT_NE(status.error().message.find(why), std::string::npos) << status.error().message;
    }

    Bytes lutEntry(std::uint32_t exposureUs = 1000, std::uint8_t bit = 0, std::uint8_t depth = 1) {
        dlpc900::LutEntry entry;
        entry.exposureUs = exposureUs;
        entry.bitPosition = bit;
        entry.bitDepth = depth;
        return dlpc900::encodeLutEntry(entry);
    }

    Status configure(std::uint8_t bit = 0) {
        CUP_TRY(write(Command::kPatternStartStop, {0}));
        CUP_TRY(write(Command::kDisplayMode, {3}));
        CUP_TRY(write(Command::kLutDefinition, lutEntry(1000, bit)));
        return write(Command::kLutConfiguration, concat(le(1, 2), le(0, 4)));
    }

    Status load(const Bytes& image) {
        CUP_TRY(write(Command::kInitBmpLoad, concat(le(0, 2), le(static_cast<std::uint32_t>(image.size()), 4))));
        for (std::size_t at = 0; at < image.size(); at += 504) {
            const std::size_t n = std::min<std::size_t>(504, image.size() - at);
            Bytes packet = le(static_cast<std::uint32_t>(n), 2);
            packet.insert(packet.end(), image.begin() + static_cast<std::ptrdiff_t>(at),
                          image.begin() + static_cast<std::ptrdiff_t>(at + n));
            CUP_TRY(send(Command::kBmpLoad, packet));
        }
        return link_.checkNoLatchedError(Command::kBmpLoad, deadline());
    }

    static Bytes imageOf(const drivers::BitPattern& plane, std::uint8_t bit = 0) {
        dlpc900::PackedImage packed{plane.height, plane.width, std::vector<std::uint32_t>(plane.bits.size())};
        for (std::size_t k = 0; k < plane.bits.size(); ++k) {
            packed.pixels[k] = static_cast<std::uint32_t>(plane.bits[k]) << bit;
        }
        return *dlpc900::encodeImage(packed);
    }

    static drivers::BitPattern checkerboard() {
        drivers::BitPattern plane(1080, 1920);
        for (std::size_t i = 0; i < plane.height; ++i) {
            for (std::size_t j = 0; j < plane.width; ++j) plane.at(i, j) = static_cast<std::uint8_t>((i / 8 + j / 8) % 2);
        }
        return plane;
    }

    Status showCheckerboard() {
        CUP_TRY(configure());
        CUP_TRY(load(imageOf(checkerboard())));
        return write(Command::kPatternStartStop, {2});
    }

    Dlpc900Emulator emulator_;
    std::unique_ptr<drivers::HidTransport> transport_ = makeEmulatorHidTransport(emulator_);
    dlpc900::Link link_{*transport_};
};

TEST_F(Dlpc900EmulatorTest, AnswersFirmwareQueries) {
    auto firmware = link_.readFirmware(deadline());
    ASSERT_TRUE(firmware) << firmware.error().message;
    EXPECT_EQ(firmware->applicationVersion, "6.0.0");
    EXPECT_EQ(firmware->dmdType, dlpc900::kDmdTypeDlp6500);
    EXPECT_EQ(firmware->tag, "cupd DLPC900 emulator");
}

TEST_F(Dlpc900EmulatorTest, ShowsTheUploadedPatternOnlyWhileRunning) {
    EXPECT_FALSE(emulator_.displayedPattern());
    ASSERT_TRUE(showCheckerboard());
    auto shown = emulator_.displayedPattern();
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, checkerboard());
    auto status = link_.read(Command::kMainStatus, deadline());
    ASSERT_TRUE(status);
    EXPECT_EQ((*status)[0] & 0x02, 0x02) << "sequencer running";
    ASSERT_TRUE(write(Command::kPatternStartStop, {0}));
    EXPECT_FALSE(emulator_.displayedPattern());
    EXPECT_EQ(emulator_.snapshot().imagesDecoded, 1u);
}

TEST_F(Dlpc900EmulatorTest, ShowsTheBitPlaneTheLutNames) {
    ASSERT_TRUE(configure(13));
    ASSERT_TRUE(load(imageOf(checkerboard(), 13)));
    ASSERT_TRUE(write(Command::kPatternStartStop, {2}));
    auto shown = emulator_.displayedPattern();
    ASSERT_TRUE(shown);
    EXPECT_EQ(*shown, checkerboard());
}

TEST_F(Dlpc900EmulatorTest, ModeChangeNeedsTheSequencerStopped) {
    ASSERT_TRUE(showCheckerboard());
    expectRejected(write(Command::kDisplayMode, {3}), dlpc900::ControllerError::kNotAllowedInMode,
                   "stop the sequencer");
    ASSERT_TRUE(write(Command::kPatternStartStop, {1}));  // paused is not stopped either
    expectRejected(write(Command::kDisplayMode, {0}), dlpc900::ControllerError::kNotAllowedInMode,
                   "stop the sequencer");
}

TEST_F(Dlpc900EmulatorTest, LutChangesNeedTheSequencerStopped) {
    ASSERT_TRUE(showCheckerboard());
    expectRejected(write(Command::kLutDefinition, lutEntry()), dlpc900::ControllerError::kNotAllowedInMode,
                   "before changing the LUT");
    expectRejected(write(Command::kLutConfiguration, concat(le(1, 2), le(0, 4))),
                   dlpc900::ControllerError::kNotAllowedInMode, "before configuring the LUT");
    expectRejected(write(Command::kInitBmpLoad, concat(le(0, 2), le(100, 4))),
                   dlpc900::ControllerError::kNotAllowedInMode, "before loading images");
}

TEST_F(Dlpc900EmulatorTest, LutNeedsAPatternMode) {
    expectRejected(write(Command::kLutDefinition, lutEntry()), dlpc900::ControllerError::kNotAllowedInMode,
                   "pattern display mode");
    expectRejected(write(Command::kInitBmpLoad, concat(le(0, 2), le(100, 4))),
                   dlpc900::ControllerError::kNotAllowedInMode, "on-the-fly mode");
}

TEST_F(Dlpc900EmulatorTest, CommandLengthsAreChecked) {
    expectRejected(write(Command::kDisplayMode, {3, 0}), dlpc900::ControllerError::kInvalidParameter,
                   "1 byte");
    expectRejected(write(Command::kDisplayMode, {4}), dlpc900::ControllerError::kInvalidParameter,
                   "does not exist");
    ASSERT_TRUE(write(Command::kDisplayMode, {3}));
    Bytes shortEntry = lutEntry();
    shortEntry.pop_back();
    expectRejected(write(Command::kLutDefinition, shortEntry), dlpc900::ControllerError::kInvalidParameter,
                   "12 bytes");
    expectRejected(write(Command::kLutConfiguration, le(1, 2)), dlpc900::ControllerError::kInvalidParameter,
                   "6 bytes");
    expectRejected(statusOf(link_.read(Command::kMainStatus, deadline(), Bytes{1})),
                   dlpc900::ControllerError::kInvalidParameter, "takes no parameters");
}

TEST_F(Dlpc900EmulatorTest, LutFieldsAreRangeChecked) {
    ASSERT_TRUE(write(Command::kDisplayMode, {3}));
    expectRejected(write(Command::kLutDefinition, lutEntry(50)), dlpc900::ControllerError::kExposureOutOfRange,
                   "105 us");
    expectRejected(write(Command::kLutDefinition, lutEntry(1000, 24)),
                   dlpc900::ControllerError::kBitNumberOutOfRange, "bit 23");
    expectRejected(write(Command::kLutDefinition, lutEntry(1000, 0, 2)),
                   dlpc900::ControllerError::kInvalidPatternDefinition, "1-bit");
    expectRejected(write(Command::kLutConfiguration, concat(le(2, 2), le(0, 4))),
                   dlpc900::ControllerError::kInvalidPatternDefinition, "entry 0 is not defined");
}

TEST_F(Dlpc900EmulatorTest, CommandOverTheBufferIsAnError) {
    // A header claiming 600 bytes, sent by hand: the protocol layer would refuse to build it.
    drivers::HidOutputReport first{};
    first[1] = dlpc900::kFlagReplyWanted;
    first[2] = 0x42;
    first[3] = 600 & 0xFF;
    first[4] = 600 >> 8;
    first[5] = 0x2A;
    first[6] = 0x1A;
    ASSERT_TRUE(transport_->write(first, drivers::Milliseconds{100}));
    for (int k = 0; k < 9; ++k) ASSERT_TRUE(transport_->write(drivers::HidOutputReport{}, drivers::Milliseconds{100}));
    drivers::HidInputReport reply{};
    auto got = transport_->read(reply, drivers::Milliseconds{1000});
    ASSERT_TRUE(got && *got);
    EXPECT_EQ(reply[1], 0x42);
    EXPECT_EQ(reply[0] & dlpc900::kFlagError, dlpc900::kFlagError);
    EXPECT_EQ(emulator_.snapshot().latchedError, static_cast<std::uint8_t>(dlpc900::ControllerError::kInvalidParameter));
    EXPECT_NE(emulator_.snapshot().latchedErrorText.find("512-byte command buffer"), std::string::npos);
}

TEST_F(Dlpc900EmulatorTest, BmpLoadMustNotAskForAReply) {
    ASSERT_TRUE(configure());
    ASSERT_TRUE(write(Command::kInitBmpLoad, concat(le(0, 2), le(100, 4))));
    expectRejected(write(Command::kBmpLoad, concat(le(4, 2), {1, 2, 3, 4})),
                   dlpc900::ControllerError::kInvalidParameter, "must not ask for a reply");
    // …and the load it belonged to is gone.
    ASSERT_TRUE(send(Command::kBmpLoad, concat(le(4, 2), {1, 2, 3, 4})));
    expectRejected(link_.checkNoLatchedError(Command::kBmpLoad, deadline()),
                   dlpc900::ControllerError::kNotAllowedInMode, "no BMP load in progress");
}

TEST_F(Dlpc900EmulatorTest, BmpLoadPacketsAreChecked) {
    ASSERT_TRUE(configure());
    ASSERT_TRUE(send(Command::kBmpLoad, concat(le(4, 2), {1, 2, 3, 4})));
    expectRejected(link_.checkNoLatchedError(Command::kBmpLoad, deadline()),
                   dlpc900::ControllerError::kNotAllowedInMode, "initialise it (0x1A2A) first");

    ASSERT_TRUE(write(Command::kInitBmpLoad, concat(le(0, 2), le(100, 4))));
    ASSERT_TRUE(send(Command::kBmpLoad, concat(le(5, 2), {1, 2, 3, 4})));
    expectRejected(link_.checkNoLatchedError(Command::kBmpLoad, deadline()),
                   dlpc900::ControllerError::kInvalidParameter, "says 5 bytes but carries 4");

    ASSERT_TRUE(write(Command::kInitBmpLoad, concat(le(0, 2), le(60, 4))));
    ASSERT_TRUE(send(Command::kBmpLoad, concat(le(64, 2), Bytes(64, 0))));
    expectRejected(link_.checkNoLatchedError(Command::kBmpLoad, deadline()),
                   dlpc900::ControllerError::kInvalidParameter, "more image bytes than the 60");
}

TEST_F(Dlpc900EmulatorTest, ImagesAreCheckedWhenComplete) {
    ASSERT_TRUE(configure());
    // Wrong size for the DMD.
    drivers::BitPattern small(100, 100);
    expectRejected(load(imageOf(small)), dlpc900::ControllerError::kInvalidParameter,
                   "the DMD has 1920x1080 mirrors");
    // Broken ERLE data.
    Bytes image = imageOf(checkerboard());
    image.resize(image.size() - 3);  // drops the end-of-image code
    auto header = dlpc900::encodeImageHeader({1920, 1080, static_cast<std::uint32_t>(image.size() - 48)});
    std::copy(header.begin(), header.end(), image.begin());
    expectRejected(load(image), dlpc900::ControllerError::kInvalidBmpCompression, "ERLE data");
    // No signature.
    image = imageOf(checkerboard());
    image[0] = 'X';
    expectRejected(load(image), dlpc900::ControllerError::kInvalidParameter, "Spld");
}

TEST_F(Dlpc900EmulatorTest, StartNeedsLutAndImagesLoadedSinceTheLutChanged) {
    ASSERT_TRUE(write(Command::kDisplayMode, {3}));
    expectRejected(write(Command::kPatternStartStop, {2}), dlpc900::ControllerError::kInvalidPatternDefinition,
                   "configure the pattern LUT");
    ASSERT_TRUE(configure());
    expectRejected(write(Command::kPatternStartStop, {2}), dlpc900::ControllerError::kBmpNotPresent,
                   "has not been loaded");
    ASSERT_TRUE(showCheckerboard());
    // A LUT change wants the images again (DLPU018, 0x1A2B).
    ASSERT_TRUE(configure());
    expectRejected(write(Command::kPatternStartStop, {2}), dlpc900::ControllerError::kBmpNotPresent,
                   "since the LUT last changed");
}

TEST_F(Dlpc900EmulatorTest, UnknownAndWrongDirectionCommands) {
    expectRejected(write(static_cast<Command>(0x1234), {}), dlpc900::ControllerError::kInvalidCommand,
                   "not a command");
    expectRejected(write(Command::kMainStatus, {1}), dlpc900::ControllerError::kInvalidCommand,
                   "read-only");
    expectRejected(statusOf(link_.read(Command::kInitBmpLoad, deadline())),
                   dlpc900::ControllerError::kInvalidCommand, "cannot be read");
}

TEST_F(Dlpc900EmulatorTest, ErrorCodeReadClearsIt) {
    auto rejected = write(Command::kDisplayMode, {9});
    ASSERT_FALSE(rejected);
    auto code = link_.read(Command::kErrorCode, deadline());
    ASSERT_TRUE(code);
    EXPECT_EQ(*code, Bytes{0}) << "the driver's read-back already cleared it";
    ASSERT_TRUE(send(Command::kDisplayMode, {9}));  // no reply: only the latch tells
    code = link_.read(Command::kErrorCode, deadline());
    ASSERT_TRUE(code);
    EXPECT_EQ(*code, Bytes{6});
    auto text = link_.read(Command::kErrorDescription, deadline());
    ASSERT_TRUE(text);
    EXPECT_EQ(text->size(), 128u);
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(text->data())), "display mode 9 does not exist (0-3)");
    code = link_.read(Command::kErrorCode, deadline());
    ASSERT_TRUE(code);
    EXPECT_EQ(*code, Bytes{0});
}

}  // namespace CUP_TEST_FILE_SCOPE
}  // namespace
}  // namespace cup::sim
