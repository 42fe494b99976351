#include "shot_fixtures.h"

#include <cmath>
#include <random>

namespace cup::test {

daemon::ShotRecord formulaShot(std::size_t height, std::size_t width, std::size_t frames,
                               std::size_t maskHeight, std::size_t maskWidth) {
    daemon::ShotRecord r;
    r.raw.height = height;
    r.raw.width = width;
    r.raw.pixels.resize(height * width);
    for (std::size_t i = 0; i < height; ++i) {
        for (std::size_t j = 0; j < width; ++j) {
            r.raw.pixels[i * width + j] = static_cast<std::uint16_t>((i * 2579 + j * 31) % 65536);
        }
    }
    r.maskHeight = maskHeight;
    r.maskWidth = maskWidth;
    r.mask.resize(maskHeight * maskWidth);
    core::Image calibrated(maskHeight, maskWidth);
    for (std::size_t i = 0; i < maskHeight; ++i) {
        for (std::size_t j = 0; j < maskWidth; ++j) {
            r.mask[i * maskWidth + j] = (i * 7 + j * 3) % 5 == 0 ? 1 : 0;
            calibrated.at(i, j) =
                static_cast<float>(static_cast<double>(i) - static_cast<double>(j)) * 0.125f;
        }
    }
    r.calibratedMask = std::move(calibrated);
    core::Image dark(height, width);
    for (std::size_t i = 0; i < height; ++i) {
        for (std::size_t j = 0; j < width; ++j) {
            dark.at(i, j) = static_cast<float>(i) * 0.5f + static_cast<float>(j);
        }
    }
    r.dark = std::move(dark);
    core::Cube cube(frames, maskHeight, maskWidth);
    for (std::size_t b = 0; b < frames; ++b) {
        for (std::size_t i = 0; i < maskHeight; ++i) {
            for (std::size_t j = 0; j < maskWidth; ++j) {
                cube.at(b, i, j) = static_cast<float>(b * 1000 + i * 10 + j) * 0.25f - 100.0f;
            }
        }
    }
    r.cube = std::move(cube);
    for (std::size_t b = 0; b < frames; ++b) {
        r.timesPs.push_back(static_cast<double>(b) * 2.0);
        r.anglesDeg.push_back(static_cast<double>(b) * 1.5 - 3.0);
    }
    r.summary = {
        {"label", "h5py check ✓"},
        {"delay_fs", 30.0},
        {"stage_position_um", 12.5},
        {"reconstruct", true},
        {"source", {{"l1", 1}, {"l2", -1}, {"tau_ps", 40.0}}},
        // As a client's JSON arrives: non-negative integers parsed as unsigned.
        {"raw", nlohmann::json::parse(R"({"max": 65535, "saturated_pixels": 0})")},
        {"analysis",
         {{"omega_deg_per_ps", 1.2411},
          {"petals", 2},
          {"direction", "ccw"},
          {"warnings", {"no calibration"}},
          {"times_ps", r.timesPs}}},
        {"timings_ms", {{"save", 12.5}, {"readout", 40}}},
    };
    r.deviceSettings = {{"camera", {{"exposure_us", 100}, {"trigger", "software"}}}};
    r.reconstruction = {{"algorithm", "admm-tv"}, {"iterations", 100}, {"rho", 0.5}};
    r.effectiveConfig = {{"sim", {{"world", {{"seed", 7}}}}}};
    r.softwareVersion = "0.1.0-test";
    return r;
}

daemon::ShotRecord realisticShot(std::size_t frames, std::size_t size, std::uint32_t seed) {
    daemon::ShotRecord r = formulaShot(size + frames - 1, size, frames, size, size);
    std::mt19937 rng(seed);
    std::normal_distribution<float> noise(0.0f, 0.01f);
    std::poisson_distribution<int> photons(40);
    for (auto& p : r.raw.pixels) p = static_cast<std::uint16_t>(100 + photons(rng));
    auto& cube = *r.cube;
    const double c = static_cast<double>(size) / 2.0;
    for (std::size_t b = 0; b < frames; ++b) {
        for (std::size_t i = 0; i < size; ++i) {
            for (std::size_t j = 0; j < size; ++j) {
                const double x = (static_cast<double>(j) - c) / (c / 3.0);
                const double y = (static_cast<double>(i) - c) / (c / 3.0);
                const double radius = std::hypot(x, y);
                const double angle = std::atan2(y, x) + 0.1 * static_cast<double>(b);
                const double ring = std::exp(-(radius - 1.5) * (radius - 1.5));
                cube.at(b, i, j) =
                    static_cast<float>(ring * (1.0 + std::cos(2.0 * angle))) + noise(rng);
            }
        }
    }
    return r;
}

}  // namespace cup::test
