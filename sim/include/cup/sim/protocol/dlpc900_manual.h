#pragma once
// The simulator's own transcription of the TI DLPC900 (DLP6500) USB protocol, written from
// TI's programmer's guide (DLPU018) as DEVICES.md summarises it — never from the driver's
// headers, so that the emulator checks the driver instead of agreeing with it: a wrong number
// on either side makes the byte-for-byte tests (tests/drivers/dmd_*) fail.
// tests/sim/protocol_manual_test.cpp holds these numbers against the manual's.
// Constants, value types and pure functions only: thread-safe.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace cup::sim::dlpc900 {

// --- USB HID (DEVICES.md "DMD"): VID 0x0451, PID 0xC900, interface 0. A report carries 64
// bytes; the host puts the report ID (0: the device has unnumbered reports) in front of an
// output report, and reads input reports without it.
inline constexpr std::uint16_t kUsbVendorId = 0x0451;
inline constexpr std::uint16_t kUsbProductId = 0xC900;
inline constexpr std::size_t kReportBytes = 64;
inline constexpr std::uint8_t kReportId = 0x00;
using OutputReport = std::array<std::uint8_t, 1 + kReportBytes>;  // [0] = report ID
using InputReport = std::array<std::uint8_t, kReportBytes>;

// --- Report layout: [report ID] flags seq lenLSB lenMSB cmdLSB cmdMSB data…; a reply is
// flags seq lenLSB lenMSB data…. The length counts command + data bytes (request) or data bytes
// (reply); a longer message goes on in the next reports with no header.
inline constexpr std::uint8_t kFlagRead = 0b1000'0000;         // bit 7
inline constexpr std::uint8_t kFlagReplyWanted = 0b0100'0000;  // bit 6
inline constexpr std::uint8_t kFlagError = 0b0010'0000;        // bit 5, in replies
inline constexpr std::size_t kHeaderBytes = 4;                 // flags, seq, len (2)
inline constexpr std::size_t kCommandCodeBytes = 2;
// The command buffer (512 bytes) holds the header too.
inline constexpr std::size_t kCommandBufferBytes = 512;
inline constexpr std::size_t kMaxCommandLength = kCommandBufferBytes - kHeaderBytes;
inline constexpr std::size_t kMaxBmpChunkBytes = 504;  // data bytes of one BMP-load command
inline constexpr std::size_t kErrorDescriptionBytes = 128;

// --- The commands cupd uses (DEVICES.md's list, DLPU018's numbers).
enum class Command : std::uint16_t {
    kErrorCode = 0x0100,
    kErrorDescription = 0x0101,
    kFirmwareVersion = 0x0205,
    kFirmwareType = 0x0206,
    kMainStatus = 0x1A0C,
    kDisplayMode = 0x1A1B,
    kPatternStartStop = 0x1A24,
    kInitBmpLoad = 0x1A2A,
    kBmpLoad = 0x1A2B,
    kLutConfiguration = 0x1A31,
    kLutDefinition = 0x1A34,
};
// Every command above, for an interpreter that answers "invalid command" to the rest.
std::optional<Command> knownCommand(std::uint16_t code);

enum class DisplayMode : std::uint8_t {
    kVideo = 0,
    kPreStored = 1,
    kVideoPattern = 2,
    kOnTheFly = 3,
};
enum class Sequencer : std::uint8_t { kStop = 0, kPause = 1, kStart = 2 };

// 0x1A0C main status.
inline constexpr std::uint8_t kStatusParked = 0b01;            // bit 0
inline constexpr std::uint8_t kStatusSequencerRunning = 0b10;  // bit 1

// 0x0206: the DMD type byte of a DLP6500.
inline constexpr std::uint8_t kDmdTypeDlp6500 = 1;

// DLPU018 "Read Error Code" (0x0100): reading it clears it; 0x0101 describes it.
enum class ErrorCode : std::uint8_t {
    kNone = 0,
    kBatchChecksum = 1,
    kDeviceFailure = 2,
    kInvalidCommand = 3,
    kIncompatibleDmd = 4,
    kNotAllowedInMode = 5,
    kInvalidParameter = 6,
    kItemNotPresent = 7,
    kOutOfResource = 8,
    kInvalidBmpCompression = 9,
    kBitNumberOutOfRange = 10,
    kBmpNotPresent = 11,
    kDarkTimeOutOfRange = 12,
    kSignalDelayOutOfRange = 13,
    kExposureOutOfRange = 14,
    kPatternNumberOutOfRange = 15,
    kInvalidPatternDefinition = 16,
    kImageAddressOutOfRange = 17,
    kInternal = 255,
};

// --- 0x1A34 pattern LUT definition, 12 bytes (little-endian fields):
//   0–1 pattern index; 2–4 exposure µs; 5 bit 0 clear after exposure, bits 3:1 bit depth − 1,
//   bits 6:4 LEDs, bit 7 wait for trigger; 6–8 dark time µs; 9 bit 0 disable trigger 2, bit 1
//   bit depth + 8 (the DLPC900's 16-bit patterns); 10–11 image index (bits 10:0) and bit
//   position in the 24-bit image (bits 15:11).
inline constexpr std::size_t kLutDefinitionBytes = 12;
// 0x1A31: entries (2 bytes), repeat count (4 bytes; 0 = forever).
inline constexpr std::size_t kLutConfigurationBytes = 6;
// 0x1A2A: image index (2 bytes), bytes to come including the 48-byte header (4 bytes).
inline constexpr std::size_t kInitBmpLoadBytes = 6;
// 0x1A2B: a 2-byte count, then that many image bytes; never with the reply bit.
inline constexpr std::size_t kBmpCountBytes = 2;

// --- The DLP6500's mirror array.
struct MirrorArray {
    std::size_t height = 1080;
    std::size_t width = 1920;
    bool operator==(const MirrorArray&) const = default;
};

// --- Pattern images (DLPU018 "Initialize Pattern BMP Load"): a 48-byte header, then the
// pixels. Every pixel is 24 bits, each bit a separate 1-bit pattern (bit n = bit plane n).
//   0–3 "Spld"   4–5 width   6–7 height   8–11 data bytes after the header   12–19 FF × 8
//   20–23 background colour   24 reserved 0   25 compression   26 reserved 1   27–47 0
inline constexpr std::size_t kImageHeaderBytes = 48;
inline constexpr std::array<std::uint8_t, 4> kImageSignature = {'S', 'p', 'l', 'd'};
inline constexpr std::size_t kHeaderWidthAt = 4;
inline constexpr std::size_t kHeaderHeightAt = 6;
inline constexpr std::size_t kHeaderDataBytesAt = 8;
inline constexpr std::size_t kHeaderCompressionAt = 25;
inline constexpr std::size_t kBitPlanesPerImage = 24;
enum class Compression : std::uint8_t { kNone = 0, kRle = 1, kEnhancedRle = 2 };

// The three bytes of a pixel on the wire. TI's reference compressor writes bits 8–15, then
// 16–23, then 0–7; a pattern at bit 0 (all cupd uses) is thus the third byte, as TI's and the
// community's encoders agree. The order of the first two bytes has not been checked on
// hardware, so the emulator (like the driver, devices.dmd.pixel_byte_order) takes it as a
// setting, with TI's order as the default.
enum class PixelByteOrder {
    kTiReference,   // bits 8–15, 16–23, 0–7
    kBigEndian,     // bits 16–23, 8–15, 0–7
    kLittleEndian,  // bits 0–7, 8–15, 16–23
};
inline constexpr PixelByteOrder kDefaultPixelByteOrder = PixelByteOrder::kTiReference;
inline constexpr std::size_t kPixelBytes = 3;
// The shift of each wire byte within the 24-bit pixel, in wire order.
constexpr std::array<unsigned, kPixelBytes> pixelByteShifts(PixelByteOrder order) {
    switch (order) {
        case PixelByteOrder::kBigEndian: return {16, 8, 0};
        case PixelByteOrder::kLittleEndian: return {0, 8, 16};
        case PixelByteOrder::kTiReference: break;
    }
    return {8, 16, 0};
}
// The config spellings: ti_reference, big_endian, little_endian.
std::string_view toString(PixelByteOrder order);
std::optional<PixelByteOrder> parsePixelByteOrder(std::string_view text);

// --- TI's enhanced run-length encoding (DLPU018 "Enhanced Run-Length Encoding"):
//   n p          n copies of pixel p (n ≥ 1)
//   00 n p1…pn   n literal pixels
//   00 01 n      n pixels copied from the line above (n ≥ 1)
//   00 00        end of line            00 01 00   end of image
// A count below 128 is one byte; from 128 two: (n & 0x7F) | 0x80, then n >> 7.
inline constexpr std::uint8_t kErleEscape = 0x00;
inline constexpr std::uint8_t kErleEndOfLine = 0x00;  // after the escape
inline constexpr std::uint8_t kErleCopy = 0x01;       // after the escape; count 0: end of image
inline constexpr std::uint8_t kErleLongCount = 0x80;

}  // namespace cup::sim::dlpc900
