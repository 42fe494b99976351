#pragma once
// What cupd-sim serves, read from a daemon config (config/lab-sim.json): the endpoints from its
// `devices` block — the very block the daemon's drivers read, so the two cannot disagree — and
// the world from its `simulator` block, which only cupd-sim reads. Value types.

#include <optional>
#include <string>

#include <cup/core/expected.h>
#include <cup/sim/lab.h>

namespace cup::sim::tool {

struct CupdSimOptions {
    std::string configPath;
    std::optional<std::string> cameraAddress;  // overrides devices.camera.address
};

struct CupdSimSetup {
    SimLabConfig lab;
    std::string logLevel = "info";
};

// invalid_params naming the key for anything the simulated lab cannot serve as configured
// (a stage on RTU, a DMD over hidapi, a non-loopback endpoint, a mask of another size than
// the world's, a `cup` geometry that differs from the world's).
Expected<CupdSimSetup> loadCupdSimSetup(const CupdSimOptions& options);

}  // namespace cup::sim::tool
