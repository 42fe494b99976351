#pragma once
// The simulated delay stage: a libmodbus TCP server on a loopback address, speaking the register
// map of its own manual (cup/sim/protocol/stage_manual.h, written from DEVICES.md apart from the
// driver's), so that the real `modbus` driver (or any Modbus client, e.g. mbpoll) drives it
// over the wire and a driver that disagrees with the map fails its tests. Several clients at
// once; writes are checked before they are taken and bad ones answered with Modbus exceptions;
// fault knobs act on the wire.
// Thread-safe: the server runs on its own thread; every public call may come from any thread.
// Destroying the simulator stops that thread and closes every connection.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <cup/core/expected.h>
#include <cup/sim/protocol/stage_manual.h>
#include <cup/sim/stage_faults.h>
#include <cup/sim/stage_motion.h>

namespace cup::sim {

struct StageSimulatorConfig {
    std::string address = "127.0.0.1";  // loopback only (127.0.0.0/8)
    int port = 0;                       // 0 = any free port; see StageSimulator::port()
    int maxClients = 8;
    std::uint16_t modelId = 0x5D01;
    stage::RegisterMap map;
    stage::WordOrder wordOrder = stage::kDefaultWordOrder;
    double nmPerCount = stage::kNmPerCount;
    StageMotionConfig motion;
    std::uint64_t seed = 1;  // position noise
};

// What the stage really does, and the settings its registers hold.
struct StageSimulatorTruth {
    double positionUm = 0.0;  // the carriage itself, without read-back noise
    double speedUmPerS = 0.0;
    double targetUm = 0.0;
    bool enabled = false;
    bool moving = false;
    bool inPosition = false;
    bool homed = false;
    bool homing = false;
    std::uint16_t errorCode = 0;
    double velocityUmPerS = 0.0;
    double accelerationUmPerS2 = 0.0;
    double softLimitMinUm = 0.0;
    double softLimitMaxUm = 0.0;
    double inPositionWindowUm = 0.0;
    std::chrono::milliseconds settleTime{0};
    std::uint16_t commandCount = 0;  // the command sequence counter
    std::uint64_t requests = 0;      // Modbus requests received, all clients
};

class StageSimulator {
public:
    // Listens before returning, so that port() is known; a taken port is an error naming it.
    static Expected<std::unique_ptr<StageSimulator>> start(StageSimulatorConfig config);
    ~StageSimulator();
    StageSimulator(const StageSimulator&) = delete;
    StageSimulator& operator=(const StageSimulator&) = delete;

    const std::string& address() const;
    int port() const;

    // The carriage's true position: what the simulated optics see.
    double positionUm() const;
    StageSimulatorTruth truth() const;
    std::size_t connectedClients() const;

    StageFaults& faults();

    // Registers back to their power-on values and the axis disabled; the carriage stays where
    // it is (a controller restart: its settings are gone, the driver must write them again).
    void powerCycle();
    // The axis reports `code`, stops and refuses motion until a clear-error command.
    void raiseAxisError(std::uint16_t code);

private:
    struct Impl;
    explicit StageSimulator(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace cup::sim
