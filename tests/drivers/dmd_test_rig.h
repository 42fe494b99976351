#pragma once
// Shared set-up of the DMD tests: an emulated DLPC900 and the real driver in front of it,
// over the in-process transport or over hid-tcp on 127.0.0.1 (a free port). The emulator
// speaks its own transcription of TI's protocol (sim/include/cup/sim/protocol/
// dlpc900_manual.h), so these tests compare the driver's bytes with the manual's.

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include <cup/drivers/dmd_dlpc900.h>
#include <cup/drivers/hid_backends.h>
#include <cup/sim/dmd_emulator.h>
#include <cup/sim/dmd_emulator_transport.h>
#include <cup/sim/dmd_hid_tcp_server.h>

namespace cup::test {

enum class DmdWire { kInProcess, kHidTcp };

inline const char* toString(DmdWire wire) {
    return wire == DmdWire::kInProcess ? "InProcess" : "HidTcp";
}

// Names the instances of a test parametrised over the wire.
inline std::string wireName(const ::testing::TestParamInfo<DmdWire>& tested) {
    return toString(tested.param);
}

inline std::size_t onCount(const drivers::BitPattern& pattern) {
    std::size_t on = 0;
    const std::uint8_t* bits = pattern.bits.data();
    for (std::size_t k = 0; k < pattern.bits.size(); ++k) on += bits[k];
    return on;
}

// A mirror array a sixteenth of the DLP6500's, for tests about the protocol rather than the
// image: the same commands, uploads in milliseconds even in sanitizer builds.
inline drivers::DmdGeometry smallArray() { return {270, 480}; }
inline sim::dlpc900::MirrorArray smallMirrors() { return {270, 480}; }  // the emulator's

struct DmdRig {
    std::unique_ptr<sim::Dlpc900Emulator> emulator;
    std::unique_ptr<sim::DmdHidTcpServer> server;  // hid-tcp only
    std::unique_ptr<drivers::Dmd> dmd;

    explicit DmdRig(DmdWire wire, drivers::Milliseconds timeout = drivers::Milliseconds{1000},
                    drivers::DmdSettings settings = {}, sim::Dlpc900EmulatorConfig emulated = {},
                    std::optional<drivers::dlpc900::PixelByteOrder> pixelByteOrder = {})
        : emulator(std::make_unique<sim::Dlpc900Emulator>(std::move(emulated))) {
        settings.geometry = {emulator->config().geometry.height, emulator->config().geometry.width};
        drivers::Dlpc900DmdConfig config;
        config.timeout = timeout;
        config.settings = settings;
        if (pixelByteOrder) config.pixelByteOrder = *pixelByteOrder;  // else the driver's default
        std::unique_ptr<drivers::HidTransport> transport;
        if (wire == DmdWire::kHidTcp) {
            auto started = sim::DmdHidTcpServer::start(*emulator, {"127.0.0.1", 0});
            if (!started) {
                ADD_FAILURE() << started.error().message;
                return;
            }
            server = std::move(*started);
            transport = drivers::makeHidTcpTransport({"127.0.0.1", server->port()});
        } else {
            transport = sim::makeEmulatorHidTransport(*emulator);
        }
        dmd = drivers::makeDlpc900Dmd(config, std::move(transport));
    }

    // The mask window of what the mirrors show, and whether every other mirror is off.
    std::optional<drivers::BitPattern> shownWindow(const drivers::MaskOrigin& origin,
                                                   std::size_t height, std::size_t width,
                                                   bool* restIsOff = nullptr) const {
        auto shown = emulator->displayedPattern();
        if (!shown) return std::nullopt;
        auto window = drivers::cutWindow(*shown, origin, height, width);
        if (!window) return std::nullopt;
        if (restIsOff != nullptr) *restIsOff = onCount(*shown) == onCount(*window);
        return std::move(*window);
    }
};

class Stopwatch {
public:
    double seconds() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    }

private:
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace cup::test
