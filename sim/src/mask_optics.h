#pragma once
// The DMD's pattern as the optics image it onto the scene grid: each mirror a unit square,
// shifted by the registration error, blurred by a Gaussian, and averaged over each scene
// pixel's area. Mirrors outside the pattern are off. With σ = 0 and no shift it is the
// nominal mask exactly; a sub-pixel shift alone is then linear interpolation.
// Pure function; thread-safe.

#include <cup/core/cube.h>
#include <cup/sim/world_config.h>

namespace cup::sim {

core::Image imageMask(const core::Image& nominal, double blurSigmaPx, PixelOffset registration);

// How the optics carry the pattern onto the scene grid (world_config.h's optics keys).
struct MaskImaging {
    double blurSigmaPx = 0;
    PixelOffset registration;
    double rotation = 0;       // rad, counter-clockwise as displayed, about the mask's centre
    double magnification = 1;  // scene pixels per mirror
};

MaskImaging maskImagingOf(const OpticsConfig& optics);

// The separable form above when the DMD is neither turned nor magnified (exact and fast), the
// affine one (mask_affine_optics.h) otherwise.
core::Image imageMask(const core::Image& nominal, const MaskImaging& imaging);

}  // namespace cup::sim
