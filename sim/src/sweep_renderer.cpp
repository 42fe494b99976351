#include "sweep_renderer.h"

#include <algorithm>
#include <cmath>

#include "parallel_policy.h"

namespace cup::sim {

namespace {

// A sample split into its integer row shift and the weights of its two sensor rows.
template <std::size_t N>
struct SplitSample {
    long shift = 0;                // image row i lands on rows i + shift and i + shift + 1
    std::array<float, N> upper{};  // (1 − f) · weights, into row i + shift
    std::array<float, N> lower{};  // f · weights, into row i + shift + 1
};

// Weights of basis images past `used` are dropped (their slots repeat the first image).
template <std::size_t N>
std::vector<SplitSample<N>> split(std::span<const SweepSample> samples, std::size_t used) {
    std::vector<SplitSample<N>> out;
    out.reserve(samples.size());
    for (const SweepSample& s : samples) {
        const double whole = std::floor(s.rowOffset);
        const double f = s.rowOffset - whole;
        SplitSample<N> p;
        p.shift = static_cast<long>(whole);
        for (std::size_t b = 0; b < std::min(N, used); ++b) {
            p.upper[b] = static_cast<float>((1.0 - f) * s.weights[b]);
            p.lower[b] = static_cast<float>(f * s.weights[b]);
        }
        out.push_back(p);
    }
    return out;
}

template <std::size_t N>
void addRow(const std::array<const float*, N>& rows, const std::array<float, N>& weights,
            std::size_t width, float* out) {
    if constexpr (N == 1) {
        const float w0 = weights[0];
        const float* r0 = rows[0];
#pragma omp simd
        for (std::size_t j = 0; j < width; ++j) out[j] += w0 * r0[j];
    } else {
        static_assert(N == 4);
        const float w0 = weights[0], w1 = weights[1], w2 = weights[2], w3 = weights[3];
        const float *r0 = rows[0], *r1 = rows[1], *r2 = rows[2], *r3 = rows[3];
#pragma omp simd
        for (std::size_t j = 0; j < width; ++j) {
            out[j] += w0 * r0[j] + w1 * r1[j] + w2 * r2[j] + w3 * r3[j];
        }
    }
}

// Gathers each sensor row from the (at most two) image rows that each sample puts on it, so
// that threads own whole output rows.
template <std::size_t N>
void integrate(const std::array<const core::Image*, N>& basis, std::size_t used,
               std::span<const SweepSample> samples, core::Image& sensor) {
    const std::vector<SplitSample<N>> parts = split<N>(samples, used);
    const auto h = static_cast<long>(basis[0]->height());
    const std::size_t w = sensor.width();
    const auto rows = static_cast<long>(sensor.height());
    auto imageRows = [&](long i) {
        std::array<const float*, N> r{};
        for (std::size_t b = 0; b < N; ++b) r[b] = basis[b]->row(static_cast<std::size_t>(i));
        return r;
    };
    const bool threaded = sensor.size() * parts.size() >= kMinWorkForThreads;
#pragma omp parallel for schedule(static) if (threaded)
    for (long r = 0; r < rows; ++r) {
        float* out = sensor.row(static_cast<std::size_t>(r));
        std::fill_n(out, w, 0.0f);
        for (const SplitSample<N>& p : parts) {
            const long upper = r - p.shift;  // the image row whose (1 − f) share lands here
            if (upper >= 0 && upper < h) addRow<N>(imageRows(upper), p.upper, w, out);
            const long lower = upper - 1;  // the row above it, its f share
            if (lower >= 0 && lower < h) addRow<N>(imageRows(lower), p.lower, w, out);
        }
    }
}

}  // namespace

double sweepRowsBeyondNominal(const SweepDistortion& distortion, std::size_t frames,
                              double frameInterval, double shear, double time) {
    const double window = static_cast<double>(frames) * frameInterval;
    const double speed = shear / frameInterval;  // nominal rows per second
    const double span = speed * (1 + distortion.speedError) * window;
    const double edge = 2 * time / window;
    return distortion.focusRowOffset + distortion.speedError * speed * time +
           distortion.nonlinearity * (span / 2) * edge * edge;
}

std::vector<SubStep> operateSubSteps(std::size_t frames, double frameInterval, double shear,
                                     int substeps, const SweepDistortion& distortion) {
    std::vector<SubStep> steps;
    steps.reserve(frames * static_cast<std::size_t>(substeps));
    const double firstMidTime = -(static_cast<double>(frames) - 1.0) / 2.0 * frameInterval;
    const double share = 1.0 / substeps;
    for (std::size_t k = 0; k < frames; ++k) {
        for (int m = 0; m < substeps; ++m) {
            // Position within the frame, in frames: 0 at its mid time, ±1/2 at its edges.
            const double within = substeps == 1 ? 0.0 : (m + 0.5) * share - 0.5;
            const double framePosition = static_cast<double>(k) + within;
            const double time = firstMidTime + framePosition * frameInterval;
            const double beyond =
                sweepRowsBeyondNominal(distortion, frames, frameInterval, shear, time);
            steps.push_back({time, shear * framePosition + beyond, share});
        }
    }
    return steps;
}

void integrateSweep(std::span<const core::Image* const> basis, std::span<const SweepSample> samples,
                    core::Image& sensor) {
    if (basis.size() == 1) {
        integrate<1>({basis[0]}, 1, samples, sensor);
        return;
    }
    const std::size_t used = std::min(basis.size(), kMaxBasisImages);
    std::array<const core::Image*, kMaxBasisImages> four{basis[0], basis[0], basis[0], basis[0]};
    std::copy_n(basis.begin(), used, four.begin());
    integrate<kMaxBasisImages>(four, used, samples, sensor);
}

}  // namespace cup::sim
