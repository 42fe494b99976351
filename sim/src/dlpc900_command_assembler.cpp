// DLPC900 command reassembly (dlpc900_command_assembler.h).

#include "dlpc900_command_assembler.h"

#include <algorithm>

namespace cup::sim {

std::optional<AssembledCommand> Dlpc900CommandAssembler::feed(const dlpc900::OutputReport& report) {
    // Bytes after the report ID.
    const std::uint8_t* bytes = report.data() + 1;
    constexpr std::size_t kBytes = dlpc900::kReportBytes;
    if (pending_) {
        const std::size_t n = std::min(missing_, kBytes);
        // Past the buffer the controller keeps nothing; the length stays declared.
        constexpr std::size_t kMaxData = dlpc900::kMaxCommandLength - dlpc900::kCommandCodeBytes;
        const std::size_t room =
            kMaxData > pending_->data.size() ? kMaxData - pending_->data.size() : 0;
        pending_->data.insert(pending_->data.end(), bytes, bytes + std::min(n, room));
        missing_ -= n;
    } else {
        AssembledCommand command;
        command.flags = bytes[0];
        command.sequence = bytes[1];
        command.declaredLength = static_cast<std::size_t>(bytes[2] | (bytes[3] << 8));
        if (report[0] != dlpc900::kReportId ||
            command.declaredLength < dlpc900::kCommandCodeBytes) {
            command.malformed = true;
            return command;
        }
        command.command = static_cast<std::uint16_t>(bytes[4] | (bytes[5] << 8));
        constexpr std::size_t kDataAt = dlpc900::kHeaderBytes + dlpc900::kCommandCodeBytes;
        const std::size_t dataBytes = command.declaredLength - dlpc900::kCommandCodeBytes;
        const std::size_t inFirst = std::min(dataBytes, kBytes - kDataAt);
        command.data.assign(bytes + kDataAt, bytes + kDataAt + inFirst);
        missing_ = dataBytes - inFirst;
        pending_ = std::move(command);
    }
    if (missing_ > 0) return std::nullopt;
    auto complete = std::move(pending_);
    pending_.reset();
    return complete;
}

void Dlpc900CommandAssembler::reset() {
    pending_.reset();
    missing_ = 0;
}

}  // namespace cup::sim
