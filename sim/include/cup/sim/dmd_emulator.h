#pragma once
// An emulated TI DLPC900 with a DLP6500, behind the USB HID report interface: it takes the
// same 65-byte output reports a real one takes and answers with the same 64-byte input
// reports, so that the driver under test is the lab's driver. It enforces the controller's
// rules that DEVICES.md names — the sequencer stopped before mode or LUT changes, command and
// field lengths, the 512-byte command buffer, BMP loads only after their init and never with
// the reply bit — and answers a broken rule as the device does: the error flag in the reply
// (when one was asked for) and TI's error code latched for 0x0100/0x0101.
//
// The protocol is the emulator's own transcription of TI's manual (protocol/dlpc900_manual.h),
// not the driver's: the driver's tests against it check every byte the driver sends.
//
// Uploaded images are decoded with the emulator's own ERLE decoder; what the mirrors show
// (displayedPattern) is that decoded image's bit plane as the LUT selects it, so the simulated
// world images exactly what was uploaded. It emulates pattern-on-the-fly mode with 1-bit
// patterns and enhanced-RLE images, which is all cupd uses.
//
// Fault knobs act below the driver: added latency, replies that never come, an unplugged
// device, NAKs (protocol_error), stale reports ahead of the real reply.
// Thread-safe: every member may be called from any thread.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/drivers/device.h>       // Clock and Deadline, the drivers' time types
#include <cup/drivers/dmd_pattern.h>  // BitPattern, the value type of a mirror pattern
#include <cup/sim/protocol/dlpc900_manual.h>

namespace cup::sim {

enum class DmdFault {
    kLatency,        // value: ms added before each reply
    kNoReply,        // the reply is never sent
    kDisconnect,     // the device is unplugged: open connections die, new ones fail
    kProtocolError,  // a NAK: the reply has the error flag; value: TI error code (default 2)
    kStaleReply,     // value (default 1) copies of the previous reply arrive before the real one
};
const char* toString(DmdFault fault);
// The API's names (sim.inject_fault): latency_ms, no_reply, disconnect, protocol_error,
// stale_reply; anything else (drop_frames included: the DMD has no frames) is invalid_params.
Expected<DmdFault> parseDmdFault(std::string_view name);

struct DmdFaultState {
    DmdFault fault = DmdFault::kLatency;
    std::int64_t value = 0;
    std::optional<std::int64_t> remaining;  // hits left; none: until cleared
};

struct Dlpc900EmulatorConfig {
    dlpc900::MirrorArray geometry;  // DLP6500: 1920 × 1080
    std::uint8_t dmdType = dlpc900::kDmdTypeDlp6500;  // 0x0206's DMD type
    std::array<std::uint8_t, 3> firmwareVersion = {6, 0, 0};  // major, minor, patch
    std::string firmwareTag = "cupd DLPC900 emulator";
    // How the three bytes of a pixel arrive (dlpc900_manual.h): the emulator must be configured
    // as the driver is (devices.dmd.pixel_byte_order).
    dlpc900::PixelByteOrder pixelByteOrder = dlpc900::kDefaultPixelByteOrder;
};

struct Dlpc900Snapshot {
    std::uint8_t displayMode = 0;
    bool sequencerRunning = false;
    bool paused = false;
    std::size_t lutEntries = 0;  // configured (0x1A31)
    std::uint64_t imagesDecoded = 0;
    std::uint64_t commandsExecuted = 0;
    std::uint64_t commandsRejected = 0;
    std::uint8_t latchedError = 0;
    std::string latchedErrorText;
    std::uint64_t reportsReceived = 0;
    std::uint64_t repliesSent = 0;
};

class Dlpc900Emulator {
public:
    explicit Dlpc900Emulator(Dlpc900EmulatorConfig config = {});
    ~Dlpc900Emulator();
    Dlpc900Emulator(const Dlpc900Emulator&) = delete;
    Dlpc900Emulator& operator=(const Dlpc900Emulator&) = delete;

    // --- The USB side, for transports. A connection is one open of the device: it starts with
    // an empty input queue and dies when the device is unplugged.
    std::optional<std::uint64_t> openConnection();  // none while unplugged
    bool connectionAlive(std::uint64_t connection) const;
    // False when the connection is dead (the report is lost).
    bool hostWrite(std::uint64_t connection, const dlpc900::OutputReport& report);
    enum class ReadResult { kReport, kTimeout, kDisconnected };
    ReadResult hostRead(std::uint64_t connection, dlpc900::InputReport& report,
                        drivers::Deadline deadline);
    // For a transport with its own event loop: when the next queued reply becomes due, and a
    // non-blocking take of one that is.
    std::optional<drivers::Clock::time_point> nextReplyDue(std::uint64_t connection) const;
    bool takeDueReply(std::uint64_t connection, dlpc900::InputReport& report);

    // --- What the mirrors show: the whole array, or nothing while the sequencer is stopped.
    std::optional<drivers::BitPattern> displayedPattern() const;
    std::optional<core::Image> displayedMask() const;  // the same as 0/1 floats
    Dlpc900Snapshot snapshot() const;
    const Dlpc900EmulatorConfig& config() const;

    // --- Faults. `count` is how many hits (replies, or calls while unplugged) it lasts.
    void injectFault(DmdFault fault, std::int64_t value = 0,
                     std::optional<std::int64_t> count = std::nullopt);
    void clearFaults();
    std::vector<DmdFaultState> activeFaults() const;
    // Power lost and back: video mode, nothing loaded, connections dead.
    void powerCycle();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace cup::sim
