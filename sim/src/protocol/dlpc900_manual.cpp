// The simulator's DLPC900 transcription (cup/sim/protocol/dlpc900_manual.h).

#include <cup/sim/protocol/dlpc900_manual.h>

namespace cup::sim::dlpc900 {

std::optional<Command> knownCommand(std::uint16_t code) {
    for (const Command command :
         {Command::kErrorCode, Command::kErrorDescription, Command::kFirmwareVersion,
          Command::kFirmwareType, Command::kMainStatus, Command::kDisplayMode,
          Command::kPatternStartStop, Command::kInitBmpLoad, Command::kBmpLoad,
          Command::kLutConfiguration, Command::kLutDefinition}) {
        if (static_cast<std::uint16_t>(command) == code) return command;
    }
    return std::nullopt;
}

std::string_view toString(PixelByteOrder order) {
    switch (order) {
        case PixelByteOrder::kBigEndian: return "big_endian";
        case PixelByteOrder::kLittleEndian: return "little_endian";
        case PixelByteOrder::kTiReference: break;
    }
    return "ti_reference";
}

std::optional<PixelByteOrder> parsePixelByteOrder(std::string_view text) {
    for (const PixelByteOrder order : {PixelByteOrder::kTiReference, PixelByteOrder::kBigEndian,
                                       PixelByteOrder::kLittleEndian}) {
        if (text == toString(order)) return order;
    }
    return std::nullopt;
}

}  // namespace cup::sim::dlpc900
