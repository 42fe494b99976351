#include "analysis/model_fit_start.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <numbers>

#include "analysis/model_fit_spatial.h"
#include "analysis/model_fit_temporal.h"

namespace cup::core::fit {

namespace {

constexpr int kLinear = 5;  // background, arm 1, arm 2, cross·cos φ, cross·sin φ
constexpr std::size_t kScanColumns = 40;

// Solves the 5×5 normal equations in place by Gaussian elimination with partial pivoting; a
// tiny ridge keeps a basis image that is all zero (a dark arm) from making it singular.
std::array<double, kLinear> solveNormal(std::array<std::array<double, kLinear>, kLinear> a,
                                        std::array<double, kLinear> b) {
    for (int i = 0; i < kLinear; ++i) a[i][i] += 1e-12 * (1 + a[i][i]);
    for (int col = 0; col < kLinear; ++col) {
        int pivot = col;
        for (int r = col + 1; r < kLinear; ++r) {
            if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
        }
        std::swap(a[col], a[pivot]);
        std::swap(b[col], b[pivot]);
        if (a[col][col] == 0) continue;
        for (int r = col + 1; r < kLinear; ++r) {
            const double f = a[r][col] / a[col][col];
            for (int c = col; c < kLinear; ++c) a[r][c] -= f * a[col][c];
            b[r] -= f * b[col];
        }
    }
    std::array<double, kLinear> x{};
    for (int r = kLinear - 1; r >= 0; --r) {
        double s = b[r];
        for (int c = r + 1; c < kLinear; ++c) s -= a[r][c] * x[c];
        x[r] = a[r][r] != 0 ? s / a[r][r] : 0;
    }
    return x;
}

// The scan's view of the problem: the column-blurred maps at a subset of the region's columns.
class BeatProfile {
public:
    BeatProfile(const ParamVector& start, const ModelContext& context, const Image& mask,
                const ForwardModel& model, const std::vector<double>& data,
                const std::vector<double>& weights)
        : start_(start), context_(context), model_(model) {
        const Box& box = model.box();
        const Region& region = model.region();
        const int radius = model.blurRadius();
        ParamVector shape = start;
        shape[kAmplitude1] = shape[kAmplitude2] = 1;
        SpatialMaps maps(context, mask, box);
        maps.update(shape, false);
        blur_ = blurKernel(start[kBlur], radius);

        const std::size_t step = std::max<std::size_t>(1, region.cols / kScanColumns);
        for (std::size_t c = 0; c < region.cols; c += step) columns_.push_back(c);
        const std::size_t nc = columns_.size();
        for (int term = 0; term < kTermCount; ++term) {
            auto& out = blurred_[static_cast<std::size_t>(term)];
            out.assign(box.rows * nc, 0.0);
            const std::vector<double>& in = maps.map(term);
            for (std::size_t bi = 0; bi < box.rows; ++bi) {
                for (std::size_t k = 0; k < nc; ++k) {
                    const long col = static_cast<long>(region.col0 + columns_[k]);
                    double s = 0;
                    for (int d = -radius; d <= radius; ++d) {
                        const long bj = col - d - static_cast<long>(box.col0);
                        if (bj < 0 || bj >= static_cast<long>(box.cols)) continue;
                        s += blur_.value[static_cast<std::size_t>(d + radius)] *
                             in[bi * box.cols + static_cast<std::size_t>(bj)];
                    }
                    out[bi * nc + k] = s;
                }
            }
        }
        for (std::size_t rr = 0; rr < region.rows; ++rr) {
            for (std::size_t k = 0; k < nc; ++k) {
                const std::size_t idx = rr * region.cols + columns_[k];
                data_.push_back(data[idx]);
                weight2_.push_back(weights[idx] * weights[idx]);
            }
        }
        // The arms' terms hardly depend on δω (only through the ±δt/2 offset of the
        // envelopes, which a start can ignore): their part of the normal equations is made
        // once, at δω = 0.
        const KernelSet still = kernelsAt(0.0);
        const std::vector<double> arm1 = sweep(still, {kTermArm1, -1}, {1.0, 0.0});
        const std::vector<double> arm2 = sweep(still, {kTermArm2, -1}, {1.0, 0.0});
        for (std::size_t idx = 0; idx < data_.size(); ++idx) {
            const double w2 = weight2_[idx];
            const double v[3] = {1.0, arm1[idx], arm2[idx]};
            yy_ += w2 * data_[idx] * data_[idx];
            for (std::size_t a = 0; a < 3; ++a) {
                rhs_[a] += w2 * v[a] * data_[idx];
                for (std::size_t b = 0; b < 3; ++b) normal_[a][b] += w2 * v[a] * v[b];
            }
        }
        arm1_ = arm1;
        arm2_ = arm2;
    }

    BeatCandidate evaluate(double beat) const {
        // cos φ part: SC cos(qu) + SS sin(qu); sin φ part: SS cos(qu) − SC sin(qu).
        const KernelSet kernels = kernelsAt(beat);
        const std::vector<double> cosPart = sweep(kernels, {kTermCos, kTermSin}, {1.0, 1.0});
        const std::vector<double> sinPart = sweepSwapped(kernels);
        auto normal = normal_;
        auto rhs = rhs_;
        for (std::size_t idx = 0; idx < data_.size(); ++idx) {
            const double w2 = weight2_[idx];
            if (w2 == 0) continue;
            const double v[kLinear] = {1.0, arm1_[idx], arm2_[idx], cosPart[idx], sinPart[idx]};
            const double y = data_[idx];
            for (std::size_t a = 3; a < kLinear; ++a) {
                rhs[a] += w2 * v[a] * y;
                for (std::size_t b = 0; b <= a; ++b) normal[a][b] += w2 * v[a] * v[b];
            }
        }
        for (std::size_t a = 3; a < kLinear; ++a) {
            for (std::size_t b = 0; b < a; ++b) normal[b][a] = normal[a][b];
        }
        return solve(beat, normal, rhs, yy_);
    }

private:
    KernelSet kernelsAt(double beat) const {
        TemporalState state{beat,           0.0,
                            start_[kCentreT], start_[kWidth],
                            context_.halfDelayPerBeat, context_.sech2Envelope};
        return blurKernels(sweepKernels(state, context_.frames, context_.sweep, false), blur_,
                           false, false);
    }

    // Σ_terms sign·kernel_term ∗ map_term at the sampled pixels (region rows × sampled columns);
    // a term index < 0 is skipped.
    std::vector<double> sweep(const KernelSet& kernels, std::array<int, 2> terms,
                              std::array<double, 2> signs) const {
        return sweepPairs(kernels, {{{terms[0], terms[0]}, {terms[1], terms[1]}}}, signs);
    }

    // SS cos(qu) − SC sin(qu): the cos kernel on the sin map and the sin kernel on the cos map.
    std::vector<double> sweepSwapped(const KernelSet& kernels) const {
        return sweepPairs(kernels, {{{kTermCos, kTermSin}, {kTermSin, kTermCos}}}, {1.0, -1.0});
    }

    // Σ_pairs sign·kernel[pair.first] ∗ map[pair.second] along rows, at the sampled pixels.
    std::vector<double> sweepPairs(const KernelSet& kernels,
                                   std::array<std::array<int, 2>, 2> pairs,
                                   std::array<double, 2> signs) const {
        const Box& box = model_.box();
        const Region& region = model_.region();
        const std::size_t nc = columns_.size();
        const long taps = kernels.taps;
        const long accRow0 = static_cast<long>(box.row0) + kernels.firstOffset;
        std::vector<double> out(region.rows * nc, 0.0);
        for (std::size_t pair = 0; pair < 2; ++pair) {
            if (pairs[pair][0] < 0) continue;
            const auto& kernel = kernels.value[static_cast<std::size_t>(pairs[pair][0])];
            const auto& map = blurred_[static_cast<std::size_t>(pairs[pair][1])];
            for (std::size_t rr = 0; rr < region.rows; ++rr) {
                // Region row rr is accumulator row ar; it takes box row ar − t through tap t.
                const long ar = static_cast<long>(region.row0 + rr) - accRow0;
                const long tLow = std::max(0L, ar - static_cast<long>(box.rows) + 1);
                const long tHigh = std::min(taps - 1, ar);
                double* o = out.data() + rr * nc;
                for (long t = tLow; t <= tHigh; ++t) {
                    const double k = signs[pair] * kernel[static_cast<std::size_t>(t)];
                    const double* in = map.data() + static_cast<std::size_t>(ar - t) * nc;
                    for (std::size_t c = 0; c < nc; ++c) o[c] += k * in[c];
                }
            }
        }
        return out;
    }

    static BeatCandidate solve(double beat,
                               const std::array<std::array<double, kLinear>, kLinear>& normal,
                               const std::array<double, kLinear>& rhs, double yy) {
        // Alike arms (|l1| = |l2|, equal radii at the start) give one map twice: then only
        // their sum is known, and it is split evenly.
        const double correlation = normal[1][2] / std::sqrt(normal[1][1] * normal[2][2]);
        std::array<double, kLinear> x{};
        if (correlation > 0.9999) {
            auto merged = normal;
            auto mergedRhs = rhs;
            // Rows and columns 1 and 2 become one (basis Y1 + Y2); row 2 a placeholder.
            for (std::size_t j = 0; j < kLinear; ++j) {
                merged[1][j] = normal[1][j] + normal[2][j];
                merged[j][1] = normal[j][1] + normal[j][2];
            }
            merged[1][1] = normal[1][1] + 2 * normal[1][2] + normal[2][2];
            mergedRhs[1] = rhs[1] + rhs[2];
            for (std::size_t j = 0; j < kLinear; ++j) merged[2][j] = merged[j][2] = 0;
            merged[2][2] = 1;
            mergedRhs[2] = 0;
            x = solveNormal(merged, mergedRhs);
            x[2] = x[1];
        } else {
            x = solveNormal(normal, rhs);
        }
        double explained = 0;
        for (std::size_t i = 0; i < kLinear; ++i) explained += x[i] * rhs[i];

        BeatCandidate c;
        c.beat = beat;
        c.cost = yy - explained;
        c.background = x[0];
        const double cross = std::hypot(x[3], x[4]);
        c.phase = std::atan2(x[4], x[3]);
        // A dark or negative arm would stall the fit at zero amplitude: fall back to the
        // interference term's size, which needs both arms.
        c.amplitude1 = std::sqrt(x[1] > 0 ? x[1] : std::max(cross, 1e-6));
        c.amplitude2 = std::sqrt(x[2] > 0 ? x[2] : std::max(cross, 1e-6));
        return c;
    }

    ParamVector start_;
    ModelContext context_;
    const ForwardModel& model_;
    BlurKernel blur_;
    std::vector<std::size_t> columns_;
    std::array<std::vector<double>, kTermCount> blurred_;
    std::vector<double> data_;
    std::vector<double> weight2_;
    std::vector<double> arm1_, arm2_;  // the arms' sweeps at the sampled pixels
    std::array<std::array<double, kLinear>, kLinear> normal_{};  // the arms' part
    std::array<double, kLinear> rhs_{};
    double yy_ = 0;
};

// The q step that keeps a minimum within reach of the fit: half a radian of beat phase over
// the rms duration of the interference term's weight in the window.
double scanStep(const ParamVector& start, std::size_t frames) {
    const double half = static_cast<double>(frames) / 2;
    const double b = 2 * std::numbers::ln2 / (start[kWidth] * start[kWidth]);
    double sw = 0, st = 0, stt = 0;
    for (int k = 0; k <= 400; ++k) {
        const double t = -half + 2 * half * k / 400.0;
        const double u = t - start[kCentreT];
        const double w = std::exp(-4 * b * u * u);
        sw += w;
        st += w * t;
        stt += w * t * t;
    }
    const double rms = std::sqrt(std::max(stt / sw - (st / sw) * (st / sw), 1e-6));
    return std::clamp(0.5 / rms, 0.01, 0.25);
}

BeatCandidate refine(const BeatProfile& profile, const BeatCandidate& left,
                     const BeatCandidate& mid, const BeatCandidate& right) {
    const double h = 0.5 * (right.beat - left.beat);
    const double curvature = left.cost - 2 * mid.cost + right.cost;
    if (!(curvature > 0) || h <= 0) return mid;
    const double offset = std::clamp(0.5 * (left.cost - right.cost) / curvature, -1.0, 1.0) * h;
    const BeatCandidate better = profile.evaluate(mid.beat + offset);
    return better.cost < mid.cost ? better : mid;
}

}  // namespace

FrameMoments frameMoments(const Image& measurement, const ModelContext& context, double noiseFloor,
                          double blurSigma) {
    FrameMoments m;
    const std::size_t rows = measurement.height();
    const std::size_t cols = measurement.width();
    std::vector<float> sorted(measurement.data(), measurement.data() + measurement.size());
    const auto fifth = sorted.begin() + static_cast<long>(sorted.size() / 5);
    std::nth_element(sorted.begin(), fifth, sorted.end());
    m.background = *fifth;
    m.centreX = (static_cast<double>(cols) - 1) / 2;
    m.rowCentroid = (static_cast<double>(rows) - 1) / 2;

    // 5×5 means tame the noise (and the mask's holes) enough for a threshold.
    constexpr long kHalf = 2;
    std::vector<double> smooth(rows * cols, 0.0);
    double peak = 0;
    for (std::size_t i = 0; i < rows; ++i) {
        for (std::size_t j = 0; j < cols; ++j) {
            double s = 0;
            int count = 0;
            for (long di = -kHalf; di <= kHalf; ++di) {
                const long r = static_cast<long>(i) + di;
                if (r < 0 || r >= static_cast<long>(rows)) continue;
                for (long dj = -kHalf; dj <= kHalf; ++dj) {
                    const long c = static_cast<long>(j) + dj;
                    if (c < 0 || c >= static_cast<long>(cols)) continue;
                    s += measurement.at(static_cast<std::size_t>(r), static_cast<std::size_t>(c));
                    ++count;
                }
            }
            smooth[i * cols + j] = s / count - m.background;
            peak = std::max(peak, smooth[i * cols + j]);
        }
    }
    const double threshold = std::max(3 * noiseFloor / 5, 0.03 * peak);
    m.found = peak > 10 * noiseFloor / 5;
    double sw = 0, sx = 0, sr = 0, sxx = 0;
    for (std::size_t i = 0; i < rows; ++i) {
        for (std::size_t j = 0; j < cols; ++j) {
            const double w = smooth[i * cols + j] - threshold;
            if (w <= 0) continue;
            sw += w;
            sx += w * static_cast<double>(j);
            sr += w * static_cast<double>(i);
            sxx += w * static_cast<double>(j) * static_cast<double>(j);
        }
    }
    const double meanCharge = 0.5 * (std::abs(context.l1) + std::abs(context.l2));
    if (sw > 0) {
        m.centreX = sx / sw;
        m.rowCentroid = sr / sw;
        // ⟨x²⟩ of an LG ring is (|l| + 1) w²/4; the 5×5 mean adds 2 px², the blur σ².
        const double varX = sxx / sw - m.centreX * m.centreX - 2.0 - blurSigma * blurSigma;
        m.radius = std::sqrt(std::max(varX, 1.0) * 4 / (meanCharge + 1));
    }
    if (!(m.radius > 1)) {
        m.radius = 0.6 * static_cast<double>(std::min(context.sceneHeight, cols)) / 2 /
                   (std::sqrt(meanCharge / 2) + 1.2);
    }
    return m;
}

std::vector<BeatCandidate> scanBeat(const ParamVector& start, const ModelContext& context,
                                    const Image& mask, const ForwardModel& model,
                                    const std::vector<double>& data,
                                    const std::vector<double>& weights,
                                    const std::vector<double>& extraBeats, std::size_t count,
                                    int threads) {
    const BeatProfile profile(start, context, mask, model, data, weights);
    const double step = scanStep(start, context.frames);
    const int half = static_cast<int>(std::floor((std::numbers::pi - 1e-9) / step));
    const int points = 2 * half + 1;
    std::vector<BeatCandidate> grid(static_cast<std::size_t>(points));
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
    for (int k = 0; k < points; ++k) {
        grid[static_cast<std::size_t>(k)] = profile.evaluate((k - half) * step);
    }

    std::vector<std::size_t> minima;
    for (std::size_t k = 0; k < grid.size(); ++k) {
        const bool belowLeft = k == 0 || grid[k].cost <= grid[k - 1].cost;
        const bool belowRight = k + 1 == grid.size() || grid[k].cost <= grid[k + 1].cost;
        if (belowLeft && belowRight) minima.push_back(k);
    }
    std::sort(minima.begin(), minima.end(),
              [&](std::size_t a, std::size_t b) { return grid[a].cost < grid[b].cost; });
    std::vector<BeatCandidate> out;
    for (std::size_t i = 0; i < minima.size() && out.size() < count; ++i) {
        const std::size_t k = minima[i];
        if (k == 0 || k + 1 == grid.size()) {
            out.push_back(grid[k]);
        } else {
            out.push_back(refine(profile, grid[k - 1], grid[k], grid[k + 1]));
        }
    }
    for (double beat : extraBeats) {
        if (!std::isfinite(beat)) continue;
        const bool known = std::any_of(out.begin(), out.end(), [&](const BeatCandidate& c) {
            return std::abs(c.beat - beat) < 0.5 * step;
        });
        if (known) continue;
        out.push_back(refine(profile, profile.evaluate(beat - 0.5 * step), profile.evaluate(beat),
                             profile.evaluate(beat + 0.5 * step)));
    }
    std::stable_sort(out.begin(), out.end(), [](const BeatCandidate& a, const BeatCandidate& b) {
        return a.cost < b.cost;
    });
    return out;
}

}  // namespace cup::core::fit
