#pragma once
// Reassembles DLPC900 commands from output reports, as the controller's USB front end does:
// the first report has the header, the following ones continue the command with no header.
// Not thread-safe (the emulator calls it under its lock).

#include <cstdint>
#include <optional>
#include <vector>

#include <cup/sim/protocol/dlpc900_manual.h>

namespace cup::sim {

struct AssembledCommand {
    std::uint8_t flags = 0;
    std::uint8_t sequence = 0;
    std::uint16_t command = 0;
    std::vector<std::uint8_t> data;
    std::size_t declaredLength = 0;  // the header's length (command + data bytes)
    bool malformed = false;          // bad report ID or a length too short for a command
};

class Dlpc900CommandAssembler {
public:
    // The complete command once its last report is in.
    std::optional<AssembledCommand> feed(const dlpc900::OutputReport& report);
    void reset();

private:
    std::optional<AssembledCommand> pending_;
    std::size_t missing_ = 0;  // data bytes still to come
};

}  // namespace cup::sim
