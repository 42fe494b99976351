#include "analysis/model_fit_temporal.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cup::core::fit {

namespace {

constexpr int kNodes = 8;

struct GaussLegendre {
    std::array<double, kNodes> node{};  // on [−1, 1]
    std::array<double, kNodes> weight{};
};

// Roots of P_n by Newton from the Chebyshev guesses: exact to rounding, and no table to mistype.
GaussLegendre makeGaussLegendre() {
    GaussLegendre g;
    for (int k = 0; k < kNodes; ++k) {
        double x = std::cos(std::numbers::pi * (k + 0.75) / (kNodes + 0.5));
        double derivative = 1;
        for (int iteration = 0; iteration < 100; ++iteration) {
            double p0 = 1;
            double p1 = x;
            for (int n = 2; n <= kNodes; ++n) {
                const double p2 = ((2 * n - 1) * x * p1 - (n - 1) * p0) / n;
                p0 = p1;
                p1 = p2;
            }
            derivative = kNodes * (x * p1 - p0) / (x * x - 1);
            const double step = p1 / derivative;
            x -= step;
            if (std::abs(step) < 1e-16) break;
        }
        g.node[static_cast<std::size_t>(k)] = x;
        g.weight[static_cast<std::size_t>(k)] = 2 / ((1 - x * x) * derivative * derivative);
    }
    return g;
}

const GaussLegendre& gaussLegendre() {
    static const GaussLegendre g = makeGaussLegendre();
    return g;
}

// The four time functions at one instant and, optionally, their derivatives.
struct TimeFunctions {
    std::array<double, kTermCount> value{};
    std::array<std::array<double, kTermCount>, 4> derivative{};  // [q, φ, c, τ][term]
};

// A field envelope g(x) of intensity FWHM `width`, with ∂ln g/∂x and ∂ln g/∂width.
struct Envelope {
    double value = 0;
    double dx = 0;
    double dWidth = 0;
};

Envelope envelopeAt(double x, double width, bool sech2) {
    if (sech2) {
        // sech²(x/T0) = 1/2 at x = T0 ln(1 + √2).
        const double t0 = width / (2 * std::log(1 + std::numbers::sqrt2));
        const double z = x / t0;
        const double th = std::tanh(z);
        return {1 / std::cosh(z), -th / t0, z * th / width};
    }
    const double b = 2 * std::numbers::ln2 / (width * width);
    return {std::exp(-b * x * x), -2 * b * x, 2 * b * x * x / width};
}

TimeFunctions timeFunctions(double time, const TemporalState& s, bool withDerivatives) {
    TimeFunctions f;
    const double h = s.halfDelayPerBeat * s.beat;
    const double u = time - s.centre;
    const Envelope g1 = envelopeAt(u + h, s.width, s.sech2);
    const Envelope g2 = envelopeAt(u - h, s.width, s.sech2);
    const double arm1 = g1.value * g1.value;
    const double arm2 = g2.value * g2.value;
    const double cross = 2 * g1.value * g2.value;
    const double psi = s.beat * u + s.phase;
    const double c = cross * std::cos(psi);
    const double sn = cross * std::sin(psi);
    f.value = {arm1, arm2, c, sn};
    if (!withDerivatives) return f;

    const double kappa = s.halfDelayPerBeat;
    // q moves the beat phase (through u) and, via h = κq, the arms' envelopes (lead + κq,
    // lag − κq); the centre moves both the other way; the width scales both.
    const double crossDq = (g1.dx - g2.dx) * kappa;
    f.derivative[0] = {2 * g1.dx * kappa * arm1, -2 * g2.dx * kappa * arm2,
                       crossDq * c - u * sn, crossDq * sn + u * c};
    f.derivative[1] = {0, 0, -sn, c};
    const double crossDc = -(g1.dx + g2.dx);
    f.derivative[2] = {-2 * g1.dx * arm1, -2 * g2.dx * arm2, crossDc * c + s.beat * sn,
                       crossDc * sn - s.beat * c};
    const double crossDw = g1.dWidth + g2.dWidth;
    f.derivative[3] = {2 * g1.dWidth * arm1, 2 * g2.dWidth * arm2, crossDw * c, crossDw * sn};
    return f;
}

std::vector<double> convolve(const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> out(a.size() + b.size() - 1, 0.0);
    for (std::size_t i = 0; i < a.size(); ++i) {
        for (std::size_t k = 0; k < b.size(); ++k) out[i + k] += a[i] * b[k];
    }
    return out;
}

}  // namespace

KernelSet sweepKernels(const TemporalState& state, std::size_t frames, const SweepAxis& axis,
                       bool withDerivatives) {
    const double half = static_cast<double>(frames) / 2;
    const double oLow = axis.offset(-half);
    const double oHigh = axis.offset(half);
    KernelSet k;
    k.firstOffset = static_cast<int>(std::floor(oLow));
    const int last = static_cast<int>(std::floor(oHigh)) + 1;
    k.taps = last - k.firstOffset + 1;
    const auto taps = static_cast<std::size_t>(k.taps);
    for (auto& v : k.value) v.assign(taps, 0.0);
    if (withDerivatives) {
        for (auto& p : k.derivative) {
            for (auto& v : p) v.assign(taps, 0.0);
        }
    }

    // Split each unit step of o so that the oscillation and the envelope stay smooth on it:
    // then 8 nodes integrate to ~1e-10. Time per row is longest where the sweep is slowest.
    const double slowest = std::min(axis.slope(-half), axis.slope(half));
    const int pieces =
        std::max({1, static_cast<int>(std::ceil(std::abs(state.beat) / slowest / 1.5)),
                  static_cast<int>(std::ceil(2.0 / (slowest * state.width)))});
    const GaussLegendre& gl = gaussLegendre();
    for (int n = k.firstOffset; n <= last; ++n) {
        const double from = std::max(oLow, static_cast<double>(n));
        const double to = std::min(oHigh, static_cast<double>(n) + 1);
        if (to <= from) continue;
        const auto here = static_cast<std::size_t>(n - k.firstOffset);
        const double pieceLength = (to - from) / pieces;
        for (int piece = 0; piece < pieces; ++piece) {
            const double mid = from + (piece + 0.5) * pieceLength;
            for (int node = 0; node < kNodes; ++node) {
                const auto nd = static_cast<std::size_t>(node);
                const double o = mid + 0.5 * pieceLength * gl.node[nd];
                // dT = do / o'(T); the integral is per unit frame time.
                const double time = axis.timeAt(o);
                const double w = 0.5 * pieceLength * gl.weight[nd] / axis.slope(time);
                const double toNext = o - n;  // Λ's weight on row offset n + 1
                const double wHere = w * (1 - toNext);
                const double wNext = w * toNext;
                const TimeFunctions f = timeFunctions(time, state, withDerivatives);
                for (int term = 0; term < kTermCount; ++term) {
                    const auto t = static_cast<std::size_t>(term);
                    k.value[t][here] += wHere * f.value[t];
                    k.value[t][here + 1] += wNext * f.value[t];
                    if (!withDerivatives) continue;
                    for (std::size_t p = 0; p < 4; ++p) {
                        k.derivative[p][t][here] += wHere * f.derivative[p][t];
                        k.derivative[p][t][here + 1] += wNext * f.derivative[p][t];
                    }
                }
            }
        }
    }
    return k;
}

int blurRadiusFor(double sigma) { return std::max(2, static_cast<int>(std::ceil(5 * sigma))); }

BlurKernel blurKernel(double sigma, int radius) {
    BlurKernel k;
    k.radius = radius;
    const auto taps = static_cast<std::size_t>(2 * radius + 1);
    k.value.resize(taps);
    k.derivative.resize(taps);
    // The kernel is even in σ (its derivative odd), so a negative σ from the solver is harmless.
    if (!(std::abs(sigma) > 1e-3)) {  // no blur: a delta, and σ has no effect to first order
        std::fill(k.value.begin(), k.value.end(), 0.0);
        std::fill(k.derivative.begin(), k.derivative.end(), 0.0);
        k.value[static_cast<std::size_t>(radius)] = 1;
        return k;
    }
    double sum = 0;
    double secondMoment = 0;
    for (int d = -radius; d <= radius; ++d) {
        const double g = std::exp(-0.5 * d * d / (sigma * sigma));
        k.value[static_cast<std::size_t>(d + radius)] = g;
        sum += g;
        secondMoment += g * d * d;
    }
    const double meanSquare = secondMoment / sum;
    for (int d = -radius; d <= radius; ++d) {
        const auto i = static_cast<std::size_t>(d + radius);
        k.value[i] /= sum;
        // d/dσ of g/Σg = (g/Σg)(d² − ⟨d²⟩)/σ³.
        k.derivative[i] = k.value[i] * (d * d - meanSquare) / (sigma * sigma * sigma);
    }
    return k;
}

KernelSet blurKernels(const KernelSet& kernels, const BlurKernel& blur, bool useDerivative,
                      bool withDerivatives) {
    const std::vector<double>& g = useDerivative ? blur.derivative : blur.value;
    KernelSet out;
    out.firstOffset = kernels.firstOffset - blur.radius;
    out.taps = kernels.taps + 2 * blur.radius;
    for (std::size_t t = 0; t < kTermCount; ++t) out.value[t] = convolve(kernels.value[t], g);
    if (withDerivatives) {
        for (std::size_t p = 0; p < 4; ++p) {
            for (std::size_t t = 0; t < kTermCount; ++t) {
                out.derivative[p][t] = convolve(kernels.derivative[p][t], g);
            }
        }
    }
    return out;
}

}  // namespace cup::core::fit
