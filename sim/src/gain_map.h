#pragma once
// The MCP's gain across its face: 1 + σ·n(x, y), n a smooth Gaussian random field (zero mean,
// unit rms over the sensor, autocorrelation exp(−d²/ℓ²), ℓ = width / 8) from the world's seed
// alone. Channel plates are made in boules whose gain drifts smoothly across a plate, so the
// map is smooth on the scale of a beam, not pixel to pixel. Pure functions; thread-safe.

#include <cstdint>

#include <cup/core/cube.h>

namespace cup::sim {

// The correlation length ℓ of the map, pixels, for a sensor `columns` wide.
double gainMapCorrelationLength(std::size_t columns);

// rows × columns, each value 1 + sigma·n clipped at 0; an empty image when sigma is 0.
core::Image makeGainMap(std::size_t rows, std::size_t columns, double sigma, std::uint64_t seed);

}  // namespace cup::sim
