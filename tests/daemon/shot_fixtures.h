#pragma once
// Shot records with known contents, shared by the store tests and the h5py fixture writer.

#include <cstddef>
#include <cstdint>

#include <cup/daemon/shot_store.h>

namespace cup::test {

// Every dataset present, values from simple formulas (exact in float32) that
// read_shot_files.py recomputes: raw H×W, mask and calibrated mask mh×mw, cube B×mh×mw.
daemon::ShotRecord formulaShot(std::size_t height = 37, std::size_t width = 29,
                               std::size_t frames = 6, std::size_t maskHeight = 16,
                               std::size_t maskWidth = 12);

// The default shot's geometry with realistic contents: a rotating two-petal ring with noise
// (floats whose low mantissa bits are noise, as in a reconstruction), a noisy 287×256 raw frame.
daemon::ShotRecord realisticShot(std::size_t frames = 32, std::size_t size = 256,
                                 std::uint32_t seed = 1);

}  // namespace cup::test
