#pragma once
// Photon transfer (PHYSICS.md, "Calibrations a lab runs"): flat fields at several lamp levels
// give the sensor's noise model, var_ADU = g·F·mean_ADU + (g·σ_read)², which is what the model
// fit's weights and pnp-ffdnet's prior strength need (ModelFitNoise).
//
// What each number rests on:
// - The variance comes from each pixel's scatter over the frames of one level, so the fixed
//   pattern, the dark frame and any non-uniformity of the lamp or the MCP cancel; averaged over
//   the region it stays linear in the mean. Its slope is g·F, its intercept (g·σ_read)² plus
//   the ADC's rounding (1/12 ADU², subtracted). These two need nothing but the frames.
// - g alone needs the lamp's level in photoelectrons per pixel at the photocathode (a lamp
//   calibrated against a radiometer, with the cathode's quantum efficiency): g is the slope of
//   mean_ADU against it. F = slope / g and σ_read = √intercept / g then follow. An error in
//   the lamp's calibration moves g, F and σ_read but not g·F or g·σ_read, so not the weights.
// - With the MCP away from unit multiplier M, "g" is the chain's ADU per cathode electron (g·M)
//   and σ_read is referred to the cathode (σ_read / M): the products still hold, which is why a
//   measurement is only good for the MCP gain it was taken at.
// Standard errors: a level's variance carries the scatter of its pixels' variances
// (std/√pixels, so non-Gaussian noise is included), its mean the temporal noise alone
// (√(variance / (frames·pixels)): the spatial pattern is the same in every frame); pixels are
// taken as independent. The lines are weighted least squares whose covariance gives the errors
// (not widened by χ²: a reduced χ² above 4 is a warning instead), propagated to F and σ_read to
// first order. Pure functions and value types; thread-safe.

#include <cup/core/cube.h>
#include <cup/core/expected.h>

#include <cstddef>
#include <string>
#include <vector>

namespace cup::core {

struct PhotonTransferLevel {
    double photoelectrons = 0;  // the lamp's level: expected e⁻ per pixel at the photocathode
    std::vector<Image> frames;  // ≥ 2 dark-subtracted frames (ADU), all the same size
};

// The pixels to use: a rectangle evenly lit by the lamp (away from the edges the sweep, the
// mask and the blur shade). rows = 0 or columns = 0: to the frame's edge.
struct PhotonTransferRegion {
    std::size_t row0 = 0, rows = 0;
    std::size_t column0 = 0, columns = 0;
};

struct PhotonTransferOptions {
    PhotonTransferRegion region;
    double quantisationVarianceAdu2 = 1.0 / 12.0;  // rounding to whole ADU
};

struct PhotonTransferPoint {
    double photoelectrons = 0;
    double meanAdu = 0, meanStderrAdu = 0;
    double varianceAdu2 = 0, varianceStderrAdu2 = 0;  // temporal, per pixel
    std::size_t frames = 0;
};

struct PhotonTransfer {
    double gainAduPerE = 0, gainStderr = 0;                   // slope of mean against the level
    double excessNoiseFactor = 0, excessNoiseStderr = 0;      // F = (g·F) / g
    double readNoiseE = 0, readNoiseStderrE = 0;              // √(intercept − rounding) / g
    double shotNoiseAduPerAdu = 0, shotNoiseStderr = 0;       // g·F: variance per ADU of mean
    double readVarianceAdu2 = 0, readVarianceStderrAdu2 = 0;  // intercept, rounding removed
    double offsetAdu = 0;     // mean at level 0: what the dark subtraction left
    double varianceChi2 = 0;  // reduced χ² of each line (dof = levels − 2)
    double meanChi2 = 0;
    std::size_t pixels = 0;  // per level
    std::vector<PhotonTransferPoint> points;
    std::vector<std::string> warnings;
};

// Errors: fewer than 3 levels, or fewer than 2 distinct levels with light; a level with
// fewer than 2 frames; frames of different sizes; a region outside the frame or of fewer than
// 16 pixels; non-finite pixels; a line whose fit has no positive slope.
Expected<PhotonTransfer> measurePhotonTransfer(const std::vector<PhotonTransferLevel>& levels,
                                               const PhotonTransferOptions& options = {});

}  // namespace cup::core
