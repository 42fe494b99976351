#pragma once
// The DMD's pattern imaged through a rotation and magnification (world_config.h, PHYSICS.md
// "Beyond the default world"): each mirror a unit square on the mirror plane, carried onto the
// scene grid by c + t + m R(θ)(q − c), blurred by a Gaussian, averaged over each scene pixel.
// Each pixel is split into 8 × 8 cells; a cell's transmission is the on-mirror area its
// back-projection onto the mirror plane covers (exact polygon clipping), the blur is applied on
// the cells and the cells are averaged into the pixel. Mirrors outside the pattern are off.
// Pure function; thread-safe.

#include <cup/core/cube.h>

#include "mask_optics.h"

namespace cup::sim {

core::Image imageMaskAffine(const core::Image& nominal, const MaskImaging& imaging);

}  // namespace cup::sim
