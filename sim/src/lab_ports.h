#pragma once
// Whether the simulated camera's GVCP port is free before Aravis tries it: its fake camera says
// it runs even when its bind failed, and when another simulated camera holds the port, that one
// answers the probe in its place. Thread-safe (no shared state).

#include <string>

#include <cup/core/expected.h>

namespace cup::sim {

inline constexpr unsigned kGvcpPort = 3956;

// device_unavailable naming address:3956 when the port is taken or no interface has the address.
Status checkGvcpPortFree(const std::string& address);

}  // namespace cup::sim
