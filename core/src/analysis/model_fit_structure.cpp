#include "analysis/model_fit_structure.h"

#include <algorithm>
#include <cmath>

#include "analysis/model_fit_report.h"

namespace cup::core::fit {

namespace {

constexpr std::size_t kFineBlock = 4;     // px: below the petals' and the gain map's scales
constexpr std::size_t kCoarseBlock = 16;  // px: a fraction of a petal, of the gain map's ℓ
constexpr std::size_t kMinBlockPixels = 8;
constexpr double kRoiFraction = 0.05;  // the signal region, as measureFit has it

// A plane is taken out when it is this many standard errors from flat and rises across the
// frame by at least this share of one pixel's noise: below that it cannot move the fit.
constexpr double kPlaneSignificance = 8;
constexpr double kPlaneRiseInNoise = 0.5;

// The block excess beyond which the residual is not noise: the white-noise scatter is
// √(2 / blocks), a few hundredths on a frame; the default world's own mismatch (mask
// calibration, the PSF's shape) stays below these.
constexpr double kFineExcessLimit = 1.3;
constexpr double kCoarseExcessLimit = 3.0;
// A plane that leaves less than this share of the coarse excess is what the structure was.
constexpr double kPlaneExplains = 0.35;

}  // namespace

bool BackgroundPlane::significant() const {
    return pixels > 0 && significance >= kPlaneSignificance &&
           riseAcrossFrame >= kPlaneRiseInNoise * noise;
}

BackgroundPlane outsidePlane(const ModelFitInput& in, const Region& region) {
    BackgroundPlane plane;
    const Image& m = in.measurement;
    const double ci = (static_cast<double>(m.height()) - 1) / 2;
    const double cj = (static_cast<double>(m.width()) - 1) / 2;
    // Normal equations of v = a + b·x + c·y over the outside pixels (x, y centred).
    double s[3][3] = {}, r[3] = {};
    double sumV2 = 0;
    for (std::size_t i = 0; i < m.height(); ++i) {
        const bool rowInside = i >= region.row0 && i < region.row0 + region.rows;
        const float* row = m.row(i);
        for (std::size_t j = 0; j < m.width(); ++j) {
            if (rowInside && j >= region.col0 && j < region.col0 + region.cols) continue;
            if (isSaturated(in.options, row[j])) continue;
            const double f[3] = {1, static_cast<double>(j) - cj, static_cast<double>(i) - ci};
            for (int a = 0; a < 3; ++a) {
                r[a] += f[a] * row[j];
                for (int b = 0; b < 3; ++b) s[a][b] += f[a] * f[b];
            }
            sumV2 += static_cast<double>(row[j]) * row[j];
            ++plane.pixels;
        }
    }
    if (plane.pixels < 64) {
        plane.pixels = 0;
        return plane;
    }
    // Solve by Gauss–Jordan on the 3 × 3 system (well conditioned: centred coordinates).
    double a[3][4];
    for (int p = 0; p < 3; ++p) {
        for (int q = 0; q < 3; ++q) a[p][q] = s[p][q];
        a[p][3] = r[p];
    }
    double inverse[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int p = 0; p < 3; ++p) {
        const double pivot = a[p][p];
        if (!(std::abs(pivot) > 0)) {
            plane.pixels = 0;
            return plane;
        }
        for (int q = 0; q < 4; ++q) a[p][q] /= pivot;
        for (int q = 0; q < 3; ++q) inverse[p][q] /= pivot;
        for (int o = 0; o < 3; ++o) {
            if (o == p) continue;
            const double f = a[o][p];
            for (int q = 0; q < 4; ++q) a[o][q] -= f * a[p][q];
            for (int q = 0; q < 3; ++q) inverse[o][q] -= f * inverse[p][q];
        }
    }
    plane.offset = a[0][3];
    plane.slopeColumns = a[1][3];
    plane.slopeRows = a[2][3];
    // Residual variance: Σv² − βᵀ r.
    const double fitted = plane.offset * r[0] + plane.slopeColumns * r[1] + plane.slopeRows * r[2];
    const double dof = static_cast<double>(plane.pixels) - 3;
    const double variance = std::max(sumV2 - fitted, 0.0) / dof;
    plane.noise = std::sqrt(variance);
    const double gradient = std::hypot(plane.slopeColumns, plane.slopeRows);
    if (gradient > 0) {
        // The gradient's variance along its own direction.
        const double ux = plane.slopeColumns / gradient, uy = plane.slopeRows / gradient;
        const double v = variance * (ux * ux * inverse[1][1] + 2 * ux * uy * inverse[1][2] +
                                     uy * uy * inverse[2][2]);
        plane.significance = v > 0 ? gradient / std::sqrt(v) : 0;
    }
    plane.riseAcrossFrame = std::abs(plane.slopeColumns) * static_cast<double>(m.width() - 1) +
                            std::abs(plane.slopeRows) * static_cast<double>(m.height() - 1);
    return plane;
}

Image withoutGradient(const Image& measurement, const BackgroundPlane& plane) {
    Image out = measurement;
    const double ci = (static_cast<double>(measurement.height()) - 1) / 2;
    const double cj = (static_cast<double>(measurement.width()) - 1) / 2;
    for (std::size_t i = 0; i < out.height(); ++i) {
        float* row = out.row(i);
        const double byRow = plane.slopeRows * (static_cast<double>(i) - ci);
        for (std::size_t j = 0; j < out.width(); ++j) {
            row[j] -= static_cast<float>(byRow +
                                         plane.slopeColumns * (static_cast<double>(j) - cj));
        }
    }
    return out;
}

namespace {

// Σ_blocks (Σ r)²/n ÷ blocks, against Σ r² / n, over the signal region's pixels.
double blockExcess(const Region& region, const std::vector<double>& weighted,
                   const std::vector<double>& model, double background, double signalPeak,
                   std::size_t block, std::size_t& blocks) {
    const std::size_t br = (region.rows + block - 1) / block;
    const std::size_t bc = (region.cols + block - 1) / block;
    std::vector<double> sums(br * bc, 0.0);
    std::vector<std::size_t> counts(br * bc, 0);
    double squares = 0;
    std::size_t pixels = 0;
    for (std::size_t rr = 0; rr < region.rows; ++rr) {
        for (std::size_t cc = 0; cc < region.cols; ++cc) {
            const std::size_t k = rr * region.cols + cc;
            const double r = weighted[k];
            if (r == 0 || !(model[k] - background > kRoiFraction * signalPeak)) continue;
            const std::size_t b = (rr / block) * bc + cc / block;
            sums[b] += r;
            ++counts[b];
            squares += r * r;
            ++pixels;
        }
    }
    double blockSum = 0;
    blocks = 0;
    for (std::size_t b = 0; b < sums.size(); ++b) {
        if (counts[b] < kMinBlockPixels) continue;
        blockSum += sums[b] * sums[b] / static_cast<double>(counts[b]);
        ++blocks;
    }
    if (blocks == 0 || pixels == 0 || squares <= 0) return 1;
    return (blockSum / static_cast<double>(blocks)) / (squares / static_cast<double>(pixels));
}

}  // namespace

namespace {

// r − w·(a + b·x + c·y), the plane fitted by weighted least squares over the pixels in use.
std::vector<double> withoutResidualPlane(const Region& region, const std::vector<double>& r,
                                         const std::vector<double>& model,
                                         const NoiseModel& noise) {
    double s[3][3] = {}, t[3] = {};
    const auto basis = [&](std::size_t k, double f[3]) {
        const double w = noise.weight(model[k]);
        f[0] = w;
        f[1] = w * (static_cast<double>(k % region.cols) - static_cast<double>(region.cols) / 2);
        f[2] = w * (static_cast<double>(k / region.cols) - static_cast<double>(region.rows) / 2);
    };
    for (std::size_t k = 0; k < r.size(); ++k) {
        if (r[k] == 0) continue;
        double f[3];
        basis(k, f);
        for (int a = 0; a < 3; ++a) {
            t[a] += f[a] * r[k];
            for (int b = 0; b < 3; ++b) s[a][b] += f[a] * f[b];
        }
    }
    // Cramer's rule: a 3 × 3 system.
    const auto det = [](const double m[3][3]) {
        return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
               m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
               m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    const double d = det(s);
    std::vector<double> out = r;
    if (!(std::abs(d) > 0)) return out;
    double beta[3];
    for (int c = 0; c < 3; ++c) {
        double m[3][3];
        for (int a = 0; a < 3; ++a) {
            for (int b = 0; b < 3; ++b) m[a][b] = b == c ? t[a] : s[a][b];
        }
        beta[c] = det(m) / d;
    }
    for (std::size_t k = 0; k < r.size(); ++k) {
        if (r[k] == 0) continue;
        double f[3];
        basis(k, f);
        out[k] = r[k] - (beta[0] * f[0] + beta[1] * f[1] + beta[2] * f[2]);
    }
    return out;
}

}  // namespace

ResidualStructure residualStructure(const Region& region, const std::vector<double>& weighted,
                                    const std::vector<double>& model, double background,
                                    double signalPeak, const NoiseModel& noise) {
    ResidualStructure s;
    if (signalPeak <= 0) return s;
    s.fineExcess =
        blockExcess(region, weighted, model, background, signalPeak, kFineBlock, s.fineBlocks);
    s.coarseExcess = blockExcess(region, weighted, model, background, signalPeak, kCoarseBlock,
                                 s.coarseBlocks);
    if (s.coarseExcess > kCoarseExcessLimit || s.fineExcess > kFineExcessLimit) {
        std::size_t blocks = 0;
        s.coarseExcessWithoutPlane =
            blockExcess(region, withoutResidualPlane(region, weighted, model, noise), model,
                        background, signalPeak, kCoarseBlock, blocks);
    }
    return s;
}

void judgeStructure(const ResidualStructure& s, ModelFitResult& result) {
    const bool fine = s.fineBlocks > 0 && s.fineExcess > kFineExcessLimit;
    const bool coarse = s.coarseBlocks > 0 && s.coarseExcess > kCoarseExcessLimit;
    if (!fine && !coarse) return;
    std::string what = "the residual over the signal region has structure that noise does not "
                       "explain (blocks of " +
                       std::to_string(kFineBlock) + " px: " + formatNumber(s.fineExcess) +
                       "×, of " + std::to_string(kCoarseBlock) +
                       " px: " + formatNumber(s.coarseExcess) + "× the white-noise level)";
    // An additive plane under the light (stray light where the frame had no light-free
    // margin to measure it) is told apart by taking one out; a gain map and a beam the model
    // lacks both scale with the light and are smooth on the petals' scale, so both are named.
    if (s.coarseExcessWithoutPlane - 1 < kPlaneExplains * (s.coarseExcess - 1)) {
        what += ": likely a background gradient under the light (stray light), which the "
                "model's constant background cannot follow";
    } else {
        what += ": likely a gain that varies across the sensor (MCP gain nonuniformity: "
                "correct the frame with a flat field) or a beam the model does not describe "
                "(each arm its own ellipticity, a wavefront curvature that winds the petals "
                "into spirals, a pulse envelope that is not Gaussian)";
    }
    result.warnings.push_back(what);
    result.trusted = false;
}

}  // namespace cup::core::fit
