#pragma once
// The time side of the separable light-spring model. The scene is a sum of four fixed spatial
// maps, each times a function of time (|U1|²·g1², |U2|²·g2², and the cross term split by
// cos(ψ) and sin(ψ), ψ(t) the beat phase). A continuous sweep moves the masked scene down by
// o(T) rows at time T (frames; the time axis, nominally s·(T + (B − 1)/2)), so a map S
// contributes Σ_i S(i, j)·K(r − i) with K(d) = ∫_window F(T) Λ(d − o(T)) dT over |T| < B/2,
// Λ the linear-interpolation hat:
// exact sub-frame integration with fractional shear, computed by Gauss–Legendre quadrature on
// each piece where Λ is linear. Derivative kernels (∂K/∂q, ∂φ, ∂c, ∂τ) are as exact.

#include <array>
#include <vector>

#include "analysis/model_fit_parameters.h"

namespace cup::core::fit {

struct TemporalState {
    double beat = 0;              // q, rad per frame
    double phase = 0;             // at the envelope peak, rad
    double centre = 0;            // frames from the window centre
    double width = 20;            // intensity FWHM, frames
    double halfDelayPerBeat = 0;  // κ: the envelopes sit at centre ∓ κq
    bool sech2 = false;           // field envelope sech(t/T0) instead of a Gaussian, same FWHM
};

// A set of 1-D kernels over row offsets d = firstOffset … firstOffset + taps − 1.
struct KernelSet {
    int firstOffset = 0;
    int taps = 0;
    std::array<std::vector<double>, kTermCount> value;
    // derivative[p][term], p = 0…3 for q, φ, c, τ; empty unless asked for.
    std::array<std::array<std::vector<double>, kTermCount>, 4> derivative;
};

KernelSet sweepKernels(const TemporalState& state, std::size_t frames, const SweepAxis& axis,
                       bool withDerivatives);

// The sensor blur along one axis: a sampled Gaussian normalised to unit sum, taps −radius…radius,
// and its derivative with respect to σ.
struct BlurKernel {
    int radius = 0;
    std::vector<double> value;
    std::vector<double> derivative;
};
BlurKernel blurKernel(double sigma, int radius);
// Enough taps that the truncated tail is below ~1e-6 of the kernel: 5σ, at least 2.
int blurRadiusFor(double sigma);

// Full convolution of a kernel set with a blur kernel: firstOffset − radius, taps + 2·radius.
// `useDerivative` takes the blur's σ-derivative instead of its value.
KernelSet blurKernels(const KernelSet& kernels, const BlurKernel& blur, bool useDerivative,
                      bool withDerivatives);

}  // namespace cup::core::fit
