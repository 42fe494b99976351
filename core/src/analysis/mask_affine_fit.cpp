#include "analysis/mask_affine_fit.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "analysis/imaging_kernel.h"

namespace cup::core::detail {

namespace {

constexpr int kUpsample = 4;     // fine cells per mirror: the bilinear resampling's own
                                 // smoothing is then (1/4)²/6 mirror², below 1 % of σ²
constexpr int kPadMirrors = 12;  // off mirrors around the pattern: room for shifts and turns
constexpr int kBorderPx = 3;     // pixels left out at the image's edges (blur from outside)
constexpr int kTilesPerSide = 4;
constexpr int kMaxTileSide = 64;
constexpr int kMinTileSide = 24;
constexpr int kTileKernelRadius = 3;
constexpr int kTileMaxShift = 8;
constexpr double kMinTileGain = 0.3;  // of the normalised on−off contrast
constexpr int kMinTiles = 6;
constexpr int kMaxIterations = 40;
constexpr double kMinSigma = 0.1;
constexpr double kMaxSigma = 4.0;
constexpr double kMaxRotation = 0.35;  // rad, ≈ 20°
constexpr double kMinScale = 0.5;
constexpr double kMaxScale = 2.0;
constexpr int kParameters = 8;

struct Sample {
    double value = 0, dx = 0, dy = 0, laplacian = 0;
};

// G_σ ∗ nominal on the fine grid, with its gradient and Laplacian per mirror, sampled bilinearly
// at mirror-plane points (column, row; mirror (k, l) centred at (l, k)).
class FineModel {
public:
    FineModel(const cv::Mat& nominal, double sigma) {
        cv::Mat padded;
        cv::copyMakeBorder(nominal, padded, kPadMirrors, kPadMirrors, kPadMirrors, kPadMirrors,
                           cv::BORDER_CONSTANT, cv::Scalar(0));
        cv::Mat sharp;
        cv::resize(padded, sharp, cv::Size(), kUpsample, kUpsample, cv::INTER_NEAREST);
        // A pixel's own area, one mirror wide (the trapezoid rule's half-weighted ends keep the
        // even-width box centred): without it an edge's profile is a Gaussian where the image's
        // is box ∗ Gaussian, and on edges parallel to the pixel grid, which all sit at one
        // sub-pixel phase, that mismatch biases the shift by several hundredths of a pixel.
        cv::Mat box(1, kUpsample + 1, CV_32F, cv::Scalar(1.0 / kUpsample));
        box.at<float>(0) = box.at<float>(kUpsample) = 0.5f / kUpsample;
        cv::Mat fine;
        cv::sepFilter2D(sharp, fine, CV_32F, box, box, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
        const double s = sigma * kUpsample;
        const int half = std::max(1, static_cast<int>(std::ceil(4.0 * s)));
        cv::GaussianBlur(fine, value_, cv::Size(2 * half + 1, 2 * half + 1), s, s,
                         cv::BORDER_CONSTANT);
        const cv::Mat dx = (cv::Mat_<float>(1, 3) << -0.5f * kUpsample, 0, 0.5f * kUpsample);
        const cv::Mat dy = dx.t();
        cv::filter2D(value_, dx_, CV_32F, dx, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
        cv::filter2D(value_, dy_, CV_32F, dy, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
        cv::Laplacian(value_, laplacian_, CV_32F, 1, kUpsample * kUpsample, 0, cv::BORDER_CONSTANT);
    }

    // `withDerivatives` false: the value only.
    Sample at(double column, double row, bool withDerivatives) const {
        const double fx = (column + kPadMirrors + 0.5) * kUpsample - 0.5;
        const double fy = (row + kPadMirrors + 0.5) * kUpsample - 0.5;
        const double x0 = std::floor(fx), y0 = std::floor(fy);
        if (x0 < 0 || y0 < 0 || x0 + 1 >= value_.cols || y0 + 1 >= value_.rows) return {};
        const double wx = fx - x0, wy = fy - y0;
        const int x = static_cast<int>(x0), y = static_cast<int>(y0);
        auto bilinear = [&](const cv::Mat& m) {
            const float* r0 = m.ptr<float>(y);
            const float* r1 = m.ptr<float>(y + 1);
            return (1 - wy) * ((1 - wx) * r0[x] + wx * r0[x + 1]) +
                   wy * ((1 - wx) * r1[x] + wx * r1[x + 1]);
        };
        Sample s;
        s.value = bilinear(value_);
        if (withDerivatives) {
            s.dx = bilinear(dx_);
            s.dy = bilinear(dy_);
            s.laplacian = bilinear(laplacian_);
        }
        return s;
    }

private:
    cv::Mat value_, dx_, dy_, laplacian_;
};

// The back-projection q(p) = c + S⁻¹ R(−θ)(p − c − t) and its derivatives.
struct Projection {
    double cx, cy, cosT, sinT;
    const AffineMap& map;
    Projection(const cv::Mat& image, const AffineMap& m)
        : cx(0.5 * (image.cols - 1)),
          cy(0.5 * (image.rows - 1)),
          cosT(std::cos(m.rotation)),
          sinT(std::sin(m.rotation)),
          map(m) {}
    // u = R(−θ)(p − c − t): the displacement on the mirror plane before the scale.
    void rotated(double column, double row, double& ux, double& uy) const {
        const double dx = column - cx - map.shiftColumns, dy = row - cy - map.shiftRows;
        ux = cosT * dx - sinT * dy;
        uy = sinT * dx + cosT * dy;
    }
};

struct Evaluation {
    double cost = 0;  // Σ r²
    cv::Mat normal;   // JᵀJ
    cv::Mat rhs;      // Jᵀ r
    long pixels = 0;
};

struct Parameters {
    AffineMap map;
    double sigma = 0, offset = 0, gain = 1;
};

Evaluation evaluate(const cv::Mat& measured, const cv::Mat& nominal, const Parameters& p) {
    const FineModel model(nominal, p.sigma);
    const Projection proj(measured, p.map);
    const double sx = p.map.scaleColumns, sy = p.map.scaleRows;
    Evaluation e;
    e.normal = cv::Mat::zeros(kParameters, kParameters, CV_64F);
    e.rhs = cv::Mat::zeros(kParameters, 1, CV_64F);
    double jac[kParameters];
    for (int i = kBorderPx; i < measured.rows - kBorderPx; ++i) {
        const float* row = measured.ptr<float>(i);
        for (int j = kBorderPx; j < measured.cols - kBorderPx; ++j) {
            double ux = 0, uy = 0;
            proj.rotated(j, i, ux, uy);
            const Sample s = model.at(proj.cx + ux / sx, proj.cy + uy / sy, true);
            const double r = row[j] - (p.offset + p.gain * s.value);
            // ∂q/∂(t_row, t_col, θ, s_row, s_col), contracted with the model's gradient.
            const double gx = p.gain * s.dx, gy = p.gain * s.dy;
            jac[0] = gx * (proj.sinT / sx) + gy * (-proj.cosT / sy);
            jac[1] = gx * (-proj.cosT / sx) + gy * (-proj.sinT / sy);
            jac[2] = gx * (-uy / sx) + gy * (ux / sy);
            jac[3] = gy * (-uy / (sy * sy));
            jac[4] = gx * (-ux / (sx * sx));
            jac[5] = p.gain * p.sigma * s.laplacian;  // heat equation: ∂(G_σ∗f)/∂σ = σ ∇²(G_σ∗f)
            jac[6] = 1.0;
            jac[7] = s.value;
            for (int a = 0; a < kParameters; ++a) {
                double* n = e.normal.ptr<double>(a);
                for (int b = a; b < kParameters; ++b) n[b] += jac[a] * jac[b];
                e.rhs.at<double>(a) += jac[a] * r;
            }
            e.cost += r * r;
            ++e.pixels;
        }
    }
    for (int a = 0; a < kParameters; ++a) {
        for (int b = 0; b < a; ++b) e.normal.at<double>(a, b) = e.normal.at<double>(b, a);
    }
    return e;
}

Parameters stepped(const Parameters& p, const cv::Mat& d) {
    Parameters q = p;
    q.map.shiftRows += d.at<double>(0);
    q.map.shiftColumns += d.at<double>(1);
    q.map.rotation += d.at<double>(2);
    q.map.scaleRows += d.at<double>(3);
    q.map.scaleColumns += d.at<double>(4);
    q.sigma = std::clamp(p.sigma + d.at<double>(5), kMinSigma, kMaxSigma);
    q.offset += d.at<double>(6);
    q.gain += d.at<double>(7);
    return q;
}

bool plausible(const Parameters& p) {
    auto scaleOk = [](double s) { return s >= kMinScale && s <= kMaxScale; };
    return std::isfinite(p.map.shiftRows) && std::isfinite(p.map.shiftColumns) &&
           std::abs(p.map.rotation) <= kMaxRotation && scaleOk(p.map.scaleRows) &&
           scaleOk(p.map.scaleColumns) && p.gain > 0;
}

bool smallStep(const cv::Mat& d) {
    return std::abs(d.at<double>(0)) < 1e-5 && std::abs(d.at<double>(1)) < 1e-5 &&
           std::abs(d.at<double>(2)) < 1e-7 && std::abs(d.at<double>(3)) < 1e-7 &&
           std::abs(d.at<double>(4)) < 1e-7;
}

}  // namespace

std::optional<AffineMap> affineStartFromTiles(const cv::Mat& measured, const cv::Mat& nominal) {
    const int side = std::min(kMaxTileSide, std::min(measured.rows, measured.cols) / kTilesPerSide);
    if (side < kMinTileSide) return std::nullopt;
    const double cx = 0.5 * (measured.cols - 1), cy = 0.5 * (measured.rows - 1);
    // Rows of the design [1, q_x − c_x, q_y − c_y] and the shifts seen at q.
    cv::Mat design(0, 3, CV_64F);
    cv::Mat shiftX(0, 1, CV_64F);
    cv::Mat shiftY(0, 1, CV_64F);
    for (int a = 0; a < kTilesPerSide; ++a) {
        for (int b = 0; b < kTilesPerSide; ++b) {
            const int r0 = a * (measured.rows - side) / (kTilesPerSide - 1);
            const int c0 = b * (measured.cols - side) / (kTilesPerSide - 1);
            const cv::Rect tile(c0, r0, side, side);
            auto k = estimateImagingKernel(measured(tile).clone(), nominal(tile).clone(),
                                           kTileKernelRadius, kTileMaxShift);
            if (!k || !(k->gain > kMinTileGain)) continue;
            const cv::Mat row = (cv::Mat_<double>(1, 3) << 1.0, c0 + 0.5 * (side - 1) - cx,
                                 r0 + 0.5 * (side - 1) - cy);
            design.push_back(row);
            shiftX.push_back(k->columns);
            shiftY.push_back(k->rows);
        }
    }
    if (design.rows < kMinTiles) return std::nullopt;
    cv::Mat ax;
    cv::Mat ay;
    if (!cv::solve(design, shiftX, ax, cv::DECOMP_SVD) ||
        !cv::solve(design, shiftY, ay, cv::DECOMP_SVD)) {
        return std::nullopt;
    }
    // p − c = t + L (q − c) with L = I + the fitted gradient; L = R(θ) S.
    const double lxx = 1 + ax.at<double>(1), lxy = ax.at<double>(2);
    const double lyx = ay.at<double>(1), lyy = 1 + ay.at<double>(2);
    AffineMap map;
    map.shiftColumns = ax.at<double>(0);
    map.shiftRows = ay.at<double>(0);
    map.scaleColumns = std::hypot(lxx, lyx);
    map.scaleRows = std::hypot(lxy, lyy);
    map.rotation = 0.5 * (std::atan2(-lyx, lxx) + std::atan2(lxy, lyy));
    return map;
}

std::optional<AffineRegistration> fitAffineRegistration(const cv::Mat& measured,
                                                        const cv::Mat& nominal,
                                                        const AffineMap& start, double startSigma) {
    Parameters p;
    p.map = start;
    p.sigma = std::clamp(startSigma, kMinSigma, kMaxSigma);
    p.offset = 0;
    p.gain = 1;
    Evaluation current = evaluate(measured, nominal, p);
    if (current.pixels <= kParameters) return std::nullopt;
    AffineRegistration out;
    double lambda = 1e-3;
    for (int it = 0; it < kMaxIterations; ++it) {
        out.iterations = it + 1;
        cv::Mat damped = current.normal.clone();
        for (int a = 0; a < kParameters; ++a) {
            damped.at<double>(a, a) *= 1.0 + lambda;
        }
        cv::Mat step;
        if (!cv::solve(damped, current.rhs, step, cv::DECOMP_CHOLESKY)) return std::nullopt;
        const Parameters trial = stepped(p, step);
        if (!plausible(trial)) {
            lambda *= 10;
            if (lambda > 1e8) break;
            continue;
        }
        Evaluation next = evaluate(measured, nominal, trial);
        if (next.cost <= current.cost) {
            p = trial;
            current = std::move(next);
            lambda = std::max(1e-7, lambda / 10);
            if (smallStep(step)) {
                out.converged = true;
                break;
            }
        } else {
            lambda *= 10;
            if (lambda > 1e8) {
                out.converged = smallStep(step);
                break;
            }
        }
    }
    if (!plausible(p)) return std::nullopt;
    cv::Mat covariance;
    if (cv::invert(current.normal, covariance, cv::DECOMP_CHOLESKY) == 0) return std::nullopt;
    const double variance = current.cost / static_cast<double>(current.pixels - kParameters);
    for (int a = 0; a < kParameters; ++a) {
        out.stderrs[static_cast<std::size_t>(a)] =
            std::sqrt(std::max(0.0, covariance.at<double>(a, a) * variance));
    }
    out.map = p.map;
    out.sigma = p.sigma;
    out.offset = p.offset;
    out.gain = p.gain;
    out.residualRms = std::sqrt(current.cost / static_cast<double>(current.pixels));
    return out;
}

cv::Mat warpNominal(const cv::Mat& nominal, const AffineMap& map, double sigma) {
    const FineModel model(nominal, std::clamp(sigma, kMinSigma, kMaxSigma));
    const Projection proj(nominal, map);
    cv::Mat out(nominal.rows, nominal.cols, CV_32F);
    for (int i = 0; i < nominal.rows; ++i) {
        float* row = out.ptr<float>(i);
        for (int j = 0; j < nominal.cols; ++j) {
            double ux = 0, uy = 0;
            proj.rotated(j, i, ux, uy);
            row[j] = static_cast<float>(
                model.at(proj.cx + ux / map.scaleColumns, proj.cy + uy / map.scaleRows, false)
                    .value);
        }
    }
    return out;
}

}  // namespace cup::core::detail
