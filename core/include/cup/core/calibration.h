#pragma once
// The calibrations the lab makes before shots (PHYSICS.md; API.md calibrate.dark|psf|mask),
// as image processing on frames the camera delivered:
//   dark  — averageFrames of shutter-closed frames: the frame subtracted from every later one;
//   psf   — estimatePsf on the dark-subtracted Focus-mode image of a point source;
//   mask  — calibrateMask on the dark-subtracted Focus-mode image of the DMD mask under uniform
//           light: flat-fielded, normalised, *deconvolved by the sensor PSF* (in a sweep that
//           blur acts after the mask multiplies the scene, g∗(M·I) ≠ (g∗M)·I, so the mask the
//           fit uses must not carry it: the fit applies its own blur after the sweep), and
//           registered against the nominal mask.
// Focus-mode geometry: the streak unit does not sweep, so the H×W mask's image lies in rows
// 0..H−1 of the (H + B − 1)×W sensor (the t = 0 position of the sweep); the rows below are
// unlit. A sensor image of exactly H rows is accepted too.
// Images are float, in ADU (or ADU ratios); pure functions and value types; thread-safe.

#include <cstddef>
#include <string>
#include <vector>

#include <cup/core/cube.h>
#include <cup/core/expected.h>
#include <cup/core/raw_frame.h>

namespace cup::core {

struct AveragedFrame {
    Image mean;  // per-pixel mean, ADU
    Image std;   // per-pixel sample standard deviation over the frames, ADU
    std::size_t frames = 0;
    double meanAdu = 0;               // mean over pixels of `mean`
    double stdAdu = 0;                // rms over pixels of `std`: the temporal noise of one frame
    double spatialStdAdu = 0;         // standard deviation over pixels of `mean` (fixed pattern)
    std::size_t saturatedPixels = 0;  // pixels at 65535 in any frame
};

// Errors: no frames, an empty frame, a frame whose pixel count does not match its size, or
// frames of different sizes. One frame gives std = 0.
Expected<AveragedFrame> averageFrames(const std::vector<RawFrame>& frames);

// frame − dark, as float (may go negative: noise around a dark level). Sizes must match.
Expected<Image> subtractDark(const RawFrame& frame, const Image& dark);
Expected<Image> subtractDark(const Image& frame, const Image& dark);

// The sensor's point-spread function, a round Gaussian sampled at pixel centres (the blur
// acts on the scene grid, as in the simulator; a pixel-integrated spot would read
// σ² + 1/12 px² larger).
struct Psf {
    double sigmaPx = 0;
    double sigmaStderrPx = 0;  // from the fit's covariance scaled by its residual variance
    Image kernel;              // odd-sized, centred, sums to 1
    double centreX = 0;        // column of the spot in the image
    double centreY = 0;        // row
    double amplitude = 0;      // fitted peak above the background, image units
    double background = 0;
    double peakSnr = 0;  // amplitude / background noise
    std::vector<std::string> warnings;
};

// From a dark-subtracted image of a point source: the brightest (3×3-smoothed) spot, moments
// on a background-subtracted window for a start, then Gauss–Newton (Levenberg-damped) on
// amplitude, centre, σ and background. Errors: a non-finite or too small image, no spot above
// the noise (peak SNR < 5), a spot too close to the edge to fit, a fit that does not settle on
// a plausible σ (0.2–20 px).
Expected<Psf> estimatePsf(const Image& pointImage);

// Wiener is the default. Against the truth on simulated 128² masks (correlation, noise 0.5 /
// 1 / 3 % of the on-level): Wiener 0.997 / 0.992 / 0.963; Richardson–Lucy 0.996 / 0.992 /
// 0.963 only at its best iteration count, which moves with the noise (50 / 50 / 10; 20 gives
// 0.993 / 0.990 / 0.963); none 0.932 / 0.931 / 0.921 (tests/core/calibration_test.cpp).
enum class Deconvolution { kWiener, kRichardsonLucy, kNone };

enum class MaskSource { kDeconvolved, kRegisteredNominal };

struct MaskCalibrationOptions {
    Deconvolution method = Deconvolution::kWiener;
    // Noise of the focus image (image units, per pixel); ≤ 0: estimated from the unlit rows
    // below the mask image, or taken as 1 % of the on-level when there are none.
    double noiseStd = 0;
    int richardsonLucyIterations = 20;
    // Wiener's signal spectrum: the mask seen through the DMD imaging blur (measured blur
    // beyond the PSF's), rather than white; regularises the frequencies the mask lacks.
    bool shapeWienerByMaskBlur = true;
    // Clip the normalised mask to [0, 1]: deconvolution rings a little beyond the two levels,
    // and a mask transmits neither less than nothing nor more than all.
    bool clipToUnit = true;
    // Which image becomes the calibrated mask: the deconvolved measurement, or the nominal mask
    // carried through the fitted affine map and blurred by the measured DMD blur (noise-free,
    // but blind to whatever the map and a Gaussian blur do not describe: a stuck mirror, dust).
    MaskSource source = MaskSource::kDeconvolved;
};

struct MaskCalibration {
    // H×W, deconvolved; 0 = an off mirror, 1 = an on mirror (the imaging kernel's offset and
    // gain, i.e. what a large all-off / all-on area would read).
    Image mask;
    // The centroid of the imaging kernel K (measured ≈ K ∗ nominal + b, solved by least
    // squares): measured(i + dy, j + dx) ≈ nominal(i, j). Rows dy, columns dx.
    double shiftRowsPx = 0;
    double shiftColumnsPx = 0;
    // rms width of K per axis for the measured image (sensor and DMD blur together, plus the
    // spread a sub-pixel shift's interpolation adds, and under a turn or scale the spread of the
    // local shifts: 1.2 px at 0.5° and 1 % on 256²), and for the deconvolved mask (≈ DMD blur).
    // dmdBlurPx below is the affine fit's, free of that spread.
    double blurPxEstimate = 0;
    double residualBlurPx = 0;
    double correlationWithNominal = 0;  // Pearson, calibrated mask vs nominal as it is
    double noiseStd = 0;                // the focus-image noise used (image units)
    // The affine registration (PHYSICS.md "Beyond the default world"): mirror-plane point q
    // lands at c + shift + R(rotation) diag(scaleColumns, scaleRows) (q − c) on the scene grid,
    // c the mask's centre, rotation counter-clockwise as displayed (rows downward). Fitted to
    // the deconvolved image; when it is, shiftRowsPx/shiftColumnsPx above are its shift (at the
    // mask's centre) and no longer the imaging kernel's centroid. Per-axis scale: a DMD tilted
    // to its illumination, or a relay that is not round, images rows and columns differently.
    bool affineRegistered = false;
    double rotationDeg = 0;
    double scaleRows = 1;
    double scaleColumns = 1;
    // Standard errors from the fit's covariance scaled by its residual variance (the residuals
    // are correlated over the blur, so these may understate; on the simulated lab the errors
    // against the world's values were within 1.5 of them).
    double rotationStderrDeg = 0;
    double scaleStderrRows = 0;
    double scaleStderrColumns = 0;
    double shiftStderrRowsPx = 0;
    double shiftStderrColumnsPx = 0;
    double registrationResidual = 0;  // rms of deconvolved − registered model, on−off units
    // Pearson of the deconvolved image against the nominal mask carried through the fitted map
    // (and the measured DMD blur): how much of the image the registration explains.
    double correlationWithRegistered = 0;
    double dmdBlurPx = 0;  // the DMD imaging blur beyond the sensor's, from the fit (σ, px)
    MaskSource source = MaskSource::kDeconvolved;  // which image `mask` is
    std::vector<std::string> warnings;
};

// `focusImage`: dark-subtracted Focus-mode image of the mask, (H + B − 1)×W or H×W; `flatField`:
// the same with the DMD all on, or null; `nominalMask`: the H×W mask as uploaded (0/1).
// Errors: sizes that do not fit, non-finite values, a PSF without a kernel, an unlit image or
// flat field, a mask with one level only. Warnings: a shift beyond 1 px, a rotation beyond 1°,
// a scale off 1 by more than 2 %, a correlation with the nominal mask below 0.5 (another mask
// on the DMD?), no registration or no affine fit, an assumed noise level, mask pixels the flat
// field leaves unlit.
Expected<MaskCalibration> calibrateMask(const Image& focusImage, const Image* flatField,
                                        const Psf& psf, const Image& nominalMask,
                                        const MaskCalibrationOptions& options = {});

}  // namespace cup::core
