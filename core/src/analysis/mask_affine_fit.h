#pragma once
// The affine registration of the nominal DMD mask onto its image (calibrate.mask): a mirror-
// plane point q lands at p = c + t + R(θ) S (q − c) on the scene grid, c the mask's centre,
// R counter-clockwise as displayed (rows downward, PHYSICS.md "Beyond the default world"),
// S = diag(scale along columns, scale along rows). The image is modelled as
//     image(p) ≈ offset + gain · (box ∗ G_σ ∗ nominal)(q(p)),
// the nominal mask's mirrors as unit squares blurred by a Gaussian of σ mirrors, averaged over a
// one-mirror box (the pixel's area, exact for small turns and scales) and sampled at the
// back-projected pixel centre.
// Gauss–Newton (Levenberg-damped) on all eight parameters, the model resampled bilinearly from
// the mask rendered on a 4× finer grid; started from local shifts measured in tiles.
// Pure functions; may throw cv::Exception.

#include <array>
#include <optional>

#include <opencv2/core.hpp>

namespace cup::core::detail {

struct AffineMap {
    double shiftRows = 0;  // t at the mask's centre, px
    double shiftColumns = 0;
    double rotation = 0;  // rad
    double scaleRows = 1;
    double scaleColumns = 1;
};

struct AffineRegistration {
    AffineMap map;
    double sigma = 0;  // mirrors
    double offset = 0;
    double gain = 1;
    // Standard errors from the covariance scaled by the residual variance, in the order
    // shiftRows, shiftColumns, rotation, scaleRows, scaleColumns, sigma, offset, gain.
    std::array<double, 8> stderrs{};
    double residualRms = 0;  // image units, over the pixels fitted
    int iterations = 0;
    bool converged = false;
};

// Local shifts of 4 × 4 tiles, fitted by a linear map; none when the mask is too small to tile
// or too few tiles register. `measured` and `nominal` CV_32FC1, one size.
std::optional<AffineMap> affineStartFromTiles(const cv::Mat& measured, const cv::Mat& nominal);

// None when the normal equations are singular (a mask too regular) or the fit leaves the
// plausible range (|θ| ≤ 20°, scales 0.5–2, σ ≤ 4).
std::optional<AffineRegistration> fitAffineRegistration(const cv::Mat& measured,
                                                        const cv::Mat& nominal,
                                                        const AffineMap& start, double startSigma);

// The nominal mask carried through `map` and blurred by σ mirrors, sampled at pixel centres:
// what the model above predicts for offset 0 and gain 1.
cv::Mat warpNominal(const cv::Mat& nominal, const AffineMap& map, double sigma);

}  // namespace cup::core::detail
