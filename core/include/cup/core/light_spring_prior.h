#pragma once
// How strong pnp-ffdnet's prior is on a light-spring shot. Light springs are smooth fields of
// 32 overlapping frames and want a stronger prior than natural video (sigma_scale 4 instead
// of 1); a dim shot's photon noise wants more again. The shot's own noise decides: the
// relative shot noise at the bright end of its dark-subtracted raw frame, from the camera's
// noise model (gain, excess noise factor, read noise) that the model fit also uses.

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/model_fit.h>

namespace cup::core {

// √var(m) / m at m = the 99th percentile of the frame's pixels, var in ADU² from `noise` as the
// model fit computes it (gain·F·m + (gain·read)², at least (0.1·gain)²). A frame without light there (m ≤ 0) or a noise model that is not
// positive and finite is an invalid_params Error.
Expected<double> brightRelativeNoise(const Image& measurement, const ModelFitNoise& noise);

// pnp-ffdnet's sigma_scale for a light-spring shot of that relative noise: the bright-shot
// scale up to kQuietShotRelativeNoise, the dim-shot scale from kDimShotRelativeNoise, and
// log-linear in between (README, "Learned denoiser", for the sweep behind the numbers).
inline constexpr double kBrightShotSigmaScale = 4.0;
inline constexpr double kDimShotSigmaScale = 16.0;
inline constexpr double kQuietShotRelativeNoise = 0.035;
inline constexpr double kDimShotRelativeNoise = 0.08;
double lightSpringSigmaScale(double relativeNoise);

}  // namespace cup::core
