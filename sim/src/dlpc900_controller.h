#pragma once
// The DLPC900's command interpreter: display mode, sequencer, pattern LUT, on-the-fly image
// memory, error latch and status, with the rules the emulator enforces (dmd_emulator.h).
// It turns one assembled command into at most one reply; framing, faults and threads are the
// emulator's. Its error texts are ASCII, as the controller's are (0x0101). Not thread-safe.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <cup/drivers/dmd_pattern.h>
#include <cup/sim/dmd_emulator.h>
#include <cup/sim/protocol/dlpc900_manual.h>

#include "dlpc900_command_assembler.h"

namespace cup::sim {

struct ControllerReply {
    std::uint8_t flags = 0;
    std::uint8_t sequence = 0;
    std::vector<std::uint8_t> data;
};

class Dlpc900Controller {
public:
    explicit Dlpc900Controller(const Dlpc900EmulatorConfig& config);

    // The reply, when the command asked for one.
    std::optional<ControllerReply> execute(const AssembledCommand& command);
    // Rejects a command without running it (an injected NAK), latching `code`.
    std::optional<ControllerReply> reject(const AssembledCommand& command,
                                          dlpc900::ErrorCode code,
                                          const std::string& why);
    void powerOn();

    const std::optional<drivers::BitPattern>& displayed() const { return displayed_; }
    void fillSnapshot(Dlpc900Snapshot& snapshot) const;

private:
    using ControllerError = dlpc900::ErrorCode;
    // One 0x1A34 entry as the controller reads it (dlpc900_manual.h).
    struct LutEntry {
        std::uint16_t patternIndex = 0;
        std::uint32_t exposureUs = 0;
        bool clearAfterExposure = false;
        std::uint8_t bitDepth = 1;
        std::uint8_t leds = 0;
        bool waitForTrigger = false;
        std::uint32_t darkTimeUs = 0;
        bool disableTrigger2 = false;
        std::uint16_t imageIndex = 0;
        std::uint8_t bitPosition = 0;
    };
    struct Outcome {
        ControllerError code = ControllerError::kNone;
        std::string why;
        std::vector<std::uint8_t> data;  // a read's reply
    };
    struct Load {
        std::uint16_t imageIndex = 0;
        std::size_t expectedBytes = 0;
        std::vector<std::uint8_t> bytes;
    };
    struct Image {
        std::vector<std::uint32_t> pixels;
        bool current = false;  // loaded since the last LUT change
    };

    Outcome run(const AssembledCommand& command);
    Outcome read(std::uint16_t command);
    Outcome setDisplayMode(const std::vector<std::uint8_t>& data);
    Outcome startStop(const std::vector<std::uint8_t>& data);
    Outcome defineLut(const std::vector<std::uint8_t>& data);
    Outcome configureLut(const std::vector<std::uint8_t>& data);
    Outcome initBmpLoad(const std::vector<std::uint8_t>& data);
    Outcome bmpLoad(const std::vector<std::uint8_t>& data);
    Outcome decodeLoaded();
    void markImagesStale();
    bool sequencerIdle() const { return !running_ && !paused_; }
    void updateDisplayed();

    Dlpc900EmulatorConfig config_;
    std::uint8_t mode_ = 0;
    bool running_ = false;
    bool paused_ = false;
    std::vector<std::optional<LutEntry>> lut_;
    std::size_t lutEntries_ = 0;  // 0: not configured since the last definition
    std::optional<Load> load_;
    std::array<std::optional<Image>, 18> images_;
    std::optional<drivers::BitPattern> displayed_;
    std::uint8_t latchedError_ = 0;
    std::string latchedErrorText_;
    std::uint64_t imagesDecoded_ = 0;
    std::uint64_t executed_ = 0;
    std::uint64_t rejected_ = 0;
};

}  // namespace cup::sim
