// The in-process HidTransport onto the emulator (dmd_emulator_transport.h).

#include <cup/sim/dmd_emulator_transport.h>

#include <type_traits>

namespace cup::sim {
namespace {

// The drivers' reports and the manual's must be the same bytes: a driver that disagreed with
// the DLPC900's 64-byte reports (and report ID) would not build against the emulator.
static_assert(std::is_same_v<drivers::HidOutputReport, dlpc900::OutputReport>,
              "the driver's HID output report is not the DLPC900's 1 + 64 bytes");
static_assert(std::is_same_v<drivers::HidInputReport, dlpc900::InputReport>,
              "the driver's HID input report is not the DLPC900's 64 bytes");
static_assert(drivers::kHidReportId == dlpc900::kReportId, "the DLPC900's report ID is 0");

Error unplugged(const std::string& what) {
    return Error{ErrorCode::kDeviceUnavailable, what, {{"transport", std::string("emulator")}}};
}

class EmulatorHidTransport final : public drivers::HidTransport {
public:
    explicit EmulatorHidTransport(Dlpc900Emulator& emulator) : emulator_(emulator) {}

    Status open(drivers::Deadline) override {
        connection_ = emulator_.openConnection().value_or(0);
        if (connection_ == 0) {
            return unplugged("not found: the emulated DLPC900 is unplugged (sim fault "
                             "'disconnect')");
        }
        return ok();
    }

    void close() override { connection_ = 0; }
    bool isOpen() const override { return connection_ != 0; }

    Status write(const drivers::HidOutputReport& report, drivers::Milliseconds) override {
        if (connection_ == 0) return unplugged("not open: connect the DMD first");
        if (!emulator_.hostWrite(connection_, report)) return lost();
        return ok();
    }

    Expected<bool> read(drivers::HidInputReport& report, drivers::Milliseconds timeout) override {
        if (connection_ == 0) return unplugged("not open: connect the DMD first");
        switch (emulator_.hostRead(connection_, report, drivers::Clock::now() + timeout)) {
            case Dlpc900Emulator::ReadResult::kReport: return true;
            case Dlpc900Emulator::ReadResult::kTimeout: return false;
            case Dlpc900Emulator::ReadResult::kDisconnected: break;
        }
        return lost();
    }

    std::string kind() const override { return "emulator"; }
    std::string address() const override { return "in-process DLPC900 emulator"; }

private:
    Error lost() {
        connection_ = 0;
        return unplugged("disconnected: the emulated DLPC900 went away (unplugged or power "
                         "cycled); reconnect the DMD");
    }

    Dlpc900Emulator& emulator_;
    std::uint64_t connection_ = 0;
};

}  // namespace

std::unique_ptr<drivers::HidTransport> makeEmulatorHidTransport(Dlpc900Emulator& emulator) {
    return std::make_unique<EmulatorHidTransport>(emulator);
}

}  // namespace cup::sim
