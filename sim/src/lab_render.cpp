// The simulated camera's frames: at each trigger a shot of the world as the devices have set it
// up at that moment, cut to the camera's region of interest.

#include <algorithm>
#include <cmath>

#include <spdlog/spdlog.h>

#include "lab_impl.h"

namespace cup::sim {

core::RawFrame cutRoi(const core::RawFrame& sensor, const RenderRequest& request,
                      std::uint16_t outside) {
    core::RawFrame out;
    out.width = static_cast<std::size_t>(std::max(request.width, 0));
    out.height = static_cast<std::size_t>(std::max(request.height, 0));
    out.pixels.assign(out.width * out.height, outside);
    const auto binH = static_cast<std::size_t>(std::max(request.binningHorizontal, 1));
    const auto binV = static_cast<std::size_t>(std::max(request.binningVertical, 1));
    const auto offsetX = static_cast<std::size_t>(std::max(request.offsetX, 0));
    const auto offsetY = static_cast<std::size_t>(std::max(request.offsetY, 0));
    const double perBin = 1.0 / static_cast<double>(binH * binV);
    for (std::size_t r = 0; r < out.height; ++r) {
        for (std::size_t c = 0; c < out.width; ++c) {
            double sum = 0;
            for (std::size_t dy = 0; dy < binV; ++dy) {
                const std::size_t row = offsetY + r * binV + dy;
                for (std::size_t dx = 0; dx < binH; ++dx) {
                    const std::size_t column = offsetX + c * binH + dx;
                    sum += row < sensor.height && column < sensor.width ? sensor.at(row, column)
                                                                        : outside;
                }
            }
            out.pixels[r * out.width + c] = static_cast<std::uint16_t>(std::lround(sum * perBin));
        }
    }
    return out;
}

core::RawFrame SimLab::Impl::renderFrame(const RenderRequest& request) {
    core::RawFrame sensor;
    std::uint16_t outside = 0;
    {
        std::lock_guard lock(worldMutex);
        syncWorldLocked();
        outside = static_cast<std::uint16_t>(
            std::clamp(std::lround(world.config().sensor.darkOffsetAdu), 0L, 65535L));
        auto shot = world.acquire();
        if (shot) {
            sensor = std::move(*shot);
        } else {
            spdlog::warn("simulated lab: the world cannot render a shot: {}", shot.error().message);
        }
    }
    countCameraFrame();
    return cutRoi(sensor, request, outside);
}

void SimLab::Impl::countCameraFrame() {
    bool latencyOver = false;
    {
        std::lock_guard lock(cameraFaultsMutex);
        auto& remaining = cameraFaults.latencyRemaining;
        if (cameraFaults.latencyMs && remaining && --*remaining <= 0) {
            cameraFaults.latencyMs.reset();
            remaining.reset();
            latencyOver = true;
        }
    }
    // FakeCamera released its own lock before asking for this frame.
    if (latencyOver) camera->setLatency(Milliseconds{0});
}

}  // namespace cup::sim
