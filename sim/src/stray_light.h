#pragma once
// Stray laser light on the photocathode: scatter off the interferometer's and relay's surfaces
// reaches the streak tube as a smooth wash, which over a frame looks like a plane. It rides
// on every light-spring shot, added before the MCP (so the gain map acts on it too).
// Pure function; thread-safe on distinct images.

#include <cup/core/cube.h>

namespace cup::sim {

// Adds a plane rising from 0 at the sensor's lowest corner to `rise` (photoelectrons) at its
// highest along `direction` (rad, counter-clockwise from +x, y up; rows grow downward).
void addStrayLightRamp(core::Image& photoelectrons, double rise, double direction);

}  // namespace cup::sim
