// calibrate.mask: the DMD mask as the scene sees it, from its Focus-mode image (calibration.h).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include <cup/core/calibration.h>
#include <cup/core/units.h>

#include "analysis/deconvolution.h"
#include "analysis/image_mat.h"
#include "analysis/imaging_kernel.h"
#include "analysis/mask_affine_fit.h"
#include "analysis/otsu_threshold.h"
#include "analysis/robust_stats.h"

namespace cup::core {

namespace {

constexpr std::size_t kMinSide = 8;
constexpr double kMinFlatFraction = 0.05;  // flat field below this of its median: unlit
constexpr double kMinContrastToNoise = 5.0;
constexpr double kFallbackNoiseOfSpan = 0.01;
constexpr std::size_t kMinNoiseRows = 4;  // unlit rows needed to measure the noise there
constexpr double kMinSignalVariance = 0.01;
constexpr int kMaxRegistrationShift = 8;
constexpr int kImagingKernelRadius = 3;  // holds a blur of σ ≲ 1 px and a sub-pixel shift
constexpr double kLargeShiftPx = 1.0;
// At 256 px a turn of 1° moves the mask's corners by 3 px, a 2 % scale its edges by 2.5 px.
constexpr double kLargeRotationDeg = 1.0;
constexpr double kLargeScaleError = 0.02;
constexpr double kPoorCorrelation = 0.5;
// The imaging kernel's gain against the image's own on−off contrast: ~1.2–1.4 when the nominal
// mask is what the DMD shows (class medians sit inside the blurred levels), ~0.05 when not.
constexpr double kMinExplainedContrast = 0.5;

std::string sizeText(std::size_t height, std::size_t width) {
    return std::to_string(height) + "×" + std::to_string(width);
}

Status checkFinite(const Image& image, const char* field) {
    std::size_t bad = 0;
    if (!allFinite(image.data(), image.size(), &bad)) {
        return Error::invalidParams(field, "finite values",
                                    "a non-finite value at row " +
                                        std::to_string(bad / image.width()) + ", column " +
                                        std::to_string(bad % image.width()));
    }
    return ok();
}

Status validate(const Image& focus, const Image* flat, const Psf& psf, const Image& nominal) {
    if (nominal.height() < kMinSide || nominal.width() < kMinSide) {
        return Error::invalidParams("nominal_mask", "a mask of at least 8×8 pixels",
                                    sizeText(nominal.height(), nominal.width()));
    }
    if (focus.width() != nominal.width() || focus.height() < nominal.height()) {
        return Error::invalidParams(
            "focus_image",
            "a Focus-mode image as wide as the mask (" + std::to_string(nominal.width()) +
                ") and at least as tall (" + std::to_string(nominal.height()) + ")",
            sizeText(focus.height(), focus.width()));
    }
    if (flat != nullptr && (flat->height() != focus.height() || flat->width() != focus.width())) {
        return Error::invalidParams(
            "flat_field", "the focus image's size " + sizeText(focus.height(), focus.width()),
            sizeText(flat->height(), flat->width()));
    }
    const std::size_t k = psf.kernel.height();
    if (k == 0 || k % 2 == 0 || psf.kernel.width() != k) {
        return Error::invalidParams("psf", "a square, odd-sized PSF kernel (calibrate.psf)",
                                    sizeText(k, psf.kernel.width()));
    }
    CUP_TRY(checkFinite(nominal, "nominal_mask"));
    CUP_TRY(checkFinite(focus, "focus_image"));
    CUP_TRY(checkFinite(psf.kernel, "psf"));
    if (flat != nullptr) CUP_TRY(checkFinite(*flat, "flat_field"));
    return ok();
}

std::vector<double> values(const cv::Mat& image) {
    std::vector<double> out;
    out.reserve(image.total());
    for (int i = 0; i < image.rows; ++i) {
        const float* row = image.ptr<float>(i);
        out.insert(out.end(), row, row + image.cols);
    }
    return out;
}

// The off and on levels of a two-level image: the medians of the classes Otsu separates.
// Medians, not means, so that the pixels blur mixes at the edges do not pull them together.
struct Levels {
    double off = 0;
    double on = 0;
};
Levels twoLevels(const cv::Mat& image) {
    const std::vector<double> all = values(image);
    std::vector<float> floats(all.begin(), all.end());
    const double threshold = detail::otsuThreshold(floats.data(), floats.size());
    std::vector<double> low;
    std::vector<double> high;
    for (const double v : all) (v > threshold ? high : low).push_back(v);
    return {detail::median(low), detail::median(high)};
}

cv::Mat normalised(const cv::Mat& image, Levels levels) {
    cv::Mat out;
    image.convertTo(out, CV_32F, 1.0 / (levels.on - levels.off),
                    -levels.off / (levels.on - levels.off));
    return out;
}

// Off and on levels from how the nominal mask is imaged (offset and gain of the imaging
// kernel), with the registration that comes with them. When the kernel does not explain the
// image (a different mask on the DMD, or a nominal mask too regular to tell), the levels come
// from the image's own two classes and there is no registration.
struct Registered {
    Levels levels;
    std::optional<detail::ImagingKernel> kernel;
};
Registered levelsAndRegistration(const cv::Mat& image, const cv::Mat& nominalUnit) {
    const Levels own = twoLevels(image);
    auto kernel = detail::estimateImagingKernel(image, nominalUnit, kImagingKernelRadius,
                                                kMaxRegistrationShift);
    if (kernel && kernel->gain > kMinExplainedContrast * (own.on - own.off)) {
        return {{kernel->offset, kernel->offset + kernel->gain}, kernel};
    }
    return {own, std::nullopt};
}

double pearson(const cv::Mat& a, const cv::Mat& b) {
    cv::Scalar meanA;
    cv::Scalar stdA;
    cv::Scalar meanB;
    cv::Scalar stdB;
    cv::meanStdDev(a, meanA, stdA);
    cv::meanStdDev(b, meanB, stdB);
    if (!(stdA[0] > 0) || !(stdB[0] > 0)) return 0.0;
    cv::Mat centredA = a - meanA[0];
    cv::Mat centredB = b - meanB[0];
    return centredA.dot(centredB) / (static_cast<double>(a.total()) * stdA[0] * stdB[0]);
}

// Noise of the focus image from the unlit rows below the mask's image, past the blur's reach.
double noiseBelowMask(const Image& focus, std::size_t maskRows, std::size_t guardRows) {
    const std::size_t first = maskRows + guardRows;
    if (focus.height() < first + kMinNoiseRows) return 0.0;
    std::vector<double> unlit(focus.row(first), focus.row(focus.height() - 1) + focus.width());
    return detail::robustStd(unlit);
}

// The affine map fitted to the deconvolved, normalised mask (started from the fit on the
// measured image) into `result`, and the nominal mask carried through it with the DMD's blur.
std::optional<cv::Mat> registerAffine(const cv::Mat& sharp, const cv::Mat& nominalUnit,
                                      const std::optional<detail::AffineRegistration>& coarse,
                                      MaskCalibration& result) {
    if (!coarse) {
        if (result.blurPxEstimate > 0) {
            result.warnings.push_back(
                "the affine registration (rotation, scale) of the measured image did not "
                "converge: the mask is registered by its shift alone");
        }
        return std::nullopt;
    }
    auto fine = detail::fitAffineRegistration(sharp, nominalUnit, coarse->map, coarse->sigma);
    if (!fine) {
        result.warnings.push_back(
            "the affine registration of the deconvolved mask did not converge: the mask is "
            "registered by its shift alone");
        return std::nullopt;
    }
    const detail::AffineMap& m = fine->map;
    result.affineRegistered = true;
    result.shiftRowsPx = m.shiftRows;
    result.shiftColumnsPx = m.shiftColumns;
    result.rotationDeg = units::radToDeg(m.rotation);
    result.scaleRows = m.scaleRows;
    result.scaleColumns = m.scaleColumns;
    result.shiftStderrRowsPx = fine->stderrs[0];
    result.shiftStderrColumnsPx = fine->stderrs[1];
    result.rotationStderrDeg = units::radToDeg(fine->stderrs[2]);
    result.scaleStderrRows = fine->stderrs[3];
    result.scaleStderrColumns = fine->stderrs[4];
    result.registrationResidual = fine->residualRms;
    // The deconvolved image's σ: the DMD's blur (and what the deconvolution leaves of the
    // sensor's), which the mask the scene sees carries.
    const double scale = 0.5 * (m.scaleRows + m.scaleColumns);
    result.dmdBlurPx = fine->sigma * scale;
    if (!fine->converged) {
        result.warnings.push_back("the affine registration stopped before it settled (" +
                                  std::to_string(fine->iterations) + " iterations)");
    }
    return detail::warpNominal(nominalUnit, m, result.dmdBlurPx / scale);
}

Expected<MaskCalibration> calibrate(const Image& focus, const Image* flat, const Psf& psf,
                                    const Image& nominal, const MaskCalibrationOptions& options) {
    CUP_TRY(validate(focus, flat, psf, nominal));
    MaskCalibration result;
    const auto maskRows = static_cast<int>(nominal.height());
    const auto maskColumns = static_cast<int>(nominal.width());
    cv::Mat kernel = detail::readView(psf.kernel).clone();
    const double kernelSum = cv::sum(kernel)[0];
    if (!(kernelSum > 0)) {
        return Error::invalidParams("psf", "a kernel with a positive sum", kernelSum);
    }
    kernel /= kernelSum;
    const int radius = kernel.rows / 2;

    // The mask's image and the rows its blur spills into (they are measured too).
    const int workRows = std::min(static_cast<int>(focus.height()), maskRows + 2 * radius);
    const cv::Rect work(0, 0, maskColumns, workRows);
    const cv::Rect maskArea(0, 0, maskColumns, maskRows);
    cv::Mat image = detail::readView(focus)(work).clone();

    if (flat != nullptr) {
        const cv::Mat flatWork = detail::readView(*flat)(work);
        const double flatLevel = detail::median(values(flatWork(maskArea)));
        if (!(flatLevel > 0)) {
            return Error::invalidParams("flat_field", "a lit flat field (positive median)",
                                        flatLevel);
        }
        std::size_t unlit = 0;
        for (int i = 0; i < workRows; ++i) {
            for (int j = 0; j < maskColumns; ++j) {
                const double gain = flatWork.at<float>(i, j) / flatLevel;
                if (gain < kMinFlatFraction) {
                    image.at<float>(i, j) = 0.0f;
                    unlit += i < maskRows ? 1 : 0;
                } else {
                    image.at<float>(i, j) = static_cast<float>(image.at<float>(i, j) / gain);
                }
            }
        }
        if (unlit > 0) {
            result.warnings.push_back(
                std::to_string(unlit) + " mask pixels are unlit in the flat field (below " +
                toString(100 * kMinFlatFraction) + " % of its median) and read as off");
        }
    }

    cv::Mat nominalUnit;
    {
        double low = 0;
        double high = 0;
        cv::minMaxLoc(detail::readView(nominal), &low, &high);
        if (!(high > low)) {
            return Error::invalidParams("nominal_mask", "a mask with on and off pixels",
                                        std::string("a single level"));
        }
        detail::readView(nominal).convertTo(nominalUnit, CV_32F, 1.0 / (high - low),
                                            -low / (high - low));
    }

    double noise = options.noiseStd;
    if (!(noise > 0)) {
        noise = noiseBelowMask(focus, nominal.height(), 2 * static_cast<std::size_t>(radius) + 2);
    }
    const Registered measuredLevels = levelsAndRegistration(image(maskArea), nominalUnit);
    if (measuredLevels.kernel) {
        result.shiftRowsPx = measuredLevels.kernel->rows;
        result.shiftColumnsPx = measuredLevels.kernel->columns;
        result.blurPxEstimate = measuredLevels.kernel->sigma;
    } else {
        result.warnings.push_back(
            "registration failed: the image does not look like the nominal mask imaged; levels "
            "from the image alone, shift and blur unknown (reported as 0)");
    }
    const double span = measuredLevels.levels.on - measuredLevels.levels.off;
    if (!(noise > 0)) {
        noise = kFallbackNoiseOfSpan * std::abs(span);
        result.warnings.push_back(
            "no unlit rows below the mask image to measure the noise: assumed 1 % of the "
            "on-level");
    }
    result.noiseStd = noise;
    if (!(span > kMinContrastToNoise * noise)) {
        return Error::invalidParams(
            "focus_image", "a lit mask image (on − off ≥ 5× the noise)",
            "on − off = " + toString(span) + " against noise " + toString(noise),
            "the Focus-mode mask image shows no mask: on and off levels differ by " +
                toString(span) + ", noise " + toString(noise) + "; is the light on?");
    }
    const cv::Mat measured = normalised(image, measuredLevels.levels);
    // The affine map on the measured image first: a start for the fit on the deconvolved one,
    // and its σ is the sensor's and the DMD's blur together.
    std::optional<detail::AffineRegistration> coarse;
    if (measuredLevels.kernel) {
        detail::AffineMap start;
        start.shiftRows = result.shiftRowsPx;
        start.shiftColumns = result.shiftColumnsPx;
        if (auto tiles = detail::affineStartFromTiles(measured(maskArea), nominalUnit)) {
            start = *tiles;
        }
        coarse = detail::fitAffineRegistration(measured(maskArea), nominalUnit, start,
                                               result.blurPxEstimate);
    }

    cv::Mat restored;
    switch (options.method) {
        case Deconvolution::kWiener: {
            // Wiener's K = noise power / signal power per frequency. A random mask of fill p is
            // white with variance p(1 − p) in on−off units, seen through the DMD imaging blur:
            // what the measured blur holds beyond the sensor's.
            const double fill = cv::mean(nominalUnit)[0];
            const double signalVariance = std::max(kMinSignalVariance, fill * (1.0 - fill));
            const double relativeNoise = noise / span;
            // The affine fit's σ where there is one: the imaging kernel's width also holds the
            // spread of local shifts that a turn or a scale makes across the mask.
            const double measuredBlur =
                coarse ? coarse->sigma * 0.5 * (coarse->map.scaleRows + coarse->map.scaleColumns)
                       : result.blurPxEstimate;
            const double maskBlur =
                std::sqrt(std::max(0.0, measuredBlur * measuredBlur - psf.sigmaPx * psf.sigmaPx));
            restored = detail::wienerDeconvolve(measured, kernel,
                                                relativeNoise * relativeNoise / signalVariance,
                                                options.shapeWienerByMaskBlur ? maskBlur : 0.0);
            break;
        }
        case Deconvolution::kRichardsonLucy: {
            // RL wants positive data; an offset passes through a normalised blur unchanged.
            constexpr float kOffset = 0.25f;
            restored = detail::richardsonLucy(measured + kOffset, kernel,
                                              std::max(1, options.richardsonLucyIterations)) -
                       kOffset;
            break;
        }
        case Deconvolution::kNone:
            restored = measured.clone();
            break;
    }
    cv::Mat mask = restored(maskArea).clone();
    // Deconvolution moves the levels a little (edges sharpen): measure them again.
    const Registered sharp = levelsAndRegistration(mask, nominalUnit);
    mask = normalised(mask, sharp.levels);
    if (sharp.kernel) result.residualBlurPx = sharp.kernel->sigma;
    const std::optional<cv::Mat> registered = registerAffine(mask, nominalUnit, coarse, result);
    if (options.clipToUnit) mask = cv::min(cv::max(mask, 0.0f), 1.0f);
    result.correlationWithNominal = pearson(mask, nominalUnit);
    if (registered) {
        result.correlationWithRegistered = pearson(mask, *registered);
        if (options.source == MaskSource::kRegisteredNominal) {
            mask = registered->clone();
            result.source = MaskSource::kRegisteredNominal;
        }
    } else if (options.source == MaskSource::kRegisteredNominal) {
        result.warnings.push_back(
            "the registered nominal mask was asked for but there is no affine registration: the "
            "deconvolved image is used");
    }
    result.mask = detail::toImage(mask);

    if (std::hypot(result.shiftRowsPx, result.shiftColumnsPx) > kLargeShiftPx) {
        result.warnings.push_back("the mask image is off the nominal mask by (" +
                                  toString(result.shiftRowsPx) + ", " +
                                  toString(result.shiftColumnsPx) +
                                  ") px (rows, columns): check the DMD-to-sensor alignment");
    }
    if (result.affineRegistered && std::abs(result.rotationDeg) > kLargeRotationDeg) {
        result.warnings.push_back("the mask image is turned by " + toString(result.rotationDeg) +
                                  "° against the nominal mask: check the DMD's mount");
    }
    if (result.affineRegistered && std::max(std::abs(result.scaleRows - 1),
                                            std::abs(result.scaleColumns - 1)) > kLargeScaleError) {
        result.warnings.push_back("the mask image is scaled by " + toString(result.scaleRows) +
                                  " (rows) and " + toString(result.scaleColumns) +
                                  " (columns) pixels per mirror: check the relay's magnification");
    }
    // Against the registered nominal mask where there is one: a turn of half a degree already
    // takes the plain correlation of a 256² random mask down to ≈ 0.16.
    const double likeNominal =
        result.affineRegistered ? result.correlationWithRegistered : result.correlationWithNominal;
    if (likeNominal < kPoorCorrelation) {
        result.warnings.push_back(
            "the mask image correlates only " + toString(likeNominal) + " with the nominal mask" +
            (result.affineRegistered ? " (registered)" : "") + ": is the right mask displayed?");
    }
    return result;
}

}  // namespace

Expected<MaskCalibration> calibrateMask(const Image& focusImage, const Image* flatField,
                                        const Psf& psf, const Image& nominalMask,
                                        const MaskCalibrationOptions& options) {
    try {
        return calibrate(focusImage, flatField, psf, nominalMask, options);
    } catch (const cv::Exception& e) {
        return Error::internal(std::string("mask calibration: OpenCV: ") + e.what());
    }
}

}  // namespace cup::core
