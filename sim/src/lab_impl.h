#pragma once
// SimLab's insides, shared by its files (lab.cpp: start and wiring; lab_render.cpp: the camera's
// frames; lab_faults.cpp: sim.inject_fault; lab_truth.cpp: sim.get).
//
// Locks: worldMutex guards the World and what is derived from the devices into it; the camera's
// fault book has its own mutex. Neither is held while calling into a device that could call
// back, and the devices' own locks never call SimLab, so there is no order to get wrong.

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>

#include <cup/drivers/dmd_pattern.h>
#include <cup/sim/dmd_emulator.h>
#include <cup/sim/dmd_hid_tcp_server.h>
#include <cup/sim/fake_camera.h>
#include <cup/sim/lab.h>
#include <cup/sim/stage_simulator.h>
#include <cup/sim/streak_unit_server.h>
#include <cup/sim/world.h>

namespace cup::sim {

// The camera's knobs that FakeCamera cannot count or report itself.
struct CameraFaultBook {
    std::optional<std::int64_t> latencyMs;
    std::optional<std::int64_t> latencyRemaining;  // frames; none: until cleared
    bool noReply = false;
    bool disconnected = false;
    std::optional<std::int64_t> packetLossPercent;
};

struct SimLab::Impl {
    Impl(SimLabConfig labConfig, World initialWorld, drivers::MaskOrigin maskOrigin)
        : config(std::move(labConfig)), origin(maskOrigin), world(std::move(initialWorld)) {}

    // Brings the world up to what the devices show now: the DMD's mask window, the stage's
    // carriage as commanded delay, the streak unit's settings. With worldMutex held.
    void syncWorldLocked();
    // The camera's frame for `request`: a shot of the world, cut to the camera's ROI.
    core::RawFrame renderFrame(const RenderRequest& request);
    void countCameraFrame();  // a frame went out: counted faults run down

    SimLabConfig config;  // as started, with the ports the servers got
    const drivers::MaskOrigin origin;

    mutable std::mutex worldMutex;
    World world;
    std::optional<drivers::BitPattern> shownWindow;  // what the world's mask was made from
    bool delayWarned = false;

    mutable std::mutex cameraFaultsMutex;
    CameraFaultBook cameraFaults;

    // Declared in start order and destroyed in reverse: the camera first, so that no frame is
    // rendered from devices that are gone, and the emulator after its hid-tcp server.
    std::unique_ptr<Dlpc900Emulator> dmd;
    std::unique_ptr<DmdHidTcpServer> dmdServer;
    std::unique_ptr<StageSimulator> stage;
    std::unique_ptr<StreakUnitServer> streak;
    std::unique_ptr<FakeCamera> camera;
};

// The ROI of a camera frame cut from the world's sensor, which sits at the camera sensor's
// origin: output pixel (r, c) is the mean of the binV × binH sensor pixels from row
// offsetY + r·binV, column offsetX + c·binH; sensor pixels beyond the world's read `outside`
// (the dark offset: no light reaches them).
core::RawFrame cutRoi(const core::RawFrame& sensor, const RenderRequest& request,
                      std::uint16_t outside);

}  // namespace cup::sim
