#include <cup/core/photon_transfer.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>

namespace cup::core {

namespace {

constexpr std::size_t kMinPixels = 16;
// A reduced χ² this far above 1 is no longer the scatter of the pixels: the sensor is not
// linear over the levels (saturation, a lamp that drifted).
constexpr double kChi2Warning = 4.0;

struct Line {
    double slope = 0, intercept = 0;
    double slopeVariance = 0, interceptVariance = 0;
    double chi2 = 0;  // reduced; 0 when there are no degrees of freedom
};

// Weighted least squares y = slope·x + intercept with per-point σ.
Line fitLine(const std::vector<double>& x, const std::vector<double>& y,
             const std::vector<double>& sigma) {
    double s = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        const double w = 1 / (sigma[i] * sigma[i]);
        s += w;
        sx += w * x[i];
        sy += w * y[i];
        sxx += w * x[i] * x[i];
        sxy += w * x[i] * y[i];
    }
    const double delta = s * sxx - sx * sx;
    Line line;
    line.slope = (s * sxy - sx * sy) / delta;
    line.intercept = (sxx * sy - sx * sxy) / delta;
    line.slopeVariance = s / delta;
    line.interceptVariance = sxx / delta;
    double chi2 = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        const double r = (y[i] - line.slope * x[i] - line.intercept) / sigma[i];
        chi2 += r * r;
    }
    if (x.size() > 2) line.chi2 = chi2 / static_cast<double>(x.size() - 2);
    return line;
}

// A standard error that is never exactly 0, so that a noiseless synthetic level still has a
// finite weight.
double floored(double standardError, double value) {
    return std::max(standardError, 1e-12 * std::max(std::abs(value), 1.0));
}

Expected<PhotonTransferRegion> resolveRegion(const PhotonTransferRegion& asked, std::size_t height,
                                             std::size_t width) {
    PhotonTransferRegion r = asked;
    if (r.row0 >= height || r.column0 >= width) {
        return Error::invalidParams("region", "a region that starts inside the frame",
                                    std::to_string(r.row0) + "," + std::to_string(r.column0));
    }
    if (r.rows == 0) r.rows = height - r.row0;
    if (r.columns == 0) r.columns = width - r.column0;
    if (r.row0 + r.rows > height || r.column0 + r.columns > width) {
        return Error::invalidParams("region",
                                    "a region inside the " + std::to_string(height) + "×" +
                                        std::to_string(width) + " frame",
                                    std::to_string(r.rows) + "×" + std::to_string(r.columns) +
                                        " at " + std::to_string(r.row0) + "," +
                                        std::to_string(r.column0));
    }
    if (r.rows * r.columns < kMinPixels) {
        return Error::invalidParams("region", "at least 16 pixels",
                                    static_cast<std::int64_t>(r.rows * r.columns));
    }
    return r;
}

// One level's mean and temporal variance over the region, each with the scatter of its pixels.
Expected<PhotonTransferPoint> measureLevel(const PhotonTransferLevel& level,
                                           const PhotonTransferRegion& r) {
    const std::size_t k = level.frames.size();
    PhotonTransferPoint point;
    point.photoelectrons = level.photoelectrons;
    point.frames = k;
    double sumMean = 0, sumVar = 0, sumVar2 = 0;
    for (std::size_t i = r.row0; i < r.row0 + r.rows; ++i) {
        for (std::size_t j = r.column0; j < r.column0 + r.columns; ++j) {
            double mean = 0;
            for (const Image& f : level.frames) mean += f.at(i, j);
            mean /= static_cast<double>(k);
            double var = 0;
            for (const Image& f : level.frames) {
                const double d = f.at(i, j) - mean;
                var += d * d;
            }
            var /= static_cast<double>(k - 1);
            if (!std::isfinite(mean) || !std::isfinite(var)) {
                return Error::invalidParams("frames", "finite pixel values", mean,
                                            "a frame of level " +
                                                std::to_string(level.photoelectrons) +
                                                " e⁻ holds a non-finite pixel");
            }
            sumMean += mean;
            sumVar += var;
            sumVar2 += var * var;
        }
    }
    const auto n = static_cast<double>(r.rows * r.columns);
    point.meanAdu = sumMean / n;
    point.varianceAdu2 = sumVar / n;
    // The region's mean moves from frame to frame only by the pixels' temporal noise: their
    // spread in space (a shaded lamp, the fixed pattern) is the same in every frame.
    const double spreadVar =
        std::max(sumVar2 - n * point.varianceAdu2 * point.varianceAdu2, 0.0) / (n - 1);
    point.meanStderrAdu =
        floored(std::sqrt(point.varianceAdu2 / (static_cast<double>(k) * n)), point.meanAdu);
    point.varianceStderrAdu2 = floored(std::sqrt(spreadVar / n), point.varianceAdu2);
    return point;
}

Status checkLevels(const std::vector<PhotonTransferLevel>& levels) {
    if (levels.size() < 3) {
        return Error::invalidParams("levels", "at least 3 lamp levels (5 or more recommended)",
                                    static_cast<std::int64_t>(levels.size()));
    }
    std::set<double> lit;
    const Image* first = nullptr;
    for (const PhotonTransferLevel& level : levels) {
        if (!std::isfinite(level.photoelectrons) || level.photoelectrons < 0) {
            return Error::invalidParams("levels", "lamp levels ≥ 0 photoelectrons",
                                        level.photoelectrons);
        }
        if (level.photoelectrons > 0) lit.insert(level.photoelectrons);
        if (level.frames.size() < 2) {
            return Error::invalidParams("frames", "at least 2 frames per level",
                                        static_cast<std::int64_t>(level.frames.size()));
        }
        for (const Image& f : level.frames) {
            if (first == nullptr) first = &f;
            if (f.height() != first->height() || f.width() != first->width() || f.size() == 0) {
                return Error::invalidParams(
                    "frames",
                    "frames of one size (" + std::to_string(first->height()) + "×" +
                        std::to_string(first->width()) + ")",
                    std::to_string(f.height()) + "×" + std::to_string(f.width()));
            }
        }
    }
    if (lit.size() < 2) {
        return Error::invalidParams("levels", "at least 2 different lamp levels above 0",
                                    static_cast<std::int64_t>(lit.size()));
    }
    return ok();
}

}  // namespace

Expected<PhotonTransfer> measurePhotonTransfer(const std::vector<PhotonTransferLevel>& levels,
                                               const PhotonTransferOptions& options) {
    CUP_TRY(checkLevels(levels));
    const Image& shape = levels.front().frames.front();
    auto region = resolveRegion(options.region, shape.height(), shape.width());
    if (!region) return fail(std::move(region).error());

    PhotonTransfer out;
    out.pixels = region->rows * region->columns;
    std::vector<double> level, mean, meanSigma, variance, varianceSigma;
    for (const PhotonTransferLevel& l : levels) {
        auto point = measureLevel(l, *region);
        if (!point) return fail(std::move(point).error());
        level.push_back(point->photoelectrons);
        mean.push_back(point->meanAdu);
        meanSigma.push_back(point->meanStderrAdu);
        variance.push_back(point->varianceAdu2);
        varianceSigma.push_back(point->varianceStderrAdu2);
        out.points.push_back(*point);
    }

    const Line gain = fitLine(level, mean, meanSigma);
    if (!(gain.slope > 0)) {
        return Error::invalidParams("levels", "frames whose mean rises with the lamp level",
                                    gain.slope, "the flat fields do not brighten with the lamp");
    }
    // The mean's own scatter also moves a point along the variance line: σ² += (slope·σ_mean)².
    Line noise = fitLine(mean, variance, varianceSigma);
    for (int pass = 0; pass < 2; ++pass) {
        std::vector<double> sigma(varianceSigma.size());
        for (std::size_t i = 0; i < sigma.size(); ++i) {
            sigma[i] = std::hypot(varianceSigma[i], noise.slope * meanSigma[i]);
        }
        noise = fitLine(mean, variance, sigma);
    }
    if (!(noise.slope > 0)) {
        return Error::invalidParams(
            "levels", "flat fields whose variance rises with their mean", noise.slope,
            "the frames' noise does not grow with the light: no shot noise");
    }

    const double g = gain.slope;
    const double gVar = gain.slopeVariance;
    out.gainAduPerE = g;
    out.gainStderr = std::sqrt(gVar);
    out.offsetAdu = gain.intercept;
    out.meanChi2 = gain.chi2;
    out.shotNoiseAduPerAdu = noise.slope;
    out.shotNoiseStderr = std::sqrt(noise.slopeVariance);
    out.varianceChi2 = noise.chi2;
    out.excessNoiseFactor = noise.slope / g;
    out.excessNoiseStderr =
        out.excessNoiseFactor *
        std::sqrt(noise.slopeVariance / (noise.slope * noise.slope) + gVar / (g * g));
    const double read = noise.intercept - options.quantisationVarianceAdu2;
    out.readVarianceAdu2 = read;
    out.readVarianceStderrAdu2 = std::sqrt(noise.interceptVariance);
    if (read > 0) {
        out.readNoiseE = std::sqrt(read) / g;
        out.readNoiseStderrE = std::sqrt(noise.interceptVariance / (4 * read * g * g) +
                                         out.readNoiseE * out.readNoiseE * gVar / (g * g));
    } else {
        out.readNoiseStderrE = std::sqrt(std::max(noise.interceptVariance, 0.0)) / g;
        out.warnings.push_back("the read noise is below what the levels resolve (intercept " +
                               std::to_string(noise.intercept) + " ADU²): reported as 0");
    }
    if (noise.chi2 > kChi2Warning) {
        out.warnings.push_back("the variance is not linear in the mean (reduced χ² " +
                               std::to_string(noise.chi2) +
                               "): a saturated level, a non-linear sensor or a drifting lamp");
    }
    if (gain.chi2 > kChi2Warning) {
        out.warnings.push_back("the mean is not linear in the lamp level (reduced χ² " +
                               std::to_string(gain.chi2) + "): check the lamp's calibration");
    }
    return out;
}

}  // namespace cup::core
