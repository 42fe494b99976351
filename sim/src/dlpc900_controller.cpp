// The DLPC900's command interpreter (dlpc900_controller.h).

#include "dlpc900_controller.h"

#include <algorithm>
#include <cstdio>

#include <cup/sim/dmd_erle_decoder.h>

namespace cup::sim {

using dlpc900::Command;
using ControllerError = dlpc900::ErrorCode;

namespace {

constexpr std::size_t kLutCapacity = 400;           // entries, for every DMD but the DLP5500
constexpr std::uint32_t kMinExposureUs = 105;        // DLP6500, 1-bit patterns

std::uint32_t le(const std::vector<std::uint8_t>& d, std::size_t at, int bytes) {
    std::uint32_t v = 0;
    for (int k = 0; k < bytes; ++k) v |= static_cast<std::uint32_t>(d[at + static_cast<std::size_t>(k)]) << (8 * k);
    return v;
}

void appendLe(std::vector<std::uint8_t>& out, std::uint32_t value, int bytes) {
    for (int k = 0; k < bytes; ++k) out.push_back(static_cast<std::uint8_t>(value >> (8 * k)));
}

std::string hex16(std::uint16_t value) {
    char text[8];
    std::snprintf(text, sizeof text, "0x%04X", static_cast<unsigned>(value));
    return text;
}

bool isKnown(std::uint16_t command) { return dlpc900::knownCommand(command).has_value(); }

}  // namespace

Dlpc900Controller::Dlpc900Controller(const Dlpc900EmulatorConfig& config) : config_(config) {}

void Dlpc900Controller::powerOn() {
    mode_ = static_cast<std::uint8_t>(dlpc900::DisplayMode::kVideo);
    running_ = false;
    paused_ = false;
    lut_.clear();
    lutEntries_ = 0;
    load_.reset();
    for (auto& image : images_) image.reset();
    displayed_.reset();
    latchedError_ = 0;
    latchedErrorText_.clear();
}

std::optional<ControllerReply> Dlpc900Controller::execute(const AssembledCommand& command) {
    Outcome outcome = run(command);
    const bool failed = outcome.code != ControllerError::kNone;
    if (failed) {
        // The latch holds the latest error until a read of 0x0100 clears its code.
        latchedError_ = static_cast<std::uint8_t>(outcome.code);
        latchedErrorText_ = outcome.why;
        ++rejected_;
    } else {
        ++executed_;
    }
    if ((command.flags & dlpc900::kFlagReplyWanted) == 0) return std::nullopt;
    ControllerReply reply;
    reply.flags = static_cast<std::uint8_t>((command.flags & ~dlpc900::kFlagError) |
                                            (failed ? dlpc900::kFlagError : 0));
    reply.sequence = command.sequence;
    if (!failed) reply.data = std::move(outcome.data);
    return reply;
}

std::optional<ControllerReply> Dlpc900Controller::reject(const AssembledCommand& command,
                                                         ControllerError code,
                                                         const std::string& why) {
    latchedError_ = static_cast<std::uint8_t>(code);
    latchedErrorText_ = why;
    ++rejected_;
    if ((command.flags & dlpc900::kFlagReplyWanted) == 0) return std::nullopt;
    return ControllerReply{static_cast<std::uint8_t>(command.flags | dlpc900::kFlagError),
                           command.sequence,
                           {}};
}

Dlpc900Controller::Outcome Dlpc900Controller::run(const AssembledCommand& command) {
    if (command.malformed) {
        return {ControllerError::kInvalidCommand,
                "a report that cannot start a command (report ID not 0, or a length of " +
                    std::to_string(command.declaredLength) + " bytes)",
                {}};
    }
    if (command.declaredLength > dlpc900::kMaxCommandLength) {
        return {ControllerError::kInvalidParameter,
                std::to_string(command.declaredLength) + " command bytes overflow the " +
                    std::to_string(dlpc900::kCommandBufferBytes) + "-byte command buffer",
                {}};
    }
    if (!isKnown(command.command)) {
        return {ControllerError::kInvalidCommand,
                hex16(command.command) + " is not a command this emulator knows", {}};
    }
    const auto which = static_cast<Command>(command.command);
    if (which == Command::kBmpLoad && (command.flags & dlpc900::kFlagReplyWanted) != 0) {
        load_.reset();
        return {ControllerError::kInvalidParameter,
                "BMP load (0x1A2B) must not ask for a reply: the reply would overwrite the "
                "buffer it fills; the load is abandoned",
                {}};
    }
    if ((command.flags & dlpc900::kFlagRead) != 0) {
        if ((command.flags & dlpc900::kFlagReplyWanted) == 0) {
            return {ControllerError::kInvalidParameter,
                    "a read of " + hex16(command.command) + " must ask for a reply (flags bit 6)",
                    {}};
        }
        if (!command.data.empty()) {
            return {ControllerError::kInvalidParameter,
                    "a read of " + hex16(command.command) + " takes no parameters, got " +
                        std::to_string(command.data.size()) + " bytes",
                    {}};
        }
        return read(command.command);
    }
    switch (which) {
        case Command::kDisplayMode: return setDisplayMode(command.data);
        case Command::kPatternStartStop: return startStop(command.data);
        case Command::kLutDefinition: return defineLut(command.data);
        case Command::kLutConfiguration: return configureLut(command.data);
        case Command::kInitBmpLoad: return initBmpLoad(command.data);
        case Command::kBmpLoad: return bmpLoad(command.data);
        default: break;
    }
    return {ControllerError::kInvalidCommand, hex16(command.command) + " is read-only", {}};
}

Dlpc900Controller::Outcome Dlpc900Controller::read(std::uint16_t command) {
    Outcome out;
    switch (static_cast<Command>(command)) {
        case Command::kErrorCode:
            out.data = {latchedError_};
            latchedError_ = 0;
            return out;
        case Command::kErrorDescription:
            out.data.assign(dlpc900::kErrorDescriptionBytes, 0);
            std::copy_n(latchedErrorText_.begin(),
                        std::min(latchedErrorText_.size(), dlpc900::kErrorDescriptionBytes - 1),
                        out.data.begin());
            return out;
        case Command::kFirmwareVersion: {
            const auto& v = config_.firmwareVersion;
            // application, API, software configuration, sequencer configuration revisions
            for (int block = 0; block < 4; ++block) {
                const bool application = block == 0;
                appendLe(out.data, application ? v[2] : 0, 2);
                out.data.push_back(application ? v[1] : 0);
                out.data.push_back(application ? v[0] : static_cast<std::uint8_t>(block == 1));
            }
            return out;
        }
        case Command::kFirmwareType:
            out.data.assign(32, 0);
            out.data[0] = config_.dmdType;
            std::copy_n(config_.firmwareTag.begin(), std::min<std::size_t>(config_.firmwareTag.size(), 30),
                        out.data.begin() + 1);
            return out;
        case Command::kMainStatus:
            out.data = {static_cast<std::uint8_t>(running_ ? dlpc900::kStatusSequencerRunning : 0)};
            return out;
        case Command::kDisplayMode: out.data = {mode_}; return out;
        case Command::kPatternStartStop:
            out.data = {static_cast<std::uint8_t>(running_ ? 2 : paused_ ? 1 : 0)};
            return out;
        case Command::kLutConfiguration:
            appendLe(out.data, static_cast<std::uint32_t>(lutEntries_), 2);
            appendLe(out.data, 0, 4);
            return out;
        default: break;
    }
    return {ControllerError::kInvalidCommand, hex16(command) + " cannot be read", {}};
}

Dlpc900Controller::Outcome Dlpc900Controller::setDisplayMode(const std::vector<std::uint8_t>& data) {
    if (data.size() != 1) {
        return {ControllerError::kInvalidParameter,
                "display mode takes 1 byte, got " + std::to_string(data.size()), {}};
    }
    if (data[0] > static_cast<std::uint8_t>(dlpc900::DisplayMode::kOnTheFly)) {
        return {ControllerError::kInvalidParameter,
                "display mode " + std::to_string(data[0]) + " does not exist (0-3)", {}};
    }
    if (!sequencerIdle()) {
        return {ControllerError::kNotAllowedInMode,
                "stop the sequencer (0x1A24 = 0) before changing the display mode", {}};
    }
    mode_ = data[0];
    lut_.clear();
    lutEntries_ = 0;
    load_.reset();
    for (auto& image : images_) image.reset();
    displayed_.reset();
    return {};
}

Dlpc900Controller::Outcome Dlpc900Controller::startStop(const std::vector<std::uint8_t>& data) {
    if (data.size() != 1) {
        return {ControllerError::kInvalidParameter,
                "pattern start/stop takes 1 byte, got " + std::to_string(data.size()), {}};
    }
    switch (static_cast<dlpc900::Sequencer>(data[0])) {
        case dlpc900::Sequencer::kStop:
            running_ = false;
            paused_ = false;
            displayed_.reset();
            return {};
        case dlpc900::Sequencer::kPause:
            if (running_) {
                running_ = false;
                paused_ = true;  // the current pattern stays on the mirrors
            }
            return {};
        case dlpc900::Sequencer::kStart: break;
        default:
            return {ControllerError::kInvalidParameter,
                    "pattern start/stop " + std::to_string(data[0]) + " does not exist (0-2)", {}};
    }
    if (mode_ != static_cast<std::uint8_t>(dlpc900::DisplayMode::kOnTheFly)) {
        return {ControllerError::kNotAllowedInMode,
                "starting patterns needs pattern on-the-fly mode (3; the emulator has no "
                "pre-stored images); the display mode is " + std::to_string(mode_),
                {}};
    }
    if (lutEntries_ == 0) {
        return {ControllerError::kInvalidPatternDefinition,
                "configure the pattern LUT (0x1A31) after defining it, before starting", {}};
    }
    for (std::size_t e = 0; e < lutEntries_; ++e) {
        const auto index = lut_[e]->imageIndex;
        if (!images_[index] || !images_[index]->current) {
            return {ControllerError::kBmpNotPresent,
                    "image " + std::to_string(index) + " (LUT entry " + std::to_string(e) +
                        ") has not been loaded since the LUT last changed",
                    {}};
        }
    }
    running_ = true;
    paused_ = false;
    updateDisplayed();
    return {};
}

Dlpc900Controller::Outcome Dlpc900Controller::defineLut(const std::vector<std::uint8_t>& data) {
    if (data.size() != dlpc900::kLutDefinitionBytes) {
        return {ControllerError::kInvalidParameter,
                "a LUT definition has 12 bytes, got " + std::to_string(data.size()), {}};
    }
    if (mode_ != static_cast<std::uint8_t>(dlpc900::DisplayMode::kPreStored) &&
        mode_ != static_cast<std::uint8_t>(dlpc900::DisplayMode::kOnTheFly)) {
        return {ControllerError::kNotAllowedInMode,
                "set a pattern display mode (0x1A1B = 1 or 3) before defining the LUT", {}};
    }
    if (!sequencerIdle()) {
        return {ControllerError::kNotAllowedInMode,
                "stop the sequencer (0x1A24 = 0) before changing the LUT", {}};
    }
    LutEntry entry;
    entry.patternIndex = static_cast<std::uint16_t>(le(data, 0, 2));
    entry.exposureUs = le(data, 2, 3);
    entry.clearAfterExposure = (data[5] & 0x01) != 0;
    entry.bitDepth = static_cast<std::uint8_t>(((data[5] >> 1) & 0x7) + 1 + ((data[9] & 0x02) ? 8 : 0));
    entry.leds = static_cast<std::uint8_t>((data[5] >> 4) & 0x7);
    entry.waitForTrigger = (data[5] & 0x80) != 0;
    entry.darkTimeUs = le(data, 6, 3);
    entry.disableTrigger2 = (data[9] & 0x01) != 0;
    const std::uint32_t image = le(data, 10, 2);
    entry.imageIndex = static_cast<std::uint16_t>(image & 0x7FF);
    entry.bitPosition = static_cast<std::uint8_t>(image >> 11);

    if (entry.patternIndex >= kLutCapacity) {
        return {ControllerError::kPatternNumberOutOfRange,
                "pattern index " + std::to_string(entry.patternIndex) + " is past the " +
                    std::to_string(kLutCapacity) + "-entry LUT", {}};
    }
    if (entry.exposureUs < kMinExposureUs) {
        return {ControllerError::kExposureOutOfRange,
                "exposure " + std::to_string(entry.exposureUs) + " us is below the DLP6500's " +
                    std::to_string(kMinExposureUs) + " us for 1-bit patterns", {}};
    }
    if (entry.bitDepth != 1) {
        return {ControllerError::kInvalidPatternDefinition,
                "bit depth " + std::to_string(entry.bitDepth) +
                    ": the emulator shows 1-bit patterns only", {}};
    }
    if (entry.imageIndex >= images_.size()) {
        return {ControllerError::kImageAddressOutOfRange,
                "image index " + std::to_string(entry.imageIndex) + " is past the 18 images", {}};
    }
    if (entry.bitPosition >= dlpc900::kBitPlanesPerImage) {
        return {ControllerError::kBitNumberOutOfRange,
                "bit position " + std::to_string(entry.bitPosition) + " is past bit 23", {}};
    }
    if (lut_.size() <= entry.patternIndex) lut_.resize(entry.patternIndex + std::size_t{1});
    lut_[entry.patternIndex] = entry;
    lutEntries_ = 0;  // a definition takes effect with the next configuration
    markImagesStale();
    return {};
}

Dlpc900Controller::Outcome Dlpc900Controller::configureLut(const std::vector<std::uint8_t>& data) {
    if (data.size() != dlpc900::kLutConfigurationBytes) {
        return {ControllerError::kInvalidParameter,
                "a LUT configuration has 6 bytes, got " + std::to_string(data.size()), {}};
    }
    if (!sequencerIdle()) {
        return {ControllerError::kNotAllowedInMode,
                "stop the sequencer (0x1A24 = 0) before configuring the LUT", {}};
    }
    const std::size_t entries = le(data, 0, 2) & 0x7FF;
    if (entries == 0 || entries > kLutCapacity) {
        return {ControllerError::kPatternNumberOutOfRange,
                std::to_string(entries) + " LUT entries: 1 to " + std::to_string(kLutCapacity),
                {}};
    }
    for (std::size_t e = 0; e < entries; ++e) {
        if (e >= lut_.size() || !lut_[e]) {
            return {ControllerError::kInvalidPatternDefinition,
                    "LUT entry " + std::to_string(e) + " is not defined (0x1A34)", {}};
        }
    }
    lutEntries_ = entries;
    markImagesStale();
    return {};
}

Dlpc900Controller::Outcome Dlpc900Controller::initBmpLoad(const std::vector<std::uint8_t>& data) {
    load_.reset();
    if (data.size() != dlpc900::kInitBmpLoadBytes) {
        return {ControllerError::kInvalidParameter,
                "initialise BMP load has 6 bytes, got " + std::to_string(data.size()), {}};
    }
    if (mode_ != static_cast<std::uint8_t>(dlpc900::DisplayMode::kOnTheFly)) {
        return {ControllerError::kNotAllowedInMode,
                "BMP loads need pattern on-the-fly mode (0x1A1B = 3)", {}};
    }
    if (!sequencerIdle()) {
        return {ControllerError::kNotAllowedInMode,
                "stop the sequencer (0x1A24 = 0) before loading images", {}};
    }
    const std::size_t index = le(data, 0, 2) & 0x1F;
    const std::size_t bytes = le(data, 2, 4);
    if (index >= images_.size()) {
        return {ControllerError::kImageAddressOutOfRange,
                "image index " + std::to_string(index) + " is past the 18 images", {}};
    }
    const std::size_t memory =
        dlpc900::kImageHeaderBytes + 4 * config_.geometry.width * config_.geometry.height;
    if (bytes < dlpc900::kImageHeaderBytes + 3) {
        return {ControllerError::kInvalidParameter,
                std::to_string(bytes) + " bytes cannot hold the 48-byte header and an image", {}};
    }
    if (bytes > memory) {
        return {ControllerError::kOutOfResource,
                std::to_string(bytes) + " bytes exceed the image memory (" +
                    std::to_string(memory) + ")", {}};
    }
    load_ = Load{static_cast<std::uint16_t>(index), bytes, {}};
    load_->bytes.reserve(bytes);
    return {};
}

Dlpc900Controller::Outcome Dlpc900Controller::bmpLoad(const std::vector<std::uint8_t>& data) {
    if (!load_) {
        return {ControllerError::kNotAllowedInMode,
                "no BMP load in progress: initialise it (0x1A2A) first", {}};
    }
    auto abandon = [&](std::string why) {
        load_.reset();
        return Outcome{ControllerError::kInvalidParameter, std::move(why) + "; the load is abandoned", {}};
    };
    if (data.size() < dlpc900::kBmpCountBytes) {
        return abandon("a BMP-load packet needs its 2-byte count");
    }
    const std::size_t count = le(data, 0, 2) & 0x3FF;
    if (count > dlpc900::kMaxBmpChunkBytes) {
        return abandon("a BMP-load packet of " + std::to_string(count) + " bytes (at most 504)");
    }
    if (count != data.size() - dlpc900::kBmpCountBytes) {
        return abandon("a BMP-load packet says " + std::to_string(count) + " bytes but carries " +
                       std::to_string(data.size() - dlpc900::kBmpCountBytes));
    }
    if (load_->bytes.size() + count > load_->expectedBytes) {
        return abandon("more image bytes than the " + std::to_string(load_->expectedBytes) +
                       " announced");
    }
    load_->bytes.insert(load_->bytes.end(),
                        data.begin() + static_cast<std::ptrdiff_t>(dlpc900::kBmpCountBytes),
                        data.end());
    if (load_->bytes.size() < load_->expectedBytes) return {};
    return decodeLoaded();
}

Dlpc900Controller::Outcome Dlpc900Controller::decodeLoaded() {
    Load load = std::move(*load_);
    load_.reset();
    const auto& b = load.bytes;
    if (!std::equal(dlpc900::kImageSignature.begin(), dlpc900::kImageSignature.end(), b.begin())) {
        return {ControllerError::kInvalidParameter, "the image header lacks its \"Spld\" signature", {}};
    }
    const std::size_t width = le(b, dlpc900::kHeaderWidthAt, 2);
    const std::size_t height = le(b, dlpc900::kHeaderHeightAt, 2);
    const std::size_t dataBytes = le(b, dlpc900::kHeaderDataBytesAt, 4);
    const std::uint8_t compression = b[dlpc900::kHeaderCompressionAt];
    if (width != config_.geometry.width || height != config_.geometry.height) {
        return {ControllerError::kInvalidParameter,
                "the image is " + std::to_string(width) + "x" + std::to_string(height) +
                    "; the DMD has " + std::to_string(config_.geometry.width) + "x" +
                    std::to_string(config_.geometry.height) + " mirrors", {}};
    }
    if (dataBytes != b.size() - dlpc900::kImageHeaderBytes) {
        return {ControllerError::kInvalidParameter,
                "the header counts " + std::to_string(dataBytes) + " data bytes, the load had " +
                    std::to_string(b.size() - dlpc900::kImageHeaderBytes), {}};
    }
    if (compression != static_cast<std::uint8_t>(dlpc900::Compression::kEnhancedRle)) {
        return {ControllerError::kInvalidBmpCompression,
                "compression " + std::to_string(compression) +
                    ": the emulator expands enhanced RLE (2) only", {}};
    }
    auto pixels = decodeErle(std::span(b).subspan(dlpc900::kImageHeaderBytes), width, height,
                             config_.pixelByteOrder);
    if (!pixels) return {ControllerError::kInvalidBmpCompression, pixels.error().message, {}};
    images_[load.imageIndex] = Image{std::move(*pixels), true};
    ++imagesDecoded_;
    return {};
}

void Dlpc900Controller::markImagesStale() {
    for (auto& image : images_) {
        if (image) image->current = false;
    }
}

void Dlpc900Controller::updateDisplayed() {
    // With one LUT entry (what cupd defines) the mirrors hold that pattern; with more, the
    // sequence cycles and the first entry stands for it.
    const auto& entry = *lut_[0];
    const auto& image = *images_[entry.imageIndex];
    drivers::BitPattern shown(config_.geometry.height, config_.geometry.width);
    const std::uint32_t* in = image.pixels.data();
    std::uint8_t* out = shown.bits.data();
    for (std::size_t k = 0; k < shown.bits.size(); ++k) {
        out[k] = static_cast<std::uint8_t>((in[k] >> entry.bitPosition) & 1u);
    }
    displayed_ = std::move(shown);
}

void Dlpc900Controller::fillSnapshot(Dlpc900Snapshot& snapshot) const {
    snapshot.displayMode = mode_;
    snapshot.sequencerRunning = running_;
    snapshot.paused = paused_;
    snapshot.lutEntries = lutEntries_;
    snapshot.imagesDecoded = imagesDecoded_;
    snapshot.commandsExecuted = executed_;
    snapshot.commandsRejected = rejected_;
    snapshot.latchedError = latchedError_;
    snapshot.latchedErrorText = latchedErrorText_;
}

}  // namespace cup::sim
