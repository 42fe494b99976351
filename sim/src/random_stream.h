#pragma once
// Counter-based random streams: a stream is named by (world seed, purpose, shot, index), so a
// shot's draws do not depend on what was drawn before it or on how work is split across
// threads. The samplers are written out (no std:: distributions) so that a seed gives the same
// frames with every standard library. Not thread-safe: one stream per thread of work.

#include <cstdint>

#include <cup/core/mask.h>

namespace cup::sim {

enum class RandomPurpose : std::uint64_t {
    kShot = 1,          // per-shot draws: jitter, phase, ellipticity axis
    kSensorNoise = 2,   // per-shot, per-row photon and read noise
    kFixedPattern = 3,  // per-world, per-row dark offset pattern
    kGainMap = 4,       // per-world, per-row white noise under the MCP gain map
};

class RandomStream {
public:
    RandomStream(std::uint64_t seed, RandomPurpose purpose, std::uint64_t shot,
                 std::uint64_t index);

    double uniform();                          // [0, 1)
    double uniformOpen();                      // (0, 1)
    double normal();                           // N(0, 1)
    double poisson(double mean);               // an integer count, as a double
    double gamma(double shape, double scale);  // shape > 0

private:
    double poissonSmall(double mean);
    double poissonLarge(double mean);

    core::SplitMix64 generator_;
    double spareNormal_ = 0;
    bool haveSpare_ = false;
};

}  // namespace cup::sim
